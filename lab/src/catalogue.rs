//! One place that resolves a scenario name: a built-in verification case, an experiment
//! (`"SC?internode=4&..."`), or a path to a TOML file.

use std::path::Path;

use crate::error::{LabError, Result};
use crate::experiment;
use crate::scenario::Scenario;

/// The built-in scenarios (verification cases), embedded at compile time.
const BUILTIN: &[(&str, &str)] = &[
    ("cantilever", include_str!("../scenarios/cantilever.toml")),
    ("cantilever_stubby", include_str!("../scenarios/cantilever_stubby.toml")),
    ("axial_bar", include_str!("../scenarios/axial_bar.toml")),
    ("torsion_bar", include_str!("../scenarios/torsion_bar.toml")),
    ("tensile_break", include_str!("../scenarios/tensile_break.toml")),
    ("hertz_impact", include_str!("../scenarios/hertz_impact.toml")),
    ("incline", include_str!("../scenarios/incline.toml")),
    ("rigid_rotation", include_str!("../scenarios/rigid_rotation.toml")),
];

/// Names of the built-in scenarios, in their order.
pub fn builtin_names() -> impl ExactSizeIterator<Item = &'static str> + Clone {
    BUILTIN.iter().map(|(n, _)| *n)
}

/// A built-in scenario.
pub fn builtin(name: &str) -> Result<Scenario> {
    let text = BUILTIN
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .ok_or_else(|| LabError::Unknown(format!("no built-in scenario '{name}'")))?;
    Scenario::from_toml_str(text)
}

/// A built-in name, an experiment ("SC?internode=4&..."), else a path to a TOML file.
pub fn load(name_or_path: &str) -> Result<Scenario> {
    if BUILTIN.iter().any(|(n, _)| *n == name_or_path) {
        return builtin(name_or_path);
    }
    if let Some(file) = experiment::lookup(name_or_path) {
        return Scenario::from_file(file?);
    }
    if Path::new(name_or_path).exists() || name_or_path.ends_with(".toml") {
        return Scenario::from_path(name_or_path);
    }
    Err(LabError::Unknown(format!(
        "scenario '{name_or_path}' is neither a built-in ({}), an experiment ({}, with options ?key=value&...) nor an existing file",
        builtin_names().collect::<Vec<_>>().join(", "),
        experiment::names().collect::<Vec<_>>().join(", ")
    )))
}
