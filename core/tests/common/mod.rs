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

/// Sphere radius of [`scene`] (m).
const R: f64 = 1e-3;

/// A bonded, breakable block with loose spheres falling onto it, and with `bodies` two
/// clumps falling too and a floor under it all.
pub fn scene(threads: usize, bodies: bool) -> OwnedWorld {
    let (nx, ny, nz) = (12, 12, 8);
    let loose = 10 * 10 * 4;
    let n = nx * ny * nz + loose + 4;
    let mut w = world(n, 4 * n, WorldConfig { gravity: Vec3::new(0.0, 0.0, -981.0), threads, ..Default::default() });
    let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
    w.set_interaction(m, m, Interaction { restitution: 0.5, static_friction: 0.5, rolling_friction: 0.05, modulus_scale: 1.0 }).unwrap();
    let class = BondClass {
        tensile_strength: 2e6,
        compressive_strength: 2e7,
        shear_strength: 2e6,
        strength_cov: [0.3; 3],
        damping: 0.1,
        ..BondClass::elastic(1e9, 0.3)
    };
    let c = w.add_bond_class(class).unwrap();
    for (i, j, k) in (0..nz).flat_map(|k| (0..ny).flat_map(move |j| (0..nx).map(move |i| (i, j, k)))) {
        let p = Vec3::new(2.0 * R * i as f64, 2.0 * R * j as f64, R + 2.0 * R * k as f64);
        w.add_sphere(SphereDesc::new(p, R, m)).unwrap();
    }
    w.form_bonds(1.05, |_, _| Some(c)).unwrap();
    let top = R + 2.0 * R * nz as f64;
    for q in 0..loose {
        let (i, j, k) = (q % 10, (q / 10) % 10, q / 100);
        let p = Vec3::new(0.5 * R + 2.2 * R * i as f64, 0.7 * R + 2.2 * R * j as f64, top + 0.1 * R + 2.2 * R * k as f64);
        let v = Vec3::new(0.1 * ((q * 7) % 5) as f64 - 0.2, 0.1 * ((q * 3) % 5) as f64 - 0.2, -2.0);
        w.add_sphere(SphereDesc::new(p, R, m).velocity(v).angular_velocity(Vec3::new(0.0, 50.0, 0.0))).unwrap();
    }
    if !bodies {
        return w;
    }
    for (x, y) in [(4.0 * R, 20.0 * R), (18.0 * R, 6.0 * R)] {
        let z = top + 10.0 * R;
        let centres = [Vec3::new(x, y, z), Vec3::new(x + 1.2 * R, y, z + 0.5 * R)];
        let k = w.add_clump(&centres, &[R, R], m, 0, ClumpMass::Density(1000.0), Motion::Free).unwrap();
        w.set_clump_velocity(k, Vec3::new(0.0, 0.0, -3.0), Vec3::new(20.0, 0.0, 0.0)).unwrap();
    }
    let floor = w.add_geometry_body(GeometryBody::at(Vec3::zeros(), m)).unwrap();
    w.add_shape(floor, Shape::Plane { point: Vec3::zeros(), normal: Vec3::z() }).unwrap();
    w
}
