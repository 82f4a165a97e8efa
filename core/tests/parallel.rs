//! The step on 1, 2 and 3 threads (feature `parallel`) gives bit-identical worlds: bonds that
//! load, break and turn into contacts, loose spheres and clumps landing on them, a floor.
#![cfg(feature = "parallel")]

mod common;

use common::*;
use maizedem_core::*;

const R: f64 = 1e-3;

/// A bonded, breakable block with loose spheres falling onto it, and with `bodies` two
/// clumps falling too and a floor under it all.
fn scene(threads: usize, bodies: bool) -> OwnedWorld {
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

/// With clumps and geometry the particles are damped in a pass of their own.
#[test]
fn any_thread_count_gives_the_same_bits() {
    same_bits_on_1_2_3_threads(true);
}

/// Without them, in the gather's pass.
#[test]
fn any_thread_count_gives_the_same_bits_without_bodies() {
    same_bits_on_1_2_3_threads(false);
}

fn same_bits_on_1_2_3_threads(bodies: bool) {
    let mut reference = None;
    for threads in [1, 2, 3] {
        let mut w = scene(threads, bodies);
        let dt = timestep::safe_dt(&w.stability_limit(), 0.5);
        let mut broken = 0;
        let mut contacts = 0;
        for _ in 0..1500 {
            w.step(dt).unwrap();
            broken += w.diagnostics().broken_this_step;
            contacts = contacts.max(w.diagnostics().contacts);
        }
        let d = *w.diagnostics();
        let got = (w.state_hash(), d.kinetic_energy.to_bits(), d.bond_energy.to_bits(), d.contact_energy.to_bits(), d.dissipated_energy.to_bits());
        println!("threads {threads}: hash {:016x}, broken {broken}, max contacts {contacts}, {d:?}", got.0);
        assert!(broken > 0 && contacts > 0 && (d.geometry_contacts > 0) == bodies, "the scene must break bonds and touch");
        match reference {
            None => reference = Some(got),
            Some(r) => assert_eq!(got, r, "{threads} threads differ from one"),
        }
    }
}

/// Changing the thread count between steps (as the C ABI and the FMU may) changes nothing.
#[test]
fn switching_threads_mid_run_gives_the_same_bits() {
    let run = |switch: &[usize]| {
        let mut w = scene(1, true);
        let dt = timestep::safe_dt(&w.stability_limit(), 0.5);
        for (k, &threads) in switch.iter().enumerate() {
            w.set_threads(threads).unwrap();
            assert_eq!(w.threads(), threads.max(1), "step block {k}");
            w.step_n(500, dt).unwrap();
        }
        w.state_hash()
    };
    assert_eq!(run(&[2, 1, 3]), run(&[1, 1, 1]));
}
