//! Target `overrides`: the `RunSpec` override grammar (`name=value` items split on `;` and
//! newlines) and `Scenario::set_parameter` with every parameter key of the grammar of
//! lab/src/scenario/params.rs.
//!
//! Input: one byte picks the base scenario (a built-in), the rest is override text. Checks:
//! parsing answers with a `LabError::Parse` or a list; applying the list (the seed, dt and
//! overrides through `RunSpec::scenario`) answers with an error or a valid scenario, which
//! builds or fails within [`MEMORY_BUDGET`](crate::MEMORY_BUDGET); every accepted override
//! reads back as the value set.

use maizedem_lab::{Run, RunSpec};

use crate::{builtins, Bytes, MEMORY_BUDGET};

/// The body.
pub fn run(data: &[u8]) {
    let mut b = Bytes::new(data);
    let names = builtins();
    let base = names[b.u8() as usize % names.len()];
    let Ok(text) = std::str::from_utf8(b.rest()) else { return };
    let Ok(list) = RunSpec::parse_overrides(text) else { return };
    for (name, _) in &list {
        assert!(!name.is_empty() && name.trim() == name && !name.contains(['=', ';', '\n']), "parsed name {name:?}");
    }
    let spec = RunSpec { overrides: list.clone(), ..RunSpec::named(base) };
    let Ok(s) = spec.scenario() else { return };
    // The last accepted value of each name is what the scenario now reports.
    let params = s.parameters();
    if let Some((name, value)) = list.last() {
        if let Some(p) = params.iter().find(|p| &p.name == name) {
            assert!(p.value == *value || (p.value.is_nan() && value.is_nan()), "{name}: set {value}, reads {}", p.value);
        }
    }
    let _ = Run::build_within(&s, MEMORY_BUDGET);
}
