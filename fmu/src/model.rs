//! The MaizeLab model: a `maizedem_lab::Run` of one scenario behind the fixed variable table
//! of [`VARIABLES`] (see fmu/README.md for the mapping rules).
//!
//! The variable list of an FMU is static while the scenario is a runtime String parameter,
//! so the scenario's own inputs and probes are mapped, in their order, onto fixed slots
//! `input_1..input_8` and `probe_1..probe_16` (and its bond classes onto
//! `broken_bonds_class_1..32`); the String calculated parameters `input_names`, `probe_names`,
//! `class_names` name the mapping and `checks` gives the analytic answers of verification
//! scenarios as `variable=expected:tolerance;...` (absolute tolerance).
//!
//! With the String parameter `vtk_path` set (a file stem), the model also writes VTK frames for
//! ParaView like `maizedem-run --vtk`: frame k is `<vtk_path>_<k>_particles.vtk` and
//! `<vtk_path>_<k>_bonds.vtk`, k = 0 at fmi2ExitInitializationMode, then one every `vtk_every`
//! fmi2DoSteps. Writing a frame allocates and does file I/O: it is for inspection runs, not
//! real-time co-simulation; with `vtk_path` empty (the default) fmi2DoStep stays allocation-free.

#![allow(clippy::neg_cmp_op_on_partial_ord)] // `!(x <= max)` deliberately also catches NaN

use std::ffi::{CStr, CString};
use std::path::Path;
use std::sync::OnceLock;

use maizedem_lab::spec::Source;
use maizedem_lab::{catalogue, verify, Run, RunSpec};

use crate::fmi2::log::Logger;
use crate::fmi2::spec::{
    Causality as C, Failure, Initial, Mode, Model, ModelInfo, Start, StepFailure, UnitDef, VarType as T,
    Variability as V, Variable,
};
use crate::fmi2::types::Status;

/// Number of input slots (the snapshot keeps which were set in one byte).
pub const INPUT_SLOTS: usize = 8;
/// Number of probe slots (ED has 15 probes).
pub const PROBE_SLOTS: usize = 16;
/// Number of bond-class slots (CB's six internodes and seven nodes have 25 classes).
pub const CLASS_SLOTS: usize = 32;
/// Default scenario.
pub const DEFAULT_SCENARIO: &str = "cantilever";
/// Default bound on sub-steps per communication step.
pub const DEFAULT_MAX_SUBSTEPS: i32 = 10_000_000;

/// Standard outputs exposed as Real outputs: (FMU name, lab output name).
const STD_REAL: [(&str, &str); 8] = [
    ("tool_displacement", "tool_displacement"),
    ("tool_force", "tool_force"),
    ("tool_work", "tool_work"),
    ("kinetic_energy", "kinetic_energy"),
    ("bond_energy", "bond_energy"),
    ("contact_energy", "contact_energy"),
    ("dissipated_energy", "dissipated_energy"),
    ("engine_time", "time"),
];
/// Standard outputs exposed as Integer outputs.
const STD_INT: [(&str, &str); 3] = [("broken_bonds", "broken_bonds"), ("contacts", "contacts"), ("geometry_contacts", "geometry_contacts")];

/// String calculated parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Text {
    /// input_names
    InputNames = 0,
    /// input_units
    InputUnits,
    /// probe_names
    ProbeNames,
    /// probe_units
    ProbeUnits,
    /// class_names
    ClassNames,
    /// checks
    Checks,
    /// scenario_name
    ScenarioName,
}
const N_TEXT: usize = 7;

/// What a variable of the table refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// scenario (String parameter)
    Scenario,
    /// overrides (String parameter)
    Overrides,
    /// seed (Integer parameter)
    Seed,
    /// max_substeps (Integer parameter)
    MaxSubsteps,
    /// dt (Real parameter)
    Dt,
    /// vtk_path (String parameter)
    VtkPath,
    /// vtk_every (Integer parameter)
    VtkEvery,
    /// threads (Integer parameter)
    Threads,
    /// memory_budget_mb (Integer parameter)
    MemoryBudget,
    /// input_k (0-based)
    Input(u8),
    /// STD_REAL[k]
    StdReal(u8),
    /// STD_INT[k]
    StdInt(u8),
    /// broken_bonds_class_k (0-based)
    Class(u8),
    /// probe_k (0-based)
    Probe(u8),
    /// duration (Real calculated parameter)
    Duration,
    /// dt_used (Real calculated parameter)
    DtUsed,
    /// input_count
    InputCount,
    /// probe_count
    ProbeCount,
    /// class_count
    ClassCount,
    /// particle_count
    ParticleCount,
    /// bond_count
    BondCount,
    /// a String calculated parameter
    Text(Text),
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

macro_rules! input {
    ($n:literal, $vr:literal, $k:literal) => {
        var($n, $vr, T::Real, C::Input, V::Continuous, None, Start::Real(0.0), None,
            "k-th input of the scenario (see input_names, input_units); if not set before fmi2ExitInitializationMode the scenario's own start value is used; unused slots are ignored",
            Slot::Input($k))
    };
}
macro_rules! class {
    ($n:literal, $vr:literal, $k:literal) => {
        var($n, $vr, T::Integer, C::Output, V::Discrete, CA, Start::None, None,
            "bonds of the k-th bond class (see class_names) broken since the start; 0 for unused slots", Slot::Class($k))
    };
}
macro_rules! probe {
    ($n:literal, $vr:literal, $k:literal) => {
        var($n, $vr, T::Real, C::Output, V::Continuous, CA, Start::None, None,
            "k-th probe of the scenario (see probe_names, probe_units); 0 for unused slots", Slot::Probe($k))
    };
}

/// The variable table: the one source of truth of modelDescription.xml, the documentation
/// and the value-reference dispatch. Sorted by value reference.
pub static VARIABLES: [Variable<Slot>; 90] = [
    var("scenario", 0, T::String, C::Parameter, V::Fixed, EX, Start::String(DEFAULT_SCENARIO), None,
        "built-in scenario name (cantilever, cantilever_stubby, axial_bar, torsion_bar, tensile_break, hertz_impact, incline, rigid_rotation) or path to a scenario .toml file", Slot::Scenario),
    var("overrides", 1, T::String, C::Parameter, V::Fixed, EX, Start::String(""),
        None, "named parameter overrides 'name=value;name=value' (e.g. bond_class.beam.youngs_modulus=2e9), applied with Scenario::set_parameter", Slot::Overrides),
    var("seed", 2, T::Integer, C::Parameter, V::Fixed, EX, Start::Integer(-1), None,
        "seed of the bond-strength stream; negative = the scenario's own seed", Slot::Seed),
    var("max_substeps", 3, T::Integer, C::Parameter, V::Fixed, EX, Start::Integer(DEFAULT_MAX_SUBSTEPS), None,
        "largest number of internal sub-steps one fmi2DoStep may take; a longer communication step is refused with fmi2Discard", Slot::MaxSubsteps),
    var("dt", 4, T::Real, C::Parameter, V::Fixed, EX, Start::Real(0.0), Some("s"),
        "internal time step; 0 = the scenario's own (numerics.dt, or dt_safety x the stability limit)", Slot::Dt),
    var("vtk_path", 5, T::String, C::Parameter, V::Fixed, EX, Start::String(""), None,
        "file stem of VTK output for ParaView (e.g. /tmp/out/sc; relative to the importer's working directory); frame k writes <vtk_path>_<k>_particles.vtk and <vtk_path>_<k>_bonds.vtk, k = 0 at fmi2ExitInitializationMode, then one every vtk_every fmi2DoSteps; the parent directory is created; an unwritable path gives fmi2Error; empty = no VTK. Writing allocates and does file I/O: for inspection runs, not real-time co-simulation", Slot::VtkPath),
    var("vtk_every", 6, T::Integer, C::Parameter, V::Fixed, EX, Start::Integer(1), None,
        "write a VTK frame every N-th fmi2DoStep (N >= 1; only with vtk_path set)", Slot::VtkEvery),
    var("threads", 7, T::Integer, C::Parameter, V::Fixed, EX, Start::Integer(1), None,
        "threads each fmi2DoStep steps on: 1 = the caller's thread (default: allocation-free, and today faster than two), n > 1 = a pool of n, 0 = one per core; results are bit-identical for every count", Slot::Threads),
    var("memory_budget_mb", 8, T::Integer, C::Parameter, V::Fixed, EX, Start::Integer(0), None,
        "megabytes (1e6 bytes) the scenario's world buffers may take, checked before anything is allocated (over it: fmi2Error naming both figures); 0 = half the machine's physical memory", Slot::MemoryBudget),
    input!("input_1", 100, 0),
    input!("input_2", 101, 1),
    input!("input_3", 102, 2),
    input!("input_4", 103, 3),
    input!("input_5", 104, 4),
    input!("input_6", 105, 5),
    input!("input_7", 106, 6),
    input!("input_8", 107, 7),
    var("tool_displacement", 200, T::Real, C::Output, V::Continuous, CA, Start::None, Some("m"),
        "tool travel along the tool axis since the start", Slot::StdReal(0)),
    var("tool_force", 201, T::Real, C::Output, V::Continuous, CA, Start::None, Some("N"),
        "force resisting the tool along its axis", Slot::StdReal(1)),
    var("tool_work", 202, T::Real, C::Output, V::Continuous, CA, Start::None, Some("J"),
        "work done by the tool on the particles", Slot::StdReal(2)),
    var("kinetic_energy", 203, T::Real, C::Output, V::Continuous, CA, Start::None, Some("J"),
        "kinetic energy of the particles (translation + rotation)", Slot::StdReal(3)),
    var("bond_energy", 204, T::Real, C::Output, V::Continuous, CA, Start::None, Some("J"),
        "elastic strain energy in the intact bonds", Slot::StdReal(4)),
    var("contact_energy", 205, T::Real, C::Output, V::Continuous, CA, Start::None, Some("J"),
        "elastic energy in the contacts", Slot::StdReal(5)),
    var("dissipated_energy", 206, T::Real, C::Output, V::Continuous, CA, Start::None, Some("J"),
        "energy dissipated since the start (damping, friction, plasticity)", Slot::StdReal(6)),
    var("engine_time", 207, T::Real, C::Output, V::Continuous, CA, Start::None, Some("s"),
        "the engine's own clock: simulated time since startTime", Slot::StdReal(7)),
    var("broken_bonds", 300, T::Integer, C::Output, V::Discrete, CA, Start::None, None,
        "bonds broken since the start (all classes)", Slot::StdInt(0)),
    var("contacts", 301, T::Integer, C::Output, V::Discrete, CA, Start::None, None,
        "particle-particle contacts", Slot::StdInt(1)),
    var("geometry_contacts", 302, T::Integer, C::Output, V::Discrete, CA, Start::None, None,
        "particle-geometry contacts", Slot::StdInt(2)),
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
    probe!("probe_1", 400, 0),
    probe!("probe_2", 401, 1),
    probe!("probe_3", 402, 2),
    probe!("probe_4", 403, 3),
    probe!("probe_5", 404, 4),
    probe!("probe_6", 405, 5),
    probe!("probe_7", 406, 6),
    probe!("probe_8", 407, 7),
    probe!("probe_9", 408, 8),
    probe!("probe_10", 409, 9),
    probe!("probe_11", 410, 10),
    probe!("probe_12", 411, 11),
    probe!("probe_13", 412, 12),
    probe!("probe_14", 413, 13),
    probe!("probe_15", 414, 14),
    probe!("probe_16", 415, 15),
    var("duration", 500, T::Real, C::CalculatedParameter, V::Fixed, CA, Start::None, Some("s"),
        "the scenario's suggested run length (the checks hold at this time)", Slot::Duration),
    var("dt_used", 501, T::Real, C::CalculatedParameter, V::Fixed, CA, Start::None, Some("s"),
        "the internal time step actually used (sub-steps are h/n <= dt_used)", Slot::DtUsed),
    var("input_count", 510, T::Integer, C::CalculatedParameter, V::Fixed, CA, Start::None, None,
        "number of inputs of the scenario (only the first 8 are exposed, as input_1..input_8)", Slot::InputCount),
    var("probe_count", 511, T::Integer, C::CalculatedParameter, V::Fixed, CA, Start::None, None,
        "number of probes of the scenario (only the first 16 are exposed, as probe_1..probe_16)", Slot::ProbeCount),
    var("class_count", 512, T::Integer, C::CalculatedParameter, V::Fixed, CA, Start::None, None,
        "number of bond classes of the scenario (only the first 32 are exposed, as broken_bonds_class_1..32)", Slot::ClassCount),
    var("particle_count", 513, T::Integer, C::CalculatedParameter, V::Fixed, CA, Start::None, None,
        "number of particles (spheres, clump members included) of the run: the POINTS count of the VTK files", Slot::ParticleCount),
    var("bond_count", 514, T::Integer, C::CalculatedParameter, V::Fixed, CA, Start::None, None,
        "number of bonds of the run, intact and broken: the LINES count of the VTK bonds file", Slot::BondCount),
    var("input_names", 520, T::String, C::CalculatedParameter, V::Fixed, CA, Start::None, None,
        "names of the scenario inputs mapped to input_1, input_2, ... (semicolon separated)", Slot::Text(Text::InputNames)),
    var("input_units", 521, T::String, C::CalculatedParameter, V::Fixed, CA, Start::None, None,
        "units of input_1, input_2, ... (semicolon separated)", Slot::Text(Text::InputUnits)),
    var("probe_names", 522, T::String, C::CalculatedParameter, V::Fixed, CA, Start::None, None,
        "names of the scenario probes mapped to probe_1, probe_2, ... (semicolon separated)", Slot::Text(Text::ProbeNames)),
    var("probe_units", 523, T::String, C::CalculatedParameter, V::Fixed, CA, Start::None, None,
        "units of probe_1, probe_2, ... (semicolon separated)", Slot::Text(Text::ProbeUnits)),
    var("class_names", 524, T::String, C::CalculatedParameter, V::Fixed, CA, Start::None, None,
        "bond classes mapped to broken_bonds_class_1, ... (semicolon separated)", Slot::Text(Text::ClassNames)),
    var("checks", 525, T::String, C::CalculatedParameter, V::Fixed, CA, Start::None, None,
        "analytic answers at t = duration: 'variable=expected:tolerance;...' (FMU variable names, absolute tolerance)", Slot::Text(Text::Checks)),
    var("scenario_name", 526, T::String, C::CalculatedParameter, V::Fixed, CA, Start::None, None,
        "name of the loaded scenario", Slot::Text(Text::ScenarioName)),
];

const UNITS: &[UnitDef] = &[
    UnitDef { name: "s", base: [0, 0, 1, 0, 0, 0, 0, 0] },
    UnitDef { name: "m", base: [0, 1, 0, 0, 0, 0, 0, 0] },
    UnitDef { name: "N", base: [1, 1, -2, 0, 0, 0, 0, 0] },
    UnitDef { name: "J", base: [1, 2, -2, 0, 0, 0, 0, 0] },
];

// ------------------------------------------------------------------ model state

#[derive(Clone, Debug, PartialEq)]
struct Params {
    scenario: String,
    overrides: String,
    seed: i32,
    max_substeps: i32,
    dt: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params { scenario: DEFAULT_SCENARIO.into(), overrides: String::new(), seed: -1, max_substeps: DEFAULT_MAX_SUBSTEPS, dt: 0.0 }
    }
}

/// A built scenario with its slot mapping.
struct Built {
    params: Params,
    run: Run,
    n_inputs: usize,
    std_real: [Option<usize>; STD_REAL.len()],
    std_int: [Option<usize>; STD_INT.len()],
    classes: [Option<usize>; CLASS_SLOTS],
    probes: [Option<usize>; PROBE_SLOTS],
    duration: f64,
    counts: [i32; 3],
    texts: [CString; N_TEXT],
}

/// The MaizeLab model.
pub struct MaizeLab {
    p: Params,
    scenario_c: CString,
    overrides_c: CString,
    inputs: [f64; INPUT_SLOTS],
    input_set: [bool; INPUT_SLOTS],
    built: Option<Built>,
    /// Parameters changed since `built` was made.
    dirty: bool,
    /// VTK output (not part of `Params`: it does not change the run).
    vtk: Vtk,
    vtk_path_c: CString,
    /// Threads a step runs on (not part of `Params`: it does not change the run).
    threads: i32,
    /// Memory budget of a build (MB; 0 = the default; not part of `Params` either).
    memory_budget_mb: i32,
}

/// VTK output settings and progress.
#[derive(Clone, Debug, PartialEq)]
struct Vtk {
    /// File stem; empty = no VTK.
    path: String,
    /// A frame every `every`-th fmi2DoStep (>= 1).
    every: i32,
    /// fmi2DoSteps since fmi2ExitInitializationMode (frame k is written after step k * every).
    steps: u64,
}

impl Default for Vtk {
    fn default() -> Self {
        Vtk { path: String::new(), every: 1, steps: 0 }
    }
}

/// Write VTK frame `k` of `run` as `<stem>_<k>_particles.vtk` and `<stem>_<k>_bonds.vtk`,
/// creating the parent directory if missing. Allocates and does file I/O (only called with
/// vtk_path set); errors name the path and are fmi2Error.
fn write_vtk_frame(run: &Run, stem: &str, k: u64) -> Result<(), Failure> {
    let frame = format!("{stem}_{k}");
    let path = Path::new(&frame);
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| {
            Failure::error(format!("vtk_path = '{stem}': cannot create the directory '{}' for VTK frame {k}: {e}", dir.display()))
        })?;
    }
    run.write_vtk(path).map_err(|e| {
        Failure::error(format!("vtk_path = '{stem}': cannot write VTK frame {k} ({frame}_particles.vtk, {frame}_bonds.vtk): {e}"))
    })
}

fn cstring(s: &str) -> CString {
    CString::new(s.replace('\0', "")).unwrap_or_default()
}

fn core_failure(what: &str, e: impl std::fmt::Display) -> Failure {
    Failure::error(format!("{what}: {e}"))
}

/// The lab's run specification of these parameters (the override grammar is the lab's).
fn run_spec(p: &Params) -> Result<RunSpec, Failure> {
    let overrides = RunSpec::parse_overrides(&p.overrides).map_err(|e| core_failure("overrides", e))?;
    Ok(RunSpec {
        source: Source::Name(p.scenario.clone()),
        overrides,
        seed: (p.seed >= 0).then_some(p.seed as u64),
        dt: (p.dt > 0.0).then_some(p.dt),
    })
}

/// What a build may use: threads and the memory budget (bytes).
#[derive(Clone, Copy, Debug)]
struct Limits {
    threads: i32,
    memory_budget: usize,
}

fn build(p: &Params, limits: Limits, inputs: &mut [f64; INPUT_SLOTS], set: &[bool; INPUT_SLOTS], log: &Logger) -> Result<(Built, Status), Failure> {
    let sc = run_spec(p)?.scenario().map_err(|e| core_failure(&format!("scenario '{}'", p.scenario), e))?;
    let name = sc.name().to_string();
    let mut status = Status::Ok;
    let checks = match verify::checks(&sc) {
        Ok(c) => c,
        Err(e) => {
            log.warning(format_args!("scenario '{name}': analytic checks unavailable: {e}"));
            status = Status::Warning;
            Vec::new()
        }
    };
    let mut run = Run::build_within(&sc, limits.memory_budget).map_err(|e| core_failure(&format!("scenario '{name}' cannot be built"), e))?;
    run.set_threads(limits.threads as usize).map_err(|e| core_failure(&format!("threads = {}", limits.threads), e))?;

    let in_specs = sc.inputs();
    let outs = sc.outputs();
    let n_inputs = in_specs.len().min(INPUT_SLOTS);
    for (i, spec) in in_specs.iter().take(INPUT_SLOTS).enumerate() {
        if set[i] {
            run.set_input(i, inputs[i]).map_err(|e| core_failure(&format!("input_{} ({})", i + 1, spec.name), e))?;
        } else {
            // The run starts with the scenario's own start value.
            inputs[i] = run.input(i).unwrap_or(spec.start);
        }
    }
    let mut std_real = [None; STD_REAL.len()];
    for (k, (_, lab)) in STD_REAL.iter().enumerate() {
        std_real[k] = run.output_index(lab);
    }
    let mut std_int = [None; STD_INT.len()];
    for (k, (_, lab)) in STD_INT.iter().enumerate() {
        std_int[k] = run.output_index(lab);
    }
    let standard = |n: &str| STD_REAL.iter().chain(STD_INT.iter()).any(|(_, lab)| *lab == n) || matches!(n, "time" | "broken_bonds");
    let mut class_names = Vec::new();
    let mut probe_names = Vec::new();
    let mut probe_units = Vec::new();
    let mut classes = [None; CLASS_SLOTS];
    let mut probes = [None; PROBE_SLOTS];
    for o in &outs {
        if let Some(c) = o.name.strip_prefix("broken_bonds.") {
            if class_names.len() < CLASS_SLOTS {
                classes[class_names.len()] = run.output_index(&o.name);
            }
            class_names.push(c.to_string());
        } else if !standard(&o.name) {
            if probe_names.len() < PROBE_SLOTS {
                probes[probe_names.len()] = run.output_index(&o.name);
                probe_units.push(o.unit.clone());
            }
            probe_names.push(o.name.clone());
        }
    }
    for (what, n, slots) in [("inputs", in_specs.len(), INPUT_SLOTS), ("probes", probe_names.len(), PROBE_SLOTS), ("bond classes", class_names.len(), CLASS_SLOTS)] {
        if n > slots {
            log.warning(format_args!("scenario '{name}' has {n} {what}; only the first {slots} are exposed"));
            status = Status::Warning;
        }
    }
    let fmu_name = |lab: &str| -> String {
        if let Some((f, _)) = STD_REAL.iter().chain(STD_INT.iter()).find(|(_, l)| *l == lab) {
            return f.to_string();
        }
        if let Some(c) = lab.strip_prefix("broken_bonds.") {
            if let Some(k) = class_names.iter().take(CLASS_SLOTS).position(|x| x == c) {
                return format!("broken_bonds_class_{}", k + 1);
            }
        }
        if let Some(k) = probe_names.iter().take(PROBE_SLOTS).position(|x| x == lab) {
            return format!("probe_{}", k + 1);
        }
        format!("lab:{lab}")
    };
    let checks_text: Vec<String> = checks
        .iter()
        .map(|c| {
            let tol = if c.absolute { c.tolerance } else { c.tolerance * c.expected.abs() };
            format!("{}={:e}:{:e}", fmu_name(&c.output), c.expected, tol)
        })
        .collect();
    let texts = [
        cstring(&in_specs.iter().take(INPUT_SLOTS).map(|s| s.name.as_str()).collect::<Vec<_>>().join(";")),
        cstring(&in_specs.iter().take(INPUT_SLOTS).map(|s| s.unit.as_str()).collect::<Vec<_>>().join(";")),
        cstring(&probe_names.iter().take(PROBE_SLOTS).cloned().collect::<Vec<_>>().join(";")),
        cstring(&probe_units.join(";")),
        cstring(&class_names.iter().take(CLASS_SLOTS).cloned().collect::<Vec<_>>().join(";")),
        cstring(&checks_text.join(";")),
        cstring(&name),
    ];
    log.info(format_args!(
        "scenario '{name}' built: dt = {:e} s, {} inputs, {} probes, {} bond classes, duration {} s",
        run.dt(),
        in_specs.len(),
        probe_names.len(),
        class_names.len(),
        sc.duration()
    ));
    let built = Built {
        params: p.clone(),
        counts: [in_specs.len() as i32, probe_names.len() as i32, class_names.len() as i32],
        run,
        n_inputs,
        std_real,
        std_int,
        classes,
        probes,
        duration: sc.duration(),
        texts,
    };
    Ok((built, status))
}

impl MaizeLab {
    fn rebuild(&mut self, log: &Logger) -> Result<Status, Failure> {
        self.built = None;
        self.dirty = true;
        let (b, s) = build(&self.p, self.limits(), &mut self.inputs, &self.input_set, log)?;
        self.built = Some(b);
        self.dirty = false;
        Ok(s)
    }

    /// Threads and memory budget of the next build.
    fn limits(&self) -> Limits {
        let memory_budget = match self.memory_budget_mb {
            0 => maizedem_lab::default_memory_budget(),
            mb => (mb as usize).saturating_mul(1_000_000),
        };
        Limits { threads: self.threads, memory_budget }
    }

    /// The built run, rebuilt first in initialization mode if parameters changed.
    fn built(&mut self, mode: Mode, log: &Logger) -> Result<&mut Built, Failure> {
        if self.dirty && mode == Mode::InitializationMode {
            self.rebuild(log)?;
        }
        match self.built.as_mut() {
            Some(b) => Ok(b),
            None => Err(Failure::error(format!("scenario '{}' is not built (see the earlier error)", self.p.scenario))),
        }
    }

    fn output(b: &Built, idx: Option<usize>) -> Result<f64, Failure> {
        match idx {
            Some(i) => b.run.output(i).map_err(|e| core_failure("output", e)),
            None => Ok(0.0),
        }
    }
}

fn to_i32(x: f64) -> i32 {
    x.round().clamp(i32::MIN as f64, i32::MAX as f64) as i32
}

impl Model for MaizeLab {
    type Slot = Slot;

    fn info() -> ModelInfo {
        static STOP: OnceLock<Option<f64>> = OnceLock::new();
        let stop = *STOP.get_or_init(|| catalogue::builtin(DEFAULT_SCENARIO).ok().map(|s| s.duration()));
        ModelInfo {
            model_name: "MaizeLab",
            model_identifier: "MaizeLab",
            description: "maizedem virtual laboratory: one DEM scenario (a built-in verification case or a scenario file) of maize stalks, bonds and tools as a Co-Simulation slave",
            author: "maizedem",
            version: env!("CARGO_PKG_VERSION"),
            license: "MIT OR Apache-2.0",
            generation_tool: concat!("maizedem-fmu ", env!("CARGO_PKG_VERSION")),
            variable_step: true,
            default_experiment: stop.map(|d| (0.0, d)),
            units: UNITS,
        }
    }

    fn variables() -> &'static [Variable<Slot>] {
        &VARIABLES
    }

    fn guid() -> &'static str {
        static G: OnceLock<String> = OnceLock::new();
        G.get_or_init(crate::fmi2::xml::compute_guid::<MaizeLab>)
    }

    fn new() -> Self {
        let p = Params::default();
        MaizeLab {
            scenario_c: cstring(&p.scenario),
            overrides_c: cstring(&p.overrides),
            p,
            inputs: [0.0; INPUT_SLOTS],
            input_set: [false; INPUT_SLOTS],
            built: None,
            dirty: true,
            vtk: Vtk::default(),
            vtk_path_c: CString::default(),
            threads: 1,
            memory_budget_mb: 0,
        }
    }

    fn enter_initialization(&mut self, log: &Logger) -> Result<Status, Failure> {
        self.rebuild(log)
    }

    fn exit_initialization(&mut self, log: &Logger) -> Result<Status, Failure> {
        let status = if self.dirty || self.built.is_none() { self.rebuild(log)? } else { Status::Ok };
        self.vtk.steps = 0;
        if !self.vtk.path.is_empty() {
            let b = self.built.as_ref().ok_or_else(|| Failure::error("no scenario is built"))?;
            write_vtk_frame(&b.run, &self.vtk.path, 0)?;
            log.info(format_args!(
                "VTK frame 0 written to {}_0_particles.vtk and {}_0_bonds.vtk; then one frame every {} fmi2DoStep(s) (VTK writing allocates and does file I/O)",
                self.vtk.path, self.vtk.path, self.vtk.every
            ));
        }
        Ok(status)
    }

    fn do_step(&mut self, t: f64, h: f64, log: &Logger) -> Result<(), StepFailure> {
        let max = self.p.max_substeps;
        let Some(b) = self.built.as_mut() else {
            return Err(StepFailure { failure: Failure::error("no scenario is built"), reached: t });
        };
        let dt = b.run.dt();
        let needed = match b.run.substeps(h) {
            Ok((n, _)) if n <= max as u64 => None,
            Ok((n, _)) => Some(format!("needs {n:e} sub-steps")),
            Err(e) => Some(e.to_string()),
        };
        if let Some(why) = needed {
            return Err(StepFailure {
                failure: Failure::discard(format!(
                    "communicationStepSize = {h:e} s {why} of dt = {dt:e} s, more than max_substeps = {max}; step refused, nothing computed (the FMU stays at t = {t} s; roll back with fmi2SetFMUstate and use shorter steps)"
                )),
                reached: t,
            });
        }
        let t0 = b.run.time();
        match b.run.advance(h) {
            Ok(()) => {
                self.vtk.steps += 1;
                // Nothing below runs (nor allocates) with vtk_path empty.
                let every = self.vtk.every as u64;
                if !self.vtk.path.is_empty() && self.vtk.steps.is_multiple_of(every) {
                    let k = self.vtk.steps / every;
                    if let Err(f) = write_vtk_frame(&b.run, &self.vtk.path, k) {
                        let reached = t + (b.run.time() - t0);
                        return Err(StepFailure {
                            failure: Failure::error(format!(
                                "{}; the step itself was computed (the engine is at t = {reached} s); roll back with fmi2SetFMUstate or reset",
                                f.message
                            )),
                            reached,
                        });
                    }
                    log.info(format_args!("VTK frame {k} written ({}_{k}_particles.vtk, {}_{k}_bonds.vtk)", self.vtk.path, self.vtk.path));
                }
                Ok(())
            }
            Err(e) => {
                let reached = t + (b.run.time() - t0);
                Err(StepFailure {
                    failure: Failure::discard(format!(
                        "the engine failed during the step from t = {t} s: {e}; the run stopped at its last good sub-step, t = {reached} s (fmi2LastSuccessfulTime); roll back with fmi2SetFMUstate or terminate"
                    )),
                    reached,
                })
            }
        }
    }

    fn get_real(&mut self, slot: Slot, mode: Mode, log: &Logger) -> Result<f64, Failure> {
        match slot {
            Slot::Dt => Ok(self.p.dt),
            Slot::Input(k) => {
                if mode == Mode::InitializationMode {
                    self.built(mode, log)?;
                }
                Ok(self.inputs[k as usize])
            }
            _ => {
                let b = self.built(mode, log)?;
                match slot {
                    Slot::StdReal(k) => Self::output(b, b.std_real[k as usize]),
                    Slot::Probe(k) => Self::output(b, b.probes[k as usize]),
                    Slot::Duration => Ok(b.duration),
                    Slot::DtUsed => Ok(b.run.dt()),
                    s => Err(Failure::error(format!("internal: {s:?} is not a Real slot"))),
                }
            }
        }
    }

    fn get_integer(&mut self, slot: Slot, mode: Mode, log: &Logger) -> Result<i32, Failure> {
        match slot {
            Slot::Seed => Ok(self.p.seed),
            Slot::MaxSubsteps => Ok(self.p.max_substeps),
            Slot::VtkEvery => Ok(self.vtk.every),
            Slot::Threads => Ok(self.threads),
            Slot::MemoryBudget => Ok(self.memory_budget_mb),
            _ => {
                let b = self.built(mode, log)?;
                match slot {
                    Slot::StdInt(k) => Self::output(b, b.std_int[k as usize]).map(to_i32),
                    Slot::Class(k) => Self::output(b, b.classes[k as usize]).map(to_i32),
                    Slot::InputCount => Ok(b.counts[0]),
                    Slot::ProbeCount => Ok(b.counts[1]),
                    Slot::ClassCount => Ok(b.counts[2]),
                    Slot::ParticleCount => Ok(b.run.world().particles().len().min(i32::MAX as usize) as i32),
                    Slot::BondCount => Ok(b.run.world().bonds().len().min(i32::MAX as usize) as i32),
                    s => Err(Failure::error(format!("internal: {s:?} is not an Integer slot"))),
                }
            }
        }
    }

    fn get_boolean(&mut self, slot: Slot, _mode: Mode, _log: &Logger) -> Result<bool, Failure> {
        Err(Failure::error(format!("internal: {slot:?} is not a Boolean slot")))
    }

    fn get_string(&mut self, slot: Slot, mode: Mode, log: &Logger) -> Result<&CStr, Failure> {
        match slot {
            Slot::Scenario => Ok(&self.scenario_c),
            Slot::Overrides => Ok(&self.overrides_c),
            Slot::VtkPath => Ok(&self.vtk_path_c),
            Slot::Text(t) => {
                let b = self.built(mode, log)?;
                Ok(&b.texts[t as usize])
            }
            s => Err(Failure::error(format!("internal: {s:?} is not a String slot"))),
        }
    }

    fn set_real(&mut self, slot: Slot, value: f64, mode: Mode) -> Result<(), Failure> {
        match slot {
            Slot::Dt => {
                if value < 0.0 {
                    return Err(Failure::error(format!("dt = {value} s rejected: it must be >= 0 (0 = the scenario's own)")));
                }
                self.p.dt = value;
                self.dirty = true;
                Ok(())
            }
            Slot::Input(k) => {
                let k = k as usize;
                self.inputs[k] = value;
                self.input_set[k] = true;
                // Passed to a built run at once (in initialization mode too); a value equal to the
                // current one is not re-applied (a master may set every input at every step).
                if mode != Mode::Instantiated && !self.dirty {
                    if let Some(b) = self.built.as_mut() {
                        if k < b.n_inputs && b.run.input(k).map(f64::to_bits).ok() != Some(value.to_bits()) {
                            b.run.set_input(k, value).map_err(|e| core_failure(&format!("input_{}", k + 1), e))?;
                        }
                    }
                }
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
                Ok(())
            }
            Slot::MaxSubsteps => {
                if value < 1 {
                    return Err(Failure::error(format!("max_substeps = {value} rejected: it must be >= 1")));
                }
                self.p.max_substeps = value;
                Ok(())
            }
            Slot::VtkEvery => {
                if value < 1 {
                    return Err(Failure::error(format!(
                        "vtk_every = {value} rejected: it must be >= 1 (a VTK frame every N-th fmi2DoStep; leave vtk_path empty for no VTK)"
                    )));
                }
                self.vtk.every = value;
                Ok(())
            }
            Slot::Threads => {
                if value < 0 {
                    return Err(Failure::error(format!("threads = {value} rejected: it must be >= 0 (0 = one per core)")));
                }
                // Not a run parameter: no rebuild; a built run switches at once.
                if let Some(b) = self.built.as_mut() {
                    b.run.set_threads(value as usize).map_err(|e| core_failure(&format!("threads = {value}"), e))?;
                }
                self.threads = value;
                Ok(())
            }
            Slot::MemoryBudget => {
                if value < 0 {
                    return Err(Failure::error(format!("memory_budget_mb = {value} rejected: it must be >= 0 (0 = half the physical memory)")));
                }
                // Applies to the next build (a built run keeps what it has).
                self.memory_budget_mb = value;
                Ok(())
            }
            s => Err(Failure::error(format!("internal: {s:?} is not a settable Integer"))),
        }
    }

    fn set_boolean(&mut self, slot: Slot, _value: bool, _mode: Mode) -> Result<(), Failure> {
        Err(Failure::error(format!("internal: {slot:?} is not a settable Boolean")))
    }

    fn set_string(&mut self, slot: Slot, value: &str, _mode: Mode) -> Result<(), Failure> {
        match slot {
            Slot::Scenario => {
                if value.trim().is_empty() {
                    return Err(Failure::error("scenario = '' rejected: give a built-in name or a file path"));
                }
                self.p.scenario = value.to_string();
                self.scenario_c = cstring(value);
            }
            Slot::Overrides => {
                RunSpec::parse_overrides(value).map_err(|e| core_failure("overrides", e))?;
                self.p.overrides = value.to_string();
                self.overrides_c = cstring(value);
            }
            Slot::VtkPath => {
                // Not a run parameter: no rebuild.
                self.vtk.path = value.to_string();
                self.vtk_path_c = cstring(value);
                return Ok(());
            }
            s => return Err(Failure::error(format!("internal: {s:?} is not a settable String"))),
        }
        self.dirty = true;
        Ok(())
    }

    fn save_state(&mut self, out: &mut Vec<u8>, _log: &Logger) -> Result<(), Failure> {
        out.push(2); // layout version (2: with the VTK settings)
        for s in [&self.p.scenario, &self.p.overrides] {
            out.extend_from_slice(&(s.len() as u32).to_le_bytes());
            out.extend_from_slice(s.as_bytes());
        }
        out.extend_from_slice(&self.p.seed.to_le_bytes());
        out.extend_from_slice(&self.p.max_substeps.to_le_bytes());
        out.extend_from_slice(&self.p.dt.to_le_bytes());
        for x in &self.inputs {
            out.extend_from_slice(&x.to_le_bytes());
        }
        let mask = self.input_set.iter().enumerate().fold(0u8, |m, (i, s)| m | ((*s as u8) << i));
        out.push(mask);
        out.extend_from_slice(&(self.vtk.path.len() as u32).to_le_bytes());
        out.extend_from_slice(self.vtk.path.as_bytes());
        out.extend_from_slice(&self.vtk.every.to_le_bytes());
        out.extend_from_slice(&self.vtk.steps.to_le_bytes());
        // A run is saved only when it matches the parameters (not dirty).
        match (&self.built, self.dirty) {
            (Some(b), false) => {
                out.push(1);
                let n = b.run.state_size();
                out.extend_from_slice(&(n as u64).to_le_bytes());
                let at = out.len();
                out.resize(at + n, 0);
                let w = b.run.save_state(&mut out[at..]).map_err(|e| core_failure("saving the run", e))?;
                out.truncate(at + w);
                out[at - 8..at].copy_from_slice(&(w as u64).to_le_bytes());
            }
            _ => out.push(0),
        }
        Ok(())
    }

    fn load_state(&mut self, bytes: &[u8], log: &Logger) -> Result<(), Failure> {
        let bad = |m: &str| Failure::error(format!("corrupted model state: {m}"));
        let mut p = 0usize;
        let mut take = |n: usize| -> Result<&[u8], Failure> {
            // n comes from the bytes: compare it with what is left (p + n could wrap).
            if n > bytes.len() - p {
                return Err(bad("truncated"));
            }
            let s = &bytes[p..p + n];
            p += n;
            Ok(s)
        };
        if take(1)?[0] != 2 {
            return Err(bad("unknown layout version"));
        }
        let mut strs = [String::new(), String::new()];
        for s in strs.iter_mut() {
            let n = u32::from_le_bytes(take(4)?.try_into().unwrap()) as usize;
            *s = std::str::from_utf8(take(n)?).map_err(|_| bad("parameter string is not UTF-8"))?.to_string();
        }
        let seed = i32::from_le_bytes(take(4)?.try_into().unwrap());
        let max_substeps = i32::from_le_bytes(take(4)?.try_into().unwrap());
        let dt = f64::from_le_bytes(take(8)?.try_into().unwrap());
        let mut inputs = [0.0; INPUT_SLOTS];
        for x in inputs.iter_mut() {
            *x = f64::from_le_bytes(take(8)?.try_into().unwrap());
        }
        let mask = take(1)?[0];
        let mut input_set = [false; INPUT_SLOTS];
        for (i, s) in input_set.iter_mut().enumerate() {
            *s = mask & (1 << i) != 0;
        }
        let n = u32::from_le_bytes(take(4)?.try_into().unwrap()) as usize;
        let vtk_path = std::str::from_utf8(take(n)?).map_err(|_| bad("vtk_path is not UTF-8"))?.to_string();
        let vtk_every = i32::from_le_bytes(take(4)?.try_into().unwrap());
        let vtk_steps = u64::from_le_bytes(take(8)?.try_into().unwrap());
        let has_run = take(1)?[0];
        let run_bytes = match has_run {
            0 => None,
            1 => {
                let n = u64::from_le_bytes(take(8)?.try_into().unwrap()) as usize;
                Some(take(n)?)
            }
            _ => return Err(bad("bad run flag")),
        };
        if p != bytes.len() {
            return Err(bad("trailing bytes"));
        }
        if max_substeps < 1 || vtk_every < 1 || !(dt >= 0.0 && dt.is_finite()) || inputs.iter().any(|x| !x.is_finite()) {
            return Err(bad("parameter out of range"));
        }
        let [scenario, overrides] = strs;
        let params = Params { scenario, overrides, seed, max_substeps, dt };
        let mut new_built = None;
        if let Some(rb) = run_bytes {
            let reuse = !self.dirty && self.built.as_ref().is_some_and(|b| b.params == params);
            if reuse {
                let b = self.built.as_mut().unwrap();
                // The run state carries the run's input values too.
                b.run.load_state(rb).map_err(|e| core_failure("cannot load the run state", e))?;
            } else {
                let mut ins = inputs;
                let (mut b, _) = build(&params, self.limits(), &mut ins, &input_set, log)?;
                b.run.load_state(rb).map_err(|e| core_failure("cannot load the run state", e))?;
                new_built = Some(b);
            }
        }
        match (run_bytes.is_some(), new_built) {
            (true, Some(b)) => self.built = Some(b),
            (true, None) => {} // reused
            (false, _) => self.built = None,
        }
        self.dirty = run_bytes.is_none();
        self.scenario_c = cstring(&params.scenario);
        self.overrides_c = cstring(&params.overrides);
        self.p = params;
        self.inputs = inputs;
        self.input_set = input_set;
        self.vtk_path_c = cstring(&vtk_path);
        self.vtk = Vtk { path: vtk_path, every: vtk_every, steps: vtk_steps };
        Ok(())
    }
}
