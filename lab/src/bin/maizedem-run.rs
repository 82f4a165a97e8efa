//! Run any scenario (built-in name, experiment "NAME?options", or TOML file) to its duration,
//! printing its outputs `--prints` times, and optionally writing VTK files for ParaView.
//!
//!     maizedem-run "SC?internode=4" [--prints 20] [--vtk out/vtk/sc] [--frames 20] [--csv out.csv]
//!                  [--param interaction.core.IN-4.core.IN-4.static_friction=0.1] [--list-params]
//!
//! `--param NAME=VALUE` (repeatable) overrides a named parameter of the scenario before the
//! build, as the FMU's parameters do (`--list-params` prints the names and values).
//!
//! `--threads N` steps on N threads (0: one per core; default 1); results do not depend on it.
//! More than one needs the build feature `parallel` (`cargo run --release -p maizedem-lab
//! --features parallel --bin maizedem-run -- ...`); without it the run says it uses one.
//!
//! `--vtk STEM` writes STEM_<k>_particles.vtk and STEM_<k>_bonds.vtk at `--frames` evenly
//! spaced times (k = 0 is the start).

use std::io::Write;

use maizedem_lab::{Run, RunSpec};

fn fail(msg: impl std::fmt::Display) -> ! {
    eprintln!("maizedem-run: {msg}");
    std::process::exit(2)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mut spec = None;
    let (mut prints, mut frames, mut vtk, mut csv) = (20usize, 20usize, None::<String>, None::<String>);
    let (mut params, mut list_params, mut threads) = (Vec::<(String, f64)>::new(), false, 1usize);
    while let Some(a) = args.next() {
        let mut value = |name: &str| args.next().unwrap_or_else(|| fail(format!("{name} needs a value")));
        match a.as_str() {
            "--prints" => prints = value("--prints").parse().unwrap_or_else(|_| fail("--prints takes a count")),
            "--frames" => frames = value("--frames").parse().unwrap_or_else(|_| fail("--frames takes a count")),
            "--vtk" => vtk = Some(value("--vtk")),
            "--csv" => csv = Some(value("--csv")),
            "--threads" => threads = value("--threads").parse().unwrap_or_else(|_| fail("--threads takes a count (0 = one per core)")),
            "--param" => {
                let kv = value("--param");
                params.extend(RunSpec::parse_overrides(&kv).unwrap_or_else(|e| fail(format!("--param takes NAME=VALUE: {e}"))));
            }
            "--list-params" => list_params = true,
            "-h" | "--help" => {
                println!("usage: maizedem-run SCENARIO [--prints N] [--vtk STEM] [--frames N] [--csv FILE] [--threads N] [--param NAME=VALUE]... [--list-params]");
                return;
            }
            _ if spec.is_none() => spec = Some(a),
            other => fail(format!("unexpected argument '{other}'")),
        }
    }
    let spec = spec.unwrap_or_else(|| fail("give a scenario (built-in name, experiment or .toml path)"));
    let s = RunSpec { overrides: params, ..RunSpec::named(&spec) }.scenario().unwrap_or_else(|e| fail(e));
    if list_params {
        for p in s.parameters() {
            println!("{} = {:e} {} ({})", p.name, p.value, p.unit, p.description);
        }
        return;
    }
    println!("{}: {}", s.name(), s.description());
    let t0 = std::time::Instant::now();
    let mut run = Run::build(&s).unwrap_or_else(|e| fail(e));
    run.set_threads(threads).unwrap_or_else(|e| fail(format!("--threads {threads}: {e}")));
    let w = run.world();
    println!(
        "particles {}, bonds {}, dt {:e} s, {} thread(s), built in {:.2} s",
        w.particles().len(),
        w.bonds().len(),
        run.dt(),
        run.threads(),
        t0.elapsed().as_secs_f64()
    );
    let names: Vec<String> = run.output_names().to_vec();
    let mut csv_out = csv.map(|p| {
        let mut f = std::io::BufWriter::new(std::fs::File::create(&p).unwrap_or_else(|e| fail(format!("{p}: {e}"))));
        let _ = writeln!(f, "{}", names.join(","));
        f
    });
    // Advance in the finest grid the prints and frames need.
    let n = prints.max(frames).max(1);
    let frame_every = n.checked_div(frames).map_or(usize::MAX, |k| k.max(1));
    let print_every = (n / prints.max(1)).max(1);
    if let Some(stem) = &vtk {
        if let Some(dir) = std::path::Path::new(stem).parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        run.write_vtk(std::path::Path::new(&format!("{stem}_0"))).unwrap_or_else(|e| fail(e));
    }
    for k in 1..=n {
        run.advance(s.duration() / n as f64).unwrap_or_else(|e| fail(e));
        let values: Vec<f64> = (0..names.len()).map(|i| run.output(i).unwrap_or(f64::NAN)).collect();
        if let Some(f) = csv_out.as_mut() {
            let _ = writeln!(f, "{}", values.iter().map(|v| format!("{v:e}")).collect::<Vec<_>>().join(","));
        }
        if k % print_every == 0 {
            let shown: Vec<String> = names.iter().zip(&values).filter(|(n, _)| !n.starts_with("broken_bonds.")).map(|(n, v)| format!("{n}={v:.5e}")).collect();
            println!("{}", shown.join(" "));
        }
        if let Some(stem) = &vtk {
            if k % frame_every == 0 {
                run.write_vtk(std::path::Path::new(&format!("{stem}_{}", k / frame_every))).unwrap_or_else(|e| fail(e));
            }
        }
    }
    println!("{} steps in {:.2} s", run.world().diagnostics().step, t0.elapsed().as_secs_f64());
}
