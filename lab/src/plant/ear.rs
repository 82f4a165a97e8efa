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

    /// Centre of mass along the axis from the butt end (m), of the sphere union.
    pub fn centre_of_mass(&self) -> f64 {
        let centres: Vec<maizedem_core::math::Vec3> = self.spheres.iter().map(|&(s, _)| maizedem_core::math::Vec3::new(s, 0.0, 0.0)).collect();
        let radii: Vec<f64> = self.spheres.iter().map(|&(_, r)| r).collect();
        maizedem_core::body::union_mass_properties(&centres, &radii, 96).1.x
    }

    /// The axis (in the x–z plane, butt end at the origin side) of the ear lying at rest on a
    /// horizontal plane: tilted until the two lowest spheres straddle the centre of mass. It
    /// rolls over the convex hull of its profile from the widest sphere towards the centre of
    /// mass; the tilt for Table 5.3 is ~1° tip down (resting on the spheres at 74 and 82 mm,
    /// the centre of mass at 77 mm).
    pub fn resting_axis(&self) -> [f64; 3] {
        let cm = self.centre_of_mass();
        let widest = (0..self.spheres.len()).fold(0, |k, i| if self.spheres[i].1 > self.spheres[k].1 { i } else { k });
        let (mut pivot, mut sin_tilt) = (widest, 0.0);
        // Tip down (sign +1) when the centre of mass lies tip-side of the pivot.
        let side = if cm > self.spheres[widest].0 { 1.0 } else { -1.0 };
        while side * (cm - self.spheres[pivot].0) > 0.0 {
            let (sp, rp) = self.spheres[pivot];
            // The next sphere to touch as the tilt grows: the least tilt at which it is as low
            // as the pivot (s_j sinθ + r_j = s_p sinθ + r_p along the tilted vertical).
            let next = (0..self.spheres.len())
                .filter(|&j| side * (self.spheres[j].0 - sp) > 0.0)
                .map(|j| (j, (rp - self.spheres[j].1) / (side * (self.spheres[j].0 - sp))))
                .filter(|&(_, t)| t >= sin_tilt)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            match next {
                Some((j, t)) => (pivot, sin_tilt) = (j, t),
                None => break,
            }
        }
        let s = side * sin_tilt;
        [(1.0 - s * s).sqrt(), 0.0, -s]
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
