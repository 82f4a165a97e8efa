//! Item 7: fmi2DoStep does not allocate. A counting global allocator counts the allocations
//! made on this thread while the exported fmi2 functions (called directly through the rlib)
//! step instantiated, initialised MaizeLab instances. VTK output (`vtk_path`) allocates and
//! does file I/O by design; with `vtk_path` empty (the default, or set to "") nothing does.
//! The same allocator keeps the bytes live on this thread, for the test that fmi2FreeInstance
//! frees what the interface allocated. Every instance here runs with `threads` = 1 (stepping on
//! the caller's thread): with more (the default 0 is one per core), rayon allocates as it hands
//! work to its pool, and the pool's memory is released by its threads after
//! fmi2FreeInstance returns (both seen since the default became every core, fef7bf5).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ffi::{c_char, c_void, CString};
use std::sync::atomic::{AtomicUsize, Ordering};

use maizedem_fmu::fmi2::spec::Model;
use maizedem_fmu::fmi2::types::{Byte, CallbackFunctions, Status, CO_SIMULATION, FALSE, TRUE};
use maizedem_fmu::*;

struct Counting;

/// vr of the `threads` parameter.
const THREADS: u32 = 7;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
    /// Bytes allocated minus bytes freed on this thread.
    static LIVE_BYTES: Cell<isize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        note(l.size() as isize);
        System.alloc(l)
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        note(l.size() as isize);
        System.alloc_zeroed(l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        note(n as isize - l.size() as isize);
        System.realloc(p, l, n)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        let _ = LIVE_BYTES.try_with(|b| b.set(b.get() - l.size() as isize));
        System.dealloc(p, l)
    }
}

fn note(bytes: isize) {
    let _ = LIVE_BYTES.try_with(|b| b.set(b.get() + bytes));
    let _ = COUNTING.try_with(|c| {
        if c.get() {
            let _ = COUNT.try_with(|n| n.set(n.get() + 1));
        }
    });
}

#[global_allocator]
static A: Counting = Counting;

fn allocations<R>(f: impl FnOnce() -> R) -> (R, usize) {
    COUNT.with(|n| n.set(0));
    COUNTING.with(|c| c.set(true));
    let r = f();
    COUNTING.with(|c| c.set(false));
    (r, COUNT.with(|n| n.get()))
}

static LOGGED: AtomicUsize = AtomicUsize::new(0);

/// A non-variadic logger (what ctypes importers pass too); it never allocates.
unsafe extern "C" fn logger(_env: *mut c_void, _name: *const c_char, _status: Status, _cat: *const c_char, _msg: *const c_char) {
    LOGGED.fetch_add(1, Ordering::Relaxed);
}

fn callbacks() -> CallbackFunctions {
    CallbackFunctions::with_logger(logger)
}

fn run(scenario: &str, logging_on: bool, steps: usize, vtk_off_explicitly: bool) {
    let cb = callbacks();
    let name = CString::new("alloc-test").unwrap();
    let guid = CString::new(MaizeLab::guid()).unwrap();
    unsafe {
        let c = fmi2Instantiate(name.as_ptr(), CO_SIMULATION, guid.as_ptr(), std::ptr::null(), &cb, FALSE, if logging_on { TRUE } else { FALSE });
        assert!(!c.is_null());
        let sc = CString::new(scenario).unwrap();
        let vr_s = [0u32];
        assert_eq!(fmi2SetString(c, vr_s.as_ptr(), 1, [sc.as_ptr()].as_ptr()), Status::Ok);
        assert_eq!(fmi2SetInteger(c, [THREADS].as_ptr(), 1, [1].as_ptr()), Status::Ok);
        if vtk_off_explicitly {
            let vr_vtk = MaizeLab::variables().iter().find(|v| v.name == "vtk_path").unwrap().vr;
            let vr_every = MaizeLab::variables().iter().find(|v| v.name == "vtk_every").unwrap().vr;
            let empty = CString::new("").unwrap();
            assert_eq!(fmi2SetString(c, [vr_vtk].as_ptr(), 1, [empty.as_ptr()].as_ptr()), Status::Ok);
            assert_eq!(fmi2SetInteger(c, [vr_every].as_ptr(), 1, [1].as_ptr()), Status::Ok);
        }
        assert_eq!(fmi2SetupExperiment(c, FALSE, 0.0, 0.0, FALSE, 0.0), Status::Ok);
        assert_eq!(fmi2EnterInitializationMode(c), Status::Ok);
        assert_eq!(fmi2ExitInitializationMode(c), Status::Ok);
        let mut dur = [0.0];
        assert_eq!(fmi2GetReal(c, [500u32].as_ptr(), 1, dur.as_mut_ptr()), Status::Ok);
        let h = dur[0] / steps as f64;
        // one warm-up step (nothing lazy is expected, but keep the test about steady state)
        assert_eq!(fmi2DoStep(c, 0.0, h, TRUE), Status::Ok);
        let outs_r = [200u32, 201, 202, 203, 204, 205, 206, 207, 400, 401];
        let outs_i = [300u32, 301, 302, 310];
        let mut vr_ = [0.0; 10];
        let mut vi = [0i32; 4];
        let input = [100u32];
        let before = LOGGED.load(Ordering::Relaxed);
        let (t, n) = allocations(|| {
            let mut t = h;
            for k in 1..steps {
                let next = (k + 1) as f64 * h;
                assert_eq!(fmi2DoStep(c, t, next - t, TRUE), Status::Ok);
                t = next;
                assert_eq!(fmi2GetReal(c, outs_r.as_ptr(), outs_r.len(), vr_.as_mut_ptr()), Status::Ok);
                assert_eq!(fmi2GetInteger(c, outs_i.as_ptr(), outs_i.len(), vi.as_mut_ptr()), Status::Ok);
                if k % 7 == 0 {
                    // the master may drive inputs between steps
                    let v = [vr_[0] * 0.0 - 1.0e-3];
                    assert_eq!(fmi2SetReal(c, input.as_ptr(), 1, v.as_ptr()), Status::Ok);
                }
            }
            t
        });
        assert_eq!(n, 0, "{scenario}: {n} heap allocations in {} fmi2DoStep/Get/Set rounds (logging {logging_on})", steps - 1);
        if logging_on {
            assert!(LOGGED.load(Ordering::Relaxed) > before, "logCalls messages were expected");
        }
        assert!((t - dur[0]).abs() < 1e-12 * dur[0].max(1.0));
        fmi2FreeInstance(c);
    }
}

#[test]
fn do_step_does_not_allocate() {
    for s in ["cantilever", "hertz_impact", "tensile_break", "incline", "torsion_bar"] {
        run(s, false, 60, false);
    }
}

#[test]
fn do_step_does_not_allocate_with_vtk_path_set_to_empty() {
    run("cantilever", false, 60, true);
    run("hertz_impact", true, 40, true);
}

#[test]
fn do_step_does_not_allocate_even_with_every_log_category_on() {
    run("hertz_impact", true, 40, false);
}

#[test]
fn the_counter_counts() {
    let (_, n) = allocations(|| vec![1u8; 16]);
    assert!(n >= 1);
}

/// Instantiate and initialise `scenario`, take two FMU states and deserialize a third, then
/// free the instance without freeing any of them: what the importer forgot, the FMU frees
/// (FMI 2.0, 2.1.5). Returns the state's size in bytes.
unsafe fn instance_with_states_left_behind(scenario: &str) -> usize {
    let cb = callbacks();
    let name = CString::new("leak-test").unwrap();
    let guid = CString::new(MaizeLab::guid()).unwrap();
    let c = fmi2Instantiate(name.as_ptr(), CO_SIMULATION, guid.as_ptr(), std::ptr::null(), &cb, FALSE, FALSE);
    assert!(!c.is_null());
    let sc = CString::new(scenario).unwrap();
    assert_eq!(fmi2SetString(c, [0u32].as_ptr(), 1, [sc.as_ptr()].as_ptr()), Status::Ok);
    assert_eq!(fmi2SetInteger(c, [THREADS].as_ptr(), 1, [1].as_ptr()), Status::Ok);
    assert_eq!(fmi2SetupExperiment(c, FALSE, 0.0, 0.0, FALSE, 0.0), Status::Ok);
    assert_eq!(fmi2EnterInitializationMode(c), Status::Ok);
    assert_eq!(fmi2ExitInitializationMode(c), Status::Ok);
    assert_eq!(fmi2DoStep(c, 0.0, 1e-4, TRUE), Status::Ok);
    let (mut a, mut b, mut d) = (std::ptr::null_mut(), std::ptr::null_mut(), std::ptr::null_mut());
    assert_eq!(fmi2GetFMUstate(c, &mut a), Status::Ok);
    assert_eq!(fmi2GetFMUstate(c, &mut b), Status::Ok);
    let mut size = 0usize;
    assert_eq!(fmi2SerializedFMUstateSize(c, a, &mut size), Status::Ok);
    let mut buf = vec![0 as Byte; size];
    assert_eq!(fmi2SerializeFMUstate(c, a, buf.as_mut_ptr(), size), Status::Ok);
    assert_eq!(fmi2DeSerializeFMUstate(c, buf.as_ptr(), size, &mut d), Status::Ok);
    drop(buf);
    fmi2FreeInstance(c);
    size
}

#[test]
fn free_instance_frees_the_fmu_states_the_importer_did_not() {
    unsafe {
        // once first: whatever is initialised lazily (the GUID, the scenario tables) stays
        instance_with_states_left_behind("hertz_impact");
        let before = LIVE_BYTES.with(|b| b.get());
        let size = instance_with_states_left_behind("hertz_impact");
        let after = LIVE_BYTES.with(|b| b.get());
        assert!(size > 100, "a state of {size} bytes");
        // three states of `size` bytes each would be left behind by an FMU that leaked them
        assert_eq!(after - before, 0, "{} bytes still live after fmi2FreeInstance (a state is {size} bytes)", after - before);
    }
}
