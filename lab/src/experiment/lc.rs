//! LC — local transversal compression (3.5, 5.2.3, Figure 3.3(b), 5.7(b)): the whole IN-p
//! (without its nodes) on a fixed flat steel plane (at the sample's lowest point), loaded
//! at mid-internode by a steel edge plunger whose edge line is along y (perpendicular to
//! the stalk axis, data/apparatus.toml `edge_orientation`), moving down (−z) at
//! 300 mm/min × `rate` from just above the sample until κ = s / d_IN = 0.75 (Eq. 3.13)
//! counted from the preload (the run covers the gap plus 0.83 d_IN).
//!
//! The plunger (option `edge`):
//! * `wedge` (default): the rounded edge, a cylinder of the edge radius (1 mm, assumed in
//!   data/apparatus.toml) and length 50 mm, plus the two flat flanks of the 60° wedge
//!   (assumed there too) as triangles tangent to it. At κ = 0.75 the plunger is 0.75 d_IN
//!   deep, far past the 0.5 mm rounded tip, so the flanks carry much of the load.
//!   Limitation: the engine sums the contacts of every shape, so a sphere touching the
//!   cylinder and a flank near their tangent line feels both (up to twice the force there).
//! * `cylinder`: the rounded edge alone (no flanks).
//!
//! Probes: `quasi_static_index`, `peak_force` (running maximum of the tool force; F_m of
//! Eq. 4.14 is the force at κ = 0.75), `bottom_plate_force` (negative = down).

use super::common::{body, cylinder_touch, extent, number, standard_probes, Common, Options, START_GAP};
use crate::error::Result;
use crate::plant::{PlantData, Section};
use crate::scenario::{Meta, ScenarioFile, ShapeDef};

/// Default loading-rate factor of LC in Section A: 300 mm/min × 400 = 2 m/s (an indentation;
/// not in the quasi-static test for cost): with calibrated-coarse, halving it moves the work
/// to κ = 0.75 and F_constant by < 5 %. Figures: docs/numerics.md, "LC loading rate,
/// Section A".
pub const DEFAULT_RATE: f64 = 400.0;

/// Default loading-rate factor of LC in Section B (hollow rings): 25. Under the edge the
/// hollow ring collapses with large particle–particle sliding and contact damping
/// (e_P-P = 0.05 is strongly viscous), so its force falls with the speed far more slowly
/// than Section A's. At 25, halving the rate moves F_constant and the work by < 2 %
/// (lab/tests/quasi_static.rs checks 25 against 12.5), and Section B runs are cheap.
/// Figures: docs/numerics.md, "LC loading rate, Section B".
pub const DEFAULT_RATE_SECTION_B: f64 = 25.0;

/// The runs go this fraction of d_IN past κ = 0.75: the edge sinks into the soft skin before
/// the 5 N preload is reached (0.004 d at IN-1 … 0.034 d at IN-9 with the hollow
/// calibrated-coarse; more than 0.08 d at IN-9/IN-10 with softer fitted skins of the pith
/// fit), and κ is counted from the preload.
const LC_END_MARGIN: f64 = 0.15;

/// Fraction of the stability limit used for LC's time step (see SC's `DT_SAFETY`). Not 0.7
/// as for SC and TB: at 0.7 F_max (F at κ = 0.75) of IN-6 and IN-8 falls 6–8 % where 0.3 and
/// 0.5 agree. Figures: docs/numerics.md, "LC time step"; docs/calibration.md item 18.
pub const DT_SAFETY: f64 = 0.5;

/// Build the LC scenario.
pub fn build(o: &Options) -> Result<ScenarioFile> {
    o.only(&["edge", "direction"])?;
    let edge = o.choice("edge", &["wedge", "cylinder"])?;
    let section = PlantData::load()?.internode(o.internode)?.section;
    let c = Common::new(o, "LC", if section == Section::A { DEFAULT_RATE } else { DEFAULT_RATE_SECTION_B })?;
    let r_edge = number(&c.app, "LC", "edge_radius_mm")? * 1e-3;
    let half_angle = 0.5 * number(&c.app, "LC", "edge_included_angle_deg")?.to_radians();
    let edge_len = number(&c.app, "LC", "edge_length_mm")? * 1e-3;
    let kappa = number(&c.app, "LC", "kappa_end")?;
    let seg = c.sample(o, None)?;
    let d = seg.outer_diameter;
    let (z_lo, _, x_lo, x_hi) = extent(&seg);
    let x_mid = 0.5 * (x_lo + x_hi);
    let z_edge = cylinder_touch(&seg, x_mid, r_edge, true) + START_GAP;
    let steel = c.set.steel()?.name;
    let stroke = kappa * d;
    let duration = (START_GAP + (kappa + LC_END_MARGIN) * d) / c.speed;
    // Plunger frame: origin on the edge axis.
    let mut shapes = vec![ShapeDef::Cylinder { center: [0.0; 3], axis: [0.0, 1.0, 0.0], radius: r_edge, length: edge_len }];
    if edge == "wedge" {
        // Flank k (sign s = ±1 along x): from the tangent line at R (s cos α, −sin α) up
        // along (s sin α, cos α) to above the sample's top at the end of the stroke.
        let (sa, ca) = half_angle.sin_cos();
        let h = (d + 5e-3) / ca;
        let hy = 0.5 * edge_len;
        for s in [-1.0, 1.0] {
            let t0 = [s * r_edge * ca, -r_edge * sa];
            let t1 = [t0[0] + s * h * sa, t0[1] + h * ca];
            let vertices = vec![[t0[0], -hy, t0[1]], [t0[0], hy, t0[1]], [t1[0], hy, t1[1]], [t1[0], -hy, t1[1]]];
            shapes.push(ShapeDef::Mesh { vertices, triangles: vec![[0, 1, 2], [0, 2, 3]] });
        }
    }
    let meta = Meta {
        name: c.name("LC", o, &format!("&edge={edge}")),
        description: format!(
            "Local transversal compression of IN-{} ({:.1} mm long, d_IN {:.2} mm, {} spheres, no nodes) at mid-internode: steel edge plunger ({edge}: edge radius {:.1} mm{}, edge along y, {:.0} mm long) against a fixed steel plane to κ = {kappa} ({:.2} mm after a {:.1} mm gap; the run goes on to κ = {:.2}); {}",
            o.internode,
            (x_hi - x_lo) * 1e3,
            d * 1e3,
            seg.sphere_count(),
            r_edge * 1e3,
            if edge == "wedge" { format!(", included angle {:.0}°", 2.0 * half_angle.to_degrees()) } else { String::new() },
            edge_len * 1e3,
            stroke * 1e3,
            START_GAP * 1e3,
            kappa + LC_END_MARGIN,
            c.accelerations(o)
        ),
        duration,
        tool: Some("plunger".into()),
        tool_axis: Some([0.0, 0.0, -1.0]),
    };
    let mut f = seg.scenario_file(meta);
    f.numerics = c.numerics(o, DT_SAFETY);
    f.geometry = vec![
        body("bottom_plate", &steel, [x_mid, 0.0, z_lo], [0.0; 3], vec![ShapeDef::Plane { point: [0.0; 3], normal: [0.0, 0.0, 1.0] }]),
        body("plunger", &steel, [x_mid, 0.0, z_edge], [0.0, 0.0, -c.speed], shapes),
    ];
    f.outputs = standard_probes("bottom_plate", "bottom plate");
    Ok(f)
}
