//! Verification (a), (b), (c): bonded-sphere beams against beam theory.

mod common;
use common::*;
use maizedem_core::*;

const R: f64 = 1e-3; // sphere radius (m)
const E: f64 = 1e9; // bond Young's modulus (Pa)
const NU: f64 = 0.3;

/// A cantilever chain and the step it runs at (half the stability limit).
fn beam_world(n: usize, lambda: f64, iota: f64) -> (OwnedWorld, f64) {
    let mut w = world(n, n, WorldConfig::default());
    let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
    let class = BondClass { radius_multiplier: lambda, damping: iota, ..BondClass::elastic(E, NU) };
    let c = w.add_bond_class(class).unwrap();
    chain(&mut w, n, R, m, c);
    let dt = timestep::safe_dt(&w.stability_limit(), 0.5);
    (w, dt)
}

/// Timoshenko tip deflection of a cantilever (m): P L³/3EI + P L/κGA, κ = 0.9.
fn timoshenko(p: f64, l: f64, rb: f64) -> (f64, f64) {
    let a = std::f64::consts::PI * rb * rb;
    let i = std::f64::consts::PI * rb.powi(4) / 4.0;
    let g = E / (2.0 * (1.0 + NU));
    (p * l.powi(3) / (3.0 * E * i), p * l / (0.9 * g * a))
}

fn tip_deflection(n: usize, lambda: f64, p: f64) -> f64 {
    let (mut w, dt) = beam_world(n, lambda, 0.5);
    let tip = (n - 1) as u32;
    w.set_external_load(tip, Vec3::new(0.0, -p, 0.0), Vec3::zeros()).unwrap();
    settle(&mut w, dt, 1e-22, 400_000);
    -w.particles()[tip as usize].position.y
}

#[test]
fn a_cantilever_tip_deflection_matches_timoshenko() {
    let n = 11;
    let l = 2.0 * R * (n - 1) as f64;
    let p = 1e-3;
    let (bend, shear) = timoshenko(p, l, R);
    let sim = tip_deflection(n, 1.0, p);
    let err = rel(sim, bend + shear);
    println!("slender: sim {sim:e} m, Timoshenko {:e} m (bending {bend:e}, shear {shear:e}), rel err {err:.2e}", bend + shear);
    assert!(err < 0.02, "slender cantilever off by {err}");
}

#[test]
fn a_stubby_cantilever_needs_the_shear_term() {
    // Bond radius 5× the sphere radius: L/r_b = 3.6, so shear deflection is ~14 % of the total.
    let n = 10;
    let lambda = 5.0;
    let l = 2.0 * R * (n - 1) as f64;
    let p = 1e-2;
    let (bend, shear) = timoshenko(p, l, lambda * R);
    let sim = tip_deflection(n, lambda, p);
    let err = rel(sim, bend + shear);
    let err_eb = rel(bend, sim);
    println!("stubby: sim {sim:e} m, Timoshenko {:e}, Euler-Bernoulli {bend:e}; err {err:.2e}, EB err {err_eb:.3}", bend + shear);
    assert!(err < 0.02, "stubby cantilever off by {err}");
    assert!(err_eb > 0.10, "Euler–Bernoulli alone should miss by > 10 %, got {err_eb}");
}
