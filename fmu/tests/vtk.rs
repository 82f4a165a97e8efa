//! VTK output of the FMU (`vtk_path`, `vtk_every`), in process: frame numbering, the parent
//! directory is created, the headers agree with `particle_count` / `bond_count`, the last
//! frame's tip agrees with the tip-deflection probe, the settings travel with the FMU state,
//! and every failure (bad vtk_every, unwritable path at initialisation or during a step) is an
//! fmi2Error with a message naming the path, never a panic.

use std::ffi::{c_char, c_void, CStr, CString};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use maizedem_fmu::fmi2::spec::Model;
use maizedem_fmu::fmi2::types::{CallbackFunctions, Component, Status, CO_SIMULATION, FALSE, TRUE};
use maizedem_fmu::*;

static MESSAGES: Mutex<Vec<(i32, String)>> = Mutex::new(Vec::new());

unsafe extern "C" fn logger(_env: *mut c_void, _name: *const c_char, status: Status, _cat: *const c_char, msg: *const c_char) {
    let msg = CStr::from_ptr(msg).to_string_lossy().into_owned();
    MESSAGES.lock().unwrap().push((status as i32, msg));
}

fn callbacks() -> CallbackFunctions {
    CallbackFunctions::with_logger(logger)
}

fn logged(status: Status, words: &[&str]) -> bool {
    MESSAGES.lock().unwrap().iter().any(|(s, m)| *s == status as i32 && words.iter().all(|w| m.contains(w)))
}

fn vr(name: &str) -> u32 {
    MaizeLab::variables().iter().find(|v| v.name == name).unwrap_or_else(|| panic!("no variable {name}")).vr
}

/// A fresh, empty directory for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("maizelab-vtk-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let _ = std::fs::remove_file(&d);
    d
}

unsafe fn instance(cb: &CallbackFunctions, name: &str) -> Component {
    let n = CString::new(name).unwrap();
    let g = CString::new(MaizeLab::guid()).unwrap();
    let c = fmi2Instantiate(n.as_ptr(), CO_SIMULATION, g.as_ptr(), std::ptr::null(), cb, FALSE, FALSE);
    assert!(!c.is_null());
    c
}

unsafe fn set_str(c: Component, name: &str, value: &str) -> Status {
    let v = CString::new(value).unwrap();
    fmi2SetString(c, [vr(name)].as_ptr(), 1, [v.as_ptr()].as_ptr())
}

unsafe fn get_str(c: Component, name: &str) -> String {
    let mut p: *const c_char = std::ptr::null();
    assert_eq!(fmi2GetString(c, [vr(name)].as_ptr(), 1, &mut p), Status::Ok);
    CStr::from_ptr(p).to_str().unwrap().to_string()
}

unsafe fn get_int(c: Component, name: &str) -> i32 {
    let mut x = [0i32];
    assert_eq!(fmi2GetInteger(c, [vr(name)].as_ptr(), 1, x.as_mut_ptr()), Status::Ok);
    x[0]
}

unsafe fn get_real(c: Component, name: &str) -> f64 {
    let mut x = [0.0];
    assert_eq!(fmi2GetReal(c, [vr(name)].as_ptr(), 1, x.as_mut_ptr()), Status::Ok);
    x[0]
}

/// POINTS count, LINES count (bonds file) and the point coordinates of a VTK file.
fn read_vtk(path: &Path) -> (String, usize, Option<usize>, Vec<[f64; 3]>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let lines: Vec<&str> = text.lines().collect();
    let title = lines[1].to_string();
    let at = lines.iter().position(|l| l.starts_with("POINTS ")).unwrap();
    let n: usize = lines[at].split_whitespace().nth(1).unwrap().parse().unwrap();
    let points = lines[at + 1..at + 1 + n]
        .iter()
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    let bonds = lines.iter().find(|l| l.starts_with("LINES ")).map(|l| l.split_whitespace().nth(1).unwrap().parse().unwrap());
    (title, n, bonds, points)
}

#[test]
fn frames_are_numbered_counted_and_match_the_probe() {
    let cb = callbacks();
    let dir = scratch("frames");
    let stem = dir.join("nested").join("sc"); // two missing directory levels
    let stem_s = stem.to_str().unwrap();
    let frame = |k: u64, what: &str| PathBuf::from(format!("{stem_s}_{k}_{what}.vtk"));
    unsafe {
        let c = instance(&cb, "vtk-frames");
        assert_eq!(set_str(c, "scenario", "cantilever"), Status::Ok);
        assert_eq!(set_str(c, "vtk_path", stem_s), Status::Ok);
        assert_eq!(fmi2SetInteger(c, [vr("vtk_every")].as_ptr(), 1, [3].as_ptr()), Status::Ok);
        assert_eq!(fmi2SetupExperiment(c, FALSE, 0.0, 0.0, FALSE, 0.0), Status::Ok);
        assert_eq!(fmi2EnterInitializationMode(c), Status::Ok);
        assert_eq!(get_str(c, "vtk_path"), stem_s);
        assert_eq!(get_int(c, "vtk_every"), 3);
        assert!(!frame(0, "particles").exists(), "frame 0 is written at the end of initialisation mode");
        assert_eq!(fmi2ExitInitializationMode(c), Status::Ok);
        assert!(frame(0, "particles").is_file() && frame(0, "bonds").is_file());
        let particles = get_int(c, "particle_count") as usize;
        let bonds = get_int(c, "bond_count") as usize;
        assert_eq!((particles, bonds), (11, 10));
        let (_, n0, _, p0) = read_vtk(&frame(0, "particles"));
        assert_eq!(n0, particles);
        let duration = get_real(c, "duration");
        let steps = 12;
        let h = duration / steps as f64;
        let mut t = 0.0;
        for k in 0..steps {
            let next = (k + 1) as f64 * h;
            assert_eq!(fmi2DoStep(c, t, next - t, TRUE), Status::Ok);
            t = next;
            // frame j appears after step 3j, not before
            let j = (k + 1) as u64 / 3;
            assert!(frame(j, "particles").is_file(), "frame {j} after step {}", k + 1);
            assert!(!frame(j + 1, "particles").exists(), "frame {} too early", j + 1);
        }
        for k in 0..=4 {
            let (_, n, _, _) = read_vtk(&frame(k, "particles"));
            assert_eq!(n, particles);
            let (_, n, lines, _) = read_vtk(&frame(k, "bonds"));
            assert_eq!((n, lines), (particles, Some(bonds)));
        }
        // last frame = the state at t = duration: its tip moved by exactly the probe
        let (title, _, _, p4) = read_vtk(&frame(4, "particles"));
        let t_file: f64 = title.rsplit("t=").next().unwrap().parse().unwrap();
        assert!((t_file - duration).abs() <= 1e-9 * duration, "{title}");
        let tip = particles - 1;
        let d: f64 = (0..3).map(|i| (p4[tip][i] - p0[tip][i]).powi(2)).sum::<f64>().sqrt();
        let probe = get_real(c, "probe_1");
        assert!(probe > 1e-6, "the tip must have moved: {probe}");
        assert!((d - probe).abs() <= 1e-9 * probe, "VTK tip displacement {d} vs probe_1 {probe}");
        assert_eq!(p4[0], p0[0], "the clamped root does not move");
        fmi2FreeInstance(c);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn vtk_every_below_one_is_refused_at_set_time() {
    let cb = callbacks();
    unsafe {
        let c = instance(&cb, "vtk-every");
        for bad in [0, -3] {
            assert_eq!(fmi2SetInteger(c, [vr("vtk_every")].as_ptr(), 1, [bad].as_ptr()), Status::Error);
            assert!(logged(Status::Error, &["fmi2SetInteger", &format!("vtk_every = {bad} rejected"), ">= 1"]));
            assert_eq!(fmi2Reset(c), Status::Ok);
        }
        assert_eq!(fmi2SetupExperiment(c, FALSE, 0.0, 0.0, FALSE, 0.0), Status::Ok);
        assert_eq!(fmi2EnterInitializationMode(c), Status::Ok);
        assert_eq!((get_str(c, "vtk_path"), get_int(c, "vtk_every")), (String::new(), 1), "the defaults");
        fmi2FreeInstance(c);
    }
}

#[test]
fn unwritable_path_at_initialisation_is_an_error_naming_the_path() {
    let cb = callbacks();
    let blocker = scratch("blocker-init");
    std::fs::write(&blocker, b"a file, not a directory").unwrap();
    let stem = blocker.join("sub").join("sc");
    let stem_s = stem.to_str().unwrap();
    unsafe {
        let c = instance(&cb, "vtk-bad-init");
        assert_eq!(set_str(c, "vtk_path", stem_s), Status::Ok);
        assert_eq!(fmi2SetupExperiment(c, FALSE, 0.0, 0.0, FALSE, 0.0), Status::Ok);
        assert_eq!(fmi2EnterInitializationMode(c), Status::Ok);
        assert_eq!(fmi2ExitInitializationMode(c), Status::Error);
        assert!(logged(Status::Error, &["fmi2ExitInitializationMode", stem_s, "cannot create the directory"]));
        // state error: no stepping; a reset instance runs without VTK
        assert_eq!(fmi2DoStep(c, 0.0, 1e-3, TRUE), Status::Error);
        assert_eq!(fmi2Reset(c), Status::Ok);
        assert_eq!(fmi2SetupExperiment(c, FALSE, 0.0, 0.0, FALSE, 0.0), Status::Ok);
        assert_eq!(fmi2EnterInitializationMode(c), Status::Ok);
        assert_eq!(fmi2ExitInitializationMode(c), Status::Ok);
        assert_eq!(fmi2DoStep(c, 0.0, 1e-3, TRUE), Status::Ok);
        fmi2FreeInstance(c);
    }
    let _ = std::fs::remove_file(&blocker);
}

#[test]
fn unwritable_path_during_a_step_is_an_error_not_a_panic_and_rolls_back() {
    let cb = callbacks();
    let dir = scratch("during");
    let stem = dir.join("sc");
    let stem_s = stem.to_str().unwrap();
    unsafe {
        let c = instance(&cb, "vtk-bad-step");
        assert_eq!(set_str(c, "vtk_path", stem_s), Status::Ok);
        assert_eq!(fmi2SetupExperiment(c, FALSE, 0.0, 0.0, FALSE, 0.0), Status::Ok);
        assert_eq!(fmi2EnterInitializationMode(c), Status::Ok);
        assert_eq!(fmi2ExitInitializationMode(c), Status::Ok);
        assert_eq!(fmi2DoStep(c, 0.0, 1e-3, TRUE), Status::Ok);
        let mut good = std::ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut good), Status::Ok);
        // the output directory turns into a file
        std::fs::remove_dir_all(&dir).unwrap();
        std::fs::write(&dir, b"in the way").unwrap();
        assert_eq!(fmi2DoStep(c, 1e-3, 1e-3, TRUE), Status::Error);
        assert!(logged(Status::Error, &["fmi2DoStep", stem_s, "VTK frame 2", "roll back"]));
        assert_eq!(fmi2DoStep(c, 1e-3, 1e-3, TRUE), Status::Error); // state error
        // roll back, make the directory writable again: the same frame is written
        std::fs::remove_file(&dir).unwrap();
        assert_eq!(fmi2SetFMUstate(c, good), Status::Ok);
        assert_eq!(get_str(c, "vtk_path"), stem_s);
        assert_eq!(fmi2DoStep(c, 1e-3, 1e-3, TRUE), Status::Ok);
        assert!(PathBuf::from(format!("{stem_s}_2_particles.vtk")).is_file());
        assert!(!PathBuf::from(format!("{stem_s}_3_particles.vtk")).exists());
        assert_eq!(fmi2FreeFMUstate(c, &mut good), Status::Ok);
        fmi2FreeInstance(c);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn vtk_settings_and_frame_counter_travel_with_the_serialized_state() {
    let cb = callbacks();
    let dir = scratch("state");
    let stem = dir.join("sc");
    let stem_s = stem.to_str().unwrap();
    unsafe {
        let a = instance(&cb, "vtk-state-a");
        assert_eq!(set_str(a, "vtk_path", stem_s), Status::Ok);
        assert_eq!(fmi2SetInteger(a, [vr("vtk_every")].as_ptr(), 1, [2].as_ptr()), Status::Ok);
        assert_eq!(fmi2SetupExperiment(a, FALSE, 0.0, 0.0, FALSE, 0.0), Status::Ok);
        assert_eq!(fmi2EnterInitializationMode(a), Status::Ok);
        assert_eq!(fmi2ExitInitializationMode(a), Status::Ok);
        assert_eq!(fmi2DoStep(a, 0.0, 1e-3, TRUE), Status::Ok); // step 1: no frame
        let mut s = std::ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(a, &mut s), Status::Ok);
        let mut size = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize(a, s, &mut size), Status::Ok);
        let mut buf = vec![0 as c_char; size];
        assert_eq!(fmi2SerializeFMUstate(a, s, buf.as_mut_ptr(), size), Status::Ok);
        assert_eq!(fmi2FreeFMUstate(a, &mut s), Status::Ok);
        fmi2FreeInstance(a);
        assert!(!PathBuf::from(format!("{stem_s}_1_particles.vtk")).exists());

        let b = instance(&cb, "vtk-state-b");
        let mut d = std::ptr::null_mut();
        assert_eq!(fmi2DeSerializeFMUstate(b, buf.as_ptr(), size, &mut d), Status::Ok);
        assert_eq!(fmi2SetFMUstate(b, d), Status::Ok);
        assert_eq!(get_str(b, "vtk_path"), stem_s);
        assert_eq!(get_int(b, "vtk_every"), 2);
        assert_eq!(fmi2DoStep(b, 1e-3, 1e-3, TRUE), Status::Ok); // step 2: frame 1
        assert!(PathBuf::from(format!("{stem_s}_1_particles.vtk")).is_file());
        assert_eq!(fmi2FreeFMUstate(b, &mut d), Status::Ok);
        fmi2FreeInstance(b);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
