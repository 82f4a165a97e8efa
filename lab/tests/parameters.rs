//! Every parameter a scenario lists can be set back by its name — including the plant's
//! per-internode materials and bond classes, whose names contain dots ("skin.IN-4").

use maizedem_lab::Scenario;

#[test]
fn every_listed_parameter_round_trips_by_name() {
    let mut s = maizedem_lab::load("SC?internode=4").unwrap();
    let params = s.parameters();
    assert!(params.iter().any(|p| p.name == "bond_class.skin_transversal.IN-4.youngs_modulus"));
    assert!(params.iter().any(|p| p.name.starts_with("interaction.skin.IN-4.")));
    for p in &params {
        let flag = p.name.ends_with(".plastic_axial")
            || p.name.ends_with(".plastic_bending")
            || p.name == "numerics.bonded_contacts"
            || p.name == "numerics.weibull_strengths";
        let v = if flag {
            1.0 - p.value // a switch: toggled
        } else if p.value.is_finite() && p.value != 0.0 {
            p.value * 1.01
        } else {
            p.value
        };
        s.set_parameter(&p.name, v).unwrap_or_else(|e| panic!("{}: {e}", p.name));
        let back = s.parameters().into_iter().find(|q| q.name == p.name).unwrap().value;
        assert!(back == v || (back.is_nan() && v.is_nan()), "{}: set {v}, read {back}", p.name);
    }
}

#[test]
fn unknown_or_malformed_names_are_refused_and_change_nothing() {
    let mut s = maizedem_lab::load("SC?internode=4").unwrap();
    let before: Vec<f64> = s.parameters().iter().map(|p| p.value).collect();
    for bad in ["numerics", "numerics.dt.extra", "material.youngs_modulus", "bond_class.nope.youngs_modulus", "interaction.skin.IN-4.steel.restitution.x", "scenario.duration.x", "load.x"] {
        assert!(s.set_parameter(bad, 1.0).is_err(), "{bad} accepted");
    }
    let after: Vec<f64> = s.parameters().iter().map(|p| p.value).collect();
    assert_eq!(before, after);
}

#[test]
fn a_plastic_bond_class_switches_its_axial_and_bending_flow_by_name() {
    // IN-4's longitudinal skin is elastic–plastic in the default (calibrated) set
    let mut s = maizedem_lab::load("TB?internode=4").unwrap();
    let get = |s: &Scenario, n: &str| s.parameters().into_iter().find(|q| q.name == n).map(|q| q.value);
    let axial = "bond_class.skin_longitudinal.IN-4.plastic_axial";
    let bending = "bond_class.skin_longitudinal.IN-4.plastic_bending";
    assert_eq!((get(&s, axial), get(&s, bending)), (Some(1.0), Some(1.0)));
    s.set_parameter(bending, 0.0).unwrap();
    assert_eq!((get(&s, axial), get(&s, bending)), (Some(1.0), Some(0.0)));
    for bad in [0.5, 2.0, -1.0] {
        assert!(s.set_parameter(axial, bad).is_err(), "{bad} accepted");
    }
    assert_eq!(get(&s, axial), Some(1.0));
}
