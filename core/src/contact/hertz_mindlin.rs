//! Hertz–Mindlin no-slip contact (E.1–E.14) with EDEM "type A" rolling friction.
//!
//! Normal: F = 4/3 E* √r* δ^1.5 plus the damping of E.5 (β from E.6). Tangential: the
//! stored displacement is turned into the current tangent plane every step (so the history
//! follows the contact frame), grown by v_t·dt, and gives F = −S_t δ_t with
//! S_t = 8 G* √(r* δ_n) plus E.13 damping, capped at μ F_n (E.14); when sliding, the stored
//! displacement is rescaled so the spring alone carries μ F_n.
//!
//! The total normal force (spring + dashpot) is not clamped at zero: near the end of a
//! damped rebound the dashpot may pull briefly. That is E.1/E.5 as printed, and it is what
//! makes the restitution equal the input e independently of the impact speed; clamping
//! F_n ≥ 0 would raise it (measured: e = 0.3 → 0.397, e = 0.5 → 0.550). Friction and
//! rolling resistance use max(F_n, 0).

use super::{ContactInput, ContactLaw, ContactOutput};
use crate::material::PairProps;
use crate::math::{sqrt, zero, Vec3};

/// The Hertz–Mindlin law.
pub struct HertzMindlin;

/// 2 √(5/6), the damping prefactor of E.5 and E.13.
const DAMP: f64 = 1.825_741_858_350_553_7;

/// Dashpot prefactor for a force–overlap curve F ∝ δ^q: with c = 2 √((q + 1)/(2q)) |β| √(m S),
/// S = dF/dδ and β of E.6, the coefficient of restitution is e for every e and speed
/// (measured by integrating the 1-DOF impact: q = 1 / 1.5 / 2 / 2.5 / 3 need 2 / 1.8257 /
/// 1.7321 / 1.6733 / 1.6330 for e = 0.2 … 0.9). q = 1 is the linear spring's 2, q = 1.5
/// E.5's 2 √(5/6).
#[inline]
pub fn dashpot_prefactor(q: f64) -> f64 {
    2.0 * sqrt((q + 1.0) / (2.0 * q))
}

impl ContactLaw for HertzMindlin {
    /// S_n = 2 E* √(r* δ_n) (E.7).
    #[inline]
    fn normal_stiffness(&self, p: &PairProps, radius: f64, overlap: f64) -> f64 {
        2.0 * p.e_star * sqrt(radius * overlap)
    }

    /// 4/3 E* √r* δ^1.5 (E.2).
    #[inline]
    fn normal_spring_force(&self, p: &PairProps, radius: f64, overlap: f64) -> f64 {
        4.0 / 3.0 * p.e_star * sqrt(radius * overlap) * overlap
    }

    #[inline]
    fn evaluate(&self, p: &PairProps, c: &ContactInput, tangential: &mut Vec3) -> ContactOutput {
        let n = c.normal;
        let d = c.overlap;
        let sqrt_rd = sqrt(c.radius * d);
        // Normal (E.2, E.5, E.7).
        let f_spring = 4.0 / 3.0 * p.e_star * sqrt_rd * d;
        let s_n = self.normal_stiffness(p, c.radius, d);
        let vn = c.relative_velocity.dot(&n); // < 0 approaching
        // A clump as one body: the dashpot of its summed curve's exponent (`dashpot_prefactor`).
        let damp_n = c.body_exponent.map_or(DAMP, dashpot_prefactor);
        let c_n = -damp_n * p.beta * sqrt(s_n * c.mass); // ≥ 0 since β ≤ 0
        let f_normal = f_spring - c_n * vn;
        let f_press = f_normal.max(0.0);
        let mut dissipation = c_n * vn * vn;

        // Tangential history: rotate into the current tangent plane, keep its length.
        let old = tangential.norm();
        let mut t = *tangential - n * tangential.dot(&n);
        let proj = t.norm();
        if proj > 0.0 {
            t *= old / proj;
        }
        let vt = c.relative_velocity - n * vn;
        t += vt * c.dt;
        let s_t = 8.0 * p.g_star * sqrt_rd;
        let c_t = -DAMP * p.beta * sqrt(s_t * c.mass);
        let f_ts = -t * s_t;
        let mut f_t = f_ts - vt * c_t;
        let limit = p.friction * f_press;
        let ft_mag = f_t.norm();
        if ft_mag > limit {
            // Sliding: the spring carries the Coulomb force, damping is off.
            f_t = if ft_mag > 0.0 { f_t * (limit / ft_mag) } else { zero() };
            t = if s_t > 0.0 { -f_t / s_t } else { zero() };
            dissipation += -f_t.dot(&vt);
        } else {
            dissipation += c_t * vt.norm_squared();
        }
        *tangential = t;

        // Rolling friction (type A): constant torque against the relative rotation,
        // limited to what stops that rotation within one step (no chatter at rest).
        let mut tr_i = zero();
        let mut tr_j = zero();
        let w = c.relative_angular_velocity;
        let w_mag = w.norm();
        if p.rolling_friction > 0.0 && w_mag > 0.0 {
            let stop = c.inertia * w_mag / c.dt;
            let mi = (p.rolling_friction * f_press * c.lever_i).min(stop);
            let mj = (p.rolling_friction * f_press * c.lever_j).min(stop);
            let dir = w / w_mag;
            tr_i = -dir * mi;
            tr_j = dir * mj;
            dissipation += mi * w_mag;
        }

        let energy = 0.4 * f_spring * d + 0.5 * s_t * t.norm_squared();
        ContactOutput {
            force: n * f_normal + f_t,
            normal_force: f_normal,
            rolling_torque_i: tr_i,
            rolling_torque_j: tr_j,
            elastic_energy: energy,
            dissipation,
        }
    }
}
