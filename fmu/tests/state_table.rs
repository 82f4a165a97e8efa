//! The standard's Co-Simulation state table (tests/fmu/fmi2_cs_states.toml, FMI 2.0.x
//! §4.2.4) in the two states no call sequence of this FMU reaches: stepCanceled (only
//! fmi2CancelStep in stepInProgress leads there, and no step is ever asynchronous) and fatal
//! (a panic). The instance's mode is set directly; every function of the table is then
//! called with valid arguments on a fresh instance. The reachable states are tested through
//! fmpy (tests/fmu/test_state_machine.py).

use std::ffi::{c_char, c_void, CStr, CString};
use std::sync::Mutex;

use maizedem_fmu::fmi2::api::Instance;
use maizedem_fmu::fmi2::spec::{Mode, Model};
use maizedem_fmu::fmi2::types::*;
use maizedem_fmu::*;

static MESSAGES: Mutex<Vec<(i32, String, String)>> = Mutex::new(Vec::new());
static SERIAL: Mutex<()> = Mutex::new(());

unsafe extern "C" fn logger(_env: *mut c_void, name: *const c_char, status: Status, _cat: *const c_char, msg: *const c_char) {
    let name = CStr::from_ptr(name).to_string_lossy().into_owned();
    let msg = CStr::from_ptr(msg).to_string_lossy().into_owned();
    MESSAGES.lock().unwrap().push((status as i32, name, msg));
}

fn callbacks() -> CallbackFunctions {
    CallbackFunctions::with_logger(logger)
}

/// (function, row) of the [functions] table.
fn table() -> (Vec<String>, Vec<(String, String)>) {
    let text = include_str!("../../tests/fmu/fmi2_cs_states.toml");
    let states_src = text.split("states = [").nth(1).unwrap().split(']').next().unwrap();
    let states: Vec<String> = states_src.split(',').map(|s| s.trim().trim_matches('"').to_string()).filter(|s| !s.is_empty()).collect();
    let functions = text.split("[functions]").nth(1).unwrap().split("\n[").next().unwrap();
    let rows = functions
        .lines()
        .filter(|l| l.starts_with("fmi2"))
        .map(|l| {
            let (f, r) = l.split_once('=').unwrap();
            (f.trim().to_string(), r.trim().trim_matches('"').to_string())
        })
        .collect();
    (states, rows)
}

/// A fresh instance stepped once (axial_bar), then put into `mode`.
unsafe fn instance_in(cb: &CallbackFunctions, name: &str, mode: Mode) -> Component {
    let n = CString::new(name).unwrap();
    let g = CString::new(MaizeLab::guid()).unwrap();
    let c = fmi2Instantiate(n.as_ptr(), CO_SIMULATION, g.as_ptr(), std::ptr::null(), cb, FALSE, FALSE);
    assert!(!c.is_null());
    let s = CString::new("axial_bar").unwrap();
    assert_eq!(fmi2SetString(c, [0u32].as_ptr(), 1, [s.as_ptr()].as_ptr()), Status::Ok);
    assert_eq!(fmi2SetupExperiment(c, FALSE, 0.0, 0.0, FALSE, 0.0), Status::Ok);
    assert_eq!(fmi2EnterInitializationMode(c), Status::Ok);
    assert_eq!(fmi2ExitInitializationMode(c), Status::Ok);
    assert_eq!(fmi2DoStep(c, 0.0, 1e-5, TRUE), Status::Ok);
    (*(c as *mut Instance<MaizeLab>)).mode = mode;
    c
}

/// The call of `f` with valid arguments (`st`: a state object of the instance).
unsafe fn call(f: &str, c: Component, st: FmuState, blob: &[u8]) -> Status {
    let vr = [400u32]; // probe_1
    let mut r = [0.0f64];
    let mut i = [0i32];
    let mut b = [0i32];
    let mut s: [FmiString; 1] = [std::ptr::null()];
    let none = std::ptr::null::<u32>();
    let mut out_st = Status::Ok;
    let mut size = 0usize;
    let mut st2: FmuState = std::ptr::null_mut();
    let mut own = st;
    let mut buf = vec![0 as Byte; blob.len()];
    match f {
        "fmi2SetDebugLogging" => fmi2SetDebugLogging(c, FALSE, 0, std::ptr::null()),
        "fmi2SetupExperiment" => fmi2SetupExperiment(c, FALSE, 0.0, 0.0, FALSE, 0.0),
        "fmi2EnterInitializationMode" => fmi2EnterInitializationMode(c),
        "fmi2ExitInitializationMode" => fmi2ExitInitializationMode(c),
        "fmi2Terminate" => fmi2Terminate(c),
        "fmi2Reset" => fmi2Reset(c),
        "fmi2GetReal" => fmi2GetReal(c, vr.as_ptr(), 1, r.as_mut_ptr()),
        "fmi2GetInteger" => fmi2GetInteger(c, [301u32].as_ptr(), 1, i.as_mut_ptr()),
        "fmi2GetBoolean" => fmi2GetBoolean(c, none, 0, b.as_mut_ptr()),
        "fmi2GetString" => fmi2GetString(c, [526u32].as_ptr(), 1, s.as_mut_ptr()),
        "fmi2SetReal" => fmi2SetReal(c, [100u32].as_ptr(), 1, [0.0].as_ptr()),
        "fmi2SetInteger" => fmi2SetInteger(c, none, 0, i.as_ptr()),
        "fmi2SetBoolean" => fmi2SetBoolean(c, none, 0, b.as_ptr()),
        "fmi2SetString" => fmi2SetString(c, none, 0, s.as_ptr()),
        "fmi2GetFMUstate" => fmi2GetFMUstate(c, &mut st2),
        "fmi2SetFMUstate" => fmi2SetFMUstate(c, st),
        "fmi2FreeFMUstate" => fmi2FreeFMUstate(c, &mut own),
        "fmi2SerializedFMUstateSize" => fmi2SerializedFMUstateSize(c, st, &mut size),
        "fmi2SerializeFMUstate" => fmi2SerializeFMUstate(c, st, buf.as_mut_ptr(), buf.len()),
        "fmi2DeSerializeFMUstate" => fmi2DeSerializeFMUstate(c, blob.as_ptr() as *const Byte, blob.len(), &mut st2),
        "fmi2GetDirectionalDerivative" => fmi2GetDirectionalDerivative(c, vr.as_ptr(), 1, [100u32].as_ptr(), 1, [1.0].as_ptr(), r.as_mut_ptr()),
        "fmi2SetRealInputDerivatives" => fmi2SetRealInputDerivatives(c, [100u32].as_ptr(), 1, [1].as_ptr(), [0.0].as_ptr()),
        "fmi2GetRealOutputDerivatives" => fmi2GetRealOutputDerivatives(c, vr.as_ptr(), 1, [1].as_ptr(), r.as_mut_ptr()),
        "fmi2DoStep" => fmi2DoStep(c, 1e-5, 1e-5, TRUE),
        "fmi2CancelStep" => fmi2CancelStep(c),
        "fmi2GetStatus" => fmi2GetStatus(c, StatusKind(status_kind::DO_STEP_STATUS), &mut out_st),
        "fmi2GetRealStatus" => fmi2GetRealStatus(c, StatusKind(status_kind::LAST_SUCCESSFUL_TIME), r.as_mut_ptr()),
        "fmi2GetIntegerStatus" => fmi2GetIntegerStatus(c, StatusKind(status_kind::DO_STEP_STATUS), i.as_mut_ptr()),
        "fmi2GetBooleanStatus" => fmi2GetBooleanStatus(c, StatusKind(status_kind::TERMINATED), b.as_mut_ptr()),
        "fmi2GetStringStatus" => fmi2GetStringStatus(c, StatusKind(status_kind::PENDING_STATUS), s.as_mut_ptr()),
        other => panic!("no call for {other}"),
    }
}

const UNSUPPORTED: &[&str] = &["fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives"];
const NOTHING_TO_REPORT: &[&str] = &["fmi2GetIntegerStatus", "fmi2GetStringStatus"];
const NO_STATUS: &[&str] = &["fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2Instantiate", "fmi2FreeInstance"];

fn check_state(state: &str, mode: Mode) {
    let _one = SERIAL.lock().unwrap();
    let (states, rows) = table();
    let col = states.iter().position(|s| s == state).unwrap();
    assert_eq!(rows.len(), 34);
    let cb = callbacks();
    let mut checked = 0;
    for (f, row) in &rows {
        if NO_STATUS.contains(&f.as_str()) {
            continue;
        }
        let allowed = row.as_bytes()[col] != b'.';
        let name = format!("{f}-{state}");
        unsafe {
            let c = instance_in(&cb, &name, Mode::StepComplete);
            let mut st: FmuState = std::ptr::null_mut();
            assert_eq!(fmi2GetFMUstate(c, &mut st), Status::Ok);
            let mut size = 0;
            assert_eq!(fmi2SerializedFMUstateSize(c, st, &mut size), Status::Ok);
            let mut blob = vec![0u8; size];
            assert_eq!(fmi2SerializeFMUstate(c, st, blob.as_mut_ptr() as *mut Byte, size), Status::Ok);
            (*(c as *mut Instance<MaizeLab>)).mode = mode;
            MESSAGES.lock().unwrap().clear();
            let got = call(f, c, st, &blob);
            let msgs: Vec<(i32, String, String)> = MESSAGES.lock().unwrap().iter().filter(|m| m.1 == name).cloned().collect();
            let logged = |words: &[&str]| msgs.iter().any(|(_, _, m)| words.iter().all(|w| m.contains(w)));
            if mode == Mode::Fatal {
                // nothing is allowed in fatal: fmi2Fatal again (the instance is beyond repair)
                assert_eq!(got, Status::Fatal, "{name}");
                assert!(logged(&[f, "state fatal"]), "{name}: {msgs:?}");
            } else if !allowed {
                assert_eq!(got, Status::Error, "{name}: not allowed by the table");
                assert!(logged(&[f, "illegal call sequence", &format!("not allowed in state {state}")]), "{name}: {msgs:?}");
            } else if UNSUPPORTED.contains(&f.as_str()) {
                assert_eq!(got, Status::Error, "{name}: unsupported");
                assert!(logged(&[f, "not supported"]) && !logged(&["illegal call sequence"]), "{name}: {msgs:?}");
            } else {
                let ok = if NOTHING_TO_REPORT.contains(&f.as_str()) { [Status::Ok, Status::Discard] } else { [Status::Ok, Status::Warning] };
                assert!(ok.contains(&got), "{name}: allowed by the table, got {got:?}: {msgs:?}");
                assert!(!logged(&["illegal call sequence"]), "{name}: {msgs:?}");
            }
            checked += 1;
            fmi2FreeInstance(c);
        }
    }
    assert_eq!(checked, 30);
}

#[test]
fn step_canceled_column() {
    check_state("stepCanceled", Mode::StepCanceled);
}

#[test]
fn fatal_column() {
    check_state("fatal", Mode::Fatal);
    // fmi2FreeInstance is not allowed in fatal either; it returns nothing, so it logs the
    // breach (and frees the instance all the same)
    let _one = SERIAL.lock().unwrap();
    let cb = callbacks();
    unsafe {
        let c = instance_in(&cb, "free-fatal", Mode::Fatal);
        MESSAGES.lock().unwrap().clear();
        fmi2FreeInstance(c);
    }
    assert!(MESSAGES.lock().unwrap().iter().any(|(s, _, m)| *s == Status::Error as i32 && m.contains("fmi2FreeInstance") && m.contains("not allowed in state fatal")));
}
