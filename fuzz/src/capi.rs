//! Target `capi`: the C ABI (include/maizedem.h) driven as a C host would, by a byte stream
//! decoded into a sequence of calls with arbitrary values: create (built-in, scenario text,
//! overrides, seed), set input (by index and by name), step, advance, advance to, save
//! state (buffers of any length, NULL), load state (saved, bit-flipped, truncated, foreign,
//! NULL), the queries, threads and destroy, on up to two worlds and on NULL handles.
//!
//! Checks: every call returns a status of the header's enum and never
//! `MAIZEDEM_ERROR_INTERNAL` (a panic the boundary caught is a bug); a failed create leaves
//! `*out` NULL; `maizedem_last_error_message` is never NULL; an OK save loads back OK.
//! Bounded (not a finding): a step takes at most [`MAX_SUBSTEPS`] sub-steps, worlds are
//! built within [`MEMORY_BUDGET`], threads ≤ 2.

use std::ffi::{c_char, c_int, CStr, CString};
use std::ptr::{null, null_mut};

use maizedem::*;

use crate::{bounded_step, Bytes, MAX_SUBSTEPS, MEMORY_BUDGET};

fn ok(s: MaizedemStatus, what: &str) -> bool {
    let code = s as c_int;
    assert!((0..=12).contains(&code), "{what}: status {code} is not in the header's enum");
    assert!(s != MaizedemStatus::MAIZEDEM_ERROR_INTERNAL, "{what}: MAIZEDEM_ERROR_INTERNAL: {}", last_error());
    // SAFETY: maizedem_last_error_message never returns NULL (checked) and is NUL-terminated.
    s == MaizedemStatus::MAIZEDEM_OK
}

fn last_error() -> String {
    let p = maizedem_last_error_message();
    assert!(!p.is_null(), "maizedem_last_error_message returned NULL");
    // SAFETY: a NUL-terminated string valid until the next call on this thread.
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}

/// A C string of fuzzed text (an interior NUL ends it, as it would in C).
fn c_text(s: &str) -> CString {
    CString::new(s.split('\0').next().unwrap_or("")).unwrap()
}

unsafe fn create(b: &mut Bytes) -> *mut MaizedemWorld {
    let mut w: *mut MaizedemWorld = 0x1 as *mut MaizedemWorld; // must be reset to NULL on failure
    let mut n = 0usize;
    ok(maizedem_builtin_count(&mut n), "builtin_count");
    let kind = b.u8();
    let pick = b.u8() as usize;
    let mut name: *const c_char = null();
    // A name outside the list (out of range) is an error; a fuzzed name is looked up.
    let status = match kind % 5 {
        0 | 1 => {
            let s = maizedem_builtin_name(pick % (n + 1), &mut name);
            if !ok(s, "builtin_name") {
                return null_mut();
            }
            if kind % 5 == 0 {
                maizedem_world_create(name, &mut w)
            } else {
                let ov = c_text(&b.string(64));
                let seed = b.u64();
                maizedem_world_create_with_overrides(name, if pick & 0x80 != 0 { null() } else { ov.as_ptr() }, seed, &mut w)
            }
        }
        2 => {
            let text = c_text(&b.string(255));
            maizedem_world_create_from_text(text.as_ptr(), &mut w)
        }
        3 => {
            let text = c_text(&b.string(255));
            let ov = c_text(&b.string(64));
            maizedem_world_create_from_text_with_overrides(text.as_ptr(), ov.as_ptr(), b.u64(), &mut w)
        }
        _ => {
            // NULL arguments.
            let s = if pick & 1 == 0 { maizedem_world_create(null(), &mut w) } else { maizedem_world_create_from_text(c"x".as_ptr(), null_mut()) };
            assert!(!ok(s, "create(NULL)"));
            if pick & 1 != 0 {
                return null_mut();
            }
            s
        }
    };
    if ok(status, "create") {
        assert!(!w.is_null(), "create: OK but *out is NULL");
        w
    } else {
        assert!(w.is_null(), "create failed ({}) but left *out = {w:?}", last_error());
        null_mut()
    }
}

/// The body.
pub fn run(data: &[u8]) {
    // SAFETY: every pointer passed below is NULL, a live handle from create, or a buffer
    // of the length passed with it, as the header requires.
    unsafe { run_calls(data) }
}

unsafe fn run_calls(data: &[u8]) {
    ok(maizedem_set_memory_budget(MEMORY_BUDGET as u64), "set_memory_budget");
    let mut b = Bytes::new(data);
    let mut worlds: [*mut MaizedemWorld; 2] = [create(&mut b), null_mut()];
    let mut saved: Vec<Vec<u8>> = Vec::new();
    let mut ops = 0;
    while !b.is_empty() && ops < 64 {
        ops += 1;
        let op = b.u8();
        let slot = (op >> 7) as usize;
        let w = worlds[slot];
        match op & 0x7f {
            0 => {
                if !w.is_null() {
                    ok(maizedem_world_destroy(w), "destroy");
                    worlds[slot] = null_mut();
                } else {
                    assert!(!ok(maizedem_world_destroy(w), "destroy(NULL)"));
                }
            }
            1 => {
                if w.is_null() {
                    worlds[slot] = create(&mut b);
                }
            }
            2 => {
                let i = b.u8() as usize;
                ok(maizedem_world_set_input_at(w, i, b.f64()), "set_input_at");
            }
            3 => {
                let i = b.u8() as usize;
                let v = b.f64();
                let mut name: *const c_char = null();
                if ok(maizedem_world_input_name(w, i, &mut name), "input_name") {
                    ok(maizedem_world_set_input(w, name, v), "set_input");
                } else {
                    let n = c_text(&b.string(16));
                    ok(maizedem_world_set_input(w, if i & 1 == 0 { n.as_ptr() } else { null() }, v), "set_input(name)");
                }
            }
            4 => {
                ok(maizedem_world_step(w, b.u8() as u64 % (MAX_SUBSTEPS + 1)), "step");
            }
            5 => {
                let mut dt = 0.0;
                let _ = ok(maizedem_world_dt(w, &mut dt), "dt");
                ok(maizedem_world_advance(w, bounded_step(b.f64(), dt)), "advance");
            }
            6 => {
                let (mut dt, mut t) = (0.0, 0.0);
                let _ = ok(maizedem_world_dt(w, &mut dt), "dt");
                let _ = ok(maizedem_world_time(w, &mut t), "time");
                let target = b.f64();
                let target = if target.is_finite() && target > t { t + bounded_step(target - t, dt) } else { target };
                ok(maizedem_world_advance_to(w, target), "advance_to");
            }
            7 => {
                // Save into a buffer of the size asked, or off by a fuzzed amount, or NULL.
                let mut need = 0usize;
                let _ = ok(maizedem_world_state_size(w, &mut need), "state_size");
                let delta = b.u8() as i64 - 128;
                let len = if delta.abs() < 100 { need } else { (need as i64 + delta).max(0) as usize };
                let mut buf = vec![0u8; len];
                let mut written = usize::MAX;
                let null_buf = b.u8() == 0xff;
                let s = maizedem_world_save_state(w, if null_buf { null_mut() } else { buf.as_mut_ptr() }, len, &mut written);
                if ok(s, "save_state") {
                    assert!(written <= len, "save_state wrote {written} of {len}");
                    buf.truncate(written);
                    // A snapshot just taken loads back.
                    assert!(ok(maizedem_world_load_state(w, buf.as_ptr(), buf.len()), "load_state(just saved)"), "{}", last_error());
                    saved.push(buf);
                    if saved.len() > 4 {
                        saved.remove(0);
                    }
                }
            }
            8 => {
                // Load a saved snapshot (maybe of the other world), flipped, cut or raw bytes.
                let how = b.u8();
                let mut bytes = match saved.get(how as usize % 5) {
                    Some(s) => s.clone(),
                    None => b.chunk().to_vec(),
                };
                if how & 0x10 != 0 && !bytes.is_empty() {
                    let at = b.u16() as usize % bytes.len();
                    bytes[at] ^= 1 << (b.u8() % 8);
                }
                if how & 0x20 != 0 {
                    let cut = b.u16() as usize;
                    bytes.truncate(bytes.len().saturating_sub(cut));
                }
                let p = if how & 0x40 != 0 { null() } else { bytes.as_ptr() };
                ok(maizedem_world_load_state(w, p, bytes.len()), "load_state");
            }
            9 => {
                ok(maizedem_world_set_threads(w, (b.u8() % 3) as u32), "set_threads");
            }
            10 => {
                let i = b.u8() as usize;
                let mut x = 0.0;
                ok(maizedem_world_get_output_at(w, i, &mut x), "get_output_at");
                ok(maizedem_world_get_input_at(w, i, &mut x), "get_input_at");
                let mut name: *const c_char = null();
                if ok(maizedem_world_output_name(w, i, &mut name), "output_name") {
                    assert!(ok(maizedem_world_get_output(w, name, &mut x), "get_output"), "{}", last_error());
                }
                let mut unit: *const c_char = null();
                ok(maizedem_world_output_unit(w, i, &mut unit), "output_unit");
                ok(maizedem_world_input_unit(w, i, &mut unit), "input_unit");
            }
            11 => {
                let len = b.u8() as usize;
                let mut out = vec![0.0; len];
                let mut written = 0usize;
                let p = if len == 0 && b.u8() & 1 == 1 { null_mut() } else { out.as_mut_ptr() };
                ok(maizedem_world_get_outputs(w, p, len, &mut written), "get_outputs");
            }
            12 => {
                let i = b.u8() as usize;
                let (mut name, mut unit): (*const c_char, *const c_char) = (null(), null());
                let mut v = 0.0;
                let mut n = 0usize;
                ok(maizedem_world_parameter_count(w, &mut n), "parameter_count");
                ok(maizedem_world_parameter(w, i, &mut name, &mut v, &mut unit), "parameter");
                ok(maizedem_world_check_count(w, &mut n), "check_count");
                let (mut e, mut tol, mut abs, mut pass) = (0.0, 0.0, 0, 0);
                ok(maizedem_world_check(w, i, &mut name, &mut e, &mut tol, &mut abs), "check");
                ok(maizedem_world_check_description(w, i, &mut name), "check_description");
                ok(maizedem_world_check_evaluate(w, i, &mut v, &mut pass), "check_evaluate");
            }
            13 => {
                let (mut x, mut n, mut p) = (0.0, 0usize, null());
                let mut th = 0u32;
                ok(maizedem_world_time(w, &mut x), "time");
                ok(maizedem_world_duration(w, &mut x), "duration");
                ok(maizedem_world_threads(w, &mut th), "threads");
                ok(maizedem_world_input_count(w, &mut n), "input_count");
                ok(maizedem_world_output_count(w, &mut n), "output_count");
                ok(maizedem_world_name(w, &mut p), "name");
                ok(maizedem_world_description(w, &mut p), "description");
                let name = c_text(&b.string(24));
                ok(maizedem_world_output_index(w, name.as_ptr(), &mut n), "output_index");
                ok(maizedem_world_input_index(w, name.as_ptr(), &mut n), "input_index");
                ok(maizedem_world_time(w, null_mut()), "time(NULL)");
            }
            14 => {
                let s = b.u8() as c_int - 2;
                let p = maizedem_status_name(s);
                assert!(!p.is_null());
                let _ = last_error();
            }
            _ => {}
        }
    }
    for w in worlds {
        if !w.is_null() {
            ok(maizedem_world_destroy(w), "destroy");
        }
    }
}
