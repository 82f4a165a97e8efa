//! Target `state`: the state deserialisers on mutated real snapshots, through the three
//! doors a snapshot comes in by: `Run::load_state` (lab, and under it the core's
//! `World::load_state`, core/src/world/snapshot.rs), `maizedem_world_load_state` (C ABI) and
//! `fmi2DeSerializeFMUstate` + `fmi2SetFMUstate` (FMU).
//!
//! Input: a selector byte, then the snapshot bytes. Selector bits 0–1: the door (0 lab,
//! 1 C ABI, 2 FMU, 3 lab again); bits 2–4: the built-in scenario whose world loads it;
//! bit 7: repair the checksums after the mutation (every layer's: the FMU's, the run's, the
//! world's), so that the structure checks behind them are reached — without it a mutation
//! is caught by the checksum. The corpus holds real snapshots of every built-in after a
//! few steps (`tests/replay.rs`, `MAIZEDEM_FUZZ_SEEDS=1`, writes them).
//!
//! Checks: a load answers with an error or OK, never a panic (and never
//! `MAIZEDEM_ERROR_INTERNAL` / fmi2Fatal); after an OK load a few sub-steps run without a
//! panic (they may stop with an error: the loaded values may be wild but finite); the
//! world's own pristine snapshot loads back afterwards.

use std::sync::Mutex;
use std::ffi::CString;
use std::ptr::null_mut;

use maizedem::*;
use maizedem_core::checksum::fnv1a64;
use maizedem_fmu::fmi2::types::*;
use maizedem_fmu::*;
use maizedem_lab::{Run, RunSpec};

use crate::{builtins, fmi2, MEMORY_BUDGET};

/// Sub-steps taken after a snapshot loads.
const STEPS: u64 = 3;

/// Overwrite the last 8 bytes of `b` with the FNV-1a of the rest (if there is room).
fn seal(b: &mut [u8]) {
    if b.len() >= 8 {
        let n = b.len() - 8;
        let s = fnv1a64(&b[..n]);
        b[n..].copy_from_slice(&s.to_le_bytes());
    }
}

/// Repair a run snapshot (lab/src/run/mod.rs layout: world bytes (sealed), inputs and derived
/// values, world length u64, checksum).
pub fn seal_run(b: &mut [u8]) {
    if b.len() >= 16 {
        let at = b.len() - 16;
        let wn = u64::from_le_bytes(b[at..at + 8].try_into().unwrap());
        if wn >= 8 && wn <= at as u64 {
            seal(&mut b[..wn as usize]);
        }
    }
    seal(b);
}

/// The fields of an FMU state the harness needs: where the model's run bytes are, the
/// scenario and VTK path the state names, and the FMU's time.
struct FmuFields {
    run: Option<(usize, usize)>,
    scenario: String,
    vtk_path: String,
    time: f64,
    mode: u8,
}

/// Parse an FMU state (fmu/src/fmi2/api.rs and fmu/src/model.rs layouts), bounds-checked.
fn fmu_fields(b: &[u8]) -> Option<FmuFields> {
    let mut p = 0usize;
    let mut take = |n: usize| -> Option<(usize, &[u8])> {
        if n > b.len().checked_sub(8)?.checked_sub(p)? {
            return None;
        }
        p += n;
        Some((p - n, &b[p - n..p]))
    };
    take(8)?;
    let gl = take(1)?.1[0] as usize;
    take(gl)?;
    let mode = take(1)?.1[0];
    take(8)?;
    let time = f64::from_le_bytes(take(8)?.1.try_into().ok()?);
    take(1 + 8 + 8 + 1)?;
    take(8)?; // model length
    // The model.
    take(1)?;
    let mut strs = Vec::new();
    for _ in 0..2 {
        let n = u32::from_le_bytes(take(4)?.1.try_into().ok()?) as usize;
        strs.push(String::from_utf8_lossy(take(n)?.1).into_owned());
    }
    take(4 + 4 + 8 + 8 * 8 + 1)?;
    let n = u32::from_le_bytes(take(4)?.1.try_into().ok()?) as usize;
    let vtk_path = String::from_utf8_lossy(take(n)?.1).into_owned();
    take(4 + 8)?;
    let run = if take(1)?.1[0] == 1 {
        let n = u64::from_le_bytes(take(8)?.1.try_into().ok()?) as usize;
        let (at, _) = take(n)?;
        Some((at, n))
    } else {
        None
    };
    Some(FmuFields { run, scenario: strs.swap_remove(0), vtk_path, time, mode })
}

/// Repair an FMU state: the run's checksums inside the model bytes, then the FMU's own.
pub fn seal_fmu(b: &mut [u8]) {
    if let Some(FmuFields { run: Some((at, n)), .. }) = fmu_fields(b) {
        seal_run(&mut b[at..at + n]);
    }
    seal(b);
}

struct Lab {
    run: Run,
    pristine: Vec<u8>,
}

struct Ffi {
    world: *mut MaizedemWorld,
    pristine: Vec<u8>,
}

struct Fmu {
    c: Component,
    pristine: FmuState,
}

/// The worlds the snapshots load into, one per door and built-in, made on first use and kept
/// for the process (in statics, where the leak checker sees them).
struct Doors {
    lab: Vec<Option<Lab>>,
    ffi: Vec<Option<Ffi>>,
    fmu: Vec<Option<Fmu>>,
}

// SAFETY: the raw handles are used only under the mutex, by one thread at a time.
unsafe impl Send for Doors {}

static DOORS: Mutex<Doors> = Mutex::new(Doors { lab: Vec::new(), ffi: Vec::new(), fmu: Vec::new() });

fn doors() -> std::sync::MutexGuard<'static, Doors> {
    DOORS.lock().unwrap_or_else(|e| e.into_inner())
}

/// Slot `k` of `v`, grown to hold it.
fn slot<T>(v: &mut Vec<Option<T>>, k: usize) -> &mut Option<T> {
    if v.len() <= k {
        v.resize_with(k + 1, || None);
    }
    &mut v[k]
}

/// A run of built-in `name` after `steps` sub-steps (what the corpus snapshots are of).
pub fn stepped_run(name: &str, steps: u64) -> Run {
    let s = RunSpec::named(name).scenario().expect("a built-in parses");
    let mut run = Run::build_within(&s, MEMORY_BUDGET).expect("a built-in builds within the fuzz budget");
    run.step(steps).expect("a built-in steps");
    run
}

/// An initialised FMU instance of built-in `name` (stepComplete, after one step of 2 dt).
pub unsafe fn fmu_instance(name: &str) -> Component {
    // fmi2Instantiate copies the callbacks.
    let c = fmi2::instantiate(&fmi2::callbacks(true), false);
    let s = CString::new(name).unwrap();
    let p = [s.as_ptr()];
    assert_eq!(fmi2SetString(c, [0u32].as_ptr(), 1, p.as_ptr()), Status::Ok);
    assert_eq!(fmi2SetupExperiment(c, FALSE, 0.0, 0.0, FALSE, 0.0), Status::Ok);
    assert_eq!(fmi2EnterInitializationMode(c), Status::Ok);
    assert_eq!(fmi2ExitInitializationMode(c), Status::Ok);
    let dt = dt_used(c);
    assert_eq!(fmi2DoStep(c, 0.0, 2.0 * dt, TRUE), Status::Ok);
    c
}

unsafe fn dt_used(c: Component) -> f64 {
    let mut dt = 0.0;
    let _ = fmi2GetReal(c, [501u32].as_ptr(), 1, &mut dt);
    dt
}

/// The body.
pub fn run(data: &[u8]) {
    let Some((&sel, snap)) = data.split_first() else { return };
    let names = builtins();
    let k = ((sel >> 2) & 7) as usize % names.len();
    let mut bytes = snap.to_vec();
    let repair = sel & 0x80 != 0;
    match sel & 3 {
        1 => unsafe { ffi_door(k, names[k], &mut bytes, repair) },
        2 => unsafe { fmu_door(k, names[k], &mut bytes, repair) },
        _ => lab_door(k, names[k], &mut bytes, repair),
    }
}

fn lab_door(k: usize, name: &str, bytes: &mut [u8], repair: bool) {
    if repair {
        seal_run(bytes);
    }
    {
        let mut d = doors();
        let lab = slot(&mut d.lab, k).get_or_insert_with(|| {
            let run = stepped_run(name, 0);
            let mut pristine = vec![0; run.state_size()];
            let n = run.save_state(&mut pristine).unwrap();
            pristine.truncate(n);
            Lab { run, pristine }
        });
        if lab.run.load_state(bytes).is_ok() {
            let _ = lab.run.step(STEPS);
            lab.run.load_state(&lab.pristine).expect("the pristine snapshot loads back");
        }
    }
}

unsafe fn ffi_door(k: usize, name: &str, bytes: &mut [u8], repair: bool) {
    if repair {
        seal_run(bytes);
    }
    {
        let mut d = doors();
        let f = slot(&mut d.ffi, k).get_or_insert_with(|| {
            assert_eq!(maizedem_set_memory_budget(MEMORY_BUDGET as u64), MaizedemStatus::MAIZEDEM_OK);
            let mut w = null_mut();
            let n = CString::new(name).unwrap();
            assert_eq!(maizedem_world_create(n.as_ptr(), &mut w), MaizedemStatus::MAIZEDEM_OK);
            let mut len = 0;
            maizedem_world_state_size(w, &mut len);
            let mut pristine = vec![0; len];
            let mut written = 0;
            assert_eq!(maizedem_world_save_state(w, pristine.as_mut_ptr(), len, &mut written), MaizedemStatus::MAIZEDEM_OK);
            pristine.truncate(written);
            Ffi { world: w, pristine }
        });
        let s = maizedem_world_load_state(f.world, bytes.as_ptr(), bytes.len());
        assert!(s != MaizedemStatus::MAIZEDEM_ERROR_INTERNAL, "load_state: INTERNAL");
        if s == MaizedemStatus::MAIZEDEM_OK {
            let s = maizedem_world_step(f.world, STEPS);
            assert!(s != MaizedemStatus::MAIZEDEM_ERROR_INTERNAL, "step after load_state: INTERNAL");
            let s = maizedem_world_load_state(f.world, f.pristine.as_ptr(), f.pristine.len());
            assert_eq!(s, MaizedemStatus::MAIZEDEM_OK, "the pristine snapshot loads back");
        }
    }
}

unsafe fn fmu_door(k: usize, name: &str, bytes: &mut [u8], repair: bool) {
    if repair {
        // Only states that name a built-in and no VTK output: a repaired state could name
        // any path as its scenario (read at load) or VTK stem (written at each step).
        match fmu_fields(bytes) {
            Some(f) if builtins().contains(&f.scenario.as_str()) && f.vtk_path.is_empty() => {}
            _ => return,
        }
        seal_fmu(bytes);
    }
    {
        let mut d = doors();
        let f = slot(&mut d.fmu, k).get_or_insert_with(|| {
            let c = fmu_instance(name);
            let mut pristine = null_mut();
            assert_eq!(fmi2GetFMUstate(c, &mut pristine), Status::Ok);
            Fmu { c, pristine }
        });
        let mut s: FmuState = null_mut();
        let st = fmi2DeSerializeFMUstate(f.c, bytes.as_ptr() as *const Byte, bytes.len(), &mut s);
        assert!(st != Status::Fatal, "fmi2DeSerializeFMUstate: fmi2Fatal");
        if st != Status::Ok {
            return;
        }
        let st = fmi2SetFMUstate(f.c, s);
        assert!(st != Status::Fatal, "fmi2SetFMUstate: fmi2Fatal");
        if st == Status::Ok {
            if let Some(fields) = fmu_fields(bytes) {
                // stepComplete (code: see fmu/src/fmi2/spec.rs Mode::code): step from its time.
                let dt = dt_used(f.c);
                if fields.mode == maizedem_fmu::fmi2::spec::Mode::StepComplete.code() && dt > 0.0 {
                    let st = fmi2DoStep(f.c, fields.time, STEPS as f64 * dt, TRUE);
                    assert!(st != Status::Fatal, "fmi2DoStep after a loaded state: fmi2Fatal");
                }
            }
        }
        assert!(fmi2FreeFMUstate(f.c, &mut s) != Status::Fatal);
        assert_eq!(fmi2SetFMUstate(f.c, f.pristine), Status::Ok, "the pristine state loads back");
    }
}
