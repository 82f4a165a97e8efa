//! What a model gives the shared fmi2 layer: its static variable table (the one source of
//! truth for modelDescription.xml, the documentation and the value-reference dispatch), its
//! metadata and the [`Model`] trait.

use std::ffi::CStr;

use super::log::Logger;
use super::types::Status;

/// Base type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarType {
    /// fmi2Real
    Real,
    /// fmi2Integer
    Integer,
    /// fmi2Boolean
    Boolean,
    /// fmi2String
    String,
}

impl VarType {
    /// Element name in modelDescription.xml.
    pub fn name(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
        }
    }
}

/// Causality of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    /// parameter
    Parameter,
    /// calculatedParameter
    CalculatedParameter,
    /// input
    Input,
    /// output
    Output,
    /// local
    Local,
}

impl Causality {
    /// Attribute value.
    pub fn name(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
        }
    }
}

/// Variability of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    /// constant
    Constant,
    /// fixed
    Fixed,
    /// tunable
    Tunable,
    /// discrete
    Discrete,
    /// continuous
    Continuous,
}

impl Variability {
    /// Attribute value.
    pub fn name(self) -> &'static str {
        match self {
            Variability::Constant => "constant",
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

/// `initial` attribute (None for inputs, where the standard forbids it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Initial {
    /// exact
    Exact,
    /// approx
    Approx,
    /// calculated
    Calculated,
}

impl Initial {
    /// Attribute value.
    pub fn name(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Approx => "approx",
            Initial::Calculated => "calculated",
        }
    }
}

/// Start value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Start {
    /// No start attribute (initial = calculated).
    None,
    /// Real start.
    Real(f64),
    /// Integer start.
    Integer(i32),
    /// Boolean start.
    Boolean(bool),
    /// String start.
    String(&'static str),
}

/// One row of the variable table.
#[derive(Clone, Copy, Debug)]
pub struct Variable<S: 'static> {
    /// Name (flat naming convention).
    pub name: &'static str,
    /// Value reference (unique over the whole table; the table is sorted by it).
    pub vr: u32,
    /// Base type.
    pub ty: VarType,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// initial.
    pub initial: Option<Initial>,
    /// Start value.
    pub start: Start,
    /// Unit (Real only), declared in UnitDefinitions.
    pub unit: Option<&'static str>,
    /// Description.
    pub description: &'static str,
    /// What the model dispatches on.
    pub slot: S,
}

impl<S> Variable<S> {
    /// `initial` as the standard defaults it (inputs behave as exact).
    pub fn effective_initial(&self) -> Initial {
        match (self.initial, self.causality) {
            (Some(i), _) => i,
            (None, Causality::Input) => Initial::Exact,
            (None, Causality::Parameter) => Initial::Exact,
            (None, _) => Initial::Calculated,
        }
    }
}

/// A unit of UnitDefinitions: name and exponents of the SI base units (kg, m, s, A, K, mol,
/// cd, rad).
#[derive(Clone, Copy, Debug)]
pub struct UnitDef {
    /// Unit name as used in `unit="..."`.
    pub name: &'static str,
    /// Exponents of kg, m, s, A, K, mol, cd, rad.
    pub base: [i32; 8],
}

/// Metadata of a model.
#[derive(Clone, Debug)]
pub struct ModelInfo {
    /// modelName.
    pub model_name: &'static str,
    /// modelIdentifier (the binary is `binaries/<platform>/<modelIdentifier>.so`).
    pub model_identifier: &'static str,
    /// description.
    pub description: &'static str,
    /// author.
    pub author: &'static str,
    /// version of the FMU.
    pub version: &'static str,
    /// license.
    pub license: &'static str,
    /// generationTool.
    pub generation_tool: &'static str,
    /// canHandleVariableCommunicationStepSize.
    pub variable_step: bool,
    /// DefaultExperiment: startTime, stopTime (stepSize is left to the importer).
    pub default_experiment: Option<(f64, f64)>,
    /// UnitDefinitions.
    pub units: &'static [UnitDef],
}

/// A failed call: status (fmi2Warning, fmi2Discard, fmi2Error) and the message naming the
/// problem. Built on failure paths only (may allocate).
#[derive(Clone, Debug, PartialEq)]
pub struct Failure {
    /// Status returned.
    pub status: Status,
    /// Message logged.
    pub message: String,
}

impl Failure {
    /// An fmi2Error.
    pub fn error(message: impl Into<String>) -> Failure {
        Failure { status: Status::Error, message: message.into() }
    }
    /// An fmi2Discard.
    pub fn discard(message: impl Into<String>) -> Failure {
        Failure { status: Status::Discard, message: message.into() }
    }
}

/// A failed fmi2DoStep: the failure and the time the model reached (the end of its last
/// good sub-step).
#[derive(Clone, Debug, PartialEq)]
pub struct StepFailure {
    /// Status and message.
    pub failure: Failure,
    /// Absolute time reached (≥ currentCommunicationPoint).
    pub reached: f64,
}

/// Where the instance is in the standard's state machine (FMI 2.0 §4.2.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// After fmi2Instantiate / fmi2Reset.
    Instantiated,
    /// Between fmi2EnterInitializationMode and fmi2ExitInitializationMode.
    InitializationMode,
    /// After a successful step (or fmi2ExitInitializationMode).
    StepComplete,
    /// After fmi2DoStep returned fmi2Discard.
    StepFailed,
    /// After fmi2CancelStep (never reached: no asynchronous steps).
    StepCanceled,
    /// After fmi2Terminate.
    Terminated,
    /// After a function returned fmi2Error.
    Error,
    /// After a function returned fmi2Fatal.
    Fatal,
}

impl Mode {
    /// Bit in a set of modes.
    pub const fn bit(self) -> u16 {
        match self {
            Mode::Instantiated => 1 << 0,
            Mode::InitializationMode => 1 << 1,
            Mode::StepComplete => 1 << 2,
            Mode::StepFailed => 1 << 3,
            Mode::StepCanceled => 1 << 4,
            Mode::Terminated => 1 << 5,
            Mode::Error => 1 << 6,
            Mode::Fatal => 1 << 7,
        }
    }

    /// Name in the standard's state diagram.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Instantiated => "instantiated",
            Mode::InitializationMode => "initializationMode",
            Mode::StepComplete => "stepComplete",
            Mode::StepFailed => "stepFailed",
            Mode::StepCanceled => "stepCanceled",
            Mode::Terminated => "terminated",
            Mode::Error => "error",
            Mode::Fatal => "fatal",
        }
    }

    /// Code in a serialized state.
    pub fn code(self) -> u8 {
        self.bit().trailing_zeros() as u8
    }

    /// From [`code`](Self::code).
    pub fn from_code(c: u8) -> Option<Mode> {
        [
            Mode::Instantiated,
            Mode::InitializationMode,
            Mode::StepComplete,
            Mode::StepFailed,
            Mode::StepCanceled,
            Mode::Terminated,
            Mode::Error,
            Mode::Fatal,
        ]
        .get(c as usize)
        .copied()
    }
}

/// A model on the shared fmi2 layer. The layer has already checked the state machine, the
/// value reference, the base type, settability and (for Reals) finiteness before it calls
/// a getter or setter.
pub trait Model: Sized + 'static {
    /// What the variable table dispatches on.
    type Slot: Copy + std::fmt::Debug + 'static;

    /// Metadata.
    fn info() -> ModelInfo;
    /// The variable table, sorted by value reference.
    fn variables() -> &'static [Variable<Self::Slot>];
    /// The GUID (stable for a given table and version; see [`super::xml::guid`]).
    fn guid() -> &'static str;

    /// A model with every variable at its start value.
    fn new() -> Self;

    /// fmi2EnterInitializationMode (after the parameters of the instantiated state are set).
    fn enter_initialization(&mut self, log: &Logger) -> Result<Status, Failure>;
    /// fmi2ExitInitializationMode.
    fn exit_initialization(&mut self, log: &Logger) -> Result<Status, Failure>;
    /// One communication step from absolute time `t` of length `h` (> 0, finite, checked).
    /// Must not allocate when it succeeds.
    fn do_step(&mut self, t: f64, h: f64, log: &Logger) -> Result<(), StepFailure>;

    /// Getters (the `mode` is the instance's current mode). Must not allocate on success.
    fn get_real(&mut self, slot: Self::Slot, mode: Mode, log: &Logger) -> Result<f64, Failure>;
    /// Integer getter.
    fn get_integer(&mut self, slot: Self::Slot, mode: Mode, log: &Logger) -> Result<i32, Failure>;
    /// Boolean getter.
    fn get_boolean(&mut self, slot: Self::Slot, mode: Mode, log: &Logger) -> Result<bool, Failure>;
    /// String getter; the string lives until the next call that changes it.
    fn get_string(&mut self, slot: Self::Slot, mode: Mode, log: &Logger) -> Result<&CStr, Failure>;

    /// Setters.
    fn set_real(&mut self, slot: Self::Slot, value: f64, mode: Mode) -> Result<(), Failure>;
    /// Integer setter.
    fn set_integer(&mut self, slot: Self::Slot, value: i32, mode: Mode) -> Result<(), Failure>;
    /// Boolean setter.
    fn set_boolean(&mut self, slot: Self::Slot, value: bool, mode: Mode) -> Result<(), Failure>;
    /// String setter.
    fn set_string(&mut self, slot: Self::Slot, value: &str, mode: Mode) -> Result<(), Failure>;

    /// Append the model's whole state to `out` (parameters, inputs, the simulation).
    fn save_state(&mut self, out: &mut Vec<u8>, log: &Logger) -> Result<(), Failure>;
    /// Restore a state written by [`save_state`](Self::save_state); on error the model is
    /// unchanged.
    fn load_state(&mut self, bytes: &[u8], log: &Logger) -> Result<(), Failure>;
}
