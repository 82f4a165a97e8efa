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

/// Translational mass and rotational inertia that a particle's bonds act on (scaled).
/// Infinite for held particles (they do not respond).
#[inline]
fn effective(p: &Particle, clumps: &[Clump], s: f64) -> (f64, f64) {
    match p.motion {
        Motion::Fixed | Motion::Prescribed => (f64::INFINITY, f64::INFINITY),
        Motion::ClumpMember if p.clump != NONE => {
            let c = &clumps[p.clump as usize];
            if c.motion != Motion::Free {
                return (f64::INFINITY, f64::INFINITY);
            }
            let imin = c.principal_inertia.x.min(c.principal_inertia.y).min(c.principal_inertia.z);
            (s * c.mass, s * imin)
        }
        _ => (s * p.mass, s * p.inertia),
    }
}

/// Stability limit of the bonded network (s): 2 / ω_max with ω_max² bounded by the
/// block-Gershgorin theorem on M^{-1/2} K M^{-1/2} (each 3×3 block by its spectral norm),
/// a rigorous upper bound of the linearised system's highest eigenvalue. `scratch` holds
/// two row sums per particle. Returns infinity without bonds.
pub fn bond_stability_limit(particles: &[Particle], clumps: &[Clump], bonds: &[Bond], s: f64, scratch: &mut [[f64; 2]]) -> f64 {
    for r in scratch.iter_mut().take(particles.len()) {
        *r = [0.0; 2];
    }
    for b in bonds.iter().filter(|b| b.is_intact()) {
        let (ia, ib) = (b.a as usize, b.b as usize);
        let (ma, ja) = effective(&particles[ia], clumps, s);
        let (mb, jb) = effective(&particles[ib], clumps, s);
        let (kt, k3, kr_own, kr_other) = b.stiffness.max_components();
        let add = |scr: &mut [f64; 2], m: f64, j: f64, mo: f64, jo: f64| {
            if m.is_finite() {
                scr[0] += kt / m + kt / libm::sqrt(m * mo) + k3 / libm::sqrt(m * j) + k3 / libm::sqrt(m * jo);
                scr[1] += kr_own / j + kr_other / libm::sqrt(j * jo) + k3 / libm::sqrt(j * m) + k3 / libm::sqrt(j * mo);
            }
        };
        add(&mut scratch[ia], ma, ja, mb, jb);
        add(&mut scratch[ib], mb, jb, ma, ja);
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
