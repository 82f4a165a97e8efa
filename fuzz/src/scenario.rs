//! Target `scenario`: the scenario parser, validation and build.
//!
//! Input: `C` then a catalogue string (a built-in name or an experiment with options,
//! `SC?internode=4&resolution=coarse`), or else the whole input as scenario TOML text.
//!
//! Experiments: the options always go through `Options::parse`. Under the fuzzer (`cfg
//! fuzzing`, set by cargo-fuzz) the experiment's scenario builder does not run: one build
//! takes 3.7 s (EC) to 6.3 s (SC) under AddressSanitizer with comparison tracing (the ear's
//! and stalk's mass properties, `union_mass_properties`, are float loops that the tracing
//! slows most), far past the 1 s timeout, by design of the plant builder and not a hang.
//! The stable replay (`cargo test`) builds them in full.
//!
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
                if Options::parse(query).is_err() || cfg!(fuzzing) {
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

