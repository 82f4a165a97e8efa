//! Scenario files: a TOML description of a world (materials, bond classes, bodies,
//! geometry and its motion), of what a master drives (inputs) and of what is reported
//! (outputs), plus the analytic answers of verification cases. docs/scenarios.md
//! describes every field with its unit.
//!
//! This module is the data format only: it depends on nothing else of the crate but its
//! errors. Resolving a name (built-in, experiment, path) is [`crate::catalogue`]; building
//! the world is [`crate::run`]; the analytic answers are [`crate::verify`].

mod file;
mod params;
mod validate;

use std::path::Path;

pub use file::*;
pub use params::{BondField, InteractionField, MaterialField, ParameterKey};

use crate::error::{LabError, Result};

// ------------------------------------------------------------------ public types

/// A named scenario parameter that can be overridden before building.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterInfo {
    /// Dotted name, e.g. `bond_class.beam.youngs_modulus`.
    pub name: String,
    /// Current value.
    pub value: f64,
    /// Unit.
    pub unit: &'static str,
    /// What it is.
    pub description: String,
}

/// An input the master drives.
#[derive(Clone, Debug, PartialEq)]
pub struct InputSpec {
    /// Name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Start value.
    pub start: f64,
    /// Description.
    pub description: String,
}

/// An output.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputSpec {
    /// Name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Description.
    pub description: String,
}

/// A parsed, validated scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    file: ScenarioFile,
}

/// The outputs every run has, before the per-class and scenario outputs: (name, unit, what).
pub const STANDARD_OUTPUTS: &[(&str, &str, &str)] = &[
    ("time", "s", "simulated time"),
    ("kinetic_energy", "J", "kinetic energy of the particles (translation + rotation)"),
    ("bond_energy", "J", "elastic strain energy in the intact bonds"),
    ("contact_energy", "J", "elastic energy in the contacts"),
    ("dissipated_energy", "J", "energy dissipated since the start (damping, friction, plasticity)"),
    ("broken_bonds", "1", "bonds broken since the start"),
    ("contacts", "1", "particle-particle contacts"),
    ("geometry_contacts", "1", "particle-geometry contacts"),
    ("tool_displacement", "m", "tool travel along the tool axis since the start"),
    ("tool_force", "N", "force resisting the tool along its axis"),
    ("tool_work", "J", "work done by the tool on the particles"),
];

impl Scenario {
    /// A scenario from a file built in memory (experiments); validated.
    pub fn from_file(file: ScenarioFile) -> Result<Scenario> {
        let s = Scenario { file };
        s.validate()?;
        Ok(s)
    }

    /// Parse TOML text.
    pub fn from_toml_str(text: &str) -> Result<Scenario> {
        let file: ScenarioFile = toml::from_str(text).map_err(|e| LabError::Parse(e.to_string()))?;
        Self::from_file(file)
    }

    /// Read and parse a file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Scenario> {
        let p = path.as_ref();
        let text = std::fs::read_to_string(p).map_err(|e| LabError::Io(format!("{}: {e}", p.display())))?;
        Self::from_toml_str(&text).map_err(|e| match e {
            LabError::Parse(m) => LabError::Parse(format!("{}: {m}", p.display())),
            other => other,
        })
    }

    /// The file as TOML text that [`from_toml_str`](Self::from_toml_str) reads back to the
    /// same scenario.
    pub fn to_toml(&self) -> Result<String> {
        self.file.to_toml()
    }

    /// Name.
    pub fn name(&self) -> &str {
        &self.file.scenario.name
    }
    /// Description.
    pub fn description(&self) -> &str {
        &self.file.scenario.description
    }
    /// Suggested run length (s).
    pub fn duration(&self) -> f64 {
        self.file.scenario.duration
    }
    /// The parsed file.
    pub fn file(&self) -> &ScenarioFile {
        &self.file
    }

    /// Set the seed of the bond-strength stream.
    pub fn set_seed(&mut self, seed: u64) {
        self.file.numerics.seed = seed;
    }

    /// Every named parameter with its current value.
    pub fn parameters(&self) -> Vec<ParameterInfo> {
        ParameterKey::all(&self.file)
            .into_iter()
            .map(|k| {
                let (unit, description) = k.unit_and_description();
                ParameterInfo { name: k.name(), value: k.get(&self.file).unwrap_or(f64::NAN), unit, description: description.to_string() }
            })
            .collect()
    }

    /// Override a named parameter (see [`parameters`](Self::parameters)). The value is
    /// checked as the engine would check it; on error nothing changes.
    pub fn set_parameter(&mut self, name: &str, value: f64) -> Result<()> {
        if !value.is_finite() && !name.ends_with("_strength") {
            return Err(LabError::Invalid(format!("parameter {name} = {value}: must be finite")));
        }
        if value.is_nan() {
            return Err(LabError::Invalid(format!("parameter {name} = NaN")));
        }
        let key = ParameterKey::parse(name)?;
        let mut next = self.file.clone();
        key.set(&mut next, value)?;
        *self = Scenario::from_file(next)?;
        Ok(())
    }

    /// Inputs the master drives.
    pub fn inputs(&self) -> Vec<InputSpec> {
        self.file
            .inputs
            .iter()
            .map(|i| InputSpec {
                name: i.name.clone(),
                unit: quantity_unit(&i.quantity).to_string(),
                start: i.start,
                description: i.description.clone(),
            })
            .collect()
    }

    /// Outputs: the standard ones, one per bond class, then the scenario probes.
    pub fn outputs(&self) -> Vec<OutputSpec> {
        let mut out: Vec<OutputSpec> = STANDARD_OUTPUTS
            .iter()
            .map(|(n, u, d)| OutputSpec { name: n.to_string(), unit: u.to_string(), description: d.to_string() })
            .collect();
        for c in &self.file.bond_classes {
            out.push(OutputSpec {
                name: format!("broken_bonds.{}", c.name),
                unit: "1".into(),
                description: format!("bonds of class {} broken since the start", c.name),
            });
        }
        for o in &self.file.outputs {
            let unit = if o.unit.is_empty() { quantity_unit(&o.quantity).to_string() } else { o.unit.clone() };
            out.push(OutputSpec { name: o.name.clone(), unit, description: o.description.clone() });
        }
        out
    }
}

impl ScenarioFile {
    /// The file as TOML text (every field written, defaults included; the model switches of
    /// the discrepancy workflow, `viscous_time`, `bonded_contacts`, `strength_distribution`,
    /// only when on, so a file without them reads as before).
    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| LabError::Parse(format!("scenario '{}' as TOML: {e}", self.scenario.name)))
    }
}

/// Unit of a quantity name.
pub fn quantity_unit(q: &str) -> &'static str {
    match q {
        "position" | "displacement" => "m",
        "velocity" => "m/s",
        "angular_velocity" => "rad/s",
        "rotation" => "rad",
        "force" | "axial_force" | "shear_force" => "N",
        "torque" | "moment" => "N.m",
        "work" => "J",
        "angular_momentum" => "kg.m2/s",
        "tensile_stress" => "Pa",
        _ => "1",
    }
}
