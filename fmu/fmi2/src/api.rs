//! The fmi2 functions, generic over a [`Model`]; [`fmi2_export!`](crate::fmi2_export) turns
//! them into the exported `extern "C"` symbols.
//!
//! Every entry point: checks the component pointer, checks the call against the standard's
//! state machine (a call out of order → fmi2Error, state `error`), logs the call under
//! `logCalls`, runs inside `catch_unwind` (a panic → fmi2Fatal, state `fatal`), and logs every
//! non-OK status with a message naming the problem. After fmi2Error the instance is in state
//! `error`: as the standard says, only fmi2Get* (for diagnosis), fmi2SetFMUstate (roll back to a
//! state taken earlier), fmi2Reset, fmi2FreeInstance, fmi2SetDebugLogging and the other FMU-state
//! functions are accepted there.
//!
//! # Safety
//!
//! Every function here is `unsafe` for the reason the C API is: the importer passes raw
//! pointers (the component from fmi2Instantiate, arrays of `nvr` elements, NUL-terminated
//! strings) that must be valid as the FMI 2.0 standard requires. NULL pointers are checked and
//! answered with fmi2Error.
#![allow(clippy::missing_safety_doc)]
#![allow(clippy::neg_cmp_op_on_partial_ord)] // `!(x > 0.0)` deliberately also catches NaN

use std::any::Any;
use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use super::log::{self, Logger};
use super::spec::{Causality, Failure, Initial, Mode, Model, VarType, Variability, Variable};
use super::types::*;

const MAGIC: u64 = 0x4d41_495a_4546_4d55; // "MAIZEFMU"
/// First bytes of a serialized FMU state.
pub const SERIAL_MAGIC: &[u8; 8] = b"MZFMUST1";

/// One FMU instance.
pub struct Instance<M: Model> {
    magic: u64,
    /// Logger on the importer's callback.
    pub log: Logger,
    /// State-machine mode.
    pub mode: Mode,
    /// The model.
    pub model: M,
    start_time: f64,
    stop_time: Option<f64>,
    time: f64,
    last_successful_time: f64,
    last_step_status: Status,
    /// The state objects this instance handed out and has not freed yet: a pointer is taken
    /// as a state only when it is listed here (an unknown one is never dereferenced), and
    /// fmi2FreeInstance frees those the importer did not.
    states: Vec<*mut StateBox>,
}

/// A state object handed out by fmi2GetFMUstate or fmi2DeSerializeFMUstate: the serialized
/// bytes.
struct StateBox {
    bytes: Vec<u8>,
}

// ------------------------------------------------------------------ mode sets

const fn set(modes: &[Mode]) -> u16 {
    let mut s = 0;
    let mut i = 0;
    while i < modes.len() {
        s |= modes[i].bit();
        i += 1;
    }
    s
}

// The sets are the columns of the standard's table of allowed calls for Co-Simulation (FMI
// 2.0.x §4.2.4 "State Machine of Calling Sequence from Master to Slave"; the same table is
// data in tests/fmu/fmi2_cs_states.toml and tested cell by cell). stepInProgress is not a
// mode here: no step is ever asynchronous (canRunAsynchronuously = false).
use Mode::*;
/// Every mode but fatal (fmi2SetDebugLogging, fmi2Reset, fmi2FreeInstance, the FMU-state
/// functions).
const LIVE: u16 = set(&[Instantiated, InitializationMode, StepComplete, StepFailed, StepCanceled, Terminated, Error]);
/// fmi2GetReal/Integer/Boolean/String, fmi2GetDirectionalDerivative (conditions 2, 7, 8).
const GET: u16 = set(&[InitializationMode, StepComplete, StepFailed, StepCanceled, Terminated, Error]);
/// fmi2SetReal/Integer/Boolean/String (conditions 1, 3, 6: see `settable`),
/// fmi2SetRealInputDerivatives.
const SET: u16 = set(&[Instantiated, InitializationMode, StepComplete]);
/// fmi2Terminate: stepComplete and stepFailed only (not stepCanceled, not error).
const TERMINATE: u16 = set(&[StepComplete, StepFailed]);
/// fmi2GetStatus and fmi2Get{Real,Integer,Boolean,String}Status: stepComplete, stepFailed,
/// terminated (and stepInProgress); not stepCanceled, not error.
const STATUS_MODES: u16 = set(&[StepComplete, StepFailed, Terminated]);
/// fmi2GetRealOutputDerivatives: stepComplete, stepFailed (8), stepCanceled, terminated,
/// error (7).
const OUTPUT_DERIVATIVES: u16 = set(&[StepComplete, StepFailed, StepCanceled, Terminated, Error]);
/// fmi2CancelStep: stepInProgress only, which never exists here: no mode allows it.
const CANCEL: u16 = 0;

fn panic_text(p: &(dyn Any + Send)) -> &str {
    if let Some(s) = p.downcast_ref::<&str>() {
        s
    } else if let Some(s) = p.downcast_ref::<String>() {
        s
    } else {
        "unknown panic"
    }
}

unsafe fn instance<'a, M: Model>(c: Component) -> Option<&'a mut Instance<M>> {
    if c.is_null() {
        return None;
    }
    let inst = &mut *(c as *mut Instance<M>);
    if inst.magic != MAGIC {
        return None;
    }
    Some(inst)
}

/// Run `body` on the instance if `fname` is allowed in its mode; turn failures into the
/// status, the logged message and the next mode.
unsafe fn call<M: Model>(
    c: Component,
    fname: &'static str,
    allowed: u16,
    body: impl FnOnce(&mut Instance<M>) -> Result<Status, Failure>,
) -> Status {
    let Some(inst) = instance::<M>(c) else {
        // No instance to log through.
        return Status::Error;
    };
    if inst.mode == Mode::Fatal {
        inst.log.status(
            Status::Fatal,
            format_args!("{fname}: illegal call sequence: no function is allowed in state fatal (FMI 2.0 §4.2.4): the instance was irreparably corrupted by an earlier fmi2Fatal"),
        );
        return Status::Fatal;
    }
    if allowed & inst.mode.bit() == 0 {
        let note = if allowed == CANCEL {
            "; it is allowed only in stepInProgress, and no step is ever in progress (canRunAsynchronuously = false): nothing to cancel"
        } else {
            ""
        };
        inst.log.error(format_args!(
            "{fname}: illegal call sequence: {fname} is not allowed in state {} (FMI 2.0 §4.2.4){note} (the instance is now in state error)",
            inst.mode.name()
        ));
        inst.mode = Mode::Error;
        return Status::Error;
    }
    let r = catch_unwind(AssertUnwindSafe(|| body(&mut *inst)));
    match r {
        Ok(Ok(s)) => s,
        Ok(Err(f)) => {
            if f.status >= Status::Error {
                inst.mode = Mode::Error;
            }
            inst.log.status(f.status, format_args!("{fname}: {}", f.message));
            f.status
        }
        Err(p) => {
            inst.mode = Mode::Fatal;
            inst.log.status(Status::Fatal, format_args!("{fname}: internal error (panic): {}", panic_text(&*p)));
            Status::Fatal
        }
    }
}

fn lookup<M: Model>(vr: u32, ty: VarType) -> Result<&'static Variable<M::Slot>, Failure> {
    let vars = M::variables();
    let v = vars
        .binary_search_by_key(&vr, |v| v.vr)
        .map(|i| &vars[i])
        .map_err(|_| Failure::error(format!("unknown value reference {vr}")))?;
    if v.ty != ty {
        return Err(Failure::error(format!(
            "value reference {vr} is '{}' of type {}, not {}",
            v.name,
            v.ty.name(),
            ty.name()
        )));
    }
    Ok(v)
}

fn settable<S>(v: &Variable<S>, mode: Mode) -> bool {
    let init = v.effective_initial();
    match mode {
        Mode::Instantiated => v.variability != Variability::Constant && matches!(init, Initial::Exact | Initial::Approx),
        Mode::InitializationMode => {
            (v.variability != Variability::Constant && init == Initial::Exact) || v.causality == Causality::Input
        }
        Mode::StepComplete => {
            (v.causality == Causality::Parameter && v.variability == Variability::Tunable) || v.causality == Causality::Input
        }
        _ => false,
    }
}

fn check_settable<S>(v: &Variable<S>, mode: Mode) -> Result<(), Failure> {
    if settable(v, mode) {
        Ok(())
    } else {
        Err(Failure::error(format!(
            "variable '{}' (vr {}, causality {}, variability {}) cannot be set in state {}",
            v.name,
            v.vr,
            v.causality.name(),
            v.variability.name(),
            mode.name()
        )))
    }
}

unsafe fn slices<'a, A, B>(a: *const A, n: usize, b: *mut B, fname: &str) -> Result<(&'a [A], &'a mut [B]), Failure> {
    if n == 0 {
        return Ok((&[], &mut []));
    }
    if a.is_null() {
        return Err(Failure::error(format!("{fname}: vr is NULL but nvr = {n}")));
    }
    if b.is_null() {
        return Err(Failure::error(format!("{fname}: value is NULL but nvr = {n}")));
    }
    Ok((std::slice::from_raw_parts(a, n), std::slice::from_raw_parts_mut(b, n)))
}

unsafe fn slices_in<'a, A, B>(a: *const A, n: usize, b: *const B, fname: &str) -> Result<(&'a [A], &'a [B]), Failure> {
    if n == 0 {
        return Ok((&[], &[]));
    }
    if a.is_null() {
        return Err(Failure::error(format!("{fname}: vr is NULL but nvr = {n}")));
    }
    if b.is_null() {
        return Err(Failure::error(format!("{fname}: value is NULL but nvr = {n}")));
    }
    Ok((std::slice::from_raw_parts(a, n), std::slice::from_raw_parts(b, n)))
}

unsafe fn c_str<'a>(p: *const c_char) -> Option<&'a str> {
    if p.is_null() {
        None
    } else {
        CStr::from_ptr(p).to_str().ok()
    }
}

// ------------------------------------------------------------------ platform / version

/// fmi2GetTypesPlatform.
pub fn get_types_platform() -> *const c_char {
    c"default".as_ptr()
}

/// fmi2GetVersion.
pub fn get_version() -> *const c_char {
    c"2.0".as_ptr()
}

// ------------------------------------------------------------------ life cycle

/// fmi2Instantiate: NULL (with a logged message where a logger was given) on a NULL
/// instance name or callback struct, a missing logger, fmuType ≠ fmi2CoSimulation or a
/// GUID that is not this binary's.
pub unsafe fn instantiate<M: Model>(
    instance_name: FmiString,
    fmu_type: FmuType,
    guid: FmiString,
    _resource_location: FmiString,
    functions: *const CallbackFunctions,
    _visible: Boolean,
    logging_on: Boolean,
) -> Component {
    let r = catch_unwind(|| {
        if functions.is_null() {
            eprintln!("fmi2Instantiate: functions (fmi2CallbackFunctions*) is NULL; no instance created");
            return std::ptr::null_mut();
        }
        let f = *functions;
        if f.logger.is_none() {
            eprintln!("fmi2Instantiate: functions->logger is NULL; no instance created");
            return std::ptr::null_mut();
        }
        let name_ok = !instance_name.is_null();
        let name = if name_ok { CStr::from_ptr(instance_name).to_owned() } else { CString::from(c"?") };
        let enabled = if logging_on != FALSE { log::ALL } else { log::STATUS };
        let log = Logger::new(f.logger, f.component_environment, name, enabled);
        let id = M::info().model_identifier;
        if !name_ok {
            log.error(format_args!("fmi2Instantiate: instanceName is NULL; no instance created"));
            return std::ptr::null_mut();
        }
        if fmu_type != CO_SIMULATION {
            log.error(format_args!(
                "fmi2Instantiate: fmuType = {} ({}), but {id} supports Co-Simulation (fmi2CoSimulation = 1) only; no instance created",
                fmu_type.0,
                if fmu_type == MODEL_EXCHANGE { "fmi2ModelExchange" } else { "not a valid fmi2Type" }
            ));
            return std::ptr::null_mut();
        }
        let expected = M::guid();
        match c_str(guid) {
            Some(g) if g == expected => {}
            Some(g) => {
                log.error(format_args!(
                    "fmi2Instantiate: wrong GUID '{g}': this {id} binary has GUID '{expected}' (modelDescription.xml does not belong to this binary); no instance created"
                ));
                return std::ptr::null_mut();
            }
            None => {
                log.error(format_args!("fmi2Instantiate: fmuGUID is NULL or not UTF-8; expected '{expected}'; no instance created"));
                return std::ptr::null_mut();
            }
        }
        log.info(format_args!("fmi2Instantiate: {id} instance created (GUID {expected}, loggingOn = {logging_on})"));
        let inst = Box::new(Instance::<M> {
            magic: MAGIC,
            log,
            mode: Mode::Instantiated,
            model: M::new(),
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            last_successful_time: 0.0,
            last_step_status: Status::Ok,
            states: Vec::new(),
        });
        Box::into_raw(inst) as Component
    });
    r.unwrap_or(std::ptr::null_mut())
}

/// fmi2FreeInstance (accepted in every mode, fatal included).
pub unsafe fn free_instance<M: Model>(c: Component) {
    let _ = catch_unwind(|| {
        if let Some(inst) = instance::<M>(c) {
            if inst.mode == Mode::Fatal {
                // FMI 2.0 §4.2.4: not even fmi2FreeInstance is allowed in state fatal. It
                // returns nothing, so the breach can only be logged; the memory is freed
                // all the same (the instance is dead either way).
                inst.log.error(format_args!(
                    "fmi2FreeInstance: illegal call sequence: fmi2FreeInstance is not allowed in state fatal (FMI 2.0 §4.2.4); the instance is freed all the same"
                ));
            }
            inst.log.info(format_args!("fmi2FreeInstance"));
            inst.magic = 0;
            // FMI 2.0 (2.1.5): fmi2FreeInstance frees everything the interface allocated,
            // the FMU states the importer did not free included.
            for s in inst.states.drain(..) {
                drop(Box::from_raw(s));
            }
            drop(Box::from_raw(c as *mut Instance<M>));
        }
    });
}

/// fmi2SetDebugLogging: nCategories = 0 switches every category on or off; otherwise the
/// named ones (`logAll` = all). An unknown name → fmi2Error.
pub unsafe fn set_debug_logging<M: Model>(c: Component, logging_on: Boolean, n: usize, categories: *const FmiString) -> Status {
    call::<M>(c, "fmi2SetDebugLogging", LIVE, |inst| {
        inst.log.info(format_args!("fmi2SetDebugLogging(loggingOn = {logging_on}, nCategories = {n})"));
        if n == 0 {
            inst.log.enabled = if logging_on != FALSE { log::ALL } else { 0 };
            return Ok(Status::Ok);
        }
        if categories.is_null() {
            return Err(Failure::error(format!("categories is NULL but nCategories = {n}")));
        }
        let mut mask = 0;
        for k in 0..n {
            let p = *categories.add(k);
            let Some(name) = c_str(p) else {
                return Err(Failure::error(format!("categories[{k}] is NULL or not UTF-8")));
            };
            let Some(b) = log::category_mask(name) else {
                let known: Vec<&str> = log::CATEGORIES.iter().map(|c| c.0).collect();
                return Err(Failure::error(format!("unknown log category '{name}' (known: {})", known.join(", "))));
            };
            mask |= b;
        }
        if logging_on != FALSE {
            inst.log.enabled |= mask;
        } else {
            inst.log.enabled &= !mask;
        }
        Ok(Status::Ok)
    })
}

/// fmi2SetupExperiment (state instantiated): startTime must be finite, stopTime (if
/// defined) finite and ≥ startTime. The tolerance is ignored (fixed-step engine).
pub unsafe fn setup_experiment<M: Model>(
    c: Component,
    tolerance_defined: Boolean,
    tolerance: Real,
    start_time: Real,
    stop_time_defined: Boolean,
    stop_time: Real,
) -> Status {
    call::<M>(c, "fmi2SetupExperiment", Instantiated.bit(), |inst| {
        inst.log.info(format_args!(
            "fmi2SetupExperiment(toleranceDefined = {tolerance_defined}, tolerance = {tolerance}, startTime = {start_time}, stopTimeDefined = {stop_time_defined}, stopTime = {stop_time})"
        ));
        if !start_time.is_finite() {
            return Err(Failure::error(format!("startTime = {start_time} is not finite")));
        }
        if stop_time_defined != FALSE && !(stop_time.is_finite() && stop_time >= start_time) {
            return Err(Failure::error(format!("stopTime = {stop_time} must be finite and ≥ startTime = {start_time}")));
        }
        inst.start_time = start_time;
        inst.time = start_time;
        inst.last_successful_time = start_time;
        inst.stop_time = if stop_time_defined != FALSE { Some(stop_time) } else { None };
        Ok(Status::Ok)
    })
}

/// fmi2EnterInitializationMode.
pub unsafe fn enter_initialization_mode<M: Model>(c: Component) -> Status {
    call::<M>(c, "fmi2EnterInitializationMode", Instantiated.bit(), |inst| {
        inst.log.info(format_args!("fmi2EnterInitializationMode"));
        let s = inst.model.enter_initialization(&inst.log)?;
        inst.mode = Mode::InitializationMode;
        inst.time = inst.start_time;
        Ok(s)
    })
}

/// fmi2ExitInitializationMode.
pub unsafe fn exit_initialization_mode<M: Model>(c: Component) -> Status {
    call::<M>(c, "fmi2ExitInitializationMode", InitializationMode.bit(), |inst| {
        inst.log.info(format_args!("fmi2ExitInitializationMode"));
        let s = inst.model.exit_initialization(&inst.log)?;
        inst.mode = Mode::StepComplete;
        inst.last_successful_time = inst.time;
        Ok(s)
    })
}

/// fmi2Terminate.
pub unsafe fn terminate<M: Model>(c: Component) -> Status {
    call::<M>(c, "fmi2Terminate", TERMINATE, |inst| {
        inst.log.info(format_args!("fmi2Terminate"));
        inst.mode = Mode::Terminated;
        Ok(Status::Ok)
    })
}

/// fmi2Reset: back to state instantiated with every variable at its start value.
pub unsafe fn reset<M: Model>(c: Component) -> Status {
    call::<M>(c, "fmi2Reset", LIVE, |inst| {
        inst.log.info(format_args!("fmi2Reset"));
        inst.model = M::new();
        inst.mode = Mode::Instantiated;
        inst.start_time = 0.0;
        inst.stop_time = None;
        inst.time = 0.0;
        inst.last_successful_time = 0.0;
        inst.last_step_status = Status::Ok;
        Ok(Status::Ok)
    })
}

// ------------------------------------------------------------------ values

/// fmi2GetReal.
pub unsafe fn get_real<M: Model>(c: Component, vr: *const ValueReference, nvr: usize, value: *mut Real) -> Status {
    call::<M>(c, "fmi2GetReal", GET, |inst| {
        if inst.log.enabled(log::Category::Calls) {
            inst.log.info(format_args!("fmi2GetReal(nvr = {nvr})"));
        }
        let (vrs, vals) = slices(vr, nvr, value, "fmi2GetReal")?;
        for (r, out) in vrs.iter().zip(vals.iter_mut()) {
            let v = lookup::<M>(*r, VarType::Real)?;
            *out = inst.model.get_real(v.slot, inst.mode, &inst.log)?;
        }
        Ok(Status::Ok)
    })
}

/// fmi2GetInteger.
pub unsafe fn get_integer<M: Model>(c: Component, vr: *const ValueReference, nvr: usize, value: *mut Integer) -> Status {
    call::<M>(c, "fmi2GetInteger", GET, |inst| {
        if inst.log.enabled(log::Category::Calls) {
            inst.log.info(format_args!("fmi2GetInteger(nvr = {nvr})"));
        }
        let (vrs, vals) = slices(vr, nvr, value, "fmi2GetInteger")?;
        for (r, out) in vrs.iter().zip(vals.iter_mut()) {
            let v = lookup::<M>(*r, VarType::Integer)?;
            *out = inst.model.get_integer(v.slot, inst.mode, &inst.log)?;
        }
        Ok(Status::Ok)
    })
}

/// fmi2GetBoolean.
pub unsafe fn get_boolean<M: Model>(c: Component, vr: *const ValueReference, nvr: usize, value: *mut Boolean) -> Status {
    call::<M>(c, "fmi2GetBoolean", GET, |inst| {
        if inst.log.enabled(log::Category::Calls) {
            inst.log.info(format_args!("fmi2GetBoolean(nvr = {nvr})"));
        }
        let (vrs, vals) = slices(vr, nvr, value, "fmi2GetBoolean")?;
        for (r, out) in vrs.iter().zip(vals.iter_mut()) {
            let v = lookup::<M>(*r, VarType::Boolean)?;
            *out = if inst.model.get_boolean(v.slot, inst.mode, &inst.log)? { TRUE } else { FALSE };
        }
        Ok(Status::Ok)
    })
}

/// fmi2GetString: the pointers stay valid until the next call that changes the variable.
pub unsafe fn get_string<M: Model>(c: Component, vr: *const ValueReference, nvr: usize, value: *mut FmiString) -> Status {
    call::<M>(c, "fmi2GetString", GET, |inst| {
        inst.log.info(format_args!("fmi2GetString(nvr = {nvr})"));
        let (vrs, vals) = slices(vr, nvr, value, "fmi2GetString")?;
        for (r, out) in vrs.iter().zip(vals.iter_mut()) {
            let v = lookup::<M>(*r, VarType::String)?;
            *out = inst.model.get_string(v.slot, inst.mode, &inst.log)?.as_ptr();
        }
        Ok(Status::Ok)
    })
}

/// fmi2SetReal: every value must be finite.
pub unsafe fn set_real<M: Model>(c: Component, vr: *const ValueReference, nvr: usize, value: *const Real) -> Status {
    call::<M>(c, "fmi2SetReal", SET, |inst| {
        if inst.log.enabled(log::Category::Calls) {
            inst.log.info(format_args!("fmi2SetReal(nvr = {nvr})"));
        }
        let (vrs, vals) = slices_in(vr, nvr, value, "fmi2SetReal")?;
        for (r, x) in vrs.iter().zip(vals.iter()) {
            let v = lookup::<M>(*r, VarType::Real)?;
            check_settable(v, inst.mode)?;
            if !x.is_finite() {
                return Err(Failure::error(format!("{} (vr {}) = {x} rejected: the value is not finite", v.name, v.vr)));
            }
            inst.model.set_real(v.slot, *x, inst.mode)?;
        }
        Ok(Status::Ok)
    })
}

/// fmi2SetInteger.
pub unsafe fn set_integer<M: Model>(c: Component, vr: *const ValueReference, nvr: usize, value: *const Integer) -> Status {
    call::<M>(c, "fmi2SetInteger", SET, |inst| {
        inst.log.info(format_args!("fmi2SetInteger(nvr = {nvr})"));
        let (vrs, vals) = slices_in(vr, nvr, value, "fmi2SetInteger")?;
        for (r, x) in vrs.iter().zip(vals.iter()) {
            let v = lookup::<M>(*r, VarType::Integer)?;
            check_settable(v, inst.mode)?;
            inst.model.set_integer(v.slot, *x, inst.mode)?;
        }
        Ok(Status::Ok)
    })
}

/// fmi2SetBoolean.
pub unsafe fn set_boolean<M: Model>(c: Component, vr: *const ValueReference, nvr: usize, value: *const Boolean) -> Status {
    call::<M>(c, "fmi2SetBoolean", SET, |inst| {
        inst.log.info(format_args!("fmi2SetBoolean(nvr = {nvr})"));
        let (vrs, vals) = slices_in(vr, nvr, value, "fmi2SetBoolean")?;
        for (r, x) in vrs.iter().zip(vals.iter()) {
            let v = lookup::<M>(*r, VarType::Boolean)?;
            check_settable(v, inst.mode)?;
            inst.model.set_boolean(v.slot, *x != FALSE, inst.mode)?;
        }
        Ok(Status::Ok)
    })
}

/// fmi2SetString: NULL or non-UTF-8 strings → fmi2Error.
pub unsafe fn set_string<M: Model>(c: Component, vr: *const ValueReference, nvr: usize, value: *const FmiString) -> Status {
    call::<M>(c, "fmi2SetString", SET, |inst| {
        inst.log.info(format_args!("fmi2SetString(nvr = {nvr})"));
        let (vrs, vals) = slices_in(vr, nvr, value, "fmi2SetString")?;
        for (r, p) in vrs.iter().zip(vals.iter()) {
            let v = lookup::<M>(*r, VarType::String)?;
            check_settable(v, inst.mode)?;
            if p.is_null() {
                return Err(Failure::error(format!("{} (vr {}): the string is NULL", v.name, v.vr)));
            }
            let Ok(s) = CStr::from_ptr(*p).to_str() else {
                return Err(Failure::error(format!("{} (vr {}): the string is not UTF-8", v.name, v.vr)));
            };
            inst.model.set_string(v.slot, s, inst.mode)?;
        }
        Ok(Status::Ok)
    })
}

// ------------------------------------------------------------------ stepping

/// fmi2DoStep (state stepComplete). communicationStepSize must be finite and > 0,
/// currentCommunicationPoint must be the FMU's time (within 1e-9 relative), the step must
/// not end after a defined stopTime. A model failure with fmi2Discard leaves the instance in
/// stepFailed at the last good sub-step (see fmi2GetRealStatus(fmi2LastSuccessfulTime)).
pub unsafe fn do_step<M: Model>(c: Component, t: Real, h: Real, _no_set_prior: Boolean) -> Status {
    call::<M>(c, "fmi2DoStep", StepComplete.bit(), |inst| {
        if inst.log.enabled(log::Category::Calls) {
            inst.log.info(format_args!("fmi2DoStep(currentCommunicationPoint = {t}, communicationStepSize = {h})"));
        }
        if !(h.is_finite() && h > 0.0) {
            return Err(Failure::error(format!("communicationStepSize = {h} s rejected: it must be finite and > 0")));
        }
        let tol = 1e-9 * inst.time.abs().max(h).max(1e-300);
        if !t.is_finite() || (t - inst.time).abs() > tol {
            return Err(Failure::error(format!(
                "currentCommunicationPoint = {t} s, but the FMU is at t = {} s (steps must follow each other)",
                inst.time
            )));
        }
        let end = inst.time + h;
        if let Some(stop) = inst.stop_time {
            if end > stop + 1e-9 * stop.abs().max(h) {
                return Err(Failure::error(format!("the step would end at t = {end} s, after stopTime = {stop} s")));
            }
        }
        let start = inst.time;
        match inst.model.do_step(start, h, &inst.log) {
            Ok(()) => {
                inst.time = end;
                inst.last_successful_time = end;
                inst.last_step_status = Status::Ok;
                Ok(Status::Ok)
            }
            Err(sf) => {
                inst.last_step_status = sf.failure.status;
                if sf.failure.status == Status::Discard {
                    inst.mode = Mode::StepFailed;
                    inst.time = sf.reached;
                    inst.last_successful_time = sf.reached;
                }
                Err(sf.failure)
            }
        }
    })
}

/// fmi2CancelStep: allowed only in stepInProgress (FMI 2.0 §4.2.4), which never exists
/// (canRunAsynchronuously = false) → fmi2Error, "illegal call sequence", in every state.
pub unsafe fn cancel_step<M: Model>(c: Component) -> Status {
    call::<M>(c, "fmi2CancelStep", CANCEL, |_| Err(Failure::error("nothing to cancel")))
}

/// fmi2GetStatus: fmi2DoStepStatus gives the status of the last fmi2DoStep; other kinds →
/// fmi2Discard (no asynchronous step, nothing pending).
pub unsafe fn get_status<M: Model>(c: Component, kind: StatusKind, value: *mut Status) -> Status {
    call::<M>(c, "fmi2GetStatus", STATUS_MODES, |inst| {
        if value.is_null() {
            return Err(Failure::error("value is NULL"));
        }
        match kind.0 {
            status_kind::DO_STEP_STATUS => {
                *value = inst.last_step_status;
                Ok(Status::Ok)
            }
            k => Err(Failure::discard(format!("status kind {k} gives no fmi2Status here (no asynchronous step is pending)"))),
        }
    })
}

/// fmi2GetRealStatus: fmi2LastSuccessfulTime; other kinds → fmi2Discard.
pub unsafe fn get_real_status<M: Model>(c: Component, kind: StatusKind, value: *mut Real) -> Status {
    call::<M>(c, "fmi2GetRealStatus", STATUS_MODES, |inst| {
        if value.is_null() {
            return Err(Failure::error("value is NULL"));
        }
        match kind.0 {
            status_kind::LAST_SUCCESSFUL_TIME => {
                *value = inst.last_successful_time;
                Ok(Status::Ok)
            }
            k => Err(Failure::discard(format!("status kind {k} gives no fmi2Real (only fmi2LastSuccessfulTime = 2 does)"))),
        }
    })
}

/// fmi2GetIntegerStatus: no kind defines an integer → fmi2Discard.
pub unsafe fn get_integer_status<M: Model>(c: Component, kind: StatusKind, value: *mut Integer) -> Status {
    call::<M>(c, "fmi2GetIntegerStatus", STATUS_MODES, |_| {
        if value.is_null() {
            return Err(Failure::error("value is NULL"));
        }
        Err(Failure::discard(format!("status kind {} gives no fmi2Integer", kind.0)))
    })
}

/// fmi2GetBooleanStatus: fmi2Terminated (always false: the slave never asks to stop);
/// other kinds → fmi2Discard.
pub unsafe fn get_boolean_status<M: Model>(c: Component, kind: StatusKind, value: *mut Boolean) -> Status {
    call::<M>(c, "fmi2GetBooleanStatus", STATUS_MODES, |_| {
        if value.is_null() {
            return Err(Failure::error("value is NULL"));
        }
        match kind.0 {
            status_kind::TERMINATED => {
                *value = FALSE;
                Ok(Status::Ok)
            }
            k => Err(Failure::discard(format!("status kind {k} gives no fmi2Boolean (only fmi2Terminated = 3 does)"))),
        }
    })
}

/// fmi2GetStringStatus: nothing is ever pending → fmi2Discard.
pub unsafe fn get_string_status<M: Model>(c: Component, kind: StatusKind, value: *mut FmiString) -> Status {
    call::<M>(c, "fmi2GetStringStatus", STATUS_MODES, |_| {
        if value.is_null() {
            return Err(Failure::error("value is NULL"));
        }
        Err(Failure::discard(format!("status kind {}: no asynchronous step is pending", kind.0)))
    })
}

/// An fmi2 function this FMU does not support: logged, fmi2Error. Outside the states the
/// standard's table allows it in, the call is refused as an illegal call sequence first.
pub unsafe fn unsupported<M: Model>(c: Component, fname: &'static str, allowed: Allowed, why: &'static str) -> Status {
    call::<M>(c, fname, allowed.0, |_| Err(Failure::error(format!("not supported: {why}"))))
}

/// The states an unsupported function is allowed in (FMI 2.0 §4.2.4).
#[derive(Clone, Copy, Debug)]
pub struct Allowed(u16);
/// fmi2GetDirectionalDerivative: initializationMode, stepComplete, stepFailed (8),
/// stepCanceled (7), terminated, error (7); not instantiated.
pub const DIRECTIONAL_DERIVATIVE: Allowed = Allowed(GET);
/// fmi2SetRealInputDerivatives: instantiated, initializationMode, stepComplete.
pub const INPUT_DERIVATIVES: Allowed = Allowed(SET);
/// fmi2GetRealOutputDerivatives.
pub const OUTPUT_DERIVATIVES_STATES: Allowed = Allowed(OUTPUT_DERIVATIVES);
/// Model Exchange functions: not in the Co-Simulation table; refused with "not supported" in
/// every live mode.
pub const MODEL_EXCHANGE_ONLY: Allowed = Allowed(LIVE);

// ------------------------------------------------------------------ FMU state


/// Layout of a serialized state (little endian):
/// `"MZFMUST1"`, GUID length (u8) and bytes, mode (u8), startTime, time, stopTimeDefined (u8),
/// stopTime, lastSuccessfulTime (f64 each), last DoStep status (u8), model length (u64),
/// model bytes, FNV-1a-64 checksum (u64) of everything before it.
fn write_state<M: Model>(inst: &mut Instance<M>, out: &mut Vec<u8>) -> Result<(), Failure> {
    out.clear();
    out.extend_from_slice(SERIAL_MAGIC);
    let g = M::guid().as_bytes();
    out.push(g.len() as u8);
    out.extend_from_slice(g);
    out.push(inst.mode.code());
    out.extend_from_slice(&inst.start_time.to_le_bytes());
    out.extend_from_slice(&inst.time.to_le_bytes());
    out.push(inst.stop_time.is_some() as u8);
    out.extend_from_slice(&inst.stop_time.unwrap_or(0.0).to_le_bytes());
    out.extend_from_slice(&inst.last_successful_time.to_le_bytes());
    out.push(inst.last_step_status as u8);
    let len_at = out.len();
    out.extend_from_slice(&0u64.to_le_bytes());
    let model_at = out.len();
    inst.model.save_state(out, &inst.log)?;
    let n = (out.len() - model_at) as u64;
    out[len_at..len_at + 8].copy_from_slice(&n.to_le_bytes());
    let sum = maizedem_core::checksum::fnv1a64(out);
    out.extend_from_slice(&sum.to_le_bytes());
    Ok(())
}

struct Parsed<'a> {
    mode: Mode,
    start_time: f64,
    time: f64,
    stop_time: Option<f64>,
    last_successful_time: f64,
    last_step_status: Status,
    model: &'a [u8],
}

fn parse_state<M: Model>(b: &[u8]) -> Result<Parsed<'_>, String> {
    let short = || format!("truncated ({} bytes)", b.len());
    if b.len() < 8 + 1 + 8 || &b[..8] != SERIAL_MAGIC {
        return Err(format!("not a {} FMU state (bad magic)", M::info().model_identifier));
    }
    let (body, sum) = b.split_at(b.len() - 8);
    let sum = u64::from_le_bytes(sum.try_into().unwrap());
    if maizedem_core::checksum::fnv1a64(body) != sum {
        return Err(format!("checksum mismatch ({} bytes): the state is corrupted", b.len()));
    }
    let mut p = 8;
    let mut take = |n: usize| -> Result<&[u8], String> {
        // n comes from the bytes: compare it with what is left (p + n could wrap).
        if n > body.len() - p {
            return Err(short());
        }
        let s = &body[p..p + n];
        p += n;
        Ok(s)
    };
    let gl = take(1)?[0] as usize;
    let g = take(gl)?;
    if g != M::guid().as_bytes() {
        return Err(format!(
            "the state belongs to another FMU (GUID '{}', this one is '{}')",
            String::from_utf8_lossy(g),
            M::guid()
        ));
    }
    let mode = Mode::from_code(take(1)?[0]).ok_or("bad mode code")?;
    let f = |s: &[u8]| f64::from_le_bytes(s.try_into().unwrap());
    let start_time = f(take(8)?);
    let time = f(take(8)?);
    let stop_def = take(1)?[0] != 0;
    let stop = f(take(8)?);
    let last = f(take(8)?);
    let st = match take(1)?[0] {
        0 => Status::Ok,
        1 => Status::Warning,
        2 => Status::Discard,
        3 => Status::Error,
        4 => Status::Fatal,
        5 => Status::Pending,
        c => return Err(format!("bad status code {c}")),
    };
    let n = u64::from_le_bytes(take(8)?.try_into().unwrap()) as usize;
    let model = take(n)?;
    if p != body.len() {
        return Err(format!("{} trailing bytes", body.len() - p));
    }
    if !(start_time.is_finite() && time.is_finite() && last.is_finite() && stop.is_finite()) {
        return Err("non-finite time".into());
    }
    Ok(Parsed {
        mode,
        start_time,
        time,
        stop_time: stop_def.then_some(stop),
        last_successful_time: last,
        last_step_status: st,
        model,
    })
}

/// The state object `s`, if it is one this instance handed out and has not freed (NULL, a
/// freed one or another instance's → None).
unsafe fn state_box<'a, M: Model>(inst: &Instance<M>, s: FmuState) -> Option<&'a mut StateBox> {
    let s = s as *mut StateBox;
    (!s.is_null() && inst.states.contains(&s)).then(|| &mut *s)
}

/// Hand out a new state object holding `bytes`.
fn new_state<M: Model>(inst: &mut Instance<M>, bytes: Vec<u8>) -> FmuState {
    let s = Box::into_raw(Box::new(StateBox { bytes }));
    inst.states.push(s);
    s as FmuState
}

const NOT_OURS: &str = "is not a state of this instance (NULL, freed, or another instance's: a state moves between instances by fmi2SerializeFMUstate and fmi2DeSerializeFMUstate)";

/// fmi2GetFMUstate: a new state object, or the one in `*state` overwritten.
pub unsafe fn get_fmu_state<M: Model>(c: Component, state: *mut FmuState) -> Status {
    call::<M>(c, "fmi2GetFMUstate", LIVE, |inst| {
        inst.log.info(format_args!("fmi2GetFMUstate"));
        if state.is_null() {
            return Err(Failure::error("FMUstate is NULL"));
        }
        if let Some(b) = state_box(inst, *state) {
            let mut bytes = std::mem::take(&mut b.bytes);
            let r = write_state(inst, &mut bytes);
            b.bytes = bytes;
            r?;
        } else if !(*state).is_null() {
            return Err(Failure::error(format!("*FMUstate is not NULL and {NOT_OURS}")));
        } else {
            let mut bytes = Vec::new();
            write_state(inst, &mut bytes)?;
            *state = new_state(inst, bytes);
        }
        Ok(Status::Ok)
    })
}

/// fmi2SetFMUstate: restores the model, the time and the mode of the state (a rollback from
/// stepFailed or error is allowed). A state that does not parse or load → fmi2Error.
pub unsafe fn set_fmu_state<M: Model>(c: Component, state: FmuState) -> Status {
    call::<M>(c, "fmi2SetFMUstate", LIVE, |inst| {
        inst.log.info(format_args!("fmi2SetFMUstate"));
        let Some(b) = state_box(inst, state) else {
            return Err(Failure::error(format!("FMUstate {NOT_OURS}")));
        };
        let p = parse_state::<M>(&b.bytes).map_err(|e| Failure::error(format!("cannot restore: {e}")))?;
        inst.model.load_state(p.model, &inst.log).map_err(|f| Failure { message: format!("cannot restore: {}", f.message), ..f })?;
        inst.mode = p.mode;
        inst.start_time = p.start_time;
        inst.time = p.time;
        inst.stop_time = p.stop_time;
        inst.last_successful_time = p.last_successful_time;
        inst.last_step_status = p.last_step_status;
        Ok(Status::Ok)
    })
}

/// fmi2FreeFMUstate: frees `*state` and sets it to NULL (NULL is accepted).
pub unsafe fn free_fmu_state<M: Model>(c: Component, state: *mut FmuState) -> Status {
    call::<M>(c, "fmi2FreeFMUstate", LIVE, |inst| {
        inst.log.info(format_args!("fmi2FreeFMUstate"));
        if state.is_null() || (*state).is_null() {
            return Ok(Status::Ok);
        }
        let s = *state as *mut StateBox;
        let Some(at) = inst.states.iter().position(|&x| x == s) else {
            return Err(Failure::error(format!("*FMUstate {NOT_OURS}")));
        };
        drop(Box::from_raw(inst.states.swap_remove(at)));
        *state = std::ptr::null_mut();
        Ok(Status::Ok)
    })
}

/// fmi2SerializedFMUstateSize.
pub unsafe fn serialized_fmu_state_size<M: Model>(c: Component, state: FmuState, size: *mut usize) -> Status {
    call::<M>(c, "fmi2SerializedFMUstateSize", LIVE, |inst| {
        let Some(b) = state_box(inst, state) else {
            return Err(Failure::error(format!("FMUstate {NOT_OURS}")));
        };
        if size.is_null() {
            return Err(Failure::error("size is NULL"));
        }
        *size = b.bytes.len();
        Ok(Status::Ok)
    })
}

/// fmi2SerializeFMUstate: `size` must be at least fmi2SerializedFMUstateSize.
pub unsafe fn serialize_fmu_state<M: Model>(c: Component, state: FmuState, bytes: *mut Byte, size: usize) -> Status {
    call::<M>(c, "fmi2SerializeFMUstate", LIVE, |inst| {
        let Some(b) = state_box(inst, state) else {
            return Err(Failure::error(format!("FMUstate {NOT_OURS}")));
        };
        if bytes.is_null() {
            return Err(Failure::error("serializedState is NULL"));
        }
        if size < b.bytes.len() {
            return Err(Failure::error(format!("buffer of {size} bytes is too small: the state needs {}", b.bytes.len())));
        }
        std::ptr::copy_nonoverlapping(b.bytes.as_ptr(), bytes as *mut u8, b.bytes.len());
        Ok(Status::Ok)
    })
}

/// fmi2DeSerializeFMUstate: checks the magic, GUID, layout and checksum; a corrupted or
/// foreign state → fmi2Error (and `*state` is left alone). `*state` is an output only
/// (FMI 2.0, 2.1.8): whatever it holds on entry is not read, the copy is always new.
pub unsafe fn deserialize_fmu_state<M: Model>(c: Component, bytes: *const Byte, size: usize, state: *mut FmuState) -> Status {
    call::<M>(c, "fmi2DeSerializeFMUstate", LIVE, |inst| {
        if state.is_null() {
            return Err(Failure::error("FMUstate is NULL"));
        }
        if bytes.is_null() && size > 0 {
            return Err(Failure::error(format!("serializedState is NULL but size = {size}")));
        }
        let data: &[u8] = if size == 0 { &[] } else { std::slice::from_raw_parts(bytes as *const u8, size) };
        parse_state::<M>(data).map_err(|e| Failure::error(format!("corrupted serialized state rejected: {e}")))?;
        *state = new_state(inst, data.to_vec());
        Ok(Status::Ok)
    })
}
