//! The time-step policy, in one place: the stability limits (Rayleigh, Eq. 2.5, and the
//! bonded network's highest frequency), the check that refuses a step above them, the
//! "safety × limit" step a driver picks, and the split of a communication step into
//! sub-steps that every driver (lab, FMU, C API) uses.
//!
//! The world takes its time step per call, as Box2D's `b2World_Step(world, timeStep,
//! subSteps)` and rapier's `IntegrationParameters` do: [`World::step`](crate::World::step)
//! checks it with [`check_dt`] and, unless `WorldConfig::check_time_step` is off, with
//! [`check_stable`] against the world's [`StabilityLimit`]. A driver that advances by a
//! communication step `h` takes [`substeps`]`(h, dt_max)` steps.

use crate::body::{Clump, Motion, Particle, NONE};
use crate::bond::Bond;
use crate::error::{check_finite, Error, Result, TimeStepCriterion};
use crate::material::Material;

/// Stability limits of a world (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StabilityLimit {
    /// Rayleigh time of the smallest particle (Eq. 2.5), with density scaling.
    pub rayleigh: f64,
    /// 2/ω_max of the bonded network (block-Gershgorin bound); with explicit Euler
    /// times ι_min/π (ι_min the weakest bond damping; 0 without damping: refused).
    pub bond: f64,
}

impl StabilityLimit {
    /// The binding limit and its criterion.
    pub fn limit(&self) -> (f64, TimeStepCriterion) {
        if self.rayleigh <= self.bond {
            (self.rayleigh, TimeStepCriterion::Rayleigh)
        } else {
            (self.bond, TimeStepCriterion::BondStiffness)
        }
    }
}

/// The step `safety` × the binding limit (s), e.g. `safe_dt(&w.stability_limit(), 0.5)`.
/// Not finite when nothing limits the step (no free particle, no bond).
#[inline]
pub fn safe_dt(limit: &StabilityLimit, safety: f64) -> f64 {
    safety * limit.limit().0
}

/// A time step must be finite and > 0: otherwise `InvalidParameter { name: "dt" }`.
#[inline]
pub fn check_dt(dt: f64) -> Result<f64> {
    check_finite("dt", dt, true)
}

/// Refuse a step above the binding limit: `UnstableTimeStep` names the limit and its
/// criterion. A step equal to the limit passes.
#[inline]
pub fn check_stable(dt: f64, limit: &StabilityLimit) -> Result<()> {
    let (limit, criterion) = limit.limit();
    if dt > limit {
        return Err(Error::UnstableTimeStep { dt, limit, criterion });
    }
    Ok(())
}

/// Most sub-steps [`substeps`] splits one communication step into.
pub const MAX_SUBSTEPS: f64 = 1e12;

/// A communication step split into `count` equal sub-steps of `dt` (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Substeps {
    /// Number of sub-steps (≥ 1).
    pub count: u64,
    /// Length of each (s): h / count.
    pub dt: f64,
}

/// Split a communication step `h` (s) into n = ⌈h/dt_max − 10⁻⁹⌉ (at least 1) equal
/// sub-steps of h/n. The 10⁻⁹ keeps h = k·dt_max (to rounding) at k sub-steps instead of
/// k + 1; in exchange a sub-step may exceed `dt_max` by a relative 10⁻⁹/n at most.
///
/// Refuses (`InvalidParameter`) an `h` or `dt_max` that is not finite and > 0 (names
/// "communication_step", "dt"), and more than [`MAX_SUBSTEPS`] sub-steps ("substeps", with
/// the count needed). Every driver uses this one function, so a communication step is cut
/// the same way through the lab, the FMU and the C API.
pub fn substeps(h: f64, dt_max: f64) -> Result<Substeps> {
    check_finite("communication_step", h, true)?;
    check_dt(dt_max)?;
    let n = libm::ceil(h / dt_max - 1e-9).max(1.0);
    if n > MAX_SUBSTEPS {
        return Err(Error::InvalidParameter { name: "substeps", value: n });
    }
    let count = n as u64;
    Ok(Substeps { count, dt: h / count as f64 })
}

/// The explicit-Euler bound of a damped bonded network (s) from its symplectic bound
/// `bond` (2/ω_max) and the weakest bond damping `iota_min`. Forward Euler amplifies an
/// undamped oscillation every step by ~1 + (ω dt)²/2; the non-viscous damping removes ~ι
/// of it per half cycle. Stable while π ω dt < 2 ι, i.e. dt < (ι/π) · (2/ω).
#[inline]
pub fn explicit_euler_bond_limit(bond: f64, iota_min: f64) -> f64 {
    bond * (iota_min / core::f64::consts::PI)
}

/// Rayleigh time step of one particle (Eq. 2.5) (s): π r / (0.1631 ν + 0.8766) √(ρ/G).
pub fn rayleigh(radius: f64, m: &Material, density_scale: f64) -> f64 {
    let g = m.shear_modulus();
    core::f64::consts::PI * radius / (0.1631 * m.poisson_ratio + 0.8766) * libm::sqrt(density_scale * m.density / g)
}

/// The thesis's bond critical step (5.3.1, after Brown et al. 2014): one-degree-of-freedom
/// mass–spring with the smallest particle mass and the largest bond stiffness component,
/// times the safety factor: `safety · √(m_min / k_max)` (s).
pub fn bond_critical_thesis(m_min: f64, k_max: f64, safety: f64) -> f64 {
    safety * libm::sqrt(m_min / k_max)
}

/// What a bond end loads: the Gershgorin row it adds to, the translational mass seen at the
/// end and the rotational inertia (scaled). Infinite masses for held particles (they do not
/// respond). The bonds of every member of a free clump load one rigid body, so they all add
/// to one row (its first member's), each with the point mobility 1/M + |d|²/I_min of its
/// member at d from the centre of mass: λ_max of a sum of positive semi-definite terms is at
/// most the sum of theirs, so N bonds in parallel count N times and an off-centre bond also
/// counts the turn it gives the clump.
#[inline]
fn effective(p: &Particle, own_row: usize, clumps: &[Clump], s: f64) -> (usize, f64, f64) {
    match p.motion {
        Motion::Fixed | Motion::Prescribed => (own_row, f64::INFINITY, f64::INFINITY),
        Motion::ClumpMember if p.clump != NONE => {
            let c = &clumps[p.clump as usize];
            if c.motion != Motion::Free {
                return (own_row, f64::INFINITY, f64::INFINITY);
            }
            let imin = c.principal_inertia.x.min(c.principal_inertia.y).min(c.principal_inertia.z);
            let d2 = (p.position - c.position).norm_squared();
            let mobility = 1.0 / c.mass + d2 / imin;
            (c.first_member as usize, s / mobility, s * imin)
        }
        _ => (own_row, s * p.mass, s * p.inertia),
    }
}

/// Stability limit of the bonded network (s): 2 / ω_max with ω_max² bounded by the
/// block-Gershgorin theorem on M^{-1/2} K M^{-1/2} (each 3×3 block by its spectral norm),
/// an upper bound of the linearised system's highest eigenvalue; a free clump is one body
/// (see `effective`). `scratch` holds two row sums per particle. Returns infinity without
/// bonds.
pub fn bond_stability_limit(particles: &[Particle], clumps: &[Clump], bonds: &[Bond], s: f64, scratch: &mut [[f64; 2]]) -> f64 {
    for r in scratch.iter_mut().take(particles.len()) {
        *r = [0.0; 2];
    }
    for b in bonds.iter().filter(|b| b.is_intact()) {
        let (ia, ib) = (b.a as usize, b.b as usize);
        let (ra, ma, ja) = effective(&particles[ia], ia, clumps, s);
        let (rb, mb, jb) = effective(&particles[ib], ib, clumps, s);
        let (kt, k3, kr_own, kr_other) = b.stiffness.max_components();
        let add = |scr: &mut [f64; 2], m: f64, j: f64, mo: f64, jo: f64| {
            if m.is_finite() {
                scr[0] += kt / m + kt / libm::sqrt(m * mo) + k3 / libm::sqrt(m * j) + k3 / libm::sqrt(m * jo);
                scr[1] += kr_own / j + kr_other / libm::sqrt(j * jo) + k3 / libm::sqrt(j * m) + k3 / libm::sqrt(j * mo);
            }
        };
        add(&mut scratch[ra], ma, ja, mb, jb);
        add(&mut scratch[rb], mb, jb, ma, ja);
    }
    let mut lambda = 0.0f64;
    for r in scratch.iter().take(particles.len()) {
        lambda = lambda.max(r[0]).max(r[1]);
    }
    if lambda > 0.0 {
        2.0 / libm::sqrt(lambda)
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;

    /// What `Run::advance` (lab/src/run.rs) and the FMU's `do_step` (fmu/src/model.rs)
    /// wrote before [`substeps`] existed, std's `ceil` and all.
    fn drivers_formula(h: f64, dt: f64) -> (u64, f64) {
        let n = (h / dt - 1e-9).ceil().max(1.0);
        assert!(n <= 1e12);
        let n = n as u64;
        (n, h / n as f64)
    }

    #[test]
    fn substeps_cut_a_step_as_the_drivers_did_bit_for_bit() {
        for dt in [1e-7, 1.2345e-7, 3.0e-8, 2.5e-6] {
            let mut hs = std::vec![0.5 * dt, dt * (1.0 + 1e-12), 1e-4, 1e-3, 0.005, 7.77e-6, 1e-12];
            // h = k·dt exactly (as the golden test's experiments step) and one rounding off.
            for k in [1u64, 2, 3, 7, 10, 100, 500, 12_345] {
                let h = k as f64 * dt;
                hs.extend([h, f64::from_bits(h.to_bits() + 1), f64::from_bits(h.to_bits() - 1)]);
            }
            for h in hs {
                let s = substeps(h, dt).unwrap();
                let (n, sub) = drivers_formula(h, dt);
                assert_eq!((s.count, s.dt.to_bits()), (n, sub.to_bits()), "h {h:e}, dt {dt:e}");
            }
        }
    }

    #[test]
    fn h_a_whole_number_of_steps_takes_that_many() {
        let dt = 1.2345e-7;
        for k in [1u64, 2, 3, 7, 10, 100, 12_345] {
            let s = substeps(k as f64 * dt, dt).unwrap();
            assert_eq!(s.count, k);
            assert!(s.dt <= dt * (1.0 + 1e-9 / k as f64), "k {k}: {:e} vs {dt:e}", s.dt);
        }
        assert_eq!(substeps(0.25 * dt, dt).unwrap(), Substeps { count: 1, dt: 0.25 * dt });
    }

    #[test]
    fn substeps_refuse_a_bad_step_and_too_many() {
        for h in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
            assert!(matches!(substeps(h, 1e-7), Err(Error::InvalidParameter { name: "communication_step", .. })), "h {h}");
        }
        for dt in [0.0, -1e-7, f64::NAN, f64::INFINITY] {
            assert!(matches!(substeps(1e-3, dt), Err(Error::InvalidParameter { name: "dt", .. })), "dt {dt}");
        }
        assert!(matches!(substeps(1.0, 1e-13), Err(Error::InvalidParameter { name: "substeps", .. })));
        assert_eq!(substeps(1.0, 1e-12).unwrap().count, 1_000_000_000_000);
    }

    #[test]
    fn the_check_refuses_above_the_binding_limit_only() {
        let lim = StabilityLimit { rayleigh: 2e-6, bond: 1e-6 };
        assert_eq!(safe_dt(&lim, 0.5), 5e-7);
        assert!(check_stable(1e-6, &lim).is_ok());
        assert_eq!(
            check_stable(1.5e-6, &lim),
            Err(Error::UnstableTimeStep { dt: 1.5e-6, limit: 1e-6, criterion: TimeStepCriterion::BondStiffness })
        );
        assert!(check_dt(1e-7).is_ok());
        assert!(check_dt(0.0).is_err() && check_dt(f64::NAN).is_err());
    }
}
