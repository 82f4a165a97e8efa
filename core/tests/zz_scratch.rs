mod common;
use common::*;
use maizedem_core::*;

#[test]
fn energy_balance_damped_impact() {
    for e in [1.0, 0.5] {
        let r = 5e-3;
        let mut w = world(1, 0, WorldConfig { dt: 5e-8, ..Default::default() });
        let g = w.add_material(material(270e6, 0.35, 1000.0)).unwrap();
        let s = w.add_material(material(200e9, 0.3, 7850.0)).unwrap();
        w.set_interaction(g, s, Interaction { restitution: e, static_friction: 0.5, rolling_friction: 0.0 }).unwrap();
        let b = w.add_geometry_body(GeometryBody::at(Vec3::zeros(), s)).unwrap();
        w.add_shape(b, Shape::Plane { point: Vec3::zeros(), normal: Vec3::z() }).unwrap();
        w.add_sphere(SphereDesc::new(Vec3::new(0.0, 0.0, r + 1e-5), r, g).velocity(Vec3::new(0.0, 0.0, -1.0))).unwrap();
        w.step().unwrap();
        let d = *w.diagnostics();
        let e0 = d.mechanical_energy() + d.dissipated_energy;
        let mut max_dev: f64 = 0.0;
        let mut clamp_dev = 0.0;
        for _ in 0..8000 {
            w.step().unwrap();
            let d = *w.diagnostics();
            let tot = d.mechanical_energy() + d.dissipated_energy;
            max_dev = max_dev.max((tot - e0).abs() / e0);
            clamp_dev = (tot - e0) / e0;
        }
        let d = w.diagnostics();
        println!("e={e}: E0 {e0:.6e} J, KE end {:.6e}, dissipated {:.6e}, final (KE+diss-E0)/E0 {clamp_dev:.3e}, max dev {max_dev:.3e}, vz {}", d.kinetic_energy, d.dissipated_energy, w.particles()[0].velocity.z);
    }
}

#[test]
fn energy_balance_rolling_and_sliding() {
    let r = 5e-3;
    let gv = Vec3::new(9.81 * 0.48, 0.0, -9.81 * 0.877);
    for (mu_r, mu, clump, grav) in [(0.05, 0.9, false, Vec3::new(0.0, 0.0, -9.81)), (0.0, 0.5, true, gv)] {
        let mut w = world(3, 0, WorldConfig { dt: 1e-5, gravity: Vec3::new(0.0, 0.0, -9.81), ..Default::default() });
        let g = w.add_material(material(270e6, 0.35, 1000.0)).unwrap();
        let s = w.add_material(material(200e9, 0.3, 7850.0)).unwrap();
        w.set_interaction(g, s, Interaction { restitution: 0.5, static_friction: mu, rolling_friction: mu_r }).unwrap();
        let b = w.add_geometry_body(GeometryBody::at(Vec3::zeros(), s)).unwrap();
        w.add_shape(b, Shape::Plane { point: Vec3::zeros(), normal: Vec3::z() }).unwrap();
        let mass;
        if clump {
            let c: Vec<Vec3> = (0..3).map(|k| { let a = 2.0 * std::f64::consts::PI * k as f64 / 3.0; Vec3::new(2.0 * r * a.cos(), 2.0 * r * a.sin(), r) }).collect();
            w.add_clump(&c, &[r; 3], g, 0, ClumpMass::Density(1000.0), Motion::Free).unwrap();
            mass = w.clumps()[0].mass;
        } else {
            w.add_sphere(SphereDesc::new(Vec3::new(0.0, 0.0, r), r, g).velocity(Vec3::new(1.0, 0.0, 0.0)).angular_velocity(Vec3::new(0.0, 200.0, 0.0))).unwrap();
            mass = w.particles()[0].mass;
        }
        w.step_n(5000).unwrap();
        w.set_gravity(grav).unwrap();
        let com = |w: &OwnedWorld| if clump { w.clumps()[0].position } else { w.particles()[0].position };
        let tot = |w: &OwnedWorld| { let d = w.diagnostics(); d.mechanical_energy() + d.dissipated_energy - mass * grav.dot(&com(w)) };
        w.step().unwrap();
        let e0 = tot(&w);
        let ke0 = w.diagnostics().kinetic_energy;
        w.step_n(20000).unwrap();
        let d = w.diagnostics();
        println!("clump={clump}: KE {ke0:.4e} -> {:.4e}, dissipated {:.4e}, balance error {:.3e} J (rel to diss {:.2e})", d.kinetic_energy, d.dissipated_energy, tot(&w) - e0, (tot(&w) - e0) / d.dissipated_energy);
    }
}
