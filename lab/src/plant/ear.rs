//! The ear (Table 5.3) and the shank (Table 5.2) from data/plant.toml.

use serde::Deserialize;

use crate::error::{LabError, Result};

#[derive(Deserialize)]
struct Raw {
    ear: RawEar,
    shank: RawShank,
}

#[derive(Deserialize)]
struct RawEar {
    length_coord_mm: Vec<f64>,
    radius_mm: Vec<f64>,
    mass_g: f64,
}

#[derive(Deserialize)]
struct RawShank {
    sphere_d_mm: f64,
    x_mm: Vec<f64>,
    y_mm: Vec<f64>,
}

/// The ear: 23 spheres on its axis (Table 5.3), one rigid clump.
#[derive(Clone, Debug, PartialEq)]
pub struct Ear {
    /// (position along the axis from the butt end, radius) of each sphere (m).
    pub spheres: Vec<(f64, f64)>,
    /// Mass (kg) (214.6 g, 5.2.1).
    pub mass: f64,
}

impl Ear {
    /// Read Table 5.3 from data/plant.toml.
    pub fn load() -> Result<Ear> {
        let raw: Raw = toml::from_str(include_str!("../../../data/plant.toml")).map_err(|e| LabError::Parse(format!("data/plant.toml: {e}")))?;
        if raw.ear.length_coord_mm.len() != raw.ear.radius_mm.len() {
            return Err(LabError::Invalid("data/plant.toml: [ear] length_coord_mm and radius_mm differ in length".into()));
        }
        Ok(Ear {
            spheres: raw.ear.length_coord_mm.iter().zip(&raw.ear.radius_mm).map(|(x, r)| (x * 1e-3, r * 1e-3)).collect(),
            mass: raw.ear.mass_g * 1e-3,
        })
    }

    /// Clump spheres [x, y, z, r] (m) for the axis through `origin` along unit `axis`
    /// (butt end at the origin side).
    pub fn clump_spheres(&self, origin: [f64; 3], axis: [f64; 3]) -> Vec<[f64; 4]> {
        self.spheres.iter().map(|&(s, r)| [origin[0] + axis[0] * s, origin[1] + axis[1] * s, origin[2] + axis[2] * s, r]).collect()
    }

    /// Lowest point below the origin plane for `axis` (m): min over spheres of (height − r).
    pub fn lowest(&self, axis: [f64; 3]) -> f64 {
        self.spheres.iter().map(|&(s, r)| axis[2] * s - r).fold(f64::INFINITY, f64::min)
    }
}

/// The shank: 10 spheres of d = 10.5 mm on the curve of Table 5.2.
#[derive(Clone, Debug, PartialEq)]
pub struct Shank {
    /// Sphere diameter (m).
    pub diameter: f64,
    /// Centres (x, y) in the Table 5.2 frame (m).
    pub centres: Vec<(f64, f64)>,
}

impl Shank {
    /// Read Table 5.2 from data/plant.toml.
    pub fn load() -> Result<Shank> {
        let raw: Raw = toml::from_str(include_str!("../../../data/plant.toml")).map_err(|e| LabError::Parse(format!("data/plant.toml: {e}")))?;
        Ok(Shank { diameter: raw.shank.sphere_d_mm * 1e-3, centres: raw.shank.x_mm.iter().zip(&raw.shank.y_mm).map(|(x, y)| (x * 1e-3, y * 1e-3)).collect() })
    }
}
