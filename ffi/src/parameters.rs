//! Named parameters and the analytic checks of verification scenarios.

use std::ffi::{c_char, c_int};

use crate::guard::*;
use crate::status::{fail, MaizedemStatus::{self, *}};
use crate::world::*;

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
