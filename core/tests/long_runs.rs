//! Long runs (issue 33, item 5): the energy of undamped elastic bonds over 10⁷ steps, against
//! the integrators' closed forms, and snapshots taken and restored every 1000 steps that
//! continue bit-identically.
//!
//! `cargo test -p maizedem-core --test long_runs -- --nocapture` prints the figures.

mod common;

use common::*;
use maizedem_core::*;

const R: f64 = 1e-3;
/// Speed of each sphere of [`axial_pair`] (m/s): an amplitude of 7.4 µm, 0.37 % of the bond
/// length, large against the round-off of positions stored absolute (2 mm from the origin):
/// at 1 mm/s that round-off alone moved the energy by 10⁻⁷ over 10⁷ steps.
const V: f64 = 1.0;

/// Two free spheres of radius R bonded along x, pulled apart at ±`v` (no spin, the centre
/// of mass at rest): one axial mode of ω² = k₁/μ, μ = m/2.
fn axial_pair(config: WorldConfig, v: f64) -> (OwnedWorld, f64) {
    let mut w = world(2, 1, config);
    let m = w.add_material(material(1e8, 0.3, 1000.0)).unwrap();
    let c = w.add_bond_class(BondClass::elastic(1e8, 0.3)).unwrap();
    w.add_sphere(SphereDesc::new(Vec3::zeros(), R, m).velocity(Vec3::new(-v, 0.0, 0.0))).unwrap();
    w.add_sphere(SphereDesc::new(Vec3::new(2.0 * R, 0.0, 0.0), R, m).velocity(Vec3::new(v, 0.0, 0.0))).unwrap();
    w.add_bonds(&[(0, 1, c)]).unwrap();
    let k1 = w.bonds()[0].stiffness.k1;
    let mu = 0.5 * w.particles()[0].mass;
    (w, (k1 / mu).sqrt())
}

/// Total mechanical energy after the last step (kinetic at t_n, as each integrator reports
/// it, plus the bonds' strain energy at t_n).
fn energy(w: &OwnedWorld) -> f64 {
    let d = w.diagnostics();
    d.kinetic_energy + d.bond_energy
}

/// Forward Euler multiplies the energy of a linear oscillator by exactly 1 + (ω dt)² per step
/// (the cross terms cancel): after n steps E_n / E_0 = (1 + ω²dt²)ⁿ. Checked to 10⁻⁹ over
/// 10⁴ steps at ω dt = 0.005 (a growth of 28 %): the engine's explicit scheme is the
/// textbook one. Without the bonds' damping ι it is unstable at any dt, as the closed form
/// says, so the engine's time-step check refuses every dt (limit 0) unless switched off.
#[test]
fn explicit_euler_grows_energy_by_the_closed_form() {
    let explicit = WorldConfig { integrator: Integrator::ExplicitEuler, ..Default::default() };
    let (mut checked, omega) = axial_pair(explicit, V);
    let dt = 0.005 / omega;
    match checked.step(dt) {
        Err(Error::UnstableTimeStep { limit, .. }) => assert_eq!(limit, 0.0),
        other => panic!("undamped explicit Euler was not refused: {other:?}"),
    }
    let (mut w, _) = axial_pair(WorldConfig { check_time_step: false, ..explicit }, V);
    w.step(dt).unwrap();
    let e0 = energy(&w); // at t_0 (the first step reports the state it started from)
    let n = 10_000;
    w.step_n(n, dt).unwrap();
    let got = energy(&w) / e0;
    let want = (1.0 + (omega * dt).powi(2)).powi(n as i32);
    println!("explicit Euler, ω dt = 0.005, {n} steps: E/E0 = {got:.12}, closed form {want:.12}");
    assert!(rel(got, want) < 1e-9, "E/E0 = {got} against (1 + ω²dt²)^n = {want}");
}

/// Symplectic Euler (the default) keeps the energy of the undamped oscillator bounded over
/// 10⁷ steps (ω dt = 0.1, about 159 000 periods). It is the leapfrog, and the kinetic energy
/// it reports is at the mean of the two half-step velocities, so for a linear spring the
/// modified energy Ẽ = KE + (1 − (ω dt)²/4)·BE is conserved exactly in exact arithmetic:
/// checked to 10⁻⁸ at every step (round-off only). The reported energy KE + BE swings
/// about Ẽ by (ω dt)²/4 of it (0.25 %): checked within twice that.
#[test]
fn symplectic_euler_keeps_energy_bounded_over_ten_million_steps() {
    let (mut w, omega) = axial_pair(WorldConfig { integrator: Integrator::SymplecticEuler, ..Default::default() }, V);
    let wdt = 0.1;
    let dt = wdt / omega;
    let n = 10_000_000u64;
    let modified = |w: &OwnedWorld| {
        let d = w.diagnostics();
        d.kinetic_energy + (1.0 - 0.25 * wdt * wdt) * d.bond_energy
    };
    w.step(dt).unwrap();
    let e0 = modified(&w);
    let (mut drift, mut lo, mut hi) = (0.0f64, f64::INFINITY, 0.0f64);
    let t0 = std::time::Instant::now();
    for _ in 1..n {
        w.step(dt).unwrap();
        drift = drift.max(rel(modified(&w), e0));
        let e = energy(&w);
        lo = lo.min(e);
        hi = hi.max(e);
    }
    let swing = (hi - lo) / e0;
    let bound = 0.5 * wdt * wdt;
    println!(
        "symplectic Euler, ω dt = {wdt}, {n} steps ({:.0} periods) in {:.1} s: modified energy within {drift:.2e}, KE + BE swings by {swing:.3e} (closed form {:.3e})",
        n as f64 * wdt / (2.0 * std::f64::consts::PI),
        t0.elapsed().as_secs_f64(),
        0.25 * wdt * wdt
    );
    assert!(drift < 1e-8, "the modified energy drifts by {drift:e} over {n} steps");
    assert!(swing > 0.0 && swing <= bound, "energy swings by {swing:e}, bound {bound:e}");
}

/// The breaking bonded block with clumps and a floor (`common::scene`), stepped 6000 steps
/// uninterrupted, and again with its state saved every 1000 steps and loaded into a newly
/// built world that carries on: the same state hash and diagnostics at every 1000 steps.
#[test]
fn save_and_load_every_thousand_steps_continue_bit_identically() {
    let mut straight = scene(1, true);
    let dt = timestep::safe_dt(&straight.stability_limit(), 0.5);
    let mut hopping = scene(1, true);
    for block in 1..=6 {
        straight.step_n(1000, dt).unwrap();
        hopping.step_n(1000, dt).unwrap();
        let mut buf = vec![0u8; hopping.state_size()];
        let n = hopping.save_state(&mut buf).unwrap();
        let mut next = scene(1, true);
        next.load_state(&buf[..n]).unwrap();
        hopping = next;
        assert_eq!(hopping.state_hash(), straight.state_hash(), "after {} steps", 1000 * block);
        assert_eq!(format!("{:?}", hopping.diagnostics()), format!("{:?}", straight.diagnostics()), "after {} steps", 1000 * block);
    }
    let d = straight.diagnostics();
    assert!(d.broken_per_mode.iter().sum::<u32>() > 0 && d.contacts > 0 && d.geometry_contacts > 0, "the scene must break bonds and touch: {d:?}");
}
