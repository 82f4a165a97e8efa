//! Snapshots (save/load state) and output files (VTK).

use std::ffi::c_char;

use crate::guard::*;
use crate::status::{fail, lab_status, MaizedemStatus::{self, *}};
use crate::world::*;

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
