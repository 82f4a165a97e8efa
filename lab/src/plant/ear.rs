//! The ear (Table 5.3) and the shank (Table 5.2) from data/plant.toml, and [`hang`]: the
//! shank grown from the stalk and the ear hanging from it at its measured position (5.2.1).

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
    placement: RawPlacement,
}

#[derive(Deserialize)]
struct RawPlacement {
    cm_height_above_soil_cm: f64,
    cm_distance_from_stalk_axis_cm: f64,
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
    /// Height of the hanging ear's centre of mass above the soil (m) (93.99 cm, 5.2.1).
    pub cm_height: f64,
    /// Distance of the hanging ear's centre of mass from the stalk axis (m) (9.42 cm, 5.2.1).
    pub cm_radial: f64,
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
            cm_height: raw.ear.placement.cm_height_above_soil_cm * 1e-2,
            cm_radial: raw.ear.placement.cm_distance_from_stalk_axis_cm * 1e-2,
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

/// The internode the shank grows from, in the frame of [`hang`] (Z up the stalk axis, the
/// axis at X = Y = 0).
#[derive(Clone, Copy, Debug)]
pub struct ShankSite {
    /// Radius of the skin envelope (m): half the outer diameter.
    pub skin_radius: f64,
    /// Skin particle diameter (m).
    pub skin_particle_diameter: f64,
    /// Height of the internode's lower and upper end (m).
    pub span: (f64, f64),
}

/// The shank and the hanging ear placed on the stalk, in the frame of [`ShankSite`]: the
/// shank and the ear axis in the X–Z plane on the +X side.
#[derive(Clone, Debug, PartialEq)]
pub struct HangingEar {
    /// Shank sphere centres #1…#10 (m).
    pub shank: Vec<[f64; 3]>,
    /// Shank sphere radius (m).
    pub shank_radius: f64,
    /// The ear's clump spheres [x, y, z, r] (m).
    pub ear: Vec<[f64; 4]>,
    /// Ear axis tilt below horizontal (rad).
    pub tilt: f64,
}

/// Grow the shank (Table 5.2) from `site` and hang the ear (Table 5.3) from its sphere #10
/// so that the ear's centre of mass is `ear.cm_radial` from the stalk axis and, if the
/// internode is long enough, at height `cm_height` (m, in the site's frame; 5.2.1).
///
/// **Shank (assumed frame of Table 5.2).** data/plant.toml reads Table 5.2 as X radially
/// outward, Y up along the stalk, origin at the shank base on the skin. Read literally
/// (centre at R + X), spheres #1–#5 (X = 0.9…4.6 mm < r = 5.25 mm) would sink up to 4.4 mm
/// into the skin, unbonded: the start would explode. So the curve is shifted outward by
/// r_sh − X₁: centre k at radius R + r_sh + (X_k − X₁), height base + Y_k, so #1 rests on the
/// skin envelope and the others are clear of it.
///
/// **Ear.** Axis in the X–Z plane, butt towards #10, tilted down-outward. #10 sits on the ear
/// axis behind the butt at centre distance d₁ from ear sphere 1, in the middle of the window
/// where bond formation at `eta` bonds #10 to sphere 1 only
/// (η (r₁₀ + r₂) − (s₂ − s₁) ≤ d₁ < η (r₁₀ + r₁); 28.6…31.4 mm at η = 1.15). The tilt is
/// solved so that the centre of mass of the sphere union is `ear.cm_radial` from the axis.
/// The base height is set for the wanted centre-of-mass height, clamped to keep #1 one skin
/// layer (plus a shank radius) inside the internode's span.
pub fn hang(ear: &Ear, shank: &Shank, eta: f64, site: &ShankSite, cm_height: f64) -> Result<HangingEar> {
    if shank.centres.len() < 2 || ear.spheres.len() < 2 {
        return Err(LabError::Invalid("hanging the ear needs at least 2 shank and 2 ear spheres".into()));
    }
    let rs = 0.5 * shank.diameter;
    let (x1, y1) = shank.centres[0];
    let (x10, y10) = shank.centres[shank.centres.len() - 1];
    let radial = |x: f64| site.skin_radius + rs + (x - x1);
    // #10 to ear sphere 1: inside η reach of sphere 1, outside that of sphere 2, no overlap.
    let (s1, ra1) = ear.spheres[0];
    let (s2, ra2) = ear.spheres[1];
    let lo = (eta * (rs + ra2) - (s2 - s1)).max(rs + ra1);
    let hi = eta * (rs + ra1);
    if lo >= hi {
        return Err(LabError::Invalid(format!("no distance bonds shank #10 to ear sphere 1 alone at η = {eta}")));
    }
    let d1 = 0.5 * (lo + hi);
    let s10 = s1 - d1; // axis coordinate of #10's centre
    // The clump's own centre of mass (the engine's, of the sphere union), so that the
    // simulated ear has it where 5.2.1 puts it.
    let lever = ear.centre_of_mass() - s10;
    let cos_t = (ear.cm_radial - radial(x10)) / lever;
    if !(0.0..=1.0).contains(&cos_t) {
        return Err(LabError::Invalid(format!("the ear cannot reach its centre of mass {} m from the stalk axis", ear.cm_radial)));
    }
    let sin_t = (1.0 - cos_t * cos_t).sqrt();
    let axis = [cos_t, 0.0, -sin_t];
    let base_wanted = cm_height - y10 + lever * sin_t;
    let (span_lo, span_hi) = site.span;
    let margin = 0.5 * site.skin_particle_diameter + rs + 0.5 * site.skin_particle_diameter;
    let base = base_wanted.clamp(span_lo + margin - y1, span_hi - margin - y1);
    let p10 = [radial(x10), 0.0, base + y10];
    let origin = [p10[0] - axis[0] * s10, 0.0, p10[2] - axis[2] * s10];
    Ok(HangingEar {
        shank: shank.centres.iter().map(|&(x, y)| [radial(x), 0.0, base + y]).collect(),
        shank_radius: rs,
        ear: ear.clump_spheres(origin, axis),
        tilt: cos_t.acos(),
    })
}
