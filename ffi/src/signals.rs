//! Inputs a master drives and outputs it reads.

use std::ffi::c_char;

use crate::guard::*;
use crate::status::{fail, MaizedemStatus::{self, *}};
use crate::world::*;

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
