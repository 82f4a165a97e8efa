//! The verification scenarios: analytic answers computed from a scenario's own parameters,
//! and runs compared against them.

use std::f64::consts::PI;

use maizedem_core::Vec3;

use crate::error::{LabError, Result};
use crate::run::Run;
use crate::scenario::{BondClassDef, ChainDef, CheckDef, LoadDef, MaterialDef, Scenario, ScenarioFile, ShapeDef, Strength};

/// The analytic answer of a verification scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// Output compared (at the end of the run).
    pub output: String,
    /// Expected value.
    pub expected: f64,
    /// Tolerance: relative, or absolute when `absolute`.
    pub tolerance: f64,
    /// Whether `tolerance` is absolute.
    pub absolute: bool,
    /// What the formula is.
    pub description: String,
}

impl Check {
    /// Whether `value` passes.
    pub fn passes(&self, value: f64) -> bool {
        if self.absolute {
            (value - self.expected).abs() <= self.tolerance
        } else {
            ((value - self.expected) / self.expected).abs() <= self.tolerance
        }
    }
}

/// The analytic answers of `scenario`'s `[[check]]`s.
pub fn checks(scenario: &Scenario) -> Result<Vec<Check>> {
    scenario.file().checks.iter().map(|c| analytic(scenario.file(), c)).collect()
}

/// One compared value.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Scenario name.
    pub scenario: String,
    /// The check.
    pub check: Check,
    /// Simulated value at the end of the run.
    pub simulated: f64,
    /// Whether it is within tolerance.
    pub passed: bool,
}

/// Run `scenario` to its duration and compare every check.
pub fn run_checks(scenario: &Scenario) -> Result<Vec<Outcome>> {
    let checks = checks(scenario)?;
    let mut run = Run::build(scenario)?;
    run.advance(scenario.duration())?;
    let mut out = Vec::new();
    for c in checks {
        let i = run.output_index(&c.output).ok_or_else(|| crate::LabError::Unknown(format!("check output '{}'", c.output)))?;
        let simulated = run.output(i)?;
        out.push(Outcome { scenario: scenario.name().to_string(), passed: c.passes(simulated), check: c, simulated });
    }
    Ok(out)
}

// ------------------------------------------------------------------ analytic answers

/// The analytic answer of one `[[check]]`, from the scenario's own parameters.
///
/// Formulas: `cantilever_timoshenko` (P L³/3EI + P L/κGA, κ = 0.9, the value E.30 implies),
/// `axial_bar` (P L/EA), `torsion_bar` (T L/GJ), `tensile_break` (S_T A_b),
/// `hertz_peak_force` and `hertz_contact_time` (sphere on a plane: Hertz theory with m*,
/// r*, E* of E.3–E.8), `incline_velocity` (g (sin θ − μ cos θ) Δt, Δt = duration − since), and
/// `zero` (expected 0, absolute tolerance).
fn analytic(f: &ScenarioFile, c: &CheckDef) -> Result<Check> {
    let what = format!("check of '{}'", c.output);
    let chain = || -> Result<&ChainDef> {
        let n = c.chain.as_ref().ok_or_else(|| LabError::invalid(format!("{what}: needs chain")))?;
        f.chains.iter().find(|x| &x.name == n).ok_or_else(|| LabError::invalid(format!("{what}: unknown chain '{n}'")))
    };
    let class_of = |ch: &ChainDef| -> Result<&BondClassDef> {
        let n = ch.bond_class.as_ref().ok_or_else(|| LabError::invalid(format!("{what}: chain '{}' is not bonded", ch.name)))?;
        f.bond_classes.iter().find(|x| &x.name == n).ok_or_else(|| LabError::invalid(format!("{what}: unknown bond class '{n}'")))
    };
    let load = || -> Result<&LoadDef> {
        let n = c.load.as_ref().ok_or_else(|| LabError::invalid(format!("{what}: needs load")))?;
        f.loads.iter().find(|x| &x.name == n).ok_or_else(|| LabError::invalid(format!("{what}: unknown load '{n}'")))
    };
    let material = |n: &str| -> Result<&MaterialDef> {
        f.materials.iter().find(|m| m.name == n).ok_or_else(|| LabError::invalid(format!("{what}: unknown material '{n}'")))
    };
    let beam = || -> Result<(f64, f64, f64, f64, f64, Vec3)> {
        let ch = chain()?;
        let bc = class_of(ch)?;
        let rb = bc.radius_multiplier * ch.radius;
        let l = ch.spacing * (ch.count as f64 - 1.0);
        let e = bc.youngs_modulus;
        let g = e / (2.0 * (1.0 + bc.poisson_ratio));
        Ok((l, rb, e, g, bc.poisson_ratio, Vec3::from(ch.direction).normalize()))
    };
    let (expected, absolute, description) = match c.analytic.as_str() {
        "cantilever_timoshenko" => {
            let (l, rb, e, g, _, dir) = beam()?;
            let force = Vec3::from(load()?.force);
            let p = (force - dir * force.dot(&dir)).norm();
            let a = PI * rb * rb;
            let i = PI * rb.powi(4) / 4.0;
            (p * l.powi(3) / (3.0 * e * i) + p * l / (0.9 * g * a), false, "Timoshenko cantilever tip deflection P L³/3EI + P L/κGA, κ = 0.9".to_string())
        }
        "axial_bar" => {
            let (l, rb, e, _, _, dir) = beam()?;
            let p = Vec3::from(load()?.force).dot(&dir);
            (p * l / (e * PI * rb * rb), false, "axial bar elongation P L/EA".into())
        }
        "torsion_bar" => {
            let (l, rb, _, g, _, dir) = beam()?;
            let t = Vec3::from(load()?.torque).dot(&dir);
            (t * l / (g * PI * rb.powi(4) / 2.0), false, "twist of a bar T L/GJ".into())
        }
        "tensile_break" => {
            let ch = chain()?;
            let bc = class_of(ch)?;
            let rb = bc.radius_multiplier * ch.radius;
            let st = match bc.tensile_strength {
                Strength::Value(v) => v,
                _ => return Err(LabError::invalid(format!("{what}: the bond class has no tensile strength"))),
            };
            (st * PI * rb * rb, false, "bond breaks at S_T · A_b".into())
        }
        "hertz_peak_force" | "hertz_contact_time" => {
            let sn = c.sphere.as_ref().ok_or_else(|| LabError::invalid(format!("{what}: needs sphere")))?;
            let s = f.spheres.iter().find(|s| s.name.as_deref() == Some(sn.as_str())).ok_or_else(|| LabError::invalid(format!("{what}: unknown sphere '{sn}'")))?;
            let gn = c.geometry.as_ref().ok_or_else(|| LabError::invalid(format!("{what}: needs geometry")))?;
            let g = f.geometry.iter().find(|g| &g.name == gn).ok_or_else(|| LabError::invalid(format!("{what}: unknown geometry '{gn}'")))?;
            let (ms, mg) = (material(&s.material)?, material(&g.material)?);
            let e_star = 1.0 / ((1.0 - ms.poisson_ratio.powi(2)) / ms.youngs_modulus + (1.0 - mg.poisson_ratio.powi(2)) / mg.youngs_modulus);
            let m = ms.density * 4.0 / 3.0 * PI * s.radius.powi(3) * f.numerics.density_scale;
            let r = s.radius;
            let v = Vec3::from(s.velocity).norm();
            let delta = (15.0 * m * v * v / (16.0 * e_star * r.sqrt())).powf(0.4);
            if c.analytic == "hertz_peak_force" {
                (4.0 / 3.0 * e_star * r.sqrt() * delta.powf(1.5), false, "Hertz peak force 4/3 E* √r* δ_max^1.5".into())
            } else {
                // t_c = 2.94328 δ_max / v (exact Hertz constant: 2 ∫₀¹ dx/√(1−x^{5/2})).
                (2.943_28 * delta / v, false, "Hertz contact time 2.9433 δ_max / v".into())
            }
        }
        "incline_velocity" => {
            let g = Vec3::from(f.numerics.gravity);
            let gn = c.geometry.as_ref().ok_or_else(|| LabError::invalid(format!("{what}: needs geometry")))?;
            let geo = f.geometry.iter().find(|x| &x.name == gn).ok_or_else(|| LabError::invalid(format!("{what}: unknown geometry '{gn}'")))?;
            let normal = match geo.shapes.first() {
                Some(ShapeDef::Plane { normal, .. }) => Vec3::from(*normal).normalize(),
                _ => return Err(LabError::invalid(format!("{what}: geometry '{gn}' must start with a plane"))),
            };
            let clump = f.clumps.first().ok_or_else(|| LabError::invalid(format!("{what}: needs a clump")))?;
            let i = f
                .interactions
                .iter()
                .find(|i| i.materials.contains(&clump.material) && i.materials.contains(&geo.material))
                .ok_or_else(|| LabError::invalid(format!("{what}: no interaction between the clump and the plane")))?;
            let g_n = -g.dot(&normal);
            let g_t = (g + normal * g_n).norm();
            let a = (g_t - i.static_friction * g_n).max(0.0);
            let since = c.since.unwrap_or(0.0);
            (a * (f.scenario.duration - since), false, "gain of sliding speed g (sin θ − μ cos θ) Δt".into())
        }
        "zero" => (0.0, true, "no force (objectivity)".into()),
        other => return Err(LabError::invalid(format!("{what}: unknown analytic formula '{other}'"))),
    };
    // Written so that NaN is refused too.
    if c.tolerance.is_nan() || c.tolerance <= 0.0 {
        return Err(LabError::invalid(format!("{what}: tolerance must be > 0")));
    }
    Ok(Check { output: c.output.clone(), expected, tolerance: c.tolerance, absolute, description })
}

