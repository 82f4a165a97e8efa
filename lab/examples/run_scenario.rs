//! Run any scenario (built-in, experiment "NAME?options", or file) to its duration and print
//! its outputs every `duration/20`: `cargo run --release -p maizedem-lab --example run_scenario -- "EC?sheet=steel"`.

use maizedem_lab::Scenario;

fn main() {
    let spec = std::env::args().nth(1).unwrap_or_else(|| "cantilever".into());
    let s = match Scenario::load(&spec) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    println!("{}: {}", s.name(), s.description());
    let t0 = std::time::Instant::now();
    let mut run = s.build().unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2)
    });
    println!("particles {}, bonds {}, dt {:e} s, built in {:.2} s", run.world().particles().len(), run.world().bonds().len(), run.dt(), t0.elapsed().as_secs_f64());
    let names: Vec<String> = run.output_names().to_vec();
    let n = 20;
    for k in 1..=n {
        if let Err(e) = run.advance(s.duration() / n as f64) {
            eprintln!("{e}");
            std::process::exit(1);
        }
        let vals: Vec<String> = names.iter().enumerate().filter(|(_, n)| !n.starts_with("broken_bonds.")).map(|(i, n)| format!("{n}={:.5e}", run.output(i).unwrap())).collect();
        println!("{}", vals.join(" "));
    }
    println!("{} steps in {:.2} s", run.world().diagnostics().step, t0.elapsed().as_secs_f64());
}
