//! CB — cantilever bending (3.5, 4.2.4, 5.2.3, 7.1): the stalk from N-1 to N-7 (IN-1 … IN-6
//! with their nodes, Section A + IN-6) clamped so that the 3rd node is on the axis of the
//! bending moment, bent by a cylinder of d = 10 mm that moves 200 mm transverse to the
//! stalk at 300 mm/min × `rate`.
//!
//! Frame: stalk axis +x (x = 0 at the lower side of N-1), the tool moves along −z.
//!
//! * Clamp: every sphere from the lower end up to the centre plane of N-3 is held fixed
//!   (the three clamps of the real test, whose positions the thesis does not give, hold
//!   IN-1 and IN-2; holding them rigidly puts the moment axis at N-3, the edge of the last
//!   clamp, as data/apparatus.toml describes).
//! * Tool: a steel cylinder (axis y, d 10 mm, [`TOOL_LENGTH`] long) touching the top of the
//!   stalk `span_mm` = 600 mm above the centre of N-3 (`load_at=span`, default; the span is
//!   the controlled parameter in data/apparatus.toml) or at the middle of IN-6
//!   (`load_at=middle`, ~621 mm with Table 5.1 lengths). The preload approach (2 N at
//!   10 mm/min) is left out: the tool starts touching.
//! * Rate: the default [`DEFAULT_RATE`] (72 m/s) keeps a coarse run short (run time:
//!   docs/numerics.md, "CB loading rate"), and is an impact, not a bending test:
//!   the tool cuts into IN-6 and loses contact after ~65 mm. Bending needs the stroke to take
//!   many first-mode periods (estimated ~0.08 s, ~2·10⁵ steps): rate ≲ 200 (1 m/s, ~2 h
//!   CPU) or ≲ 20 (~20 h). With gravity 0, density scaling by S with the rate divided by √S
//!   is the same run in stretched time (dt ∝ √S; bit for bit: lab test
//!   `density_scaling_is_rate_scaling_in_stretched_time`), so `mass` gains nothing here;
//!   both are in the name. The step is set by the bond network's translational rows at the
//!   node spheres (not by their rotational inertia: scaling every sphere's moment of inertia
//!   would lift dt by ≤ 1.18×, the node spheres' density by ≤ 1.31×), so no scaling that
//!   keeps the first bending mode makes a quasi-static run affordable; its cost, and the
//!   quasi-static check `cb_peak_is_rate_independent` (ignored for it): docs/numerics.md,
//!   "CB: what sets the time step and what a quasi-static run costs".
//!
//! Probes: peak force (running max of `tool_force`; the end `tool_force` over it is the
//! ultimate/peak ratio φ of 4.2.4), the quasi-static index.

use super::common::{apparatus, number, probe, quasi_static_probe, Options};
use crate::error::{LabError, Result};
use crate::plant::{segment, Layout, ParameterSet, PartKind};
use crate::scenario::{GeometryDef, Meta, MotionDef, Numerics, OutputDef, ScenarioFile, ShapeDef};

/// Default loading-rate factor (tool speed 300 mm/min × rate).
pub const DEFAULT_RATE: f64 = 14400.0;

/// Tool cylinder length (m): not given; longer than the largest diameter of IN-6 and wide
/// enough for the stalk to slide under it while it bends.
pub const TOOL_LENGTH: f64 = 0.06;

/// Fraction of the stability limit (dt = 0 in the file): the engine default.
pub const DT_SAFETY: f64 = 0.5;

/// Build the CB scenario.
pub fn build(o: &Options) -> Result<ScenarioFile> {
    o.only(&["load_at"])?;
    let load_at = o.choice("load_at", &["span", "middle"])?;
    let set = ParameterSet::load(&o.set)?;
    let plant = o.plant(&set)?;
    let app = apparatus()?;
    let mm = 1e-3;
    let span = number(&app, "CB", "span_mm")? * mm;
    let tool_d = number(&app, "CB", "tool_diameter_mm")? * mm;
    let real_speed = number(&app, "CB", "speed_mm_per_min")? * mm / 60.0;
    let stroke = number(&app, "CB", "stroke_mm")? * mm;
    let rate = o.rate.unwrap_or(DEFAULT_RATE);
    let speed = real_speed * rate;

    let layout = Layout::new(&plant, o.resolution, set.eta)?;
    let mut seg = segment(&set, &plant, o.resolution, layout.node_position(1)?, layout.node_position(7)?, o.seed)?;
    seg.merge_identical_materials();
    let part = |k: PartKind| seg.parts.iter().find(|p| p.kind == k).ok_or_else(|| LabError::Invalid(format!("CB: the stalk segment has no {k:?}")));
    let n3 = part(PartKind::Node(3))?;
    let x_n3 = 0.5 * (n3.x_range.0 + n3.x_range.1);
    let in6 = part(PartKind::Internode(6))?;
    let x_mid6 = 0.5 * (in6.x_range.0 + in6.x_range.1);
    let r6 = 0.5 * in6.outer_diameter;
    let x_tool = if load_at == "span" { x_n3 + span } else { x_mid6 };
    if !(x_tool > in6.x_range.0 && x_tool < in6.x_range.1) {
        return Err(LabError::Invalid(format!("CB: the tool at {:.1} mm lies outside IN-6 ({:.1}–{:.1} mm)", x_tool / mm, in6.x_range.0 / mm, in6.x_range.1 / mm)));
    }
    let mut fixed = 0;
    for s in &mut seg.spheres {
        if s.position[0] <= x_n3 + 1e-9 {
            s.motion = MotionDef::Fixed;
            fixed += 1;
        }
    }
    let steel = set.steel()?;
    let duration = stroke / speed;
    let n_spheres = seg.spheres.len();
    let name = format!("CB?resolution={}&set={}&load_at={load_at}&rate={rate}&mass={}&seed={}{}", o.resolution.name(), o.set, o.mass, o.seed, o.pith_suffix());
    let description = format!(
        "Cantilever bending of N-1…N-7 (IN-1…IN-6, {} spheres, {} held up to N-3): d {} mm cylinder {:.1} mm above N-3 ({:+.1} mm from mid IN-6), stroke {} mm at {} mm/min × rate {rate} = {:.3} m/s; density scale {}; parameter set {}",
        n_spheres,
        fixed,
        tool_d / mm,
        (x_tool - x_n3) / mm,
        (x_tool - x_mid6) / mm,
        stroke / mm,
        real_speed / mm * 60.0,
        speed,
        o.mass,
        o.set
    );
    let mut f = seg.scenario_file(Meta { name, description, duration, tool: Some("tool".into()), tool_axis: Some([0.0, 0.0, -1.0]) });
    f.numerics = Numerics { dt: 0.0, dt_safety: DT_SAFETY, gravity: [0.0; 3], density_scale: o.mass, seed: o.seed, mesh_contacts: set.mesh_contacts(), ..Numerics::default() };
    f.geometry = vec![GeometryDef {
        name: "tool".into(),
        material: steel.name.clone(),
        position: [x_tool, 0.0, r6 + 0.5 * tool_d],
        velocity: [0.0, 0.0, -speed],
        angular_velocity: [0.0; 3],
        shapes: vec![ShapeDef::Cylinder { center: [0.0; 3], axis: [0.0, 1.0, 0.0], radius: 0.5 * tool_d, length: TOOL_LENGTH }],
    }];
    let outputs: Vec<OutputDef> = vec![
        OutputDef { running_max: Some("tool_force".into()), ..probe("peak_force", "N", "largest bending force F_m^CB") },
        quasi_static_probe(),
    ];
    f.outputs = outputs;
    Ok(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builds_with_the_clamp_and_the_tool_on_in6() {
        let f = build(&Options::default()).unwrap();
        assert!(f.spheres.iter().any(|s| s.motion == MotionDef::Fixed));
        assert!(f.spheres.iter().any(|s| s.motion == MotionDef::Free));
        assert!(f.materials.len() <= maizedem_core::material::MAX_MATERIALS, "{} materials", f.materials.len());
        assert!(build(&Options::parse("load_at=middle").unwrap()).is_ok());
        assert!(build(&Options::parse("load_at=tip").unwrap()).is_err());
    }
}
