//! Extreme but legal values (issue 33, item 3): every overridable parameter of the built-in
//! verification scenarios, set in turn to each end of its legal range (E = 1 Pa and 10¹⁵ Pa,
//! ν = −0.999 and 0.4999, ρ from 10⁻⁶ to 10⁹ kg/m³, friction 0 and 10⁶, strengths at the
//! smallest positive value and 10³⁰ Pa, …), built and stepped. Each case must end in one of:
//! - finite outputs after the steps;
//! - a typed refusal at build (an unstable time step, a memory budget) or during the steps
//!   (`NonFiniteState`: a blow-up caught before anything moved; an unstable time step;
//!   a full contact list), whose message names what was refused;
//! never a panic, a non-finite output reported as a value, or a hang (a case over
//! [`HANG_SECONDS`]).
//!
//! `cargo test -p maizedem-lab --test extremes -- --nocapture` prints the tally.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;

use maizedem_core::Error as CoreError;
use maizedem_lab::{LabError, Run};

/// Scenarios swept (the cheap built-ins: every parameter kind, contacts, clumps, breakage).
const SCENARIOS: [&str; 6] = ["cantilever", "axial_bar", "torsion_bar", "tensile_break", "hertz_impact", "incline"];
/// Communication steps per case.
const STEPS: usize = 20;
/// Sub-steps per communication step at most (longer steps are shortened to this many dt).
const MAX_SUBSTEPS: f64 = 500.0;
/// A case taking longer than this is a hang.
const HANG_SECONDS: f64 = 20.0;
/// The memory a case may ask for (a huge capacity is refused, not allocated).
const BUDGET: usize = 1 << 30;

/// Each end of the legal range of parameter `name` (its last dotted word decides).
fn extremes(name: &str) -> &'static [f64] {
    let field = name.rsplit('.').next().unwrap();
    match field {
        "youngs_modulus" => &[1.0, 1e15],
        "poisson_ratio" => &[-0.999, 0.4999],
        "density" => &[1e-6, 1e9],
        "restitution" => &[1e-9, 1.0],
        "static_friction" => &[0.0, 1e6],
        "rolling_friction" => &[0.0, 1e3],
        "modulus_scale" => &[1e-9, 1e9],
        "radius_multiplier" => &[1e-6, 1e3],
        "tensile_strength" | "compressive_strength" | "shear_strength" => &[f64::MIN_POSITIVE, 1e30, f64::INFINITY],
        "strength_cov" => &[0.0, 10.0],
        "damping" => &[0.0, 0.999_999],
        "yield_stress" => &[f64::MIN_POSITIVE, 1e30],
        "hardening_modulus" => &[0.0, 1e20],
        "density_scale" => &[1.0, 1e12],
        "dt_safety" => &[1e-9, 1.0],
        "gravity_x" | "gravity_y" | "gravity_z" => &[-1e6, 1e6],
        f if f.starts_with("force_") => &[-1e9, 1e9],
        f if f.starts_with("torque_") => &[-1e6, 1e6],
        // the run's length and an explicit dt are not material values
        "duration" | "dt" => &[],
        _ => &[],
    }
}

/// How a case ended.
#[derive(Debug)]
enum Outcome {
    Finite,
    Refused(String),
    Bad(String),
}

fn refusal(e: &LabError) -> Outcome {
    match e {
        LabError::Core(CoreError::NonFiniteState { .. } | CoreError::UnstableTimeStep { .. } | CoreError::CapacityExceeded { .. }) => Outcome::Refused(e.to_string()),
        LabError::Invalid(m) if !m.is_empty() => Outcome::Refused(e.to_string()),
        other => Outcome::Bad(format!("unexpected error: {other}")),
    }
}

fn run_case(scenario: &str, name: &str, value: f64) -> Outcome {
    let mut s = maizedem_lab::load(scenario).unwrap();
    if let Err(e) = s.set_parameter(name, value) {
        // A legal value must be accepted by the override itself.
        return Outcome::Bad(format!("override refused: {e}"));
    }
    let mut run = match Run::build_within(&s, BUDGET) {
        Ok(r) => r,
        Err(e) => return refusal(&e),
    };
    let h = (s.duration() / 200.0).min(MAX_SUBSTEPS * run.dt());
    for k in 0..STEPS {
        if let Err(e) = run.advance(h) {
            return refusal(&e);
        }
        for i in 0..run.output_count() {
            let v = run.output(i).unwrap();
            if !v.is_finite() {
                return Outcome::Bad(format!("output {} = {v} after {} steps, with no error", run.output_names()[i], k + 1));
            }
        }
    }
    Outcome::Finite
}

#[test]
fn extreme_legal_values_step_finite_or_are_refused() {
    let (mut finite, mut refused, mut bad) = (0, 0, Vec::new());
    let mut slowest = (0.0, String::new());
    let mut messages = std::collections::BTreeSet::new();
    for scenario in SCENARIOS {
        let names: Vec<String> = maizedem_lab::load(scenario).unwrap().parameters().into_iter().map(|p| p.name).collect();
        for name in &names {
            for &value in extremes(name) {
                let t0 = Instant::now();
                let got = catch_unwind(AssertUnwindSafe(|| run_case(scenario, name, value)));
                let secs = t0.elapsed().as_secs_f64();
                let case = format!("{scenario}: {name} = {value:e}");
                if secs > slowest.0 {
                    slowest = (secs, case.clone());
                }
                match got {
                    Ok(Outcome::Finite) => finite += 1,
                    Ok(Outcome::Refused(m)) => {
                        refused += 1;
                        messages.insert(m.split(':').next().unwrap_or("").to_string());
                    }
                    Ok(Outcome::Bad(m)) => bad.push(format!("{case}: {m}")),
                    Err(_) => bad.push(format!("{case}: PANIC")),
                }
                if secs > HANG_SECONDS {
                    bad.push(format!("{case}: took {secs:.1} s (a hang)"));
                }
            }
        }
    }
    println!("{} cases: {finite} stepped to finite outputs, {refused} refused with a typed error; slowest {:.2} s ({})", finite + refused + bad.len(), slowest.0, slowest.1);
    println!("kinds of refusal: {messages:?}");
    assert!(bad.is_empty(), "{} bad cases:\n{}", bad.len(), bad.join("\n"));
    assert!(finite > 0 && refused > 0, "the sweep must reach both outcomes");
}
