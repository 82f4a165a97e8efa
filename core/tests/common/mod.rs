//! Shared set-up for the verification tests.
#![allow(dead_code)]

use maizedem_core::*;

pub type OwnedWorld = World<Owned>;

/// A world with room for `n` particles and `b` bonds (and generous contact lists).
pub fn world(n: usize, b: usize, config: WorldConfig) -> OwnedWorld {
    let cap = Capacity {
        particles: n,
        clumps: 4,
        bonds: b.max(1),
        contacts: 16 * n + 16,
        geometry_contacts: 8 * n + 8,
        geometry_bodies: 4,
        shapes: 16,
    };
    World::new(WorldBuffers::with_capacity(&cap), config).expect("world")
}

pub fn material(e: f64, nu: f64, rho: f64) -> Material {
    Material { youngs_modulus: e, poisson_ratio: nu, density: rho }
}

/// Relative error |a − b| / |b|.
pub fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// A straight chain of `n` touching spheres of radius `r` along +x from the origin,
/// bonded neighbour to neighbour with class `class`; the first is Fixed.
pub fn chain(w: &mut OwnedWorld, n: usize, r: f64, mat: u16, class: u16) {
    for k in 0..n {
        let motion = if k == 0 { Motion::Fixed } else { Motion::Free };
        w.add_sphere(SphereDesc::new(Vec3::new(2.0 * r * k as f64, 0.0, 0.0), r, mat).motion(motion)).unwrap();
    }
    let list: Vec<(u32, u32, u16)> = (0..n as u32 - 1).map(|k| (k, k + 1, class)).collect();
    w.add_bonds(&list).unwrap();
}

/// Step by `dt` until the kinetic energy stays below `ke_tol` (checked every 1000 steps) or `max` steps.
pub fn settle(w: &mut OwnedWorld, dt: f64, ke_tol: f64, max: u64) -> u64 {
    let mut n = 0;
    while n < max {
        w.step_n(1000, dt).unwrap();
        n += 1000;
        if w.diagnostics().kinetic_energy < ke_tol {
            break;
        }
    }
    n
}
