//! SC — sectional transversal compression (3.5, 5.2.3, Figure 3.3(a), 5.7(a)): a 50 mm
//! sample cut from the middle of IN-p (free cut ends) between two flat steel planes; the
//! bottom plane is fixed at the sample's lowest point, the top plane starts just above it
//! and moves down (−z) at 300 mm/min × `rate` until κ = s / d_IN = 0.75 (Eq. 3.13; the
//! virtual width after the preload is d_IN of the segment), counted from the preload: the
//! run covers the gap plus 0.77 d_IN.
//!
//! The tool is the top plate (`tool_displacement`, `tool_force`, `tool_work` = Eq. 3.12
//! integrated every sub-step). Probes: `quasi_static_index` (kinetic energy / tool work),
//! `peak_force` (running maximum of the tool force), `bottom_plate_force` (the vertical
//! force on the fixed plate, negative = pushed down; ≈ −tool_force when the sample is in
//! equilibrium).
//!
//! Resolution limit: at κ = 0.75 the plates are 0.25 d_IN apart, but the flattened skin
//! alone is two particle layers thick, 2 d_p = 2 d_IN / (1 + 1/sin(π/N)): 0.27 d_IN for the
//! coarse 20-sphere rings, 0.41 d_IN for the coarse 12-sphere rings of Section B (0.15 and
//! 0.30 d_IN at the thesis's 38 and 18). Where it exceeds 0.25 d_IN the end of the curve is
//! particles squeezed between the plates (Hertz overlaps of tens of %), not the stalk.
//!
//! Also the shared pieces of the quasi-static stalk experiments SC, LC and TB
//! ([`Common`]): options, real and scaled tool speed, numerics, name and description.

use super::common::{body, extent, number, standard_probes, Common, Options, END_MARGIN, START_GAP};
use crate::error::Result;
use crate::scenario::{Meta, ScenarioFile, ShapeDef};

/// Default loading-rate factor of SC: 300 mm/min × 200 = 1 m/s. The calibrated-coarse set is
/// softer than the reference set (slower waves): there halving 400 moved the work to
/// κ = 0.75 by more than 5 %, hence 200 (lab/tests/quasi_static.rs checks 200 against 100).
/// Figures: docs/numerics.md, "SC loading rate".
pub const DEFAULT_RATE: f64 = 200.0;

/// Fraction of the stability limit used for SC's time step (TB and LC have their own). The
/// thesis's 0.1 (5.3.1) is a factor on a single-spring estimate √(m_min/k_max); our limit
/// is already the network's 2/ω_max (or Rayleigh's), so less margin is needed: 0.7 moves
/// F(κ = 0.75) and the work less than another seed does, in less wall time than 0.5 (0.9 is
/// not converged). Figures: docs/numerics.md, "SC time step"; docs/calibration.md item 18.
pub const DT_SAFETY: f64 = 0.7;

/// Build the SC scenario.
pub fn build(o: &Options) -> Result<ScenarioFile> {
    o.only(&["direction"])?;
    let c = Common::new(o, "SC", DEFAULT_RATE)?;
    let length = number(&c.app, "SC", "sample_length_mm")? * 1e-3;
    let kappa = number(&c.app, "SC", "kappa_end")?;
    let seg = c.sample(o, Some(length))?;
    let d = seg.outer_diameter;
    let (z_lo, z_hi, x_lo, x_hi) = extent(&seg);
    let x_mid = 0.5 * (x_lo + x_hi);
    let steel = c.set.steel()?.name;
    let stroke = kappa * d;
    let duration = (START_GAP + (kappa + END_MARGIN) * d) / c.speed;
    let meta = Meta {
        name: c.name("SC", o, ""),
        description: format!(
            "Sectional transversal compression of a {:.1} mm sample of IN-{} (d_IN {:.2} mm, {} spheres) between flat steel planes to κ = {kappa} ({:.2} mm after a {:.1} mm gap; the run goes on to κ = {:.2}); {}",
            (x_hi - x_lo) * 1e3,
            o.internode,
            d * 1e3,
            seg.sphere_count(),
            stroke * 1e3,
            START_GAP * 1e3,
            kappa + END_MARGIN,
            c.accelerations(o)
        ),
        duration,
        tool: Some("top_plate".into()),
        tool_axis: Some([0.0, 0.0, -1.0]),
    };
    let mut f = seg.scenario_file(meta);
    f.numerics = c.numerics(o, DT_SAFETY);
    f.geometry = vec![
        body("bottom_plate", &steel, [x_mid, 0.0, z_lo], [0.0; 3], vec![ShapeDef::Plane { point: [0.0; 3], normal: [0.0, 0.0, 1.0] }]),
        body("top_plate", &steel, [x_mid, 0.0, z_hi + START_GAP], [0.0, 0.0, -c.speed], vec![ShapeDef::Plane { point: [0.0; 3], normal: [0.0, 0.0, -1.0] }]),
    ];
    f.outputs = standard_probes("bottom_plate", "bottom plate");
    Ok(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sphere centres of an SC sample, their distance from the stalk axis and angle.
    fn polar(f: &ScenarioFile) -> Vec<(f64, f64, f64)> {
        f.spheres.iter().map(|s| (s.position[0], s.position[1].hypot(s.position[2]), s.position[2].atan2(s.position[1]))).collect()
    }

    #[test]
    fn direction_turns_the_sample_about_its_axis() {
        let base = build(&Options::parse("internode=4").unwrap()).unwrap();
        let turned = build(&Options::parse("internode=4&direction=45").unwrap()).unwrap();
        assert!(turned.scenario.name.ends_with("&direction=45"), "{}", turned.scenario.name);
        assert!(!base.scenario.name.contains("direction"));
        assert_eq!(base.spheres.len(), turned.spheres.len());
        let quarter = core::f64::consts::FRAC_PI_4;
        for ((x0, r0, a0), (x1, r1, a1)) in polar(&base).into_iter().zip(polar(&turned)) {
            assert!((x1 - x0).abs() < 1e-15 && (r1 - r0).abs() < 1e-12, "axial position and radius kept");
            if r0 > 1e-9 {
                let da = (a1 - a0 - quarter).rem_euclid(core::f64::consts::TAU);
                assert!(da.min(core::f64::consts::TAU - da) < 1e-9, "turned by 45°: {a0} → {a1}");
            }
        }
        // The plates follow the turned sample: the top plate still starts START_GAP above it.
        let z_hi = turned.spheres.iter().map(|s| s.position[2] + s.radius).fold(f64::NEG_INFINITY, f64::max);
        let top = turned.geometry.iter().find(|g| g.name == "top_plate").unwrap();
        assert!((top.position[2] - z_hi - START_GAP).abs() < 1e-12);
        // One ring pitch (18° on the coarse 20-sphere ring) maps the skin onto itself.
        let pitch = build(&Options::parse("internode=4&direction=18").unwrap()).unwrap();
        let skin = |f: &ScenarioFile| f.spheres.iter().filter(|s| matches!(s.type_id % 10, 1 | 2)).map(|s| s.position).collect::<Vec<_>>();
        let (a, b) = (skin(&base), skin(&pitch));
        assert_eq!(a.len(), b.len());
        for q in &b {
            let nearest = a.iter().map(|p| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>().sqrt()).fold(f64::INFINITY, f64::min);
            assert!(nearest < 1e-12, "a turned skin sphere lands on a skin site ({nearest} m away)");
        }
        for bad in ["direction=north", "direction=inf"] {
            assert!(build(&Options::parse(&format!("internode=4&{bad}")).unwrap()).is_err(), "{bad}");
        }
        // LC and TB take the same option through `Common::sample`; CB does not know it.
        let o = Options::parse("internode=4&direction=45").unwrap();
        for f in [super::super::lc::build(&o).unwrap(), super::super::tb::build(&o).unwrap()] {
            assert!(f.scenario.name.contains("&direction=45"), "{}", f.scenario.name);
            // the first skin sphere of every layer sits at 0° on the same ring
            let ((_, r0, a0), (_, r1, a1)) = (polar(&base)[0], polar(&f)[0]);
            assert!((r1 - r0).abs() < 1e-12 && (a1 - a0 - quarter).abs() < 1e-9, "first skin sphere turned by 45°: {a0} → {a1}");
        }
        assert!(super::super::cb::build(&Options::parse("direction=45").unwrap()).is_err());
    }
}
