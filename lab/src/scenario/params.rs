//! Named parameters of a scenario file (`bond_class.beam.youngs_modulus`, ...): one key type
//! that lists them, reads them and overrides them, so the list and the setter cannot drift.

use super::file::{BondClassDef, PlasticDef, ScenarioFile, Strength, StrengthDistributionDef};
use crate::error::{LabError, Result};

/// A field of `[[material]]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MaterialField {
    YoungsModulus,
    PoissonRatio,
    Density,
}

/// A field of `[[interaction]]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InteractionField {
    Restitution,
    StaticFriction,
    RollingFriction,
    ModulusScale,
}

/// A field of `[[bond_class]]` (the last four are those of its `plastic` law).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BondField {
    YoungsModulus,
    PoissonRatio,
    RadiusMultiplier,
    TensileStrength,
    CompressiveStrength,
    ShearStrength,
    StrengthCov,
    Damping,
    YieldStress,
    HardeningModulus,
    PlasticAxial,
    PlasticBending,
    ViscousTime,
}

/// One overridable parameter.
#[derive(Clone, Debug, PartialEq)]
pub enum ParameterKey {
    /// `scenario.duration`.
    Duration,
    /// `numerics.dt`.
    Dt,
    /// `numerics.dt_safety`.
    DtSafety,
    /// `numerics.density_scale`.
    DensityScale,
    /// `numerics.gravity_{x,y,z}`.
    Gravity(usize),
    /// `material.<name>.<field>`.
    Material(String, MaterialField),
    /// `interaction.<a>.<b>.<field>` (either order of the pair).
    Interaction([String; 2], InteractionField),
    /// `bond_class.<name>.<field>`.
    BondClass(String, BondField),
    /// `load.<name>.force_{x,y,z}` (false) or `torque_{x,y,z}` (true).
    Load(String, bool, usize),
    /// `numerics.bonded_contacts` (0 or 1): contacts in parallel with intact bonds.
    BondedContacts,
    /// `numerics.weibull_strengths` (0 or 1): Weibull instead of Gaussian bond strengths.
    WeibullStrengths,
}

const AXES: [&str; 3] = ["x", "y", "z"];

const MATERIAL_FIELDS: &[(MaterialField, &str, &str, &str)] = &[
    (MaterialField::YoungsModulus, "youngs_modulus", "Pa", "Young's modulus"),
    (MaterialField::PoissonRatio, "poisson_ratio", "1", "Poisson's ratio"),
    (MaterialField::Density, "density", "kg/m3", "density"),
];

const INTERACTION_FIELDS: &[(InteractionField, &str, &str, &str)] = &[
    (InteractionField::Restitution, "restitution", "1", "coefficient of restitution"),
    (InteractionField::StaticFriction, "static_friction", "1", "static friction"),
    (InteractionField::RollingFriction, "rolling_friction", "1", "rolling friction"),
    (InteractionField::ModulusScale, "modulus_scale", "1", "factor on the contact moduli E*, G*"),
];

/// The bond fields: the first `ELASTIC_BOND_FIELDS` of every class; then those of the plastic
/// law (`PLASTIC_BOND_FIELDS`), listed only for a class with one (setting one gives an elastic
/// class that law); then `viscous_time`, listed only for a class with a nonzero one.
const BOND_FIELDS: &[(BondField, &str, &str, &str)] = &[
    (BondField::YoungsModulus, "youngs_modulus", "Pa", "bond Young's modulus E_B"),
    (BondField::PoissonRatio, "poisson_ratio", "1", "bond Poisson's ratio"),
    (BondField::RadiusMultiplier, "radius_multiplier", "1", "bond radius multiplier"),
    (BondField::TensileStrength, "tensile_strength", "Pa", "mean tensile strength"),
    (BondField::CompressiveStrength, "compressive_strength", "Pa", "mean compressive strength"),
    (BondField::ShearStrength, "shear_strength", "Pa", "mean shear strength"),
    (BondField::StrengthCov, "strength_cov", "1", "coefficient of variation of all strengths"),
    (BondField::Damping, "damping", "1", "non-viscous damping"),
    (BondField::YieldStress, "yield_stress", "Pa", "yield stress"),
    (BondField::HardeningModulus, "hardening_modulus", "Pa", "plastic hardening modulus"),
    (BondField::PlasticAxial, "plastic_axial", "1", "axial force flows plastically (1) or not (0)"),
    (BondField::PlasticBending, "plastic_bending", "1", "bending moment flows plastically (1) or not (0)"),
    (BondField::ViscousTime, "viscous_time", "s", "retardation time of the Kelvin–Voigt law (0 = elastic)"),
];
/// The fields of the plastic law: listed for a class that has it.
const PLASTIC_BOND_FIELDS: std::ops::Range<usize> = 8..12;
const ELASTIC_BOND_FIELDS: usize = 8;

fn row<F: Copy + PartialEq>(table: &[(F, &'static str, &'static str, &'static str)], f: F) -> (&'static str, &'static str, &'static str) {
    let r = table.iter().find(|r| r.0 == f).expect("every field has a row");
    (r.1, r.2, r.3)
}

fn unit_desc(r: (&'static str, &'static str, &'static str)) -> (&'static str, &'static str) {
    (r.1, r.2)
}

fn by_word<F: Copy>(table: &[(F, &'static str, &'static str, &'static str)], word: &str) -> Option<F> {
    table.iter().find(|r| r.1 == word).map(|r| r.0)
}

fn same_pair(pair: &[String; 2], a: &str, b: &str) -> bool {
    (pair[0] == a && pair[1] == b) || (pair[0] == b && pair[1] == a)
}

impl ParameterKey {
    /// Every parameter of `file`, in a stable order (scenario, numerics, materials,
    /// interactions, bond classes, loads).
    pub fn all(file: &ScenarioFile) -> Vec<ParameterKey> {
        let mut out = vec![ParameterKey::Duration, ParameterKey::Dt, ParameterKey::DtSafety, ParameterKey::DensityScale];
        out.extend((0..3).map(ParameterKey::Gravity));
        out.extend([ParameterKey::BondedContacts, ParameterKey::WeibullStrengths]);
        for m in &file.materials {
            out.extend(MATERIAL_FIELDS.iter().map(|r| ParameterKey::Material(m.name.clone(), r.0)));
        }
        for i in &file.interactions {
            out.extend(INTERACTION_FIELDS.iter().map(|r| ParameterKey::Interaction(i.materials.clone(), r.0)));
        }
        for c in &file.bond_classes {
            let key = |r: &(BondField, &str, &str, &str)| ParameterKey::BondClass(c.name.clone(), r.0);
            out.extend(BOND_FIELDS[..ELASTIC_BOND_FIELDS].iter().map(key));
            if c.plastic.is_some() {
                out.extend(BOND_FIELDS[PLASTIC_BOND_FIELDS].iter().map(key));
            }
            if c.viscous_time != 0.0 {
                out.extend(BOND_FIELDS[PLASTIC_BOND_FIELDS.end..].iter().map(key));
            }
        }
        for l in &file.loads {
            for k in 0..3 {
                out.push(ParameterKey::Load(l.name.clone(), false, k));
                out.push(ParameterKey::Load(l.name.clone(), true, k));
            }
        }
        out
    }

    /// The key of a dotted name. Names of materials, classes and loads may contain dots (the
    /// plant's "skin.IN-4"): the section is the first segment, the field the last, the name
    /// everything between.
    pub fn parse(name: &str) -> Result<ParameterKey> {
        let unknown = || LabError::Unknown(format!("no parameter '{name}'"));
        let parts: Vec<&str> = name.split('.').collect();
        let (section, field, middle) = match parts.as_slice() {
            [s, rest @ .., f] => (*s, *f, rest.join(".")),
            _ => return Err(unknown()),
        };
        let axis = |c: &str| AXES.iter().position(|a| *a == c).ok_or_else(unknown);
        Ok(match (section, field) {
            ("scenario", "duration") if middle.is_empty() => ParameterKey::Duration,
            ("numerics", "dt") if middle.is_empty() => ParameterKey::Dt,
            ("numerics", "dt_safety") if middle.is_empty() => ParameterKey::DtSafety,
            ("numerics", "density_scale") if middle.is_empty() => ParameterKey::DensityScale,
            ("numerics", "bonded_contacts") if middle.is_empty() => ParameterKey::BondedContacts,
            ("numerics", "weibull_strengths") if middle.is_empty() => ParameterKey::WeibullStrengths,
            ("numerics", g) if middle.is_empty() && g.starts_with("gravity_") => ParameterKey::Gravity(axis(&g[8..])?),
            ("material", f) if !middle.is_empty() => ParameterKey::Material(middle, by_word(MATERIAL_FIELDS, f).ok_or_else(unknown)?),
            ("interaction", f) => {
                let field = by_word(INTERACTION_FIELDS, f).ok_or_else(unknown)?;
                // The pair is split where both halves name materials; kept whole here and
                // resolved against the file by `resolve_pair`.
                ParameterKey::Interaction([middle, String::new()], field)
            }
            ("bond_class", f) => ParameterKey::BondClass(middle, by_word(BOND_FIELDS, f).ok_or_else(unknown)?),
            ("load", f) => {
                if let Some(c) = f.strip_prefix("force_") {
                    ParameterKey::Load(middle, false, axis(c)?)
                } else if let Some(c) = f.strip_prefix("torque_") {
                    ParameterKey::Load(middle, true, axis(c)?)
                } else {
                    return Err(unknown());
                }
            }
            _ => return Err(unknown()),
        })
    }

    /// The dotted name.
    pub fn name(&self) -> String {
        match self {
            ParameterKey::Duration => "scenario.duration".into(),
            ParameterKey::Dt => "numerics.dt".into(),
            ParameterKey::DtSafety => "numerics.dt_safety".into(),
            ParameterKey::DensityScale => "numerics.density_scale".into(),
            ParameterKey::Gravity(k) => format!("numerics.gravity_{}", AXES[*k]),
            ParameterKey::Material(m, f) => format!("material.{m}.{}", row(MATERIAL_FIELDS, *f).0),
            ParameterKey::Interaction([a, b], f) if b.is_empty() => format!("interaction.{a}.{}", row(INTERACTION_FIELDS, *f).0),
            ParameterKey::Interaction([a, b], f) => format!("interaction.{a}.{b}.{}", row(INTERACTION_FIELDS, *f).0),
            ParameterKey::BondClass(c, f) => format!("bond_class.{c}.{}", row(BOND_FIELDS, *f).0),
            ParameterKey::Load(l, torque, k) => format!("load.{l}.{}_{}", if *torque { "torque" } else { "force" }, AXES[*k]),
            ParameterKey::BondedContacts => "numerics.bonded_contacts".into(),
            ParameterKey::WeibullStrengths => "numerics.weibull_strengths".into(),
        }
    }

    /// Unit and description.
    pub fn unit_and_description(&self) -> (&'static str, &'static str) {
        match self {
            ParameterKey::Duration => ("s", "suggested run length"),
            ParameterKey::Dt => ("s", "time step (0 = safety × stability limit)"),
            ParameterKey::DtSafety => ("1", "fraction of the stability limit when dt = 0"),
            ParameterKey::DensityScale => ("1", "density (mass) scaling factor"),
            ParameterKey::Gravity(_) => ("m/s2", "gravity component"),
            ParameterKey::Material(_, f) => unit_desc(row(MATERIAL_FIELDS, *f)),
            ParameterKey::Interaction(_, f) => unit_desc(row(INTERACTION_FIELDS, *f)),
            ParameterKey::BondClass(_, f) => unit_desc(row(BOND_FIELDS, *f)),
            ParameterKey::Load(_, false, _) => ("N", "external force"),
            ParameterKey::Load(_, true, _) => ("N.m", "external torque"),
            ParameterKey::BondedContacts => ("1", "contacts in parallel with intact bonds (1) or not (0)"),
            ParameterKey::WeibullStrengths => ("1", "Weibull (1) or Gaussian (0) bond strengths"),
        }
    }

    /// The value in `file` (None when the key names nothing in it).
    pub fn get(&self, file: &ScenarioFile) -> Option<f64> {
        Some(match self {
            ParameterKey::Duration => file.scenario.duration,
            ParameterKey::Dt => file.numerics.dt,
            ParameterKey::DtSafety => file.numerics.dt_safety,
            ParameterKey::DensityScale => file.numerics.density_scale,
            ParameterKey::Gravity(k) => file.numerics.gravity[*k],
            ParameterKey::Material(name, f) => {
                let m = file.materials.iter().find(|m| &m.name == name)?;
                match f {
                    MaterialField::YoungsModulus => m.youngs_modulus,
                    MaterialField::PoissonRatio => m.poisson_ratio,
                    MaterialField::Density => m.density,
                }
            }
            ParameterKey::Interaction(pair, f) => {
                let i = file.interactions.iter().find(|i| pair_matches(pair, &i.materials))?;
                match f {
                    InteractionField::Restitution => i.restitution,
                    InteractionField::StaticFriction => i.static_friction,
                    InteractionField::RollingFriction => i.rolling_friction,
                    InteractionField::ModulusScale => i.modulus_scale,
                }
            }
            ParameterKey::BondClass(name, f) => {
                let c = file.bond_classes.iter().find(|c| &c.name == name)?;
                let pl = c.plastic.as_ref();
                match f {
                    BondField::YoungsModulus => c.youngs_modulus,
                    BondField::PoissonRatio => c.poisson_ratio,
                    BondField::RadiusMultiplier => c.radius_multiplier,
                    BondField::TensileStrength => c.tensile_strength.value(),
                    BondField::CompressiveStrength => c.compressive_strength.value(),
                    BondField::ShearStrength => c.shear_strength.value(),
                    BondField::StrengthCov => c.strength_cov[0],
                    BondField::Damping => c.damping,
                    BondField::YieldStress => pl?.yield_stress,
                    BondField::HardeningModulus => pl?.hardening_modulus,
                    BondField::PlasticAxial => f64::from(u8::from(pl?.axial)),
                    BondField::PlasticBending => f64::from(u8::from(pl?.bending)),
                    BondField::ViscousTime => c.viscous_time,
                }
            }
            ParameterKey::BondedContacts => f64::from(u8::from(file.numerics.bonded_contacts)),
            ParameterKey::WeibullStrengths => f64::from(u8::from(file.numerics.strength_distribution == StrengthDistributionDef::Weibull)),
            ParameterKey::Load(name, torque, k) => {
                let l = file.loads.iter().find(|l| &l.name == name)?;
                if *torque {
                    l.torque[*k]
                } else {
                    l.force[*k]
                }
            }
        })
    }

    /// Write `value` into `file`; an error when the key names nothing in it or a flag is not
    /// 0 or 1. Range checks are the scenario's validation, run on the whole file after.
    pub fn set(&self, file: &mut ScenarioFile, value: f64) -> Result<()> {
        let unknown = || LabError::Unknown(format!("no parameter '{}'", self.name()));
        match self {
            ParameterKey::Duration => file.scenario.duration = value,
            ParameterKey::Dt => file.numerics.dt = value,
            ParameterKey::DtSafety => file.numerics.dt_safety = value,
            ParameterKey::DensityScale => file.numerics.density_scale = value,
            ParameterKey::Gravity(k) => file.numerics.gravity[*k] = value,
            ParameterKey::Material(name, f) => {
                let m = file.materials.iter_mut().find(|m| &m.name == name).ok_or_else(unknown)?;
                match f {
                    MaterialField::YoungsModulus => m.youngs_modulus = value,
                    MaterialField::PoissonRatio => m.poisson_ratio = value,
                    MaterialField::Density => m.density = value,
                }
            }
            ParameterKey::Interaction(pair, f) => {
                let i = file.interactions.iter_mut().find(|i| pair_matches(pair, &i.materials)).ok_or_else(unknown)?;
                match f {
                    InteractionField::Restitution => i.restitution = value,
                    InteractionField::StaticFriction => i.static_friction = value,
                    InteractionField::RollingFriction => i.rolling_friction = value,
                    InteractionField::ModulusScale => i.modulus_scale = value,
                }
            }
            ParameterKey::BondClass(name, f) => {
                let c = file.bond_classes.iter_mut().find(|c| &c.name == name).ok_or_else(unknown)?;
                let flag = || -> Result<bool> {
                    match value {
                        v if v == 0.0 => Ok(false),
                        v if v == 1.0 => Ok(true),
                        _ => Err(LabError::Invalid(format!("parameter {} = {value}: 1 (flows) or 0 (stays elastic)", self.name()))),
                    }
                };
                match f {
                    BondField::YoungsModulus => c.youngs_modulus = value,
                    BondField::PoissonRatio => c.poisson_ratio = value,
                    BondField::RadiusMultiplier => c.radius_multiplier = value,
                    BondField::TensileStrength => c.tensile_strength = Strength::Value(value),
                    BondField::CompressiveStrength => c.compressive_strength = Strength::Value(value),
                    BondField::ShearStrength => c.shear_strength = Strength::Value(value),
                    BondField::StrengthCov => c.strength_cov = [value; 3],
                    BondField::Damping => c.damping = value,
                    BondField::YieldStress => plastic(c).yield_stress = value,
                    BondField::HardeningModulus => plastic(c).hardening_modulus = value,
                    BondField::PlasticAxial => {
                        let v = flag()?;
                        plastic(c).axial = v
                    }
                    BondField::PlasticBending => {
                        let v = flag()?;
                        plastic(c).bending = v
                    }
                    BondField::ViscousTime => c.viscous_time = value,

                }
            }
            ParameterKey::BondedContacts => file.numerics.bonded_contacts = switch(self, value)?,
            ParameterKey::WeibullStrengths => {
                file.numerics.strength_distribution =
                    if switch(self, value)? { StrengthDistributionDef::Weibull } else { StrengthDistributionDef::Gaussian }
            }
            ParameterKey::Load(name, torque, k) => {
                let l = file.loads.iter_mut().find(|l| &l.name == name).ok_or_else(unknown)?;
                if *torque {
                    l.torque[*k] = value
                } else {
                    l.force[*k] = value
                }
            }
        }
        Ok(())
    }
}

/// A model switch's value: 1 (on) or 0 (off).
fn switch(key: &ParameterKey, value: f64) -> Result<bool> {
    match value {
        v if v == 0.0 => Ok(false),
        v if v == 1.0 => Ok(true),
        _ => Err(LabError::Invalid(format!("parameter {} = {value}: 1 (on) or 0 (off)", key.name()))),
    }
}

/// The plastic law of a class, an elastic class getting one that never yields.
fn plastic(c: &mut BondClassDef) -> &mut PlasticDef {
    c.plastic.get_or_insert(PlasticDef { yield_stress: f64::INFINITY, hardening_modulus: 0.0, axial: true, bending: true })
}

/// Whether a key's pair names `materials`: a listed key holds both names, a parsed one holds
/// "a.b" whole in its first slot (material names may contain dots).
fn pair_matches(pair: &[String; 2], materials: &[String; 2]) -> bool {
    if pair[1].is_empty() {
        pair[0] == format!("{}.{}", materials[0], materials[1]) || pair[0] == format!("{}.{}", materials[1], materials[0])
    } else {
        same_pair(materials, &pair[0], &pair[1])
    }
}

