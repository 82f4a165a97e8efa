//! Verification (g) energy conservation, (h) determinism, (i) rigid clumps, and the
//! snapshot round trip.

mod common;
use common::*;
use maizedem_core::*;
use std::f64::consts::PI;

const R: f64 = 1e-3;

/// A cubic lattice of n³ touching spheres, bonded face to face by contact-radius overlap
/// (η = 1.05 reaches the 6 face neighbours only), with small deterministic velocities.
fn lattice(n: usize, class: BondClass, seed: u64) -> OwnedWorld {
    let mut w = world(n * n * n + 1, 3 * n * n * n, WorldConfig { seed, ..Default::default() });
    let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
    let c = w.add_bond_class(class).unwrap();
    let mut k = 0u64;
    for ix in 0..n {
        for iy in 0..n {
            for iz in 0..n {
                // Cheap deterministic pseudo-random velocities (mm/s) and spins.
                k = k.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let f = |s: u32| ((k >> s) & 0xffff) as f64 / 65535.0 - 0.5;
                let v = Vec3::new(f(0), f(16), f(32)) * 1e-3;
                let wv = Vec3::new(f(8), f(24), f(40)) * 1.0;
                let x = Vec3::new(ix as f64, iy as f64, iz as f64) * 2.0 * R;
                w.add_sphere(SphereDesc::new(x, R, m).velocity(v).angular_velocity(wv)).unwrap();
            }
        }
    }
    let formed = w.form_bonds(1.05, |_, _| Some(c)).unwrap();
    assert_eq!(formed, 3 * n * n * (n - 1));
    w
}

/// Worst relative deviation of the total energy over 1e5 steps at dt = `factor` × limit,
/// and the range of the bond energy seen.
fn energy_drift(factor: f64) -> (f64, f64, f64) {
    let mut w = lattice(3, BondClass::elastic(1e9, 0.3), 1);
    let dt = timestep::safe_dt(&w.stability_limit(), factor);
    w.step(dt).unwrap();
    let e0 = w.diagnostics().mechanical_energy();
    let (mut worst, mut min_bond, mut max_bond) = (0.0f64, f64::INFINITY, 0.0f64);
    for _ in 0..100_000 {
        w.step(dt).unwrap();
        let d = w.diagnostics();
        worst = worst.max(rel(d.mechanical_energy(), e0));
        min_bond = min_bond.min(d.bond_energy / e0);
        max_bond = max_bond.max(d.bond_energy / e0);
    }
    assert_eq!(w.diagnostics().dissipated_energy, 0.0);
    (worst, min_bond, max_bond)
}

#[test]
fn g_undamped_lattice_conserves_energy() {
    // dt = 0.05 × the stability limit; the error is the integrator's O(dt²) energy
    // oscillation, not a drift: halving dt divides it by ~4.
    let (fine, min_bond, max_bond) = energy_drift(0.05);
    let (coarse, _, _) = energy_drift(0.1);
    println!("lattice 3x3x3, 1e5 steps: worst |ΔE|/E {fine:.2e} at 0.05×limit, {coarse:.2e} at 0.1×limit; bond energy {min_bond:.3}..{max_bond:.3} of E");
    // The lattice really vibrates: energy flows between kinetic and strain.
    assert!(max_bond > 0.1 && max_bond > 2.0 * min_bond);
    assert!(fine < 1e-3);
    assert!(coarse / fine > 3.0 && coarse / fine < 5.0, "second-order error expected");
}

/// A small but complete scenario: a breakable lattice falling on a plane with gravity, run
/// at [`BUSY_DT`].
fn busy_world(seed: u64) -> OwnedWorld {
    let class = BondClass {
        tensile_strength: 2e5,
        shear_strength: 2e5,
        strength_cov: [0.3, 0.0, 0.3],
        damping: 0.2,
        ..BondClass::elastic(1e8, 0.3)
    };
    let mut w = lattice(4, class, seed);
    let steel = w.add_material(material(2e11, 0.3, 7850.0)).unwrap();
    w.set_interaction(0, steel, Interaction { restitution: 0.5, static_friction: 0.5, rolling_friction: 0.01, modulus_scale: 1.0 }).unwrap();
    w.set_interaction(0, 0, Interaction { restitution: 0.3, static_friction: 0.3, rolling_friction: 0.01, modulus_scale: 1.0 }).unwrap();
    let floor = w.add_geometry_body(GeometryBody::at(Vec3::new(0.0, 0.0, -1.2 * R), steel)).unwrap();
    w.add_shape(floor, Shape::Plane { point: Vec3::zeros(), normal: Vec3::z() }).unwrap();
    w.set_gravity(Vec3::new(0.0, 0.0, -9.81e3)).unwrap();
    w
}

/// Time step of the busy world (s).
const BUSY_DT: f64 = 2e-7;

#[test]
fn h_same_seed_same_bits() {
    let run = |seed| {
        let mut w = busy_world(seed);
        let h0 = w.state_hash();
        w.step_n(10_000, BUSY_DT).unwrap();
        (h0, w.state_hash(), *w.diagnostics())
    };
    let (h0, a, d) = run(3);
    let (_, b, _) = run(3);
    let (_, c, _) = run(4);
    println!("hash {a:016x} (again {b:016x}, seed 4: {c:016x}); broken {}, contacts {}", d.broken_total(), d.geometry_contacts);
    assert_eq!(a, b);
    assert_ne!(a, h0, "the state must have evolved");
    assert!(d.geometry_contacts > 0, "the lattice must reach the floor");
    assert!(d.broken_total() > 0, "some bonds must break, so the strength draws matter");
    assert_ne!(a, c, "another seed draws other strengths");
}

#[test]
fn snapshot_round_trip_continues_bit_identically() {
    let mut w = busy_world(5);
    w.step_n(3000, BUSY_DT).unwrap();
    let mut snap = vec![0u8; w.state_size()];
    let used = w.save_state(&mut snap).unwrap();
    assert_eq!(used, snap.len());
    w.step_n(3000, BUSY_DT).unwrap();
    let reference = w.state_hash();
    w.load_state(&snap).unwrap();
    w.step_n(3000, BUSY_DT).unwrap();
    assert_eq!(w.state_hash(), reference);
    // A fresh world of the same structure takes the snapshot too.
    let mut w2 = busy_world(5);
    w2.load_state(&snap).unwrap();
    w2.step_n(3000, BUSY_DT).unwrap();
    assert_eq!(w2.state_hash(), reference);
    // Corrupted or truncated snapshots are refused and leave the world unchanged.
    let before = w2.state_hash();
    let mut bad = snap.clone();
    bad[100] ^= 0x40;
    assert!(matches!(w2.load_state(&bad), Err(Error::BufferMismatch { .. })));
    assert!(matches!(w2.load_state(&snap[..snap.len() / 2]), Err(Error::BufferMismatch { .. })));
    assert!(matches!(w2.save_state(&mut [0u8; 16]), Err(Error::CapacityExceeded { store: Store::State, .. })));
    assert_eq!(w2.state_hash(), before);
}

#[test]
fn i_free_clump_keeps_angular_momentum_and_precesses() {
    let dt = 1e-5;
    let mut w = world(4, 1, WorldConfig::default());
    let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
    // An asymmetric 3-sphere clump (three distinct principal moments).
    let centres = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(3.0 * R, 0.0, 0.0), Vec3::new(0.0, 5.0 * R, 0.0)];
    let radii = [R, 1.2 * R, 0.8 * R];
    let c = w.add_clump(&centres, &radii, m, 0, ClumpMass::Density(1000.0), Motion::Free).unwrap();
    w.set_clump_velocity(c, Vec3::zeros(), Vec3::new(30.0, 5.0, -12.0)).unwrap();
    let l0 = w.clumps()[0].angular_momentum;
    let energy = |cl: &Clump| 0.5 * cl.angular_momentum.dot(&cl.angular_velocity);
    let e0 = energy(&w.clumps()[0]);
    let w0 = w.clumps()[0].angular_velocity;
    let mut worst_e = 0.0f64;
    for _ in 0..10_000 {
        w.step(dt).unwrap();
        worst_e = worst_e.max(rel(energy(&w.clumps()[0]), e0));
    }
    let cl = w.clumps()[0];
    let dl = (cl.angular_momentum - l0).norm() / l0.norm();
    let turn = (cl.angular_velocity - w0).norm() / w0.norm();
    println!("clump: |ΔL|/|L| {dl:e}, worst rotational-energy drift {worst_e:e}, ω changed by {turn:.3} (tumbling)");
    assert!(dl < 1e-6);
    assert!(worst_e < 1e-4);
    assert!(turn > 0.05, "an asymmetric body must tumble: ω must change direction");
    // Members stay rigidly attached: distances between centres unchanged.
    let p = w.particles();
    assert!(rel((p[1].position - p[0].position).norm(), 3.0 * R) < 1e-12);
}

#[test]
fn i_two_sphere_clump_inertia_is_analytic() {
    let mut w = world(4, 1, WorldConfig::default());
    let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
    let rho = 1000.0;
    // Apart: two solid spheres, d = 3R between centres.
    let d = 3.0 * R;
    w.add_clump(&[Vec3::zeros(), Vec3::new(d, 0.0, 0.0)], &[R, R], m, 0, ClumpMass::Density(rho), Motion::Free).unwrap();
    let cl = w.clumps()[0];
    let ms = rho * 4.0 / 3.0 * PI * R.powi(3);
    let i_axial = 2.0 * 0.4 * ms * R * R;
    let i_trans = i_axial + 2.0 * ms * (d / 2.0).powi(2);
    let mut got = [cl.principal_inertia.x, cl.principal_inertia.y, cl.principal_inertia.z];
    got.sort_by(|a, b| a.partial_cmp(b).unwrap());
    println!("two spheres apart: inertia {got:?}, analytic [{i_axial:e}, {i_trans:e}, {i_trans:e}]");
    assert!(rel(cl.mass, 2.0 * ms) < 1e-12);
    assert!(rel(got[0], i_axial) < 1e-12 && rel(got[1], i_trans) < 1e-12 && rel(got[2], i_trans) < 1e-12);
    // Overlapping (d = R): the union is two spheres minus a lens; compare the volume.
    w.add_clump(&[Vec3::new(0.0, 0.1, 0.0), Vec3::new(R, 0.1, 0.0)], &[R, R], m, 0, ClumpMass::Density(rho), Motion::Free).unwrap();
    let cl = w.clumps()[1];
    let h = R - 0.5 * R; // lens cap height of each sphere
    let lens = 2.0 * PI * h * h * (3.0 * R - h) / 3.0;
    let union = 2.0 * 4.0 / 3.0 * PI * R.powi(3) - lens;
    println!("overlapping: mass {:e} kg, analytic {:e} kg", cl.mass, rho * union);
    assert!(rel(cl.mass, rho * union) < 5e-3);
    // Centre of mass midway, on the line of centres.
    assert!((cl.position - Vec3::new(0.5 * R, 0.1, 0.0)).norm() < 1e-3 * R);
}

/// A free clump of `n` touching spheres in a row, with the members listed in `bonded` each
/// bonded to a fixed sphere below it, set moving at 0.1 mm/s and stepped 20 000 times at
/// `factor` of the reported bond stability limit (symplectic Euler, no damping). Returns the
/// limit and the largest kinetic energy over the initial one (∞ if a step failed).
fn bonded_clump(n: usize, bonded: &[usize], factor: f64) -> (f64, f64) {
    let mut w = world(2 * n, n, WorldConfig { gravity: Vec3::zeros(), ..Default::default() });
    let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
    let c = w.add_bond_class(BondClass::elastic(1e8, 0.3)).unwrap();
    let centres: Vec<Vec3> = (0..n).map(|k| Vec3::new(2.0 * R * k as f64, 0.0, 0.0)).collect();
    w.add_clump(&centres, &vec![R; n], m, 0, ClumpMass::Density(1000.0), Motion::Free).unwrap();
    for &k in bonded {
        w.add_sphere(SphereDesc::new(centres[k] - Vec3::new(0.0, 0.0, 2.0 * R), R, m).motion(Motion::Fixed)).unwrap();
    }
    let list: Vec<(u32, u32, u16)> = bonded.iter().enumerate().map(|(q, &k)| (k as u32, (n + q) as u32, c)).collect();
    w.add_bonds(&list).unwrap();
    w.set_clump_velocity(0, Vec3::new(0.0, 0.0, 1e-4), Vec3::zeros()).unwrap();
    let limit = w.stability_limit().bond;
    let dt = factor * limit;
    w.step(dt).unwrap();
    let ke0 = w.diagnostics().kinetic_energy;
    let mut worst = 0.0f64;
    for _ in 0..20_000 {
        if w.step(dt).is_err() {
            return (limit, f64::INFINITY);
        }
        worst = worst.max(w.diagnostics().kinetic_energy);
    }
    (limit, worst / ke0)
}

/// The bonds of all members of a clump load one rigid body: in parallel they stiffen it N
/// times, and a bond off the centre of mass also turns it. The reported limit must count
/// both, so that 0.9 of it is stable (measured before: 0.9 of the old limit diverged for
/// N = 2, 4, 10 and for a 3-, 5- or 9-sphere row bonded at one end). Undamped and elastic,
/// the kinetic energy stays at its start level up to the spring's exchange with it.
#[test]
fn i3_a_clump_bonded_at_several_members_is_stable_at_its_limit() {
    let single = bonded_clump(1, &[0], 0.9);
    assert!(single.1 < 2.0, "one member: {single:?}");
    for n in [2usize, 4, 10] {
        let all: Vec<usize> = (0..n).collect();
        let (limit, growth) = bonded_clump(n, &all, 0.9);
        assert!(growth < 2.0, "{n} members bonded: kinetic energy grew {growth}× at 0.9 × {limit:e} s");
        // N bonds in parallel on N times the mass: the limit cannot exceed one member's.
        assert!(limit <= single.0 * (1.0 + 1e-12), "{n} members: limit {limit:e} above one member's {:e}", single.0);
    }
    for n in [3usize, 5, 9] {
        let (limit, growth) = bonded_clump(n, &[n - 1], 0.9);
        assert!(growth < 2.0, "{n}-sphere row bonded at its end: kinetic energy grew {growth}× at 0.9 × {limit:e} s");
    }
}

/// A fixed particle or clump stays at rest: setting a velocity on it is refused (it would
/// reach its contacts' damping and friction for a step before the integrator zeroes it).
#[test]
fn fixed_bodies_refuse_a_velocity() {
    let mut w = world(3, 0, WorldConfig::default());
    let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
    let p = w.add_sphere(SphereDesc::new(Vec3::zeros(), R, m).motion(Motion::Fixed)).unwrap();
    let (x, q) = (Vec3::new(0.0, 0.0, 1e-3), w.particles()[p as usize].orientation);
    assert!(w.set_particle_kinematics(p, x, q, Vec3::new(1.0, 0.0, 0.0), Vec3::zeros()).is_err());
    assert!(w.set_particle_kinematics(p, x, q, Vec3::zeros(), Vec3::new(0.0, 0.0, 1.0)).is_err());
    assert_eq!(w.particles()[p as usize].position, Vec3::zeros(), "a refused call changed the pose");
    w.set_particle_kinematics(p, x, q, Vec3::zeros(), Vec3::zeros()).unwrap();
    assert_eq!(w.particles()[p as usize].position, x);
    let c = w.add_clump(&[Vec3::new(0.1, 0.0, 0.0), Vec3::new(0.1 + 1.5 * R, 0.0, 0.0)], &[R, R], m, 0, ClumpMass::Density(1000.0), Motion::Fixed).unwrap();
    assert!(w.set_clump_velocity(c, Vec3::new(0.0, 1.0, 0.0), Vec3::zeros()).is_err());
    w.set_clump_velocity(c, Vec3::zeros(), Vec3::zeros()).unwrap();
    assert!(w.particles().iter().all(|p| p.velocity == Vec3::zeros()));
}
