//! MaizeHeaderRow in-process through the shared layer's generic api (`stalk=rigid`, the cheap
//! variant): the table covers every RowUnit output and its starts are the thesis's speeds, the
//! outputs are the RowUnit's own after the same steps, the settled plant is a state a new
//! instance continues from bit-identically, bad inputs are refused with the reason.

use std::ffi::{c_char, c_void, CStr, CString};
use std::sync::Mutex;

use maizedem_fmi2::api;
use maizedem_fmi2::spec::Model;
use maizedem_fmi2::types::{CallbackFunctions, Component, Status, CO_SIMULATION, FALSE, TRUE};
use maizedem_fmu_header_row::model::{self, INPUTS, INT_OUTPUTS, REAL_OUTPUTS};
use maizedem_fmu_header_row::MaizeHeaderRow as M;
use maizedem_lab::experiment::ru::driver::{self, RowUnit};
use maizedem_lab::experiment::ru::{rpm, Speeds};

static LOG: Mutex<Vec<String>> = Mutex::new(Vec::new());

unsafe extern "C" fn logger(_env: *mut c_void, _name: *const c_char, _status: Status, _cat: *const c_char, msg: *const c_char) {
    LOG.lock().unwrap().push(CStr::from_ptr(msg).to_string_lossy().into_owned());
}

fn callbacks() -> CallbackFunctions {
    CallbackFunctions::with_logger(logger)
}

fn logged(words: &[&str]) -> bool {
    LOG.lock().unwrap().iter().any(|m| words.iter().all(|w| m.contains(w)))
}

fn vr(name: &str) -> u32 {
    model::VARIABLES.iter().find(|v| v.name == name).unwrap_or_else(|| panic!("no variable {name}")).vr
}

struct Inst {
    c: Component,
    _cb: Box<CallbackFunctions>,
}

impl Inst {
    fn new() -> Inst {
        let cb = Box::new(callbacks());
        let name = CString::new("row").unwrap();
        let guid = CString::new(M::guid()).unwrap();
        let c = unsafe { api::instantiate::<M>(name.as_ptr(), CO_SIMULATION, guid.as_ptr(), std::ptr::null(), &*cb, FALSE, FALSE) };
        assert!(!c.is_null());
        Inst { c, _cb: cb }
    }
    fn string(&self, name: &str, value: &str) -> Status {
        let v = CString::new(value).unwrap();
        let p = v.as_ptr();
        unsafe { api::set_string::<M>(self.c, &vr(name), 1, &p) }
    }
    fn boolean(&self, name: &str, value: bool) -> Status {
        let v = if value { TRUE } else { FALSE };
        unsafe { api::set_boolean::<M>(self.c, &vr(name), 1, &v) }
    }
    fn set(&self, name: &str, value: f64) -> Status {
        unsafe { api::set_real::<M>(self.c, &vr(name), 1, &value) }
    }
    fn real(&self, name: &str) -> f64 {
        let mut x = f64::NAN;
        assert_eq!(unsafe { api::get_real::<M>(self.c, &vr(name), 1, &mut x) }, Status::Ok, "{name}");
        x
    }
    fn int(&self, name: &str) -> i32 {
        let mut x = i32::MIN;
        assert_eq!(unsafe { api::get_integer::<M>(self.c, &vr(name), 1, &mut x) }, Status::Ok, "{name}");
        x
    }
    fn get_string(&self, name: &str) -> String {
        let mut p: *const c_char = std::ptr::null();
        assert_eq!(unsafe { api::get_string::<M>(self.c, &vr(name), 1, &mut p) }, Status::Ok, "{name}");
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
    fn start(&self, settle: bool) -> Status {
        assert_eq!(self.string("options", "stalk=rigid"), Status::Ok);
        assert_eq!(self.boolean("settle", settle), Status::Ok);
        unsafe {
            assert_eq!(api::setup_experiment::<M>(self.c, FALSE, 0.0, 0.0, FALSE, 0.0), Status::Ok);
            assert_eq!(api::enter_initialization_mode::<M>(self.c), Status::Ok);
            api::exit_initialization_mode::<M>(self.c)
        }
    }
    fn step(&self, t: f64, h: f64) -> Status {
        unsafe { api::do_step::<M>(self.c, t, h, TRUE) }
    }
    /// Every Real and Integer output, as bits.
    fn outputs(&self) -> Vec<u64> {
        let mut v: Vec<u64> = REAL_OUTPUTS.iter().map(|o| self.real(o.0).to_bits()).collect();
        v.extend(INT_OUTPUTS.iter().map(|o| self.int(o.0) as u64));
        v.extend((1..=32).map(|k| self.int(&format!("broken_bonds_class_{k}")) as u64));
        v
    }
}

impl Drop for Inst {
    fn drop(&mut self) {
        unsafe { api::free_instance::<M>(self.c) }
    }
}

#[test]
fn the_table_covers_every_row_unit_output_and_starts_at_the_thesis_speeds() {
    let mut mapped: Vec<&str> = REAL_OUTPUTS.iter().map(|o| o.1).chain(INT_OUTPUTS.iter().map(|o| o.1)).collect();
    mapped.push(model::DETACHED.1);
    for (name, ..) in driver::OUTPUTS {
        assert_eq!(mapped.iter().filter(|m| *m == name).count(), 1, "RowUnit output {name} mapped once");
    }
    assert_eq!(mapped.len(), driver::OUTPUTS.len());
    for (k, (name, ..)) in driver::INPUTS.iter().enumerate() {
        assert_eq!(INPUTS[k].0, *name);
    }
    // The start values are data/row_unit.toml's speeds (thesis 5.5), in the FMU's units.
    let s = Speeds::thesis().unwrap();
    assert_eq!(INPUTS[0].2, s.forward);
    assert!((rpm(INPUTS[1].2) - s.roller).abs() < 1e-12);
    assert!((rpm(INPUTS[2].2) - s.chopper).abs() < 1e-12);
    assert_eq!(INPUTS[3].2, s.chain);
    // Every limit is read and is above its nominal speed.
    for (k, (name, _, nominal, _)) in INPUTS.iter().enumerate() {
        assert!(model::limits()[k] > 2.0 * nominal, "{name}: limit {} vs nominal {nominal}", model::limits()[k]);
    }
}

#[test]
fn outputs_are_the_row_units_own_after_the_same_steps() {
    let i = Inst::new();
    assert_eq!(i.start(false), Status::Ok);
    let mut ru = RowUnit::new("RU?stalk=rigid").unwrap();
    assert_eq!(i.get_string("scenario_name"), maizedem_lab::load("RU?stalk=rigid").unwrap().name());
    assert_eq!(i.real("dt_used"), ru.run().dt());
    assert_eq!(i.real("settled_time"), -1.0);
    let names = i.get_string("class_names");
    assert_eq!(names.split(';').count() as i32, i.int("class_count"));
    let (h, mut t) = (2e-5, 0.0);
    for k in 0..5 {
        // Speeds change every step, reversing rollers included.
        let roller = if k % 2 == 0 { 400.0 } else { -300.0 };
        assert_eq!(i.set("stalk_roller_speed", roller), Status::Ok);
        ru.set_input("stalk_roller_speed", roller).unwrap();
        assert_eq!(i.step(t, h), Status::Ok);
        ru.advance(h).unwrap();
        t += h;
        let want = ru.outputs();
        for (name, lab, ..) in REAL_OUTPUTS {
            let j = driver::OUTPUTS.iter().position(|o| o.0 == lab).unwrap();
            assert_eq!(i.real(name).to_bits(), want[j].to_bits(), "{name} at step {k}");
        }
        for (name, lab, ..) in INT_OUTPUTS {
            let j = driver::OUTPUTS.iter().position(|o| o.0 == lab).unwrap();
            assert_eq!(i.int(name) as f64, want[j], "{name}");
        }
    }
    assert!((i.real("engine_time") - 5.0 * h).abs() < 1e-15, "engine time {}", i.real("engine_time"));
}

#[test]
fn the_settled_plant_is_a_state_a_new_instance_continues_from_bit_identically() {
    let a = Inst::new();
    assert_eq!(a.start(true), Status::Ok);
    let settled = a.real("settled_time");
    assert!(settled > 0.0 && a.real("engine_time") == settled, "settled at {settled} s");
    assert!(a.real("ear_speed") < 1e-3, "ear speed {}", a.real("ear_speed"));
    let mut s: *mut c_void = std::ptr::null_mut();
    let blob = unsafe {
        assert_eq!(api::get_fmu_state::<M>(a.c, &mut s), Status::Ok);
        let mut n = 0usize;
        assert_eq!(api::serialized_fmu_state_size::<M>(a.c, s, &mut n), Status::Ok);
        let mut blob = vec![0 as c_char; n];
        assert_eq!(api::serialize_fmu_state::<M>(a.c, s, blob.as_mut_ptr(), n), Status::Ok);
        blob
    };
    let (h, t0) = (5e-5, 0.0);
    let mut reference = Vec::new();
    for k in 0..4 {
        assert_eq!(a.set("forward_speed", 2.0 + 0.1 * k as f64), Status::Ok);
        assert_eq!(a.step(t0 + k as f64 * h, h), Status::Ok);
        reference.push(a.outputs());
    }
    // A fresh instance, never initialised and with other parameters, starts from the blob.
    let b = Inst::new();
    assert_eq!(b.boolean("settle", false), Status::Ok);
    unsafe {
        let mut r: *mut c_void = std::ptr::null_mut();
        assert_eq!(api::deserialize_fmu_state::<M>(b.c, blob.as_ptr(), blob.len(), &mut r), Status::Ok);
        assert_eq!(api::set_fmu_state::<M>(b.c, r), Status::Ok);
        api::free_fmu_state::<M>(b.c, &mut r);
    }
    assert_eq!(b.real("settled_time"), settled);
    for (k, want) in reference.iter().enumerate() {
        assert_eq!(b.set("forward_speed", 2.0 + 0.1 * k as f64), Status::Ok);
        assert_eq!(b.step(t0 + k as f64 * h, h), Status::Ok);
        assert_eq!(&b.outputs(), want, "step {k} after the restore");
    }
    // And the first instance rolls back to the settled plant too.
    unsafe {
        assert_eq!(api::set_fmu_state::<M>(a.c, s), Status::Ok);
        api::free_fmu_state::<M>(a.c, &mut s);
    }
    assert_eq!(a.real("engine_time"), settled);
}

#[test]
fn bad_speeds_steps_and_options_are_refused_with_the_reason() {
    let i = Inst::new();
    assert_eq!(i.start(false), Status::Ok);
    assert_eq!(i.step(0.0, 2e-5), Status::Ok);
    // Reversing within the limit is fine.
    assert_eq!(i.set("stalk_roller_speed", -1999.0), Status::Ok);
    // A huge step: fmi2Discard naming max_substeps, nothing computed.
    let before = i.outputs();
    assert_eq!(i.step(2e-5, 1e5), Status::Discard);
    assert!(logged(&["max_substeps = 10000000", "step refused, nothing computed"]));
    assert_eq!(i.outputs(), before);
    // An absurd speed: fmi2Error naming the input and its limit, the value not applied.
    for (name, value) in [("stalk_roller_speed", 2500.0), ("forward_speed", -11.0), ("chopper_speed", 1e5), ("chain_speed", 21.0)] {
        let j = Inst::new();
        assert_eq!(j.start(false), Status::Ok);
        let old = j.real(name);
        assert_eq!(j.set(name, value), Status::Error, "{name}");
        assert!(logged(&[name, "beyond the stated limit", "not applied"]), "{name}");
        assert_eq!(j.real(name), old, "{name} kept");
    }
    // NaN: the layer's own refusal.
    let j = Inst::new();
    assert_eq!(j.start(false), Status::Ok);
    assert_eq!(j.set("chain_speed", f64::NAN), Status::Error);
    assert!(logged(&["chain_speed", "not finite"]));
    // Options: resolution and seed have parameters of their own; unknown options fail at build.
    let k = Inst::new();
    assert_eq!(k.string("options", "seed=3"), Status::Error);
    assert!(logged(&["seed is a parameter of its own"]));
    let k = Inst::new();
    assert_eq!(k.string("options", "stalk=wobbly"), Status::Ok);
    unsafe {
        assert_eq!(api::setup_experiment::<M>(k.c, FALSE, 0.0, 0.0, FALSE, 0.0), Status::Ok);
        assert_eq!(api::enter_initialization_mode::<M>(k.c), Status::Error);
    }
    assert!(logged(&["row unit 'RU?stalk=wobbly'"]));
}

#[test]
fn a_plant_that_does_not_settle_in_time_is_an_error_with_the_reason() {
    let i = Inst::new();
    assert_eq!(i.set("settle_max_time", 5e-3), Status::Ok);
    assert_eq!(i.start(true), Status::Error);
    assert!(logged(&["fmi2ExitInitializationMode", "settle = true", "did not settle within 0.005 s", "set settle = false"]));
    // The instance is in state error and stays consistent: diagnosis still answers.
    assert!(i.real("ear_speed").is_finite());
    assert_eq!(i.real("settled_time"), -1.0);
    assert_eq!(i.step(0.0, 1e-5), Status::Error);
    assert!(logged(&["fmi2DoStep", "illegal call sequence", "state error"]));
}
