//! What a run is made from: a scenario (a name the [`catalogue`](crate::catalogue) resolves,
//! or TOML text), parameter overrides, a seed and a time step. The C ABI and the FMU both
//! parse and build through this type, so they read the same override text and give the
//! same errors.

use crate::catalogue;
use crate::error::{LabError, Result};
use crate::run::Run;
use crate::scenario::Scenario;

/// Where the scenario comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// A built-in name, an experiment (`"SC?internode=4"`) or a path to a TOML file.
    Name(String),
    /// Scenario TOML text.
    Text(String),
}

/// One run's specification.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    /// The scenario.
    pub source: Source,
    /// Named parameter overrides, applied in order (see [`Scenario::set_parameter`]).
    pub overrides: Vec<(String, f64)>,
    /// Seed of packing and bond strengths (None: the scenario's own).
    pub seed: Option<u64>,
    /// Nominal time step (s) (None: the scenario's own `numerics.dt`, or `dt_safety` × the
    /// stability limit).
    pub dt: Option<f64>,
}

impl RunSpec {
    /// A spec of the scenario `name` (built-in, experiment or path) with nothing changed.
    pub fn named(name: &str) -> RunSpec {
        RunSpec { source: Source::Name(name.to_string()), overrides: Vec::new(), seed: None, dt: None }
    }

    /// A spec of scenario TOML text with nothing changed.
    pub fn text(toml: &str) -> RunSpec {
        RunSpec { source: Source::Text(toml.to_string()), overrides: Vec::new(), seed: None, dt: None }
    }

    /// Parse override text: `name=value` items separated by `;` or newlines; blanks around
    /// items and empty items are ignored. The values are checked when they are applied.
    pub fn parse_overrides(text: &str) -> Result<Vec<(String, f64)>> {
        let mut out = Vec::new();
        for item in text.split([';', '\n']) {
            let item = item.trim();
            if item.is_empty() {
                continue;
            }
            let (name, value) = item.split_once('=').ok_or_else(|| LabError::Parse(format!("override '{item}' is not name=value")))?;
            let (name, value) = (name.trim(), value.trim());
            if name.is_empty() {
                return Err(LabError::Parse(format!("override '{item}' has an empty name")));
            }
            let x: f64 = value.parse().map_err(|_| LabError::Parse(format!("override '{item}': '{value}' is not a number")))?;
            out.push((name.to_string(), x));
        }
        Ok(out)
    }

    /// This spec with the overrides of `text` added (see [`parse_overrides`](Self::parse_overrides)).
    pub fn with_overrides(mut self, text: &str) -> Result<RunSpec> {
        self.overrides.extend(Self::parse_overrides(text)?);
        Ok(self)
    }

    /// The scenario with the seed, the time step and the overrides applied, in that order.
    pub fn scenario(&self) -> Result<Scenario> {
        let mut s = match &self.source {
            Source::Name(n) => catalogue::load(n)?,
            Source::Text(t) => Scenario::from_toml_str(t)?,
        };
        if let Some(seed) = self.seed {
            s.set_seed(seed);
        }
        if let Some(dt) = self.dt {
            s.set_parameter("numerics.dt", dt).map_err(|e| context(&format!("dt = {dt}"), e))?;
        }
        for (name, value) in &self.overrides {
            s.set_parameter(name, *value).map_err(|e| context(&format!("override {name} = {value}"), e))?;
        }
        Ok(s)
    }

    /// The scenario and its built run.
    pub fn build(&self) -> Result<(Scenario, Run)> {
        let s = self.scenario()?;
        let run = Run::build(&s)?;
        Ok((s, run))
    }
}

/// `e` with `what` in front of its message (the variant, hence the status code, kept).
fn context(what: &str, e: LabError) -> LabError {
    match e {
        LabError::Parse(m) => LabError::Parse(format!("{what}: {m}")),
        LabError::Invalid(m) => LabError::Invalid(format!("{what}: {m}")),
        LabError::Io(m) => LabError::Io(format!("{what}: {m}")),
        LabError::Unknown(m) => LabError::Unknown(format!("{what}: {m}")),
        core @ LabError::Core(_) => core,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_are_split_on_semicolons_and_newlines_and_trimmed() {
        let o = RunSpec::parse_overrides(" a.b = 1 ;\n c=2e3;; \n").unwrap();
        assert_eq!(o, vec![("a.b".to_string(), 1.0), ("c".to_string(), 2000.0)]);
        assert_eq!(RunSpec::parse_overrides("bond_class.x.tensile_strength=inf").unwrap()[0].1, f64::INFINITY);
        for bad in ["a", "=1", "a=fast"] {
            assert!(matches!(RunSpec::parse_overrides(bad), Err(LabError::Parse(_))), "{bad}");
        }
    }

    #[test]
    fn a_spec_applies_seed_dt_and_overrides_and_names_the_bad_one() {
        let mut spec = RunSpec::named("cantilever").with_overrides("scenario.duration=0.02").unwrap();
        spec.seed = Some(7);
        spec.dt = Some(1e-6);
        let s = spec.scenario().unwrap();
        assert_eq!((s.file().numerics.seed, s.file().numerics.dt, s.duration()), (7, 1e-6, 0.02));
        let bad = RunSpec::named("cantilever").with_overrides("material.nothing.density=1").unwrap();
        let e = bad.scenario().unwrap_err();
        assert!(matches!(&e, LabError::Unknown(m) if m.contains("override material.nothing.density = 1")), "{e}");
    }
}
