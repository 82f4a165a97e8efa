//! The candidate effects' model switches of the discrepancy workflow, set by name as the
//! Python side sets them (an override list), reach the built world; off by default.

use maizedem_core::{LawKind, StrengthDistribution};
use maizedem_lab::{Run, RunSpec};

fn run(spec: &str, overrides: &str) -> Run {
    let s = RunSpec { overrides: RunSpec::parse_overrides(overrides).unwrap(), ..RunSpec::named(spec) }.scenario().unwrap();
    Run::build(&s).unwrap()
}

#[test]
fn the_switches_are_off_by_default_and_on_by_name() {
    let r = run("SC?internode=8", "");
    let c = r.world().config();
    assert!(!c.bonded_contacts);
    assert_eq!(c.strength_distribution, StrengthDistribution::Gaussian);
    assert!(r.world().bond_classes().iter().all(|b| !matches!(b.law, LawKind::Viscous(_))));

    let r =
        run("SC?internode=8", "numerics.bonded_contacts=1;numerics.weibull_strengths=1;bond_class.skin_transversal.IN-8.viscous_time=1e-9");
    let c = r.world().config();
    assert!(c.bonded_contacts);
    assert_eq!(c.strength_distribution, StrengthDistribution::Weibull);
    let viscous: Vec<f64> = r
        .world()
        .bond_classes()
        .iter()
        .filter_map(|b| match b.law {
            LawKind::Viscous(v) => Some(v.time_constant),
            _ => None,
        })
        .collect();
    assert_eq!(viscous, vec![1e-9]);
}

#[test]
fn bad_switch_values_and_a_viscous_plastic_class_are_refused() {
    for bad in ["numerics.bonded_contacts=0.5", "numerics.weibull_strengths=2", "bond_class.skin_transversal.IN-8.viscous_time=-1e-9"] {
        let s = RunSpec { overrides: RunSpec::parse_overrides(bad).unwrap(), ..RunSpec::named("SC?internode=8") }.scenario();
        assert!(s.is_err(), "{bad} accepted");
    }
    // IN-4's longitudinal skin is elastic–plastic in calibrated-coarse: one law per class
    let o = "bond_class.skin_longitudinal.IN-4.viscous_time=1e-9";
    let s = RunSpec { overrides: RunSpec::parse_overrides(o).unwrap(), ..RunSpec::named("TB?internode=4") }.scenario();
    let err = s.err().expect("viscous + plastic accepted").to_string();
    assert!(err.contains("one law per class"), "{err}");
}
