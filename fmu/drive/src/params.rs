//! The drive's parameters and their defaults, read from `data/drive.toml` (embedded at compile
//! time): every entry is an FMU parameter with its value, unit and exactly one of `source`,
//! `derived` or `assumed`.

#![allow(clippy::neg_cmp_op_on_partial_ord)] // `!(x > 0)` deliberately also catches NaN

use std::sync::OnceLock;

/// The data file, embedded.
pub const DATA: &str = include_str!("../../../data/drive.toml");

/// rad/s per rpm.
pub const RAD_PER_S_PER_RPM: f64 = std::f64::consts::PI / 30.0;

/// Parameters of the drive (SI; "at the roller" = on the roller shaft).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// motor speed / roller speed (-).
    pub gear_ratio: f64,
    /// Motor speed up to which the peak torque is available (rad/s, motor shaft).
    pub motor_base_speed: f64,
    /// Motor speed above which the motor gives no torque (rad/s, motor shaft).
    pub motor_max_speed: f64,
    /// Peak motor torque below the base speed (N·m, motor shaft).
    pub motor_peak_torque: f64,
    /// Copper loss per squared motor torque (W/(N·m)²).
    pub copper_loss_coefficient: f64,
    /// Rotor inertia (kg·m², motor shaft).
    pub motor_inertia: f64,
    /// Roller and shaft inertia (kg·m², roller shaft).
    pub roller_inertia: f64,
    /// Viscous bearing/gear loss coefficient (N·m·s/rad, roller shaft).
    pub viscous_friction: f64,
    /// Proportional gain (N·m per rad/s, roller-side torque per roller speed error).
    pub kp: f64,
    /// Integral gain (N·m per rad, roller side).
    pub ki: f64,
    /// Tracking time of the back-calculation anti-windup (s); 0 = no anti-windup.
    pub anti_windup_time: f64,
    /// Roller speed at the start (rad/s).
    pub initial_speed: f64,
    /// Largest internal RK4 sub-step (s).
    pub max_step: f64,
}

impl Params {
    /// Total inertia at the roller shaft: roller + gear_ratio² × rotor (kg·m²).
    pub fn total_inertia(&self) -> f64 {
        self.roller_inertia + self.gear_ratio * self.gear_ratio * self.motor_inertia
    }
}

/// One entry of the data file.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// Parameter name.
    pub name: String,
    /// Value (in `unit`).
    pub value: f64,
    /// Unit as written.
    pub unit: String,
    /// `source = ...`, `derived = ...` or `assumed = ...`: (kind, text).
    pub provenance: (String, String),
}

/// The entries of a data file in that form (schema_version 1).
pub fn parse(text: &str) -> Result<Vec<Entry>, String> {
    let t: toml::Table = text.parse().map_err(|e| format!("data/drive.toml: {e}"))?;
    if t.get("schema_version").and_then(|v| v.as_integer()) != Some(1) {
        return Err("data/drive.toml: schema_version must be 1".into());
    }
    let mut out = Vec::new();
    for (name, v) in &t {
        if name == "schema_version" || name == "title" {
            continue;
        }
        let e = v.as_table().ok_or_else(|| format!("data/drive.toml: '{name}' is not a table"))?;
        let value = match e.get("value") {
            Some(toml::Value::Float(x)) => *x,
            Some(toml::Value::Integer(n)) => *n as f64,
            _ => return Err(format!("data/drive.toml: [{name}] has no numeric value")),
        };
        let unit = e.get("unit").and_then(|u| u.as_str()).ok_or_else(|| format!("data/drive.toml: [{name}] has no unit"))?;
        let prov: Vec<(String, String)> = ["source", "derived", "assumed"]
            .iter()
            .filter_map(|k| e.get(*k).map(|s| (k.to_string(), s.as_str().unwrap_or("").to_string())))
            .collect();
        if prov.len() != 1 || prov[0].1.trim().is_empty() {
            return Err(format!("data/drive.toml: [{name}] needs exactly one non-empty source, derived or assumed"));
        }
        if let Some(k) = e.keys().find(|k| !matches!(k.as_str(), "value" | "unit" | "source" | "derived" | "assumed")) {
            return Err(format!("data/drive.toml: [{name}] has an unknown key '{k}'"));
        }
        out.push(Entry { name: name.clone(), value, unit: unit.to_string(), provenance: prov[0].clone() });
    }
    Ok(out)
}

/// The defaults: (parameters, speed set-point in rad/s), from [`DATA`].
pub fn from_entries(entries: &[Entry]) -> Result<(Params, f64), String> {
    let get = |n: &str| -> Result<f64, String> {
        entries.iter().find(|e| e.name == n).map(|e| e.value).ok_or_else(|| format!("data/drive.toml: no [{n}]"))
    };
    let p = Params {
        gear_ratio: get("gear_ratio")?,
        motor_base_speed: get("motor_base_speed")?,
        motor_max_speed: get("motor_max_speed")?,
        motor_peak_torque: get("motor_peak_torque")?,
        copper_loss_coefficient: get("copper_loss_coefficient")?,
        motor_inertia: get("motor_inertia")?,
        roller_inertia: get("roller_inertia")?,
        viscous_friction: get("viscous_friction")?,
        kp: get("kp")?,
        ki: get("ki")?,
        anti_windup_time: get("anti_windup_time")?,
        initial_speed: get("initial_speed")?,
        max_step: get("max_step")?,
    };
    if entries.len() != 14 {
        return Err(format!("data/drive.toml: {} entries, expected the 13 parameters and speed_setpoint_rpm", entries.len()));
    }
    Ok((p, get("speed_setpoint_rpm")? * RAD_PER_S_PER_RPM))
}

/// The defaults of [`DATA`] (parsed once; the file is checked by the crate's tests, so a
/// failure here is a build defect).
pub fn defaults() -> &'static (Params, f64) {
    static D: OnceLock<(Params, f64)> = OnceLock::new();
    D.get_or_init(|| {
        let e = parse(DATA).expect("data/drive.toml");
        from_entries(&e).expect("data/drive.toml")
    })
}

/// Why a parameter set cannot run (checked at initialisation and when a state is loaded), or
/// None.
pub fn check(p: &Params) -> Option<String> {
    let finite = [
        ("gear_ratio", p.gear_ratio),
        ("motor_base_speed", p.motor_base_speed),
        ("motor_max_speed", p.motor_max_speed),
        ("motor_peak_torque", p.motor_peak_torque),
        ("copper_loss_coefficient", p.copper_loss_coefficient),
        ("motor_inertia", p.motor_inertia),
        ("roller_inertia", p.roller_inertia),
        ("viscous_friction", p.viscous_friction),
        ("kp", p.kp),
        ("ki", p.ki),
        ("anti_windup_time", p.anti_windup_time),
        ("initial_speed", p.initial_speed),
        ("max_step", p.max_step),
    ];
    if let Some((n, x)) = finite.iter().find(|(_, x)| !x.is_finite()) {
        return Some(format!("{n} = {x} is not finite"));
    }
    if p.motor_max_speed < p.motor_base_speed {
        return Some(format!(
            "motor_max_speed = {} rad/s is below motor_base_speed = {} rad/s",
            p.motor_max_speed, p.motor_base_speed
        ));
    }
    if !(p.total_inertia() > 0.0) {
        return Some(format!(
            "the total inertia roller_inertia + gear_ratio^2 motor_inertia = {} kg.m^2 must be > 0",
            p.total_inertia()
        ));
    }
    None
}

/// The range a single parameter must be in (checked when it is set): (ok, rule).
pub fn in_range(name: &str, x: f64) -> Result<(), String> {
    let (ok, rule) = match name {
        "gear_ratio" | "motor_base_speed" | "max_step" => (x > 0.0, "> 0"),
        "motor_max_speed" => (x > 0.0, "> 0 (and >= motor_base_speed)"),
        "motor_peak_torque" | "copper_loss_coefficient" | "motor_inertia" | "roller_inertia" | "viscous_friction" | "kp" | "ki" => {
            (x >= 0.0, ">= 0")
        }
        "anti_windup_time" => (x >= 0.0, ">= 0 (0 = no anti-windup)"),
        _ => (true, ""),
    };
    if ok {
        Ok(())
    } else {
        Err(format!("{name} = {x} rejected: it must be {rule}"))
    }
}
