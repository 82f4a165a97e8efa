//! The cost of contact detection in an experiment: steps a scenario (default
//! `ED?stalk=clamped`) for `--steps` sub-steps (the whole run: its step count is printed)
//! in `--chunks` chunks and prints the wall time
//! per step, the list rebuilds and the Verlet list size; then, at the final state, times the
//! grid pass of a list rebuild (grid build + candidate pairs + distance test) with the
//! multi-level grid the step uses and with the single grid sized by the largest sphere.
//!
//!     cargo run --release -p maizedem-lab --example ed_detect -- "ED?stalk=clamped" --steps 3000
//!
//! Prints one line `RESULT {json}`.

use std::time::Instant;

use maizedem_core::detect::census::{grid_pass, GridPass};
use maizedem_lab::{Run, RunSpec};

fn main() {
    let mut spec = "ED?stalk=clamped".to_string();
    let (mut steps, mut chunks, mut reps) = (3000u64, 10u64, 5u64);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = |flag: &str| -> u64 {
            let v = args.next().unwrap_or_else(|| panic!("{flag} needs a value"));
            v.parse().unwrap_or_else(|_| panic!("{flag} {v:?} is not an integer"))
        };
        match a.as_str() {
            "--steps" => steps = value("--steps"),
            "--chunks" => chunks = value("--chunks").max(1),
            "--reps" => reps = value("--reps").max(1),
            "-h" | "--help" => {
                eprintln!("usage: ed_detect [SCENARIO] [--steps N] [--chunks K] [--reps R (grid passes timed)]");
                return;
            }
            _ => spec = a,
        }
    }
    let s = RunSpec::named(&spec).scenario().expect("scenario");
    let t_build = Instant::now();
    let mut run = Run::build(&s).expect("build");
    let build_s = t_build.elapsed().as_secs_f64();
    let n = run.world().particles().len();
    let full = run.substeps(s.duration()).expect("duration").0;
    println!(
        "{spec}: {n} particles, {} bonds, dt {:e} s, built in {build_s:.2} s; the whole run is {full} steps",
        run.world().bonds().len(),
        run.dt()
    );
    {
        // Radii by factor-2 class (the grid's levels).
        let ps = run.world().particles();
        let r_min = ps.iter().fold(f64::INFINITY, |m, p| m.min(p.radius));
        let mut classes = std::collections::BTreeMap::<i32, (usize, f64, f64)>::new();
        for p in ps {
            let k = (p.radius / r_min).log2().floor() as i32;
            let e = classes.entry(k).or_insert((0, f64::INFINITY, 0.0));
            e.0 += 1;
            e.1 = e.1.min(p.radius);
            e.2 = e.2.max(p.radius);
        }
        for (k, (c, lo, hi)) in classes {
            println!("  radius class {k}: {c} spheres, r {:.3}–{:.3} mm", lo * 1e3, hi * 1e3);
        }
    }
    let per = steps.div_ceil(chunks);
    let (mut done, mut loop_s) = (0u64, 0.0f64);
    let rebuilds0 = run.world().diagnostics().rebuilds[0];
    while done < steps {
        let k = per.min(steps - done);
        let t0 = Instant::now();
        run.step(k).expect("step");
        let dt = t0.elapsed().as_secs_f64();
        loop_s += dt;
        done += k;
        let d = run.world().diagnostics();
        println!(
            "  step {done:>7}: {:.3} ms/step, candidates {}, contacts {}, rebuilds {}",
            dt / k as f64 * 1e3,
            d.contact_candidates,
            d.contacts,
            d.rebuilds[0] - rebuilds0
        );
    }
    let d = run.world().diagnostics();
    let rebuilds = d.rebuilds[0] - rebuilds0;
    let ms = loop_s / steps as f64 * 1e3;
    println!("  {steps} steps in {loop_s:.2} s: {ms:.3} ms/step, {rebuilds} rebuilds (one per {:.1} steps)", steps as f64 / rebuilds.max(1) as f64);
    let (ps, skin) = (run.world().particles(), run.world().skin());
    let GridPass { candidates: single_seen, in_reach: single_near, best_us: single_us, .. } = grid_pass::<false>(ps, skin, reps as usize);
    let GridPass { candidates: multi_seen, in_reach: multi_near, levels, best_us: multi_us } = grid_pass::<true>(ps, skin, reps as usize);
    assert_eq!(single_near, multi_near, "both grids find the same pairs in reach");
    let per_step = rebuilds as f64 / steps as f64 * 1e-3;
    println!(
        "  grid pass at the end: single grid {single_seen} candidates, {single_us:.0} µs; {levels} levels {multi_seen} candidates, {multi_us:.0} µs; \
{multi_near} in reach; at this rebuild rate {:.3} / {:.3} ms per step",
        single_us * per_step,
        multi_us * per_step
    );
    println!(
        "RESULT {{\"scenario\": \"{spec}\", \"particles\": {n}, \"steps\": {steps}, \"loop_s\": {loop_s}, \"ms_per_step\": {ms}, \
\"rebuilds\": {rebuilds}, \"candidates\": {}, \"contacts\": {}, \"levels\": {levels}, \"single_grid_candidates\": {single_seen}, \
\"single_grid_us\": {single_us}, \"levels_candidates\": {multi_seen}, \"levels_us\": {multi_us}, \"in_reach\": {multi_near}}}",
        d.contact_candidates, d.contacts
    );
}
