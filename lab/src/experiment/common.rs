//! What the experiments share: their options, the apparatus data, the parts SC, LC and TB
//! have in common (sample, tool bodies, probes, numerics).

use std::collections::BTreeMap;

use crate::error::{LabError, Result};
use crate::plant::{internode_sample, ParameterSet, PlantData, Resolution, StalkSegment};
use crate::scenario::{ClumpRestitutionDef, GeometryDef, Numerics, OutputDef, ShapeDef};

/// Options of an experiment (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Internode p (1…10).
    pub internode: usize,
    /// Particle resolution.
    pub resolution: Resolution,
    /// Parameter set name.
    pub set: String,
    /// Loading-rate factor (None = the experiment's default).
    pub rate: Option<f64>,
    /// Density scaling factor.
    pub mass: f64,
    /// Seed.
    pub seed: u64,
    /// Section B pith on/off (None = the parameter set's `[model] section_b_pith`).
    pub pith: Option<bool>,
    /// Experiment-specific options.
    pub extra: BTreeMap<String, String>,
}

impl Default for Options {
    fn default() -> Self {
        Options { internode: 4, resolution: Resolution::Coarse, set: default_set(Resolution::Coarse).into(), rate: None, mass: 1.0, seed: 0, pith: None, extra: BTreeMap::new() }
    }
}

impl Options {
    /// Parse `key=value&key=value`.
    pub fn parse(query: &str) -> Result<Options> {
        let mut o = Options::default();
        let mut set_given = false;
        for item in query.split('&').filter(|s| !s.is_empty()) {
            let (k, v) = item.split_once('=').ok_or_else(|| LabError::Parse(format!("experiment option '{item}' is not key=value")))?;
            let num = |v: &str| v.parse::<f64>().map_err(|_| LabError::Invalid(format!("experiment option {k} = '{v}' is not a number")));
            match k {
                "internode" => {
                    let p = v.trim_start_matches("IN-").parse::<usize>().map_err(|_| LabError::Invalid(format!("internode '{v}' is not 1…10")))?;
                    if !(1..=10).contains(&p) {
                        return Err(LabError::Invalid(format!("internode {p} is not 1…10")));
                    }
                    o.internode = p;
                }
                "resolution" => {
                    o.resolution = match v {
                        "coarse" => Resolution::Coarse,
                        "thesis" => Resolution::Thesis,
                        _ => return Err(LabError::Invalid(format!("resolution '{v}' is not coarse or thesis"))),
                    }
                }
                "set" => {
                    o.set = v.to_string();
                    set_given = true;
                }
                "rate" => {
                    let r = num(v)?;
                    if !(r >= 1.0 && r.is_finite()) {
                        return Err(LabError::Invalid(format!("rate = {r}: the loading-rate factor must be ≥ 1")));
                    }
                    o.rate = Some(r);
                }
                "mass" => {
                    let m = num(v)?;
                    if !(m >= 1.0 && m.is_finite()) {
                        return Err(LabError::Invalid(format!("mass = {m}: the density scaling factor must be ≥ 1")));
                    }
                    o.mass = m;
                }
                "pith" => {
                    o.pith = Some(match v {
                        "1" => true,
                        "0" => false,
                        _ => return Err(LabError::Invalid(format!("pith = '{v}' is not 0 or 1"))),
                    })
                }
                "seed" => o.seed = v.parse().map_err(|_| LabError::Invalid(format!("seed '{v}' is not an integer")))?,
                _ => {
                    o.extra.insert(k.to_string(), v.to_string());
                }
            }
        }
        if !set_given {
            o.set = default_set(o.resolution).to_string();
        }
        Ok(o)
    }

    /// The plant to build: [`ParameterSet::plant`], with the Section B pith switched by
    /// `pith` when given.
    pub fn plant(&self, set: &ParameterSet) -> Result<PlantData> {
        match self.pith {
            None => set.plant(),
            Some(true) => Ok(PlantData::load()?.with_section_b_pith()),
            Some(false) => PlantData::load(),
        }
    }

    /// `&pith=1` / `&pith=0` for the scenario name when the option was given, else "".
    pub fn pith_suffix(&self) -> &'static str {
        match self.pith {
            None => "",
            Some(true) => "&pith=1",
            Some(false) => "&pith=0",
        }
    }

    /// An experiment-specific option, with its allowed values and default.
    pub fn choice(&self, key: &str, allowed: &[&str]) -> Result<String> {
        match self.extra.get(key) {
            None => Ok(allowed[0].to_string()),
            Some(v) if allowed.contains(&v.as_str()) => Ok(v.clone()),
            Some(v) => Err(LabError::Invalid(format!("option {key} = '{v}' is not one of {}", allowed.join(", ")))),
        }
    }

    /// The `numerics.clump_restitution` of a run with the ear: the option `ear_restitution`
    /// (`body` | `spheres`) when given, else the set's `[model] ear_body_restitution`.
    pub fn ear_restitution(&self, set: &ParameterSet) -> Result<ClumpRestitutionDef> {
        let body = match self.extra.get("ear_restitution") {
            None => set.ear_body_restitution(),
            Some(_) => self.choice("ear_restitution", &["spheres", "body"])? == "body",
        };
        Ok(if body { ClumpRestitutionDef::Body } else { ClumpRestitutionDef::Spheres })
    }

    /// `&ear_restitution=…` for the scenario name when the option was given, else "".
    pub fn ear_restitution_suffix(&self) -> String {
        self.extra.get("ear_restitution").map(|v| format!("&ear_restitution={v}")).unwrap_or_default()
    }

    /// Refuse options the experiment does not know.
    pub fn only(&self, known: &[&str]) -> Result<()> {
        for k in self.extra.keys() {
            if !known.contains(&k.as_str()) {
                return Err(LabError::Unknown(format!("experiment option '{k}' (known here: {})", known.join(", "))));
            }
        }
        Ok(())
    }
}

/// The parameter set calibrated for a resolution: the default of `set`. A set fitted for one
/// particle size is not valid for another (docs/calibration.md).
pub fn default_set(resolution: Resolution) -> &'static str {
    match resolution {
        Resolution::Coarse => "calibrated-coarse",
        Resolution::Thesis => "calibrated-thesis",
    }
}

/// The apparatus data (data/apparatus.toml).
pub fn apparatus() -> Result<toml::Table> {
    toml::from_str(include_str!("../../../data/apparatus.toml")).map_err(|e| LabError::Parse(format!("data/apparatus.toml: {e}")))
}

/// A number from an apparatus section.
pub fn number(t: &toml::Table, section: &str, key: &str) -> Result<f64> {
    let v = t.get(section).and_then(|s| s.get(key)).ok_or_else(|| LabError::Invalid(format!("data/apparatus.toml: [{section}] {key} missing")))?;
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64)).ok_or_else(|| LabError::Invalid(format!("data/apparatus.toml: [{section}] {key} is not a number")))
}

/// A probe output with only the fields an experiment needs set.
pub fn probe(name: &str, unit: &str, description: &str) -> OutputDef {
    OutputDef {
        name: name.into(),
        particle: None,
        geometry: None,
        bond: None,
        clump: None,
        all_bonds: false,
        running_max: None,
        time_positive: None,
        sample_of: None,
        at: None,
        change_of: None,
        ratio_of: None,
        block_mean_of: None,
        window: None,
        quantity: String::new(),
        component: None,
        unit: unit.into(),
        description: description.into(),
    }
}

/// The quasi-static indicator: kinetic energy over the work the tool has done.
pub fn quasi_static_probe() -> OutputDef {
    OutputDef {
        ratio_of: Some(["kinetic_energy".into(), "tool_work".into()]),
        ..probe("quasi_static_index", "1", "kinetic energy / tool work (quasi-static when ≪ 1)")
    }
}

/// Gap (m) between the tool and the sample at the start.
pub const START_GAP: f64 = 0.2e-3;

/// The runs go this fraction past the end point (κ = 0.75, the TB stroke), so that the end
/// point counted from the preload (reached a little after the gap; later with a soft set)
/// is inside the run. The validation drops a feature whose end point the run misses.
pub const END_MARGIN: f64 = 0.05;

/// Everything SC, LC and TB share.
pub struct Common {
    /// Parameter set.
    pub set: ParameterSet,
    /// Plant data.
    pub plant: PlantData,
    /// Apparatus table.
    pub app: toml::Table,
    /// Loading-rate factor used.
    pub rate: f64,
    /// Real test speed (m/s).
    pub real_speed: f64,
    /// Tool speed in the run (m/s) = real × rate.
    pub speed: f64,
    /// Loading direction (degrees, option `direction`, default 0): the sample is turned by
    /// it about its axis before the tool loads it along −z (5.3.1: 0°, 45°, 90°, 135°).
    pub direction_deg: f64,
}

impl Common {
    /// Load the data of experiment `section` with its real `speed_mm_per_min`.
    pub fn new(o: &Options, section: &str, default_rate: f64) -> Result<Common> {
        let set = ParameterSet::load(&o.set)?;
        let plant = o.plant(&set)?;
        let app = apparatus()?;
        let rate = o.rate.unwrap_or(default_rate);
        let real_speed = number(&app, section, "speed_mm_per_min")? * 1e-3 / 60.0;
        let direction_deg = match o.extra.get("direction") {
            None => 0.0,
            Some(v) => v.parse::<f64>().ok().filter(|a| a.is_finite()).ok_or_else(|| LabError::Invalid(format!("{section} direction = '{v}' is not an angle in degrees")))?,
        };
        Ok(Common { set, plant, app, rate, real_speed, speed: real_speed * rate, direction_deg })
    }

    /// The sample of IN-p (`length_m`: None = the whole internode), turned to the loading
    /// direction.
    pub fn sample(&self, o: &Options, length_m: Option<f64>) -> Result<StalkSegment> {
        let mut seg = internode_sample(&self.set, &self.plant, o.resolution, o.internode, length_m, o.seed)?;
        if self.direction_deg != 0.0 {
            seg.turn_about_axis(self.direction_deg.to_radians());
        }
        Ok(seg)
    }

    /// The scenario name with every option.
    pub fn name(&self, exp: &str, o: &Options, extra: &str) -> String {
        format!(
            "{exp}?internode={}&resolution={}&set={}&rate={}&mass={}&seed={}{}{}{extra}",
            o.internode,
            o.resolution.name(),
            o.set,
            self.rate,
            o.mass,
            o.seed,
            o.pith_suffix(),
            if self.direction_deg != 0.0 { format!("&direction={}", self.direction_deg) } else { String::new() }
        )
    }

    /// The accelerations, for the description.
    pub fn accelerations(&self, o: &Options) -> String {
        format!(
            "tool speed {:.4} m/s = real test speed {} mm/min × rate {}, density scale {}, parameter set {}, resolution {}, loading direction {}°",
            self.speed,
            self.real_speed * 60e3,
            self.rate,
            o.mass,
            o.set,
            o.resolution.name(),
            self.direction_deg
        )
    }

    /// Numerics: dt = `dt_safety` × the stability limit, symplectic Euler, no gravity (5.3:
    /// only the tool loads the specimen), density scale = `mass`.
    pub fn numerics(&self, o: &Options, dt_safety: f64) -> Numerics {
        Numerics { dt: 0.0, dt_safety, gravity: [0.0; 3], density_scale: o.mass, skin: 0.0, seed: o.seed, mesh_contacts: self.set.mesh_contacts().into(), ..Numerics::default() }
    }
}

/// Lowest and highest point (z ∓ r) and the axial extent (x ∓ r) of a segment.
pub fn extent(seg: &StalkSegment) -> (f64, f64, f64, f64) {
    let mut e = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for s in &seg.spheres {
        e.0 = e.0.min(s.position[2] - s.radius);
        e.1 = e.1.max(s.position[2] + s.radius);
        e.2 = e.2.min(s.position[0] - s.radius);
        e.3 = e.3.max(s.position[0] + s.radius);
    }
    e
}

/// Axis height of a cylinder (`radius`, axis along y, at `x`) that just touches the
/// segment without overlap: from above (`above`) the highest sphere contact, from below the
/// lowest. Over the groove between two layers this differs from the sample's top (bottom)
/// ± radius (by 0.4 mm for the 1 mm LC edge on the coarse IN-4).
pub fn cylinder_touch(seg: &StalkSegment, x: f64, radius: f64, above: bool) -> f64 {
    let mut z = if above { f64::NEG_INFINITY } else { f64::INFINITY };
    for s in &seg.spheres {
        let (dx, reach) = (s.position[0] - x, radius + s.radius);
        if dx.abs() < reach {
            let h = (reach * reach - dx * dx).sqrt();
            z = if above { z.max(s.position[2] + h) } else { z.min(s.position[2] - h) };
        }
    }
    z
}

/// A fixed or moving steel body.
pub fn body(name: &str, material: &str, position: [f64; 3], velocity: [f64; 3], shapes: Vec<ShapeDef>) -> GeometryDef {
    GeometryDef { name: name.into(), material: material.into(), position, velocity, angular_velocity: [0.0; 3], shapes }
}

/// The probes every stalk experiment reports: quasi-static index, peak tool force, and the
/// vertical force on the fixed body `fixed`.
pub fn standard_probes(fixed: &str, fixed_what: &str) -> Vec<OutputDef> {
    vec![
        quasi_static_probe(),
        OutputDef { running_max: Some("tool_force".into()), ..probe("peak_force", "N", "largest tool force so far") },
        OutputDef {
            geometry: Some(fixed.into()),
            quantity: "force".into(),
            component: Some("z".into()),
            ..probe(&format!("{fixed}_force"), "N", &format!("vertical force of the sample on the {fixed_what} (negative = down; ≈ −tool_force in equilibrium)"))
        },
    ]
}

