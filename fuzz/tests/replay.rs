//! Replays every committed corpus file through its target's body (stable toolchain, plain
//! `cargo test`): `cargo test --manifest-path fuzz/Cargo.toml --no-default-features`.
//! With `MAIZEDEM_FUZZ_SEEDS=1` the `seeds` test (re)writes the hand-made seeds of every
//! target into corpus/<target>/seed-* first (docs/fuzzing.md).

use std::path::Path;

use maizedem_fuzz::{capi, fmi2, overrides, scenario, state};

fn replay(target: &str, body: fn(&[u8])) {
    let files = maizedem_fuzz::corpus(target);
    assert!(!files.is_empty(), "corpus/{target} is empty");
    for (name, data) in &files {
        eprintln!("{target}/{name} ({} bytes)", data.len());
        body(data);
    }
    eprintln!("{target}: {} files replayed", files.len());
}

#[test]
fn replay_scenario() {
    replay("scenario", scenario::run);
}

#[test]
fn replay_overrides() {
    replay("overrides", overrides::run);
}

#[test]
fn replay_capi() {
    replay("capi", capi::run);
}

#[test]
fn replay_fmi2() {
    replay("fmi2", fmi2::run);
}

#[test]
fn replay_state() {
    replay("state", state::run);
}

/// `MAIZEDEM_FUZZ_INPUT=<target>:<file>` runs one file (a libFuzzer artifact, say) through
/// its target's body on stable, with a normal backtrace.
#[test]
fn input_from_env() {
    let Some(v) = std::env::var_os("MAIZEDEM_FUZZ_INPUT") else { return };
    let v = v.to_string_lossy().into_owned();
    let (target, file) = v.split_once(':').expect("MAIZEDEM_FUZZ_INPUT=<target>:<file>");
    let data = std::fs::read(file).unwrap();
    let body: fn(&[u8]) = match target {
        "scenario" => scenario::run,
        "overrides" => overrides::run,
        "capi" => capi::run,
        "fmi2" => fmi2::run,
        "state" => state::run,
        t => panic!("unknown target {t}"),
    };
    body(&data);
}

// ------------------------------------------------------------------ seeds

fn write(target: &str, name: &str, data: &[u8]) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus").join(target);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(format!("seed-{name}")), data).unwrap();
}

/// One f64 as the target's `Bytes::f64` reads it: raw bits (tag 255).
fn f(x: f64) -> Vec<u8> {
    let mut v = vec![255u8];
    v.extend_from_slice(&x.to_bits().to_le_bytes());
    v
}

#[test]
fn seeds() {
    if std::env::var_os("MAIZEDEM_FUZZ_SEEDS").is_none() {
        return;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let builtins = maizedem_fuzz::builtins();

    // scenario: the shipped scenario files, and catalogue strings.
    for dir in ["lab/scenarios", "tests/fmu/scenarios"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                let tag = dir.replace('/', "_");
                write("scenario", &format!("{tag}_{}", p.file_name().unwrap().to_string_lossy()), &std::fs::read(&p).unwrap());
            }
        }
    }
    for (i, name) in builtins.iter().enumerate() {
        write("scenario", &format!("catalogue_{i}"), format!("C{name}").as_bytes());
    }
    for (i, e) in maizedem_lab::experiment::names().enumerate() {
        write("scenario", &format!("experiment_{i}"), format!("C{e}?internode=4&resolution=coarse&seed=1{}", if e == "DC" { "&length=50" } else { "" }).as_bytes());
    }

    // overrides: three real parameters of each built-in, and the grammar's corners.
    for (i, name) in builtins.iter().enumerate() {
        let s = maizedem_lab::catalogue::load(name).unwrap();
        let text: Vec<String> = s.parameters().iter().take(3).map(|p| format!("{}={:e}", p.name, p.value * 1.5)).collect();
        let mut d = vec![i as u8];
        d.extend_from_slice(text.join(";\n").as_bytes());
        write("overrides", &format!("builtin_{i}"), &d);
    }
    write("overrides", "corners", b"\x00 scenario.duration = 0.5 ;; \n numerics.dt=1e-7;bond_class.x.tensile_strength=inf");

    // capi: create each built-in, drive it, save, load, flip, destroy.
    for (k, _) in builtins.iter().enumerate() {
        let mut d = vec![0u8, k as u8];
        d.extend([2, 0]);
        d.extend(f(0.01)); // set_input_at(0, 0.01)
        d.extend([4, 3]); // step(3)
        d.extend([5]);
        d.extend(f(1e-6)); // advance(1 µs)
        d.extend([7, 128, 0]); // save
        d.extend([4, 2]);
        d.extend([8, 0]); // load saved[0]
        d.extend([8, 0x10, 5, 0, 3]); // load saved[0] with a bit flipped
        d.extend([10, 0, 11, 4, 12, 0, 13, 0, 9, 1]);
        d.extend([6]);
        d.extend(f(1e-5)); // advance_to
        d.extend([0, 1, 2, 0, 0]); // destroy, create from text (empty: an error)
        write("capi", &format!("builtin_{k}"), &d);
    }

    // fmi2: the normal life of an instance, then its state functions.
    for (k, _) in builtins.iter().enumerate().take(4) {
        let mut d = vec![1u8]; // logging on
        d.extend([16, 0, 1, 0, 0, k as u8, 0]); // SetString(scenario = built-in k)
        d.extend([4, 0, 0, 0, 0, 0, 0, 0, 0]); // SetupExperiment(0)
        d.extend([5, 0, 0, 0, 6, 0, 0, 0]); // Enter, Exit
        d.extend([9, 0, 2, 17, 18, 0]); // GetReal of two variables
        d.extend([31, 0, 0, 0, 0]);
        d.extend(f(1e-6));
        d.extend([1]); // DoStep(1 µs)
        d.extend([17, 0, 0, 0, 0]); // GetFMUstate (new)
        d.extend([21, 0, 0, 0, 0, 1]); // Serialize it
        d.extend([22, 0, 0, 0, 0, 0]); // DeSerialize it
        d.extend([18, 0, 0, 0, 1]); // SetFMUstate(the deserialized)
        d.extend([31, 0, 0, 0, 0]);
        d.extend(f(1e-6));
        d.extend([1]);
        d.extend([42, 0, 0, 0, 3, 19, 0, 0, 0, 0, 7, 0, 0, 0, 8, 0, 0, 0]); // statuses, free, terminate, reset
        d.extend([2, 0, 0, 0, 0, 0]); // a second instance
        d.extend([3 | 0x80, 0, 0, 0, 3, 0, 0, 0]); // free both
        write("fmi2", &format!("life_{k}"), &d);
    }

    // state: real snapshots of each built-in after 5 steps, through each door (repaired
    // checksums: bit 7 of the selector).
    for (k, name) in builtins.iter().enumerate() {
        let run = state::stepped_run(name, 5);
        let mut b = vec![0; run.state_size()];
        let n = run.save_state(&mut b).unwrap();
        b.truncate(n);
        for door in [0u8, 1] {
            let mut d = vec![0x80 | (k as u8) << 2 | door];
            d.extend_from_slice(&b);
            write("state", &format!("{door}_{k}"), &d);
        }
        unsafe {
            let c = state::fmu_instance(name);
            let mut s = std::ptr::null_mut();
            assert_eq!(maizedem_fmu::fmi2GetFMUstate(c, &mut s), maizedem_fmu::fmi2::types::Status::Ok);
            let mut size = 0;
            maizedem_fmu::fmi2SerializedFMUstateSize(c, s, &mut size);
            let mut buf = vec![0u8; size];
            maizedem_fmu::fmi2SerializeFMUstate(c, s, buf.as_mut_ptr() as *mut _, size);
            let mut d = vec![0x80 | (k as u8) << 2 | 2];
            d.extend_from_slice(&buf);
            write("state", &format!("2_{k}"), &d);
            maizedem_fmu::fmi2FreeInstance(c);
        }
    }
}
