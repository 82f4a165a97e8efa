//! In-process tests of the shared fmi2 layer and the MaizeLab table: the variable table and
//! GUID, modelDescription.xml, NULL-pointer handling (which importers in Python cannot
//! easily provoke), FMU-state object reuse, logging of messages with '%'.

use std::ffi::{c_char, c_void, CStr, CString};
use std::sync::Mutex;

use maizedem_fmu::fmi2::spec::Model;
use maizedem_fmu::fmi2::types::{CallbackFunctions, Component, FmuState, FmuType, Status, StatusKind, CO_SIMULATION, FALSE, TRUE};
use maizedem_fmu::fmi2::xml;
use maizedem_fmu::*;

static MESSAGES: Mutex<Vec<(i32, String, String)>> = Mutex::new(Vec::new());

unsafe extern "C" fn logger(_env: *mut c_void, _name: *const c_char, status: Status, cat: *const c_char, msg: *const c_char) {
    let cat = CStr::from_ptr(cat).to_string_lossy().into_owned();
    let msg = CStr::from_ptr(msg).to_string_lossy().into_owned();
    MESSAGES.lock().unwrap().push((status as i32, cat, msg));
}

fn callbacks() -> CallbackFunctions {
    CallbackFunctions::with_logger(logger)
}

fn logged(words: &[&str]) -> bool {
    MESSAGES.lock().unwrap().iter().any(|(_, _, m)| words.iter().all(|w| m.contains(w)))
}

unsafe fn instance(cb: &CallbackFunctions, name: &str) -> Component {
    let n = CString::new(name).unwrap();
    let g = CString::new(MaizeLab::guid()).unwrap();
    let c = fmi2Instantiate(n.as_ptr(), CO_SIMULATION, g.as_ptr(), std::ptr::null(), cb, FALSE, TRUE);
    assert!(!c.is_null());
    c
}

unsafe fn initialised(cb: &CallbackFunctions, name: &str) -> Component {
    let c = instance(cb, name);
    assert_eq!(fmi2SetupExperiment(c, FALSE, 0.0, 0.0, FALSE, 0.0), Status::Ok);
    assert_eq!(fmi2EnterInitializationMode(c), Status::Ok);
    assert_eq!(fmi2ExitInitializationMode(c), Status::Ok);
    c
}

#[test]
fn variable_table_is_consistent_and_guid_is_stable() {
    xml::check_table::<MaizeLab>().unwrap();
    let g = MaizeLab::guid();
    assert_eq!(g, xml::compute_guid::<MaizeLab>());
    assert_eq!(g.len(), 38);
    assert!(g.starts_with('{') && g.ends_with('}'));
    let md = xml::model_description::<MaizeLab>();
    assert!(md.contains(&format!("guid=\"{g}\"")));
    for v in MaizeLab::variables() {
        assert!(md.contains(&format!("name=\"{}\" valueReference=\"{}\"", v.name, v.vr)), "{}", v.name);
    }
    for flag in [
        "canHandleVariableCommunicationStepSize=\"true\"",
        "canGetAndSetFMUstate=\"true\"",
        "canSerializeFMUstate=\"true\"",
        "canNotUseMemoryManagementFunctions=\"true\"",
        "modelIdentifier=\"MaizeLab\"",
        "fmiVersion=\"2.0\"",
        "<Unit name=\"N\"><BaseUnit kg=\"1\" m=\"1\" s=\"-2\"/></Unit>",
        "<Category name=\"logStatusError\"",
    ] {
        assert!(md.contains(flag), "{flag}");
    }
    assert!(!md.contains("<ModelExchange"));
}

#[test]
fn types_platform_and_version() {
    unsafe {
        assert_eq!(CStr::from_ptr(fmi2GetTypesPlatform()).to_str().unwrap(), "default");
        assert_eq!(CStr::from_ptr(fmi2GetVersion()).to_str().unwrap(), "2.0");
    }
}

#[test]
fn instantiate_refuses_null_arguments_and_wrong_type() {
    let cb = callbacks();
    let n = CString::new("x").unwrap();
    let g = CString::new(MaizeLab::guid()).unwrap();
    unsafe {
        assert!(fmi2Instantiate(n.as_ptr(), CO_SIMULATION, g.as_ptr(), std::ptr::null(), std::ptr::null(), FALSE, FALSE).is_null());
        let no_logger = CallbackFunctions { logger: None, ..cb };
        assert!(fmi2Instantiate(n.as_ptr(), CO_SIMULATION, g.as_ptr(), std::ptr::null(), &no_logger, FALSE, FALSE).is_null());
        assert!(fmi2Instantiate(std::ptr::null(), CO_SIMULATION, g.as_ptr(), std::ptr::null(), &cb, FALSE, FALSE).is_null());
        assert!(logged(&["instanceName is NULL"]));
        assert!(fmi2Instantiate(n.as_ptr(), CO_SIMULATION, std::ptr::null(), std::ptr::null(), &cb, FALSE, FALSE).is_null());
        assert!(logged(&["fmuGUID is NULL"]));
        assert!(fmi2Instantiate(n.as_ptr(), FmuType(0), g.as_ptr(), std::ptr::null(), &cb, FALSE, FALSE).is_null());
        assert!(logged(&["fmi2ModelExchange", "Co-Simulation"]));
        assert!(fmi2Instantiate(n.as_ptr(), FmuType(7), g.as_ptr(), std::ptr::null(), &cb, FALSE, FALSE).is_null());
        assert!(logged(&["fmuType = 7", "not a valid fmi2Type"]));
    }
}

#[test]
fn null_pointers_are_errors_not_crashes() {
    let cb = callbacks();
    unsafe {
        // NULL component: fmi2Error, nothing to log through
        assert_eq!(fmi2DoStep(std::ptr::null_mut(), 0.0, 1e-3, TRUE), Status::Error);
        assert_eq!(fmi2GetReal(std::ptr::null_mut(), std::ptr::null(), 0, std::ptr::null_mut()), Status::Error);
        fmi2FreeInstance(std::ptr::null_mut());
        let c = initialised(&cb, "nulls");
        assert_eq!(fmi2GetReal(c, std::ptr::null(), 2, [0.0; 2].as_mut_ptr()), Status::Error);
        assert!(logged(&["fmi2GetReal", "vr is NULL", "nvr = 2"]));
        assert_eq!(fmi2Reset(c), Status::Ok);
        assert_eq!(fmi2SetString(c, [0u32].as_ptr(), 1, [std::ptr::null::<c_char>()].as_ptr()), Status::Error);
        assert!(logged(&["scenario", "the string is NULL"]));
        assert_eq!(fmi2Reset(c), Status::Ok);
        assert_eq!(fmi2GetFMUstate(c, std::ptr::null_mut()), Status::Error);
        assert!(logged(&["FMUstate is NULL"]));
        assert_eq!(fmi2Reset(c), Status::Ok);
        assert_eq!(fmi2SetFMUstate(c, std::ptr::null_mut()), Status::Error);
        assert_eq!(fmi2Reset(c), Status::Ok);
        let mut none: FmuState = std::ptr::null_mut();
        assert_eq!(fmi2FreeFMUstate(c, &mut none), Status::Ok);
        assert_eq!(fmi2GetRealStatus(c, StatusKind(2), std::ptr::null_mut()), Status::Error);
        // zero-length arrays with NULL pointers are fine
        assert_eq!(fmi2Reset(c), Status::Ok);
        assert_eq!(fmi2SetReal(c, std::ptr::null(), 0, std::ptr::null()), Status::Ok);
        fmi2FreeInstance(c);
    }
}

#[test]
fn fmu_state_object_is_reused_and_freed_to_null() {
    let cb = callbacks();
    unsafe {
        let c = initialised(&cb, "reuse");
        let mut s: FmuState = std::ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut s), Status::Ok);
        let first = s;
        assert_eq!(fmi2DoStep(c, 0.0, 1e-3, TRUE), Status::Ok);
        assert_eq!(fmi2GetFMUstate(c, &mut s), Status::Ok);
        assert_eq!(s, first, "the state object in *FMUstate is overwritten");
        let mut size = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(c, s, &mut size), Status::Ok);
        let mut buf = vec![0 as c_char; size];
        assert_eq!(fmi2SerializeFMUstate(c, s, buf.as_mut_ptr(), size - 1), Status::Error);
        assert!(logged(&["too small"]));
        assert_eq!(fmi2SetFMUstate(c, s), Status::Ok); // out of state error again
        assert_eq!(fmi2SerializeFMUstate(c, s, buf.as_mut_ptr(), size), Status::Ok);
        let mut d: FmuState = std::ptr::null_mut();
        assert_eq!(fmi2DeSerializeFMUstate(c, buf.as_ptr(), size, &mut d), Status::Ok);
        assert_eq!(fmi2SetFMUstate(c, d), Status::Ok);
        let mut t = 0.0;
        assert_eq!(fmi2GetRealStatus(c, StatusKind(2), &mut t), Status::Ok);
        assert_eq!(t, 1e-3);
        assert_eq!(fmi2FreeFMUstate(c, &mut s), Status::Ok);
        assert!(s.is_null());
        assert_eq!(fmi2FreeFMUstate(c, &mut d), Status::Ok);
        assert_eq!(fmi2FreeFMUstate(c, &mut d), Status::Ok); // NULL again: no-op
        fmi2Terminate(c);
        fmi2FreeInstance(c);
    }
}

#[test]
fn a_state_is_its_instances_own_and_a_freed_one_is_refused() {
    let cb = callbacks();
    unsafe {
        let a = initialised(&cb, "owner");
        let b = initialised(&cb, "other");
        let mut s: FmuState = std::ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(a, &mut s), Status::Ok);
        // another instance's state: refused by every function that takes one, never read
        assert_eq!(fmi2SetFMUstate(b, s), Status::Error);
        assert!(logged(&["fmi2SetFMUstate", "not a state of this instance", "fmi2DeSerializeFMUstate"]));
        assert_eq!(fmi2Reset(b), Status::Ok);
        let mut size = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(b, s, &mut size), Status::Error);
        assert_eq!(fmi2Reset(b), Status::Ok);
        let mut other_s = s;
        assert_eq!(fmi2FreeFMUstate(b, &mut other_s), Status::Error);
        assert_eq!(other_s, s, "a refused free leaves *FMUstate alone");
        assert_eq!(fmi2Reset(b), Status::Ok);
        assert_eq!(fmi2GetFMUstate(b, &mut other_s), Status::Error);
        // the owner still has it
        assert_eq!(fmi2SerializedFMUstateSize(a, s, &mut size), Status::Ok);
        assert!(size > 0);
        assert_eq!(fmi2SetFMUstate(a, s), Status::Ok);
        let freed = s;
        assert_eq!(fmi2FreeFMUstate(a, &mut s), Status::Ok);
        // a freed state is no longer one (its memory is not read)
        assert_eq!(fmi2SetFMUstate(a, freed), Status::Error);
        fmi2FreeInstance(a);
        fmi2FreeInstance(b);
    }
}

#[test]
fn percent_signs_in_messages_are_escaped_for_printf_loggers() {
    let cb = callbacks();
    unsafe {
        let c = instance(&cb, "pct");
        let v = CString::new("bond%s%n=1").unwrap();
        assert_eq!(fmi2SetString(c, [1u32].as_ptr(), 1, [v.as_ptr()].as_ptr()), Status::Ok);
        assert_eq!(fmi2SetupExperiment(c, FALSE, 0.0, 0.0, FALSE, 0.0), Status::Ok);
        assert_eq!(fmi2EnterInitializationMode(c), Status::Error);
        assert!(logged(&["bond%%s%%n"]), "a printf-formatting importer must see no live % directive");
        fmi2FreeInstance(c);
    }
}

#[test]
fn status_functions() {
    let cb = callbacks();
    unsafe {
        let c = initialised(&cb, "status");
        assert_eq!(fmi2DoStep(c, 0.0, 1e-3, TRUE), Status::Ok);
        let mut st = Status::Error;
        assert_eq!(fmi2GetStatus(c, StatusKind(0), &mut st), Status::Ok);
        assert_eq!(st, Status::Ok);
        let mut b = TRUE;
        assert_eq!(fmi2GetBooleanStatus(c, StatusKind(3), &mut b), Status::Ok);
        assert_eq!(b, FALSE);
        let mut i = 0;
        assert_eq!(fmi2GetIntegerStatus(c, StatusKind(0), &mut i), Status::Discard);
        let mut s: *const c_char = std::ptr::null();
        assert_eq!(fmi2GetStringStatus(c, StatusKind(1), &mut s), Status::Discard);
        assert_eq!(fmi2GetStatus(c, StatusKind(1), &mut st), Status::Discard);
        // Discard does not change the state: stepping goes on
        assert_eq!(fmi2DoStep(c, 1e-3, 1e-3, TRUE), Status::Ok);
        fmi2FreeInstance(c);
    }
}
