//! Status codes and how lab and core errors map onto them.

use maizedem_core::{Error as CoreError, Store};
use maizedem_lab::LabError;

// ------------------------------------------------------------------ status codes

/// Status returned by every maizedem call. `MAIZEDEM_OK` (0) is success; every other value
/// is an error, described further by `maizedem_last_error_message()`.
#[repr(C)]
#[allow(non_camel_case_types)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MaizedemStatus {
    /// Success.
    MAIZEDEM_OK = 0,
    /// A required pointer argument (handle, string or out-pointer) is NULL.
    MAIZEDEM_ERROR_NULL = 1,
    /// Scenario text is not valid TOML or does not match the scenario format, or a
    /// `name=value` override list is malformed.
    MAIZEDEM_ERROR_PARSE = 2,
    /// A value is invalid: NaN or infinite input, out-of-range parameter, inconsistent
    /// scenario, string that is not UTF-8, non-positive communication step.
    MAIZEDEM_ERROR_INVALID = 3,
    /// A name (built-in scenario, parameter, input, output) does not exist.
    MAIZEDEM_ERROR_UNKNOWN_NAME = 4,
    /// A fixed-capacity store of the engine (particles, bonds, contacts...) is full; raise
    /// the scenario's `[capacity]`.
    MAIZEDEM_ERROR_CAPACITY = 5,
    /// The time step is above the stability limit of the world.
    MAIZEDEM_ERROR_UNSTABLE_STEP = 6,
    /// A file could not be read or written.
    MAIZEDEM_ERROR_IO = 7,
    /// A state snapshot is corrupted, truncated, or belongs to a world of another structure.
    MAIZEDEM_ERROR_STATE = 8,
    /// An internal error (a panic was caught). The world involved must be destroyed.
    MAIZEDEM_ERROR_INTERNAL = 9,
    /// The simulation became non-finite (blew up); the world stays at the last good sub-step.
    MAIZEDEM_ERROR_NON_FINITE = 10,
    /// A caller buffer is too small; the size needed is reported where the call says so.
    MAIZEDEM_ERROR_BUFFER_TOO_SMALL = 11,
    /// An index (input, output, parameter, check, built-in scenario) is out of range.
    MAIZEDEM_ERROR_INDEX = 12,
}

use MaizedemStatus::*;

/// A failure: status and message.
#[derive(Clone, Debug)]
pub(crate) struct Fail {
    pub(crate) status: MaizedemStatus,
    pub(crate) msg: String,
}

pub(crate) type FfiResult<T = ()> = Result<T, Fail>;

pub(crate) fn fail(status: MaizedemStatus, msg: impl Into<String>) -> Fail {
    Fail { status, msg: msg.into() }
}

pub(crate) fn core_status(e: &CoreError) -> MaizedemStatus {
    match e {
        CoreError::CapacityExceeded { store: Store::State, .. } => MAIZEDEM_ERROR_BUFFER_TOO_SMALL,
        CoreError::CapacityExceeded { .. } => MAIZEDEM_ERROR_CAPACITY,
        CoreError::UnstableTimeStep { .. } => MAIZEDEM_ERROR_UNSTABLE_STEP,
        CoreError::InvalidParameter { .. } => MAIZEDEM_ERROR_INVALID,
        CoreError::InvalidIndex { .. } => MAIZEDEM_ERROR_INDEX,
        CoreError::NonFiniteState { .. } => MAIZEDEM_ERROR_NON_FINITE,
        CoreError::BufferMismatch { .. } => MAIZEDEM_ERROR_STATE,
    }
}

pub(crate) fn lab_status(e: &LabError) -> MaizedemStatus {
    match e {
        LabError::Parse(_) => MAIZEDEM_ERROR_PARSE,
        LabError::Invalid(_) => MAIZEDEM_ERROR_INVALID,
        LabError::Io(_) => MAIZEDEM_ERROR_IO,
        LabError::Unknown(_) => MAIZEDEM_ERROR_UNKNOWN_NAME,
        LabError::Core(c) => core_status(c),
    }
}

impl From<LabError> for Fail {
    fn from(e: LabError) -> Self {
        Fail { status: lab_status(&e), msg: e.to_string() }
    }
}
