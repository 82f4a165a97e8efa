//! The per-thread last error, the panic guards every entry point runs in, and argument checks.

use std::cell::RefCell;
use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::status::{fail, Fail, FfiResult, MaizedemStatus::{self, *}};
use crate::world::MaizedemWorld;

// ------------------------------------------------------------------ last error, guards

thread_local! {
    pub(crate) static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

/// A C string from Rust text; an interior NUL (never expected) becomes '?'.
pub(crate) fn cstring(s: &str) -> CString {
    CString::new(s.replace('\0', "?")).unwrap_or_default()
}

pub(crate) fn set_last_error(msg: &str) {
    let c = cstring(msg);
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
}

pub(crate) fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".to_string()
    }
}

pub(crate) fn internal(p: &(dyn std::any::Any + Send)) -> Fail {
    fail(MAIZEDEM_ERROR_INTERNAL, format!("internal error (panic caught): {}", panic_message(p)))
}

/// Run `f`, catching panics; record the message of a failure.
pub(crate) fn guard(f: impl FnOnce() -> FfiResult) -> MaizedemStatus {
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

pub(crate) fn poisoned_fail() -> Fail {
    fail(
        MAIZEDEM_ERROR_INTERNAL,
        "world is unusable after an earlier internal error (panic); destroy it",
    )
}

/// Run `f` on a shared world: NULL and poisoned checks, and a panic poisons the world.
pub(crate) fn guard_ref(world: *const MaizedemWorld, f: impl FnOnce(&MaizedemWorld) -> FfiResult) -> MaizedemStatus {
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
pub(crate) fn guard_mut(world: *mut MaizedemWorld, f: impl FnOnce(&mut MaizedemWorld) -> FfiResult) -> MaizedemStatus {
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
pub(crate) fn arg_str<'a>(p: *const c_char, what: &str) -> FfiResult<&'a str> {
    if p.is_null() {
        return Err(fail(MAIZEDEM_ERROR_NULL, format!("`{what}` is NULL")));
    }
    // SAFETY: the caller passes a NUL-terminated string that outlives the call.
    let c = unsafe { CStr::from_ptr(p) };
    c.to_str().map_err(|e| fail(MAIZEDEM_ERROR_INVALID, format!("`{what}` is not valid UTF-8: {e}")))
}

/// A required out-pointer.
pub(crate) fn arg_out<'a, T>(p: *mut T, what: &str) -> FfiResult<&'a mut T> {
    // SAFETY: the caller passes a valid, aligned pointer to writable storage (or NULL).
    unsafe { p.as_mut() }.ok_or_else(|| fail(MAIZEDEM_ERROR_NULL, format!("`{what}` is NULL")))
}

/// An optional out-pointer: write when not NULL.
pub(crate) fn put_opt<T>(p: *mut T, v: T) {
    // SAFETY: as for arg_out; NULL is skipped.
    if let Some(r) = unsafe { p.as_mut() } {
        *r = v;
    }
}

pub(crate) fn finite(v: f64, what: &str) -> FfiResult {
    if v.is_finite() {
        Ok(())
    } else {
        Err(fail(MAIZEDEM_ERROR_INVALID, format!("{what} must be finite, got {v}")))
    }
}

pub(crate) fn index(i: usize, n: usize, what: &str) -> FfiResult {
    if i < n {
        Ok(())
    } else {
        Err(fail(MAIZEDEM_ERROR_INDEX, format!("{what} index {i} out of range (count {n})")))
    }
}
