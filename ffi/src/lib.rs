//! # maizedem-ffi
//!
//! The C ABI of maizedem: a thin layer over [`maizedem_lab`] (scenario files and runs).
//! No physics lives here.
//!
//! Conventions (Box2D-v3 style):
//!
//! * a world is an opaque handle, [`MaizedemWorld`], created by one of the
//!   `maizedem_world_create*` functions and freed by [`maizedem_world_destroy`];
//! * every function except [`maizedem_version`], [`maizedem_status_name`] and
//!   [`maizedem_last_error_message`] returns a [`MaizedemStatus`]; results come back through
//!   out-pointers, which are written only on success;
//! * on failure a message naming the problem is kept per thread and read with
//!   [`maizedem_last_error_message`];
//! * no panic crosses the boundary: each entry point catches it and returns
//!   [`MaizedemStatus::MAIZEDEM_ERROR_INTERNAL`]; a world whose call panicked is marked
//!   unusable and every later call on it returns that status until it is destroyed;
//! * a NULL pointer where one is required gives `MAIZEDEM_ERROR_NULL`, a string that is not
//!   UTF-8 gives `MAIZEDEM_ERROR_INVALID`;
//! * after any error other than `MAIZEDEM_ERROR_INTERNAL` the world is still consistent and
//!   usable (a failed step leaves it at the last good sub-step);
//! * units are SI (m, kg, s, N, J, Pa, rad); times are in seconds;
//! * a world is not thread-safe: use one handle from one thread at a time (different
//!   handles may be used from different threads).
//!
//! The header `include/maizedem.h` is generated from this file by cbindgen
//! (`ffi/cbindgen.toml`); `cargo test -p maizedem-ffi --test header` checks it is current
//! and `MAIZEDEM_BLESS=1 cargo test -p maizedem-ffi --test header` rewrites it.
#![warn(missing_docs)]
#![allow(clippy::missing_safety_doc)]

use std::cell::{Cell, RefCell};
use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::OnceLock;

use maizedem_core::{Error as CoreError, Store};
use maizedem_lab::{Check, LabError, Run, Scenario};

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
struct Fail {
    status: MaizedemStatus,
    msg: String,
}

type FfiResult<T = ()> = Result<T, Fail>;

fn fail(status: MaizedemStatus, msg: impl Into<String>) -> Fail {
    Fail { status, msg: msg.into() }
}

fn core_status(e: &CoreError) -> MaizedemStatus {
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

fn lab_status(e: &LabError) -> MaizedemStatus {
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

// ------------------------------------------------------------------ last error, guards

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

/// A C string from Rust text; an interior NUL (never expected) becomes '?'.
fn cstring(s: &str) -> CString {
    CString::new(s.replace('\0', "?")).unwrap_or_default()
}

fn set_last_error(msg: &str) {
    let c = cstring(msg);
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".to_string()
    }
}

fn internal(p: &(dyn std::any::Any + Send)) -> Fail {
    fail(MAIZEDEM_ERROR_INTERNAL, format!("internal error (panic caught): {}", panic_message(p)))
}

/// Run `f`, catching panics; record the message of a failure.
fn guard(f: impl FnOnce() -> FfiResult) -> MaizedemStatus {
    let r = match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(p) => Err(internal(&*p)),
    };
    match r {
        Ok(()) => MAIZEDEM_OK,
        Err(e) => {
            set_last_error(&e.msg);
            e.status
        }
    }
}

fn poisoned_fail() -> Fail {
    fail(
        MAIZEDEM_ERROR_INTERNAL,
        "world is unusable after an earlier internal error (panic); destroy it",
    )
}

/// Run `f` on a shared world: NULL and poisoned checks, and a panic poisons the world.
fn guard_ref(world: *const MaizedemWorld, f: impl FnOnce(&MaizedemWorld) -> FfiResult) -> MaizedemStatus {
    guard(|| {
        // SAFETY: the caller passes a handle from maizedem_world_create* (or NULL).
        let w = unsafe { world.as_ref() }.ok_or_else(|| fail(MAIZEDEM_ERROR_NULL, "world handle is NULL"))?;
        if w.poisoned.get() {
            return Err(poisoned_fail());
        }
        match catch_unwind(AssertUnwindSafe(|| f(w))) {
            Ok(r) => r,
            Err(p) => {
                w.poisoned.set(true);
                Err(internal(&*p))
            }
        }
    })
}

/// Run `f` on an exclusive world: NULL and poisoned checks, and a panic poisons the world.
fn guard_mut(world: *mut MaizedemWorld, f: impl FnOnce(&mut MaizedemWorld) -> FfiResult) -> MaizedemStatus {
    guard(|| {
        // SAFETY: the caller passes a handle from maizedem_world_create* (or NULL), used by
        // one thread at a time.
        let w = unsafe { world.as_mut() }.ok_or_else(|| fail(MAIZEDEM_ERROR_NULL, "world handle is NULL"))?;
        if w.poisoned.get() {
            return Err(poisoned_fail());
        }
        match catch_unwind(AssertUnwindSafe(|| f(&mut *w))) {
            Ok(r) => r,
            Err(p) => {
                w.poisoned.set(true);
                Err(internal(&*p))
            }
        }
    })
}

/// A required C string argument as UTF-8.
fn arg_str<'a>(p: *const c_char, what: &str) -> FfiResult<&'a str> {
    if p.is_null() {
        return Err(fail(MAIZEDEM_ERROR_NULL, format!("`{what}` is NULL")));
    }
    // SAFETY: the caller passes a NUL-terminated string that outlives the call.
    let c = unsafe { CStr::from_ptr(p) };
    c.to_str().map_err(|e| fail(MAIZEDEM_ERROR_INVALID, format!("`{what}` is not valid UTF-8: {e}")))
}

/// A required out-pointer.
fn arg_out<'a, T>(p: *mut T, what: &str) -> FfiResult<&'a mut T> {
    // SAFETY: the caller passes a valid, aligned pointer to writable storage (or NULL).
    unsafe { p.as_mut() }.ok_or_else(|| fail(MAIZEDEM_ERROR_NULL, format!("`{what}` is NULL")))
}

/// An optional out-pointer: write when not NULL.
fn put_opt<T>(p: *mut T, v: T) {
    // SAFETY: as for arg_out; NULL is skipped.
    if let Some(r) = unsafe { p.as_mut() } {
        *r = v;
    }
}

fn finite(v: f64, what: &str) -> FfiResult {
    if v.is_finite() {
        Ok(())
    } else {
        Err(fail(MAIZEDEM_ERROR_INVALID, format!("{what} must be finite, got {v}")))
    }
}

fn index(i: usize, n: usize, what: &str) -> FfiResult {
    if i < n {
        Ok(())
    } else {
        Err(fail(MAIZEDEM_ERROR_INDEX, format!("{what} index {i} out of range (count {n})")))
    }
}

// ------------------------------------------------------------------ the world

/// A named value's C strings (kept alive with the world).
struct Named {
    name: CString,
    unit: CString,
}

struct Param {
    name: CString,
    value: f64,
    unit: CString,
}

struct CheckEntry {
    check: Check,
    output: CString,
    output_index: Option<usize>,
    description: CString,
}

/// Opaque handle to a built scenario run (a world). Create with `maizedem_world_create*`,
/// free with `maizedem_world_destroy`.
pub struct MaizedemWorld {
    scenario: Scenario,
    run: Run,
    name: CString,
    description: CString,
    inputs: Vec<Named>,
    outputs: Vec<Named>,
    parameters: Vec<Param>,
    checks: Result<Vec<CheckEntry>, Fail>,
    poisoned: Cell<bool>,
}

impl MaizedemWorld {
    fn build(scenario: Scenario) -> FfiResult<MaizedemWorld> {
        let checks = scenario.checks().map_err(Fail::from);
        let run = scenario.build()?;
        let inputs: Vec<Named> = scenario
            .inputs()
            .iter()
            .map(|s| Named { name: cstring(&s.name), unit: cstring(&s.unit) })
            .collect();
        let outputs: Vec<Named> = scenario
            .outputs()
            .iter()
            .map(|s| Named { name: cstring(&s.name), unit: cstring(&s.unit) })
            .collect();
        // The name tables must match the run's indices (lab contract).
        if inputs.len() != run.input_count() || outputs.len() != run.output_count() {
            return Err(fail(
                MAIZEDEM_ERROR_INTERNAL,
                format!(
                    "scenario lists {} inputs / {} outputs but the run has {} / {}",
                    inputs.len(),
                    outputs.len(),
                    run.input_count(),
                    run.output_count()
                ),
            ));
        }
        for (i, n) in inputs.iter().enumerate() {
            contract(run.input_index(n.name.to_str().unwrap_or("")), i, "input", &n.name)?;
        }
        for (i, n) in outputs.iter().enumerate() {
            contract(run.output_index(n.name.to_str().unwrap_or("")), i, "output", &n.name)?;
        }
        let checks = checks.map(|cs| {
            cs.into_iter()
                .map(|c| CheckEntry {
                    output: cstring(&c.output),
                    output_index: run.output_index(&c.output),
                    description: cstring(&c.description),
                    check: c,
                })
                .collect()
        });
        let parameters = scenario
            .parameters()
            .iter()
            .map(|p| Param { name: cstring(&p.name), value: p.value, unit: cstring(p.unit) })
            .collect();
        Ok(MaizedemWorld {
            name: cstring(scenario.name()),
            description: cstring(scenario.description()),
            scenario,
            run,
            inputs,
            outputs,
            parameters,
            checks,
            poisoned: Cell::new(false),
        })
    }

    fn input_by_name(&self, name: &str) -> FfiResult<usize> {
        self.run.input_index(name).ok_or_else(|| {
            let names: Vec<&str> = self.inputs.iter().map(|n| n.name.to_str().unwrap_or("")).collect();
            fail(MAIZEDEM_ERROR_UNKNOWN_NAME, format!("unknown input `{name}` (inputs: {})", list(&names)))
        })
    }

    fn output_by_name(&self, name: &str) -> FfiResult<usize> {
        self.run.output_index(name).ok_or_else(|| {
            let names: Vec<&str> = self.outputs.iter().map(|n| n.name.to_str().unwrap_or("")).collect();
            fail(MAIZEDEM_ERROR_UNKNOWN_NAME, format!("unknown output `{name}` (outputs: {})", list(&names)))
        })
    }

    fn checks(&self) -> FfiResult<&[CheckEntry]> {
        self.checks.as_deref().map_err(Clone::clone)
    }
}

/// The run must put each listed input/output at its listed index (lab contract).
fn contract(got: Option<usize>, i: usize, kind: &str, name: &CStr) -> FfiResult {
    if got == Some(i) {
        Ok(())
    } else {
        Err(fail(
            MAIZEDEM_ERROR_INTERNAL,
            format!("{kind} `{}` is listed at {i} but the run puts it at {got:?}", name.to_string_lossy()),
        ))
    }
}

fn list(names: &[&str]) -> String {
    if names.is_empty() {
        "none".to_string()
    } else {
        names.join(", ")
    }
}

/// Parse "name=value;name=value" (whitespace around items ignored, empty items skipped).
fn parse_overrides(text: &str) -> FfiResult<Vec<(&str, f64)>> {
    let mut out = Vec::new();
    for item in text.split(';') {
        let item = item.trim();
        if item.is_empty() {
            continue;
        }
        let (name, value) = item
            .split_once('=')
            .ok_or_else(|| fail(MAIZEDEM_ERROR_PARSE, format!("override `{item}` is not of the form name=value")))?;
        let name = name.trim();
        if name.is_empty() {
            return Err(fail(MAIZEDEM_ERROR_PARSE, format!("override `{item}` has an empty name")));
        }
        let value: f64 = value
            .trim()
            .parse()
            .map_err(|_| fail(MAIZEDEM_ERROR_PARSE, format!("override `{item}`: `{}` is not a number", value.trim())))?;
        finite(value, &format!("override `{name}`"))?;
        out.push((name, value));
    }
    Ok(out)
}

/// Common body of the create functions.
fn create(
    out: *mut *mut MaizedemWorld,
    load: impl FnOnce() -> FfiResult<Scenario>,
    overrides: *const c_char,
    seed: Option<u64>,
) -> MaizedemStatus {
    guard(|| {
        let out = arg_out(out, "out")?;
        *out = std::ptr::null_mut();
        let overrides = if overrides.is_null() { Vec::new() } else { parse_overrides(arg_str(overrides, "overrides")?)? };
        let mut scenario = load()?;
        for (name, value) in overrides {
            scenario.set_parameter(name, value)?;
        }
        if let Some(seed) = seed {
            scenario.set_seed(seed);
        }
        let world = MaizedemWorld::build(scenario)?;
        *out = Box::into_raw(Box::new(world));
        Ok(())
    })
}

// ------------------------------------------------------------------ library

/// Version of the maizedem library, e.g. "0.1.0". Static string; never NULL.
#[no_mangle]
pub extern "C" fn maizedem_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}

/// Name of a status code, e.g. "MAIZEDEM_ERROR_PARSE"; "MAIZEDEM_UNKNOWN_STATUS" for a value
/// that is not a status. Static string; never NULL.
#[no_mangle]
pub extern "C" fn maizedem_status_name(status: c_int) -> *const c_char {
    let s: &'static CStr = match status {
        0 => c"MAIZEDEM_OK",
        1 => c"MAIZEDEM_ERROR_NULL",
        2 => c"MAIZEDEM_ERROR_PARSE",
        3 => c"MAIZEDEM_ERROR_INVALID",
        4 => c"MAIZEDEM_ERROR_UNKNOWN_NAME",
        5 => c"MAIZEDEM_ERROR_CAPACITY",
        6 => c"MAIZEDEM_ERROR_UNSTABLE_STEP",
        7 => c"MAIZEDEM_ERROR_IO",
        8 => c"MAIZEDEM_ERROR_STATE",
        9 => c"MAIZEDEM_ERROR_INTERNAL",
        10 => c"MAIZEDEM_ERROR_NON_FINITE",
        11 => c"MAIZEDEM_ERROR_BUFFER_TOO_SMALL",
        12 => c"MAIZEDEM_ERROR_INDEX",
        _ => c"MAIZEDEM_UNKNOWN_STATUS",
    };
    s.as_ptr()
}

/// Message of the most recent call on this thread that returned a status other than
/// MAIZEDEM_OK ("" if none has failed yet). Never NULL. The pointer is valid until the next
/// maizedem call on this thread; copy the text to keep it.
#[no_mangle]
pub extern "C" fn maizedem_last_error_message() -> *const c_char {
    match catch_unwind(|| LAST_ERROR.with(|e| e.borrow().as_ptr())) {
        Ok(p) => p,
        Err(_) => c"".as_ptr(),
    }
}

fn builtin_names() -> &'static [CString] {
    static NAMES: OnceLock<Vec<CString>> = OnceLock::new();
    NAMES.get_or_init(|| Scenario::builtin_names().iter().map(|n| cstring(n)).collect())
}

/// Number of built-in scenarios (the verification cases), into `*out`.
#[no_mangle]
pub unsafe extern "C" fn maizedem_builtin_count(out: *mut usize) -> MaizedemStatus {
    guard(|| {
        let out = arg_out(out, "out")?;
        *out = builtin_names().len();
        Ok(())
    })
}

/// Name of built-in scenario `i` (0 <= i < maizedem_builtin_count), into `*out`: a static
/// string, valid for the life of the program. Out of range -> MAIZEDEM_ERROR_INDEX.
#[no_mangle]
pub unsafe extern "C" fn maizedem_builtin_name(i: usize, out: *mut *const c_char) -> MaizedemStatus {
    guard(|| {
        let out = arg_out(out, "out")?;
        let names = builtin_names();
        index(i, names.len(), "built-in scenario")?;
        *out = names[i].as_ptr();
        Ok(())
    })
}

// ------------------------------------------------------------------ create / destroy

/// Create a world from a built-in scenario name (e.g. "cantilever") or, failing that, a path
/// to a scenario .toml file. On success `*out` is the new handle; on failure `*out` is set to
/// NULL (when `out` is not NULL). Unknown name and no such file -> MAIZEDEM_ERROR_UNKNOWN_NAME
/// or MAIZEDEM_ERROR_IO; bad file -> MAIZEDEM_ERROR_PARSE / MAIZEDEM_ERROR_INVALID; too small
/// a `[capacity]` -> MAIZEDEM_ERROR_CAPACITY; dt above the stability limit ->
/// MAIZEDEM_ERROR_UNSTABLE_STEP.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_create(name_or_path: *const c_char, out: *mut *mut MaizedemWorld) -> MaizedemStatus {
    create(out, || Ok(Scenario::load(arg_str(name_or_path, "name_or_path")?)?), std::ptr::null(), None)
}

/// Create a world from scenario text (TOML, the format of docs/scenarios.md). Errors as for
/// maizedem_world_create; malformed text -> MAIZEDEM_ERROR_PARSE.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_create_from_text(toml: *const c_char, out: *mut *mut MaizedemWorld) -> MaizedemStatus {
    create(out, || Ok(Scenario::from_toml_str(arg_str(toml, "toml")?)?), std::ptr::null(), None)
}

/// Create a world from a built-in name or path (as maizedem_world_create) with named
/// parameter overrides applied before building, and the random seed of the bond strengths
/// set to `seed`. `overrides` is "name=value;name=value" with the dotted parameter names of
/// maizedem_world_parameter (e.g. "bond_class.beam.youngs_modulus=2e9"), values in the
/// parameter's unit; NULL or "" means none. A malformed list -> MAIZEDEM_ERROR_PARSE, an
/// unknown parameter -> MAIZEDEM_ERROR_UNKNOWN_NAME, a bad value -> MAIZEDEM_ERROR_INVALID.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_create_with_overrides(
    name_or_path: *const c_char,
    overrides: *const c_char,
    seed: u64,
    out: *mut *mut MaizedemWorld,
) -> MaizedemStatus {
    create(out, || Ok(Scenario::load(arg_str(name_or_path, "name_or_path")?)?), overrides, Some(seed))
}

/// As maizedem_world_create_with_overrides, from scenario text (TOML).
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_create_from_text_with_overrides(
    toml: *const c_char,
    overrides: *const c_char,
    seed: u64,
    out: *mut *mut MaizedemWorld,
) -> MaizedemStatus {
    create(out, || Ok(Scenario::from_toml_str(arg_str(toml, "toml")?)?), overrides, Some(seed))
}

/// Destroy a world and free everything it owns; the handle and every string obtained from it
/// become invalid. NULL -> MAIZEDEM_ERROR_NULL (and nothing happens). A poisoned world (after
/// MAIZEDEM_ERROR_INTERNAL) can and should be destroyed.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_destroy(world: *mut MaizedemWorld) -> MaizedemStatus {
    guard(|| {
        if world.is_null() {
            return Err(fail(MAIZEDEM_ERROR_NULL, "world handle is NULL"));
        }
        // SAFETY: the handle came from Box::into_raw in create and is destroyed once.
        drop(unsafe { Box::from_raw(world) });
        Ok(())
    })
}

// ------------------------------------------------------------------ description

/// Scenario name, into `*out`; valid while the world lives.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_name(world: *const MaizedemWorld, out: *mut *const c_char) -> MaizedemStatus {
    guard_ref(world, |w| {
        *arg_out(out, "out")? = w.name.as_ptr();
        Ok(())
    })
}

/// Scenario description, into `*out`; valid while the world lives.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_description(world: *const MaizedemWorld, out: *mut *const c_char) -> MaizedemStatus {
    guard_ref(world, |w| {
        *arg_out(out, "out")? = w.description.as_ptr();
        Ok(())
    })
}

/// Suggested run length of the scenario (s), into `*out_s`.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_duration(world: *const MaizedemWorld, out_s: *mut f64) -> MaizedemStatus {
    guard_ref(world, |w| {
        *arg_out(out_s, "out_s")? = w.scenario.duration();
        Ok(())
    })
}

/// Simulated time (s), into `*out_s`.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_time(world: *const MaizedemWorld, out_s: *mut f64) -> MaizedemStatus {
    guard_ref(world, |w| {
        *arg_out(out_s, "out_s")? = w.run.time();
        Ok(())
    })
}

/// Engine time step dt (s), into `*out_s`.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_dt(world: *const MaizedemWorld, out_s: *mut f64) -> MaizedemStatus {
    guard_ref(world, |w| {
        *arg_out(out_s, "out_s")? = w.run.dt();
        Ok(())
    })
}

// ------------------------------------------------------------------ stepping

/// Take `n` engine steps of dt each (n = 0 does nothing). Stops at the first error, leaving
/// the world at the last good step: MAIZEDEM_ERROR_CAPACITY, MAIZEDEM_ERROR_UNSTABLE_STEP,
/// MAIZEDEM_ERROR_NON_FINITE.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_step(world: *mut MaizedemWorld, n: u64) -> MaizedemStatus {
    guard_mut(world, |w| Ok(w.run.step(n)?))
}

/// Advance by one communication step of `h_s` seconds, made of ceil(h/dt) equal sub-steps no
/// longer than dt. h <= 0 or not finite -> MAIZEDEM_ERROR_INVALID. Engine errors as for
/// maizedem_world_step.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_advance(world: *mut MaizedemWorld, h_s: f64) -> MaizedemStatus {
    guard_mut(world, |w| {
        finite(h_s, "communication step h (s)")?;
        if h_s <= 0.0 {
            return Err(fail(MAIZEDEM_ERROR_INVALID, format!("communication step h must be > 0 s, got {h_s}")));
        }
        Ok(w.run.advance(h_s)?)
    })
}

/// Advance until simulated time `t_s` (s). Not finite -> MAIZEDEM_ERROR_INVALID. Engine errors
/// as for maizedem_world_step.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_advance_to(world: *mut MaizedemWorld, t_s: f64) -> MaizedemStatus {
    guard_mut(world, |w| {
        finite(t_s, "target time t (s)")?;
        Ok(w.run.advance_to(t_s)?)
    })
}

// ------------------------------------------------------------------ inputs

/// Number of inputs (values a master drives), into `*out`.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_input_count(world: *const MaizedemWorld, out: *mut usize) -> MaizedemStatus {
    guard_ref(world, |w| {
        *arg_out(out, "out")? = w.inputs.len();
        Ok(())
    })
}

/// Name of input `i`, into `*out`; valid while the world lives. Out of range ->
/// MAIZEDEM_ERROR_INDEX.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_input_name(world: *const MaizedemWorld, i: usize, out: *mut *const c_char) -> MaizedemStatus {
    guard_ref(world, |w| {
        let out = arg_out(out, "out")?;
        index(i, w.inputs.len(), "input")?;
        *out = w.inputs[i].name.as_ptr();
        Ok(())
    })
}

/// Unit of input `i` (e.g. "m/s"), into `*out`; valid while the world lives.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_input_unit(world: *const MaizedemWorld, i: usize, out: *mut *const c_char) -> MaizedemStatus {
    guard_ref(world, |w| {
        let out = arg_out(out, "out")?;
        index(i, w.inputs.len(), "input")?;
        *out = w.inputs[i].unit.as_ptr();
        Ok(())
    })
}

/// Index of the input called `name`, into `*out`. Unknown -> MAIZEDEM_ERROR_UNKNOWN_NAME.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_input_index(world: *const MaizedemWorld, name: *const c_char, out: *mut usize) -> MaizedemStatus {
    guard_ref(world, |w| {
        let out = arg_out(out, "out")?;
        *out = w.input_by_name(arg_str(name, "name")?)?;
        Ok(())
    })
}

/// Set the input called `name` to `value` (in the input's unit); it acts from the next step.
/// Unknown name -> MAIZEDEM_ERROR_UNKNOWN_NAME; NaN or infinite -> MAIZEDEM_ERROR_INVALID (the
/// input keeps its previous value).
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_set_input(world: *mut MaizedemWorld, name: *const c_char, value: f64) -> MaizedemStatus {
    guard_mut(world, |w| {
        let i = w.input_by_name(arg_str(name, "name")?)?;
        finite(value, &format!("input `{}`", w.inputs[i].name.to_str().unwrap_or("")))?;
        Ok(w.run.set_input(i, value)?)
    })
}

/// Set input `i` to `value` (in the input's unit). Out of range -> MAIZEDEM_ERROR_INDEX; NaN
/// or infinite -> MAIZEDEM_ERROR_INVALID.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_set_input_at(world: *mut MaizedemWorld, i: usize, value: f64) -> MaizedemStatus {
    guard_mut(world, |w| {
        index(i, w.inputs.len(), "input")?;
        finite(value, &format!("input `{}`", w.inputs[i].name.to_str().unwrap_or("")))?;
        Ok(w.run.set_input(i, value)?)
    })
}

/// Current value of the input called `name` (its unit), into `*out`.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_get_input(world: *const MaizedemWorld, name: *const c_char, out: *mut f64) -> MaizedemStatus {
    guard_ref(world, |w| {
        let out = arg_out(out, "out")?;
        let i = w.input_by_name(arg_str(name, "name")?)?;
        *out = w.run.input(i)?;
        Ok(())
    })
}

/// Current value of input `i` (its unit), into `*out`.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_get_input_at(world: *const MaizedemWorld, i: usize, out: *mut f64) -> MaizedemStatus {
    guard_ref(world, |w| {
        let out = arg_out(out, "out")?;
        index(i, w.inputs.len(), "input")?;
        *out = w.run.input(i)?;
        Ok(())
    })
}

// ------------------------------------------------------------------ outputs

/// Number of outputs, into `*out`. The standard outputs come first, in this order: time (s),
/// kinetic_energy (J), bond_energy (J), contact_energy (J), dissipated_energy (J),
/// broken_bonds (-), contacts (-), geometry_contacts (-), tool_displacement (m),
/// tool_force (N), tool_work (J); then broken_bonds.<class> per bond class, then the
/// scenario's probes.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_output_count(world: *const MaizedemWorld, out: *mut usize) -> MaizedemStatus {
    guard_ref(world, |w| {
        *arg_out(out, "out")? = w.outputs.len();
        Ok(())
    })
}

/// Name of output `i`, into `*out`; valid while the world lives. Out of range ->
/// MAIZEDEM_ERROR_INDEX.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_output_name(world: *const MaizedemWorld, i: usize, out: *mut *const c_char) -> MaizedemStatus {
    guard_ref(world, |w| {
        let out = arg_out(out, "out")?;
        index(i, w.outputs.len(), "output")?;
        *out = w.outputs[i].name.as_ptr();
        Ok(())
    })
}

/// Unit of output `i` (e.g. "N"), into `*out`; valid while the world lives.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_output_unit(world: *const MaizedemWorld, i: usize, out: *mut *const c_char) -> MaizedemStatus {
    guard_ref(world, |w| {
        let out = arg_out(out, "out")?;
        index(i, w.outputs.len(), "output")?;
        *out = w.outputs[i].unit.as_ptr();
        Ok(())
    })
}

/// Index of the output called `name`, into `*out`. Unknown -> MAIZEDEM_ERROR_UNKNOWN_NAME.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_output_index(world: *const MaizedemWorld, name: *const c_char, out: *mut usize) -> MaizedemStatus {
    guard_ref(world, |w| {
        let out = arg_out(out, "out")?;
        *out = w.output_by_name(arg_str(name, "name")?)?;
        Ok(())
    })
}

/// Current value of the output called `name` (in its unit), into `*out`. Unknown ->
/// MAIZEDEM_ERROR_UNKNOWN_NAME.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_get_output(world: *const MaizedemWorld, name: *const c_char, out: *mut f64) -> MaizedemStatus {
    guard_ref(world, |w| {
        let out = arg_out(out, "out")?;
        let i = w.output_by_name(arg_str(name, "name")?)?;
        *out = w.run.output(i)?;
        Ok(())
    })
}

/// Current value of output `i` (in its unit), into `*out`. Out of range ->
/// MAIZEDEM_ERROR_INDEX. Does not allocate.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_get_output_at(world: *const MaizedemWorld, i: usize, out: *mut f64) -> MaizedemStatus {
    guard_ref(world, |w| {
        let out = arg_out(out, "out")?;
        index(i, w.outputs.len(), "output")?;
        *out = w.run.output(i)?;
        Ok(())
    })
}

/// All outputs at once, in index order, into `values[0..count)`. `len` is the number of
/// doubles `values` holds; it must be >= the output count, else MAIZEDEM_ERROR_BUFFER_TOO_SMALL.
/// `*written` (optional, may be NULL) receives the output count in both cases.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_get_outputs(
    world: *const MaizedemWorld,
    values: *mut f64,
    len: usize,
    written: *mut usize,
) -> MaizedemStatus {
    guard_ref(world, |w| {
        let n = w.outputs.len();
        put_opt(written, n);
        if len < n {
            return Err(fail(MAIZEDEM_ERROR_BUFFER_TOO_SMALL, format!("values holds {len} doubles but there are {n} outputs")));
        }
        if n == 0 {
            return Ok(());
        }
        if values.is_null() {
            return Err(fail(MAIZEDEM_ERROR_NULL, "`values` is NULL"));
        }
        // SAFETY: the caller passes `len` >= n writable doubles at `values`.
        let dst = unsafe { std::slice::from_raw_parts_mut(values, n) };
        for (i, d) in dst.iter_mut().enumerate() {
            *d = w.run.output(i)?;
        }
        Ok(())
    })
}

// ------------------------------------------------------------------ parameters

/// Number of named parameters of the scenario (overridable at creation with
/// maizedem_world_create_with_overrides), into `*out`.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_parameter_count(world: *const MaizedemWorld, out: *mut usize) -> MaizedemStatus {
    guard_ref(world, |w| {
        *arg_out(out, "out")? = w.parameters.len();
        Ok(())
    })
}

/// Parameter `i`: its dotted name (e.g. "bond_class.beam.youngs_modulus"), the value the world
/// was built with, and its unit (e.g. "Pa"). Each out-pointer is optional (may be NULL);
/// strings are valid while the world lives. Out of range -> MAIZEDEM_ERROR_INDEX.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_parameter(
    world: *const MaizedemWorld,
    i: usize,
    name: *mut *const c_char,
    value: *mut f64,
    unit: *mut *const c_char,
) -> MaizedemStatus {
    guard_ref(world, |w| {
        index(i, w.parameters.len(), "parameter")?;
        let p = &w.parameters[i];
        put_opt(name, p.name.as_ptr());
        put_opt(value, p.value);
        put_opt(unit, p.unit.as_ptr());
        Ok(())
    })
}

// ------------------------------------------------------------------ checks

/// Number of analytic checks of the scenario (verification answers; 0 for a scenario without
/// any), into `*out`.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_check_count(world: *const MaizedemWorld, out: *mut usize) -> MaizedemStatus {
    guard_ref(world, |w| {
        let out = arg_out(out, "out")?;
        *out = w.checks()?.len();
        Ok(())
    })
}

/// Analytic check `i`: the output it compares at the end of the run (`*output_name`, valid
/// while the world lives), the expected value (`*expected`, in the output's unit), the
/// tolerance (`*tolerance`) and whether it is absolute (`*absolute` = 1: |value - expected| <=
/// tolerance) or relative (`*absolute` = 0: |value - expected| / |expected| <= tolerance).
/// Each out-pointer is optional (may be NULL). Out of range -> MAIZEDEM_ERROR_INDEX.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_check(
    world: *const MaizedemWorld,
    i: usize,
    output_name: *mut *const c_char,
    expected: *mut f64,
    tolerance: *mut f64,
    absolute: *mut c_int,
) -> MaizedemStatus {
    guard_ref(world, |w| {
        let checks = w.checks()?;
        index(i, checks.len(), "check")?;
        let c = &checks[i];
        put_opt(output_name, c.output.as_ptr());
        put_opt(expected, c.check.expected);
        put_opt(tolerance, c.check.tolerance);
        put_opt(absolute, c.check.absolute as c_int);
        Ok(())
    })
}

/// Description of analytic check `i` (the formula), into `*out`; valid while the world lives.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_check_description(world: *const MaizedemWorld, i: usize, out: *mut *const c_char) -> MaizedemStatus {
    guard_ref(world, |w| {
        let out = arg_out(out, "out")?;
        let checks = w.checks()?;
        index(i, checks.len(), "check")?;
        *out = checks[i].description.as_ptr();
        Ok(())
    })
}

/// Evaluate analytic check `i` now: `*value` (optional) receives the current value of its
/// output and `*passes` (optional) 1 if it is within tolerance of the expected value, else 0.
/// Meaningful at the end of the run (maizedem_world_duration). A check on an output the
/// world does not have -> MAIZEDEM_ERROR_UNKNOWN_NAME.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_check_evaluate(
    world: *const MaizedemWorld,
    i: usize,
    value: *mut f64,
    passes: *mut c_int,
) -> MaizedemStatus {
    guard_ref(world, |w| {
        let checks = w.checks()?;
        index(i, checks.len(), "check")?;
        let c = &checks[i];
        let oi = c.output_index.ok_or_else(|| {
            fail(MAIZEDEM_ERROR_UNKNOWN_NAME, format!("check {i} compares unknown output `{}`", c.check.output))
        })?;
        let v = w.run.output(oi)?;
        put_opt(value, v);
        put_opt(passes, c.check.passes(v) as c_int);
        Ok(())
    })
}

// ------------------------------------------------------------------ state

/// Bytes a state snapshot of the world takes now, into `*out` (it changes as contacts come
/// and go: ask right before maizedem_world_save_state).
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_state_size(world: *const MaizedemWorld, out: *mut usize) -> MaizedemStatus {
    guard_ref(world, |w| {
        *arg_out(out, "out")? = w.run.state_size();
        Ok(())
    })
}

/// Save the dynamic state into `buf[0..len)`; `*written` (optional, may be NULL) receives the
/// bytes used. With `len` too small (e.g. 0, and `buf` may then be NULL) nothing is written,
/// the status is MAIZEDEM_ERROR_BUFFER_TOO_SMALL and `*written` receives the size needed.
/// Does not allocate.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_save_state(
    world: *const MaizedemWorld,
    buf: *mut u8,
    len: usize,
    written: *mut usize,
) -> MaizedemStatus {
    guard_ref(world, |w| {
        let need = w.run.state_size();
        if len < need {
            put_opt(written, need);
            return Err(fail(MAIZEDEM_ERROR_BUFFER_TOO_SMALL, format!("state needs {need} bytes, buffer has {len}")));
        }
        if buf.is_null() {
            return Err(fail(MAIZEDEM_ERROR_NULL, "`buf` is NULL"));
        }
        // SAFETY: the caller passes `len` writable bytes at `buf`.
        let dst = unsafe { std::slice::from_raw_parts_mut(buf, len) };
        let n = w.run.save_state(dst)?;
        put_opt(written, n);
        Ok(())
    })
}

/// Restore a snapshot made by maizedem_world_save_state of a world built from the same
/// scenario; the run continues bit-identically. A corrupted, truncated or foreign snapshot ->
/// MAIZEDEM_ERROR_STATE, and the world is unchanged.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_load_state(world: *mut MaizedemWorld, buf: *const u8, len: usize) -> MaizedemStatus {
    guard_mut(world, |w| {
        if buf.is_null() {
            return Err(fail(MAIZEDEM_ERROR_NULL, "`buf` is NULL"));
        }
        // SAFETY: the caller passes `len` readable bytes at `buf`.
        let src = unsafe { std::slice::from_raw_parts(buf, len) };
        w.run.load_state(src).map_err(|e| {
            let status = match lab_status(&e) {
                MAIZEDEM_ERROR_INTERNAL => MAIZEDEM_ERROR_INTERNAL,
                _ => MAIZEDEM_ERROR_STATE,
            };
            fail(status, format!("state not loaded: {e}"))
        })
    })
}

// ------------------------------------------------------------------ output files

/// Write the current particles and bonds as VTK files named from `stem` (a path without
/// extension; see the lab documentation for the files made). Failure -> MAIZEDEM_ERROR_IO.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_write_vtk(world: *const MaizedemWorld, stem: *const c_char) -> MaizedemStatus {
    guard_ref(world, |w| {
        let stem = arg_str(stem, "stem")?;
        Ok(w.run.write_vtk(std::path::Path::new(stem))?)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guard_maps_panic_to_internal() {
        let s = guard(|| panic!("boom"));
        assert_eq!(s, MAIZEDEM_ERROR_INTERNAL);
        let msg = unsafe { CStr::from_ptr(maizedem_last_error_message()) }.to_str().unwrap().to_string();
        assert!(msg.contains("boom"), "{msg}");
    }

    #[test]
    fn overrides_parse() {
        let v = parse_overrides(" a.b = 1.5 ; c=2e3;; ").unwrap();
        assert_eq!(v, vec![("a.b", 1.5), ("c", 2e3)]);
        assert_eq!(parse_overrides("a").unwrap_err().status, MAIZEDEM_ERROR_PARSE);
        assert_eq!(parse_overrides("=1").unwrap_err().status, MAIZEDEM_ERROR_PARSE);
        assert_eq!(parse_overrides("a=x").unwrap_err().status, MAIZEDEM_ERROR_PARSE);
        assert_eq!(parse_overrides("a=nan").unwrap_err().status, MAIZEDEM_ERROR_INVALID);
        assert!(parse_overrides("").unwrap().is_empty());
    }

    #[test]
    fn status_names_match_values() {
        for (s, n) in [
            (MAIZEDEM_OK, "MAIZEDEM_OK"),
            (MAIZEDEM_ERROR_NULL, "MAIZEDEM_ERROR_NULL"),
            (MAIZEDEM_ERROR_PARSE, "MAIZEDEM_ERROR_PARSE"),
            (MAIZEDEM_ERROR_INVALID, "MAIZEDEM_ERROR_INVALID"),
            (MAIZEDEM_ERROR_UNKNOWN_NAME, "MAIZEDEM_ERROR_UNKNOWN_NAME"),
            (MAIZEDEM_ERROR_CAPACITY, "MAIZEDEM_ERROR_CAPACITY"),
            (MAIZEDEM_ERROR_UNSTABLE_STEP, "MAIZEDEM_ERROR_UNSTABLE_STEP"),
            (MAIZEDEM_ERROR_IO, "MAIZEDEM_ERROR_IO"),
            (MAIZEDEM_ERROR_STATE, "MAIZEDEM_ERROR_STATE"),
            (MAIZEDEM_ERROR_INTERNAL, "MAIZEDEM_ERROR_INTERNAL"),
            (MAIZEDEM_ERROR_NON_FINITE, "MAIZEDEM_ERROR_NON_FINITE"),
            (MAIZEDEM_ERROR_BUFFER_TOO_SMALL, "MAIZEDEM_ERROR_BUFFER_TOO_SMALL"),
            (MAIZEDEM_ERROR_INDEX, "MAIZEDEM_ERROR_INDEX"),
        ] {
            let got = unsafe { CStr::from_ptr(maizedem_status_name(s as c_int)) }.to_str().unwrap();
            assert_eq!(got, n);
        }
        let got = unsafe { CStr::from_ptr(maizedem_status_name(99)) }.to_str().unwrap();
        assert_eq!(got, "MAIZEDEM_UNKNOWN_STATUS");
    }
    #[test]
    fn panic_in_a_world_call_poisons_it() {
        unsafe {
            let mut w: *mut MaizedemWorld = std::ptr::null_mut();
            assert_eq!(maizedem_world_create(c"cantilever".as_ptr(), &mut w), MAIZEDEM_OK);
            assert_eq!(maizedem_world_step(w, 2), MAIZEDEM_OK);
            assert_eq!(guard_mut(w, |_| panic!("injected")), MAIZEDEM_ERROR_INTERNAL);
            let mut t = 0.0;
            assert_eq!(maizedem_world_time(w, &mut t), MAIZEDEM_ERROR_INTERNAL);
            assert_eq!(maizedem_world_step(w, 1), MAIZEDEM_ERROR_INTERNAL);
            let msg = CStr::from_ptr(maizedem_last_error_message()).to_str().unwrap();
            assert!(msg.contains("destroy"), "{msg}");
            assert_eq!(maizedem_world_destroy(w), MAIZEDEM_OK);
        }
    }

    #[test]
    fn every_builtin_builds_with_consistent_tables() {
        unsafe {
            let mut n = 0usize;
            assert_eq!(maizedem_builtin_count(&mut n), MAIZEDEM_OK);
            assert!(n >= 1);
            for i in 0..n {
                let mut name: *const c_char = std::ptr::null();
                assert_eq!(maizedem_builtin_name(i, &mut name), MAIZEDEM_OK);
                let mut w: *mut MaizedemWorld = std::ptr::null_mut();
                let s = maizedem_world_create(name, &mut w);
                let label = CStr::from_ptr(name).to_string_lossy().into_owned();
                assert_eq!(s, MAIZEDEM_OK, "{label}: {:?}", CStr::from_ptr(maizedem_last_error_message()));
                let (mut nout, mut nchk) = (0usize, 0usize);
                assert_eq!(maizedem_world_output_count(w, &mut nout), MAIZEDEM_OK);
                assert_eq!(maizedem_world_check_count(w, &mut nchk), MAIZEDEM_OK, "{label}");
                assert!(nchk >= 1, "{label}: a verification scenario without checks");
                for c in 0..nchk {
                    let mut out: *const c_char = std::ptr::null();
                    assert_eq!(maizedem_world_check(w, c, &mut out, std::ptr::null_mut(), std::ptr::null_mut(), std::ptr::null_mut()), MAIZEDEM_OK);
                    let mut idx = 0usize;
                    assert_eq!(maizedem_world_output_index(w, out, &mut idx), MAIZEDEM_OK, "{label}: check output");
                    assert!(idx < nout);
                }
                assert_eq!(maizedem_world_destroy(w), MAIZEDEM_OK);
            }
        }
    }
}
