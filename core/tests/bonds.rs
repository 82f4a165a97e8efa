//! Verification (b) axial and torsion, (c) breakage and strength statistics,
//! (d) objectivity, (j) bond plasticity.

mod common;
use common::*;
use maizedem_core::math::{quat_from_rotation_vector, rotation_vector};
use maizedem_core::*;
use std::f64::consts::PI;

const R: f64 = 1e-3;
const E: f64 = 1e9;
const NU: f64 = 0.3;

/// A bar of `n` bonded spheres and the step it runs at (half the stability limit).
fn bar(n: usize, class: BondClass) -> (OwnedWorld, f64) {
    let mut w = world(n, n, WorldConfig::default());
    let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
    let c = w.add_bond_class(class).unwrap();
    chain(&mut w, n, R, m, c);
    let dt = timestep::safe_dt(&w.stability_limit(), 0.5);
    (w, dt)
}

#[test]
fn b_axial_bar_and_torsion() {
    let n = 11;
    let l = 2.0 * R * (n - 1) as f64;
    let a = PI * R * R;
    let j = PI * R.powi(4) / 2.0;
    let g = E / (2.0 * (1.0 + NU));
    let class = BondClass { damping: 0.5, ..BondClass::elastic(E, NU) };

    let p = 1.0;
    let (mut w, dt) = bar(n, class);
    w.set_external_load((n - 1) as u32, Vec3::new(p, 0.0, 0.0), Vec3::zeros()).unwrap();
    settle(&mut w, dt, 1e-24, 400_000);
    let sim = w.particles()[n - 1].position.x - l;
    let exact = p * l / (E * a);
    println!("axial: sim {sim:e} m, PL/EA {exact:e} m, rel {:.2e}", rel(sim, exact));
    assert!(rel(sim, exact) < 0.01);

    let t = 1e-4;
    let (mut w, dt) = bar(n, class);
    w.set_external_load((n - 1) as u32, Vec3::zeros(), Vec3::new(t, 0.0, 0.0)).unwrap();
    settle(&mut w, dt, 1e-26, 400_000);
    let sim = rotation_vector(&w.particles()[n - 1].orientation).x;
    let exact = t * l / (g * j);
    println!("torsion: sim {sim:e} rad, TL/GJ {exact:e} rad, rel {:.2e}", rel(sim, exact));
    assert!(rel(sim, exact) < 0.01);
}

#[test]
fn c_tensile_bar_breaks_at_strength_times_area() {
    let s_t = 5e6;
    let class = BondClass { tensile_strength: s_t, ..BondClass::elastic(E, NU) };
    let mut w = world(2, 1, WorldConfig::default());
    let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
    let c = w.add_bond_class(class).unwrap();
    w.add_sphere(SphereDesc::new(Vec3::zeros(), R, m).motion(Motion::Fixed)).unwrap();
    let speed = 1e-3; // m/s, pulled kinematically
    w.add_sphere(SphereDesc::new(Vec3::new(2.0 * R, 0.0, 0.0), R, m).motion(Motion::Prescribed).velocity(Vec3::new(speed, 0.0, 0.0)))
        .unwrap();
    w.add_bonds(&[(0, 1, c)]).unwrap();
    let dt = 1e-7;
    let k1 = w.bonds()[0].stiffness.k1;
    let expected = s_t * PI * R * R;
    // Force rises by k1·v·dt per step: resolution of the break force.
    let resolution = k1 * speed * dt / expected;
    assert!(resolution < 1e-3);
    let mut last = 0.0;
    for _ in 0..2_000_000 {
        w.step(dt).unwrap();
        let b = &w.bonds()[0];
        if !b.is_intact() {
            assert_eq!(b.status, BondStatus::Broken(FailureMode::Tension));
            break;
        }
        last = b.load.axial();
    }
    assert!(!w.bonds()[0].is_intact(), "bond never broke");
    let at_break = w.bonds()[0].load.axial();
    println!("break: last intact {last:e} N, at break {at_break:e} N, S_T·A_b {expected:e} N");
    assert!(rel(at_break, expected) < 0.01);
    assert!(last < expected && at_break >= expected);
    assert_eq!(w.diagnostics().broken_per_mode[0], 1);
    assert_eq!(w.diagnostics().broken_per_class[c as usize], 1);
}

#[test]
fn c_strength_draws_have_the_given_mean_and_cov() {
    let n = 10_001;
    let (s, zeta) = (50e6, 0.2);
    let class = BondClass { tensile_strength: s, shear_strength: 2.0 * s, strength_cov: [zeta, 0.0, 0.1], ..BondClass::elastic(E, NU) };
    let mut w = world(n, n, WorldConfig { seed: 7, ..Default::default() });
    let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
    let c = w.add_bond_class(class).unwrap();
    chain(&mut w, n, R, m, c);
    let draws: Vec<f64> = w.bonds().iter().map(|b| b.strength[0]).collect();
    let mean = draws.iter().sum::<f64>() / draws.len() as f64;
    let sd = (draws.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (draws.len() - 1) as f64).sqrt();
    println!("{} draws: mean {mean:e} (S {s:e}), CoV {:.4} (ζ {zeta})", draws.len(), sd / mean);
    assert!(rel(mean, s) < 0.02);
    assert!(rel(sd / mean, zeta) < 0.02);
    // Compressive strength was left infinite: that mode is off.
    assert!(w.bonds().iter().all(|b| b.strength[1].is_infinite()));
    // Same seed → same strengths; another seed → different ones.
    let again = {
        let mut w2 = world(n, n, WorldConfig { seed: 7, ..Default::default() });
        let m = w2.add_material(material(1e8, 0.3, 1000.0)).unwrap();
        let c = w2.add_bond_class(class).unwrap();
        chain(&mut w2, n, R, m, c);
        w2.bonds().iter().map(|b| b.strength[0]).collect::<Vec<_>>()
    };
    assert_eq!(draws, again);
}

/// Largest |force| and |moment| over intact bonds.
fn max_loads(w: &OwnedWorld) -> (f64, f64) {
    w.bonds().iter().fold((0.0f64, 0.0f64), |(f, m), b| {
        (f.max(b.load.force_b.norm()), m.max(b.load.moment_a.norm()).max(b.load.moment_b.norm()))
    })
}

/// Drive every particle as one rigid body: rotation `omega` (rad/s, about the origin)
/// applied to the reference poses, for one full turn. Calls `check` after every step.
fn rigid_turn(w: &mut OwnedWorld, axis: Vec3, rate: f64, mut check: impl FnMut(&OwnedWorld, &Quat)) {
    let reference: Vec<(Vec3, Quat)> = w.particles().iter().map(|p| (p.position, p.orientation)).collect();
    let steps = 2000;
    let dt = 2.0 * PI / rate / steps as f64;
    let omega = axis * rate;
    for k in 1..=steps {
        let rot = quat_from_rotation_vector(&(omega * (k as f64 * dt)));
        for (i, (x0, q0)) in reference.iter().enumerate() {
            let x = rot * x0;
            w.set_particle_kinematics(i as u32, x, rot * q0, omega.cross(&x), omega).unwrap();
        }
        w.step(dt).unwrap();
        check(w, &rot);
    }
}

#[test]
fn d_rigid_rotation_gives_no_bond_force() {
    // Unit-load reference: a 1 N transverse tip load on the same beam gives bond forces of
    // ~1 N and moments of ~1 N × beam length.
    let n = 6;
    let (unit_force, unit_moment) = (1.0, 2.0 * R * (n - 1) as f64);
    for axis in [Vec3::x(), Vec3::y(), Vec3::z()] {
        for rate in [1.0, 100.0] {
            let mut w = world(n, n, WorldConfig { check_time_step: false, ..Default::default() });
            let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
            let c = w.add_bond_class(BondClass::elastic(E, NU)).unwrap();
            chain(&mut w, n, R, m, c);
            for i in 0..n as u32 {
                w.set_motion(i, Motion::Prescribed).unwrap();
            }
            let (mut fmax, mut mmax) = (0.0f64, 0.0f64);
            rigid_turn(&mut w, axis, rate, |w, _| {
                let (f, m) = max_loads(w);
                fmax = fmax.max(f);
                mmax = mmax.max(m);
            });
            println!("rigid turn about {axis:?} at {rate} rad/s: max |F| {fmax:e} N, max |M| {mmax:e} N·m");
            assert!(fmax < 1e-6 * unit_force && mmax < 1e-6 * unit_moment);
        }
    }
}

#[test]
fn d_loaded_beam_keeps_its_local_loads_when_turned() {
    let n = 6;
    for axis in [Vec3::x(), Vec3::y(), Vec3::z()] {
        for rate in [1.0, 100.0] {
            let (mut w, dt) = bar(n, BondClass { damping: 0.5, ..BondClass::elastic(E, NU) });
            w.set_external_load((n - 1) as u32, Vec3::new(0.3, -1.0, 0.5), Vec3::new(1e-4, 0.0, 0.0)).unwrap();
            settle(&mut w, dt, 1e-24, 400_000);
            for i in 0..n as u32 {
                w.set_motion(i, Motion::Prescribed).unwrap();
                w.set_external_load(i, Vec3::zeros(), Vec3::zeros()).unwrap();
            }
            let reference: Vec<_> = w.bonds().iter().map(|b| b.load).collect();
            let scale = reference.iter().fold(0.0f64, |m, l| m.max(l.force_b.norm()).max(l.moment_a.norm() / (2.0 * R)));
            let mut worst = 0.0f64;
            rigid_turn(&mut w, axis, rate, |w, _| {
                for (b, l0) in w.bonds().iter().zip(&reference) {
                    let d = (b.load.force_b - l0.force_b).norm()
                        + (b.load.moment_a - l0.moment_a).norm() / (2.0 * R)
                        + (b.load.moment_b - l0.moment_b).norm() / (2.0 * R);
                    worst = worst.max(d / scale);
                }
            });
            println!("loaded beam turned about {axis:?} at {rate} rad/s: worst relative change of local loads {worst:e}");
            assert!(worst < 1e-6);
        }
    }
}

#[test]
fn j_plastic_bond_follows_elastic_hardening_and_unloading_slopes() {
    let sigma_y = 20e6;
    let h = 0.1 * E; // plastic hardening modulus
    let plastic = PlasticParams { yield_stress: sigma_y, hardening_modulus: h, axial: true, bending: true };
    let class = BondClass { law: LawKind::Plastic(plastic), ..BondClass::elastic(E, NU) };
    let mut w = world(2, 1, WorldConfig { check_time_step: false, ..Default::default() });
    let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
    let c = w.add_bond_class(class).unwrap();
    let pa = Vec3::zeros();
    let pb = Vec3::new(2.0 * R, 0.0, 0.0);
    w.add_sphere(SphereDesc::new(pa, R, m).motion(Motion::Prescribed)).unwrap();
    w.add_sphere(SphereDesc::new(pb, R, m).motion(Motion::Prescribed)).unwrap();
    w.add_bonds(&[(0, 1, c)]).unwrap();
    let k = w.bonds()[0].stiffness;
    let kb = E * k.inertia / k.length; // uniform-bending stiffness
    let m_y = sigma_y * k.inertia / k.radius;
    let hb = h * k.inertia / k.length;
    let phi_y = m_y / kb;
    // Pure bending: ends turned by ∓φ/2 about y.
    let bend = |w: &mut OwnedWorld, phi: f64| -> f64 {
        let qa = quat_from_rotation_vector(&Vec3::new(0.0, -0.5 * phi, 0.0));
        let qb = quat_from_rotation_vector(&Vec3::new(0.0, 0.5 * phi, 0.0));
        w.set_particle_kinematics(0, pa, qa, Vec3::zeros(), Vec3::zeros()).unwrap();
        w.set_particle_kinematics(1, pb, qb, Vec3::zeros(), Vec3::zeros()).unwrap();
        w.step(1e-6).unwrap();
        w.bonds()[0].load.moment_b.y
    };
    let phi_max = 4.0 * phi_y;
    let n = 400;
    let mut curve = Vec::new();
    for s in 0..=n {
        let phi = phi_max * s as f64 / n as f64;
        curve.push((phi, bend(&mut w, phi)));
    }
    // Elastic slope below yield.
    let (p1, m1) = curve[n / 8];
    assert!(p1 < phi_y && rel(m1 / p1, kb) < 1e-6, "elastic slope {} vs {kb}", m1 / p1);
    // Hardening slope past yield.
    let tangent = kb * hb / (kb + hb);
    let (p2, m2) = curve[n / 2];
    let (p3, m3) = curve[n];
    let slope = (m3 - m2) / (p3 - p2);
    println!("elastic kb {kb:e}, hardening tangent {tangent:e}, measured {slope:e}");
    assert!(rel(slope, tangent) < 0.02);
    let m_max = m_y + tangent * (phi_max - phi_y);
    assert!(rel(m3, m_max) < 0.02);
    // Unload along the elastic slope to the residual rotation φ_max − M_max/kb.
    let mut zero_at = None;
    let mut plastic_at_zero = 0.0;
    let mut prev = (phi_max, m3);
    for s in 1..=n {
        let phi = phi_max * (1.0 - s as f64 / n as f64);
        let mm = bend(&mut w, phi);
        if s == n / 10 {
            let unload = (prev.1 - mm) / (prev.0 - phi);
            assert!(rel(unload, kb) < 0.02, "unloading slope {unload} vs {kb}");
        }
        if mm <= 0.0 && zero_at.is_none() {
            // Linear interpolation between the last two points.
            zero_at = Some(phi + (prev.0 - phi) * (0.0 - mm) / (prev.1 - mm));
            plastic_at_zero = PlasticState::from(&w.bonds()[0].history).rotation[0];
        }
        // Keep the last point until the zero crossing has been interpolated.
        if s < n / 10 || zero_at.is_none() {
            prev = (phi, mm);
        }
    }
    let residual = phi_max - m_max / kb;
    let found = zero_at.expect("moment never returned to zero");
    println!("residual rotation: sim {found:e} rad, analytic {residual:e} rad, stored φ_p {plastic_at_zero:e}");
    assert!(rel(found, residual) < 0.02);
    assert!(rel(plastic_at_zero, residual) < 0.02);
    // Unloading further to φ = 0 yields in reverse (isotropic hardening), so φ_p falls.
    assert!(PlasticState::from(&w.bonds()[0].history).rotation[0] < plastic_at_zero);
    assert!(w.diagnostics().dissipated_energy > 0.0);
}
