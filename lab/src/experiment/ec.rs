//! EC — ear collision (3.5, 5.2.3, Eq. 3.16): the ear, one rigid clump of 23 spheres
//! (Table 5.3, 214.6 g), dropped from H = 1 m (lowest point) onto a steel or polyethylene
//! sheet, axially (butt end down) or radially (lying as it rests on a flat sheet: the axis
//! ~1° tip down, `Ear::resting_axis`). CR = √(h/H).
//!
//! The free fall is not stepped: the ear starts touching the sheet with the speed of a 1 m
//! fall, √(2 g H) (exact for a drag-free fall). The run then covers the impact and the whole
//! first flight, √(2H/g) covers it for any CR ≤ 1, and the bounce height is what the camera
//! measured (3.5: the marked centre of mass): the highest rise of the ear's centre of mass
//! above where the impact began, a running maximum over every step.
//!
//! Why not the rebound speed: the Hertz–Mindlin dashpot is not clamped (it pulls at the end
//! of a rebound, which is what makes CR = e), so the upward speed peaks *inside* the contact
//! and falls before the ear leaves. Its running maximum is the clamped model's CR, 0.42 for
//! e = 0.338 instead of 0.338. A radial drop may strike several times within a few ms (the
//! ear rocks on its near-equal sphere radii), and the apex counts them all, as the camera did.
//!
//! Lying on its side the ear's spheres engage one after another, so its summed contact force
//! stiffens faster than one Hertz contact's δ^1.5, and E.6's dashpot damps it more: per sphere
//! (`ear_restitution=spheres`, the thesis's model) a radial drop bounces 8–10 % lower than an
//! axial one at the same e, where the measured CRs are equal. `ear_restitution=body` (the
//! default of a set with `[model] ear_body_restitution`, as calibrated-coarse) damps the ear
//! as one body (core `ClumpRestitution::Body`).

use super::common::{apparatus, number, probe, Options};
use crate::error::{LabError, Result};
use crate::plant::{Ear, ParameterSet};
use crate::scenario::{ClumpDef, GeometryDef, Meta, MotionDef, Numerics, OutputDef, ScenarioFile, ShapeDef};

/// Build the EC scenario.
pub fn build(o: &Options) -> Result<ScenarioFile> {
    o.only(&["sheet", "orientation", "ear_restitution"])?;
    let sheet = o.choice("sheet", &["steel", "polyethylene"])?;
    let orientation = o.choice("orientation", &["axial", "radial"])?;
    let set = ParameterSet::load(&o.set)?;
    let clump_restitution = o.ear_restitution(&set)?;
    let ear = Ear::load()?;
    let app = apparatus()?;
    let drop = number(&app, "EC", "drop_height_mm")? * 1e-3;
    let g = number(&app, "EC", "gravity_m_per_s2")?;
    // Radial: lying as it rests on the sheet. With the axis exactly horizontal the virtual ear
    // lands on its widest sphere, 12 mm butt-side of its centre of mass, and rocks.
    let axis = if orientation == "axial" { [0.0, 0.0, 1.0] } else { ear.resting_axis() };
    // The lowest point of the ear on the sheet (z = 0), at the end of the fall.
    let z0 = -ear.lowest(axis);
    let speed = (2.0 * g * drop).sqrt();
    // The first flight ends by 2·CR·√(2H/g); its apex comes by CR·√(2H/g) ≤ √(2H/g).
    let duration = 1.05 * (2.0 * drop / g).sqrt();
    let ear_mat = set.ear()?;
    let sheet_mat = if sheet == "steel" { set.steel()? } else { set.polyethylene()? };
    let materials = vec![ear_mat.clone(), sheet_mat.clone()];
    let interactions = set.interactions_for(&materials)?;
    let mut outputs: Vec<OutputDef> = vec![
        OutputDef { clump: Some("ear".into()), quantity: "velocity".into(), component: Some("z".into()), ..probe("ear_velocity_z", "m/s", "vertical velocity of the ear") },
        OutputDef { clump: Some("ear".into()), quantity: "displacement".into(), component: Some("z".into()), ..probe("ear_rise", "m", "height of the ear's centre of mass above where the impact began") },
        OutputDef { running_max: Some("ear_rise".into()), ..probe("bounce_height", "m", "first bounce height h: the highest rise of the centre of mass (CR = √(h/H), Eq. 3.16)") },
        OutputDef { geometry: Some("sheet".into()), quantity: "force".into(), component: Some("z".into()), ..probe("sheet_force", "N", "force of the ear on the sheet") },
        OutputDef { running_max: Some("sheet_force".into()), ..probe("peak_force", "N", "largest impact force") },
    ];
    outputs.push(OutputDef { clump: Some("ear".into()), quantity: "angular_velocity".into(), component: Some("norm".into()), ..probe("ear_spin", "rad/s", "angular speed of the ear") });
    Ok(ScenarioFile {
        scenario: Meta {
            name: format!("EC?sheet={sheet}&orientation={orientation}&set={}{}", o.set, o.ear_restitution_suffix()),
            description: format!(
                "Ear collision: ear ({} spheres, {:.1} g) dropped {drop} m {orientation} onto {sheet}; impact speed {speed:.4} m/s (parameter set {})",
                ear.spheres.len(),
                ear.mass * 1e3,
                o.set
            ),
            duration,
            tool: None,
            tool_axis: None,
        },
        numerics: Numerics {
            dt: 0.0,
            dt_safety: 0.2,
            gravity: [0.0, 0.0, -g],
            density_scale: o.mass,
            clump_restitution,
            mesh_contacts: set.mesh_contacts(),
            ..Numerics::default()
        },
        capacity: Default::default(),
        materials,
        interactions,
        bond_classes: Vec::new(),
        spheres: Vec::new(),
        chains: Vec::new(),
        clumps: vec![ClumpDef {
            name: "ear".into(),
            spheres: ear.clump_spheres([0.0, 0.0, z0], axis),
            material: ear_mat.name.clone(),
            type_id: 0,
            mass: Some(ear.mass),
            motion: MotionDef::Free,
            velocity: [0.0, 0.0, -speed],
            angular_velocity: [0.0; 3],
        }],
        bonds: Default::default(),
        geometry: vec![GeometryDef {
            name: "sheet".into(),
            material: sheet_mat.name.clone(),
            position: [0.0; 3],
            velocity: [0.0; 3],
            angular_velocity: [0.0; 3],
            shapes: vec![ShapeDef::Plane { point: [0.0; 3], normal: [0.0, 0.0, 1.0] }],
        }],
        loads: Vec::new(),
        rigid_drives: Vec::new(),
        inputs: Vec::new(),
        outputs,
        checks: Vec::new(),
    })
    .map_err(|e: LabError| e)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::ClumpRestitutionDef;
    use crate::Scenario;

    /// Bounce height (m) of one drop and the ear–sheet restitution it used.
    fn drop(sheet: &str, orientation: &str) -> (f64, f64) {
        drop_with(sheet, orientation, "")
    }

    /// `drop` with more options (`&key=value…`).
    fn drop_with(sheet: &str, orientation: &str, more: &str) -> (f64, f64) {
        let f = build(&Options::parse(&format!("sheet={sheet}&orientation={orientation}{more}")).unwrap()).unwrap();
        let e = f.interactions.iter().find(|i| i.materials.contains(&f.materials[0].name) && i.materials.contains(&f.materials[1].name)).unwrap().restitution;
        let mut run = crate::Run::build(&Scenario::from_file(f.clone()).unwrap()).unwrap();
        run.advance_to(f.scenario.duration).unwrap();
        (run.output(run.output_index("bounce_height").unwrap()).unwrap(), e)
    }

    #[test]
    fn resting_axis_lies_on_two_spheres_either_side_of_the_centre_of_mass() {
        let ear = Ear::load().unwrap();
        let a = ear.resting_axis();
        let cm = ear.centre_of_mass();
        assert!((cm - 0.0770).abs() < 0.5e-3, "centre of mass {cm} m (plant.toml: 77.0 mm, derived)");
        let tilt = (-a[2]).asin().to_degrees();
        assert!(tilt > 0.5 && tilt < 2.0, "tilt {tilt}° (tip down)");
        let low = ear.lowest(a);
        let touching: Vec<f64> = ear.spheres.iter().filter(|&&(s, r)| a[2] * s - r < low + 1e-9).map(|&(s, _)| s).collect();
        assert_eq!(touching.len(), 2, "spheres on the plane at {touching:?}");
        assert!(touching[0] < cm && cm < touching[1], "{touching:?} around {cm}");
    }

    /// A butt-down drop is one central impact, so CR = e exactly in the model (core e2); the
    /// bounce must be e²H. The old probe (the running maximum of the upward speed) gave
    /// 180 mm for e = 0.338, H = 1 m, e²H = 114 mm.
    #[test]
    fn axial_bounce_is_e_squared_h() {
        for sheet in ["steel", "polyethylene"] {
            let (h, e) = drop(sheet, "axial");
            let rel = h / (e * e) - 1.0;
            eprintln!("{sheet} axial: h = {:.2} mm, e²H = {:.2} mm ({:+.2} %)", h * 1e3, e * e * 1e3, 100.0 * rel);
            assert!(rel.abs() < 0.01, "{sheet}: h {h} vs e²H {} ({rel:+.4})", e * e);
        }
    }

    /// The measured CR does not depend on the direction (4.2.6: the radial bounce is 0 % /
    /// +4.9 % off the axial one on steel / polyethylene). Lying on its side, the ear's spheres
    /// engage one after another, and E.6's dashpot, set for one Hertz contact, damps that
    /// stiffening curve more: per sphere the radial drop bounces more than 6 % lower; the
    /// shipped set damps the ear as one body (`[model] ear_body_restitution`), which brings it
    /// within 5 %. Figures: docs/numerics.md, "EC: the radial against the axial bounce".
    #[test]
    fn radial_bounce_is_near_the_axial_one_as_one_body() {
        for sheet in ["steel", "polyethylene"] {
            let gap = |more: &str| {
                let (axial, _) = drop_with(sheet, "axial", more);
                let (radial, _) = drop_with(sheet, "radial", more);
                eprintln!("{sheet}{more}: axial {:.1} mm, radial {:.1} mm ({:+.1} %)", axial * 1e3, radial * 1e3, 100.0 * (radial / axial - 1.0));
                radial / axial - 1.0
            };
            let (body, spheres) = (gap(""), gap("&ear_restitution=spheres"));
            assert!(body.abs() < 0.05, "{sheet}: radial {body:+.4} off the axial bounce as one body");
            assert!(spheres < -0.06, "{sheet}: per sphere the radial bounce is only {spheres:+.4} off the axial one");
            assert!(body.abs() < 0.6 * spheres.abs(), "{sheet}: body {body:+.4} vs per sphere {spheres:+.4}");
        }
    }

    #[test]
    fn ear_restitution_is_the_sets_unless_given() {
        let numerics = |q: &str| build(&Options::parse(q).unwrap()).unwrap().numerics.clump_restitution;
        assert_eq!(numerics("sheet=steel"), ClumpRestitutionDef::Body); // calibrated-coarse: [model] ear_body_restitution
        assert_eq!(numerics("sheet=steel&set=reference"), ClumpRestitutionDef::Spheres);
        assert_eq!(numerics("sheet=steel&set=reference&ear_restitution=body"), ClumpRestitutionDef::Body);
        let f = build(&Options::parse("sheet=steel&ear_restitution=spheres").unwrap()).unwrap();
        assert_eq!(f.numerics.clump_restitution, ClumpRestitutionDef::Spheres);
        assert!(f.scenario.name.ends_with("&ear_restitution=spheres"), "{}", f.scenario.name);
        assert!(build(&Options::parse("sheet=steel&ear_restitution=soft").unwrap()).is_err());
    }
}
