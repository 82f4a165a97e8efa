//! DC — dynamic cutting (3.5, 5.2.3, 6.1.3, 7.1): a blade at the real speed of 3.5 m/s on a
//! straight path (5.2.3: the pendulum arc is replaced by a line) through an internode
//! sample held at both ends, between support sheets with about 6 mm gap to the blade on
//! each side. The cutting work is the work of the blade on the sample (`tool_work`, the
//! force–displacement integral; the pendulum of Eq. 3.14 measured the same energy).
//!
//! Frame: stalk axis +x (the sample from x = 0 to its length), the blade moves along −z,
//! the blade's plane is y–z at the middle of the sample (x_c), its edge along y.
//!
//! * Sample: `length` mm (default [`DEFAULT_LENGTH_MM`]) from the middle of IN-p, or
//!   `length=full` (the whole internode without nodes, as the real test; ~3.6× the spheres).
//!   `ends=fixed` (default): the spheres of the first and last skin layer (skin and core whose
//!   centre lies in that slab) are held ("fixed at both ends without local deformation", 3.5).
//!   `ends=free` holds nothing (the supports alone carry the sample). With fixed ends the
//!   3 mm blade has to push the rigid skin columns apart (bonds cannot fail in compression),
//!   the faces stay clamped and friction (μ_P-G 0.9) keeps the force at ~0.66 kN (IN-4) to
//!   ~1.2 kN (IN-1) for the whole passage; free ends let the force fall off after the cut
//!   as in 6.1.3.
//! * Supports (5.2.3: four flat planes; layout assumed in data/apparatus.toml): on each side
//!   of the blade a backing face (the sheet the blade pushes the stalk against, its normal
//!   against the blade motion, touching the underside of the stalk) for |x − x_c| ≥ g and
//!   the sheet's edge face facing the blade at |x − x_c| = g below it, g = t/2 + 6 mm. They
//!   are finite: each face is one triangle (a half-space wall would cross the blade's path),
//!   laid so that no triangle edge runs through the contact zone except the support edge.
//! * Blade: a triangle mesh, single-bevel wedge (thickness t, edge angle α, height H and
//!   width from data/apparatus.toml, all assumed there): flat face at x_c − t/2, bevel to the
//!   back face x_c + t/2. `edge=sharp` (default) is the bare mesh; `edge=round` adds the
//!   apparatus edge radius as a cylinder along the edge with the faces starting at its
//!   tangent lines (a sphere on a shared mesh edge touches both triangles, i.e. gets two
//!   contacts; the cylinder takes the edge contact alone until the overlap reaches about the
//!   edge radius).
//! * Motion: the blade starts 1 mm above the stalk and travels 1 mm + `travel_mm` (110 mm,
//!   past the last contact at ~95 mm of 7.1) at 3.5 m/s; duration = travel / speed.
//!
//! Gravity 0 (5.3). Rate scaling is refused (the test is dynamic); `mass` is accepted and
//! named (it changes the dynamics of a dynamic test — for studies only).
//! Probes: peak force (running max of `tool_force`), support force, quasi-static index.

use std::f64::consts::PI;

use super::common::{apparatus, number, probe, quasi_static_probe, Options};
use crate::error::{LabError, Result};
use crate::plant::{internode_sample, ParameterSet};
use crate::scenario::{GeometryDef, Meta, MotionDef, Numerics, OutputDef, ScenarioFile, ShapeDef};

/// Default sample length (mm): the blade (3 mm) and both 6 mm gaps span 15 mm; 50 mm (as SC)
/// leaves about 15 mm of sample on each support before the fixed end layer.
pub const DEFAULT_LENGTH_MM: f64 = 50.0;

/// Clearance between the blade's edge and the top of the stalk at the start (m).
const START_GAP: f64 = 1e-3;

/// Extent of each support face along y and along the stalk (m): larger than the sample.
const SUPPORT_HALF_WIDTH: f64 = 0.06;
const SUPPORT_LENGTH: f64 = 0.15;
/// Depth of the support edge faces (slot walls) below the stalk (m): past the blade's travel.
const SLOT_DEPTH: f64 = 0.15;

/// The blade cross-section (x, z) in the body frame, lowest point at z = 0, and the edge
/// cylinder (centre x, z, radius) when rounded.
struct Blade {
    /// Lower end of the flat face (x = −t/2).
    flat_low: [f64; 2],
    /// Lower end of the bevel face.
    bevel_low: [f64; 2],
    /// Upper end of the bevel face = lower end of the back face (x = +t/2).
    bevel_top: [f64; 2],
    /// Height (top face at z = h).
    h: f64,
    /// Half thickness.
    half_t: f64,
    /// Edge cylinder (centre x, centre z, radius).
    round: Option<[f64; 3]>,
}

impl Blade {
    fn new(t: f64, alpha: f64, h: f64, rho: Option<f64>) -> Blade {
        let half_t = 0.5 * t;
        // Sharp edge E = (−t/2, 0); bevel direction (sin α, cos α); outward bevel normal
        // (cos α, −sin α); the bevel meets the back face at z = t cot α.
        let bevel_top_z = t / alpha.tan();
        match rho {
            None => Blade { flat_low: [-half_t, 0.0], bevel_low: [-half_t, 0.0], bevel_top: [half_t, bevel_top_z], h, half_t, round: None },
            Some(r) => {
                // Circle inscribed in the wedge: centre on the bisector at r / sin(α/2) from E.
                let cz = r / (0.5 * alpha).tan();
                let shift = cz - r; // lowest point of the circle to z = 0
                let c = [-half_t + r, cz - shift];
                let flat_low = [-half_t, c[1]];
                let bevel_low = [c[0] + r * alpha.cos(), c[1] - r * alpha.sin()];
                Blade { flat_low, bevel_low, bevel_top: [half_t, bevel_top_z - shift], h: h - shift, half_t, round: Some([c[0], c[1], r]) }
            }
        }
    }

    /// Shapes: mesh faces (flat, bevel, back, top, two end caps) and the edge cylinder.
    fn shapes(&self, width: f64) -> Vec<ShapeDef> {
        let w = 0.5 * width;
        // Cross-section polygon, counter-clockwise in (x, z): flat_low → bevel_low → bevel_top
        // → back top → flat top. (flat_low = bevel_low for the sharp edge.)
        let mut poly: Vec<[f64; 2]> = vec![self.flat_low];
        if self.round.is_some() {
            poly.push(self.bevel_low);
        }
        poly.push(self.bevel_top);
        poly.push([self.half_t, self.h]);
        poly.push([-self.half_t, self.h]);
        let n = poly.len();
        let mut vertices = Vec::new();
        for side in [-w, w] {
            for p in &poly {
                vertices.push([p[0], side, p[1]]);
            }
        }
        let mut triangles = Vec::new();
        // Side faces between consecutive polygon points, except the gap at the round edge
        // (flat_low → bevel_low is the cylinder).
        for k in 0..n {
            let k1 = (k + 1) % n;
            if self.round.is_some() && k == 0 {
                continue;
            }
            triangles.push([k, k1, n + k1]);
            triangles.push([k, n + k1, n + k]);
        }
        // End caps (fans), never touched by the stalk.
        for k in 1..n - 1 {
            triangles.push([0, k, k + 1]);
            triangles.push([n, n + k + 1, n + k]);
        }
        let mut shapes = vec![ShapeDef::Mesh { vertices, triangles }];
        if let Some([cx, cz, r]) = self.round {
            shapes.push(ShapeDef::Cylinder { center: [cx, 0.0, cz], axis: [0.0, 1.0, 0.0], radius: r, length: width });
        }
        shapes
    }
}

/// The supports in the world frame: for each side s = ±1 a backing triangle at z = z_top
/// with its edge on the slot line x = x_c + s g and its apex away from the slot, and a slot
/// wall triangle in the plane x = x_c + s g below z_top.
fn supports(x_c: f64, g: f64, z_top: f64) -> Vec<ShapeDef> {
    let (yw, l, dz) = (SUPPORT_HALF_WIDTH, SUPPORT_LENGTH, SLOT_DEPTH);
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for s in [-1.0, 1.0] {
        let xe = x_c + s * g;
        let b = vertices.len();
        // Backing face: edge (xe, ±yw), apex (xe + s 2l, 0): covers |y| < yw (1 − |x − xe|/2l).
        vertices.push([xe, -yw, z_top]);
        vertices.push([xe, yw, z_top]);
        vertices.push([xe + s * 2.0 * l, 0.0, z_top]);
        triangles.push([b, b + 1, b + 2]);
        // Slot wall: top edge on the support edge line, apex at depth 2 dz.
        let c = vertices.len();
        vertices.push([xe, -yw, z_top]);
        vertices.push([xe, yw, z_top]);
        vertices.push([xe, 0.0, z_top - 2.0 * dz]);
        triangles.push([c, c + 1, c + 2]);
    }
    vec![ShapeDef::Mesh { vertices, triangles }]
}

/// Build the DC scenario.
pub fn build(o: &Options) -> Result<ScenarioFile> {
    o.only(&["length", "edge", "ends"])?;
    let edge = o.choice("edge", &["sharp", "round"])?;
    let ends = o.choice("ends", &["fixed", "free"])?;
    if o.rate.is_some_and(|r| r != 1.0) {
        return Err(LabError::Invalid("DC runs at the real blade speed (3.5 m/s, a dynamic test): rate scaling is not offered".into()));
    }
    // None = the whole internode.
    let length_mm: Option<f64> = match o.extra.get("length").map(|s| s.as_str()) {
        None => Some(DEFAULT_LENGTH_MM),
        Some("full") => None,
        Some(v) => Some(v.parse::<f64>().ok().filter(|l| l.is_finite() && *l > 0.0).ok_or_else(|| LabError::Invalid(format!("DC length = '{v}' is neither 'full' nor a positive number of mm")))?),
    };
    let length_name = length_mm.map_or("full".to_string(), |l| format!("{l}"));
    let set = ParameterSet::load(&o.set)?;
    let plant = o.plant(&set)?;
    let app = apparatus()?;
    let mm = 1e-3;
    let speed = number(&app, "DC", "blade_speed_m_per_s")?;
    let gap = number(&app, "DC", "support_gap_mm")? * mm;
    let t = number(&app, "DC", "blade_thickness_mm")? * mm;
    let alpha = number(&app, "DC", "blade_edge_angle_deg")?.to_radians();
    let rho = number(&app, "DC", "blade_edge_radius_mm")? * mm;
    let height = number(&app, "DC", "blade_height_mm")? * mm;
    let width = number(&app, "DC", "blade_width_mm")? * mm;
    let travel = number(&app, "DC", "travel_mm")? * mm;
    if !(alpha > 0.0 && alpha < 0.5 * PI && t > 0.0 && height > t / alpha.tan() && width > 0.0) {
        return Err(LabError::Invalid("data/apparatus.toml [DC]: blade thickness, edge angle and height do not make a wedge".into()));
    }

    // Skin and core keep their own materials even when equal (reference set), so that an
    // override of one (calibration) does not change the other.
    let mut seg = internode_sample(&set, &plant, o.resolution, o.internode, length_mm.map(|l| l * mm), o.seed)?;
    let first = seg.parts.iter().find(|p| p.layers > 0).ok_or_else(|| LabError::Invalid("DC: empty sample".into()))?;
    let d_p = first.particle_diameter;
    let (len, r_out) = (seg.length, 0.5 * seg.outer_diameter);
    // Hold the end layers (skin and core with the centre in the first / last layer slab).
    let mut fixed = 0;
    for s in &mut seg.spheres {
        if ends == "fixed" && (s.position[0] < d_p || s.position[0] > len - d_p) {
            s.motion = MotionDef::Fixed;
            fixed += 1;
        }
    }
    let x_c = 0.5 * len;
    let half_gap = 0.5 * t + gap;
    if 0.5 * len <= half_gap + d_p {
        return Err(LabError::Invalid(format!("DC: a {length_name} mm sample does not reach past the supports (±{:.1} mm) and its fixed end layer", (half_gap + d_p) / mm)));
    }
    let steel = set.steel()?;
    let blade = Blade::new(t, alpha, height, if edge == "round" { Some(rho) } else { None });
    let z0 = r_out + START_GAP;
    let distance = START_GAP + travel;
    let duration = distance / speed;
    let n_spheres = seg.spheres.len();

    let name = format!("DC?internode={}&resolution={}&set={}&length={length_name}&edge={edge}&ends={ends}&mass={}&seed={}{}", o.internode, o.resolution.name(), o.set, o.mass, o.seed, o.pith_suffix());
    let description = format!(
        "Dynamic cutting of IN-{} (sample length {} mm from mid-internode, {:.1} mm modelled, d {:.2} mm, {} spheres, {} held in the end layers): {edge}-edged blade ({} mm, {:.0}°, {} mm high) at the real speed {} m/s (no rate scaling) over {:.0} mm, supports {} mm from the blade; density scale {}; parameter set {}",
        o.internode,
        length_name,
        len / mm,
        2.0 * r_out / mm,
        n_spheres,
        fixed,
        t / mm,
        alpha.to_degrees(),
        height / mm,
        speed,
        distance / mm,
        gap / mm,
        o.mass,
        o.set
    );
    let mut f = seg.scenario_file(Meta { name, description, duration, tool: Some("blade".into()), tool_axis: Some([0.0, 0.0, -1.0]) });
    f.numerics = Numerics { dt: 0.0, dt_safety: DT_SAFETY, gravity: [0.0; 3], density_scale: o.mass, seed: o.seed, mesh_contacts: set.mesh_contacts(), ..Numerics::default() };
    f.geometry = vec![
        GeometryDef { name: "blade".into(), material: steel.name.clone(), position: [x_c, 0.0, z0], velocity: [0.0, 0.0, -speed], angular_velocity: [0.0; 3], shapes: blade.shapes(width) },
        GeometryDef { name: "supports".into(), material: steel.name.clone(), position: [0.0; 3], velocity: [0.0; 3], angular_velocity: [0.0; 3], shapes: supports(x_c, half_gap, -r_out) },
    ];
    let outputs: Vec<OutputDef> = vec![
        OutputDef { running_max: Some("tool_force".into()), ..probe("peak_force", "N", "largest cutting force (F_m^DC)") },
        OutputDef { geometry: Some("supports".into()), quantity: "force".into(), component: Some("z".into()), ..probe("support_force", "N", "force of the sample on the supports along z") },
        quasi_static_probe(),
    ];
    f.outputs = outputs;
    Ok(f)
}

/// Fraction of the stability limit (dt = 0 in the file): the blade hits the sample at 3.5 m/s
/// and Hertz contacts stiffen with overlap.
pub const DT_SAFETY: f64 = 0.3;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{MeshContactsDef, Scenario};

    #[test]
    fn builds_and_holds_the_ends() {
        let f = build(&Options::parse("internode=4").unwrap()).unwrap();
        assert!(f.spheres.iter().any(|s| s.motion == MotionDef::Fixed));
        assert_eq!(f.scenario.tool.as_deref(), Some("blade"));
        assert!(build(&Options::parse("rate=10").unwrap()).is_err());
        assert!(build(&Options::parse("length=10").unwrap()).is_err());
        assert!(build(&Options::parse("edge=round").unwrap()).is_ok());
        let free = build(&Options::parse("ends=free&length=full").unwrap()).unwrap();
        assert!(free.spheres.iter().all(|s| s.motion == MotionDef::Free));
        assert!(free.spheres.len() > f.spheres.len());
    }

    /// A sphere pressed onto the shared edge of two triangles is one touch: one contact
    /// (core `shadowed_on_mesh`; before, each triangle pushed with the full overlap).
    #[test]
    fn shared_mesh_edge_gives_one_contact() {
        let text = |mesh_contacts: &str| {
            format!(
                r#"
[scenario]
name = "edge"
duration = 1e-5
[numerics]
mesh_contacts = "{mesh_contacts}"
[[material]]
name = "m"
youngs_modulus = 1e8
poisson_ratio = 0.3
density = 1000
[[sphere]]
position = [0.0, 0.0, 0.0009]
radius = 0.001
material = "m"
[[geometry]]
name = "g"
material = "m"
shapes = [{{ mesh = {{ vertices = [[-0.01, -0.01, 0.0], [0.01, -0.01, 0.0], [0.01, 0.01, 0.0], [-0.01, 0.01, 0.0]], triangles = [[0, 1, 2], [0, 2, 3]] }} }}]
"#
            )
        };
        for (mode, want) in [("merged", 1.0), ("per_triangle", 2.0)] {
            let s = Scenario::from_toml_str(&text(mode)).unwrap();
            let mut run = crate::Run::build(&s).unwrap();
            run.step(1).unwrap();
            let k = run.output_index("geometry_contacts").unwrap();
            assert_eq!(run.output(k).unwrap(), want, "{mode}: sphere on the diagonal of a split square");
        }
        assert!(Scenario::from_toml_str(&text("twice")).is_err(), "an unknown mesh_contacts passed");
        // The calibrated set was fitted with per-triangle contacts and says so; the thesis's
        // sets count a touch once.
        for (q, want) in [("", MeshContactsDef::PerTriangle), ("set=reference", MeshContactsDef::Merged), ("set=calibrated-thesis", MeshContactsDef::Merged)] {
            assert_eq!(build(&Options::parse(q).unwrap()).unwrap().numerics.mesh_contacts, want, "DC {q}");
            assert_eq!(super::super::ed::build(&Options::parse(q).unwrap()).unwrap().numerics.mesh_contacts, want, "ED {q}");
        }
    }
}
