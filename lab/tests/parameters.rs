//! Every parameter a scenario lists can be set back by its name — including the plant's
//! per-internode materials and bond classes, whose names contain dots ("skin.IN-4").

use maizedem_lab::Scenario;

#[test]
fn every_listed_parameter_round_trips_by_name() {
    let mut s = Scenario::load("SC?internode=4").unwrap();
    let params = s.parameters();
    assert!(params.iter().any(|p| p.name == "bond_class.skin_transversal.IN-4.youngs_modulus"));
    assert!(params.iter().any(|p| p.name.starts_with("interaction.skin.IN-4.")));
    for p in &params {
        let v = if p.value.is_finite() && p.value != 0.0 { p.value * 1.01 } else { p.value };
        s.set_parameter(&p.name, v).unwrap_or_else(|e| panic!("{}: {e}", p.name));
        let back = s.parameters().into_iter().find(|q| q.name == p.name).unwrap().value;
        assert!(back == v || (back.is_nan() && v.is_nan()), "{}: set {v}, read {back}", p.name);
    }
}

#[test]
fn unknown_or_malformed_names_are_refused_and_change_nothing() {
    let mut s = Scenario::load("SC?internode=4").unwrap();
    let before: Vec<f64> = s.parameters().iter().map(|p| p.value).collect();
    for bad in ["numerics", "numerics.dt.extra", "material.youngs_modulus", "bond_class.nope.youngs_modulus", "interaction.skin.IN-4.steel.restitution.x", "scenario.duration.x", "load.x"] {
        assert!(s.set_parameter(bad, 1.0).is_err(), "{bad} accepted");
    }
    let after: Vec<f64> = s.parameters().iter().map(|p| p.value).collect();
    assert_eq!(before, after);
}
