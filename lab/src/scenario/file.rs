//! The scenario file format: serde types of every TOML table (docs/scenarios.md gives each
//! field with its unit). Names of enums are the words of the file.

use serde::{Deserialize, Serialize};


/// The whole file.
#[derive(Clone, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Numerics {
    /// Time step (s); 0 = `dt_safety` × the stability limit.
    #[serde(default)]
    pub dt: f64,
    /// Fraction of the stability limit used when dt = 0.
    #[serde(default = "default_safety")]
    pub dt_safety: f64,
    /// Integration scheme.
    #[serde(default)]
    pub integrator: IntegratorDef,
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
    /// How clump impacts are damped.
    #[serde(default)]
    pub clump_restitution: ClumpRestitutionDef,
    /// How a sphere's contacts with a mesh's triangles count.
    #[serde(default)]
    pub mesh_contacts: MeshContactsDef,
    /// Particles joined by an intact bond also touch by the contact law (core
    /// `WorldConfig::bonded_contacts`; off by default, as the thesis).
    #[serde(default, skip_serializing_if = "is_false")]
    pub bonded_contacts: bool,
    /// Distribution of the drawn bond strengths (`gaussian`, the default, or `weibull`).
    #[serde(default, skip_serializing_if = "StrengthDistributionDef::is_default")]
    pub strength_distribution: StrengthDistributionDef,
}

/// `numerics.strength_distribution`.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum StrengthDistributionDef {
    /// S (ζ N + 1), N standard normal (E.38, E.41, E.44), default.
    #[default]
    Gaussian,
    /// Weibull of the same mean and coefficient of variation (core `StrengthDistribution`).
    Weibull,
}

impl StrengthDistributionDef {
    /// The engine's distribution.
    pub fn core(self) -> maizedem_core::StrengthDistribution {
        match self {
            StrengthDistributionDef::Gaussian => maizedem_core::StrengthDistribution::Gaussian,
            StrengthDistributionDef::Weibull => maizedem_core::StrengthDistribution::Weibull,
        }
    }

    fn is_default(&self) -> bool {
        *self == StrengthDistributionDef::Gaussian
    }
}

/// `numerics.integrator`.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorDef {
    /// Symplectic Euler (leapfrog), the default.
    #[default]
    SymplecticEuler,
    /// Explicit Euler, as the thesis.
    ExplicitEuler,
}

impl IntegratorDef {
    /// The engine's scheme.
    pub fn core(self) -> maizedem_core::Integrator {
        match self {
            IntegratorDef::SymplecticEuler => maizedem_core::Integrator::SymplecticEuler,
            IntegratorDef::ExplicitEuler => maizedem_core::Integrator::ExplicitEuler,
        }
    }
}

/// `numerics.clump_restitution`.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ClumpRestitutionDef {
    /// E.6 per member contact, as EDEM (default).
    #[default]
    Spheres,
    /// The clump's restitution as one body (core `ClumpRestitution::Body`).
    Body,
}

impl ClumpRestitutionDef {
    /// The engine's mode.
    pub fn core(self) -> maizedem_core::ClumpRestitution {
        match self {
            ClumpRestitutionDef::Spheres => maizedem_core::ClumpRestitution::Spheres,
            ClumpRestitutionDef::Body => maizedem_core::ClumpRestitution::Body,
        }
    }
}

/// `numerics.mesh_contacts`.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum MeshContactsDef {
    /// A touch shared by triangles of one body counts once (default).
    #[default]
    Merged,
    /// Each triangle a contact of its own (the engine before 2026-12-19; core `MeshContacts`).
    PerTriangle,
}

impl MeshContactsDef {
    /// The engine's mode.
    pub fn core(self) -> maizedem_core::MeshContacts {
        match self {
            MeshContactsDef::Merged => maizedem_core::MeshContacts::Merged,
            MeshContactsDef::PerTriangle => maizedem_core::MeshContacts::PerTriangle,
        }
    }
}

fn default_safety() -> f64 {
    0.5
}
fn one() -> f64 {
    1.0
}

impl Default for Numerics {
    fn default() -> Self {
        Numerics {
            dt: 0.0,
            dt_safety: 0.5,
            integrator: IntegratorDef::default(),
            gravity: [0.0; 3],
            density_scale: 1.0,
            skin: 0.0,
            seed: 0,
            clump_restitution: ClumpRestitutionDef::default(),
            mesh_contacts: MeshContactsDef::default(),
            bonded_contacts: false,
            strength_distribution: StrengthDistributionDef::default(),
        }
    }
}

/// `[capacity]`: every field optional; missing ones are derived from the scenario.
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Copy, Debug, Deserialize, Serialize)]
#[serde(untagged)]
pub enum Strength {
    /// Mean strength (Pa).
    Value(f64),
    /// "inf".
    Named(InfWord),
}

/// The word "inf".
#[derive(Clone, Copy, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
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
    /// Retardation time τ (s) of the Kelvin–Voigt law (core `bond::viscous`: a dashpot
    /// τ K in parallel with the beam); 0 (default) = no dashpot. Not with `plastic`.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub viscous_time: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn is_false(v: &bool) -> bool {
    !*v
}

/// `[bond_class.plastic]`.
#[derive(Clone, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq, Default)]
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
    pub fn core(self) -> maizedem_core::Motion {
        match self {
            MotionDef::Free => maizedem_core::Motion::Free,
            MotionDef::Fixed => maizedem_core::Motion::Fixed,
            MotionDef::Prescribed => maizedem_core::Motion::Prescribed,
        }
    }
}

/// `[[sphere]]`.
#[derive(Clone, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FormDef {
    /// Contact radius multiplier η (-).
    pub eta: f64,
    /// Class per pair of type ids.
    pub rules: Vec<FormRule>,
}

/// One formation rule.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FormRule {
    /// Type ids (order-free).
    pub types: [u16; 2],
    /// Bond class name.
    pub class: String,
}

/// `[[geometry]]`.
#[derive(Clone, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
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
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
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
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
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
#[derive(Clone, Debug, Deserialize, Serialize)]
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
