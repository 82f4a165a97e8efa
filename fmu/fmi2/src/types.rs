//! The C types of FMI 2.0, declared to match `fmi2TypesPlatform.h` and
//! `fmi2FunctionTypes.h` of the standard exactly (x86_64 / aarch64 Linux: `int` is `i32`,
//! enums are `int`-sized).

use std::ffi::{c_char, c_int, c_uint, c_void};

/// `fmi2Component`: the instance pointer handed to the importer.
pub type Component = *mut c_void;
/// `fmi2ComponentEnvironment`: the importer's pointer passed back to its callbacks.
pub type ComponentEnvironment = *mut c_void;
/// `fmi2FMUstate`.
pub type FmuState = *mut c_void;
/// `fmi2ValueReference`.
pub type ValueReference = c_uint;
/// `fmi2Real`.
pub type Real = f64;
/// `fmi2Integer`.
pub type Integer = c_int;
/// `fmi2Boolean` (an `int`; 0 = false).
pub type Boolean = c_int;
/// `fmi2Char`.
pub type Char = c_char;
/// `fmi2String`.
pub type FmiString = *const c_char;
/// `fmi2Byte`.
pub type Byte = c_char;

/// `fmi2True`.
pub const TRUE: Boolean = 1;
/// `fmi2False`.
pub const FALSE: Boolean = 0;

/// `fmi2Status`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Status {
    /// fmi2OK
    Ok = 0,
    /// fmi2Warning
    Warning = 1,
    /// fmi2Discard
    Discard = 2,
    /// fmi2Error
    Error = 3,
    /// fmi2Fatal
    Fatal = 4,
    /// fmi2Pending
    Pending = 5,
}

impl Status {
    /// The standard's name (`fmi2OK`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "fmi2OK",
            Status::Warning => "fmi2Warning",
            Status::Discard => "fmi2Discard",
            Status::Error => "fmi2Error",
            Status::Fatal => "fmi2Fatal",
            Status::Pending => "fmi2Pending",
        }
    }
}

/// `fmi2Type` (a C enum, `int`-sized) as received: a transparent `int`, so that an
/// out-of-range value is not UB. A type of its own (not `c_int`) so that the C prototypes
/// generated from the export table say `fmi2Type` where the standard's header does.
#[repr(transparent)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FmuType(pub c_int);

/// `fmi2Type`: fmi2ModelExchange.
pub const MODEL_EXCHANGE: FmuType = FmuType(0);
/// `fmi2Type`: fmi2CoSimulation.
pub const CO_SIMULATION: FmuType = FmuType(1);

/// `fmi2StatusKind` (a C enum, `int`-sized) as received: a transparent `int` (an
/// out-of-range value is not UB); values in [`status_kind`].
#[repr(transparent)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StatusKind(pub c_int);

/// `fmi2StatusKind` values.
pub mod status_kind {
    /// fmi2DoStepStatus
    pub const DO_STEP_STATUS: i32 = 0;
    /// fmi2PendingStatus
    pub const PENDING_STATUS: i32 = 1;
    /// fmi2LastSuccessfulTime
    pub const LAST_SUCCESSFUL_TIME: i32 = 2;
    /// fmi2Terminated
    pub const TERMINATED: i32 = 3;
}

/// `fmi2CallbackLogger`: `void (*)(env, instanceName, status, category, message, ...)`.
/// The message is a printf format; the FMU never passes variadic arguments and escapes
/// every `%` in its messages as `%%`.
pub type CallbackLogger = Option<
    unsafe extern "C" fn(ComponentEnvironment, FmiString, Status, FmiString, FmiString, ...),
>;
/// `fmi2CallbackAllocateMemory`.
pub type CallbackAllocateMemory = Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>;
/// `fmi2CallbackFreeMemory`.
pub type CallbackFreeMemory = Option<unsafe extern "C" fn(*mut c_void)>;
/// `fmi2StepFinished`.
pub type StepFinished = Option<unsafe extern "C" fn(ComponentEnvironment, Status)>;

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct CallbackFunctions {
    /// logger
    pub logger: CallbackLogger,
    /// allocateMemory (never used: canNotUseMemoryManagementFunctions = true)
    pub allocate_memory: CallbackAllocateMemory,
    /// freeMemory (never used)
    pub free_memory: CallbackFreeMemory,
    /// stepFinished (never used: no asynchronous steps)
    pub step_finished: StepFinished,
    /// componentEnvironment
    pub component_environment: ComponentEnvironment,
}

/// A logger that takes the five named arguments of `fmi2CallbackLogger` and no variadic ones.
pub type PlainLogger = unsafe extern "C" fn(ComponentEnvironment, FmiString, Status, FmiString, FmiString);

impl CallbackFunctions {
    /// Callbacks with only `logger` (no memory functions: the FMUs never call them), for Rust
    /// importers and tests.
    pub fn with_logger(logger: PlainLogger) -> CallbackFunctions {
        type Variadic = unsafe extern "C" fn(ComponentEnvironment, FmiString, Status, FmiString, FmiString, ...);
        // SAFETY: the layer formats its messages itself and passes no variadic arguments (a `%`
        // is escaped), and on the C ABI of x86-64 and aarch64 a callee that reads only its
        // named arguments is called as the variadic type says.
        let logger = unsafe { core::mem::transmute::<PlainLogger, Variadic>(logger) };
        CallbackFunctions { logger: Some(logger), allocate_memory: None, free_memory: None, step_finished: None, component_environment: core::ptr::null_mut() }
    }
}

/// `fmi2EventInfo` (Model Exchange only; declared for the signature of fmi2NewDiscreteStates).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct EventInfo {
    /// newDiscreteStatesNeeded
    pub new_discrete_states_needed: Boolean,
    /// terminateSimulation
    pub terminate_simulation: Boolean,
    /// nominalsOfContinuousStatesChanged
    pub nominals_of_continuous_states_changed: Boolean,
    /// valuesOfContinuousStatesChanged
    pub values_of_continuous_states_changed: Boolean,
    /// nextEventTimeDefined
    pub next_event_time_defined: Boolean,
    /// nextEventTime
    pub next_event_time: Real,
}
