//! Scenario files: a TOML description of a world (materials, bond classes, bodies,
//! geometry and its motion), of what a master drives (inputs) and of what is reported
//! (outputs), plus the analytic answers of verification cases. docs/scenarios.md
//! describes every field with its unit.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use crate::error::{LabError, Result};
use crate::run::Run;

// ------------------------------------------------------------------ file format

/// The whole file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Name, description, duration, tool.
    pub scenario: Meta,
    /// Time step, integrator, gravity, ...
    #[serde(default)]
    pub numerics: Numerics,
    /// Capacities (derived when absent).
    #[serde(default)]
    pub capacity: CapacityDef,
    /// Materials.
    #[serde(default, rename = "material")]
    pub materials: Vec<MaterialDef>,
    /// Material-pair properties.
    #[serde(default, rename = "interaction")]
    pub interactions: Vec<InteractionDef>,
    /// Bond classes.
    #[serde(default, rename = "bond_class")]
    pub bond_classes: Vec<BondClassDef>,
    /// Single spheres.
    #[serde(default, rename = "sphere")]
    pub spheres: Vec<SphereDef>,
    /// Straight chains of spheres (bonded neighbour to neighbour when a class is given).
    #[serde(default, rename = "chain")]
    pub chains: Vec<ChainDef>,
    /// Rigid clumps.
    #[serde(default, rename = "clump")]
    pub clumps: Vec<ClumpDef>,
    /// Bond formation by contact radii and explicit bonds.
    #[serde(default)]
    pub bonds: BondsDef,
    /// Geometry bodies with their shapes.
    #[serde(default, rename = "geometry")]
    pub geometry: Vec<GeometryDef>,
    /// Constant external loads on particles.
    #[serde(default, rename = "load")]
    pub loads: Vec<LoadDef>,
    /// Chains moved kinematically as one rigid body on a prescribed rotation.
    #[serde(default, rename = "rigid_drive")]
    pub rigid_drives: Vec<RigidDriveDef>,
    /// What the master drives.
    #[serde(default, rename = "input")]
    pub inputs: Vec<InputDef>,
    /// Scenario probes (reported after the standard outputs).
    #[serde(default, rename = "output")]
    pub outputs: Vec<OutputDef>,
    /// Analytic answers of verification cases.
    #[serde(default, rename = "check")]
    pub checks: Vec<CheckDef>,
}

/// `[scenario]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Meta {
    /// Short name.
    pub name: String,
    /// What it is.
    #[serde(default)]
    pub description: String,
    /// Suggested run length (s).
    pub duration: f64,
    /// Geometry body that is the "tool" of the experiment (tool_* outputs).
    #[serde(default)]
    pub tool: Option<String>,
    /// Unit direction of tool travel: tool_displacement is measured along it and
    /// tool_force is the resisting force along it.
    #[serde(default)]
    pub tool_axis: Option<[f64; 3]>,
}

/// `[numerics]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Numerics {
    /// Time step (s); 0 = `dt_safety` × the stability limit.
    #[serde(default)]
    pub dt: f64,
    /// Fraction of the stability limit used when dt = 0.
    #[serde(default = "default_safety")]
    pub dt_safety: f64,
    /// "symplectic_euler" (default) or "explicit_euler".
    #[serde(default = "default_integrator")]
    pub integrator: String,
    /// Gravity (m/s²).
    #[serde(default)]
    pub gravity: [f64; 3],
    /// Density (mass) scaling factor ≥ 1.
    #[serde(default = "one")]
    pub density_scale: f64,
    /// Verlet skin (m); 0 = half the smallest radius.
    #[serde(default)]
    pub skin: f64,
    /// Seed of the bond-strength stream.
    #[serde(default)]
    pub seed: u64,
    /// How clump impacts are damped: "spheres" (default; E.6 per member contact, as EDEM) or
    /// "body" (the clump's restitution as one body, core `ClumpRestitution::Body`).
    #[serde(default = "default_clump_restitution")]
    pub clump_restitution: String,
    /// How a sphere's contacts with a mesh's triangles count: "merged" (default; a touch
    /// shared by triangles of one body counts once) or "per_triangle" (each triangle on its
    /// own, the engine before 2026-12-19; core `MeshContacts`).
    #[serde(default = "default_mesh_contacts")]
    pub mesh_contacts: String,
}

fn default_mesh_contacts() -> String {
    "merged".into()
}

fn default_clump_restitution() -> String {
    "spheres".into()
}

fn default_safety() -> f64 {
    0.5
}
fn default_integrator() -> String {
    "symplectic_euler".into()
}
fn one() -> f64 {
    1.0
}

impl Default for Numerics {
    fn default() -> Self {
        Numerics {
            dt: 0.0,
            dt_safety: 0.5,
            integrator: default_integrator(),
            gravity: [0.0; 3],
            density_scale: 1.0,
            skin: 0.0,
            seed: 0,
            clump_restitution: default_clump_restitution(),
            mesh_contacts: default_mesh_contacts(),
        }
    }
}

/// `[capacity]`: every field optional; missing ones are derived from the scenario.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CapacityDef {
    /// Particle–particle contact candidates.
    pub contacts: Option<usize>,
    /// Particle–geometry contact candidates.
    pub geometry_contacts: Option<usize>,
    /// Bonds.
    pub bonds: Option<usize>,
}

/// `[[material]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialDef {
    /// Name used by bodies and interactions.
    pub name: String,
    /// Young's modulus E (Pa).
    pub youngs_modulus: f64,
    /// Poisson's ratio ν (-).
    pub poisson_ratio: f64,
    /// Density ρ (kg/m³).
    pub density: f64,
}

/// `[[interaction]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InteractionDef {
    /// The two material names.
    pub materials: [String; 2],
    /// Restitution e (-).
    pub restitution: f64,
    /// Static friction μ (-).
    pub static_friction: f64,
    /// Rolling friction μ_r (-).
    #[serde(default)]
    pub rolling_friction: f64,
    /// Factor on the pair's contact moduli E*, G* (-); 1 (default) = from the materials.
    #[serde(default = "unit_scale")]
    pub modulus_scale: f64,
}

fn unit_scale() -> f64 {
    1.0
}

/// A strength: a number (Pa) or "inf" (that failure mode is off).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(untagged)]
pub enum Strength {
    /// Mean strength (Pa).
    Value(f64),
    /// "inf".
    Named(InfWord),
}

/// The word "inf".
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InfWord {
    /// Infinite.
    Inf,
}

impl Strength {
    /// The strength in Pa (infinite for "inf").
    pub fn value(&self) -> f64 {
        match self {
            Strength::Value(v) => *v,
            Strength::Named(_) => f64::INFINITY,
        }
    }
}

fn inf() -> Strength {
    Strength::Named(InfWord::Inf)
}

/// `[[bond_class]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BondClassDef {
    /// Name.
    pub name: String,
    /// E_B (Pa).
    pub youngs_modulus: f64,
    /// ν_B (-).
    pub poisson_ratio: f64,
    /// Λ (-).
    #[serde(default = "one")]
    pub radius_multiplier: f64,
    /// S_T (Pa) or "inf".
    #[serde(default = "inf")]
    pub tensile_strength: Strength,
    /// S_C (Pa) or "inf".
    #[serde(default = "inf")]
    pub compressive_strength: Strength,
    /// S_S (Pa) or "inf".
    #[serde(default = "inf")]
    pub shear_strength: Strength,
    /// ζ for (tensile, compressive, shear) (-).
    #[serde(default)]
    pub strength_cov: [f64; 3],
    /// ι (-).
    #[serde(default)]
    pub damping: f64,
    /// Elastic–plastic law (absent = elastic).
    #[serde(default)]
    pub plastic: Option<PlasticDef>,
}

/// `[bond_class.plastic]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlasticDef {
    /// σ_y (Pa).
    pub yield_stress: f64,
    /// H (Pa), negative softens.
    #[serde(default)]
    pub hardening_modulus: f64,
    /// Axial flow.
    #[serde(default = "yes")]
    pub axial: bool,
    /// Bending flow.
    #[serde(default = "yes")]
    pub bending: bool,
}

fn yes() -> bool {
    true
}

/// Motion mode names.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum MotionDef {
    /// Integrated from forces.
    #[default]
    Free,
    /// Held.
    Fixed,
    /// Moved by its set velocity.
    Prescribed,
}

impl MotionDef {
    pub(crate) fn core(self) -> maizedem_core::Motion {
        match self {
            MotionDef::Free => maizedem_core::Motion::Free,
            MotionDef::Fixed => maizedem_core::Motion::Fixed,
            MotionDef::Prescribed => maizedem_core::Motion::Prescribed,
        }
    }
}

/// `[[sphere]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereDef {
    /// Optional name for references.
    #[serde(default)]
    pub name: Option<String>,
    /// Centre (m).
    pub position: [f64; 3],
    /// Radius (m).
    pub radius: f64,
    /// Material name.
    pub material: String,
    /// Type id.
    #[serde(default, rename = "type")]
    pub type_id: u16,
    /// Motion.
    #[serde(default)]
    pub motion: MotionDef,
    /// Velocity (m/s).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Angular velocity (rad/s).
    #[serde(default)]
    pub angular_velocity: [f64; 3],
}

/// `[[chain]]`: `count` spheres from `start` along `direction`, `spacing` apart.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChainDef {
    /// Name; members are referred to as "name:k" (k < 0 counts from the end).
    pub name: String,
    /// First centre (m).
    pub start: [f64; 3],
    /// Direction (normalised).
    pub direction: [f64; 3],
    /// Number of spheres.
    pub count: usize,
    /// Radius (m).
    pub radius: f64,
    /// Centre spacing (m).
    pub spacing: f64,
    /// Material name.
    pub material: String,
    /// Type id.
    #[serde(default, rename = "type")]
    pub type_id: u16,
    /// Bond class joining neighbours (none = unbonded).
    #[serde(default)]
    pub bond_class: Option<String>,
    /// Motion of every member.
    #[serde(default)]
    pub motion: MotionDef,
    /// Members (indices, "k" with k < 0 from the end) that are Fixed.
    #[serde(default)]
    pub fixed: Vec<i64>,
}

/// `[[clump]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClumpDef {
    /// Name.
    pub name: String,
    /// Member spheres as [x, y, z, r] (m).
    pub spheres: Vec<[f64; 4]>,
    /// Material name.
    pub material: String,
    /// Type id.
    #[serde(default, rename = "type")]
    pub type_id: u16,
    /// Total mass (kg); else the material density over the union volume.
    #[serde(default)]
    pub mass: Option<f64>,
    /// Motion.
    #[serde(default)]
    pub motion: MotionDef,
    /// Velocity (m/s).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Angular velocity (rad/s).
    #[serde(default)]
    pub angular_velocity: [f64; 3],
}

/// `[bonds]`.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BondsDef {
    /// Formation by overlapping contact radii (E.15).
    #[serde(default)]
    pub form: Option<FormDef>,
    /// Explicit bonds: [particle, particle, class].
    #[serde(default)]
    pub explicit: Vec<(String, String, String)>,
}

/// `[bonds.form]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FormDef {
    /// Contact radius multiplier η (-).
    pub eta: f64,
    /// Class per pair of type ids.
    pub rules: Vec<FormRule>,
}

/// One formation rule.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FormRule {
    /// Type ids (order-free).
    pub types: [u16; 2],
    /// Bond class name.
    pub class: String,
}

/// `[[geometry]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometryDef {
    /// Name.
    pub name: String,
    /// Material name.
    pub material: String,
    /// Origin (m).
    #[serde(default)]
    pub position: [f64; 3],
    /// Initial velocity (m/s).
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Initial angular velocity about the origin (rad/s).
    #[serde(default)]
    pub angular_velocity: [f64; 3],
    /// Shapes in the body frame.
    pub shapes: Vec<ShapeDef>,
}

/// One shape.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "lowercase")]
pub enum ShapeDef {
    /// Half-space wall.
    Plane {
        /// Point (m).
        point: [f64; 3],
        /// Normal towards the free side.
        normal: [f64; 3],
    },
    /// Solid finite cylinder.
    Cylinder {
        /// Axis centre (m).
        center: [f64; 3],
        /// Axis direction.
        axis: [f64; 3],
        /// Radius (m).
        radius: f64,
        /// Length (m).
        length: f64,
    },
    /// Triangle mesh: vertex list and index triples.
    Mesh {
        /// Vertices (m).
        vertices: Vec<[f64; 3]>,
        /// Triangles (vertex indices).
        triangles: Vec<[usize; 3]>,
    },
}

/// `[[load]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadDef {
    /// Name (for parameter overrides: load.<name>.force_y ...).
    pub name: String,
    /// Particle reference.
    pub particle: String,
    /// Force (N).
    #[serde(default)]
    pub force: [f64; 3],
    /// Torque (N·m).
    #[serde(default)]
    pub torque: [f64; 3],
}

/// `[[rigid_drive]]`: every sphere of `chain` turned rigidly about `center`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigidDriveDef {
    /// Chain moved (its spheres should be `motion = "prescribed"`).
    pub chain: String,
    /// Centre of rotation (m).
    #[serde(default)]
    pub center: [f64; 3],
    /// Angular velocity (rad/s).
    pub angular_velocity: [f64; 3],
}

/// What an input drives.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InputDef {
    /// Name.
    pub name: String,
    /// Geometry body driven (velocity, angular_velocity).
    #[serde(default)]
    pub geometry: Option<String>,
    /// Particle driven (force, torque, velocity).
    #[serde(default)]
    pub particle: Option<String>,
    /// "velocity", "angular_velocity", "force", "torque".
    pub quantity: String,
    /// "x", "y", "z".
    pub component: String,
    /// Value before the master sets it.
    #[serde(default)]
    pub start: f64,
    /// Description.
    #[serde(default)]
    pub description: String,
}

/// A scenario probe.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OutputDef {
    /// Name.
    pub name: String,
    /// Particle measured.
    #[serde(default)]
    pub particle: Option<String>,
    /// Geometry body measured.
    #[serde(default)]
    pub geometry: Option<String>,
    /// Bond measured (index).
    #[serde(default)]
    pub bond: Option<usize>,
    /// Clump measured.
    #[serde(default)]
    pub clump: Option<String>,
    /// The largest value over all intact bonds of a bond quantity.
    #[serde(default)]
    pub all_bonds: bool,
    /// Running maximum (over sub-steps) of another probe or standard output.
    #[serde(default)]
    pub running_max: Option<String>,
    /// Time during which another output was > 0 (s).
    #[serde(default)]
    pub time_positive: Option<String>,
    /// Value of another output when this run's time first reached `at` (s).
    #[serde(default)]
    pub sample_of: Option<String>,
    /// Time for `sample_of` and `change_of` (s).
    #[serde(default)]
    pub at: Option<f64>,
    /// Change of another output since time `at` (s): its value now minus its value then.
    #[serde(default)]
    pub change_of: Option<String>,
    /// Ratio of two earlier outputs [numerator, denominator] (0 while the denominator is 0).
    #[serde(default)]
    pub ratio_of: Option<[String; 2]>,
    /// Mean of another output over consecutive windows of `window` s, held until the next
    /// window closes (0 before the first): what an integrating data acquisition records.
    #[serde(default)]
    pub block_mean_of: Option<String>,
    /// Window of `block_mean_of` (s).
    #[serde(default)]
    pub window: Option<f64>,
    /// Particle/geometry/clump: position, displacement, velocity, angular_velocity,
    /// rotation, force, torque, work, angular_momentum; bond: axial_force, shear_force,
    /// tensile_stress, intact, moment.
    #[serde(default)]
    pub quantity: String,
    /// "x", "y", "z", "norm" (vectors only).
    #[serde(default)]
    pub component: Option<String>,
    /// Unit text.
    #[serde(default)]
    pub unit: String,
    /// Description.
    #[serde(default)]
    pub description: String,
}

/// `[[check]]`: an analytic answer for one output at the end of the run.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckDef {
    /// Output compared.
    pub output: String,
    /// Which formula (see [`analytic`](crate::scenario::Scenario::checks)).
    pub analytic: String,
    /// Chain the formula reads (beam formulas).
    #[serde(default)]
    pub chain: Option<String>,
    /// Load the formula reads.
    #[serde(default)]
    pub load: Option<String>,
    /// Sphere the formula reads (impact formulas).
    #[serde(default)]
    pub sphere: Option<String>,
    /// Geometry the formula reads (impact formulas).
    #[serde(default)]
    pub geometry: Option<String>,
    /// Start of the measured span (s) for rate formulas (`incline_velocity`); default 0.
    #[serde(default)]
    pub since: Option<f64>,
    /// Relative tolerance (or absolute for `zero`).
    pub tolerance: f64,
    /// Description.
    #[serde(default)]
    pub description: String,
}

// ------------------------------------------------------------------ public types

/// A named scenario parameter that can be overridden before building.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterInfo {
    /// Dotted name, e.g. `bond_class.beam.youngs_modulus`.
    pub name: String,
    /// Current value.
    pub value: f64,
    /// Unit.
    pub unit: &'static str,
    /// What it is.
    pub description: String,
}

/// An input the master drives.
#[derive(Clone, Debug, PartialEq)]
pub struct InputSpec {
    /// Name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Start value.
    pub start: f64,
    /// Description.
    pub description: String,
}

/// An output.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputSpec {
    /// Name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Description.
    pub description: String,
}

/// The analytic answer of a verification scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// Output compared (at the end of the run).
    pub output: String,
    /// Expected value.
    pub expected: f64,
    /// Tolerance: relative, or absolute when `absolute`.
    pub tolerance: f64,
    /// Whether `tolerance` is absolute.
    pub absolute: bool,
    /// What the formula is.
    pub description: String,
}

impl Check {
    /// Whether `value` passes.
    pub fn passes(&self, value: f64) -> bool {
        if self.absolute {
            (value - self.expected).abs() <= self.tolerance
        } else {
            ((value - self.expected) / self.expected).abs() <= self.tolerance
        }
    }
}

/// A parsed, validated scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub(crate) file: ScenarioFile,
}

/// The built-in scenarios (verification cases), embedded at compile time.
const BUILTIN: &[(&str, &str)] = &[
    ("cantilever", include_str!("../scenarios/cantilever.toml")),
    ("cantilever_stubby", include_str!("../scenarios/cantilever_stubby.toml")),
    ("axial_bar", include_str!("../scenarios/axial_bar.toml")),
    ("torsion_bar", include_str!("../scenarios/torsion_bar.toml")),
    ("tensile_break", include_str!("../scenarios/tensile_break.toml")),
    ("hertz_impact", include_str!("../scenarios/hertz_impact.toml")),
    ("incline", include_str!("../scenarios/incline.toml")),
    ("rigid_rotation", include_str!("../scenarios/rigid_rotation.toml")),
];

const BUILTIN_NAMES: &[&str] =
    &["cantilever", "cantilever_stubby", "axial_bar", "torsion_bar", "tensile_break", "hertz_impact", "incline", "rigid_rotation"];

pub(crate) const STANDARD_OUTPUTS: &[(&str, &str, &str)] = &[
    ("time", "s", "simulated time"),
    ("kinetic_energy", "J", "kinetic energy of the particles (translation + rotation)"),
    ("bond_energy", "J", "elastic strain energy in the intact bonds"),
    ("contact_energy", "J", "elastic energy in the contacts"),
    ("dissipated_energy", "J", "energy dissipated since the start (damping, friction, plasticity)"),
    ("broken_bonds", "1", "bonds broken since the start"),
    ("contacts", "1", "particle-particle contacts"),
    ("geometry_contacts", "1", "particle-geometry contacts"),
    ("tool_displacement", "m", "tool travel along the tool axis since the start"),
    ("tool_force", "N", "force resisting the tool along its axis"),
    ("tool_work", "J", "work done by the tool on the particles"),
];

impl Scenario {
    /// A built-in name, an experiment ("SC?internode=4&..."), else a path to a TOML file.
    pub fn load(name_or_path: &str) -> Result<Scenario> {
        if let Ok(s) = Self::builtin(name_or_path) {
            return Ok(s);
        }
        if let Some(file) = crate::experiment::lookup(name_or_path) {
            let s = Scenario { file: file? };
            s.validate()?;
            return Ok(s);
        }
        if Path::new(name_or_path).exists() || name_or_path.ends_with(".toml") {
            return Self::from_path(name_or_path);
        }
        Err(LabError::Unknown(format!(
            "scenario '{name_or_path}' is neither a built-in ({}), an experiment ({}, with options ?key=value&...) nor an existing file",
            BUILTIN_NAMES.join(", "),
            crate::experiment::NAMES.join(", ")
        )))
    }

    /// A scenario from an already built file (experiments); validated.
    pub fn from_file(file: ScenarioFile) -> Result<Scenario> {
        let s = Scenario { file };
        s.validate()?;
        Ok(s)
    }

    /// Parse TOML text.
    pub fn from_toml_str(text: &str) -> Result<Scenario> {
        let file: ScenarioFile = toml::from_str(text).map_err(|e| LabError::Parse(e.to_string()))?;
        let s = Scenario { file };
        s.validate()?;
        Ok(s)
    }

    /// Read and parse a file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Scenario> {
        let p = path.as_ref();
        let text = std::fs::read_to_string(p).map_err(|e| LabError::Io(format!("{}: {e}", p.display())))?;
        Self::from_toml_str(&text).map_err(|e| match e {
            LabError::Parse(m) => LabError::Parse(format!("{}: {m}", p.display())),
            other => other,
        })
    }

    /// A built-in scenario.
    pub fn builtin(name: &str) -> Result<Scenario> {
        let text = BUILTIN
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, t)| *t)
            .ok_or_else(|| LabError::Unknown(format!("no built-in scenario '{name}'")))?;
        Self::from_toml_str(text)
    }

    /// Names of the built-in scenarios.
    pub fn builtin_names() -> &'static [&'static str] {
        BUILTIN_NAMES
    }

    /// Name.
    pub fn name(&self) -> &str {
        &self.file.scenario.name
    }
    /// Description.
    pub fn description(&self) -> &str {
        &self.file.scenario.description
    }
    /// Suggested run length (s).
    pub fn duration(&self) -> f64 {
        self.file.scenario.duration
    }
    /// The parsed file.
    pub fn file(&self) -> &ScenarioFile {
        &self.file
    }

    /// Set the seed of the bond-strength stream.
    pub fn set_seed(&mut self, seed: u64) {
        self.file.numerics.seed = seed;
    }

    /// Every named parameter with its current value.
    pub fn parameters(&self) -> Vec<ParameterInfo> {
        let mut out = Vec::new();
        let f = &self.file;
        let mut p = |name: String, value: f64, unit: &'static str, d: &str| {
            out.push(ParameterInfo { name, value, unit, description: d.to_string() })
        };
        p("scenario.duration".into(), f.scenario.duration, "s", "suggested run length");
        p("numerics.dt".into(), f.numerics.dt, "s", "time step (0 = safety × stability limit)");
        p("numerics.dt_safety".into(), f.numerics.dt_safety, "1", "fraction of the stability limit when dt = 0");
        p("numerics.density_scale".into(), f.numerics.density_scale, "1", "density (mass) scaling factor");
        for (k, c) in ["x", "y", "z"].iter().enumerate() {
            p(format!("numerics.gravity_{c}"), f.numerics.gravity[k], "m/s2", "gravity component");
        }
        for m in &f.materials {
            p(format!("material.{}.youngs_modulus", m.name), m.youngs_modulus, "Pa", "Young's modulus");
            p(format!("material.{}.poisson_ratio", m.name), m.poisson_ratio, "1", "Poisson's ratio");
            p(format!("material.{}.density", m.name), m.density, "kg/m3", "density");
        }
        for i in &f.interactions {
            let base = format!("interaction.{}.{}", i.materials[0], i.materials[1]);
            p(format!("{base}.restitution"), i.restitution, "1", "coefficient of restitution");
            p(format!("{base}.static_friction"), i.static_friction, "1", "static friction");
            p(format!("{base}.rolling_friction"), i.rolling_friction, "1", "rolling friction");
            p(format!("{base}.modulus_scale"), i.modulus_scale, "1", "factor on the contact moduli E*, G*");
        }
        for c in &f.bond_classes {
            let b = format!("bond_class.{}", c.name);
            p(format!("{b}.youngs_modulus"), c.youngs_modulus, "Pa", "bond Young's modulus E_B");
            p(format!("{b}.poisson_ratio"), c.poisson_ratio, "1", "bond Poisson's ratio");
            p(format!("{b}.radius_multiplier"), c.radius_multiplier, "1", "bond radius multiplier");
            p(format!("{b}.tensile_strength"), c.tensile_strength.value(), "Pa", "mean tensile strength");
            p(format!("{b}.compressive_strength"), c.compressive_strength.value(), "Pa", "mean compressive strength");
            p(format!("{b}.shear_strength"), c.shear_strength.value(), "Pa", "mean shear strength");
            p(format!("{b}.strength_cov"), c.strength_cov[0], "1", "coefficient of variation of all strengths");
            p(format!("{b}.damping"), c.damping, "1", "non-viscous damping");
            if let Some(pl) = &c.plastic {
                p(format!("{b}.yield_stress"), pl.yield_stress, "Pa", "yield stress");
                p(format!("{b}.hardening_modulus"), pl.hardening_modulus, "Pa", "plastic hardening modulus");
                p(format!("{b}.plastic_axial"), f64::from(u8::from(pl.axial)), "1", "axial force flows plastically (1) or not (0)");
                p(format!("{b}.plastic_bending"), f64::from(u8::from(pl.bending)), "1", "bending moment flows plastically (1) or not (0)");
            }
        }
        for l in &f.loads {
            for (k, c) in ["x", "y", "z"].iter().enumerate() {
                p(format!("load.{}.force_{c}", l.name), l.force[k], "N", "external force");
                p(format!("load.{}.torque_{c}", l.name), l.torque[k], "N.m", "external torque");
            }
        }
        out
    }

    /// Override a named parameter (see [`parameters`](Self::parameters)). The value is
    /// checked as the engine would check it; on error nothing changes.
    pub fn set_parameter(&mut self, name: &str, value: f64) -> Result<()> {
        if !value.is_finite() && !name.ends_with("_strength") {
            return Err(LabError::Invalid(format!("parameter {name} = {value}: must be finite")));
        }
        if value.is_nan() {
            return Err(LabError::Invalid(format!("parameter {name} = NaN")));
        }
        let mut next = self.file.clone();
        {
            let f = &mut next;
            let parts: Vec<&str> = name.split('.').collect();
            let unknown = || LabError::Unknown(format!("no parameter '{name}'"));
            let axis = |c: &str| -> Result<usize> {
                match c {
                    "x" => Ok(0),
                    "y" => Ok(1),
                    "z" => Ok(2),
                    _ => Err(LabError::Unknown(format!("no parameter '{name}'"))),
                }
            };
            // Names of materials, bond classes and loads may contain dots (the plant's
            // "skin.IN-4"): the section is the first segment, the field the last, the
            // name everything between.
            let (section, field, middle) = match parts.as_slice() {
                [s, rest @ .., f] => (*s, *f, rest.join(".")),
                _ => return Err(unknown()),
            };
            match (section, field) {
                ("scenario", "duration") if middle.is_empty() => f.scenario.duration = value,
                ("numerics", _) if middle.is_empty() => match field {
                    "dt" => f.numerics.dt = value,
                    "dt_safety" => f.numerics.dt_safety = value,
                    "density_scale" => f.numerics.density_scale = value,
                    g if g.starts_with("gravity_") => f.numerics.gravity[axis(&g[8..])?] = value,
                    _ => return Err(unknown()),
                },
                ("material", field) if !middle.is_empty() => {
                    let mat = f.materials.iter_mut().find(|x| x.name == middle).ok_or_else(unknown)?;
                    match field {
                        "youngs_modulus" => mat.youngs_modulus = value,
                        "poisson_ratio" => mat.poisson_ratio = value,
                        "density" => mat.density = value,
                        _ => return Err(unknown()),
                    }
                }
                ("interaction", field) => {
                    let i = f
                        .interactions
                        .iter_mut()
                        .find(|i| middle == format!("{}.{}", i.materials[0], i.materials[1]) || middle == format!("{}.{}", i.materials[1], i.materials[0]))
                        .ok_or_else(unknown)?;
                    match field {
                        "restitution" => i.restitution = value,
                        "static_friction" => i.static_friction = value,
                        "rolling_friction" => i.rolling_friction = value,
                        "modulus_scale" => i.modulus_scale = value,
                        _ => return Err(unknown()),
                    }
                }
                ("bond_class", field) => {
                    let bc = f.bond_classes.iter_mut().find(|x| x.name == middle).ok_or_else(unknown)?;
                    match field {
                        "youngs_modulus" => bc.youngs_modulus = value,
                        "poisson_ratio" => bc.poisson_ratio = value,
                        "radius_multiplier" => bc.radius_multiplier = value,
                        "tensile_strength" => bc.tensile_strength = Strength::Value(value),
                        "compressive_strength" => bc.compressive_strength = Strength::Value(value),
                        "shear_strength" => bc.shear_strength = Strength::Value(value),
                        "strength_cov" => bc.strength_cov = [value; 3],
                        "damping" => bc.damping = value,
                        "yield_stress" | "hardening_modulus" | "plastic_axial" | "plastic_bending" => {
                            let pl = bc.plastic.get_or_insert(PlasticDef { yield_stress: f64::INFINITY, hardening_modulus: 0.0, axial: true, bending: true });
                            let flag = || -> Result<bool> {
                                if value == 0.0 {
                                    Ok(false)
                                } else if value == 1.0 {
                                    Ok(true)
                                } else {
                                    Err(LabError::Invalid(format!("parameter {name} = {value}: 1 (flows) or 0 (stays elastic)")))
                                }
                            };
                            match field {
                                "yield_stress" => pl.yield_stress = value,
                                "hardening_modulus" => pl.hardening_modulus = value,
                                "plastic_axial" => pl.axial = flag()?,
                                _ => pl.bending = flag()?,
                            }
                        }
                        _ => return Err(unknown()),
                    }
                }
                ("load", field) => {
                    let ld = f.loads.iter_mut().find(|x| x.name == middle).ok_or_else(unknown)?;
                    if let Some(c) = field.strip_prefix("force_") {
                        ld.force[axis(c)?] = value;
                    } else if let Some(c) = field.strip_prefix("torque_") {
                        ld.torque[axis(c)?] = value;
                    } else {
                        return Err(unknown());
                    }
                }
                _ => return Err(unknown()),
            }
        }
        let candidate = Scenario { file: next };
        candidate.validate()?;
        *self = candidate;
        Ok(())
    }

    /// Inputs the master drives.
    pub fn inputs(&self) -> Vec<InputSpec> {
        self.file
            .inputs
            .iter()
            .map(|i| InputSpec {
                name: i.name.clone(),
                unit: quantity_unit(&i.quantity).to_string(),
                start: i.start,
                description: i.description.clone(),
            })
            .collect()
    }

    /// Outputs: the standard ones, one per bond class, then the scenario probes.
    pub fn outputs(&self) -> Vec<OutputSpec> {
        let mut out: Vec<OutputSpec> = STANDARD_OUTPUTS
            .iter()
            .map(|(n, u, d)| OutputSpec { name: n.to_string(), unit: u.to_string(), description: d.to_string() })
            .collect();
        for c in &self.file.bond_classes {
            out.push(OutputSpec {
                name: format!("broken_bonds.{}", c.name),
                unit: "1".into(),
                description: format!("bonds of class {} broken since the start", c.name),
            });
        }
        for o in &self.file.outputs {
            let unit = if o.unit.is_empty() { quantity_unit(&o.quantity).to_string() } else { o.unit.clone() };
            out.push(OutputSpec { name: o.name.clone(), unit, description: o.description.clone() });
        }
        out
    }

    /// Analytic answers, computed from this scenario's own parameters.
    pub fn checks(&self) -> Result<Vec<Check>> {
        self.file.checks.iter().map(|c| crate::run::analytic(&self.file, c)).collect()
    }

    /// Build the world and its run.
    pub fn build(&self) -> Result<Run> {
        Run::build(self)
    }

    /// Consistency checks beyond the TOML schema: names resolve, values are in range.
    fn validate(&self) -> Result<()> {
        let f = &self.file;
        let bad = |m: String| Err(LabError::Invalid(m));
        if !(f.scenario.duration > 0.0 && f.scenario.duration.is_finite()) {
            return bad(format!("scenario.duration = {} must be > 0", f.scenario.duration));
        }
        if !(f.numerics.dt >= 0.0 && f.numerics.dt.is_finite()) {
            return bad(format!("numerics.dt = {} must be ≥ 0 (0 = automatic)", f.numerics.dt));
        }
        if !(f.numerics.dt_safety > 0.0 && f.numerics.dt_safety <= 1.0) {
            return bad(format!("numerics.dt_safety = {} must be in (0, 1]", f.numerics.dt_safety));
        }
        if !matches!(f.numerics.integrator.as_str(), "symplectic_euler" | "explicit_euler") {
            return bad(format!("numerics.integrator '{}' is not symplectic_euler or explicit_euler", f.numerics.integrator));
        }
        if !matches!(f.numerics.mesh_contacts.as_str(), "merged" | "per_triangle") {
            return bad(format!("numerics.mesh_contacts '{}' is not merged or per_triangle", f.numerics.mesh_contacts));
        }
        if !matches!(f.numerics.clump_restitution.as_str(), "spheres" | "body") {
            return bad(format!("numerics.clump_restitution '{}' is not spheres or body", f.numerics.clump_restitution));
        }
        let mut names = BTreeMap::new();
        for m in &f.materials {
            if names.insert(m.name.as_str(), ()).is_some() {
                return bad(format!("material '{}' defined twice", m.name));
            }
        }
        let mat = |n: &str| -> Result<()> {
            if f.materials.iter().any(|m| m.name == n) {
                Ok(())
            } else {
                Err(LabError::Invalid(format!("unknown material '{n}'")))
            }
        };
        let class = |n: &str| -> Result<()> {
            if f.bond_classes.iter().any(|c| c.name == n) {
                Ok(())
            } else {
                Err(LabError::Invalid(format!("unknown bond class '{n}'")))
            }
        };
        for i in &f.interactions {
            mat(&i.materials[0])?;
            mat(&i.materials[1])?;
        }
        for s in &f.spheres {
            mat(&s.material)?;
        }
        for c in &f.chains {
            mat(&c.material)?;
            if let Some(b) = &c.bond_class {
                class(b)?;
            }
            if c.count == 0 {
                return bad(format!("chain '{}' has no spheres", c.name));
            }
        }
        for c in &f.clumps {
            mat(&c.material)?;
        }
        for g in &f.geometry {
            mat(&g.material)?;
        }
        if let Some(form) = &f.bonds.form {
            for r in &form.rules {
                class(&r.class)?;
            }
        }
        for (_, _, c) in &f.bonds.explicit {
            class(c)?;
        }
        if let Some(t) = &f.scenario.tool {
            if !f.geometry.iter().any(|g| &g.name == t) {
                return bad(format!("scenario.tool '{t}' is not a geometry body"));
            }
        }
        for i in &f.inputs {
            if !matches!(i.component.as_str(), "x" | "y" | "z") {
                return bad(format!("input '{}': component must be x, y or z", i.name));
            }
            let ok = match (&i.geometry, &i.particle) {
                (Some(_), None) => matches!(i.quantity.as_str(), "velocity" | "angular_velocity"),
                (None, Some(_)) => matches!(i.quantity.as_str(), "force" | "torque" | "velocity"),
                _ => false,
            };
            if !ok {
                return bad(format!("input '{}': give a geometry (velocity, angular_velocity) or a particle (force, torque, velocity)", i.name));
            }
            if !i.start.is_finite() {
                return bad(format!("input '{}': start must be finite", i.name));
            }
        }
        // Names (materials, classes) are otherwise checked at build time against the world.
        Ok(())
    }
}

/// Unit of a quantity name.
pub(crate) fn quantity_unit(q: &str) -> &'static str {
    match q {
        "position" | "displacement" => "m",
        "velocity" => "m/s",
        "angular_velocity" => "rad/s",
        "rotation" => "rad",
        "force" | "axial_force" | "shear_force" => "N",
        "torque" | "moment" => "N.m",
        "work" => "J",
        "angular_momentum" => "kg.m2/s",
        "tensile_stress" => "Pa",
        _ => "1",
    }
}
