//! The Verlet lists stay complete while geometry moves: a geometry body far away moving
//! fast rebuilds the geometry list every few steps, and two spheres closing slowly must
//! still meet. (Before 2026-12-22 a geometry-only rebuild reset the particles' reference
//! positions under the pair list, so the pairs' half-skin criterion never tripped and the
//! spheres passed through each other.)

mod common;

use common::*;
use maizedem_core::*;

#[test]
fn spheres_meet_while_far_geometry_rebuilds_its_list() {
    let r = 1e-3;
    let u = 1.0; // m/s each, closing at 2 m/s
    let gap = 3e-3; // > the skin (0.5 r), so not in the first pair list
    let mut w = world(2, 0, WorldConfig::default());
    let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
    w.set_interaction(m, m, Interaction { restitution: 0.9, static_friction: 0.0, rolling_friction: 0.0, modulus_scale: 1.0 }).unwrap();
    w.add_sphere(SphereDesc::new(Vec3::zeros(), r, m).velocity(Vec3::new(u, 0.0, 0.0))).unwrap();
    w.add_sphere(SphereDesc::new(Vec3::new(2.0 * r + gap, 0.0, 0.0), r, m).velocity(Vec3::new(-u, 0.0, 0.0))).unwrap();
    let far = w.add_geometry_body(GeometryBody::at(Vec3::new(0.0, 0.0, -1.0), m)).unwrap();
    w.add_shape(far, Shape::Plane { point: Vec3::zeros(), normal: Vec3::z() }).unwrap();
    let dt = 1e-6;
    // 0.3 of the skin (0.5 mm) per step, away from the spheres: a geometry-list rebuild
    // every few steps, while each sphere moves 1 µm per step.
    w.set_body_velocity(far, Vec3::new(0.0, 0.0, -0.3 * 0.5 * r / dt), Vec3::zeros()).unwrap();
    let steps = (gap / (2.0 * u) / dt) as u64 + 1500; // to contact, then through it
    let mut touched = false;
    for _ in 0..steps {
        w.step(dt).unwrap();
        touched |= w.diagnostics().contacts > 0;
    }
    let p = w.particles();
    println!("after {steps} steps: contacts seen {touched}, velocities {:.3} / {:.3} m/s, rebuilds {:?}", p[0].velocity.x, p[1].velocity.x, w.diagnostics().rebuilds);
    assert!(touched, "the spheres never touched");
    assert!(p[0].velocity.x < 0.0 && p[1].velocity.x > 0.0, "the spheres did not bounce: {:.3} / {:.3} m/s", p[0].velocity.x, p[1].velocity.x);
    assert!(p[1].position.x - p[0].position.x > 2.0 * r, "the spheres passed through each other");
}
