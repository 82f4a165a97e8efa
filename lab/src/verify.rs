//! Running the verification scenarios against their analytic answers.

use crate::error::Result;
use crate::scenario::{Check, Scenario};

/// One compared value.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Scenario name.
    pub scenario: String,
    /// The check.
    pub check: Check,
    /// Simulated value at the end of the run.
    pub simulated: f64,
    /// Whether it is within tolerance.
    pub passed: bool,
}

/// Run `scenario` to its duration and compare every check.
pub fn run_checks(scenario: &Scenario) -> Result<Vec<Outcome>> {
    let checks = scenario.checks()?;
    let mut run = scenario.build()?;
    run.advance(scenario.duration())?;
    let mut out = Vec::new();
    for c in checks {
        let i = run.output_index(&c.output).ok_or_else(|| crate::LabError::Unknown(format!("check output '{}'", c.output)))?;
        let simulated = run.output(i)?;
        out.push(Outcome { scenario: scenario.name().to_string(), passed: c.passes(simulated), check: c, simulated });
    }
    Ok(out)
}
