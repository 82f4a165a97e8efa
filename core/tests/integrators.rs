//! Integrators against their exact discrete solutions, density scaling, caller-provided
//! (borrowed) storage, and VTK output.

mod common;
use common::*;
use maizedem_core::*;

const R: f64 = 1e-3;

/// A single free sphere under gravity: after n steps the discrete schemes give exactly
/// explicit Euler  z_n = z0 − g dt² n(n−1)/2,   symplectic Euler  z_n = z0 − g dt² n(n+1)/2.
#[test]
fn free_fall_matches_the_discrete_solution_of_each_scheme() {
    let g = 9.81;
    let dt = 1e-5;
    let n = 1000u64;
    for (scheme, expected) in [
        (Integrator::ExplicitEuler, -g * dt * dt * (n * (n - 1)) as f64 / 2.0),
        (Integrator::SymplecticEuler, -g * dt * dt * (n * (n + 1)) as f64 / 2.0),
    ] {
        let mut w = world(1, 1, WorldConfig { integrator: scheme, gravity: Vec3::new(0.0, 0.0, -g), ..Default::default() });
        let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
        w.add_sphere(SphereDesc::new(Vec3::zeros(), R, m)).unwrap();
        w.step_n(n, dt).unwrap();
        let z = w.particles()[0].position.z;
        println!("{scheme:?}: z = {z:e} m, discrete solution {expected:e} m");
        assert!(rel(z, expected) < 1e-10);
    }
}

/// Density scaling multiplies inertia, not weight: the period of a bonded pair grows by
/// √s while the static stretch under gravity is unchanged, and the stability limit grows by √s.
#[test]
fn density_scaling_slows_dynamics_but_keeps_statics() {
    let measure = |s: f64| {
        let mut w = world(2, 1, WorldConfig { density_scale: s, gravity: Vec3::new(0.0, 0.0, -9.81e3), ..Default::default() });
        let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
        let c = w.add_bond_class(BondClass::elastic(1e8, 0.3)).unwrap();
        w.add_sphere(SphereDesc::new(Vec3::zeros(), R, m).motion(Motion::Fixed)).unwrap();
        w.add_sphere(SphereDesc::new(Vec3::new(0.0, 0.0, -2.0 * R), R, m)).unwrap();
        w.add_bonds(&[(0, 1, c)]).unwrap();
        let limit = w.stability_limit().bond;
        let dt = limit / 40.0;
        // Undamped axial oscillation about the static stretch: time the first return to the start.
        let mut z_min = 0.0f64;
        let mut t_min = 0.0;
        let mut steps = 0;
        while steps < 200_000 {
            w.step(dt).unwrap();
            steps += 1;
            let z = w.particles()[1].position.z + 2.0 * R;
            if z < z_min {
                z_min = z;
                t_min = steps as f64 * dt;
            }
            if z > 0.5 * z_min && z_min < 0.0 && steps as f64 * dt > 1.2 * t_min {
                break;
            }
        }
        // Half period = time to the lowest point; static stretch = half the amplitude.
        (2.0 * t_min, -0.5 * z_min, limit)
    };
    let (p1, s1, l1) = measure(1.0);
    let (p100, s100, l100) = measure(100.0);
    println!("s = 1: period {p1:e} s, static stretch {s1:e} m; s = 100: period {p100:e} s, stretch {s100:e} m");
    assert!(rel(p100 / p1, 10.0) < 0.02, "period ratio {}", p100 / p1);
    assert!(rel(s100, s1) < 0.01);
    assert!(rel(l100 / l1, 10.0) < 1e-9);
}

/// A world in caller-provided slices (the no_std way): same answer as owned buffers.
#[test]
fn borrowed_storage_runs_like_owned() {
    let mut particles = [Particle::EMPTY; 4];
    let mut refs = [Vec3::zeros(); 4];
    let mut scratch = [[0.0; 2]; 4];
    let mut starts = [0u32; 65];
    let mut entries = [0u32; 4];
    let mut cells = [[0i32; 3]; 4];
    let mut clumps: [Clump; 0] = [];
    let mut bonds = [Bond::EMPTY; 3];
    let mut order = [0u32; 3];
    let mut pairs = [maizedem_core::contact::Pair::EMPTY; 16];
    let mut pairs2 = [maizedem_core::contact::Pair::EMPTY; 16];
    let mut walls = [maizedem_core::contact::WallPair::EMPTY; 8];
    let mut walls2 = [maizedem_core::contact::WallPair::EMPTY; 8];
    let mut bodies = [GeometryBody::EMPTY; 1];
    let mut shapes = [maizedem_core::geometry::ShapeEntry::EMPTY; 1];
    let buffers: WorldBuffers<Borrowed> = WorldBuffers {
        particles: &mut particles,
        reference_positions: &mut refs,
        particle_scratch: &mut scratch,
        cell_starts: &mut starts,
        cell_entries: &mut entries,
        cell_coords: &mut cells,
        clumps: &mut clumps,
        bonds: &mut bonds,
        bond_order: &mut order,
        pairs: &mut pairs,
        pairs_scratch: &mut pairs2,
        wall_pairs: &mut walls,
        wall_pairs_scratch: &mut walls2,
        geometry_bodies: &mut bodies,
        shapes: &mut shapes,
        // The gather buffers sized (they serve only with the feature `parallel`).
        bond_loads: &mut [maizedem_core::gather::BondLoad::EMPTY; 3],
        pair_loads: &mut [maizedem_core::gather::PairLoad::EMPTY; 16],
        bond_rows: &mut [0u32; 5],
        bond_entries: &mut [0u32; 6],
        pair_rows: &mut [0u32; 5],
        pair_entries: &mut [0u32; 32],
    };
    let mut b = World::new(buffers, WorldConfig::default()).unwrap();
    let mut o = world(4, 3, WorldConfig::default());
    fn fill<S: Storage>(w: &mut World<S>) -> u32 {
        let m = w.add_material(Material { youngs_modulus: 1e8, poisson_ratio: 0.3, density: 1000.0 }).unwrap();
        let c = w.add_bond_class(BondClass { damping: 0.3, ..BondClass::elastic(1e9, 0.3) }).unwrap();
        for k in 0..4 {
            w.add_sphere(SphereDesc::new(Vec3::new(2.0 * R * k as f64, 0.0, 0.0), R, m)).unwrap();
        }
        w.form_bonds(1.05, |_, _| Some(c)).unwrap();
        let floor = w.add_geometry_body(GeometryBody::at(Vec3::new(0.0, 0.0, -1.01 * R), m)).unwrap();
        w.add_shape(floor, Shape::Plane { point: Vec3::zeros(), normal: Vec3::z() }).unwrap();
        w.set_gravity(Vec3::new(0.0, 0.0, -9.81e3)).unwrap();
        let dt = 1e-7;
        let mut touched = 0;
        for _ in 0..5000 {
            w.step(dt).unwrap();
            touched = touched.max(w.diagnostics().geometry_contacts);
        }
        touched
    }
    let touched = fill(&mut b);
    fill(&mut o);
    println!("borrowed hash {:016x}, owned {:016x}, bonds {}", b.state_hash(), o.state_hash(), b.bonds().len());
    assert_eq!(b.bonds().len(), 3);
    assert_eq!(b.state_hash(), o.state_hash());
    assert!(touched > 0, "the chain must reach the floor");
    // Too short a scratch buffer is refused at creation.
    let mut p2 = [Particle::EMPTY; 4];
    let mut r2 = [Vec3::zeros(); 3];
    let bad: WorldBuffers<Borrowed> = WorldBuffers {
        particles: &mut p2,
        reference_positions: &mut r2,
        particle_scratch: &mut [[0.0; 2]; 4],
        cell_starts: &mut [0u32; 65],
        cell_entries: &mut [0u32; 4],
        cell_coords: &mut [[0i32; 3]; 4],
        clumps: &mut [],
        bonds: &mut [],
        bond_order: &mut [],
        pairs: &mut [],
        pairs_scratch: &mut [],
        wall_pairs: &mut [],
        wall_pairs_scratch: &mut [],
        geometry_bodies: &mut [],
        shapes: &mut [],
        bond_loads: &mut [],
        pair_loads: &mut [],
        bond_rows: &mut [],
        bond_entries: &mut [],
        pair_rows: &mut [],
        pair_entries: &mut [],
    };
    assert!(matches!(World::new(bad, WorldConfig::default()), Err(Error::BufferMismatch { .. })));
}

#[test]
fn vtk_files_describe_particles_and_bonds() {
    let mut w = world(3, 2, WorldConfig::default());
    let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
    let c = w.add_bond_class(BondClass::elastic(1e9, 0.3)).unwrap();
    chain(&mut w, 3, R, m, c);
    w.set_external_load(2, Vec3::new(0.0, -1e-3, 0.0), Vec3::zeros()).unwrap();
    w.step_n(10, 1e-7).unwrap();
    let dir = std::env::temp_dir().join(format!("maizedem-vtk-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let stem = dir.join("chain");
    maizedem_core::vtk::write_files(&w, &stem).unwrap();
    let parts = std::fs::read_to_string(dir.join("chain_particles.vtk")).unwrap();
    let bonds = std::fs::read_to_string(dir.join("chain_bonds.vtk")).unwrap();
    assert!(parts.starts_with("# vtk DataFile Version 3.0"));
    assert!(parts.contains("POINTS 3 double") && parts.contains("VERTICES 3 6") && parts.contains("VECTORS velocity double"));
    assert!(bonds.contains("LINES 2 6") && bonds.contains("2 0 1") && bonds.contains("2 1 2") && bonds.contains("SCALARS axial_force double 1"));
    // One value per particle / bond in each data block.
    let radius_block: Vec<&str> = parts.split("SCALARS radius double 1\nLOOKUP_TABLE default\n").nth(1).unwrap().lines().take(3).collect();
    assert!(radius_block.iter().all(|l| (l.parse::<f64>().unwrap() - R).abs() < 1e-15));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Forward Euler is unstable for an undamped bond at any dt: the limit says so (zero), and
/// with damping ι it is ι/π of the symplectic limit — and stepping at that limit stays bounded.
#[test]
fn explicit_euler_needs_bond_damping() {
    let make = |iota: f64, scheme: Integrator| {
        let mut w = world(3, 2, WorldConfig { integrator: scheme, ..Default::default() });
        let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
        let c = w.add_bond_class(BondClass { damping: iota, ..BondClass::elastic(1e9, 0.3) }).unwrap();
        chain(&mut w, 3, R, m, c);
        w.set_external_load(2, Vec3::new(0.1, -0.1, 0.0), Vec3::zeros()).unwrap();
        w
    };
    let symplectic = make(0.5, Integrator::SymplecticEuler).stability_limit().bond;
    let damped = make(0.5, Integrator::ExplicitEuler).stability_limit().bond;
    let undamped = make(0.0, Integrator::ExplicitEuler).stability_limit().bond;
    println!("bond limits: symplectic {symplectic:e} s, explicit Euler ι = 0.5 {damped:e} s, ι = 0 {undamped:e} s");
    assert!(rel(damped, symplectic * 0.5 / std::f64::consts::PI) < 1e-12);
    assert_eq!(undamped, 0.0);
    let mut w = make(0.5, Integrator::ExplicitEuler);
    w.step_n(20_000, damped).unwrap();
    let tip = w.particles()[2].position;
    assert!(tip.norm() < 1.0, "diverged: {tip:?}");
    let mut w = make(0.0, Integrator::ExplicitEuler);
    assert!(matches!(w.step(1e-9), Err(Error::UnstableTimeStep { .. })));
}
