//! Target `fmi2`: the FMI 2.0 call sequence against the real functions of the FMU
//! (`maizedem_fmu::fmi2*`, the symbols the cdylib exports): an arbitrary order of all 44
//! functions with arbitrary arguments, on up to two instances, including
//! fmi2FreeInstance, NULL components, NULL and foreign FMU states, freed states, NULL
//! arrays with nvr > 0, unknown value references, non-finite reals, buffers too small,
//! bit-flipped serialized states, and logging switched on and off. The logger is a Rust
//! function that reads every argument.
//!
//! Checks: no call returns fmi2Fatal (the layer answers a caught panic with it) or a status
//! outside the enum; a failed fmi2Instantiate returns NULL; every logged message is a valid
//! C string whose `%` are escaped (`%%`); strings from fmi2GetString are readable.
//! Bounded (not a finding): `max_substeps` ≤ [`MAX_SUBSTEPS`], `threads` ≤ 2, the memory
//! budget ≤ [`MEMORY_BUDGET`], `vtk_path` only "" or an unwritable path, and `scenario`
//! never a path with `/` (a fuzzed path could name a device).

use std::ffi::{c_char, c_void, CStr, CString};
use std::ptr::{null, null_mut};

use maizedem_fmu::fmi2::spec::Model;
use maizedem_fmu::fmi2::types::*;
use maizedem_fmu::*;

use crate::{builtins, Bytes, MAX_SUBSTEPS, MEMORY_BUDGET};

/// The logger: reads every string and checks the message is a safe printf format.
unsafe extern "C" fn logger(_env: *mut c_void, name: *const c_char, status: Status, category: *const c_char, message: *const c_char) {
    assert!((status as i32) <= 5, "logged status {}", status as i32);
    for p in [name, category] {
        if !p.is_null() {
            let _ = CStr::from_ptr(p).to_bytes().len();
        }
    }
    assert!(!message.is_null(), "logged a NULL message");
    let m = CStr::from_ptr(message).to_bytes();
    let mut i = 0;
    while i < m.len() {
        if m[i] == b'%' {
            assert!(m.get(i + 1) == Some(&b'%'), "unescaped % in a logged message: {}", String::from_utf8_lossy(m));
            i += 1;
        }
        i += 1;
    }
}

/// The callbacks: our logger (or none).
pub fn callbacks(with_logger: bool) -> CallbackFunctions {
    type Plain = unsafe extern "C" fn(*mut c_void, *const c_char, Status, *const c_char, *const c_char);
    type Variadic = unsafe extern "C" fn(*mut c_void, *const c_char, Status, *const c_char, *const c_char, ...);
    // SAFETY: on the C ABI of x86-64 and aarch64 Linux a variadic callee that reads only its
    // named arguments is called like this non-variadic one; the FMU never passes variadic
    // arguments (its messages escape `%`). The FMU's own tests use the same logger shape.
    let f: Variadic = unsafe { std::mem::transmute::<Plain, Variadic>(logger) };
    CallbackFunctions {
        logger: if with_logger { Some(f) } else { None },
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: null_mut(),
    }
}

fn check(s: Status, what: &str) -> Status {
    assert!((s as i32) <= 5, "{what}: status {}", s as i32);
    assert!(s != Status::Fatal, "{what}: fmi2Fatal (a panic was caught, or a call after one)");
    s
}

/// A live instance with the harness's bounds set (the parameters can be set in state
/// instantiated, before anything is built).
pub unsafe fn bound(c: Component) {
    let vr = [3u32, 7, 8];
    let v = [MAX_SUBSTEPS as i32, 1, (MEMORY_BUDGET / 1_000_000) as i32];
    check(fmi2SetInteger(c, vr.as_ptr(), 3, v.as_ptr()), "bound");
}

/// Instantiate an instance of MaizeLab (the one GUID), bounded.
pub unsafe fn instantiate(cb: &CallbackFunctions, logging: bool) -> Component {
    let g = CString::new(MaizeLab::guid()).unwrap();
    let c = fmi2Instantiate(c"fuzz".as_ptr(), CO_SIMULATION, g.as_ptr(), null(), cb, FALSE, logging as Boolean);
    assert!(!c.is_null(), "fmi2Instantiate failed with valid arguments");
    bound(c);
    c
}

/// Value references: the table's (every kind) and a few that are not.
fn vr(b: &mut Bytes) -> u32 {
    let vars = MaizeLab::variables();
    let k = b.u8() as usize;
    if k < 240 {
        vars[k % vars.len()].vr
    } else {
        b.u32()
    }
}

/// A string value for `vr` within the bounds (see the module doc).
fn string_value(vr: u32, b: &mut Bytes) -> CString {
    let names = builtins();
    let k = b.u8() as usize;
    let s = match vr {
        0 if k < 128 => names[k % names.len()].to_string(),
        5 => {
            if k & 1 == 0 {
                String::new()
            } else {
                "/proc/maizedem-fuzz/vtk".to_string()
            }
        }
        _ => b.string(48).replace('/', "_"),
    };
    CString::new(s.split('\0').next().unwrap_or("")).unwrap()
}

fn int_value(vr: u32, x: i32) -> i32 {
    let cap = |m: i32| if x >= 0 { x.min(m) } else { x };
    match vr {
        3 => cap(MAX_SUBSTEPS as i32),
        7 => cap(2),
        8 if x == 0 => (MEMORY_BUDGET / 1_000_000) as i32,
        8 => cap((MEMORY_BUDGET / 1_000_000) as i32),
        _ => x,
    }
}

/// The body.
pub fn run(data: &[u8]) {
    // SAFETY: every component is NULL or live (freed ones are dropped from the list), every
    // array has the length passed with it or is NULL, every string is NUL-terminated.
    unsafe { run_calls(data) }
}

unsafe fn run_calls(data: &[u8]) {
    let mut b = Bytes::new(data);
    let cb = callbacks(true);
    let mut inst: [Component; 2] = [instantiate(&cb, b.u8() & 1 == 1), null_mut()];
    let mut time = [0.0f64; 2];
    let mut states: Vec<FmuState> = Vec::new(); // live and freed: only ever compared by the FMU
    let mut serialized: Vec<Vec<u8>> = Vec::new();
    let mut strings: Vec<CString> = Vec::new();
    let mut ops = 0;
    while !b.is_empty() && ops < 48 {
        ops += 1;
        let op = b.u8();
        let slot = (op >> 7) as usize;
        let c = if b.u8() == 0xff { null_mut() } else { inst[slot] };
        let n = (b.u8() % 4) as usize;
        // Value references and a NULL array now and then (nvr > 0 with NULL → fmi2Error).
        let vrs: Vec<u32> = (0..n).map(|_| vr(&mut b)).collect();
        let null_arrays = b.u8() == 0xfe;
        let vp = if null_arrays { null() } else { vrs.as_ptr() };
        match op & 0x7f {
            0 => {
                let _ = CStr::from_ptr(fmi2GetTypesPlatform());
                let _ = CStr::from_ptr(fmi2GetVersion());
            }
            1 => {
                let cats = [c"logAll".as_ptr(), c"logStatusError".as_ptr(), c"logCalls".as_ptr(), c"nonsense".as_ptr(), null()];
                let k = (b.u8() % 6) as usize;
                let on = b.u8() as i32 % 3;
                let first = (b.u8() % 5) as usize;
                let p = if null_arrays { null() } else { cats[first..].as_ptr() };
                check(fmi2SetDebugLogging(c, on, k.min(5 - first), p), "fmi2SetDebugLogging");
            }
            2 => {
                // fmi2Instantiate with arbitrary arguments; a valid one takes a free slot.
                let how = b.u8();
                let g = CString::new(MaizeLab::guid()).unwrap();
                let other = CString::new(b.string(40).replace('\0', "")).unwrap();
                let guid = match how % 4 {
                    0 | 1 => g.as_ptr(),
                    2 => other.as_ptr(),
                    _ => null(),
                };
                let no_log = callbacks(false);
                let f: *const CallbackFunctions = match (how >> 2) % 4 {
                    0 | 1 => &cb,
                    2 => &no_log,
                    _ => null(),
                };
                let name = if how & 0x10 != 0 { null() } else { c"fuzz2".as_ptr() };
                let ty = FmuType(if how & 0x20 != 0 { b.u32() as i32 } else { 1 });
                let x = fmi2Instantiate(name, ty, guid, null(), f, FALSE, (how >> 6) as Boolean);
                let valid = how % 4 < 2 && (how >> 2) % 4 < 2 && !name.is_null() && ty == CO_SIMULATION;
                assert_eq!(!x.is_null(), valid, "fmi2Instantiate (how = {how:#x}, type {})", ty.0);
                if !x.is_null() {
                    bound(x);
                    if let Some(k) = inst.iter().position(|i| i.is_null()) {
                        inst[k] = x;
                        time[k] = 0.0;
                    } else {
                        fmi2FreeInstance(x);
                    }
                }
            }
            3 => {
                fmi2FreeInstance(c);
                if !c.is_null() {
                    inst[slot] = null_mut();
                }
            }
            4 => {
                let start = if b.u8() & 1 == 0 { 0.0 } else { b.f64() };
                let stop = b.f64();
                let s = check(fmi2SetupExperiment(c, b.u8() as i32 % 2, b.f64(), start, b.u8() as i32 % 2, stop), "fmi2SetupExperiment");
                if s == Status::Ok {
                    time[slot] = start;
                }
            }
            5 => {
                check(fmi2EnterInitializationMode(c), "fmi2EnterInitializationMode");
            }
            6 => {
                check(fmi2ExitInitializationMode(c), "fmi2ExitInitializationMode");
            }
            7 => {
                check(fmi2Terminate(c), "fmi2Terminate");
            }
            8 => {
                if check(fmi2Reset(c), "fmi2Reset") == Status::Ok {
                    bound(c);
                    time[slot] = 0.0;
                }
            }
            9 => {
                let mut out = vec![0.0; n];
                check(fmi2GetReal(c, vp, n, if null_arrays { null_mut() } else { out.as_mut_ptr() }), "fmi2GetReal");
            }
            10 => {
                let mut out = vec![0; n];
                check(fmi2GetInteger(c, vp, n, out.as_mut_ptr()), "fmi2GetInteger");
            }
            11 => {
                let mut out = vec![0; n];
                check(fmi2GetBoolean(c, vp, n, out.as_mut_ptr()), "fmi2GetBoolean");
            }
            12 => {
                let mut out: Vec<FmiString> = vec![null(); n];
                if check(fmi2GetString(c, vp, n, out.as_mut_ptr()), "fmi2GetString") == Status::Ok {
                    for p in out {
                        assert!(!p.is_null(), "fmi2GetString: OK with a NULL string");
                        let _ = CStr::from_ptr(p).to_bytes().len();
                    }
                }
            }
            13 => {
                let v: Vec<f64> = (0..n).map(|_| b.f64()).collect();
                check(fmi2SetReal(c, vp, n, v.as_ptr()), "fmi2SetReal");
            }
            14 => {
                let v: Vec<i32> = vrs.iter().map(|&r| int_value(r, b.u32() as i32)).collect();
                check(fmi2SetInteger(c, vp, n, v.as_ptr()), "fmi2SetInteger");
            }
            15 => {
                let v: Vec<i32> = (0..n).map(|_| b.u8() as i32 - 1).collect();
                check(fmi2SetBoolean(c, vp, n, v.as_ptr()), "fmi2SetBoolean");
            }
            16 => {
                let s: Vec<CString> = vrs.iter().map(|&r| string_value(r, &mut b)).collect();
                let mut p: Vec<FmiString> = s.iter().map(|x| x.as_ptr()).collect();
                if b.u8() == 0xfd && n > 0 {
                    p[0] = null();
                }
                check(fmi2SetString(c, vp, n, p.as_ptr()), "fmi2SetString");
                strings = s; // kept alive past the call, as an importer might
            }
            17 => {
                // A new state (NULL in), or one of ours overwritten, or a foreign pointer.
                let k = b.u8() as usize;
                let mut s: FmuState = if k < 128 { null_mut() } else { states.get(k % 8).copied().unwrap_or(null_mut()) };
                let p: *mut FmuState = if k == 0x7f { null_mut() } else { &mut s };
                if check(fmi2GetFMUstate(c, p), "fmi2GetFMUstate") == Status::Ok && !s.is_null() && !states.contains(&s) {
                    states.push(s);
                }
            }
            18 => {
                let s = states.get(b.u8() as usize % 8).copied().unwrap_or(null_mut());
                check(fmi2SetFMUstate(c, s), "fmi2SetFMUstate");
            }
            19 => {
                let k = b.u8() as usize;
                let mut s = states.get(k % 8).copied().unwrap_or(null_mut());
                let p: *mut FmuState = if k == 0xff { null_mut() } else { &mut s };
                check(fmi2FreeFMUstate(c, p), "fmi2FreeFMUstate");
            }
            20 => {
                let s = states.get(b.u8() as usize % 8).copied().unwrap_or(null_mut());
                let mut size = 0usize;
                check(fmi2SerializedFMUstateSize(c, s, if null_arrays { null_mut() } else { &mut size }), "fmi2SerializedFMUstateSize");
            }
            21 => {
                let s = states.get(b.u8() as usize % 8).copied().unwrap_or(null_mut());
                let mut size = 0usize;
                let _ = fmi2SerializedFMUstateSize(c, s, &mut size);
                let short = b.u8() as usize % 4 == 0;
                let len = if short { size.saturating_sub(b.u8() as usize + 1) } else { size };
                let mut buf = vec![0u8; len];
                let p = if null_arrays { null_mut() } else { buf.as_mut_ptr() as *mut Byte };
                if check(fmi2SerializeFMUstate(c, s, p, len), "fmi2SerializeFMUstate") == Status::Ok {
                    serialized.push(buf);
                    if serialized.len() > 4 {
                        serialized.remove(0);
                    }
                }
            }
            22 => {
                let mut bytes = serialized.get(b.u8() as usize % 5).cloned().unwrap_or_else(|| b.chunk().to_vec());
                let flip = b.u8();
                if flip & 1 == 1 && !bytes.is_empty() {
                    let at = b.u16() as usize % bytes.len();
                    bytes[at] ^= 1 << (flip >> 5);
                }
                if flip & 2 == 2 {
                    bytes.truncate(bytes.len().saturating_sub(b.u8() as usize));
                }
                let mut s: FmuState = null_mut();
                let p: *mut FmuState = if flip & 4 == 4 { null_mut() } else { &mut s };
                let data = if bytes.is_empty() && flip & 8 == 8 { null() } else { bytes.as_ptr() as *const Byte };
                if check(fmi2DeSerializeFMUstate(c, data, bytes.len(), p), "fmi2DeSerializeFMUstate") == Status::Ok {
                    assert!(!s.is_null(), "fmi2DeSerializeFMUstate: OK but no state");
                    states.push(s);
                }
            }
            23 => {
                let mut out = [0.0; 4];
                check(fmi2GetDirectionalDerivative(c, vp, n, vp, n, out.as_ptr(), out.as_mut_ptr()), "fmi2GetDirectionalDerivative");
            }
            24 => {
                check(fmi2EnterEventMode(c), "fmi2EnterEventMode");
            }
            25 => {
                let mut e = EventInfo {
                    new_discrete_states_needed: 0,
                    terminate_simulation: 0,
                    nominals_of_continuous_states_changed: 0,
                    values_of_continuous_states_changed: 0,
                    next_event_time_defined: 0,
                    next_event_time: 0.0,
                };
                check(fmi2NewDiscreteStates(c, &mut e), "fmi2NewDiscreteStates");
            }
            26 => {
                check(fmi2EnterContinuousTimeMode(c), "fmi2EnterContinuousTimeMode");
            }
            27 => {
                let (mut x, mut y) = (0, 0);
                check(fmi2CompletedIntegratorStep(c, 1, &mut x, &mut y), "fmi2CompletedIntegratorStep");
            }
            28 => {
                check(fmi2SetTime(c, b.f64()), "fmi2SetTime");
            }
            29 => {
                let mut x = [0.0; 4];
                check(fmi2SetContinuousStates(c, x.as_ptr(), n), "fmi2SetContinuousStates");
                check(fmi2GetDerivatives(c, x.as_mut_ptr(), n), "fmi2GetDerivatives");
                check(fmi2GetEventIndicators(c, x.as_mut_ptr(), n), "fmi2GetEventIndicators");
                check(fmi2GetContinuousStates(c, x.as_mut_ptr(), n), "fmi2GetContinuousStates");
                check(fmi2GetNominalsOfContinuousStates(c, x.as_mut_ptr(), n), "fmi2GetNominalsOfContinuousStates");
            }
            30 => {
                let order = [1i32; 4];
                let mut v = [0.0; 4];
                check(fmi2SetRealInputDerivatives(c, vp, n, order.as_ptr(), v.as_ptr()), "fmi2SetRealInputDerivatives");
                check(fmi2GetRealOutputDerivatives(c, vp, n, order.as_ptr(), v.as_mut_ptr()), "fmi2GetRealOutputDerivatives");
            }
            31..=40 => {
                // fmi2DoStep, the most frequent call: at the FMU's time or a fuzzed one.
                let t = if b.u8() < 224 { time[slot] } else { b.f64() };
                let h = b.f64();
                let s = check(fmi2DoStep(c, t, h, b.u8() as i32 % 2), "fmi2DoStep");
                if s == Status::Ok {
                    time[slot] = t + h;
                } else if s == Status::Discard {
                    // stepFailed: the FMU stopped at its last good sub-step.
                    time[slot] = last_time(c).unwrap_or(time[slot]);
                }
            }
            41 => {
                check(fmi2CancelStep(c), "fmi2CancelStep");
            }
            42 => {
                let kind = StatusKind(b.u8() as i32 % 6 - 1);
                let mut s = Status::Ok;
                let mut r = 0.0;
                let (mut i, mut bo) = (0, 0);
                let mut st: FmiString = null();
                let np = null_arrays;
                check(fmi2GetStatus(c, kind, if np { null_mut() } else { &mut s }), "fmi2GetStatus");
                check(fmi2GetRealStatus(c, kind, if np { null_mut() } else { &mut r }), "fmi2GetRealStatus");
                check(fmi2GetIntegerStatus(c, kind, if np { null_mut() } else { &mut i }), "fmi2GetIntegerStatus");
                check(fmi2GetBooleanStatus(c, kind, if np { null_mut() } else { &mut bo }), "fmi2GetBooleanStatus");
                check(fmi2GetStringStatus(c, kind, if np { null_mut() } else { &mut st }), "fmi2GetStringStatus");
            }
            _ => {}
        }
    }
    let _ = strings;
    for c in inst {
        if !c.is_null() {
            fmi2FreeInstance(c);
        }
    }
}

/// fmi2LastSuccessfulTime where the state allows asking.
unsafe fn last_time(c: Component) -> Option<f64> {
    let mut t = 0.0;
    (fmi2GetRealStatus(c, StatusKind(2), &mut t) == Status::Ok).then_some(t)
}
