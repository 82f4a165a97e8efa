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
//! | others | | experiment-specific (e.g. EC `sheet=steel|polyethylene`, `orientation=axial|radial`; DC `ends=fixed|free`, `edge=sharp|round`, `length`) |
//!
//! Quasi-static accelerations (`rate`, `mass`) are explicit in the name and reported by
//! the `quasi_static_index` probe (kinetic energy / tool work).

pub mod cb;
pub mod dc;
pub mod ec;
pub mod ed;
pub mod lc;
pub mod sc;
pub mod tb;

use std::collections::BTreeMap;

use crate::error::{LabError, Result};
use crate::plant::{ParameterSet, PlantData, Resolution};
use crate::scenario::{OutputDef, ScenarioFile};

/// Experiment names.
pub const NAMES: &[&str] = &["SC", "LC", "TB", "CB", "DC", "ED", "EC"];

/// Options of an experiment (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Internode p (1…10).
    pub internode: usize,
    /// Particle resolution.
    pub resolution: Resolution,
    /// Parameter set name.
    pub set: String,
    /// Loading-rate factor (None = the experiment's default).
    pub rate: Option<f64>,
    /// Density scaling factor.
    pub mass: f64,
    /// Seed.
    pub seed: u64,
    /// Section B pith on/off (None = the parameter set's `[model] section_b_pith`).
    pub pith: Option<bool>,
    /// Experiment-specific options.
    pub extra: BTreeMap<String, String>,
}

impl Default for Options {
    fn default() -> Self {
        Options { internode: 4, resolution: Resolution::Coarse, set: default_set(Resolution::Coarse).into(), rate: None, mass: 1.0, seed: 0, pith: None, extra: BTreeMap::new() }
    }
}

impl Options {
    /// Parse `key=value&key=value`.
    pub fn parse(query: &str) -> Result<Options> {
        let mut o = Options::default();
        let mut set_given = false;
        for item in query.split('&').filter(|s| !s.is_empty()) {
            let (k, v) = item.split_once('=').ok_or_else(|| LabError::Parse(format!("experiment option '{item}' is not key=value")))?;
            let num = |v: &str| v.parse::<f64>().map_err(|_| LabError::Invalid(format!("experiment option {k} = '{v}' is not a number")));
            match k {
                "internode" => {
                    let p = v.trim_start_matches("IN-").parse::<usize>().map_err(|_| LabError::Invalid(format!("internode '{v}' is not 1…10")))?;
                    if !(1..=10).contains(&p) {
                        return Err(LabError::Invalid(format!("internode {p} is not 1…10")));
                    }
                    o.internode = p;
                }
                "resolution" => {
                    o.resolution = match v {
                        "coarse" => Resolution::Coarse,
                        "thesis" => Resolution::Thesis,
                        _ => return Err(LabError::Invalid(format!("resolution '{v}' is not coarse or thesis"))),
                    }
                }
                "set" => {
                    o.set = v.to_string();
                    set_given = true;
                }
                "rate" => {
                    let r = num(v)?;
                    if !(r >= 1.0 && r.is_finite()) {
                        return Err(LabError::Invalid(format!("rate = {r}: the loading-rate factor must be ≥ 1")));
                    }
                    o.rate = Some(r);
                }
                "mass" => {
                    let m = num(v)?;
                    if !(m >= 1.0 && m.is_finite()) {
                        return Err(LabError::Invalid(format!("mass = {m}: the density scaling factor must be ≥ 1")));
                    }
                    o.mass = m;
                }
                "pith" => {
                    o.pith = Some(match v {
                        "1" => true,
                        "0" => false,
                        _ => return Err(LabError::Invalid(format!("pith = '{v}' is not 0 or 1"))),
                    })
                }
                "seed" => o.seed = v.parse().map_err(|_| LabError::Invalid(format!("seed '{v}' is not an integer")))?,
                _ => {
                    o.extra.insert(k.to_string(), v.to_string());
                }
            }
        }
        if !set_given {
            o.set = default_set(o.resolution).to_string();
        }
        Ok(o)
    }

    /// The plant to build: [`ParameterSet::plant`], with the Section B pith switched by
    /// `pith` when given.
    pub fn plant(&self, set: &ParameterSet) -> Result<PlantData> {
        match self.pith {
            None => set.plant(),
            Some(true) => Ok(PlantData::load()?.with_section_b_pith()),
            Some(false) => PlantData::load(),
        }
    }

    /// `&pith=1` / `&pith=0` for the scenario name when the option was given, else "".
    pub fn pith_suffix(&self) -> &'static str {
        match self.pith {
            None => "",
            Some(true) => "&pith=1",
            Some(false) => "&pith=0",
        }
    }

    /// An experiment-specific option, with its allowed values and default.
    pub fn choice(&self, key: &str, allowed: &[&str]) -> Result<String> {
        match self.extra.get(key) {
            None => Ok(allowed[0].to_string()),
            Some(v) if allowed.contains(&v.as_str()) => Ok(v.clone()),
            Some(v) => Err(LabError::Invalid(format!("option {key} = '{v}' is not one of {}", allowed.join(", ")))),
        }
    }

    /// The `numerics.clump_restitution` of a run with the ear: the option `ear_restitution`
    /// (`body` | `spheres`) when given, else the set's `[model] ear_body_restitution`.
    pub fn ear_restitution(&self, set: &ParameterSet) -> Result<String> {
        match self.extra.get("ear_restitution") {
            None => Ok(if set.ear_body_restitution() { "body" } else { "spheres" }.to_string()),
            Some(_) => self.choice("ear_restitution", &["spheres", "body"]),
        }
    }

    /// `&ear_restitution=…` for the scenario name when the option was given, else "".
    pub fn ear_restitution_suffix(&self) -> String {
        self.extra.get("ear_restitution").map(|v| format!("&ear_restitution={v}")).unwrap_or_default()
    }

    /// Refuse options the experiment does not know.
    pub fn only(&self, known: &[&str]) -> Result<()> {
        for k in self.extra.keys() {
            if !known.contains(&k.as_str()) {
                return Err(LabError::Unknown(format!("experiment option '{k}' (known here: {})", known.join(", "))));
            }
        }
        Ok(())
    }
}

/// The parameter set calibrated for a resolution: the default of `set`. A set fitted for one
/// particle size is not valid for another (docs/calibration.md).
pub fn default_set(resolution: Resolution) -> &'static str {
    match resolution {
        Resolution::Coarse => "calibrated-coarse",
        Resolution::Thesis => "calibrated-thesis",
    }
}

/// The scenario file of experiment `spec` ("NAME" or "NAME?options"), or None when the
/// name is not an experiment.
pub fn lookup(spec: &str) -> Option<Result<ScenarioFile>> {
    let (name, query) = spec.split_once('?').unwrap_or((spec, ""));
    if !NAMES.contains(&name) {
        return None;
    }
    Some(Options::parse(query).and_then(|o| build(name, &o)))
}

/// Build experiment `name` with `options`.
pub fn build(name: &str, options: &Options) -> Result<ScenarioFile> {
    match name {
        "SC" => sc::build(options),
        "LC" => lc::build(options),
        "TB" => tb::build(options),
        "CB" => cb::build(options),
        "DC" => dc::build(options),
        "ED" => ed::build(options),
        "EC" => ec::build(options),
        _ => Err(LabError::Unknown(format!("experiment '{name}' (known: {})", NAMES.join(", ")))),
    }
}

/// The apparatus data (data/apparatus.toml).
pub fn apparatus() -> Result<toml::Table> {
    toml::from_str(include_str!("../../../data/apparatus.toml")).map_err(|e| LabError::Parse(format!("data/apparatus.toml: {e}")))
}

/// A number from an apparatus section.
pub fn number(t: &toml::Table, section: &str, key: &str) -> Result<f64> {
    let v = t.get(section).and_then(|s| s.get(key)).ok_or_else(|| LabError::Invalid(format!("data/apparatus.toml: [{section}] {key} missing")))?;
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64)).ok_or_else(|| LabError::Invalid(format!("data/apparatus.toml: [{section}] {key} is not a number")))
}

/// A probe output with only the fields an experiment needs set.
pub fn probe(name: &str, unit: &str, description: &str) -> OutputDef {
    OutputDef {
        name: name.into(),
        particle: None,
        geometry: None,
        bond: None,
        clump: None,
        all_bonds: false,
        running_max: None,
        time_positive: None,
        sample_of: None,
        at: None,
        change_of: None,
        ratio_of: None,
        block_mean_of: None,
        window: None,
        quantity: String::new(),
        component: None,
        unit: unit.into(),
        description: description.into(),
    }
}

/// The quasi-static indicator: kinetic energy over the work the tool has done.
pub fn quasi_static_probe() -> OutputDef {
    OutputDef {
        ratio_of: Some(["kinetic_energy".into(), "tool_work".into()]),
        ..probe("quasi_static_index", "1", "kinetic energy / tool work (quasi-static when ≪ 1)")
    }
}
