//! EC — ear collision (3.5, 5.2.3, Eq. 3.16): the ear, one rigid clump of 23 spheres
//! (Table 5.3, 214.6 g), dropped from H = 1 m (lowest point) onto a steel or polyethylene
//! sheet, axially (butt end down) or radially (axis horizontal). CR = √(h/H).
//!
//! The free fall is not stepped: the ear starts 1 mm above the sheet with the speed of a
//! 1 m fall, √(2 g (H − 1 mm)) (exact for a drag-free fall), and the run covers the impact
//! and the start of the rebound. Probes: the vertical velocity of the ear, its running
//! maximum (the rebound speed v_r just after the contact ends; gravity takes g·t_c ≈ 1e-5 m/s
//! off it during the ms-long contact), and the bounce height h = v_r² / 2g.

use super::{apparatus, number, probe, Options};
use crate::error::{LabError, Result};
use crate::plant::{Ear, ParameterSet};
use crate::scenario::{ClumpDef, GeometryDef, Meta, MotionDef, Numerics, OutputDef, ScenarioFile, ShapeDef};

/// Build the EC scenario.
pub fn build(o: &Options) -> Result<ScenarioFile> {
    o.only(&["sheet", "orientation"])?;
    let sheet = o.choice("sheet", &["steel", "polyethylene"])?;
    let orientation = o.choice("orientation", &["axial", "radial"])?;
    let set = ParameterSet::load(&o.set)?;
    let ear = Ear::load()?;
    let app = apparatus()?;
    let drop = number(&app, "EC", "drop_height_mm")? * 1e-3;
    let g = number(&app, "EC", "gravity_m_per_s2")?;
    let gap = 1e-3;
    let axis = if orientation == "axial" { [0.0, 0.0, 1.0] } else { [1.0, 0.0, 0.0] };
    // Put the lowest point of the ear `gap` above the sheet (z = 0).
    let z0 = gap - ear.lowest(axis);
    let speed = (2.0 * g * (drop - gap)).sqrt();
    let ear_mat = set.ear()?;
    let sheet_mat = if sheet == "steel" { set.steel()? } else { set.polyethylene()? };
    let materials = vec![ear_mat.clone(), sheet_mat.clone()];
    let interactions = set.interactions_for(&materials)?;
    let mut outputs: Vec<OutputDef> = vec![
        OutputDef { clump: Some("ear".into()), quantity: "velocity".into(), component: Some("z".into()), ..probe("ear_velocity_z", "m/s", "vertical velocity of the ear") },
        OutputDef { running_max: Some("ear_velocity_z".into()), ..probe("rebound_speed", "m/s", "largest upward speed after the impact") },
        OutputDef { geometry: Some("sheet".into()), quantity: "force".into(), component: Some("z".into()), ..probe("sheet_force", "N", "force of the ear on the sheet") },
        OutputDef { running_max: Some("sheet_force".into()), ..probe("peak_force", "N", "largest impact force") },
    ];
    outputs.push(OutputDef { clump: Some("ear".into()), quantity: "angular_velocity".into(), component: Some("norm".into()), ..probe("ear_spin", "rad/s", "angular speed of the ear") });
    Ok(ScenarioFile {
        scenario: Meta {
            name: format!("EC?sheet={sheet}&orientation={orientation}&set={}", o.set),
            description: format!(
                "Ear collision: ear ({} spheres, {:.1} g) dropped {drop} m {orientation} onto {sheet}; impact speed {speed:.4} m/s (parameter set {})",
                ear.spheres.len(),
                ear.mass * 1e3,
                o.set
            ),
            duration: 0.01,
            tool: None,
            tool_axis: None,
        },
        numerics: Numerics {
            dt: 0.0,
            dt_safety: 0.2,
            gravity: [0.0, 0.0, -g],
            density_scale: o.mass,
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
