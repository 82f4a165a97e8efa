//! Runs every built-in verification scenario and prints analytic vs simulated.
//! Exit status 1 when any check fails.

use maizedem_lab::{catalogue, verify};

fn main() {
    let mut failed = 0;
    println!("{:<18} {:<26} {:>14} {:>14} {:>10} {:>10}  result", "scenario", "output", "analytic", "simulated", "error", "tolerance");
    for name in catalogue::builtin_names() {
        let t0 = std::time::Instant::now();
        let outcomes = catalogue::builtin(name).and_then(|s| verify::run_checks(&s));
        match outcomes {
            Ok(list) => {
                for o in list {
                    let err = if o.check.absolute { (o.simulated - o.check.expected).abs() } else { ((o.simulated - o.check.expected) / o.check.expected).abs() };
                    let kind = if o.check.absolute { "abs" } else { "rel" };
                    println!(
                        "{:<18} {:<26} {:>14.6e} {:>14.6e} {:>10.2e} {:>6.0e} {kind}  {}",
                        o.scenario,
                        o.check.output,
                        o.check.expected,
                        o.simulated,
                        err,
                        o.check.tolerance,
                        if o.passed { "ok" } else { "FAIL" }
                    );
                    if !o.passed {
                        failed += 1;
                    }
                }
            }
            Err(e) => {
                println!("{name:<18} error: {e}");
                failed += 1;
            }
        }
        eprintln!("  ({name}: {:.2} s)", t0.elapsed().as_secs_f64());
    }
    if failed > 0 {
        println!("{failed} check(s) failed");
        std::process::exit(1);
    }
    println!("all verification checks passed");
}
