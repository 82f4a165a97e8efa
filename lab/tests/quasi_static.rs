//! Quasi-static check of the loading-rate scaling (SPEC 2.5): TB and SC on the coarse IN-4
//! (and LC on IN-8, Section B) at the experiment's default rate and at half of it. Halving the acceleration must move
//! the TB peak force and the SC work to κ = 0.75 (Eq. 3.12 from the preload, 2 N) by < 5 %,
//! SC must end with kinetic energy ≪ tool work (quasi_static_index < 0.05), and TB must have
//! quasi_static_index < 0.05 at its peak (where F_max is read).
//!
//! Both run on the default set of the coarse resolution (calibrated-coarse, the one the main
//! job uses): a softer set has slower waves, so the rate that is quasi-static depends on it.
//! SC: rate 200 vs 100 (~1340 spheres, the two runs side by side, ~40 s). TB: rate 100 vs
//! 50 on 4846 spheres for the first 40 % of the stroke (12 of 30 mm: the peak is at ~10 mm
//! with this set; the measured DoP is 6.2–8.5 mm), the peak (every step) as the mean of
//! three plants, ~6 min; `MAIZEDEM_QS_FULL=1` runs the whole stroke. Results of earlier
//! runs: docs/numerics.md, "The quasi-static test".
//!
//! The density scaling (`mass`) has no check of its own beyond
//! `density_scaling_is_rate_scaling_in_stretched_time`: with gravity 0, `mass=S` is the rate
//! × √S bit for bit, so the rate checks here cover it at the acceleration factor rate × √mass.
//! CB's check (`cb_peak_is_rate_independent`, the same for its peak, DoP and φ) is ignored: a
//! quasi-static CB takes hours (docs/numerics.md, "CB: what sets the time step and what a
//! quasi-static run costs").
//!
//! `cargo test -p maizedem-lab --test quasi_static -- --nocapture` prints the figures.

use maizedem_lab::experiment::{self, common::{apparatus, number}, Options};
use maizedem_lab::plant::{internode_geometry, PlantData, Resolution};
use maizedem_lab::Scenario;

/// Communication steps per run.
const SAMPLES: usize = 200;

/// Largest relative change allowed when the rate is halved.
const TOLERANCE: f64 = 0.05;

/// Tool displacement (m), tool force (N) and quasi-static index at every sample.
struct Curve {
    s: Vec<f64>,
    f: Vec<f64>,
    qsi: Vec<f64>,
    /// The engine's running maximum of the tool force at the end (every step, not only the
    /// samples: a sampled maximum of the jagged TB curve moves with the sample times).
    peak_every_step: f64,
    /// Wall-clock seconds.
    secs: f64,
}

impl Curve {
    /// First sample with the force above the preload.
    fn start(&self, preload: f64) -> usize {
        self.f.iter().position(|&f| f > preload).expect("the tool never reached the preload")
    }

    /// Peak force from the preload on: (force, displacement after the preload, index).
    fn peak(&self, preload: f64) -> (f64, f64, usize) {
        let k0 = self.start(preload);
        let k = (k0..self.f.len()).max_by(|&a, &b| self.f[a].total_cmp(&self.f[b])).unwrap();
        (self.f[k], self.s[k] - self.s[k0], k)
    }

    /// Work ∫F ds by the trapezoid rule (Eq. 3.12) from the preload to `travel` after it,
    /// and the force there (linear between samples).
    fn work_to(&self, preload: f64, travel: f64) -> (f64, f64) {
        let k0 = self.start(preload);
        let end = self.s[k0] + travel;
        assert!(*self.s.last().unwrap() >= end, "the run ends before {:.2} mm after the preload", travel * 1e3);
        let mut w = 0.0;
        for k in k0 + 1..self.f.len() {
            let (s0, s1, f0, f1) = (self.s[k - 1], self.s[k], self.f[k - 1], self.f[k]);
            if s1 >= end {
                let fe = f0 + (f1 - f0) * (end - s0) / (s1 - s0);
                return (w + 0.5 * (f0 + fe) * (end - s0), fe);
            }
            w += 0.5 * (f0 + f1) * (s1 - s0);
        }
        unreachable!()
    }
}

/// Fraction of the TB stroke the test runs (1 with `MAIZEDEM_QS_FULL=1`).
fn tb_fraction() -> f64 {
    if std::env::var("MAIZEDEM_QS_FULL").is_ok_and(|v| v == "1") {
        1.0
    } else {
        0.4
    }
}

/// Run experiment `name` on the coarse IN-`internode` (plant `seed`: packing and bond
/// strengths) at `rate` for `fraction` of its duration.
fn run(name: &str, internode: usize, rate: f64, fraction: f64, seed: u64) -> Curve {
    run_scaled(name, &format!("internode={internode}&seed={seed}"), rate, 1.0, fraction).0
}

/// Run experiment `name` with `options` (on the coarse resolution) at `rate` and density
/// scale `mass` for `fraction` of its duration; also its time step.
fn run_scaled(name: &str, options: &str, rate: f64, mass: f64, fraction: f64) -> (Curve, f64) {
    // The default set of the coarse resolution (calibrated-coarse): the one the main job runs.
    let mut o = Options::parse(&format!("{options}&resolution=coarse")).unwrap();
    o.rate = Some(rate);
    o.mass = mass;
    let mut s = Scenario::from_file(experiment::build(name, &o).unwrap()).unwrap();
    if fraction < 1.0 {
        let d = s.duration() * fraction;
        s.set_parameter("scenario.duration", d).unwrap();
    }
    let t0 = std::time::Instant::now();
    let mut r = maizedem_lab::Run::build(&s).unwrap();
    let idx = |n: &str| r.output_index(n).unwrap_or_else(|| panic!("{name}: no output {n}"));
    let (is, ifo, iq, ip) = (idx("tool_displacement"), idx("tool_force"), idx("quasi_static_index"), idx("peak_force"));
    let mut c = Curve { s: Vec::new(), f: Vec::new(), qsi: Vec::new(), peak_every_step: 0.0, secs: 0.0 };
    let h = s.duration() / SAMPLES as f64;
    for _ in 0..SAMPLES {
        r.advance(h).unwrap();
        c.s.push(r.output(is).unwrap());
        c.f.push(r.output(ifo).unwrap());
        c.qsi.push(r.output(iq).unwrap());
    }
    c.peak_every_step = r.output(ip).unwrap();
    c.secs = t0.elapsed().as_secs_f64();
    (c, r.dt())
}

/// The experiment at its default rate and at half of it, run side by side.
fn pair(name: &str, internode: usize, default_rate: f64, fraction: f64, seed: u64) -> (Curve, Curve) {
    std::thread::scope(|sc| {
        let slow = sc.spawn(|| run(name, internode, 0.5 * default_rate, fraction, seed));
        let fast = run(name, internode, default_rate, fraction, seed);
        (fast, slow.join().unwrap())
    })
}

fn preload(section: &str) -> f64 {
    number(&apparatus().unwrap(), section, "preload_N").unwrap()
}

fn change(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn tb_peak_force_is_rate_independent() {
    // Means over three plants (seeds 0–2), as for LC: the peak of one plant depends on the
    // order its bonds break in, which a halved rate (or a last-digit change of a parameter)
    // reshuffles — IN-4, seed 0 alone moved 4.2 % with one rounding of the set, 7.9 % with
    // the next.
    let rate = experiment::tb::DEFAULT_RATE;
    let pre = preload("TB");
    let fraction = tb_fraction();
    let seeds = [0u64, 1, 2];
    let (mut mf, mut ms) = (0.0, 0.0);
    for &seed in &seeds {
        let (fast, slow) = pair("TB", 4, rate, fraction, seed);
        let (_, sf, kf) = fast.peak(pre);
        let (_, ss, ks) = slow.peak(pre);
        let (pf, ps) = (fast.peak_every_step, slow.peak_every_step);
        println!(
            "TB IN-4 coarse seed {seed} ({:.0} % of the stroke): peak {pf:.2} N (sampled at {:.2} mm, qsi {:.2e}) at rate {rate} [{:.1} s]; {ps:.2} N (at {:.2} mm, qsi {:.2e}) at rate {} [{:.1} s]",
            100.0 * fraction,
            sf * 1e3,
            fast.qsi[kf],
            fast.secs,
            ss * 1e3,
            slow.qsi[ks],
            0.5 * rate,
            slow.secs
        );
        // With a shortened stroke: a maximum inside the window, not the force still rising.
        for (c, k) in [(&fast, kf), (&slow, ks)] {
            assert!(fraction == 1.0 || k < c.f.len() * 9 / 10, "TB: the force still rises at the end of the window ({:.1} mm)", c.s[c.s.len() - 1] * 1e3);
        }
        // KE/W where F_max is read (the sampled peak), as the validation's limit
        for (c, k, r) in [(&fast, kf, rate), (&slow, ks, 0.5 * rate)] {
            assert!(c.qsi[k] < 0.05, "TB seed {seed} at rate {r}: KE/W = {:.3} at the peak: not quasi-static", c.qsi[k]);
        }
        mf += pf / seeds.len() as f64;
        ms += ps / seeds.len() as f64;
    }
    let d = change(mf, ms);
    println!("TB IN-4 coarse, means of 3 plants: peak {mf:.2} vs {ms:.2} N at rates {rate} vs {}; change {:.2} %", 0.5 * rate, 100.0 * d);
    assert!(d < TOLERANCE, "TB mean peak force moves by {:.2} % when the rate is halved", 100.0 * d);
}

/// Density scaling is loading-rate scaling in stretched time: with gravity 0 (every stalk
/// experiment) nothing in the model has a time scale of its own (Hertz–Mindlin with
/// restitution damping ∝ √(k m), the non-viscous damping ι, rate-independent bonds and
/// plasticity), so `mass=S` at `rate=R` is the run at `rate=R·√S` with time stretched by √S:
/// dt × √S, the same steps, the same curves against the tool's travel. So the quasi-static
/// check of the rate (the tests below) is the check of the density scaling too, at the
/// acceleration factor rate × √mass; and density scaling cannot make a run cheaper than the
/// rate that gives the same acceleration (CB: docs/numerics.md, "CB: what sets the time
/// step"). S = 4 (√S = 2) scales every product by powers of two: checked bit for bit on the
/// first fifth of SC (~5000 steps each, a few seconds) and the first fiftieth of CB (~160 steps).
#[test]
fn density_scaling_is_rate_scaling_in_stretched_time() {
    for (name, options, rate, fraction) in [("SC", "internode=4", experiment::sc::DEFAULT_RATE, 0.2), ("CB", "", experiment::cb::DEFAULT_RATE, 0.02)] {
        let (a, dt_a) = run_scaled(name, options, rate, 1.0, fraction);
        let (b, dt_b) = run_scaled(name, options, 0.5 * rate, 4.0, fraction);
        assert_eq!(dt_b, 2.0 * dt_a, "{name}: dt × √S");
        for (k, ((sa, fa), (sb, fb))) in a.s.iter().zip(&a.f).zip(b.s.iter().zip(&b.f)).enumerate() {
            assert_eq!((sa, fa, a.qsi[k]), (sb, fb, b.qsi[k]), "{name}: sample {k} differs between mass 1, rate {rate} and mass 4, rate {}", 0.5 * rate);
        }
        assert!(a.f.iter().any(|&f| f > 1.0), "{name}: the tool loads the sample within the window");
        println!("{name}: mass 4 at rate {} = mass 1 at rate {rate}, bit for bit over {} samples (dt {dt_a:.4e} vs {dt_b:.4e} s) [{:.1} + {:.1} s]", 0.5 * rate, a.s.len(), a.secs, b.secs);
    }
}

#[test]
fn sc_work_is_rate_independent() {
    let rate = experiment::sc::DEFAULT_RATE;
    let pre = preload("SC");
    let kappa = number(&apparatus().unwrap(), "SC", "kappa_end").unwrap();
    let d = internode_geometry(&PlantData::load().unwrap(), Resolution::Coarse, 4).unwrap().outer_diameter;
    let (fast, slow) = pair("SC", 4, rate, 1.0, 0);
    let ((wf, ff), (ws, fs)) = (fast.work_to(pre, kappa * d), slow.work_to(pre, kappa * d));
    let (pf, _, kf) = fast.peak(pre);
    let (ps, _, ks) = slow.peak(pre);
    let d = change(wf, ws);
    let (qf, qs) = (*fast.qsi.last().unwrap(), *slow.qsi.last().unwrap());
    println!(
        "SC IN-4 coarse: work {wf:.3} J, F(κ=0.75) {:.0} N, peak {pf:.0} N (qsi {:.2e}), end qsi {qf:.2e} at rate {rate} [{:.1} s]; work {ws:.3} J, F(κ=0.75) {:.0} N, peak {ps:.0} N (qsi {:.2e}), end qsi {qs:.2e} at rate {} [{:.1} s]; work change {:.2} %",
        ff,
        fast.qsi[kf],
        fast.secs,
        fs,
        slow.qsi[ks],
        0.5 * rate,
        slow.secs,
        100.0 * d
    );
    assert!(d < TOLERANCE, "SC work moves by {:.2} % when the rate is halved", 100.0 * d);
    assert!(qf < 0.05 && qs < 0.05, "SC ends with kinetic energy / tool work = {qf:.3} (rate {rate}), {qs:.3} (rate {})", 0.5 * rate);
}

/// LC in Section B, whose force depends on the speed far more than Section A's (lc.rs): at
/// its own default rate, halving it moves the constant-phase force (κ = 0.30–0.45) and the
/// work to κ = 0.75 of IN-8 by < 5 %, both as means over three plants (seeds 0–2). Means,
/// because a single ring's collapse is path dependent: with the hollow fit the work of one
/// plant moved by 0.7–5.1 % between the two rates while the three plants differed by 2.8 % at
/// one rate. ~6.5 min, two runs at a time. Results with the shipped set: docs/numerics.md,
/// "The quasi-static test".
#[test]
fn lc_section_b_is_rate_independent() {
    let rate = experiment::lc::DEFAULT_RATE_SECTION_B;
    let pre = preload("LC");
    let kappa = number(&apparatus().unwrap(), "LC", "kappa_end").unwrap();
    let d = internode_geometry(&PlantData::load().unwrap(), Resolution::Coarse, 8).unwrap().outer_diameter;
    let constant = |c: &Curve| {
        let k0 = c.start(pre);
        let band: Vec<f64> = (k0..c.f.len()).filter(|&k| (0.30 * d..=0.45 * d).contains(&(c.s[k] - c.s[k0]))).map(|k| c.f[k]).collect();
        assert!(band.len() >= 5, "LC: {} samples in the constant phase", band.len());
        band.iter().sum::<f64>() / band.len() as f64
    };
    let seeds = [0u64, 1, 2];
    let mut sums = [[0.0; 2]; 2]; // [rate, rate/2] × [F_constant, work]
    for &seed in &seeds {
        let (fast, slow) = pair("LC", 8, rate, 1.0, seed);
        for (k, c) in [&fast, &slow].into_iter().enumerate() {
            let (w, _) = c.work_to(pre, kappa * d);
            sums[k][0] += constant(c);
            sums[k][1] += w;
            println!("LC IN-8 coarse seed {seed} rate {}: F_constant {:.2} N, work {w:.4} J [{:.1} s]", if k == 0 { rate } else { 0.5 * rate }, constant(c), c.secs);
        }
    }
    let n = seeds.len() as f64;
    let (cf, wf, cs, ws) = (sums[0][0] / n, sums[0][1] / n, sums[1][0] / n, sums[1][1] / n);
    let (dc, dw) = (change(cf, cs), change(wf, ws));
    println!("LC IN-8 coarse, means of 3 plants: F_constant {cf:.2} vs {cs:.2} N, work {wf:.4} vs {ws:.4} J at rates {rate} vs {}; changes {:.2} %, {:.2} %", 0.5 * rate, 100.0 * dc, 100.0 * dw);
    assert!(dc < TOLERANCE && dw < TOLERANCE, "LC IN-8: mean F_constant moves by {:.2} %, mean work by {:.2} % when the rate is halved", 100.0 * dc, 100.0 * dw);
}

/// CB's quasi-static check, as SC's and TB's: at rate R (`MAIZEDEM_CB_RATE`, default
/// [`CB_QUASI_STATIC_RATE`]) and R/2 the peak force F_max (every step), its displacement DoP
/// and the ultimate/peak ratio φ (the force at the end of the 200 mm stroke over the peak,
/// 4.2.4) move by < 5 %, and both runs have KE/W < 0.05 at the peak and at the end. **Ignored: not run by the test
/// command or the main job**, for its cost: the default rate takes 4.8·10⁵ steps and R/2
/// 9.7·10⁵ (dt 4.14·10⁻⁷ s, the node spheres' bonds; rotational-inertia or node-density
/// scaling would lift dt by ≤ 1.2–1.4×), ~13 ms a step on a quiet core: ~1.7 h and ~3.5 h,
/// side by side. docs/numerics.md, "CB: what sets the time step and what a quasi-static run
/// costs". Run it with
/// `cargo test --release -p maizedem-lab --test quasi_static cb_ -- --ignored --nocapture`.
#[test]
#[ignore]
fn cb_peak_is_rate_independent() {
    let rate = std::env::var("MAIZEDEM_CB_RATE").ok().map(|v| v.parse::<f64>().expect("MAIZEDEM_CB_RATE is a number")).unwrap_or(CB_QUASI_STATIC_RATE);
    let pre = preload("CB");
    let stroke = number(&apparatus().unwrap(), "CB", "stroke_mm").unwrap() * 1e-3;
    let (fast, slow) = std::thread::scope(|sc| {
        let slow = sc.spawn(|| run_scaled("CB", "", 0.5 * rate, 1.0, 1.0).0);
        (run_scaled("CB", "", rate, 1.0, 1.0).0, slow.join().unwrap())
    });
    let mut feats = Vec::new();
    for (c, r) in [(&fast, rate), (&slow, 0.5 * rate)] {
        let (f_max, dop, k) = c.peak(pre);
        assert!(*c.s.last().unwrap() >= stroke * (1.0 - 1e-6), "CB: the run ends before the stroke");
        let phi = c.f.last().unwrap() / f_max;
        let q = *c.qsi.last().unwrap();
        println!("CB coarse rate {r}: F_max {:.2} N every step ({f_max:.2} N sampled, qsi {:.2e} there), DoP {:.1} mm, φ {phi:.3}, end KE/W {q:.2e} [{:.0} s]", c.peak_every_step, c.qsi[k], dop * 1e3, c.secs);
        // read where the features are: at the peak and at the end (at the end alone the work
        // lost to breaking bonds hides an impact: 0.029 there at the default rate, 0.139 at its peak)
        assert!(q < 0.05 && c.qsi[k] < 0.05, "CB at rate {r}: KE/W = {:.3} at the peak, {q:.3} at the end: not quasi-static", c.qsi[k]);
        feats.push([c.peak_every_step, dop, phi]);
    }
    for (k, name) in ["F_max", "DoP", "φ"].into_iter().enumerate() {
        let d = change(feats[0][k], feats[1][k]);
        assert!(d < TOLERANCE, "CB {name} moves by {:.2} % when the rate is halved ({} vs {})", 100.0 * d, feats[0][k], feats[1][k]);
    }
}

/// The rate CB's quasi-static check starts from (300 mm/min × 200 = 1 m/s): KE/W ≈ (v / (ω δ))²
/// for a cantilever pushed at v to δ, with its first mode ω ≈ 2π / 0.07 s (docs/numerics.md),
/// gives ≲ 0.05 at the peak (δ ≈ 0.12 m) below ~2.6 m/s and a dynamic force swing
/// √(KE/W) ≲ 5 % below ~0.6 m/s; an estimate, not a measurement.
const CB_QUASI_STATIC_RATE: f64 = 200.0;

/// Every stalk experiment builds for the ends and the middle of the stalk, with the tool
/// clear of the sample and the fixed apparatus just touching it (no force before the tool
/// arrives), its options in the name and its accelerations in the description.
#[test]
fn stalk_experiments_build() {
    for name in ["SC", "LC", "TB"] {
        for p in [1, 4, 10] {
            let spec = format!("{name}?internode={p}&rate=1000&mass=2");
            let s = maizedem_lab::load(&spec).unwrap();
            assert!(s.name().starts_with(&format!("{name}?internode={p}&resolution=coarse&set=calibrated-coarse&rate=1000&mass=2")), "{}", s.name());
            assert!(s.description().contains("× rate 1000") && s.description().contains("density scale 2"), "{}", s.description());
            let mut r = maizedem_lab::Run::build(&s).unwrap();
            r.step(1).unwrap();
            let out = |n: &str| r.output(r.output_index(n).unwrap()).unwrap();
            assert_eq!(out("tool_force"), 0.0, "{spec}: the tool touches the sample at the start");
            assert_eq!(out("broken_bonds"), 0.0, "{spec}");
            let fixed = if name == "TB" { "supports_force" } else { "bottom_plate_force" };
            assert!(out(fixed).abs() < 1e-6, "{spec}: {fixed} = {} N at the start", out(fixed));
        }
    }
}
