//! Errors of the lab layer.

use std::fmt;

/// What went wrong, with a message naming the problem.
#[derive(Clone, Debug, PartialEq)]
pub enum LabError {
    /// The scenario text is not valid TOML or does not match the format.
    Parse(String),
    /// The scenario is well-formed but inconsistent (unknown names, bad values).
    Invalid(String),
    /// A file could not be read or written.
    Io(String),
    /// A name (scenario, parameter, input, output) does not exist.
    Unknown(String),
    /// The engine refused (capacity, unstable time step, bad value...).
    Core(maizedem_core::Error),
}

impl fmt::Display for LabError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LabError::Parse(m) => write!(f, "scenario parse error: {m}"),
            LabError::Invalid(m) => write!(f, "invalid scenario: {m}"),
            LabError::Io(m) => write!(f, "i/o error: {m}"),
            LabError::Unknown(m) => write!(f, "unknown name: {m}"),
            LabError::Core(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for LabError {}

impl LabError {
    /// An inconsistent scenario or value, with its message.
    pub fn invalid(message: impl Into<String>) -> LabError {
        LabError::Invalid(message.into())
    }
}

impl From<maizedem_core::Error> for LabError {
    fn from(e: maizedem_core::Error) -> Self {
        LabError::Core(e)
    }
}

/// Result alias of the lab layer.
pub type Result<T> = std::result::Result<T, LabError>;
