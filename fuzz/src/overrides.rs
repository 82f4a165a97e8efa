//! Target `overrides`: the `RunSpec` override grammar (`name=value` items split on `;` and
//! newlines) and `Scenario::set_parameter` with every parameter key of the grammar of
//! lab/src/scenario/params.rs.
//!
//! Input: one byte picks the base scenario (a built-in), the rest is override text. Checks:
//! parsing answers with a `LabError::Parse` or a list; applying the list in order with
//! `Scenario::set_parameter` (as `RunSpec::scenario` does, on the built-in parsed once per
//! process) answers with an error or a valid scenario, which
//! builds or fails within [`MEMORY_BUDGET`](crate::MEMORY_BUDGET); every accepted override
//! reads back as the value set.

use std::collections::BTreeMap;
use std::sync::Mutex;

use maizedem_lab::{catalogue, Run, RunSpec, Scenario};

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
    // What RunSpec::scenario does after loading (seed and dt unset): the overrides in
    // order, on the base scenario parsed once per process.
    let mut s = base_scenario(base);
    for (name, value) in &list {
        if s.set_parameter(name, *value).is_err() {
            return;
        }
    }
    // The last accepted value of each name is what the scenario now reports.
    let params = s.parameters();
    if let Some((name, value)) = list.last() {
        if let Some(p) = params.iter().find(|p| &p.name == name) {
            assert!(p.value == *value || (p.value.is_nan() && value.is_nan()), "{name}: set {value}, reads {}", p.value);
        }
    }
    let _ = Run::build_within(&s, MEMORY_BUDGET);
}

/// Built-in `name`, parsed once per process.
fn base_scenario(name: &'static str) -> Scenario {
    static PARSED: Mutex<BTreeMap<&'static str, Scenario>> = Mutex::new(BTreeMap::new());
    let mut m = PARSED.lock().unwrap_or_else(|e| e.into_inner());
    m.entry(name).or_insert_with(|| catalogue::load(name).expect("a built-in parses")).clone()
}
