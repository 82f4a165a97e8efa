//! The world handle (a built run with its C strings) and its life: library queries, create,
//! destroy, description, stepping.

use std::cell::Cell;
use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::catch_unwind;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

use maizedem_lab::spec::Source;
use maizedem_lab::{catalogue, verify, Check, Run, RunSpec, Scenario};

use crate::guard::*;
use crate::status::{fail, Fail, FfiResult, MaizedemStatus::{self, *}};

// ------------------------------------------------------------------ the world

/// A named value's C strings (kept alive with the world).
pub(crate) struct Named {
    pub(crate) name: CString,
    pub(crate) unit: CString,
}

pub(crate) struct Param {
    pub(crate) name: CString,
    pub(crate) value: f64,
    pub(crate) unit: CString,
}

pub(crate) struct CheckEntry {
    pub(crate) check: Check,
    pub(crate) output: CString,
    pub(crate) output_index: Option<usize>,
    pub(crate) description: CString,
}

/// Opaque handle to a built scenario run (a world). Create with `maizedem_world_create*`,
/// free with `maizedem_world_destroy`.
pub struct MaizedemWorld {
    pub(crate) scenario: Scenario,
    pub(crate) run: Run,
    pub(crate) name: CString,
    pub(crate) description: CString,
    pub(crate) inputs: Vec<Named>,
    pub(crate) outputs: Vec<Named>,
    pub(crate) parameters: Vec<Param>,
    pub(crate) checks: Result<Vec<CheckEntry>, Fail>,
    pub(crate) poisoned: Cell<bool>,
}

impl MaizedemWorld {
    pub(crate) fn build(scenario: Scenario) -> FfiResult<MaizedemWorld> {
        let checks = verify::checks(&scenario).map_err(Fail::from);
        let run = Run::build_within(&scenario, memory_budget())?;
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

    pub(crate) fn input_by_name(&self, name: &str) -> FfiResult<usize> {
        self.run.input_index(name).ok_or_else(|| {
            let names: Vec<&str> = self.inputs.iter().map(|n| n.name.to_str().unwrap_or("")).collect();
            fail(MAIZEDEM_ERROR_UNKNOWN_NAME, format!("unknown input `{name}` (inputs: {})", list(&names)))
        })
    }

    pub(crate) fn output_by_name(&self, name: &str) -> FfiResult<usize> {
        self.run.output_index(name).ok_or_else(|| {
            let names: Vec<&str> = self.outputs.iter().map(|n| n.name.to_str().unwrap_or("")).collect();
            fail(MAIZEDEM_ERROR_UNKNOWN_NAME, format!("unknown output `{name}` (outputs: {})", list(&names)))
        })
    }

    pub(crate) fn checks(&self) -> FfiResult<&[CheckEntry]> {
        self.checks.as_deref().map_err(Clone::clone)
    }
}

/// The run must put each listed input/output at its listed index (lab contract).
pub(crate) fn contract(got: Option<usize>, i: usize, kind: &str, name: &CStr) -> FfiResult {
    if got == Some(i) {
        Ok(())
    } else {
        Err(fail(
            MAIZEDEM_ERROR_INTERNAL,
            format!("{kind} `{}` is listed at {i} but the run puts it at {got:?}", name.to_string_lossy()),
        ))
    }
}

pub(crate) fn list(names: &[&str]) -> String {
    if names.is_empty() {
        "none".to_string()
    } else {
        names.join(", ")
    }
}

/// Common body of the create functions: the scenario `source` (a name or TOML text) with
/// the `overrides` text and the seed, through the lab's one run specification.
pub(crate) fn create(out: *mut *mut MaizedemWorld, source: impl FnOnce() -> FfiResult<Source>, overrides: *const c_char, seed: Option<u64>) -> MaizedemStatus {
    guard(|| {
        let out = arg_out(out, "out")?;
        *out = std::ptr::null_mut();
        let overrides = if overrides.is_null() { Vec::new() } else { RunSpec::parse_overrides(arg_str(overrides, "overrides")?)? };
        let spec = RunSpec { source: source()?, overrides, seed, dt: None };
        let world = MaizedemWorld::build(spec.scenario()?)?;
        *out = Box::into_raw(Box::new(world));
        Ok(())
    })
}

// ------------------------------------------------------------------ library

/// Bytes a new world's buffers may take (0: [`maizedem_lab::default_memory_budget`]).
static MEMORY_BUDGET: AtomicU64 = AtomicU64::new(0);

fn memory_budget() -> usize {
    match MEMORY_BUDGET.load(Ordering::Relaxed) {
        0 => maizedem_lab::default_memory_budget(),
        b => usize::try_from(b).unwrap_or(usize::MAX),
    }
}

/// Set the bytes that the buffers of each world created from now on (on any thread) may
/// take; 0 restores the default, half the machine's physical memory. A scenario that needs
/// more is refused at creation with MAIZEDEM_ERROR_CAPACITY, naming both figures, before
/// anything is allocated; an allocation the system refuses is MAIZEDEM_ERROR_CAPACITY too,
/// never an abort. Existing worlds keep what they have.
#[no_mangle]
pub extern "C" fn maizedem_set_memory_budget(bytes: u64) -> MaizedemStatus {
    guard(|| {
        MEMORY_BUDGET.store(bytes, Ordering::Relaxed);
        Ok(())
    })
}

/// The memory budget in force for new worlds (bytes; the default resolved), into `*out`.
#[no_mangle]
pub unsafe extern "C" fn maizedem_memory_budget(out: *mut u64) -> MaizedemStatus {
    guard(|| {
        *arg_out(out, "out")? = memory_budget() as u64;
        Ok(())
    })
}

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

pub(crate) fn builtin_names() -> &'static [CString] {
    static NAMES: OnceLock<Vec<CString>> = OnceLock::new();
    NAMES.get_or_init(|| catalogue::builtin_names().map(cstring).collect())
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
    create(out, || Ok(Source::Name(arg_str(name_or_path, "name_or_path")?.to_string())), std::ptr::null(), None)
}

/// Create a world from scenario text (TOML, the format of docs/scenarios.md). Errors as for
/// maizedem_world_create; malformed text -> MAIZEDEM_ERROR_PARSE.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_create_from_text(toml: *const c_char, out: *mut *mut MaizedemWorld) -> MaizedemStatus {
    create(out, || Ok(Source::Text(arg_str(toml, "toml")?.to_string())), std::ptr::null(), None)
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
    create(out, || Ok(Source::Name(arg_str(name_or_path, "name_or_path")?.to_string())), overrides, Some(seed))
}

/// As maizedem_world_create_with_overrides, from scenario text (TOML).
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_create_from_text_with_overrides(
    toml: *const c_char,
    overrides: *const c_char,
    seed: u64,
    out: *mut *mut MaizedemWorld,
) -> MaizedemStatus {
    create(out, || Ok(Source::Text(arg_str(toml, "toml")?.to_string())), overrides, Some(seed))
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

/// Step on `threads` threads from now on: 1 = the caller's thread (the default of every new
/// world: its step never allocates), n > 1 = a pool of n, 0 = one per core. Results are
/// bit-identical for every count (docs/timings.md has what the second core gains). Too many for the system ->
/// MAIZEDEM_ERROR_INVALID.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_set_threads(world: *mut MaizedemWorld, threads: u32) -> MaizedemStatus {
    guard_mut(world, |w| Ok(w.run.set_threads(threads as usize)?))
}

/// Threads a step runs on, into `*out`.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_threads(world: *const MaizedemWorld, out: *mut u32) -> MaizedemStatus {
    guard_ref(world, |w| {
        *arg_out(out, "out")? = w.run.threads().min(u32::MAX as usize) as u32;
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

/// Advance until simulated time `t_s` (s); the current time (within 1e-12 relative) does
/// nothing. Not finite, or before the current time -> MAIZEDEM_ERROR_INVALID (the world is
/// unchanged; load a saved state to go back). Engine errors as for maizedem_world_step.
#[no_mangle]
pub unsafe extern "C" fn maizedem_world_advance_to(world: *mut MaizedemWorld, t_s: f64) -> MaizedemStatus {
    guard_mut(world, |w| {
        finite(t_s, "target time t (s)")?;
        Ok(w.run.advance_to(t_s)?)
    })
}
