//! MaizeDrive against closed forms: the no-load spin-up of the PI loop on the first-order shaft
//! (unsaturated: a second-order linear ODE), the torque-limited ramp, the steady state under a
//! constant load, the energy balance, and the derived entries of data/drive.toml.

use maizedem_fmu_drive::drive::{self, Inputs, State};
use maizedem_fmu_drive::params::{self, Params, RAD_PER_S_PER_RPM};

fn defaults() -> (Params, f64) {
    *params::defaults()
}

/// Run from the initial state with inputs held, in communication steps of `h`; return the state.
fn run(p: &Params, u: Inputs, t_end: f64, h: f64, mut each: impl FnMut(f64, &State)) -> State {
    let mut y = drive::initial(p);
    let steps = (t_end / h).round() as usize;
    for k in 0..steps {
        let n = drive::substeps(h, p.max_step) as u64;
        drive::advance(p, &mut y, u, h, n);
        each((k + 1) as f64 * h, &y);
    }
    y
}

/// ω(t) of J ω'' + (kp + b) ω' + ki ω = ki r, ω(0) = 0, ω'(0) = kp r / J (a step of the set-point
/// from rest, the integral starting at 0, the torque never limited).
fn closed_form(p: &Params, r: f64, t: f64) -> f64 {
    let j = p.total_inertia();
    let (a, c) = ((p.kp + p.viscous_friction) / j, p.ki / j);
    let (w0, dw0) = (0.0 - r, p.kp * r / j); // deviation from r and its rate
    let disc = a * a - 4.0 * c;
    if disc > 0.0 {
        let s = disc.sqrt();
        let (s1, s2) = ((-a + s) / 2.0, (-a - s) / 2.0);
        // w0 = A + B, dw0 = s1 A + s2 B
        let b = (dw0 - s1 * w0) / (s2 - s1);
        let a_ = w0 - b;
        r + a_ * (s1 * t).exp() + b * (s2 * t).exp()
    } else {
        let sigma = -a / 2.0;
        let wd = (-disc).sqrt() / 2.0;
        // w0 = C, dw0 = sigma C + wd D
        let d = (dw0 - sigma * w0) / wd;
        r + (sigma * t).exp() * (w0 * (wd * t).cos() + d * (wd * t).sin())
    }
}

#[test]
fn no_load_spin_up_matches_the_closed_form_of_the_pi_loop() {
    let (mut p, r) = defaults();
    p.motor_peak_torque = 1e4; // never limited: the linear loop
    p.motor_base_speed = 1e4;
    p.motor_max_speed = 1e4;
    for (label, ki_factor) in [("overdamped (data: zeta = 1 with b)", 1.0), ("underdamped (ki x 4, zeta = 0.5)", 4.0)] {
        let mut q = p;
        q.ki *= ki_factor;
        let mut worst: f64 = 0.0;
        let mut peak: f64 = 0.0;
        run(&q, Inputs { load_torque: 0.0, setpoint: r }, 0.5, 1e-3, |t, y| {
            let exact = closed_form(&q, r, t);
            worst = worst.max((y[drive::OMEGA] - exact).abs());
            peak = peak.max(y[drive::OMEGA]);
        });
        println!("{label}: worst |omega - closed form| = {worst:e} rad/s, peak {peak} rad/s (r = {r})");
        assert!(worst < 1e-8 * r, "{label}: {worst:e}");
        // the closed form is not trivial: the loop overshoots (the PI zero), more when underdamped
        assert!(peak > 1.05 * r, "{label}: peak {peak}");
    }
}

#[test]
fn torque_limited_spin_up_is_the_ramp_of_the_peak_torque_and_anti_windup_cuts_the_overshoot() {
    let (mut p, r) = defaults();
    p.motor_peak_torque = 8.0; // 60 N.m at the roller: a long saturated phase
    let j = p.total_inertia();
    let tau = p.gear_ratio * p.motor_peak_torque;
    let b = p.viscous_friction;
    // saturated phase: J w' = i tau_p - b w  ->  w = (i tau_p / b)(1 - exp(-b t / J))
    let t1 = 0.02;
    let y = run(&p, Inputs { load_torque: 0.0, setpoint: r }, t1, 1e-3, |_, _| {});
    let e = drive::eval(&p, &y, Inputs { load_torque: 0.0, setpoint: r });
    assert!(e.saturated, "still saturated at {t1} s");
    let exact = tau / b * (1.0 - (-b * t1 / j).exp());
    assert!((y[drive::OMEGA] - exact).abs() < 1e-9 * exact, "{} vs {exact}", y[drive::OMEGA]);

    let overshoot = |tt: f64| {
        let mut q = p;
        q.anti_windup_time = tt;
        let mut peak: f64 = 0.0;
        run(&q, Inputs { load_torque: 0.0, setpoint: r }, 1.5, 1e-3, |_, y| peak = peak.max(y[drive::OMEGA]));
        (peak - r) / r
    };
    let with = overshoot(p.anti_windup_time);
    let without = overshoot(0.0);
    println!("overshoot with back-calculation {:.2} %, without anti-windup {:.2} %", 100.0 * with, 100.0 * without);
    assert!(with < 0.5 * without, "anti-windup: {with} vs {without}");
}

#[test]
fn steady_state_under_a_constant_load_is_the_setpoint() {
    let (p, r) = defaults();
    for load in [50.0, -20.0, 150.0] {
        let u = Inputs { load_torque: load, setpoint: r };
        let y = run(&p, u, 3.0, 1e-2, |_, _| {});
        let e = drive::eval(&p, &y, u);
        println!("load {load} N.m: omega - r = {:e} rad/s, drive torque {} N.m", y[drive::OMEGA] - r, e.drive_torque);
        assert!((y[drive::OMEGA] - r).abs() < 1e-6 * r, "load {load}: {}", y[drive::OMEGA]);
        assert!((e.drive_torque - (load + p.viscous_friction * r)).abs() < 1e-6, "load {load}: {}", e.drive_torque);
    }
}

#[test]
fn motor_work_is_load_work_plus_kinetic_energy_plus_losses() {
    let (p, r) = defaults();
    let mut y = drive::initial(&p);
    let ke0 = drive::kinetic_energy(&p, &y);
    let h = 2e-3;
    let mut t = 0.0;
    let mut cu_min = f64::INFINITY;
    // a load that jumps every step (saturation and braking included)
    for k in 0..1000 {
        let load = match (k / 50) % 4 {
            0 => 0.0,
            1 => 120.0 + 60.0 * ((k as f64) * 0.37).sin(),
            2 => -40.0,
            _ => 170.0, // near the drive's 179 N.m: saturated
        };
        let cu = y[drive::E_CU];
        drive::advance(&p, &mut y, Inputs { load_torque: load, setpoint: r }, h, drive::substeps(h, p.max_step) as u64);
        cu_min = cu_min.min(y[drive::E_CU] - cu);
        t += h;
    }
    let ke = drive::kinetic_energy(&p, &y);
    let residual = y[drive::W_MECH] - y[drive::W_LOAD] - y[drive::W_FRIC] - (ke - ke0);
    println!(
        "t = {t} s: W_mech {} J = W_load {} + W_fric {} + dKE {} (residual {residual:e} J), copper {} J",
        y[drive::W_MECH],
        y[drive::W_LOAD],
        y[drive::W_FRIC],
        ke - ke0,
        y[drive::E_CU]
    );
    assert!(y[drive::W_LOAD].abs() > 1e3, "the test moved energy: {}", y[drive::W_LOAD]);
    assert!(residual.abs() < 1e-9 * y[drive::W_MECH].abs(), "{residual:e}");
    assert!(cu_min >= 0.0 && y[drive::E_CU] > 0.0);
}

#[test]
fn data_file_has_a_provenance_for_every_entry_and_the_derived_values_hold() {
    let e = params::parse(params::DATA).unwrap();
    let (p, r) = params::from_entries(&e).unwrap();
    assert!(e.iter().all(|x| ["source", "derived", "assumed"].contains(&x.provenance.0.as_str())));
    assert!((r / RAD_PER_S_PER_RPM - 400.0).abs() < 1e-12, "5.5: 400 rpm");
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(rel(p.gear_ratio, p.motor_base_speed / r) < 1e-12);
    let j = p.total_inertia();
    let (zeta, wn) = (1.0, 30.0);
    assert!(rel(p.kp, 2.0 * zeta * wn * j) < 1e-12, "kp {} vs {}", p.kp, 2.0 * zeta * wn * j);
    assert!(rel(p.ki, wn * wn * j) < 1e-12);
    assert!(rel(p.anti_windup_time, p.kp / p.ki) < 1e-12);
    assert!(rel(p.gear_ratio * p.motor_peak_torque, 179.0) < 2e-3, "about the 180 N.m first-contact peak of chapter 8");
    let rated = 3000.0 / p.motor_base_speed; // 3 kW at the base speed
    assert!(rel(p.copper_loss_coefficient, 3000.0 * (1.0 / 0.9 - 1.0) / (rated * rated)) < 2e-3);
    assert!(rel(p.motor_max_speed, 1.5 * p.motor_base_speed) < 1e-12);
    // roller: tube + knives (see the entry's formula)
    let (ro, ri, l, rho) = (0.033, 0.028, 0.7, 7850.0);
    let m = rho * std::f64::consts::PI * (ro * ro - ri * ri) * l;
    let knives = 4.0 * rho * 0.7 * 0.012 * 0.005 * 0.039f64.powi(2);
    assert!(rel(p.roller_inertia, m * (ro * ro + ri * ri) / 2.0 + knives) < 0.02, "{}", m * (ro * ro + ri * ri) / 2.0 + knives);
    assert!(params::check(&p).is_none());
    // a bad file is refused, not guessed
    assert!(params::parse(&params::DATA.replace("assumed = \"3000 rpm", "note = \"3000 rpm")).is_err());
    assert!(params::parse(&params::DATA.replace("schema_version = 1", "schema_version = 2")).is_err());
}
