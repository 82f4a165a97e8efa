//! Critical time steps: Rayleigh (Eq. 2.5) and the bonded network's highest frequency.

use crate::body::{Clump, Motion, Particle, NONE};
use crate::bond::Bond;
use crate::material::Material;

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
