//! TB — three-point bending (3.5, 5.2.3, Figure 3.3(c), 5.7(c)): the whole IN-p (without
//! its nodes) on two fixed steel support cylinders (d = 10 mm, span 100 mm, axes along y,
//! touching the sample's lowest point), loaded at mid-internode by a steel tool cylinder
//! (d = 10 mm) that starts just above the sample and moves down (−z) at
//! 300 mm/min × `rate` for the gap plus the 30 mm stroke (plus 2 %, so that 30 mm
//! counted from the preload is inside the run).
//!
//! Short internodes: the span stays 100 mm (the controlled parameter of the test). A
//! sample must be longer than the span to rest on both supports; the virtual IN-10 of
//! Table 5.1 is 106 mm, so its ends overhang the support axes by 3 mm only (the measured
//! IN-10 was 137 mm) and it slides off the supports at large deflection — as the thesis's
//! own virtual IN-10, which used the same Table 5.1 length. Internodes with length ≤ span
//! are refused (none in Table 5.1).
//!
//! Probes: `quasi_static_index`, `peak_force` (running maximum of the tool force = F_m of
//! Eq. 4.18 when the curve has passed its peak), `supports_force` (vertical force on the
//! two supports, negative = down).

use super::common::{body, cylinder_touch, extent, number, standard_probes, Common, Options, START_GAP};
use crate::error::{LabError, Result};
use crate::scenario::{Meta, ScenarioFile, ShapeDef};

/// The runs go this fraction of the stroke past it, so the work to the end of the stroke
/// counted from the 2 N preload is inside the run: the thin, soft IN-10 of a fitted set bends
/// more than 5 % of the stroke (1.5 mm) before it carries 2 N.
const TB_END_MARGIN: f64 = 0.15;

/// Default loading-rate factor of TB: 300 mm/min × 100 = 0.5 m/s. Quasi-static-ness depends
/// on the set's stiffness (wave speed ∝ √E): the calibrated-coarse set is 3–8× softer than
/// the reference set, and there halving 200 moved the peak by more than 5 %, hence 100
/// (lab/tests/quasi_static.rs checks 100 against 50). The rate effect is inertial (the
/// supports lag the tool), not contact damping. Figures: docs/numerics.md, "TB loading rate".
pub const DEFAULT_RATE: f64 = 100.0;

/// Fraction of the stability limit used for TB's time step (see SC's `DT_SAFETY`). 0.7: F_max
/// and DoP move less than another seed moves them (the post-peak branch scatters with any
/// change), in less wall time than 0.5, and TB is half the main job's run time. Figures:
/// docs/numerics.md, "TB time step"; docs/calibration.md item 18.
pub const DT_SAFETY: f64 = 0.7;

/// Build the TB scenario.
pub fn build(o: &Options) -> Result<ScenarioFile> {
    o.only(&["direction"])?;
    let c = Common::new(o, "TB", DEFAULT_RATE)?;
    let span = number(&c.app, "TB", "span_mm")? * 1e-3;
    let r_tool = 0.5e-3 * number(&c.app, "TB", "tool_diameter_mm")?;
    let r_sup = 0.5e-3 * number(&c.app, "TB", "support_diameter_mm")?;
    let cyl = number(&c.app, "TB", "cylinder_length_mm")? * 1e-3;
    let stroke = number(&c.app, "TB", "stroke_mm")? * 1e-3;
    let seg = c.sample(o, None)?;
    let (_, _, x_lo, x_hi) = extent(&seg);
    let len = x_hi - x_lo;
    if len <= span {
        return Err(LabError::Invalid(format!("TB: IN-{} is {:.1} mm long, not longer than the {:.0} mm span", o.internode, len * 1e3, span * 1e3)));
    }
    let x_mid = 0.5 * (x_lo + x_hi);
    // Supports touching the sample from below (the sample is symmetric about x_mid, so the
    // lower one sets both), the tool START_GAP above its first contact.
    let z_sup = cylinder_touch(&seg, x_mid - 0.5 * span, r_sup, false).min(cylinder_touch(&seg, x_mid + 0.5 * span, r_sup, false));
    let z_tool = cylinder_touch(&seg, x_mid, r_tool, true) + START_GAP;
    let steel = c.set.steel()?.name;
    let duration = (START_GAP + (1.0 + TB_END_MARGIN) * stroke) / c.speed;
    let support = |dx: f64| ShapeDef::Cylinder { center: [dx, 0.0, 0.0], axis: [0.0, 1.0, 0.0], radius: r_sup, length: cyl };
    let meta = Meta {
        name: c.name("TB", o, ""),
        description: format!(
            "Three-point bending of IN-{} ({:.1} mm long, d_IN {:.2} mm, {} spheres, no nodes; overhang {:.1} mm beyond each support axis): supports and tool steel cylinders d = {:.0} mm, span {:.0} mm, stroke {:.0} mm after a {:.1} mm gap (the run goes on {:.1} mm more); {}",
            o.internode,
            len * 1e3,
            seg.outer_diameter * 1e3,
            seg.sphere_count(),
            0.5 * (len - span) * 1e3,
            2e3 * r_tool,
            span * 1e3,
            stroke * 1e3,
            START_GAP * 1e3,
            TB_END_MARGIN * stroke * 1e3,
            c.accelerations(o)
        ),
        duration,
        tool: Some("tool".into()),
        tool_axis: Some([0.0, 0.0, -1.0]),
    };
    let mut f = seg.scenario_file(meta);
    f.numerics = c.numerics(o, DT_SAFETY);
    f.geometry = vec![
        body("supports", &steel, [x_mid, 0.0, z_sup], [0.0; 3], vec![support(-0.5 * span), support(0.5 * span)]),
        body(
            "tool",
            &steel,
            [x_mid, 0.0, z_tool],
            [0.0, 0.0, -c.speed],
            vec![ShapeDef::Cylinder { center: [0.0; 3], axis: [0.0, 1.0, 0.0], radius: r_tool, length: cyl }],
        ),
    ];
    f.outputs = standard_probes("supports", "support cylinders");
    Ok(f)
}
