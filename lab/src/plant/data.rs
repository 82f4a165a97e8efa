//! The data files of the virtual plant, embedded at compile time: `data/plant.toml` (Table
//! 5.1 and the ring/node/core structure of 5.2.1) and the parameter sets
//! `data/parameters/reference.toml` (Tables 5.4, 5.5) and
//! `data/parameters/calibrated-thesis.toml` (Table 7.1), and `calibrated-coarse.toml` (the
//! reference set refitted for the coarse resolution, docs/calibration.md). These files are the single source
//! of the numbers; this module only reads them (the `source`, `note`, `*_assumed` ... keys
//! are ignored) and answers, per internode, the scenario definitions
//! ([`MaterialDef`], [`InteractionDef`], [`BondClassDef`]) with names suffixed by the
//! internode or node (`skin.IN-4`, `skin_longitudinal.IN-4`, `node.N-5`) so that several
//! internodes can share one scenario.
//!
//! Lengths are converted from the files' mm to m here.

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::error::{LabError, Result};
use crate::scenario::{BondClassDef, InfWord, InteractionDef, MaterialDef, MeshContactsDef, PlasticDef, Strength};

const PLANT_TOML: &str = include_str!("../../../data/plant.toml");
const REFERENCE_TOML: &str = include_str!("../../../data/parameters/reference.toml");
const CALIBRATED_TOML: &str = include_str!("../../../data/parameters/calibrated-thesis.toml");
const CALIBRATED_COARSE_TOML: &str = include_str!("../../../data/parameters/calibrated-coarse.toml");

/// Names of the shipped parameter sets.
pub const PARAMETER_SETS: &[&str] = &["reference", "calibrated-thesis", "calibrated-coarse"];

const MM: f64 = 1e-3;

// ------------------------------------------------------------------ plant.toml (raw)

#[derive(Deserialize)]
struct PlantFile {
    schema_version: u32,
    structure: StructureRaw,
    internode: Vec<InternodeRaw>,
    node: Vec<NodeRaw>,
}

#[derive(Deserialize)]
struct StructureRaw {
    #[serde(rename = "section_A")]
    section_a: SectionARaw,
    #[serde(rename = "section_B")]
    section_b: SectionBRaw,
    #[serde(rename = "section_B_pith")]
    section_b_pith: PithRaw,
    node: NodeStructureRaw,
}

#[derive(Deserialize)]
struct SectionARaw {
    skin_spheres_per_ring: usize,
    core_porosity: f64,
}

#[derive(Deserialize)]
struct SectionBRaw {
    skin_spheres_per_ring: usize,
}

#[derive(Deserialize)]
struct PithRaw {
    porosity: f64,
    core_particle_d_over_skin_d: [f64; 2],
}

#[derive(Deserialize)]
struct NodeStructureRaw {
    spheres_per_layer: usize,
    outer_ring: usize,
    middle_ring: usize,
    centre: usize,
    layers: usize,
}

#[derive(Deserialize)]
struct InternodeRaw {
    name: String,
    p: usize,
    section: String,
    d_mm: f64,
    length_mm: f64,
    skin_particle_d_mm: f64,
    skin_count: usize,
    #[serde(default)]
    core_particle_d_min_mm: Option<f64>,
    #[serde(default)]
    core_particle_d_max_mm: Option<f64>,
    core_count: usize,
    density: f64,
}

#[derive(Deserialize)]
struct NodeRaw {
    name: String,
    p: usize,
    d_mm: f64,
    length_mm: f64,
    particle_d_mm: f64,
    outer_count: usize,
    inner_count: usize,
    density: f64,
}

// ------------------------------------------------------------------ plant (public)

/// Section of the stalk (5.2.1): A = IN-1…IN-5 (skin + poly-disperse core), B = IN-6…IN-10
/// (hollow skin).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Section {
    /// Skin rings with a core.
    A,
    /// Hollow skin rings.
    B,
}

/// One internode row of Table 5.1 (SI units).
#[derive(Clone, Debug)]
pub struct Internode {
    /// "IN-p".
    pub name: String,
    /// Position index p (1…10).
    pub p: usize,
    /// Section A or B.
    pub section: Section,
    /// Outer diameter d^IN (m).
    pub diameter: f64,
    /// Length L^IN (m).
    pub length: f64,
    /// Skin particle diameter d_P^S as printed (m, rounded to 0.1 mm).
    pub skin_particle_diameter: f64,
    /// Skin particle count N_P^S.
    pub skin_count: usize,
    /// Core particle diameter range (m): Section A, and Section B with the pith
    /// ([`PlantData::with_section_b_pith`]); `None` = hollow.
    pub core_diameter_range: Option<(f64, f64)>,
    /// Core porosity (Section A 0.60; the pith's in Section B; unused when hollow).
    pub core_porosity: f64,
    /// Core particle count N_P^C (0 in Section B).
    pub core_count: usize,
    /// Particle density ρ_P (kg/m³).
    pub density: f64,
}

/// The Section B pith (ours, not the thesis: data/plant.toml `[structure.section_B_pith]`).
#[derive(Clone, Copy, Debug)]
pub struct Pith {
    /// Porosity of the packed core.
    pub porosity: f64,
    /// Core particle diameter range over the skin particle diameter.
    pub diameter_over_skin: (f64, f64),
}

/// One node row of Table 5.1 (N-11 reuses the N-10 row, see plant.toml).
#[derive(Clone, Debug)]
pub struct Node {
    /// "N-q".
    pub name: String,
    /// Index q (1…11); N-q is the node below IN-q.
    pub q: usize,
    /// Outer diameter (m).
    pub diameter: f64,
    /// Length (m) = particle diameter (one layer).
    pub length: f64,
    /// Node particle diameter as printed (m).
    pub particle_diameter: f64,
    /// Spheres of the outer ring (12).
    pub outer_count: usize,
    /// Spheres inside (6 + 1).
    pub inner_count: usize,
    /// Density (kg/m³).
    pub density: f64,
}

/// The average virtual plant of the thesis (data/plant.toml).
#[derive(Clone, Debug)]
pub struct PlantData {
    /// IN-1…IN-10 in order.
    pub internodes: Vec<Internode>,
    /// N-1…N-11 in order.
    pub nodes: Vec<Node>,
    /// Skin spheres per ring in Section A at thesis resolution (38).
    pub section_a_ring: usize,
    /// Skin spheres per ring in Section B at thesis resolution (18).
    pub section_b_ring: usize,
    /// Core porosity (0.60).
    pub core_porosity: f64,
    /// The Section B pith (ours, `[structure.section_B_pith]`): porosity and core particle
    /// diameter range over the skin particle diameter.
    pub section_b_pith: Pith,
    /// Node outer ring, middle ring, centre (12, 6, 1).
    pub node_rings: (usize, usize, usize),
}

fn parse_err(what: &str, e: toml::de::Error) -> LabError {
    LabError::Parse(format!("{what}: {e}"))
}

impl PlantData {
    /// Parse the embedded data/plant.toml.
    pub fn load() -> Result<PlantData> {
        let f: PlantFile = toml::from_str(PLANT_TOML).map_err(|e| parse_err("data/plant.toml", e))?;
        let bad = |m: String| Err(LabError::Invalid(format!("data/plant.toml: {m}")));
        if f.schema_version != 1 {
            return bad(format!("schema_version {} (expected 1)", f.schema_version));
        }
        let n = &f.structure.node;
        if n.outer_ring + n.middle_ring + n.centre != n.spheres_per_layer || n.layers != 1 {
            return bad("structure.node: only one layer of outer + middle + centre spheres is modelled".into());
        }
        let mut internodes = Vec::new();
        for (k, r) in f.internode.iter().enumerate() {
            if r.p != k + 1 {
                return bad(format!("internode rows out of order at {}", r.name));
            }
            let section = match r.section.as_str() {
                "A" => Section::A,
                "B" => Section::B,
                s => return bad(format!("{}: section '{s}'", r.name)),
            };
            let core_diameter_range = match (r.core_particle_d_min_mm, r.core_particle_d_max_mm) {
                (Some(a), Some(b)) => Some((a * MM, b * MM)),
                (None, None) => None,
                _ => return bad(format!("{}: give both core diameter limits or none", r.name)),
            };
            if (section == Section::A) != core_diameter_range.is_some() {
                return bad(format!("{}: Section A internodes have a core, Section B ones do not", r.name));
            }
            internodes.push(Internode {
                name: r.name.clone(),
                p: r.p,
                section,
                diameter: r.d_mm * MM,
                length: r.length_mm * MM,
                skin_particle_diameter: r.skin_particle_d_mm * MM,
                skin_count: r.skin_count,
                core_diameter_range,
                core_porosity: f.structure.section_a.core_porosity,
                core_count: r.core_count,
                density: r.density,
            });
        }
        let mut nodes = Vec::new();
        for (k, r) in f.node.iter().enumerate() {
            if r.p != k + 1 {
                return bad(format!("node rows out of order at {}", r.name));
            }
            nodes.push(Node {
                name: r.name.clone(),
                q: r.p,
                diameter: r.d_mm * MM,
                length: r.length_mm * MM,
                particle_diameter: r.particle_d_mm * MM,
                outer_count: r.outer_count,
                inner_count: r.inner_count,
                density: r.density,
            });
        }
        let pr = &f.structure.section_b_pith;
        let [lo, hi] = pr.core_particle_d_over_skin_d;
        if !(pr.porosity > 0.0 && pr.porosity < 1.0 && lo > 0.0 && lo <= hi && hi < 1.0) {
            return bad(format!("structure.section_B_pith: porosity {} must be in (0, 1) and 0 < d ratio {lo} <= {hi} < 1", pr.porosity));
        }
        let pith = Pith { porosity: pr.porosity, diameter_over_skin: (lo, hi) };
        if internodes.len() != 10 || nodes.len() != 11 {
            return bad(format!("expected IN-1..IN-10 and N-1..N-11, found {} and {}", internodes.len(), nodes.len()));
        }
        Ok(PlantData {
            internodes,
            nodes,
            section_a_ring: f.structure.section_a.skin_spheres_per_ring,
            section_b_ring: f.structure.section_b.skin_spheres_per_ring,
            core_porosity: f.structure.section_a.core_porosity,
            section_b_pith: pith,
            node_rings: (n.outer_ring, n.middle_ring, n.centre),
        })
    }

    /// The plant with the Section B pith: every Section B internode gets a core of
    /// [`section_b_pith`](Self::section_b_pith) (diameters × its Table 5.1 skin particle
    /// diameter; the resolution scales them as in Section A).
    pub fn with_section_b_pith(mut self) -> PlantData {
        let pith = self.section_b_pith;
        for r in self.internodes.iter_mut().filter(|r| r.section == Section::B) {
            let d = r.skin_particle_diameter;
            r.core_diameter_range = Some((pith.diameter_over_skin.0 * d, pith.diameter_over_skin.1 * d));
            r.core_porosity = pith.porosity;
        }
        self
    }

    /// Internode IN-p (p = 1…10).
    pub fn internode(&self, p: usize) -> Result<&Internode> {
        self.internodes.get(p.wrapping_sub(1)).ok_or_else(|| LabError::Invalid(format!("internode IN-{p} does not exist (IN-1…IN-10)")))
    }

    /// Node N-q (q = 1…11; N-q is below IN-q, N-11 caps IN-10).
    pub fn node(&self, q: usize) -> Result<&Node> {
        self.nodes.get(q.wrapping_sub(1)).ok_or_else(|| LabError::Invalid(format!("node N-{q} does not exist (N-1…N-11)")))
    }
}

// ------------------------------------------------------------------ parameter files (raw)

#[derive(Clone, Deserialize)]
struct SetFile {
    schema_version: u32,
    name: String,
    numerics: NumericsRaw,
    bond_fabric: FabricRaw,
    #[serde(default)]
    common: Option<CommonRaw>,
    #[serde(default)]
    material: BTreeMap<String, MaterialRaw>,
    #[serde(default)]
    interaction: BTreeMap<String, InteractionRaw>,
    #[serde(default)]
    bond_class: BTreeMap<String, BondRaw>,
    #[serde(default)]
    internode: BTreeMap<String, InternodeSetRaw>,
    #[serde(default)]
    model: ModelRaw,
}

/// `[model]`: switches of effects that are not in the thesis's model (all off by default).
#[derive(Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelRaw {
    #[serde(default)]
    section_b_pith: bool,
    #[serde(default)]
    ear_body_restitution: bool,
    #[serde(default)]
    mesh_contacts_per_triangle: bool,
    #[serde(default)]
    #[allow(dead_code)]
    mesh_contacts_note: Option<String>,
    #[serde(default)]
    #[allow(dead_code)]
    source: Option<String>,
}

#[derive(Clone, Deserialize)]
struct NumericsRaw {
    dt: f64,
    global_damping: f64,
}

#[derive(Clone, Deserialize)]
struct FabricRaw {
    contact_radius_multiplier: f64,
}

#[derive(Clone, Deserialize)]
struct CommonRaw {
    #[serde(default)]
    particle_poisson_ratio: Option<f64>,
}

#[derive(Clone, Deserialize)]
struct MaterialRaw {
    youngs_modulus: f64,
    #[serde(default)]
    poisson_ratio: Option<f64>,
    #[serde(default)]
    density: Option<f64>,
}

#[derive(Clone, Deserialize)]
struct InteractionRaw {
    restitution: f64,
    static_friction: f64,
    #[serde(default)]
    rolling_friction: f64,
}

fn inf() -> Strength {
    Strength::Named(InfWord::Inf)
}
fn one() -> f64 {
    1.0
}

#[derive(Clone, Deserialize)]
struct BondRaw {
    youngs_modulus: f64,
    poisson_ratio: f64,
    #[serde(default = "one")]
    radius_multiplier: f64,
    #[serde(default = "inf")]
    tensile_strength: Strength,
    #[serde(default = "inf")]
    compressive_strength: Strength,
    #[serde(default = "inf")]
    shear_strength: Strength,
    #[serde(default)]
    strength_cov: [f64; 3],
    /// The elastic–plastic law (`plastic = { yield_stress, hardening_modulus }`); absent =
    /// elastic, as in Tables 5.4, 5.5.
    #[serde(default)]
    plastic: Option<PlasticDef>,
}

#[derive(Clone, Deserialize)]
struct InternodeSetRaw {
    #[serde(default)]
    skin_particle_youngs_modulus: Option<f64>,
    #[serde(default)]
    core_particle_youngs_modulus: Option<f64>,
    /// Factor on E*, G* of the skin particles' contacts with geometry (tools, plates,
    /// supports): absent = 1.
    #[serde(default)]
    skin_geometry_modulus_scale: Option<f64>,
    #[serde(default)]
    skin_longitudinal: Option<BondRaw>,
    #[serde(default)]
    skin_transversal: Option<BondRaw>,
    #[serde(default)]
    core: Option<BondRaw>,
    #[serde(default)]
    skin_core: Option<BondRaw>,
}

// ------------------------------------------------------------------ parameter set (public)

/// The bond classes of the plant (5.2.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum BondKind {
    /// P41–P41, P42–P42 (per internode).
    SkinLongitudinal,
    /// P41–P42 (per internode).
    SkinTransversal,
    /// P43–P43 (per internode, where there is a core).
    Core,
    /// P43–P41/P42 (per internode, where there is a core).
    SkinCore,
    /// Every bond of a node particle (one class for the plant).
    Node,
    /// Shank sphere #1 with the IN-6 skin (one class).
    StalkShank,
    /// Along the shank (one class).
    Shank,
    /// Shank sphere #10 with the ear (one class).
    ShankEar,
}

impl BondKind {
    /// Key in the parameter files.
    pub fn key(self) -> &'static str {
        match self {
            BondKind::SkinLongitudinal => "skin_longitudinal",
            BondKind::SkinTransversal => "skin_transversal",
            BondKind::Core => "core",
            BondKind::SkinCore => "skin_core",
            BondKind::Node => "node",
            BondKind::StalkShank => "stalk_shank",
            BondKind::Shank => "shank",
            BondKind::ShankEar => "shank_ear",
        }
    }

    /// Whether the class is defined per internode (name suffixed `.IN-p`).
    pub fn per_internode(self) -> bool {
        matches!(self, BondKind::SkinLongitudinal | BondKind::SkinTransversal | BondKind::Core | BondKind::SkinCore)
    }

    /// Scenario name of the class for internode p: `skin_longitudinal.IN-4`, or the bare key
    /// for the plant-wide classes (`node`, `stalk_shank`, `shank`, `shank_ear`).
    pub fn class_name(self, p: usize) -> String {
        if self.per_internode() {
            format!("{}.IN-{p}", self.key())
        } else {
            self.key().to_string()
        }
    }
}

/// Name of the skin particle material of IN-p.
pub fn skin_material_name(p: usize) -> String {
    format!("skin.IN-{p}")
}
/// Name of the core particle material of IN-p.
pub fn core_material_name(p: usize) -> String {
    format!("core.IN-{p}")
}
/// Name of the particle material of node N-q.
pub fn node_material_name(q: usize) -> String {
    format!("node.N-{q}")
}

/// Role of a material in the interaction table.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Role {
    /// Stalk, node and shank particles.
    Particle,
    /// The ear clump.
    Ear,
    /// Steel geometry.
    Steel,
    /// Polyethylene geometry.
    Polyethylene,
}

fn role(name: &str) -> Option<Role> {
    if name == "ear" {
        Some(Role::Ear)
    } else if name == "steel" {
        Some(Role::Steel)
    } else if name == "polyethylene" {
        Some(Role::Polyethylene)
    } else if name == "shank" || name.starts_with("skin.") || name.starts_with("core.") || name.starts_with("node.") {
        Some(Role::Particle)
    } else {
        None
    }
}

/// A parameter set (`reference` = Tables 5.4, 5.5; `calibrated-thesis` = Table 7.1 over
/// Table 5.4). Per-internode entries of the file (`[internode.IN-p.*]`) override the
/// plant-wide ones.
#[derive(Clone)]
pub struct ParameterSet {
    /// Set name.
    pub name: String,
    /// Contact radius multiplier η of bond formation (E.15).
    pub eta: f64,
    /// Global non-viscous damping ι (5.3.1, E.45–E.46); put on every bond class as `damping`.
    pub global_damping: f64,
    /// Time step of the thesis (s).
    pub dt: f64,
    file: SetFile,
}

impl std::fmt::Debug for ParameterSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ParameterSet").field("name", &self.name).field("eta", &self.eta).field("global_damping", &self.global_damping).field("dt", &self.dt).finish()
    }
}

impl ParameterSet {
    /// `"reference"`, `"calibrated-thesis"` or `"calibrated-coarse"` (generated by
    /// `python -m maizedem.calibrate`, docs/calibration.md).
    pub fn load(name: &str) -> Result<ParameterSet> {
        let (path, text) = match name {
            "reference" => ("data/parameters/reference.toml", REFERENCE_TOML),
            "calibrated-thesis" => ("data/parameters/calibrated-thesis.toml", CALIBRATED_TOML),
            "calibrated-coarse" => ("data/parameters/calibrated-coarse.toml", CALIBRATED_COARSE_TOML),
            _ => return Err(LabError::Unknown(format!("parameter set '{name}' (valid: {})", PARAMETER_SETS.join(", ")))),
        };
        let file: SetFile = toml::from_str(text).map_err(|e| parse_err(path, e))?;
        if file.schema_version != 1 || file.name != name {
            return Err(LabError::Invalid(format!("{path}: schema_version {} / name '{}'", file.schema_version, file.name)));
        }
        Ok(ParameterSet { name: name.to_string(), eta: file.bond_fabric.contact_radius_multiplier, global_damping: file.numerics.global_damping, dt: file.numerics.dt, file })
    }

    /// Whether the set models the Section B pith (`[model] section_b_pith`; off in the
    /// thesis's sets).
    pub fn section_b_pith(&self) -> bool {
        self.file.model.section_b_pith
    }

    /// Whether the ear's restitution is that of one body (`[model] ear_body_restitution`; off
    /// in the thesis's sets, whose E.6 damps each of its spheres' contacts on its own).
    pub fn ear_body_restitution(&self) -> bool {
        self.file.model.ear_body_restitution
    }

    /// The scenario's `numerics.mesh_contacts` for this set: per triangle when it was fitted
    /// with every triangle as a contact of its own (`[model] mesh_contacts_per_triangle`),
    /// else merged.
    pub fn mesh_contacts(&self) -> MeshContactsDef {
        if self.file.model.mesh_contacts_per_triangle {
            MeshContactsDef::PerTriangle
        } else {
            MeshContactsDef::Merged
        }
    }

    /// The plant this set describes: data/plant.toml, with the Section B pith if the set
    /// asks for it. Experiments build from this, not from [`PlantData::load`].
    pub fn plant(&self) -> Result<PlantData> {
        let plant = PlantData::load()?;
        Ok(if self.section_b_pith() { plant.with_section_b_pith() } else { plant })
    }

    /// Names of the shipped sets.
    pub fn names() -> &'static [&'static str] {
        PARAMETER_SETS
    }

    fn missing(&self, what: &str) -> LabError {
        LabError::Invalid(format!("parameter set '{}' has no {what}", self.name))
    }

    fn over(&self, p: usize) -> Option<&InternodeSetRaw> {
        self.file.internode.get(&format!("IN-{p}"))
    }

    fn raw_material(&self, key: &str) -> Option<&MaterialRaw> {
        self.file.material.get(key)
    }

    fn particle_poisson(&self, m: Option<&MaterialRaw>) -> Result<f64> {
        m.and_then(|m| m.poisson_ratio)
            .or_else(|| self.file.common.as_ref().and_then(|c| c.particle_poisson_ratio))
            .ok_or_else(|| self.missing("particle Poisson's ratio"))
    }

    fn check_p(p: usize) -> Result<()> {
        if (1..=10).contains(&p) {
            Ok(())
        } else {
            Err(LabError::Invalid(format!("internode IN-{p} does not exist (IN-1…IN-10)")))
        }
    }

    /// Skin particles (P?1, P?2) of IN-p: E_P of Table 7.1 or 5.4, density of Table 5.1.
    pub fn skin_material(&self, plant: &PlantData, p: usize) -> Result<MaterialDef> {
        Self::check_p(p)?;
        let base = self.raw_material("stalk_skin");
        let e = self.over(p).and_then(|o| o.skin_particle_youngs_modulus).or(base.map(|m| m.youngs_modulus)).ok_or_else(|| self.missing(&format!("skin particle E_P for IN-{p}")))?;
        Ok(MaterialDef { name: skin_material_name(p), youngs_modulus: e, poisson_ratio: self.particle_poisson(base)?, density: plant.internode(p)?.density })
    }

    /// Core particles (P?3) of IN-p (Section A, and Section B with the pith).
    pub fn core_material(&self, plant: &PlantData, p: usize) -> Result<MaterialDef> {
        Self::check_p(p)?;
        let base = self.raw_material("stalk_core");
        let e = self.over(p).and_then(|o| o.core_particle_youngs_modulus).or(base.map(|m| m.youngs_modulus)).ok_or_else(|| self.missing(&format!("core particle E_P for IN-{p}")))?;
        Ok(MaterialDef { name: core_material_name(p), youngs_modulus: e, poisson_ratio: self.particle_poisson(base)?, density: plant.internode(p)?.density })
    }

    /// Particles of node N-q (q = 1…11), density of its Table 5.1 row (= IN-q).
    pub fn node_material(&self, plant: &PlantData, q: usize) -> Result<MaterialDef> {
        let node = plant.node(q)?;
        let m = self.raw_material("node").ok_or_else(|| self.missing("[material.node]"))?;
        Ok(MaterialDef { name: node_material_name(q), youngs_modulus: m.youngs_modulus, poisson_ratio: self.particle_poisson(Some(m))?, density: node.density })
    }

    fn fixed_material(&self, key: &str) -> Result<MaterialDef> {
        let m = self.raw_material(key).ok_or_else(|| self.missing(&format!("[material.{key}]")))?;
        let density = m.density.ok_or_else(|| self.missing(&format!("density of material.{key}")))?;
        Ok(MaterialDef { name: key.to_string(), youngs_modulus: m.youngs_modulus, poisson_ratio: self.particle_poisson(Some(m))?, density })
    }

    /// Steel (S235) of the apparatus.
    pub fn steel(&self) -> Result<MaterialDef> {
        self.fixed_material("steel")
    }
    /// Polyethylene of the apparatus.
    pub fn polyethylene(&self) -> Result<MaterialDef> {
        self.fixed_material("polyethylene")
    }
    /// Shank particles.
    pub fn shank(&self) -> Result<MaterialDef> {
        self.fixed_material("shank")
    }
    /// The ear clump.
    pub fn ear(&self) -> Result<MaterialDef> {
        self.fixed_material("ear")
    }

    /// Plant-wide materials: steel, polyethylene, shank, ear.
    pub fn shared_materials(&self) -> Result<Vec<MaterialDef>> {
        Ok(vec![self.steel()?, self.polyethylene()?, self.shank()?, self.ear()?])
    }

    /// Everything internode p needs: skin, core (if it has one), node below (N-p) and above
    /// (N-(p+1)), then steel, polyethylene, shank, ear.
    pub fn materials(&self, plant: &PlantData, p: usize) -> Result<Vec<MaterialDef>> {
        let mut v = vec![self.skin_material(plant, p)?];
        if plant.internode(p)?.core_diameter_range.is_some() {
            v.push(self.core_material(plant, p)?);
        }
        v.push(self.node_material(plant, p)?);
        v.push(self.node_material(plant, p + 1)?);
        v.extend(self.shared_materials()?);
        Ok(v)
    }

    fn interaction(&self, keys: &[&str]) -> Result<&InteractionRaw> {
        keys.iter().find_map(|k| self.file.interaction.get(*k)).ok_or_else(|| self.missing(&format!("[interaction.{}]", keys.join(" | "))))
    }

    /// The interaction table of a list of materials (names as returned by this set:
    /// `skin.*`, `core.*`, `node.*`, `shank` = particles, `ear`, `steel`, `polyethylene`):
    /// particle–particle (also particle–ear, assumption 11), particle–geometry, ear–steel,
    /// ear–PE. Geometry–geometry pairs are left out; unknown names are an error.
    pub fn interactions_for(&self, materials: &[MaterialDef]) -> Result<Vec<InteractionDef>> {
        let pp = self.interaction(&["particle_particle"])?;
        let pg = self.interaction(&["particle_geometry"])?;
        let es = self.interaction(&["ear_steel", "ear_geometry"])?;
        let ep = self.interaction(&["ear_polyethylene", "ear_geometry"])?;
        let roles: Vec<Role> = materials
            .iter()
            .map(|m| role(&m.name).ok_or_else(|| LabError::Invalid(format!("material '{}' has no role in the plant's interaction table", m.name))))
            .collect::<Result<_>>()?;
        let mut out = Vec::new();
        for i in 0..materials.len() {
            for j in i..materials.len() {
                use Role::*;
                let raw = match (roles[i], roles[j]) {
                    (Particle, Particle) | (Particle, Ear) | (Ear, Particle) => pp,
                    (Particle, Steel | Polyethylene) | (Steel | Polyethylene, Particle) => pg,
                    (Ear, Steel) | (Steel, Ear) => es,
                    (Ear, Polyethylene) | (Polyethylene, Ear) => ep,
                    _ => continue,
                };
                // a skin–geometry pair may carry its internode's contact-modulus factor
                let skin = (1..=10).find(|&p| [&materials[i].name, &materials[j].name].contains(&&skin_material_name(p)));
                let modulus_scale = match (skin, roles[i], roles[j]) {
                    (Some(p), Particle, Steel | Polyethylene) | (Some(p), Steel | Polyethylene, Particle) => {
                        self.over(p).and_then(|o| o.skin_geometry_modulus_scale).unwrap_or(1.0)
                    }
                    _ => 1.0,
                };
                out.push(InteractionDef {
                    materials: [materials[i].name.clone(), materials[j].name.clone()],
                    restitution: raw.restitution,
                    static_friction: raw.static_friction,
                    rolling_friction: raw.rolling_friction,
                    modulus_scale,
                });
            }
        }
        Ok(out)
    }

    /// Interactions of [`materials`](Self::materials)`(plant, p)`.
    pub fn interactions(&self, plant: &PlantData, p: usize) -> Result<Vec<InteractionDef>> {
        self.interactions_for(&self.materials(plant, p)?)
    }

    /// One bond class for internode p (the per-internode entry of the file first, else the
    /// plant-wide `[bond_class.*]`), with `damping` = ι.
    pub fn bond_class(&self, kind: BondKind, p: usize) -> Result<BondClassDef> {
        Self::check_p(p)?;
        let over = self.over(p).and_then(|o| match kind {
            BondKind::SkinLongitudinal => o.skin_longitudinal.as_ref(),
            BondKind::SkinTransversal => o.skin_transversal.as_ref(),
            BondKind::Core => o.core.as_ref(),
            BondKind::SkinCore => o.skin_core.as_ref(),
            _ => None,
        });
        let raw = over.or_else(|| self.file.bond_class.get(kind.key())).ok_or_else(|| self.missing(&format!("bond class {} for IN-{p}", kind.key())))?;
        Ok(BondClassDef {
            name: kind.class_name(p),
            youngs_modulus: raw.youngs_modulus,
            poisson_ratio: raw.poisson_ratio,
            radius_multiplier: raw.radius_multiplier,
            tensile_strength: raw.tensile_strength,
            compressive_strength: raw.compressive_strength,
            shear_strength: raw.shear_strength,
            strength_cov: raw.strength_cov,
            damping: self.global_damping,
            plastic: raw.plastic.clone(),
            viscous_time: 0.0,
        })
    }

    /// The stalk classes of internode p: skin_longitudinal, skin_transversal, and for
    /// an internode with a core (Section A; Section B with the pith) core and skin_core
    /// (suffixed `.IN-p`).
    pub fn internode_bond_classes(&self, plant: &PlantData, p: usize) -> Result<Vec<BondClassDef>> {
        let mut v = vec![self.bond_class(BondKind::SkinLongitudinal, p)?, self.bond_class(BondKind::SkinTransversal, p)?];
        if plant.internode(p)?.core_diameter_range.is_some() {
            v.push(self.bond_class(BondKind::Core, p)?);
            v.push(self.bond_class(BondKind::SkinCore, p)?);
        }
        Ok(v)
    }

    /// All classes internode p can need: [`internode_bond_classes`](Self::internode_bond_classes)
    /// then node, stalk_shank, shank, shank_ear (plant-wide, unsuffixed: the files define
    /// them once, and the engine holds at most 32 classes).
    pub fn bond_classes(&self, plant: &PlantData, p: usize) -> Result<Vec<BondClassDef>> {
        let mut v = self.internode_bond_classes(plant, p)?;
        for k in [BondKind::Node, BondKind::StalkShank, BondKind::Shank, BondKind::ShankEar] {
            v.push(self.bond_class(k, p)?);
        }
        Ok(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `skin_geometry_modulus_scale` of an internode reaches its skin–steel and skin–PE pairs
    /// and nothing else; absent (IN-8 of the shipped set: Section B does not fit it), every
    /// pair has 1.
    #[test]
    fn skin_geometry_modulus_scale_reaches_only_the_skin_geometry_pairs() {
        let mut set = ParameterSet::load("calibrated-coarse").unwrap();
        let plant = set.plant().unwrap();
        assert!(set.interactions(&plant, 8).unwrap().iter().all(|i| i.modulus_scale == 1.0));
        set.file.internode.get_mut("IN-8").unwrap().skin_geometry_modulus_scale = Some(10.0);
        let inter = set.interactions(&plant, 8).unwrap();
        for i in &inter {
            let skin = i.materials.iter().any(|m| m == "skin.IN-8");
            let geometry = i.materials.iter().any(|m| m == "steel" || m == "polyethylene");
            let want = if skin && geometry { 10.0 } else { 1.0 };
            assert_eq!(i.modulus_scale, want, "{:?}", i.materials);
        }
        assert_eq!(inter.iter().filter(|i| i.modulus_scale == 10.0).count(), 2, "skin–steel and skin–PE");
    }

    /// `plastic = { … }` in an internode's bond table makes that class (and only it)
    /// elastic–plastic; a misspelt field is refused, not dropped.
    #[test]
    fn an_internode_bond_table_can_carry_the_plastic_law() {
        // the shipped set without its own plastic lines, then one for IN-4
        let elastic: String = CALIBRATED_COARSE_TOML.lines().filter(|l| !l.starts_with("plastic = ")).map(|l| format!("{l}\n")).collect();
        let head = "[internode.IN-4.skin_longitudinal]\n";
        assert!(elastic.contains(head));
        let with = |line: &str| elastic.replacen(head, &format!("{head}{line}\n"), 1);
        let text = with("plastic = { yield_stress = 1.4e7, hardening_modulus = -1.0e6 }");
        let file: SetFile = toml::from_str(&text).unwrap();
        let set = ParameterSet { name: "calibrated-coarse".into(), eta: 1.0, global_damping: 0.0, dt: 0.0, file };
        let pl = set.bond_class(BondKind::SkinLongitudinal, 4).unwrap().plastic.expect("IN-4 skin_longitudinal is plastic");
        assert_eq!((pl.yield_stress, pl.hardening_modulus, pl.axial, pl.bending), (1.4e7, -1.0e6, true, true));
        assert!(set.bond_class(BondKind::SkinTransversal, 4).unwrap().plastic.is_none());
        assert!(set.bond_class(BondKind::SkinLongitudinal, 5).unwrap().plastic.is_none(), "IN-4's law only");
        assert!(toml::from_str::<SetFile>(&with("plastic = { yield_strees = 1.4e7 }")).is_err());
        // the shipped set: every plastic line reaches its internode's class
        let shipped = ParameterSet::load("calibrated-coarse").unwrap();
        let plastic = (1..=10).filter(|&p| shipped.bond_class(BondKind::SkinLongitudinal, p).unwrap().plastic.is_some()).count();
        assert_eq!(plastic, CALIBRATED_COARSE_TOML.lines().filter(|l| l.starts_with("plastic = ")).count());
    }
}
