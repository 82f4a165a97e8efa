//! Refactors change no behaviour: every verification scenario (run to its duration) and one
//! short run of each experiment end in exactly the state recorded in `golden/states.txt`
//! (the world's `state_hash` and every output, printed as the shortest text that reads back
//! to the same f64, so an equal line means bit-identical).
//!
//! A change that is meant to change results regenerates the file:
//! `MAIZEDEM_BLESS=1 cargo test -p maizedem-lab --test golden` — and says why in its commit.

use std::fmt::Write as _;



/// Experiments at the default (coarse) resolution and set, each stepped `steps` sub-steps of
/// its own time step in 8 communication steps: long enough to load the specimen, short
/// enough for a test. The list covers the bond laws (elastic, plastic at IN-1 and IN-6 of the
/// calibrated set), the Section B pith, the ear clump on geometry, the blade, and overrides.
const EXPERIMENTS: &[(&str, u64)] = &[
    ("SC?internode=4", 4000),
    ("SC?internode=8&rate=400", 4000),
    ("LC?internode=4", 4000),
    ("TB?internode=1", 4000),
    ("TB?internode=6&direction=45", 4000),
    ("CB", 3000),
    ("DC?internode=4", 4000),
    ("DC?internode=10&ends=free", 3000),
    ("ED", 1500),
    ("EC?orientation=radial&sheet=polyethylene", 3000),
    ("SC?internode=3&set=reference&mass=4&seed=2", 3000),
];

fn record(line: &mut String, name: &str, run: &maizedem_lab::Run) {
    write!(line, "{name} | hash {:016x} | t {:?}", run.world().state_hash(), run.time()).unwrap();
    for (i, n) in run.output_names().iter().enumerate() {
        write!(line, " | {n} {:?}", run.output(i).unwrap()).unwrap();
    }
    line.push('\n');
}

fn current() -> String {
    let mut out = String::new();
    for name in maizedem_lab::catalogue::builtin_names() {
        let s = maizedem_lab::catalogue::builtin(name).unwrap();
        let mut run = maizedem_lab::Run::build(&s).unwrap_or_else(|e| panic!("{name}: {e}"));
        let h = s.duration() / 10.0;
        for _ in 0..10 {
            run.advance(h).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        record(&mut out, name, &run);
    }
    for &(name, steps) in EXPERIMENTS {
        experiment(&mut out, name, steps, 1);
    }
    out
}

/// One entry of [`EXPERIMENTS`], stepped on `threads` threads.
fn experiment(out: &mut String, name: &str, steps: u64, threads: usize) {
    let s = maizedem_lab::load(name).unwrap_or_else(|e| panic!("{name}: {e}"));
    let mut run = maizedem_lab::Run::build(&s).unwrap_or_else(|e| panic!("{name}: {e}"));
    run.set_threads(threads).unwrap();
    let h = run.dt() * (steps / 8) as f64;
    for _ in 0..8 {
        run.advance(h).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    record(out, name, &run);
}

/// The experiments whose runs cover clumps on geometry (ED, EC), breakage (DC) and the
/// plastic law (TB IN-1) end in their recorded one-thread state on two threads too.
#[cfg(feature = "parallel")]
#[test]
fn on_two_threads_the_experiments_end_in_their_recorded_state() {
    let recorded = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/states.txt")).unwrap();
    for &(name, steps) in EXPERIMENTS.iter().filter(|(n, _)| ["ED", "EC", "DC?internode=4", "TB?internode=1"].iter().any(|p| n.starts_with(p))) {
        let mut now = String::new();
        experiment(&mut now, name, steps, 2);
        let want = recorded.lines().find(|l| l.starts_with(&format!("{name} |"))).unwrap_or_else(|| panic!("{name} is not recorded"));
        assert_eq!(now.trim_end(), want, "{name} on two threads");
    }
}

#[test]
fn every_scenario_and_experiment_ends_in_its_recorded_state() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/states.txt");
    let now = current();
    if std::env::var_os("MAIZEDEM_BLESS").is_some() {
        std::fs::create_dir_all(std::path::Path::new(path).parent().unwrap()).unwrap();
        std::fs::write(path, &now).unwrap();
        return;
    }
    let recorded = std::fs::read_to_string(path).expect("tests/golden/states.txt (MAIZEDEM_BLESS=1 writes it)");
    let mut differ = Vec::new();
    for (a, b) in recorded.lines().zip(now.lines()) {
        if a != b {
            differ.push(format!("recorded: {a}\n     now: {b}"));
        }
    }
    assert_eq!(recorded.lines().count(), now.lines().count(), "number of recorded cases");
    assert!(differ.is_empty(), "{} of {} cases changed:\n{}", differ.len(), now.lines().count(), differ.join("\n"));
}
