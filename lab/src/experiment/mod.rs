//! The virtual laboratory (thesis 3.5, 5.2.3): each experiment builds a scenario file
//! (the specimen from the plant builder, the apparatus as geometry with the tool motion
//! of the real test, and the outputs), so it runs through the same [`Run`](crate::Run),
//! C ABI and FMU as any scenario.
//!
//! An experiment is named like a scenario, with options as a query string:
//! `SC?internode=4&resolution=coarse&set=reference&rate=200&mass=1&seed=0`.
//!
//! | option | default | meaning |
//! |---|---|---|
//! | `internode` | 4 | p = 1…10 (the thesis's parametric specimen is IN-4) |
//! | `resolution` | `coarse` | `coarse` or `thesis` (Table 5.1 counts) |
//! | `set` | the one calibrated for the resolution | parameter set: `calibrated-coarse` (fitted for `coarse`, docs/calibration.md; default there), `calibrated-thesis` (Table 7.1; default for `thesis`), `reference` (Tables 5.4, 5.5) |
//! | `rate` | per experiment | loading-rate factor: tool speed = real test speed × rate |
//! | `mass` | 1 | density (mass) scaling factor (inertia only, not weight) |
//! | `seed` | 0 | seed of packing and bond strengths |
//! | `pith` | the set's `[model] section_b_pith` | `1`: Section B internodes get a pith core (ours, not the thesis: data/plant.toml `[structure.section_B_pith]`); `0`: hollow as in the thesis |
//! | `ear_restitution` | the set's `[model] ear_body_restitution` | EC, ED: `body`: the ear rebounds with e as one body however many of its spheres touch (ours, not the thesis: core `ClumpRestitution::Body`); `spheres`: E.6 per sphere contact as in the thesis |
//! | `direction` | 0 | SC, LC, TB: loading direction (degrees): the sample is turned by it about its axis, the tool still loads along −z (5.3.1, Figure 5.8(a): 0°, 45°, 90°, 135°) |
//! | `lead` | 0 | RU: the row unit starts `lead` s × the forward speed farther from the plant (docs/row_unit.md) |
//! | others | | experiment-specific (e.g. EC `sheet=steel|polyethylene`, `orientation=axial|radial`; DC `ends=fixed|free`, `edge=sharp|round`, `length`) |
//!
//! Quasi-static accelerations (`rate`, `mass`) are explicit in the name and reported by
//! the `quasi_static_index` probe (kinetic energy / tool work).

pub mod cb;
pub mod dc;
pub mod ec;
pub mod ed;
pub mod lc;
pub mod ru;
pub mod sc;
pub mod tb;

pub mod common;

use crate::error::{LabError, Result};
use crate::scenario::ScenarioFile;

pub use common::{default_set, Options};

/// Every experiment: its name and its builder, in the thesis's order of presentation.
const EXPERIMENTS: &[(&str, fn(&Options) -> Result<ScenarioFile>)] =
    &[("SC", sc::build), ("LC", lc::build), ("TB", tb::build), ("CB", cb::build), ("DC", dc::build), ("ED", ed::build), ("EC", ec::build), ("RU", ru::build)];

/// Experiment names.
pub fn names() -> impl ExactSizeIterator<Item = &'static str> + Clone {
    EXPERIMENTS.iter().map(|(n, _)| *n)
}

/// The scenario file of experiment `spec` ("NAME" or "NAME?options"), or None when the
/// name is not an experiment.
pub fn lookup(spec: &str) -> Option<Result<ScenarioFile>> {
    let (name, query) = spec.split_once('?').unwrap_or((spec, ""));
    let (_, builder) = EXPERIMENTS.iter().find(|(n, _)| *n == name)?;
    Some(Options::parse(query).and_then(|o| builder(&o)))
}

/// Build experiment `name` with `options`.
pub fn build(name: &str, options: &Options) -> Result<ScenarioFile> {
    match EXPERIMENTS.iter().find(|(n, _)| *n == name) {
        Some((_, builder)) => builder(options),
        None => Err(LabError::Unknown(format!("experiment '{name}' (known: {})", names().collect::<Vec<_>>().join(", ")))),
    }
}
