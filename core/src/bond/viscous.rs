//! Rate-dependent (Kelvin–Voigt) beam bond: the elastic Timoshenko beam of
//! [`elastic`](super::elastic) with a dashpot in parallel whose damping matrix is τ K
//! (stiffness-proportional, one parameter: the retardation time τ, s). The loads are
//!
//!   K·u + τ K·u̇,
//!
//! u̇ = (ΔL̇, θ̇_A, θ̇_B) with the end rotation rates ∓ω/2 of the relative angular velocity
//! ω of end B with respect to end A (in the local frame): a rigid motion of the pair gives
//! ΔL̇ = 0 and ω = 0, so the dashpot is objective like the spring. On the axis the force is
//! N = k1 (ΔL + τ ΔL̇), i.e. a dashpot c = τ k1 (N·s/m). A bond's breakage reads the total
//! loads, so a fast-loaded bond breaks earlier (a rate-dependent strength). No history.
//!
//! Not an effect of the thesis's model (TBBM, Appendix E): a candidate of the discrepancy
//! workflow (SPEC §8, docs/discrepancy.md). The dissipated power τ u̇ᵀK u̇ is not booked in
//! the diagnostics (the law does not see the time step); `plastic_work` is 0. Stability: the
//! dashpot shortens the explicit step limit by a factor √(1+ξ²) − ξ, ξ = τ ω_max / 2, so
//! τ must stay well below the step (the registry's prior range keeps τ ω_max ≤ 0.2).
//! The SIMD lanes ([`super::lanes`]) take only elastic bonds: a viscous bond runs the
//! scalar path.

use super::elastic::{beam_loads, strain_energy};
use super::{BondHistory, BondLaw, BondStiffness, LawResponse, LocalDeformation, LocalLoad};
use crate::math::Vec3;

/// Parameters of the Kelvin–Voigt bond.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViscousParams {
    /// Retardation time τ (s): damping matrix τ K.
    pub time_constant: f64,
}

impl ViscousParams {
    /// τ finite and ≥ 0.
    pub fn validate(&self) -> crate::Result<()> {
        if !(self.time_constant.is_finite() && self.time_constant >= 0.0) {
            return Err(crate::Error::InvalidParameter { name: "viscous.time_constant", value: self.time_constant });
        }
        Ok(())
    }
}

impl BondLaw for ViscousParams {
    const HISTORY_LEN: usize = 0;

    fn respond(&self, k: &BondStiffness, def: &LocalDeformation, _history: &mut BondHistory) -> LawResponse {
        let elastic = beam_loads(k, def.elongation, &def.rotation_a, &def.rotation_b);
        let half = def.rotation_rate * 0.5;
        let rate = beam_loads(k, def.elongation_rate, &(-half), &half);
        let tau = self.time_constant;
        let load = LocalLoad {
            force_b: elastic.force_b + rate.force_b * tau,
            moment_a: elastic.moment_a + rate.moment_a * tau,
            moment_b: elastic.moment_b + rate.moment_b * tau,
        };
        LawResponse { strain_energy: strain_energy(&elastic, def.elongation, &def.rotation_a, &def.rotation_b), load, plastic_work: 0.0 }
    }
}

/// The rates a rate-reading law needs: ΔL̇ and ω (B relative to A) in the local frame whose
/// axes are the columns of `r` (local → world), from the particles' velocities.
#[inline]
pub fn rates(r: &crate::math::Mat3, va: &Vec3, wa: &Vec3, vb: &Vec3, wb: &Vec3) -> (f64, Vec3) {
    let to_local = r.transpose();
    let dv = to_local * (vb - va);
    (dv.x, to_local * (wb - wa))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bond::{BondClass, BondStiffness};

    fn stiffness() -> BondStiffness {
        BondStiffness::new(&BondClass::elastic(1e8, 0.3), 1e-3, 1e-3, 2e-3)
    }

    /// A pure stretch rate: the axial force is k1 (ΔL + τ ΔL̇), i.e. c = τ k1 times the rate.
    #[test]
    fn axial_force_is_spring_plus_c_times_rate() {
        let k = stiffness();
        let law = ViscousParams { time_constant: 2e-6 };
        let def = LocalDeformation { elongation: 1e-6, elongation_rate: 0.05, ..Default::default() };
        let r = law.respond(&k, &def, &mut BondHistory([0.0; crate::bond::MAX_HISTORY]));
        let c = 2e-6 * k.k1;
        let want = k.k1 * 1e-6 + c * 0.05;
        assert!((r.load.axial() - want).abs() <= 1e-12 * want, "{} vs {want}", r.load.axial());
        assert_eq!(r.load.shear(), 0.0);
        // the stored energy is the spring's alone
        assert!((r.strain_energy - 0.5 * k.k1 * 1e-12).abs() <= 1e-12 * 0.5 * k.k1 * 1e-12);
    }

    /// A twist rate ω_x about the bond: torsion moments ±k4 τ ω_x on the ends.
    #[test]
    fn torsion_rate_gives_k4_tau_omega() {
        let k = stiffness();
        let law = ViscousParams { time_constant: 1e-5 };
        let def = LocalDeformation { rotation_rate: Vec3::new(3.0, 0.0, 0.0), ..Default::default() };
        let r = law.respond(&k, &def, &mut BondHistory([0.0; crate::bond::MAX_HISTORY]));
        let want = k.k4 * 1e-5 * 3.0;
        assert!((r.load.moment_b.x - want).abs() <= 1e-12 * want);
        assert!((r.load.moment_a.x + want).abs() <= 1e-12 * want);
    }

    /// τ = 0 is the elastic law, load for load.
    #[test]
    fn zero_time_constant_is_elastic() {
        let k = stiffness();
        let def = LocalDeformation {
            elongation: 2e-6,
            rotation_a: Vec3::new(0.01, -0.02, 0.03),
            rotation_b: Vec3::new(-0.01, 0.02, 0.01),
            elongation_rate: 4.0,
            rotation_rate: Vec3::new(1.0, 2.0, 3.0),
        };
        let v = ViscousParams { time_constant: 0.0 }.respond(&k, &def, &mut BondHistory([0.0; crate::bond::MAX_HISTORY]));
        let e = super::super::elastic::Elastic.respond(&k, &def, &mut BondHistory([0.0; crate::bond::MAX_HISTORY]));
        assert_eq!(v.load, e.load);
    }

    /// The rates in the local frame: a frame turned 90° about z maps a world y velocity to
    /// local −x... here local x = world y, so v_b − v_a = (0, 2, 0) is a stretch rate of 2.
    #[test]
    fn rates_are_taken_in_the_local_frame() {
        let r = crate::math::Mat3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0); // columns: local axes in world
        let (dl, w) = rates(&r, &Vec3::zeros(), &Vec3::zeros(), &Vec3::new(0.0, 2.0, 0.0), &Vec3::new(0.0, 5.0, 0.0));
        assert!((dl - 2.0).abs() < 1e-15);
        assert!((w - Vec3::new(5.0, 0.0, 0.0)).norm() < 1e-15);
    }
}
