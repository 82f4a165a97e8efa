//! fmi2DoStep, fmi2GetReal/Integer and fmi2SetReal of an input of MaizeDrive do not allocate (a
//! counting global allocator, calls through the shared layer's generic api in-process, with
//! logCalls on and off), so the drive is fit for a real-time co-simulation step.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ffi::{c_char, c_void, CString};

use maizedem_fmi2::api;
use maizedem_fmi2::spec::Model;
use maizedem_fmi2::types::{CallbackFunctions, Status, CO_SIMULATION, FALSE, TRUE};
use maizedem_fmu_drive::MaizeDrive;

struct Counting;

thread_local! {
    static ON: Cell<bool> = const { Cell::new(false) };
    static N: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count();
        System.alloc(l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        count();
        System.realloc(p, l, n)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
}

fn count() {
    let _ = ON.try_with(|on| {
        if on.get() {
            let _ = N.try_with(|n| n.set(n.get() + 1));
        }
    });
}

#[global_allocator]
static A: Counting = Counting;

fn allocations(f: impl FnOnce()) -> usize {
    N.with(|n| n.set(0));
    ON.with(|on| on.set(true));
    f();
    ON.with(|on| on.set(false));
    N.with(|n| n.get())
}

unsafe extern "C" fn logger(_env: *mut c_void, _name: *const c_char, _status: Status, _cat: *const c_char, _msg: *const c_char) {}

fn callbacks() -> CallbackFunctions {
    CallbackFunctions::with_logger(logger)
}

#[test]
fn do_step_get_and_set_input_do_not_allocate() {
    let cb = callbacks();
    for logging in [FALSE, TRUE] {
        let name = CString::new("drive").unwrap();
        let guid = CString::new(MaizeDrive::guid()).unwrap();
        unsafe {
            let c = api::instantiate::<MaizeDrive>(name.as_ptr(), CO_SIMULATION, guid.as_ptr(), std::ptr::null(), &cb, FALSE, logging);
            assert!(!c.is_null());
            assert_eq!(api::setup_experiment::<MaizeDrive>(c, FALSE, 0.0, 0.0, FALSE, 0.0), Status::Ok);
            assert_eq!(api::enter_initialization_mode::<MaizeDrive>(c), Status::Ok);
            assert_eq!(api::exit_initialization_mode::<MaizeDrive>(c), Status::Ok);
            let outs: Vec<u32> = (200..217).collect();
            let mut vals = vec![0.0; outs.len()];
            let mut sat = [0i32];
            let (load_vr, h) = (100u32, 1e-3);
            let n = allocations(|| {
                for k in 0..200 {
                    let load = [40.0 * ((k as f64) * 0.1).sin()];
                    assert_eq!(api::set_real::<MaizeDrive>(c, &load_vr, 1, load.as_ptr()), Status::Ok);
                    assert_eq!(api::do_step::<MaizeDrive>(c, k as f64 * h, h, TRUE), Status::Ok);
                    assert_eq!(api::get_real::<MaizeDrive>(c, outs.as_ptr(), outs.len(), vals.as_mut_ptr()), Status::Ok);
                    assert_eq!(api::get_integer::<MaizeDrive>(c, &300, 1, sat.as_mut_ptr()), Status::Ok);
                }
            });
            assert_eq!(n, 0, "allocations in 200 steps (logCalls = {logging})");
            assert!(vals[0] > 30.0, "the drive did spin up: {} rad/s", vals[0]);
            api::free_instance::<MaizeDrive>(c);
        }
    }
}
