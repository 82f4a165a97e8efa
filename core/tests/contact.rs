//! Verification (e), (f): Hertz–Mindlin contacts against analytic solutions.
//!
//! e1  undamped Hertz impact (sphere–plane, sphere–sphere): peak force, contact time;
//! e2  damped impact: coefficient of restitution vs the input e, and its speed independence;
//! e3  a rigid clump landing flat on several members rebounds with e too;
//! e4  a clump whose members engage one after another: below e per sphere, e as one body;
//! f1  sliding onset of a rigid tripod clump on an incline at tan θ = μ;
//! f2  rolling friction (type A): deceleration (5/7) μ_r g of a sphere rolling without slip.

mod common;
use common::*;
use maizedem_core::*;

const R: f64 = 5e-3; // sphere radius (m)
const E: f64 = 270e6; // particle Young's modulus (Pa)
const NU: f64 = 0.35;
const RHO: f64 = 1000.0;
const G: f64 = 9.81;

fn grain() -> Material {
    material(E, NU, RHO)
}
fn steel() -> Material {
    material(200e9, 0.3, 7850.0)
}

/// E* of Eq. E.3.
fn e_star(a: &Material, b: &Material) -> f64 {
    1.0 / ((1.0 - a.poisson_ratio.powi(2)) / a.youngs_modulus + (1.0 - b.poisson_ratio.powi(2)) / b.youngs_modulus)
}

fn sphere_mass(r: f64) -> f64 {
    RHO * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)
}

/// Hertz impact theory for equivalent mass, radius and modulus (E.3, E.4, E.8).
#[derive(Clone, Copy)]
struct Hertz {
    m: f64,
    r: f64,
    e: f64,
}

impl Hertz {
    fn delta_max(&self, v: f64) -> f64 {
        (15.0 * self.m * v * v / (16.0 * self.e * self.r.sqrt())).powf(0.4)
    }
    fn f_max(&self, v: f64) -> f64 {
        4.0 / 3.0 * self.e * self.r.sqrt() * self.delta_max(v).powf(1.5)
    }
    fn t_c(&self, v: f64) -> f64 {
        2.868 * (self.m * self.m / (self.r * self.e * self.e * v)).powf(0.2)
    }
}

fn plane_hertz() -> Hertz {
    Hertz { m: sphere_mass(R), r: R, e: e_star(&grain(), &steel()) }
}
fn pair_hertz() -> Hertz {
    Hertz { m: 0.5 * sphere_mass(R), r: 0.5 * R, e: e_star(&grain(), &grain()) }
}

/// What one simulated impact measured.
#[derive(Debug, Clone, Copy)]
struct Impact {
    /// Peak contact force (N) on the (first) sphere.
    f_max: f64,
    /// Peak reaction force on the other body (N).
    reaction_max: f64,
    /// Largest overlap (m).
    delta_max: f64,
    /// Contact duration from the diagnostics: steps with a contact counted × dt (s).
    t_c: f64,
    /// Contact duration from the overlap, its zero crossings interpolated between steps (s).
    t_c_overlap: f64,
    /// Time with a positive normal force (s).
    t_force: f64,
    /// Separation speed / approach speed, after the contact ended.
    cor: f64,
}

fn interaction(e: f64, mu: f64, mu_r: f64) -> Interaction {
    Interaction { restitution: e, static_friction: mu, rolling_friction: mu_r, modulus_scale: 1.0 }
}

/// Step by `dt` until a contact has begun and ended; `probe` gives (in contact per the
/// diagnostics, |F| on the first body, |F| on the other, overlap from the current positions).
fn run_impact(w: &mut OwnedWorld, dt: f64, v: f64, probe: impl Fn(&OwnedWorld) -> (bool, f64, f64, f64), sep_speed: impl Fn(&OwnedWorld) -> f64) -> Impact {
    let (mut started, mut n_touch, mut n_force) = (false, 0u64, 0u64);
    let (mut f_max, mut r_max, mut d_max) = (0.0f64, 0.0f64, 0.0f64);
    let (mut t_prev, mut ov_prev) = (w.time(), probe(w).3);
    let (mut t_in, mut t_out) = (f64::NAN, f64::NAN);
    for _ in 0..10_000_000u64 {
        w.step(dt).unwrap();
        let (touch, f, fr, overlap) = probe(w);
        let t = w.time();
        if ov_prev <= 0.0 && overlap > 0.0 && t_in.is_nan() {
            t_in = t_prev + (t - t_prev) * (-ov_prev) / (overlap - ov_prev);
        }
        if ov_prev > 0.0 && overlap <= 0.0 {
            t_out = t_prev + (t - t_prev) * ov_prev / (ov_prev - overlap);
        }
        (t_prev, ov_prev) = (t, overlap);
        if touch {
            started = true;
            n_touch += 1;
            if f > 0.0 {
                n_force += 1;
            }
            f_max = f_max.max(f);
            r_max = r_max.max(fr);
            d_max = d_max.max(overlap);
        } else if started {
            // Force-free now: the stored (half-step) velocity is the rebound velocity.
            return Impact {
                f_max,
                reaction_max: r_max,
                delta_max: d_max,
                t_c: n_touch as f64 * dt,
                t_c_overlap: t_out - t_in,
                t_force: n_force as f64 * dt,
                cor: sep_speed(w) / v,
            };
        }
    }
    panic!("impact did not finish");
}

/// A sphere of radius R flying at `v` onto a steel plane z = 0; no gravity.
fn plane_impact(v: f64, e: f64, dt: f64) -> Impact {
    plane_impact_scaled(v, e, dt, 1.0)
}

/// [`plane_impact`] with the pair's contact moduli times `modulus_scale`.
fn plane_impact_scaled(v: f64, e: f64, dt: f64, modulus_scale: f64) -> Impact {
    let mut w = world(1, 0, WorldConfig::default());
    let g = w.add_material(grain()).unwrap();
    let s = w.add_material(steel()).unwrap();
    w.set_interaction(g, s, Interaction { modulus_scale, ..interaction(e, 0.5, 0.0) }).unwrap();
    let body = w.add_geometry_body(GeometryBody::at(Vec3::zeros(), s)).unwrap();
    w.add_shape(body, Shape::Plane { point: Vec3::zeros(), normal: Vec3::z() }).unwrap();
    let gap = 1e-5;
    w.add_sphere(SphereDesc::new(Vec3::new(0.0, 0.0, R + gap), R, g).velocity(Vec3::new(0.0, 0.0, -v))).unwrap();
    assert!(dt < w.stability_limit().rayleigh);
    run_impact(
        &mut w,
        dt,
        v,
        |w| {
            let p = &w.particles()[0];
            (w.diagnostics().geometry_contacts > 0, p.force.norm(), w.geometry_bodies()[0].force.norm(), R - p.position.z)
        },
        |w| w.particles()[0].velocity.z,
    )
}

/// Two free spheres approaching head-on along x at `v` (each at v/2); no gravity.
fn pair_impact(v: f64, e: f64, dt: f64) -> Impact {
    let mut w = world(2, 0, WorldConfig::default());
    let g = w.add_material(grain()).unwrap();
    w.set_interaction(g, g, interaction(e, 0.5, 0.0)).unwrap();
    let gap = 1e-5;
    let x = R + 0.5 * gap;
    w.add_sphere(SphereDesc::new(Vec3::new(-x, 0.0, 0.0), R, g).velocity(Vec3::new(0.5 * v, 0.0, 0.0))).unwrap();
    w.add_sphere(SphereDesc::new(Vec3::new(x, 0.0, 0.0), R, g).velocity(Vec3::new(-0.5 * v, 0.0, 0.0))).unwrap();
    assert!(dt < w.stability_limit().rayleigh);
    run_impact(
        &mut w,
        dt,
        v,
        |w| {
            let p = w.particles();
            let overlap = 2.0 * R - (p[1].position - p[0].position).norm();
            (w.diagnostics().contacts > 0, p[0].force.norm(), p[1].force.norm(), overlap)
        },
        |w| {
            let p = w.particles();
            p[1].velocity.x - p[0].velocity.x
        },
    )
}

fn report_hertz(name: &str, h: &Hertz, v: f64, sim: &Impact) -> (f64, f64) {
    let (f, t, d) = (h.f_max(v), h.t_c(v), h.delta_max(v));
    let ef = rel(sim.f_max, f);
    let et = rel(sim.t_c, t).max(rel(sim.t_c_overlap, t));
    println!("{name}: v = {v} m/s, m* = {:.4e} kg, r* = {:.2e} m, E* = {:.4e} Pa", h.m, h.r, h.e);
    println!("  F_max  sim {:.5e} N   Hertz {:.5e} N   rel err {ef:.2e}   (reaction {:.5e} N)", sim.f_max, f, sim.reaction_max);
    println!(
        "  t_c    sim {:.5e} s (steps in contact × dt), {:.6e} s (overlap zero crossings)   Hertz {:.6e} s   rel err {:.2e}, {:.2e}",
        sim.t_c,
        sim.t_c_overlap,
        t,
        rel(sim.t_c, t),
        rel(sim.t_c_overlap, t)
    );
    println!("  δ_max  sim {:.5e} m   Hertz {:.5e} m   rel err {:.2e}", sim.delta_max, d, rel(sim.delta_max, d));
    println!("  COR (e = 1) {:.6}", sim.cor);
    (ef, et)
}

#[test]
fn e1_undamped_hertz_impact_sphere_plane() {
    let v = 1.0;
    let h = plane_hertz();
    let sim = plane_impact(v, 1.0, h.t_c(v) / 2000.0);
    let (ef, et) = report_hertz("sphere-plane", &h, v, &sim);
    assert!(ef < 0.02, "peak force off by {ef}");
    assert!(et < 0.02, "contact duration off by {et}");
    assert!(rel(sim.reaction_max, sim.f_max) < 1e-12, "reaction on the plane differs from the contact force");
    assert!((sim.cor - 1.0).abs() < 1e-3, "undamped impact lost energy: COR {}", sim.cor);
}

#[test]
fn e1_undamped_hertz_impact_sphere_sphere() {
    let v = 1.0;
    let h = pair_hertz();
    let sim = pair_impact(v, 1.0, h.t_c(v) / 2000.0);
    let (ef, et) = report_hertz("sphere-sphere", &h, v, &sim);
    assert!(ef < 0.02, "peak force off by {ef}");
    assert!(et < 0.02, "contact duration off by {et}");
    assert!(rel(sim.reaction_max, sim.f_max) < 1e-12, "forces on the two spheres differ");
    assert!((sim.cor - 1.0).abs() < 1e-3, "undamped impact lost energy: COR {}", sim.cor);
}

/// A pair's `modulus_scale` k is Hertz with E* → k E*: peak force ∝ k^(2/5), duration
/// ∝ k^(-2/5); it is refused unless finite and positive.
#[test]
fn e4_modulus_scale_is_hertz_with_a_scaled_e_star() {
    let (v, k) = (1.0, 8.0);
    let h = Hertz { e: k * e_star(&grain(), &steel()), ..plane_hertz() };
    let sim = plane_impact_scaled(v, 1.0, h.t_c(v) / 2000.0, k);
    let (ef, et) = report_hertz("sphere-plane, modulus_scale 8", &h, v, &sim);
    assert!(ef < 0.02, "peak force off by {ef}");
    assert!(et < 0.02, "contact duration off by {et}");
    let base = plane_impact(v, 1.0, plane_hertz().t_c(v) / 2000.0);
    assert!(rel(sim.f_max / base.f_max, k.powf(0.4)) < 0.02, "F_max ratio {} vs k^0.4 = {}", sim.f_max / base.f_max, k.powf(0.4));
    let mut w = world(1, 0, WorldConfig::default());
    let g = w.add_material(grain()).unwrap();
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(w.set_interaction(g, g, Interaction { modulus_scale: bad, ..interaction(0.5, 0.5, 0.0) }).is_err(), "modulus_scale {bad} accepted");
    }
}

/// Coefficient of restitution of the continuous E.5–E.7 model, by RK4 on its dimensionless
/// form. With k = 4/3 E* √r*, δ = δ₀ x, δ₀ = (m* v²/k)^(2/5) and t = (δ₀/v) τ, E.2 + E.5 + E.7 become
///
///   x'' = −(x^{3/2} + √5 |β| x^{1/4} x'),   x(0) = 0, x'(0) = 1,
///
/// (2 √(5/6) · √(3/2) = √5), with the bracket clamped ≥ 0 when `clamp` (for comparison).
/// No m*, r*, E* or v is left: the model's COR depends on β alone, so on e alone.
fn model_cor(e: f64, clamp: bool) -> f64 {
    let c = 5f64.sqrt() * damping_beta(e).abs();
    let acc = |x: f64, v: f64| {
        if x <= 0.0 {
            return 0.0;
        }
        let f = x.powf(1.5) + c * x.powf(0.25) * v;
        -(if clamp { f.max(0.0) } else { f })
    };
    let h = 2e-5;
    let (mut x, mut v) = (0.0f64, 1.0f64);
    loop {
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if x < 0.0 && v < 0.0 {
            return -v;
        }
    }
}

/// β of E.6 (as the engine computes it in `material::damping_beta`).
fn damping_beta(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let l = e.ln();
    l / (l * l + std::f64::consts::PI.powi(2)).sqrt()
}

/// The engine leaves the total normal force (spring + dashpot) unclamped, as E.1/E.5 are
/// printed, so its restitution is the input e for every e, independent of the impact speed.
/// For comparison the table printed also gives the model with F_n clamped ≥ 0 (no
/// adhesion), which lets the dashpot stop pulling late in the rebound: COR = 0.397 for
/// e = 0.3, 0.550 for 0.5, 0.718 for 0.7, 0.902 for 0.9 (that is why the clamp was dropped).
#[test]
fn e2_restitution_matches_input_and_is_speed_independent() {
    let h = plane_hertz();
    let speeds = [0.1, 1.0, 10.0];
    // One dt for all speeds: t_c/2000 of the fastest (shortest) impact.
    let dt = h.t_c(10.0) / 2000.0;
    println!("sphere-plane COR, dt = {dt:.3e} s (t_c/2000 at 10 m/s, t_c/5000 at 0.1 m/s)");
    println!("  e_in  COR@0.1   COR@1     COR@10    |COR-e|/e  max/min-1  model       sim/model-1  model(F>=0)      pair COR@1  t_F/t_c@1");
    let mut rows = Vec::new();
    for e in [0.3, 0.5, 0.7, 0.9] {
        let runs: Vec<Impact> = speeds.iter().map(|&v| plane_impact(v, e, dt)).collect();
        let c: Vec<f64> = runs.iter().map(|i| i.cor).collect();
        let worst = c.iter().map(|&x| rel(x, e)).fold(0.0f64, f64::max);
        let hi = c.iter().cloned().fold(f64::MIN, f64::max);
        let lo = c.iter().cloned().fold(f64::MAX, f64::min);
        let spread = hi / lo - 1.0;
        let model = model_cor(e, false);
        let model_clamped = model_cor(e, true);
        let vs_model = c.iter().map(|&x| rel(x, model)).fold(0.0f64, f64::max);
        let pair = pair_impact(1.0, e, pair_hertz().t_c(1.0) / 2000.0).cor;
        println!(
            "  {e:.1}   {:.6}  {:.6}  {:.6}  {worst:.4}     {spread:.2e}   {model:.6}    {vs_model:.2e}     {model_clamped:.6}         {pair:.6}    {:.4}",
            c[0],
            c[1],
            c[2],
            runs[1].t_force / runs[1].t_c
        );
        rows.push((e, worst, spread, vs_model, pair, model));
    }
    for (e, worst, spread, vs_model, pair, model) in rows {
        // The reference integrator is right: the unclamped model gives e.
        assert!(rel(model, e) < 1e-4, "reference ODE off: {model} for e = {e}");
        assert!(vs_model < 1e-3, "e = {e}: engine COR off the model by {vs_model}");
        assert!(rel(pair, model) < 1e-3, "e = {e}: sphere-sphere COR {pair} differs from the model {model}");
        assert!(spread < 0.01, "e = {e}: COR varies with impact speed by {spread}");
        assert!(worst < 0.05, "e = {e}: COR off the input by {worst}");
    }
}

/// A rigid clump of `n` spheres in a row, flat, falling at `v` onto a steel plane: every
/// member touches at once. Returns (COR, the single sphere's COR at the same e).
fn flat_clump_impact(n: usize, e: f64, v: f64) -> (f64, f64) {
    let dt = plane_hertz().t_c(v) / 2000.0;
    let mut w = world(n, 0, WorldConfig::default());
    let g = w.add_material(grain()).unwrap();
    let s = w.add_material(steel()).unwrap();
    w.set_interaction(g, s, interaction(e, 0.5, 0.0)).unwrap();
    let body = w.add_geometry_body(GeometryBody::at(Vec3::zeros(), s)).unwrap();
    w.add_shape(body, Shape::Plane { point: Vec3::zeros(), normal: Vec3::z() }).unwrap();
    let centres: Vec<Vec3> = (0..n).map(|k| Vec3::new(1.5 * R * k as f64, 0.0, R + 1e-5)).collect();
    w.add_clump(&centres, &vec![R; n], g, 0, ClumpMass::Density(RHO), Motion::Free).unwrap();
    w.set_clump_velocity(0, Vec3::new(0.0, 0.0, -v), Vec3::zeros()).unwrap();
    let mut started = false;
    for _ in 0..10_000_000u64 {
        w.step(dt).unwrap();
        let touching = w.diagnostics().geometry_contacts > 0;
        if touching {
            started = true;
        } else if started {
            return (w.clumps()[0].velocity.z / v, plane_impact(v, e, dt).cor);
        }
    }
    panic!("impact did not finish");
}

/// N members landing together act as one contact of N times the stiffness on the clump's
/// mass: its COR must be e for any N. Each contact's dashpot therefore gets the share
/// S_n,i / ΣS_n of the clump's mass; with the whole mass at every contact the damping is √N
/// times too large (measured without the share: COR 0.158 for N = 2 at e = 0.3).
#[test]
fn e3_flat_clump_rebounds_with_e_whatever_its_member_count() {
    for e in [0.3, 0.7] {
        for n in [1, 2, 4] {
            let (cor, single) = flat_clump_impact(n, e, 1.0);
            println!("flat clump of {n}: e = {e}, COR {cor:.5} (single sphere {single:.5})");
            assert!(rel(cor, single) < 2e-3, "N = {n}, e = {e}: COR {cor} vs {single}");
            assert!(rel(cor, e) < 0.01, "N = {n}, e = {e}: COR {cor}");
        }
    }
}

/// A rigid clump of 5 spheres in a row, its members raised by gap·k² (k = −2…2) so they
/// touch the plane one pair after another (a convex body of spheres lying on a sheet),
/// falling at `v`. Returns (COR, the largest local exponent of its contacts).
fn staggered_clump_impact(e: f64, v: f64, mode: ClumpRestitution) -> (f64, f64) {
    let dt = plane_hertz().t_c(v) / 4000.0;
    let mut w = world(5, 0, WorldConfig { clump_restitution: mode, ..Default::default() });
    let g = w.add_material(grain()).unwrap();
    let s = w.add_material(steel()).unwrap();
    w.set_interaction(g, s, interaction(e, 0.5, 0.0)).unwrap();
    let body = w.add_geometry_body(GeometryBody::at(Vec3::zeros(), s)).unwrap();
    w.add_shape(body, Shape::Plane { point: Vec3::zeros(), normal: Vec3::z() }).unwrap();
    // the gaps: a fifth of the deepest overlap of one Hertz contact carrying the whole clump
    let h = plane_hertz();
    let m = 5.0 * h.m;
    let depth = (15.0 * m * v * v / (16.0 * h.e * R.sqrt())).powf(0.4);
    let gap = 0.2 * depth;
    let centres: Vec<Vec3> = (-2..=2).map(|k: i32| Vec3::new(1.5 * R * k as f64, 0.0, R + 1e-7 + gap * (k * k) as f64)).collect();
    w.add_clump(&centres, &[R; 5], g, 0, ClumpMass::Density(RHO), Motion::Free).unwrap();
    w.set_clump_velocity(0, Vec3::new(0.0, 0.0, -v), Vec3::zeros()).unwrap();
    let (mut started, mut q_max) = (false, 0.0f64);
    for _ in 0..10_000_000u64 {
        w.step(dt).unwrap();
        if w.diagnostics().geometry_contacts > 0 {
            started = true;
            q_max = q_max.max(w.clumps()[0].contact_exponent().unwrap_or(0.0));
        } else if started {
            return (w.clumps()[0].velocity.z / v, q_max);
        }
    }
    panic!("impact did not finish");
}

/// Members engaging one after another make the clump's summed force rise faster than δ^1.5
/// (local exponent up to 2.4 here), and E.6's dashpot, set for δ^1.5, then damps it below e.
/// Body restitution sets each member's dashpot for the clump's exponent
/// (`dashpot_prefactor`): the clump rebounds with e. The symmetric clump does not turn, so
/// this is the 1-DOF problem of a power law, exact up to the exponent varying in the impact.
#[test]
fn e4_staggered_clump_rebounds_with_e_as_one_body() {
    use maizedem_core::contact::hertz_mindlin::dashpot_prefactor;
    assert!(rel(dashpot_prefactor(1.5), 2.0 * (5.0f64 / 6.0).sqrt()) < 1e-15);
    assert!(rel(dashpot_prefactor(1.0), 2.0) < 1e-15);
    for e in [0.34, 0.42, 0.7] {
        let (spheres, q) = staggered_clump_impact(e, 1.0, ClumpRestitution::Spheres);
        let (body, q_body) = staggered_clump_impact(e, 1.0, ClumpRestitution::Body);
        println!("staggered clump, e = {e}: COR per sphere {spheres:.4} (max exponent {q:.3}), as one body {body:.4} (max exponent {q_body:.3})");
        assert!(q > 2.0, "e = {e}: the members did not engage progressively (max exponent {q})");
        assert!(spheres < e * 0.985, "e = {e}: per-sphere damping gave {spheres}, not below e");
        // the exponent varies in the impact (1.5 to 2.4), so e is not exact: measured
        // 0.3332 / 0.4144 / 0.6980 (−2.0 / −1.3 / −0.3 %) against per sphere −7.8 / −5.9 / −2.1 %
        assert!(rel(body, e) < 0.025, "e = {e}: body restitution gave COR {body}");
        assert!(rel(body, e) < rel(spheres, e) / 3.0, "e = {e}: body {body} not much nearer e than per sphere {spheres}");
    }
}

/// Energy bookkeeping of a damped impact: kinetic + contact energy + dissipated energy must
/// stay at the initial kinetic energy (rectangle rule on half-step velocities, dt = t_c/2000).
#[test]
fn e2_damped_impact_energy_balance() {
    let h = plane_hertz();
    let v = 1.0;
    let dt = h.t_c(v) / 2000.0;
    let mut w = world(1, 0, WorldConfig::default());
    let g = w.add_material(grain()).unwrap();
    let s = w.add_material(steel()).unwrap();
    w.set_interaction(g, s, interaction(0.5, 0.5, 0.0)).unwrap();
    let body = w.add_geometry_body(GeometryBody::at(Vec3::zeros(), s)).unwrap();
    w.add_shape(body, Shape::Plane { point: Vec3::zeros(), normal: Vec3::z() }).unwrap();
    w.add_sphere(SphereDesc::new(Vec3::new(0.0, 0.0, R + 1e-5), R, g).velocity(Vec3::new(0.0, 0.0, -v))).unwrap();
    let e0 = 0.5 * sphere_mass(R) * v * v;
    let mut worst = 0.0f64;
    for _ in 0..4000 {
        w.step(dt).unwrap();
        let d = w.diagnostics();
        worst = worst.max(rel(d.mechanical_energy() + d.dissipated_energy, e0));
    }
    let d = w.diagnostics();
    println!(
        "damped impact e = 0.5: E0 {e0:.6e} J, KE after {:.6e} J, dissipated {:.6e} J, worst balance error {worst:.2e}",
        d.kinetic_energy, d.dissipated_energy
    );
    assert!(w.diagnostics().geometry_contacts == 0, "impact not over");
    assert!(worst < 1e-3, "energy balance off by {worst}");
}

// ----------------------------------------------------------------- friction (f)

/// Static Hertz overlap under a normal load `f` (m): F = 4/3 E* √r δ^1.5.
fn static_overlap(f: f64, e_star: f64, r: f64) -> f64 {
    (3.0 * f / (4.0 * e_star * r.sqrt())).powf(2.0 / 3.0)
}

/// Gravity of magnitude g tilted by θ from −z towards +x: a plane z = 0 inclined by θ,
/// with +x down the slope.
fn tilted(theta: f64) -> Vec3 {
    Vec3::new(G * theta.sin(), 0.0, -G * theta.cos())
}

/// Outcome of loading a tripod clump on the incline.
struct Incline {
    /// Displacement along the slope from the settled pose to the end of the hold (m).
    displacement: f64,
    /// Speed at the end (m/s).
    speed: f64,
    /// Acceleration along the slope, from the velocity over the last `measure` s (m/s²).
    acceleration: f64,
}

/// A rigid 3-sphere tripod (μ_r = 0, e = 0.5) at its static Hertz overlap on a steel plane
/// z = 0, settled 50 ms under vertical gravity.
fn tripod_world(mu: f64, dt: f64) -> OwnedWorld {
    let mut w = world(3, 0, WorldConfig::default());
    let g = w.add_material(grain()).unwrap();
    let s = w.add_material(steel()).unwrap();
    w.set_interaction(g, s, interaction(0.5, mu, 0.0)).unwrap();
    let body = w.add_geometry_body(GeometryBody::at(Vec3::zeros(), s)).unwrap();
    w.add_shape(body, Shape::Plane { point: Vec3::zeros(), normal: Vec3::z() }).unwrap();
    // Equilateral tripod, circumradius 2R, one foot down the slope (+x): symmetric about
    // the slope line, so no yaw; the tipping angle atan(1) is far above atan(μ).
    let m = 3.0 * sphere_mass(R);
    let d0 = static_overlap(m * G / 3.0, e_star(&grain(), &steel()), R);
    let centres: Vec<Vec3> = (0..3)
        .map(|k| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / 3.0;
            Vec3::new(2.0 * R * a.cos(), 2.0 * R * a.sin(), R - d0)
        })
        .collect();
    w.add_clump(&centres, &[R; 3], g, 0, ClumpMass::Density(RHO), Motion::Free).unwrap();
    assert!(rel(w.clumps()[0].mass, m) < 1e-12);
    w.set_gravity(tilted(0.0)).unwrap();
    assert!(dt < 0.5 * w.stability_limit().rayleigh);
    w.step_n((0.05 / dt) as u64, dt).unwrap();
    w
}

/// The tripod loaded by gravity turned smoothly (half-cosine) from vertical to θ over
/// `ramp` s, then held `hold` s; the acceleration is measured over the last `measure` s.
fn incline(theta: f64, mu: f64, ramp: f64, hold: f64, measure: f64) -> Incline {
    let dt = 1e-5;
    let mut w = tripod_world(mu, dt);
    let x0 = w.clumps()[0].position;
    let n_ramp = (ramp / dt).round() as u64;
    for k in 0..n_ramp {
        let f = 0.5 * (1.0 - (std::f64::consts::PI * k as f64 / n_ramp as f64).cos());
        w.set_gravity(tilted(theta * f)).unwrap();
        w.step(dt).unwrap();
    }
    w.set_gravity(tilted(theta)).unwrap();
    let n_hold = (hold / dt).round() as u64;
    let n_measure = (measure / dt).round() as u64;
    w.step_n(n_hold - n_measure, dt).unwrap();
    let v1 = w.clumps()[0].velocity.x;
    w.step_n(n_measure, dt).unwrap();
    let c = &w.clumps()[0];
    Incline { displacement: c.position.x - x0.x, speed: c.velocity.norm(), acceleration: (c.velocity.x - v1) / measure }
}

#[test]
fn f1_sliding_onset_at_tan_theta_equals_mu() {
    let mu: f64 = 0.5;
    let onset = mu.atan();
    let one = 1f64.to_radians();
    let below = incline(onset - one, mu, 0.05, 0.2, 0.15);
    let above = incline(onset + one, mu, 0.05, 0.2, 0.15);
    let th = onset + one;
    let a_th = G * (th.sin() - mu * th.cos());
    let err = rel(above.acceleration, a_th);
    println!("tripod on incline, μ = {mu}, atan μ = {:.3}°", onset.to_degrees());
    println!(
        "  θ = {:.3}°: displacement {:.3e} m, final speed {:.3e} m/s, acceleration {:.3e} m/s²",
        (onset - one).to_degrees(),
        below.displacement,
        below.speed,
        below.acceleration
    );
    println!(
        "  θ = {:.3}°: displacement {:.3e} m, final speed {:.3e} m/s, acceleration {:.5} m/s², g(sinθ − μcosθ) = {a_th:.5}, rel err {err:.2e}",
        th.to_degrees(),
        above.displacement,
        above.speed,
        above.acceleration
    );
    // Sticking: only the elastic Mindlin deflection (~0.2 µm), no creep.
    assert!(below.displacement.abs() < 1e-6, "tripod crept {} m below the friction angle", below.displacement);
    assert!(below.speed < 1e-5, "tripod still moving below the friction angle: {} m/s", below.speed);
    assert!(err < 0.03, "sliding acceleration off by {err}");
}

/// Tilt angle (rad) at which the tripod has slid `threshold` m, gravity tilting at a
/// constant `rate` (rad/s) from `from` (rad).
fn onset_angle(mu: f64, from: f64, rate: f64, threshold: f64) -> f64 {
    let dt = 1e-5;
    let mut w = tripod_world(mu, dt);
    // Turn smoothly to the start angle (quasi-static), then tilt at the constant rate.
    let n_ramp = (0.05 / dt) as u64;
    for k in 0..n_ramp {
        let f = 0.5 * (1.0 - (std::f64::consts::PI * k as f64 / n_ramp as f64).cos());
        w.set_gravity(tilted(from * f)).unwrap();
        w.step(dt).unwrap();
    }
    let x0 = w.clumps()[0].position.x;
    let mut theta = from;
    while theta < std::f64::consts::FRAC_PI_4 {
        theta += rate * dt;
        w.set_gravity(tilted(theta)).unwrap();
        w.step(dt).unwrap();
        if w.clumps()[0].position.x - x0 > threshold {
            return theta;
        }
    }
    panic!("no sliding up to 45°");
}

#[test]
fn f1_slowly_tilted_tripod_starts_sliding_at_atan_mu() {
    let mu: f64 = 0.5;
    let rate = 2f64.to_radians(); // 2 °/s
    let threshold = 1e-6; // m, 5× the elastic Mindlin deflection just before slip
    let onset = onset_angle(mu, 24f64.to_radians(), rate, threshold);
    let atan_mu = mu.atan();
    // After onset at θ₀ the acceleration grows as g (cos θ₀ + μ sin θ₀) rate (t − t₀), so
    // the threshold is crossed (6 s / (g (cos θ₀ + μ sin θ₀) rate))^(1/3) later.
    let lag = rate * (6.0 * threshold / (G * (atan_mu.cos() + mu * atan_mu.sin()) * rate)).cbrt();
    println!(
        "tripod tilted at 2 °/s: slid 1 µm at θ = {:.4}°; atan μ = {:.4}°; expected detection lag {:.4}° → onset {:.4}°",
        onset.to_degrees(),
        atan_mu.to_degrees(),
        lag.to_degrees(),
        (onset - lag).to_degrees()
    );
    assert!(onset > atan_mu, "slid before the friction angle");
    assert!((onset - lag - atan_mu).abs() < 0.1f64.to_radians(), "onset {}° off atan μ", (onset - lag).to_degrees());
}

#[test]
fn f2_rolling_friction_decelerates_at_five_sevenths_mu_r_g() {
    let mu_r = 0.05;
    let dt = 1e-5;
    let mut w = world(1, 0, WorldConfig { gravity: Vec3::new(0.0, 0.0, -G), ..Default::default() });
    let g = w.add_material(grain()).unwrap();
    let s = w.add_material(steel()).unwrap();
    w.set_interaction(g, s, interaction(0.5, 0.9, mu_r)).unwrap();
    let body = w.add_geometry_body(GeometryBody::at(Vec3::zeros(), s)).unwrap();
    w.add_shape(body, Shape::Plane { point: Vec3::zeros(), normal: Vec3::z() }).unwrap();
    let d0 = static_overlap(sphere_mass(R) * G, e_star(&grain(), &steel()), R);
    let v0 = 1.0;
    // Rolling along +x on z = 0: ω = (v/r) ŷ gives zero slip at the contact point.
    w.add_sphere(
        SphereDesc::new(Vec3::new(0.0, 0.0, R - d0), R, g)
            .velocity(Vec3::new(v0, 0.0, 0.0))
            .angular_velocity(Vec3::new(0.0, v0 / (R - d0), 0.0)),
    )
    .unwrap();
    assert!(dt < 0.5 * w.stability_limit().rayleigh);
    w.step_n(2_000, dt).unwrap(); // 20 ms: normal transients die out
    let (t1, v1) = (w.time(), w.particles()[0].velocity.x);
    w.step_n(30_000, dt).unwrap(); // 0.3 s
    let p = w.particles()[0];
    let (t2, v2) = (w.time(), p.velocity.x);
    let a = (v1 - v2) / (t2 - t1);
    let a_th = 5.0 / 7.0 * mu_r * G;
    let err = rel(a, a_th);
    let slip = p.velocity.x - p.angular_velocity.y * (R - d0);
    println!("rolling sphere, μ_r = {mu_r}: v {v1:.5} → {v2:.5} m/s over {:.3} s", t2 - t1);
    println!("  deceleration sim {a:.5} m/s², (5/7) μ_r g = {a_th:.5} m/s², rel err {err:.2e}; slip speed at the end {slip:.2e} m/s");
    assert!(err < 0.05, "rolling deceleration off by {err}");
    assert!(slip.abs() < 1e-3 * v2, "sphere slips: {slip} m/s");
}

/// A sphere resting on the axis of a plate that spins about that axis: only the rolling
/// friction acts (the plate's surface is still at the contact point). The torque the sphere
/// gets (−μ_r F_n R along the spin) must come back on the plate as its reaction, so that
/// particle and body together feel no net torque.
#[test]
fn f3_rolling_friction_torque_reaches_the_geometry() {
    let (mu_r, spin) = (0.1, 10.0);
    let dt = 1e-7;
    let mut w = world(1, 0, WorldConfig { gravity: Vec3::zeros(), ..Default::default() });
    let g = w.add_material(grain()).unwrap();
    let s = w.add_material(steel()).unwrap();
    w.set_interaction(g, s, interaction(0.5, 0.5, mu_r)).unwrap();
    let body = w.add_geometry_body(GeometryBody::at(Vec3::zeros(), s)).unwrap();
    w.add_shape(body, Shape::Plane { point: Vec3::zeros(), normal: Vec3::z() }).unwrap();
    w.set_body_velocity(body, Vec3::zeros(), Vec3::new(0.0, 0.0, spin)).unwrap();
    w.add_sphere(SphereDesc::new(Vec3::new(0.0, 0.0, R - 1e-6), R, g)).unwrap();
    w.step(dt).unwrap();
    let (p, b) = (&w.particles()[0], &w.geometry_bodies()[0]);
    let f_n = p.force.z;
    let lever = R - 1e-6;
    assert!(f_n > 0.0);
    assert!(rel(p.torque.z, mu_r * f_n * lever) < 1e-9, "particle torque {} vs μ_r F_n R = {}", p.torque.z, mu_r * f_n * lever);
    assert!((p.torque + b.torque).norm() <= 1e-12 * p.torque.norm(), "net torque {:?} + {:?}", p.torque, b.torque);
}

/// A member of a held clump pressed into a plane: nothing responds, so the contact is
/// skipped, not evaluated with infinite masses (which made the dashpot ∞·0 = NaN).
#[test]
fn a_held_clump_on_a_plane_stays_finite() {
    for motion in [Motion::Fixed, Motion::Prescribed] {
        let dt = 1e-7;
        let mut w = world(2, 0, WorldConfig { gravity: Vec3::zeros(), ..Default::default() });
        let g = w.add_material(grain()).unwrap();
        let s = w.add_material(steel()).unwrap();
        let body = w.add_geometry_body(GeometryBody::at(Vec3::zeros(), s)).unwrap();
        w.add_shape(body, Shape::Plane { point: Vec3::zeros(), normal: Vec3::z() }).unwrap();
        let centres = [Vec3::new(0.0, 0.0, R - 1e-5), Vec3::new(1.5 * R, 0.0, R - 1e-5)];
        w.add_clump(&centres, &[R, R], g, 0, ClumpMass::Density(RHO), motion).unwrap();
        w.step_n(10, dt).unwrap();
        assert!(w.geometry_bodies()[0].force.norm() == 0.0, "{motion:?}: a held clump pushed the plane");
        assert!(w.particles().iter().all(|p| p.position.iter().all(|x| x.is_finite())));
    }
}

/// A sphere pressed 10 µm into a flat square made of two triangles feels the force of a
/// plane on a face, on the shared diagonal and just off it, straight up, and it is one
/// contact at the shared corner too. Before the contacts of one body were merged the diagonal gave twice the force
/// (1.832 N against 0.916 N) and 0.1 mm off it 1.764 N.
#[test]
fn e5_a_split_flat_face_pushes_like_a_plane() {
    let overlap = 1e-5;
    let force_at = |x: f64, y: f64, mesh: bool| -> (f64, Vec3, u32) {
        let dt = 1e-8;
        let mut w = world(1, 0, WorldConfig { gravity: Vec3::zeros(), ..Default::default() });
        let g = w.add_material(grain()).unwrap();
        let s = w.add_material(steel()).unwrap();
        let body = w.add_geometry_body(GeometryBody::at(Vec3::zeros(), s)).unwrap();
        if mesh {
            let h = 0.02;
            let v = [Vec3::new(-h, -h, 0.0), Vec3::new(h, -h, 0.0), Vec3::new(h, h, 0.0), Vec3::new(-h, h, 0.0)];
            w.add_shape(body, Shape::Triangle { vertices: [v[0], v[1], v[2]] }).unwrap();
            w.add_shape(body, Shape::Triangle { vertices: [v[0], v[2], v[3]] }).unwrap();
        } else {
            w.add_shape(body, Shape::Plane { point: Vec3::zeros(), normal: Vec3::z() }).unwrap();
        }
        w.add_sphere(SphereDesc::new(Vec3::new(x, y, R - overlap), R, g)).unwrap();
        w.step(dt).unwrap();
        (w.particles()[0].force.z, w.particles()[0].force, w.diagnostics().geometry_contacts)
    };
    let (plane, _, _) = force_at(0.005, -0.005, false);
    assert!(rel(plane, 0.916) < 2e-3, "plane force {plane} (0.916 N expected)");
    for (x, y, what) in [(0.005, -0.005, "face"), (0.0, 0.0, "diagonal"), (0.004, 0.004, "diagonal"), (0.0041, 0.004, "0.1 mm off the diagonal")] {
        let (f, v, n) = force_at(x, y, true);
        assert_eq!(n, 1, "{what}: {n} contacts");
        assert!(rel(f, plane) < 1e-9, "{what}: {f} N vs the plane's {plane} N");
        assert!(v.x.abs() + v.y.abs() < 1e-9 * f.abs(), "{what}: sideways push {v:?}");
    }
    // The corner overhangs the square, so only the count is the plane's.
    let (_, _, n) = force_at(0.02, 0.02, true);
    assert_eq!(n, 1, "shared corner: {n} contacts");
}

/// A box's convex edge: a sphere over the top face near the edge feels the top face only
/// (the side triangle's closest point is on the shared edge, and shallower); a sphere on
/// the edge itself is one contact. A concave corner (two faces meeting inwards) keeps both
/// faces' contacts.
#[test]
fn e6_mesh_edges_and_corners_count_once_concave_corners_twice() {
    let overlap = 1e-5;
    let run = |tris: &[[Vec3; 3]], x: Vec3| -> (Vec3, u32) {
        let dt = 1e-8;
        let mut w = world(1, 0, WorldConfig { gravity: Vec3::zeros(), ..Default::default() });
        let g = w.add_material(grain()).unwrap();
        let s = w.add_material(steel()).unwrap();
        let body = w.add_geometry_body(GeometryBody::at(Vec3::zeros(), s)).unwrap();
        for t in tris {
            w.add_shape(body, Shape::Triangle { vertices: *t }).unwrap();
        }
        w.add_sphere(SphereDesc::new(x, R, g)).unwrap();
        w.step(dt).unwrap();
        (w.particles()[0].force, w.diagnostics().geometry_contacts)
    };
    let h = 0.02;
    // Top face z = 0 (x ≤ 0) and side face x = 0 (z ≤ 0), meeting at the edge x = z = 0;
    // 0.1 mm from the edge the side triangle still overlaps the sphere (by 9 µm).
    let top = [[Vec3::new(-h, -h, 0.0), Vec3::new(0.0, -h, 0.0), Vec3::new(0.0, h, 0.0)], [Vec3::new(-h, -h, 0.0), Vec3::new(0.0, h, 0.0), Vec3::new(-h, h, 0.0)]];
    let side = [[Vec3::new(0.0, -h, 0.0), Vec3::new(0.0, -h, -h), Vec3::new(0.0, h, -h)], [Vec3::new(0.0, -h, 0.0), Vec3::new(0.0, h, -h), Vec3::new(0.0, h, 0.0)]];
    let boxed: Vec<[Vec3; 3]> = top.iter().chain(side.iter()).copied().collect();
    let (alone, _) = run(&top, Vec3::new(-1e-4, 0.003, R - overlap));
    let (near_edge, n) = run(&boxed, Vec3::new(-1e-4, 0.003, R - overlap));
    assert_eq!(n, 1, "over the top face near the edge: {n} contacts");
    assert!((near_edge - alone).norm() <= 1e-9 * alone.norm(), "{near_edge:?} vs the top face alone {alone:?}");
    let d = (R - overlap) / 2f64.sqrt();
    let (on_edge, n) = run(&boxed, Vec3::new(d, 0.003, d));
    assert_eq!(n, 1, "on the convex edge: {n} contacts");
    assert!((on_edge.x - on_edge.z).abs() <= 1e-9 * on_edge.norm() && on_edge.x > 0.0, "edge push along the bisector: {on_edge:?}");
    // Concave: floor z = 0 and a wall x = 0 rising above it (x ≥ 0 side is free).
    let floor = [[Vec3::new(0.0, -h, 0.0), Vec3::new(h, -h, 0.0), Vec3::new(h, h, 0.0)], [Vec3::new(0.0, -h, 0.0), Vec3::new(h, h, 0.0), Vec3::new(0.0, h, 0.0)]];
    let wall = [[Vec3::new(0.0, -h, 0.0), Vec3::new(0.0, h, h), Vec3::new(0.0, -h, h)], [Vec3::new(0.0, -h, 0.0), Vec3::new(0.0, h, 0.0), Vec3::new(0.0, h, h)]];
    let corner: Vec<[Vec3; 3]> = floor.iter().chain(wall.iter()).copied().collect();
    let (both, n) = run(&corner, Vec3::new(R - overlap, 0.003, R - overlap));
    assert_eq!(n, 2, "in a concave corner: {n} contacts");
    assert!(rel(both.x, both.z) < 1e-9 && both.x > 0.0, "{both:?}");
}
