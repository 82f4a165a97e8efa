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

mod guard;
mod parameters;
mod signals;
mod state;
mod status;
mod world;

pub use parameters::*;
pub use signals::*;
pub use state::*;
pub use status::*;
pub use world::*;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guard::{guard, guard_mut};
    use std::ffi::{c_char, c_int};
    use crate::status::MaizedemStatus::*;
    use std::ffi::{CStr, CString};

    #[test]
    fn guard_maps_panic_to_internal() {
        let s = guard(|| panic!("boom"));
        assert_eq!(s, MAIZEDEM_ERROR_INTERNAL);
        let msg = unsafe { CStr::from_ptr(maizedem_last_error_message()) }.to_str().unwrap().to_string();
        assert!(msg.contains("boom"), "{msg}");
    }

    /// The override grammar is the lab's (`RunSpec::parse_overrides`); here its statuses.
    #[test]
    fn overrides_map_to_statuses() {
        let create = |text: &str| {
            let (name, overrides) = (CString::new("cantilever").unwrap(), CString::new(text).unwrap());
            let mut w = std::ptr::null_mut();
            let s = unsafe { maizedem_world_create_with_overrides(name.as_ptr(), overrides.as_ptr(), 0, &mut w) };
            if !w.is_null() {
                unsafe { maizedem_world_destroy(w) };
            }
            s
        };
        assert_eq!(create(" scenario.duration = 0.02 ; ;"), MAIZEDEM_OK);
        assert_eq!(create(""), MAIZEDEM_OK);
        for (text, status) in [("a", MAIZEDEM_ERROR_PARSE), ("=1", MAIZEDEM_ERROR_PARSE), ("a=x", MAIZEDEM_ERROR_PARSE), ("a=nan", MAIZEDEM_ERROR_INVALID), ("a.b=1", MAIZEDEM_ERROR_UNKNOWN_NAME)] {
            assert_eq!(create(text), status, "{text}");
        }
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

