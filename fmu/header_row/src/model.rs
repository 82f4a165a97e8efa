//! The MaizeHeaderRow model: a [`RowUnit`] (experiment `RU` of maizedem-lab, docs/row_unit.md)
//! behind a fixed variable table [`VARIABLES`]: the machine's four speeds as inputs, the row
//! unit's named outputs as Real/Boolean/Integer outputs, its bond classes on the fixed slots
//! `broken_bonds_class_1..32` (named by `class_names`, as MaizeLab), the plant settled at
//! fmi2ExitInitializationMode (`settle`).
//!
//! The outputs are computed once per communication step (after fmi2DoStep, at initialisation
//! and after a restore) and cached: `cut_pieces` walks the bond graph, which allocates, so
//! unlike MaizeLab's fmi2DoStep this one allocates (docs/row_unit.md: "call it per
//! communication step, not per sub-step"); the getters do not.

#![allow(clippy::neg_cmp_op_on_partial_ord)] // `!(x <= max)` deliberately also catches NaN

use std::ffi::{CStr, CString};
use std::sync::OnceLock;

use maizedem_fmi2::log::Logger;
use maizedem_fmi2::spec::{
    Causality as C, Failure, Initial, Mode, Model, ModelInfo, Start, StepFailure, UnitDef, VarType as T, Variability as V,
    Variable,
};
use maizedem_fmi2::types::Status;
use maizedem_lab::experiment::ru::driver::{self, RowUnit};
use maizedem_lab::experiment::ru;

/// Number of bond-class slots (as MaizeLab; the coarse RU plant has 28 classes).
pub const CLASS_SLOTS: usize = 32;
/// Default bound on sub-steps per communication step (as MaizeLab).
pub const DEFAULT_MAX_SUBSTEPS: i32 = 10_000_000;
/// The input limits (fmu/header_row/limits.toml).
pub const LIMITS: &str = include_str!("../limits.toml");

/// The inputs in order (vr = 100 + index): FMU name (= RowUnit input name), unit in the
/// table, nominal start (thesis 5.5; checked against data/row_unit.toml by the tests), meaning.
pub const INPUTS: [(&str, Option<&str>, f64, &str); 4] = [
    ("forward_speed", Some("m/s"), 2.0, "forward speed of the unit (m/s, +Y; every body of the unit moves with it)"),
    ("stalk_roller_speed", None, 400.0, "speed of both stalk rollers in rpm (inner sides moving down; negative = reversing)"),
    ("chopper_speed", None, 3500.0, "speed of the chopping blade in rpm"),
    ("chain_speed", Some("m/s"), 4.0, "speed of the gathering chains (m/s; inner strands moving rearward)"),
];

/// The Real outputs in order (vr = 200 + index): FMU name, RowUnit output name, unit, meaning.
pub const REAL_OUTPUTS: [(&str, &str, Option<&str>, &str); 19] = [
    ("engine_time", "time", Some("s"), "the engine's own clock: includes the settling phase (settle = true) before startTime"),
    ("roller_left_torque", "roller_left_torque", Some("N.m"), "torque of the plant resisting the left stalk roller about its axis (+ = against its spin)"),
    ("roller_right_torque", "roller_right_torque", Some("N.m"), "torque of the plant resisting the right stalk roller about its axis (+ = against its spin)"),
    ("chopper_torque", "chopper_torque", Some("N.m"), "torque of the plant resisting the chopping blade about its axis"),
    ("ear_force", "ear_force", Some("N"), "magnitude of the external force on the ear without its weight (contacts, the shank bond, damping)"),
    ("ear_speed", "ear_speed", Some("m/s"), "speed of the ear's centre of mass"),
    ("detachment_time", "detachment_time", Some("s"), "engine time at the end of the communication step in which the ear came off (-1 before)"),
    ("work_roller_left", "work_roller_left", Some("J"), "work done by the left stalk roller on the plant since the start"),
    ("work_roller_right", "work_roller_right", Some("J"), "work done by the right stalk roller on the plant since the start"),
    ("work_chopper", "work_chopper", Some("J"), "work done by the chopping blade on the plant since the start"),
    ("work_deck", "work_deck", Some("J"), "work done by the deck plates and the row divider since the start"),
    ("work_chains", "work_chains", Some("J"), "work done by the four chain sprockets' lugs since the start"),
    ("work_support", "work_support", Some("J"), "work done by the fixed support (about 0)"),
    ("kinetic_energy", "kinetic_energy", Some("J"), "kinetic energy of the plant"),
    ("bond_energy", "bond_energy", Some("J"), "elastic energy in the intact bonds"),
    ("contact_energy", "contact_energy", Some("J"), "elastic energy in the contacts"),
    ("dissipated_energy", "dissipated_energy", Some("J"), "energy dissipated since the start (damping, friction, plasticity)"),
    ("released_energy", "released_energy", Some("J"), "strain energy released by bonds breaking since the start"),
    ("potential_energy", "potential_energy", Some("J"), "gravity and the support loads' potential (m g z + 8.77 N z of the support spheres)"),
];

/// The Integer outputs in order (vr = 300 + index): FMU name, RowUnit output name, meaning.
pub const INT_OUTPUTS: [(&str, &str, &str); 3] = [
    ("broken_bonds", "broken_bonds", "bonds broken since the start, all classes"),
    ("cut_pieces", "cut_pieces", "pieces of two or more bonded stalk/shank particles cut off the plant"),
    ("loose_particles", "loose_particles", "single particles with no intact bond (chopped debris)"),
];

/// The Boolean output (vr 250): FMU name, RowUnit output name, meaning.
pub const DETACHED: (&str, &str, &str) = ("detached", "detached", "true once the shank-ear bond has broken (the ear came off)");

/// What a variable of the table refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// options (String parameter)
    Options,
    /// resolution (String parameter)
    Resolution,
    /// seed (Integer parameter)
    Seed,
    /// max_substeps (Integer parameter)
    MaxSubsteps,
    /// settle (Boolean parameter)
    Settle,
    /// settle_max_time (Real parameter)
    SettleMaxTime,
    /// threads (Integer parameter)
    Threads,
    /// memory_budget_mb (Integer parameter)
    MemoryBudget,
    /// INPUTS[k]
    Input(u8),
    /// REAL_OUTPUTS[k]
    Real(u8),
    /// detached
    Detached,
    /// INT_OUTPUTS[k]
    Int(u8),
    /// broken_bonds_class_k (0-based)
    Class(u8),
    /// dt_used
    DtUsed,
    /// settled_time
    SettledTime,
    /// class_count
    ClassCount,
    /// particle_count
    ParticleCount,
    /// bond_count
    BondCount,
    /// class_names
    ClassNames,
    /// scenario_name
    ScenarioName,
}

#[allow(clippy::too_many_arguments)]
const fn var(
    name: &'static str,
    vr: u32,
    ty: T,
    causality: C,
    variability: V,
    initial: Option<Initial>,
    start: Start,
    unit: Option<&'static str>,
    description: &'static str,
    slot: Slot,
) -> Variable<Slot> {
    Variable { name, vr, ty, causality, variability, initial, start, unit, description, slot }
}

const EX: Option<Initial> = Some(Initial::Exact);
const CA: Option<Initial> = Some(Initial::Calculated);

const fn input(k: usize) -> Variable<Slot> {
    let (name, unit, start, description) = INPUTS[k];
    var(name, 100 + k as u32, T::Real, C::Input, V::Continuous, None, Start::Real(start), unit, description, Slot::Input(k as u8))
}

const fn real(k: usize) -> Variable<Slot> {
    let (name, _, unit, description) = REAL_OUTPUTS[k];
    var(name, 200 + k as u32, T::Real, C::Output, V::Continuous, CA, Start::None, unit, description, Slot::Real(k as u8))
}

const fn int(k: usize) -> Variable<Slot> {
    let (name, _, description) = INT_OUTPUTS[k];
    var(name, 300 + k as u32, T::Integer, C::Output, V::Discrete, CA, Start::None, None, description, Slot::Int(k as u8))
}

macro_rules! class {
    ($n:literal, $vr:literal, $k:literal) => {
        var($n, $vr, T::Integer, C::Output, V::Discrete, CA, Start::None, None,
            "bonds of the k-th bond class (see class_names) broken since the start; 0 for unused slots", Slot::Class($k))
    };
}

/// The variable table: the one source of truth of modelDescription.xml, the documentation
/// and the value-reference dispatch. Sorted by value reference.
pub static VARIABLES: [Variable<Slot>; 74] = [
    var("options", 0, T::String, C::Parameter, V::Fixed, EX, Start::String(""), None,
        "options of the row-unit experiment RU, 'name=value&name=value' (docs/row_unit.md: stalk=flexible|rigid, gap (mm), lead (s), set, pith, ear_restitution); resolution and seed are parameters of their own", Slot::Options),
    var("resolution", 1, T::String, C::Parameter, V::Fixed, EX, Start::String(""), None,
        "plant resolution: coarse or thesis (Table 5.1 particle counts); empty = the experiment's own (coarse)", Slot::Resolution),
    var("seed", 2, T::Integer, C::Parameter, V::Fixed, EX, Start::Integer(-1), None,
        "seed of the bond-strength stream; negative = the experiment's own seed", Slot::Seed),
    var("max_substeps", 3, T::Integer, C::Parameter, V::Fixed, EX, Start::Integer(DEFAULT_MAX_SUBSTEPS), None,
        "largest number of internal sub-steps one fmi2DoStep may take; a longer communication step is refused with fmi2Discard, nothing computed", Slot::MaxSubsteps),
    var("settle", 4, T::Boolean, C::Parameter, V::Fixed, EX, Start::Boolean(true), None,
        "settle the plant in fmi2ExitInitializationMode (the unit standing, until the ear's speed stays below 1e-3 m/s for 20 ms, 5.5; data/row_unit.toml [settling]): fmi2Error with the reason if it does not within the allowed time; false = start from the plant as built", Slot::Settle),
    var("settle_max_time", 5, T::Real, C::Parameter, V::Fixed, EX, Start::Real(0.0), Some("s"),
        "engine time the settling may take before it is an error (settle = true); 0 = data/row_unit.toml [settling] max_time_s (1 s)", Slot::SettleMaxTime),
    var("threads", 7, T::Integer, C::Parameter, V::Fixed, EX, Start::Integer(1), None,
        "threads each fmi2DoStep steps on: 1 = the caller's thread, n > 1 = a pool of n, 0 = one per core; results are bit-identical for every count", Slot::Threads),
    var("memory_budget_mb", 8, T::Integer, C::Parameter, V::Fixed, EX, Start::Integer(0), None,
        "megabytes (1e6 bytes) the row unit's world buffers may take, checked before anything is allocated (over it: fmi2Error naming both figures); 0 = half the machine's physical memory", Slot::MemoryBudget),
    input(0),
    input(1),
    input(2),
    input(3),
    real(0),
    real(1),
    real(2),
    real(3),
    real(4),
    real(5),
    real(6),
    real(7),
    real(8),
    real(9),
    real(10),
    real(11),
    real(12),
    real(13),
    real(14),
    real(15),
    real(16),
    real(17),
    real(18),
    var(DETACHED.0, 250, T::Boolean, C::Output, V::Discrete, CA, Start::None, None, DETACHED.2, Slot::Detached),
    int(0),
    int(1),
    int(2),
    class!("broken_bonds_class_1", 310, 0),
    class!("broken_bonds_class_2", 311, 1),
    class!("broken_bonds_class_3", 312, 2),
    class!("broken_bonds_class_4", 313, 3),
    class!("broken_bonds_class_5", 314, 4),
    class!("broken_bonds_class_6", 315, 5),
    class!("broken_bonds_class_7", 316, 6),
    class!("broken_bonds_class_8", 317, 7),
    class!("broken_bonds_class_9", 318, 8),
    class!("broken_bonds_class_10", 319, 9),
    class!("broken_bonds_class_11", 320, 10),
    class!("broken_bonds_class_12", 321, 11),
    class!("broken_bonds_class_13", 322, 12),
    class!("broken_bonds_class_14", 323, 13),
    class!("broken_bonds_class_15", 324, 14),
    class!("broken_bonds_class_16", 325, 15),
    class!("broken_bonds_class_17", 326, 16),
    class!("broken_bonds_class_18", 327, 17),
    class!("broken_bonds_class_19", 328, 18),
    class!("broken_bonds_class_20", 329, 19),
    class!("broken_bonds_class_21", 330, 20),
    class!("broken_bonds_class_22", 331, 21),
    class!("broken_bonds_class_23", 332, 22),
    class!("broken_bonds_class_24", 333, 23),
    class!("broken_bonds_class_25", 334, 24),
    class!("broken_bonds_class_26", 335, 25),
    class!("broken_bonds_class_27", 336, 26),
    class!("broken_bonds_class_28", 337, 27),
    class!("broken_bonds_class_29", 338, 28),
    class!("broken_bonds_class_30", 339, 29),
    class!("broken_bonds_class_31", 340, 30),
    class!("broken_bonds_class_32", 341, 31),
    var("dt_used", 501, T::Real, C::CalculatedParameter, V::Fixed, CA, Start::None, Some("s"),
        "the internal time step of the row unit (sub-steps are h/n <= dt_used)", Slot::DtUsed),
    var("settled_time", 502, T::Real, C::CalculatedParameter, V::Fixed, CA, Start::None, Some("s"),
        "engine time at which the plant had settled in fmi2ExitInitializationMode; -1 = not settled (settle = false)", Slot::SettledTime),
    var("class_count", 512, T::Integer, C::CalculatedParameter, V::Fixed, CA, Start::None, None,
        "number of bond classes of the plant (only the first 32 are exposed, as broken_bonds_class_1..32)", Slot::ClassCount),
    var("particle_count", 513, T::Integer, C::CalculatedParameter, V::Fixed, CA, Start::None, None,
        "number of particles (spheres, clump members included) of the plant", Slot::ParticleCount),
    var("bond_count", 514, T::Integer, C::CalculatedParameter, V::Fixed, CA, Start::None, None,
        "number of bonds of the plant, intact and broken", Slot::BondCount),
    var("class_names", 524, T::String, C::CalculatedParameter, V::Fixed, CA, Start::None, None,
        "bond classes mapped to broken_bonds_class_1, ... (semicolon separated)", Slot::ClassNames),
    var("scenario_name", 526, T::String, C::CalculatedParameter, V::Fixed, CA, Start::None, None,
        "the experiment specification built (RU?...)", Slot::ScenarioName),
];

const UNITS: &[UnitDef] = &[
    UnitDef { name: "s", base: [0, 0, 1, 0, 0, 0, 0, 0] },
    UnitDef { name: "m", base: [0, 1, 0, 0, 0, 0, 0, 0] },
    UnitDef { name: "m/s", base: [0, 1, -1, 0, 0, 0, 0, 0] },
    UnitDef { name: "N", base: [1, 1, -2, 0, 0, 0, 0, 0] },
    UnitDef { name: "N.m", base: [1, 2, -2, 0, 0, 0, 0, 0] },
    UnitDef { name: "J", base: [1, 2, -2, 0, 0, 0, 0, 0] },
];

/// The input limits of limits.toml: |value| <= max_abs, in INPUTS order.
pub fn limits() -> &'static [f64; 4] {
    static L: OnceLock<[f64; 4]> = OnceLock::new();
    L.get_or_init(|| {
        let t: toml::Table = toml::from_str(LIMITS).expect("fmu/header_row/limits.toml parses (tested)");
        INPUTS.map(|(name, ..)| {
            let v = &t[name]["max_abs"];
            v.as_float().or_else(|| v.as_integer().map(|i| i as f64)).expect("max_abs is a number (tested)")
        })
    })
}

/// Check an input against its limit.
pub fn check_input(k: usize, value: f64) -> Result<(), Failure> {
    let (name, ..) = INPUTS[k];
    let max = limits()[k];
    if !(value.abs() <= max) {
        let unit = if k == 1 || k == 2 { "rpm" } else { "m/s" };
        return Err(Failure::error(format!(
            "{name} = {value} {unit} rejected: beyond the stated limit |{name}| <= {max} {unit} (fmu/header_row/limits.toml; negative values within it are allowed: reversing); the value is not applied"
        )));
    }
    Ok(())
}

// ------------------------------------------------------------------ model state

/// The parameters that define the plant (a change needs a rebuild).
#[derive(Clone, Debug, PartialEq)]
struct Params {
    options: String,
    resolution: String,
    seed: i32,
}

impl Params {
    /// The experiment specification `RU?...`.
    fn spec(&self) -> String {
        let mut parts: Vec<String> = self.options.split('&').filter(|s| !s.is_empty()).map(str::to_string).collect();
        if !self.resolution.is_empty() {
            parts.push(format!("resolution={}", self.resolution));
        }
        if self.seed >= 0 {
            parts.push(format!("seed={}", self.seed));
        }
        if parts.is_empty() {
            "RU".into()
        } else {
            format!("RU?{}", parts.join("&"))
        }
    }
}

/// A built row unit with its slot mapping and the cached outputs.
struct Built {
    params: Params,
    ru: RowUnit,
    /// Index into driver::OUTPUTS of each REAL_OUTPUTS / INT_OUTPUTS entry and of `detached`.
    real_idx: [usize; REAL_OUTPUTS.len()],
    int_idx: [usize; INT_OUTPUTS.len()],
    detached_idx: usize,
    /// Run output index of each class slot.
    classes: [Option<usize>; CLASS_SLOTS],
    class_count: i32,
    /// driver::OUTPUTS values after the last step.
    values: Vec<f64>,
    /// Class counts after the last step.
    class_values: [i32; CLASS_SLOTS],
    /// The inputs the row unit runs at (FMU units).
    applied: [f64; 4],
    /// Engine time when settled, -1 if not.
    settled_time: f64,
    class_names: CString,
    scenario_name: CString,
}

impl Built {
    fn refresh(&mut self) -> Result<(), Failure> {
        self.values = self.ru.outputs();
        for (k, slot) in self.classes.iter().enumerate() {
            self.class_values[k] = match slot {
                Some(i) => to_i32(self.ru.run().output(*i).map_err(|e| Failure::error(format!("output: {e}")))?),
                None => 0,
            };
        }
        Ok(())
    }

    /// Apply input k at `value` (FMU units) unless the unit already runs at it.
    fn apply(&mut self, k: usize, value: f64) -> Result<(), Failure> {
        if self.applied[k].to_bits() == value.to_bits() {
            return Ok(());
        }
        self.ru.set_input(INPUTS[k].0, value).map_err(|e| Failure::error(format!("{}: {e}", INPUTS[k].0)))?;
        self.applied[k] = value;
        Ok(())
    }
}

fn to_i32(x: f64) -> i32 {
    x.round().clamp(i32::MIN as f64, i32::MAX as f64) as i32
}

fn cstring(s: &str) -> CString {
    CString::new(s.replace('\0', "")).unwrap_or_default()
}

/// What a build may use: threads and the memory budget (bytes).
#[derive(Clone, Copy, Debug)]
struct Limits {
    threads: i32,
    memory_budget: usize,
}

fn build(p: &Params, limits: Limits, inputs: &[f64; 4], log: &Logger) -> Result<(Built, Status), Failure> {
    let spec = p.spec();
    log.info(format_args!("building the row unit '{spec}' (the flexible plant takes a while)"));
    let sc = maizedem_lab::load(&spec).map_err(|e| Failure::error(format!("row unit '{spec}': {e}")))?;
    let mut ru = RowUnit::from_scenario_within(&sc, limits.memory_budget).map_err(|e| Failure::error(format!("row unit '{spec}' cannot be built: {e}")))?;
    ru.set_threads(limits.threads as usize).map_err(|e| Failure::error(format!("threads = {}: {e}", limits.threads)))?;
    let find = |lab: &str| {
        driver::OUTPUTS.iter().position(|o| o.0 == lab).ok_or_else(|| Failure::error(format!("internal: the row unit has no output '{lab}'")))
    };
    let mut real_idx = [0; REAL_OUTPUTS.len()];
    for (k, o) in REAL_OUTPUTS.iter().enumerate() {
        real_idx[k] = find(o.1)?;
    }
    let mut int_idx = [0; INT_OUTPUTS.len()];
    for (k, o) in INT_OUTPUTS.iter().enumerate() {
        int_idx[k] = find(o.1)?;
    }
    let detached_idx = find(DETACHED.1)?;
    let mut status = Status::Ok;
    let names: Vec<String> = ru.run().output_names().iter().filter_map(|n| n.strip_prefix("broken_bonds.").map(str::to_string)).collect();
    let mut classes = [None; CLASS_SLOTS];
    for (k, c) in names.iter().take(CLASS_SLOTS).enumerate() {
        classes[k] = ru.run().output_index(&format!("broken_bonds.{c}"));
    }
    if names.len() > CLASS_SLOTS {
        log.warning(format_args!("row unit '{spec}' has {} bond classes; only the first {CLASS_SLOTS} are exposed", names.len()));
        status = Status::Warning;
    }
    let mut b = Built {
        params: p.clone(),
        real_idx,
        int_idx,
        detached_idx,
        classes,
        class_count: names.len() as i32,
        values: Vec::new(),
        class_values: [0; CLASS_SLOTS],
        applied: [f64::NAN; 4],
        settled_time: -1.0,
        class_names: cstring(&names.iter().take(CLASS_SLOTS).cloned().collect::<Vec<_>>().join(";")),
        scenario_name: cstring(sc.name()),
        ru,
    };
    for (k, x) in inputs.iter().enumerate() {
        b.apply(k, *x)?;
    }
    b.refresh()?;
    log.info(format_args!(
        "row unit '{}' built: {} particles, {} bonds, {} bond classes, dt = {:e} s",
        sc.name(),
        b.ru.run().world().particles().len(),
        b.ru.run().world().bonds().len(),
        names.len(),
        b.ru.run().dt()
    ));
    Ok((b, status))
}

/// The MaizeHeaderRow model.
pub struct MaizeHeaderRow {
    p: Params,
    options_c: CString,
    resolution_c: CString,
    max_substeps: i32,
    settle: bool,
    settle_max_time: f64,
    threads: i32,
    memory_budget_mb: i32,
    inputs: [f64; 4],
    built: Option<Built>,
    /// Parameters changed since `built` was made.
    dirty: bool,
}

impl MaizeHeaderRow {
    fn limits(&self) -> Limits {
        let memory_budget = match self.memory_budget_mb {
            0 => maizedem_lab::default_memory_budget(),
            mb => (mb as usize).saturating_mul(1_000_000),
        };
        Limits { threads: self.threads, memory_budget }
    }

    fn rebuild(&mut self, log: &Logger) -> Result<Status, Failure> {
        self.built = None;
        self.dirty = true;
        let (b, s) = build(&self.p, self.limits(), &self.inputs, log)?;
        self.built = Some(b);
        self.dirty = false;
        Ok(s)
    }

    /// The built row unit, rebuilt first in initialization mode if parameters changed.
    fn built(&mut self, mode: Mode, log: &Logger) -> Result<&mut Built, Failure> {
        if self.dirty && mode == Mode::InitializationMode {
            self.rebuild(log)?;
        }
        match self.built.as_mut() {
            Some(b) => Ok(b),
            None => Err(Failure::error(format!("the row unit '{}' is not built (see the earlier error)", self.p.spec()))),
        }
    }
}

const STATE_VERSION: u8 = 1;

/// Settle with data/row_unit.toml [settling], its max time replaced by `max_time` if > 0.
fn settle(ru: &mut RowUnit, max_time: f64) -> maizedem_lab::error::Result<driver::Settled> {
    let d = ru::data()?;
    let n = |k: &str| ru::number(&d, "settling", k);
    let max = if max_time > 0.0 { max_time } else { n("max_time_s")? };
    ru.settle_with(n("ear_speed_limit_m_per_s")?, n("hold_s")?, n("check_interval_s")?, max)
}

impl Model for MaizeHeaderRow {
    type Slot = Slot;

    fn info() -> ModelInfo {
        ModelInfo {
            model_name: "MaizeHeaderRow",
            model_identifier: "MaizeHeaderRow",
            description: "maizedem header row unit (thesis 5.5, chapter 8): one maize plant, its stump in the field support, passing stalk rollers, deck plates, chopping blade and gathering chains driven at the machine's speeds",
            author: "maizedem",
            version: env!("CARGO_PKG_VERSION"),
            license: "MIT OR Apache-2.0",
            generation_tool: concat!("maizedem-fmu-header-row ", env!("CARGO_PKG_VERSION")),
            variable_step: true,
            default_experiment: Some((0.0, 0.01)),
            units: UNITS,
        }
    }

    fn variables() -> &'static [Variable<Slot>] {
        &VARIABLES
    }

    fn guid() -> &'static str {
        static G: OnceLock<String> = OnceLock::new();
        G.get_or_init(maizedem_fmi2::xml::compute_guid::<MaizeHeaderRow>)
    }

    fn new() -> Self {
        MaizeHeaderRow {
            p: Params { options: String::new(), resolution: String::new(), seed: -1 },
            options_c: CString::default(),
            resolution_c: CString::default(),
            max_substeps: DEFAULT_MAX_SUBSTEPS,
            settle: true,
            settle_max_time: 0.0,
            threads: 1,
            memory_budget_mb: 0,
            inputs: INPUTS.map(|i| i.2),
            built: None,
            dirty: true,
        }
    }

    fn enter_initialization(&mut self, log: &Logger) -> Result<Status, Failure> {
        self.rebuild(log)
    }

    fn exit_initialization(&mut self, log: &Logger) -> Result<Status, Failure> {
        let status = if self.dirty || self.built.is_none() { self.rebuild(log)? } else { Status::Ok };
        if self.settle {
            let b = self.built.as_mut().ok_or_else(|| Failure::error("no row unit is built"))?;
            log.info(format_args!("settling the plant (the unit standing) from engine time {} s ...", b.ru.run().time()));
            let s = settle(&mut b.ru, self.settle_max_time).map_err(|e| {
                Failure::error(format!("settle = true: {e}; the instance keeps the unsettled plant (set settle = false to start from the plant as built)"))
            })?;
            b.settled_time = s.time;
            b.refresh()?;
            log.info(format_args!("settled at engine time {} s (ear speed {:e} m/s, at most {:e} m/s over the hold)", s.time, s.ear_speed, s.hold_max));
        }
        Ok(status)
    }

    fn do_step(&mut self, t: f64, h: f64, _log: &Logger) -> Result<(), StepFailure> {
        let max = self.max_substeps;
        let Some(b) = self.built.as_mut() else {
            return Err(StepFailure { failure: Failure::error("no row unit is built"), reached: t });
        };
        let dt = b.ru.run().dt();
        let needed = match b.ru.run().substeps(h) {
            Ok((n, _)) if n <= max as u64 => None,
            Ok((n, _)) => Some(format!("needs {n:e} sub-steps")),
            Err(e) => Some(e.to_string()),
        };
        if let Some(why) = needed {
            return Err(StepFailure {
                failure: Failure::discard(format!(
                    "communicationStepSize = {h:e} s {why} of dt = {dt:e} s, more than max_substeps = {max}; step refused, nothing computed (the FMU stays at t = {t} s; raise max_substeps or use shorter steps)"
                )),
                reached: t,
            });
        }
        let t0 = b.ru.run().time();
        let r = b.ru.advance(h);
        let reached = t + (b.ru.run().time() - t0);
        if let Err(f) = b.refresh() {
            return Err(StepFailure { failure: f, reached });
        }
        r.map_err(|e| StepFailure {
            failure: Failure::discard(format!(
                "the engine failed during the step from t = {t} s: {e}; the run stopped at its last good sub-step, t = {reached} s (fmi2LastSuccessfulTime); roll back with fmi2SetFMUstate or terminate"
            )),
            reached,
        })
    }

    fn get_real(&mut self, slot: Slot, mode: Mode, log: &Logger) -> Result<f64, Failure> {
        match slot {
            Slot::Input(k) => Ok(self.inputs[k as usize]),
            Slot::SettleMaxTime => Ok(self.settle_max_time),
            _ => {
                let b = self.built(mode, log)?;
                match slot {
                    Slot::Real(k) => Ok(b.values[b.real_idx[k as usize]]),
                    Slot::DtUsed => Ok(b.ru.run().dt()),
                    Slot::SettledTime => Ok(b.settled_time),
                    s => Err(Failure::error(format!("internal: {s:?} is not a Real slot"))),
                }
            }
        }
    }

    fn get_integer(&mut self, slot: Slot, mode: Mode, log: &Logger) -> Result<i32, Failure> {
        match slot {
            Slot::Seed => Ok(self.p.seed),
            Slot::MaxSubsteps => Ok(self.max_substeps),
            Slot::Threads => Ok(self.threads),
            Slot::MemoryBudget => Ok(self.memory_budget_mb),
            _ => {
                let b = self.built(mode, log)?;
                match slot {
                    Slot::Int(k) => Ok(to_i32(b.values[b.int_idx[k as usize]])),
                    Slot::Class(k) => Ok(b.class_values[k as usize]),
                    Slot::ClassCount => Ok(b.class_count),
                    Slot::ParticleCount => Ok(b.ru.run().world().particles().len().min(i32::MAX as usize) as i32),
                    Slot::BondCount => Ok(b.ru.run().world().bonds().len().min(i32::MAX as usize) as i32),
                    s => Err(Failure::error(format!("internal: {s:?} is not an Integer slot"))),
                }
            }
        }
    }

    fn get_boolean(&mut self, slot: Slot, mode: Mode, log: &Logger) -> Result<bool, Failure> {
        match slot {
            Slot::Settle => Ok(self.settle),
            Slot::Detached => {
                let b = self.built(mode, log)?;
                Ok(b.values[b.detached_idx] != 0.0)
            }
            s => Err(Failure::error(format!("internal: {s:?} is not a Boolean slot"))),
        }
    }

    fn get_string(&mut self, slot: Slot, mode: Mode, log: &Logger) -> Result<&CStr, Failure> {
        match slot {
            Slot::Options => Ok(&self.options_c),
            Slot::Resolution => Ok(&self.resolution_c),
            Slot::ClassNames | Slot::ScenarioName => {
                let b = self.built(mode, log)?;
                Ok(if slot == Slot::ClassNames { &b.class_names } else { &b.scenario_name })
            }
            s => Err(Failure::error(format!("internal: {s:?} is not a String slot"))),
        }
    }

    fn set_real(&mut self, slot: Slot, value: f64, mode: Mode) -> Result<(), Failure> {
        match slot {
            Slot::Input(k) => {
                let k = k as usize;
                check_input(k, value)?;
                // Passed to a built row unit at once (in initialization mode too).
                if mode != Mode::Instantiated && !self.dirty {
                    if let Some(b) = self.built.as_mut() {
                        b.apply(k, value)?;
                    }
                }
                self.inputs[k] = value;
                Ok(())
            }
            Slot::SettleMaxTime => {
                if !(value >= 0.0) {
                    return Err(Failure::error(format!("settle_max_time = {value} s rejected: it must be >= 0 (0 = data/row_unit.toml's)")));
                }
                self.settle_max_time = value;
                Ok(())
            }
            s => Err(Failure::error(format!("internal: {s:?} is not a settable Real"))),
        }
    }

    fn set_integer(&mut self, slot: Slot, value: i32, _mode: Mode) -> Result<(), Failure> {
        match slot {
            Slot::Seed => {
                self.p.seed = value;
                self.dirty = true;
            }
            Slot::MaxSubsteps => {
                if value < 1 {
                    return Err(Failure::error(format!("max_substeps = {value} rejected: it must be >= 1")));
                }
                self.max_substeps = value;
            }
            Slot::Threads => {
                if value < 0 {
                    return Err(Failure::error(format!("threads = {value} rejected: it must be >= 0 (0 = one per core)")));
                }
                if let Some(b) = self.built.as_mut() {
                    b.ru.set_threads(value as usize).map_err(|e| Failure::error(format!("threads = {value}: {e}")))?;
                }
                self.threads = value;
            }
            Slot::MemoryBudget => {
                if value < 0 {
                    return Err(Failure::error(format!("memory_budget_mb = {value} rejected: it must be >= 0 (0 = half the physical memory)")));
                }
                self.memory_budget_mb = value;
            }
            s => return Err(Failure::error(format!("internal: {s:?} is not a settable Integer"))),
        }
        Ok(())
    }

    fn set_boolean(&mut self, slot: Slot, value: bool, _mode: Mode) -> Result<(), Failure> {
        match slot {
            Slot::Settle => {
                self.settle = value;
                Ok(())
            }
            s => Err(Failure::error(format!("internal: {s:?} is not a settable Boolean"))),
        }
    }

    fn set_string(&mut self, slot: Slot, value: &str, _mode: Mode) -> Result<(), Failure> {
        match slot {
            Slot::Options => {
                for item in value.split('&').filter(|s| !s.is_empty()) {
                    let key = item.split_once('=').map(|(k, _)| k.trim()).ok_or_else(|| {
                        Failure::error(format!("options = '{value}' rejected: '{item}' is not name=value (options are 'name=value&name=value')"))
                    })?;
                    if key == "resolution" || key == "seed" {
                        return Err(Failure::error(format!("options = '{value}' rejected: {key} is a parameter of its own; set the '{key}' variable")));
                    }
                }
                self.p.options = value.to_string();
                self.options_c = cstring(value);
            }
            Slot::Resolution => {
                if !matches!(value, "" | "coarse" | "thesis") {
                    return Err(Failure::error(format!("resolution = '{value}' rejected: it must be coarse, thesis or empty (the experiment's own)")));
                }
                self.p.resolution = value.to_string();
                self.resolution_c = cstring(value);
            }
            s => return Err(Failure::error(format!("internal: {s:?} is not a settable String"))),
        }
        self.dirty = true;
        Ok(())
    }

    fn save_state(&mut self, out: &mut Vec<u8>, _log: &Logger) -> Result<(), Failure> {
        out.push(STATE_VERSION);
        for s in [&self.p.options, &self.p.resolution] {
            out.extend_from_slice(&(s.len() as u32).to_le_bytes());
            out.extend_from_slice(s.as_bytes());
        }
        out.extend_from_slice(&self.p.seed.to_le_bytes());
        out.extend_from_slice(&self.max_substeps.to_le_bytes());
        out.push(self.settle as u8);
        out.extend_from_slice(&self.settle_max_time.to_le_bytes());
        for x in self.inputs {
            out.extend_from_slice(&x.to_le_bytes());
        }
        // A row unit is saved only when it matches the parameters (not dirty).
        match (&self.built, self.dirty) {
            (Some(b), false) => {
                out.push(1);
                out.extend_from_slice(&b.settled_time.to_le_bytes());
                for x in b.applied {
                    out.extend_from_slice(&x.to_le_bytes());
                }
                let snap = b.ru.save_state().map_err(|e| Failure::error(format!("saving the row unit: {e}")))?;
                out.extend_from_slice(&(snap.len() as u64).to_le_bytes());
                out.extend_from_slice(&snap);
            }
            _ => out.push(0),
        }
        Ok(())
    }

    fn load_state(&mut self, bytes: &[u8], log: &Logger) -> Result<(), Failure> {
        let bad = |m: &str| Failure::error(format!("corrupted model state: {m}"));
        let mut p = 0usize;
        let mut take = |n: usize| -> Result<&[u8], Failure> {
            if n > bytes.len() - p {
                return Err(bad("truncated"));
            }
            let s = &bytes[p..p + n];
            p += n;
            Ok(s)
        };
        if take(1)?[0] != STATE_VERSION {
            return Err(bad("unknown layout version"));
        }
        let mut strs = [String::new(), String::new()];
        for s in strs.iter_mut() {
            let n = u32::from_le_bytes(take(4)?.try_into().unwrap()) as usize;
            *s = std::str::from_utf8(take(n)?).map_err(|_| bad("parameter string is not UTF-8"))?.to_string();
        }
        let seed = i32::from_le_bytes(take(4)?.try_into().unwrap());
        let max_substeps = i32::from_le_bytes(take(4)?.try_into().unwrap());
        let settle = match take(1)?[0] {
            0 => false,
            1 => true,
            _ => return Err(bad("bad settle flag")),
        };
        let settle_max_time = f64::from_le_bytes(take(8)?.try_into().unwrap());
        let mut inputs = [0.0; 4];
        for x in inputs.iter_mut() {
            *x = f64::from_le_bytes(take(8)?.try_into().unwrap());
        }
        let run = match take(1)?[0] {
            0 => None,
            1 => {
                let settled_time = f64::from_le_bytes(take(8)?.try_into().unwrap());
                let mut applied = [0.0; 4];
                for x in applied.iter_mut() {
                    *x = f64::from_le_bytes(take(8)?.try_into().unwrap());
                }
                let n = u64::from_le_bytes(take(8)?.try_into().unwrap()) as usize;
                Some((settled_time, applied, take(n)?))
            }
            _ => return Err(bad("bad row-unit flag")),
        };
        if p != bytes.len() {
            return Err(bad("trailing bytes"));
        }
        if max_substeps < 1 || !(settle_max_time >= 0.0 && settle_max_time.is_finite()) || (0..4).any(|k| check_input(k, inputs[k]).is_err()) {
            return Err(bad("value out of range"));
        }
        let [options, resolution] = strs;
        let params = Params { options, resolution, seed };
        if let Some((settled_time, applied, snap)) = run {
            if !settled_time.is_finite() || (0..4).any(|k| check_input(k, applied[k]).is_err()) {
                return Err(bad("value out of range"));
            }
            let reuse = !self.dirty && self.built.as_ref().is_some_and(|b| b.params == params);
            let mut fresh = None;
            if !reuse {
                fresh = Some(build(&params, self.limits(), &applied, log)?.0);
            }
            let b = match fresh.as_mut() {
                Some(b) => b,
                None => self.built.as_mut().unwrap(),
            };
            // On a load error the row unit is unchanged (Run::load_state checks first).
            b.ru.load_state(snap).map_err(|e| Failure::error(format!("cannot restore: cannot load the row unit state: {e}")))?;
            b.applied = applied;
            b.settled_time = settled_time;
            b.refresh()?;
            if let Some(b) = fresh {
                self.built = Some(b);
            }
            self.dirty = false;
        } else {
            self.built = None;
            self.dirty = true;
        }
        self.options_c = cstring(&params.options);
        self.resolution_c = cstring(&params.resolution);
        self.p = params;
        self.max_substeps = max_substeps;
        self.settle = settle;
        self.settle_max_time = settle_max_time;
        self.inputs = inputs;
        Ok(())
    }
}
