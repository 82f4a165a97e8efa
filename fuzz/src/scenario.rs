//! Target `scenario`: the scenario parser, validation and build.
//!
//! Input: `C` then a catalogue string (a built-in name or an experiment with options,
//! `SC?internode=4&resolution=coarse`), or else the whole input as scenario TOML text.
//!
//! Experiments: the options always go through `Options::parse`; the experiment's scenario
//! builder runs only where one build fits the 1 s timeout under AddressSanitizer
//! ([`cheap_experiment`]): EC, and SC and DC at `resolution=coarse` with a numeric DC length.
//! The others cost 0.25–1.1 s each on the stable toolchain without sanitizer (LC, TB, CB, ED
//! at coarse; SC, DC at thesis: 0.45 s) by design (the plant builder), and are covered by
//! lab's own tests.
//! Checks: parsing, validation and building answer with a `LabError`, never a panic; a
//! parsed scenario's TOML (`Scenario::to_toml`) reads back and writes the same text again;
//! the build stays inside [`MEMORY_BUDGET`](crate::MEMORY_BUDGET) (a legal but huge world is
//! refused with `CapacityExceeded { store: Memory }` before anything is allocated).

use maizedem_lab::experiment::{self, Options};
use maizedem_lab::{catalogue, Run, Scenario};

use crate::MEMORY_BUDGET;

/// The body.
pub fn run(data: &[u8]) {
    let scenario = match data.split_first() {
        Some((b'C', rest)) => {
            let Ok(name) = std::str::from_utf8(rest) else { return };
            // Only names the catalogue resolves without the file system: a fuzzed path
            // could name a device or a huge file.
            let (base, query) = name.split_once('?').unwrap_or((name, ""));
            if catalogue::builtin_names().any(|n| n == name) {
                catalogue::load(name)
            } else if experiment::names().any(|n| n == base) {
                let Ok(o) = Options::parse(query) else { return };
                if !cheap_experiment(base, &o) {
                    return;
                }
                catalogue::load(name)
            } else {
                return;
            }
        }
        _ => {
            let Ok(text) = std::str::from_utf8(data) else { return };
            Scenario::from_toml_str(text)
        }
    };
    let Ok(s) = scenario else { return };
    if let Ok(text) = s.to_toml() {
        let again = Scenario::from_toml_str(&text).unwrap_or_else(|e| panic!("a scenario's own TOML does not read back: {e}\n{text}"));
        let text2 = again.to_toml().expect("the re-read scenario writes as TOML");
        assert_eq!(text, text2, "the TOML of a scenario is not a fixed point");
    }
    let _ = s.parameters();
    let _ = s.inputs();
    let _ = s.outputs();
    if let Ok(r) = Run::build_within(&s, MEMORY_BUDGET) {
        assert!(r.dt() > 0.0 && r.dt().is_finite(), "built run has dt = {}", r.dt());
        assert_eq!(r.input_count(), s.inputs().len());
        assert_eq!(r.output_count(), s.outputs().len());
    }
}

/// Whether experiment `name` with options `o` builds its scenario file in well under the
/// fuzzer's 1 s timeout (see the module doc for the measured costs).
pub fn cheap_experiment(name: &str, o: &Options) -> bool {
    let coarse = o.resolution == maizedem_lab::plant::Resolution::Coarse;
    match name {
        "EC" => true,
        "SC" => coarse,
        "DC" => coarse && o.extra.get("length").is_some_and(|l| l != "full"),
        _ => false,
    }
}
