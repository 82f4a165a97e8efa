//! DC — placeholder until the experiment is built (it refuses with a clear error).

use super::Options;
use crate::error::{LabError, Result};
use crate::scenario::ScenarioFile;

/// Build the DC scenario.
pub fn build(_o: &Options) -> Result<ScenarioFile> {
    Err(LabError::Unknown("experiment DC is not available yet".into()))
}
