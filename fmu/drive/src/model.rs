//! The MaizeDrive model on the shared fmi2 layer: the variable table (parameters with their
//! defaults and provenance from data/drive.toml) and the [`Model`] implementation over
//! [`crate::drive`].

#![allow(clippy::neg_cmp_op_on_partial_ord)] // `!(x <= max)` deliberately also catches NaN

use std::ffi::CStr;
use std::sync::OnceLock;

use maizedem_fmi2::log::Logger;
use maizedem_fmi2::spec::{
    Causality as C, Failure, Initial, Mode, Model, ModelInfo, Start, StepFailure, UnitDef, VarType as T, Variability as V,
    Variable,
};
use maizedem_fmi2::types::Status;

use crate::drive::{self, Inputs, State};
use crate::params::{self, Params, RAD_PER_S_PER_RPM};

/// Default bound on RK4 sub-steps per communication step.
pub const DEFAULT_MAX_SUBSTEPS: i32 = 10_000_000;

/// The parameters in value-reference order (vr = index): name, unit, meaning.
pub const PARAMS: [(&str, Option<&str>, &str); 13] = [
    ("gear_ratio", None, "motor speed / roller speed"),
    ("motor_base_speed", Some("rad/s"), "motor speed up to which the peak torque is available (motor shaft)"),
    ("motor_max_speed", Some("rad/s"), "motor speed at and above which the motor gives no torque (motor shaft)"),
    ("motor_peak_torque", Some("N.m"), "peak motor torque below the base speed (motor shaft); above it peak_torque * base_speed / speed"),
    ("copper_loss_coefficient", Some("W/(N.m)2"), "copper loss per squared motor torque: P_el = tau*omega_m + c*tau^2"),
    ("motor_inertia", Some("kg.m2"), "rotor inertia (motor shaft)"),
    ("roller_inertia", Some("kg.m2"), "roller, knives and shaft inertia (roller shaft)"),
    ("viscous_friction", Some("N.m.s/rad"), "viscous bearing and gear loss coefficient b (roller shaft): loss torque b*omega"),
    ("kp", Some("N.m.s/rad"), "PI proportional gain (roller-side torque per roller speed error)"),
    ("ki", Some("N.m/rad"), "PI integral gain (roller side)"),
    ("anti_windup_time", Some("s"), "tracking time T_t of the back-calculation anti-windup; 0 = none (the integral winds up)"),
    ("initial_speed", Some("rad/s"), "roller speed at the start (the integral starts at viscous_friction * initial_speed)"),
    ("max_step", Some("s"), "largest internal RK4 sub-step; a communication step h takes ceil(h/max_step) equal sub-steps"),
];

/// The Real outputs in order (vr = 200 + index): name, unit, meaning.
pub const OUTPUTS: [(&str, Option<&str>, &str); 17] = [
    ("roller_speed", Some("rad/s"), "roller shaft speed"),
    ("roller_speed_rpm", None, "roller shaft speed in rpm"),
    ("roller_angle", Some("rad"), "roller angle turned since the start"),
    ("motor_speed", Some("rad/s"), "motor speed = gear_ratio * roller_speed"),
    ("motor_torque", Some("N.m"), "motor torque (motor shaft), the PI command limited by the speed-torque curve"),
    ("drive_torque", Some("N.m"), "torque the drive puts on the roller shaft = gear_ratio * motor_torque"),
    ("torque_limit", Some("N.m"), "motor torque limit at the present speed (motor shaft)"),
    ("load_torque_applied", Some("N.m"), "the load torque held over the last communication step (the input value the last fmi2DoStep used)"),
    ("speed_error", Some("rad/s"), "speed_setpoint - roller_speed"),
    ("controller_integral", Some("N.m"), "the PI integral state (roller side)"),
    ("load_work", Some("J"), "work the drive delivered to the load since the start: integral of load_torque * roller_speed dt"),
    ("motor_mechanical_energy", Some("J"), "mechanical work of the motor since the start: integral of motor_torque * motor_speed dt"),
    ("motor_electrical_energy", Some("J"), "electrical energy taken by the motor since the start: motor_mechanical_energy + copper_loss"),
    ("friction_loss", Some("J"), "energy lost in the viscous bearing/gear loss since the start"),
    ("copper_loss", Some("J"), "copper loss of the motor since the start"),
    ("shaft_kinetic_energy", Some("J"), "kinetic energy of the shaft 0.5 * total_inertia * roller_speed^2"),
    ("energy_residual", Some("J"), "motor_mechanical_energy - load_work - friction_loss - (shaft_kinetic_energy - its start value): 0 up to the integrator's error"),
];

/// What a variable of the table refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// PARAMS[k]
    Param(u8),
    /// max_substeps
    MaxSubsteps,
    /// load_torque input
    LoadTorque,
    /// speed_setpoint input
    Setpoint,
    /// OUTPUTS[k]
    Out(u8),
    /// torque_saturated
    Saturated,
    /// total_inertia
    TotalInertia,
}

const UNITS: &[UnitDef] = &[
    UnitDef { name: "s", base: [0, 0, 1, 0, 0, 0, 0, 0] },
    UnitDef { name: "rad", base: [0, 0, 0, 0, 0, 0, 0, 1] },
    UnitDef { name: "rad/s", base: [0, 0, -1, 0, 0, 0, 0, 1] },
    UnitDef { name: "N.m", base: [1, 2, -2, 0, 0, 0, 0, 0] },
    UnitDef { name: "J", base: [1, 2, -2, 0, 0, 0, 0, 0] },
    UnitDef { name: "kg.m2", base: [1, 2, 0, 0, 0, 0, 0, 0] },
    UnitDef { name: "N.m.s/rad", base: [1, 2, -1, 0, 0, 0, 0, -1] },
    UnitDef { name: "N.m/rad", base: [1, 2, -2, 0, 0, 0, 0, -1] },
    UnitDef { name: "W/(N.m)2", base: [-1, -2, 1, 0, 0, 0, 0, 0] },
];

fn leak(s: String) -> &'static str {
    Box::leak(s.into_boxed_str())
}

/// The variable table (built once: the parameter defaults and their provenance come from
/// data/drive.toml).
pub fn table() -> &'static [Variable<Slot>] {
    static V: OnceLock<Vec<Variable<Slot>>> = OnceLock::new();
    V.get_or_init(|| {
        let entries = params::parse(params::DATA).expect("data/drive.toml");
        let (p, setpoint) = params::from_entries(&entries).expect("data/drive.toml");
        let defaults = param_values(&p);
        let mut v = Vec::new();
        let var = |name, vr, ty, causality, variability, initial, start, unit, description: &'static str, slot| Variable {
            name,
            vr,
            ty,
            causality,
            variability,
            initial,
            start,
            unit,
            description,
            slot,
        };
        let ex = Some(Initial::Exact);
        let ca = Some(Initial::Calculated);
        for (k, (name, unit, what)) in PARAMS.iter().enumerate() {
            let e = entries.iter().find(|e| e.name == *name).expect("every parameter is in data/drive.toml");
            let d = leak(format!("{what}. Default (data/drive.toml): {} {} [{}: {}]", e.value, e.unit, e.provenance.0, e.provenance.1));
            v.push(var(*name, k as u32, T::Real, C::Parameter, V::Fixed, ex, Start::Real(defaults[k]), *unit, d, Slot::Param(k as u8)));
        }
        v.push(var(
            "max_substeps",
            13,
            T::Integer,
            C::Parameter,
            V::Fixed,
            ex,
            Start::Integer(DEFAULT_MAX_SUBSTEPS),
            None,
            "largest number of RK4 sub-steps one fmi2DoStep may take; a longer communication step is refused with fmi2Discard",
            Slot::MaxSubsteps,
        ));
        v.push(var(
            "load_torque",
            100,
            T::Real,
            C::Input,
            V::Continuous,
            None,
            Start::Real(0.0),
            Some("N.m"),
            "load torque of the plant on the roller shaft, positive opposing positive rotation; held over a communication step",
            Slot::LoadTorque,
        ));
        let sp = entries.iter().find(|e| e.name == "speed_setpoint_rpm").expect("speed_setpoint_rpm");
        let d = leak(format!(
            "roller speed set-point (negative = reversing; |gear_ratio * speed_setpoint| <= motor_max_speed); start {} rpm [{}: {}]",
            sp.value, sp.provenance.0, sp.provenance.1
        ));
        v.push(var("speed_setpoint", 101, T::Real, C::Input, V::Continuous, None, Start::Real(setpoint), Some("rad/s"), d, Slot::Setpoint));
        for (k, (name, unit, what)) in OUTPUTS.iter().enumerate() {
            v.push(var(*name, 200 + k as u32, T::Real, C::Output, V::Continuous, ca, Start::None, *unit, what, Slot::Out(k as u8)));
        }
        v.push(var(
            "torque_saturated",
            300,
            T::Integer,
            C::Output,
            V::Discrete,
            ca,
            Start::None,
            None,
            "1 while the PI command exceeds the motor's speed-torque curve (the anti-windup acts), else 0",
            Slot::Saturated,
        ));
        v.push(var(
            "total_inertia",
            500,
            T::Real,
            C::CalculatedParameter,
            V::Fixed,
            ca,
            Start::None,
            Some("kg.m2"),
            "inertia at the roller shaft: roller_inertia + gear_ratio^2 * motor_inertia",
            Slot::TotalInertia,
        ));
        v
    })
}

fn param_values(p: &Params) -> [f64; 13] {
    [
        p.gear_ratio,
        p.motor_base_speed,
        p.motor_max_speed,
        p.motor_peak_torque,
        p.copper_loss_coefficient,
        p.motor_inertia,
        p.roller_inertia,
        p.viscous_friction,
        p.kp,
        p.ki,
        p.anti_windup_time,
        p.initial_speed,
        p.max_step,
    ]
}

fn set_param_value(p: &mut Params, k: usize, x: f64) {
    let f = match k {
        0 => &mut p.gear_ratio,
        1 => &mut p.motor_base_speed,
        2 => &mut p.motor_max_speed,
        3 => &mut p.motor_peak_torque,
        4 => &mut p.copper_loss_coefficient,
        5 => &mut p.motor_inertia,
        6 => &mut p.roller_inertia,
        7 => &mut p.viscous_friction,
        8 => &mut p.kp,
        9 => &mut p.ki,
        10 => &mut p.anti_windup_time,
        11 => &mut p.initial_speed,
        _ => &mut p.max_step,
    };
    *f = x;
}

/// The MaizeDrive model.
#[derive(Clone, Debug, PartialEq)]
pub struct MaizeDrive {
    p: Params,
    max_substeps: i32,
    /// Inputs as set now.
    inputs: Inputs,
    /// Inputs held over the last step (= `inputs` at fmi2ExitInitializationMode).
    applied: Inputs,
    /// The state (valid once `started`).
    y: State,
    /// Kinetic energy at the start.
    ke0: f64,
    /// fmi2ExitInitializationMode made the state.
    started: bool,
}

fn setpoint_check(p: &Params, r: f64) -> Result<(), Failure> {
    let wm = (p.gear_ratio * r).abs();
    if !(wm <= p.motor_max_speed) {
        return Err(Failure::error(format!(
            "speed_setpoint = {r} rad/s ({:.1} rpm) rejected: the motor would turn at gear_ratio * speed_setpoint = {wm} rad/s, above motor_max_speed = {} rad/s, where it gives no torque",
            r / RAD_PER_S_PER_RPM,
            p.motor_max_speed
        )));
    }
    Ok(())
}

impl MaizeDrive {
    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.p
    }

    /// State and inputs the outputs are computed from: after the start the state and the inputs
    /// of the last step, before it the initial state and the inputs as set.
    fn current(&self) -> (State, Inputs) {
        if self.started {
            (self.y, self.applied)
        } else {
            (drive::initial(&self.p), self.inputs)
        }
    }

    fn output(&self, k: u8) -> f64 {
        let (y, u) = self.current();
        let e = drive::eval(&self.p, &y, u);
        let ke = drive::kinetic_energy(&self.p, &y);
        let ke0 = if self.started { self.ke0 } else { ke };
        match k {
            0 => y[drive::OMEGA],
            1 => y[drive::OMEGA] / RAD_PER_S_PER_RPM,
            2 => y[drive::THETA],
            3 => self.p.gear_ratio * y[drive::OMEGA],
            4 => e.motor_torque,
            5 => e.drive_torque,
            6 => e.torque_limit,
            7 => u.load_torque,
            8 => e.error,
            9 => y[drive::XI],
            10 => y[drive::W_LOAD],
            11 => y[drive::W_MECH],
            12 => y[drive::W_MECH] + y[drive::E_CU],
            13 => y[drive::W_FRIC],
            14 => y[drive::E_CU],
            15 => ke,
            _ => y[drive::W_MECH] - y[drive::W_LOAD] - y[drive::W_FRIC] - (ke - ke0),
        }
    }

    fn check_all(&self) -> Result<(), Failure> {
        if let Some(why) = params::check(&self.p) {
            return Err(Failure::error(format!("parameters rejected: {why}")));
        }
        setpoint_check(&self.p, self.inputs.setpoint)
    }
}

const STATE_VERSION: u8 = 1;
const STATE_LEN: usize = 1 + 8 * 13 + 4 + 8 * 4 + 8 * drive::N + 8 + 1;

impl Model for MaizeDrive {
    type Slot = Slot;

    fn info() -> ModelInfo {
        ModelInfo {
            model_name: "MaizeDrive",
            model_identifier: "MaizeDrive",
            description: "electric stalk-roller drivetrain: PMSM with a speed-torque curve, gear, roller-shaft inertia, viscous loss, PI speed controller with anti-windup; input the plant's load torque, output the roller speed and the energies",
            author: "maizedem",
            version: env!("CARGO_PKG_VERSION"),
            license: "MIT OR Apache-2.0",
            generation_tool: concat!("maizedem-fmu-drive ", env!("CARGO_PKG_VERSION")),
            variable_step: true,
            default_experiment: Some((0.0, 1.0)),
            units: UNITS,
        }
    }

    fn variables() -> &'static [Variable<Slot>] {
        table()
    }

    fn guid() -> &'static str {
        static G: OnceLock<String> = OnceLock::new();
        G.get_or_init(maizedem_fmi2::xml::compute_guid::<MaizeDrive>)
    }

    fn new() -> Self {
        let (p, setpoint) = *params::defaults();
        let inputs = Inputs { load_torque: 0.0, setpoint };
        MaizeDrive { p, max_substeps: DEFAULT_MAX_SUBSTEPS, inputs, applied: inputs, y: drive::initial(&p), ke0: 0.0, started: false }
    }

    fn enter_initialization(&mut self, _log: &Logger) -> Result<Status, Failure> {
        self.started = false;
        self.check_all()?;
        Ok(Status::Ok)
    }

    fn exit_initialization(&mut self, log: &Logger) -> Result<Status, Failure> {
        self.check_all()?;
        self.y = drive::initial(&self.p);
        self.ke0 = drive::kinetic_energy(&self.p, &self.y);
        self.applied = self.inputs;
        self.started = true;
        log.info(format_args!(
            "MaizeDrive started: J = {} kg.m^2 at the roller, set-point {} rad/s, initial speed {} rad/s, RK4 sub-steps <= {} s",
            self.p.total_inertia(),
            self.inputs.setpoint,
            self.p.initial_speed,
            self.p.max_step
        ));
        Ok(Status::Ok)
    }

    fn do_step(&mut self, t: f64, h: f64, _log: &Logger) -> Result<(), StepFailure> {
        let n = drive::substeps(h, self.p.max_step);
        if !(n <= self.max_substeps as f64) {
            return Err(StepFailure {
                failure: Failure::discard(format!(
                    "communicationStepSize = {h:e} s needs {n:e} RK4 sub-steps of at most max_step = {:e} s, more than max_substeps = {}; step refused, nothing computed (the FMU stays at t = {t} s; roll back with fmi2SetFMUstate and use shorter steps)",
                    self.p.max_step, self.max_substeps
                )),
                reached: t,
            });
        }
        let mut y = self.y;
        drive::advance(&self.p, &mut y, self.inputs, h, n as u64);
        if y.iter().any(|x| !x.is_finite()) {
            return Err(StepFailure {
                failure: Failure::discard(format!(
                    "the drive state became non-finite in the step from t = {t} s (load_torque = {} N.m); step refused, the FMU stays at t = {t} s",
                    self.inputs.load_torque
                )),
                reached: t,
            });
        }
        self.y = y;
        self.applied = self.inputs;
        Ok(())
    }

    fn get_real(&mut self, slot: Slot, _mode: Mode, _log: &Logger) -> Result<f64, Failure> {
        Ok(match slot {
            Slot::Param(k) => param_values(&self.p)[k as usize],
            Slot::LoadTorque => self.inputs.load_torque,
            Slot::Setpoint => self.inputs.setpoint,
            Slot::Out(k) => self.output(k),
            Slot::TotalInertia => self.p.total_inertia(),
            s => return Err(Failure::error(format!("internal: {s:?} is not a Real slot"))),
        })
    }

    fn get_integer(&mut self, slot: Slot, _mode: Mode, _log: &Logger) -> Result<i32, Failure> {
        match slot {
            Slot::MaxSubsteps => Ok(self.max_substeps),
            Slot::Saturated => {
                let (y, u) = self.current();
                Ok(drive::eval(&self.p, &y, u).saturated as i32)
            }
            s => Err(Failure::error(format!("internal: {s:?} is not an Integer slot"))),
        }
    }

    fn get_boolean(&mut self, slot: Slot, _mode: Mode, _log: &Logger) -> Result<bool, Failure> {
        Err(Failure::error(format!("internal: {slot:?} is not a Boolean slot")))
    }

    fn get_string(&mut self, slot: Slot, _mode: Mode, _log: &Logger) -> Result<&CStr, Failure> {
        Err(Failure::error(format!("internal: {slot:?} is not a String slot")))
    }

    fn set_real(&mut self, slot: Slot, value: f64, _mode: Mode) -> Result<(), Failure> {
        match slot {
            Slot::Param(k) => {
                let name = PARAMS[k as usize].0;
                params::in_range(name, value).map_err(Failure::error)?;
                set_param_value(&mut self.p, k as usize, value);
                Ok(())
            }
            Slot::LoadTorque => {
                self.inputs.load_torque = value;
                Ok(())
            }
            Slot::Setpoint => {
                setpoint_check(&self.p, value)?;
                self.inputs.setpoint = value;
                Ok(())
            }
            s => Err(Failure::error(format!("internal: {s:?} is not a settable Real"))),
        }
    }

    fn set_integer(&mut self, slot: Slot, value: i32, _mode: Mode) -> Result<(), Failure> {
        match slot {
            Slot::MaxSubsteps => {
                if value < 1 {
                    return Err(Failure::error(format!("max_substeps = {value} rejected: it must be >= 1")));
                }
                self.max_substeps = value;
                Ok(())
            }
            s => Err(Failure::error(format!("internal: {s:?} is not a settable Integer"))),
        }
    }

    fn set_boolean(&mut self, slot: Slot, _value: bool, _mode: Mode) -> Result<(), Failure> {
        Err(Failure::error(format!("internal: {slot:?} is not a settable Boolean")))
    }

    fn set_string(&mut self, slot: Slot, _value: &str, _mode: Mode) -> Result<(), Failure> {
        Err(Failure::error(format!("internal: {slot:?} is not a settable String")))
    }

    fn save_state(&mut self, out: &mut Vec<u8>, _log: &Logger) -> Result<(), Failure> {
        out.push(STATE_VERSION);
        for x in param_values(&self.p) {
            out.extend_from_slice(&x.to_le_bytes());
        }
        out.extend_from_slice(&self.max_substeps.to_le_bytes());
        for x in [self.inputs.load_torque, self.inputs.setpoint, self.applied.load_torque, self.applied.setpoint] {
            out.extend_from_slice(&x.to_le_bytes());
        }
        for x in self.y {
            out.extend_from_slice(&x.to_le_bytes());
        }
        out.extend_from_slice(&self.ke0.to_le_bytes());
        out.push(self.started as u8);
        Ok(())
    }

    fn load_state(&mut self, bytes: &[u8], _log: &Logger) -> Result<(), Failure> {
        let bad = |m: &str| Failure::error(format!("corrupted model state: {m}"));
        if bytes.len() != STATE_LEN {
            return Err(bad(&format!("{} bytes, a MaizeDrive state has {STATE_LEN}", bytes.len())));
        }
        if bytes[0] != STATE_VERSION {
            return Err(bad("unknown layout version"));
        }
        let mut at = 1;
        let mut f64s = |n: usize| -> Vec<f64> {
            let v = (0..n).map(|i| f64::from_le_bytes(bytes[at + 8 * i..at + 8 * i + 8].try_into().unwrap())).collect();
            at += 8 * n;
            v
        };
        let pv = f64s(13);
        let mut p = self.p;
        for (k, x) in pv.iter().enumerate() {
            params::in_range(PARAMS[k].0, *x).map_err(|e| bad(&e))?;
            set_param_value(&mut p, k, *x);
        }
        let max_substeps = i32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
        at += 4;
        let mut f64s = |n: usize| -> Vec<f64> {
            let v = (0..n).map(|i| f64::from_le_bytes(bytes[at + 8 * i..at + 8 * i + 8].try_into().unwrap())).collect();
            at += 8 * n;
            v
        };
        let io = f64s(4);
        let y = f64s(drive::N);
        let ke0 = f64s(1)[0];
        let started = match bytes[at] {
            0 => false,
            1 => true,
            _ => return Err(bad("bad start flag")),
        };
        if let Some(why) = params::check(&p) {
            return Err(bad(&why));
        }
        if max_substeps < 1 || io.iter().chain(y.iter()).any(|x| !x.is_finite()) || !ke0.is_finite() {
            return Err(bad("value out of range"));
        }
        self.p = p;
        self.max_substeps = max_substeps;
        self.inputs = Inputs { load_torque: io[0], setpoint: io[1] };
        self.applied = Inputs { load_torque: io[2], setpoint: io[3] };
        self.y.copy_from_slice(&y);
        self.ke0 = ke0;
        self.started = started;
        Ok(())
    }
}
