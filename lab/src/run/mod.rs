//! A built scenario: the world plus the bindings of inputs and outputs, stepped in
//! communication steps. [`build`] makes it, [`bindings`] reads and drives it, [`stepping`]
//! advances it.

mod bindings;
mod build;
mod stepping;

use std::path::Path;

use maizedem_core::{Error as CoreError, Owned, Store, World};

use crate::error::{LabError, Result};
use crate::scenario::Scenario;
use bindings::{Inputs, Outputs};
use stepping::RigidDrive;
pub use build::default_memory_budget;

/// A running scenario.
pub struct Run {
    world: World<Owned>,
    inputs: Inputs,
    outputs: Outputs,
    drives: Vec<RigidDrive>,
    /// Nominal sub-step (s).
    dt: f64,
}

impl Run {
    /// Build a scenario's world. Capacities are those of `[capacity]` where given; else the
    /// particle, clump, body and shape counts are exact, bonds are counted (formation is
    /// retried once with the number it reports), and contact lists get 16 and 8 slots per
    /// particle.
    pub fn build(scenario: &Scenario) -> Result<Run> {
        Self::build_within(scenario, build::default_memory_budget())
    }

    /// [`Self::build`] with the world's buffers limited to `memory_budget` bytes (checked
    /// before anything is allocated; over it → the core's `CapacityExceeded` of
    /// `Store::Memory`, naming both figures). [`Self::build`] allows
    /// [`default_memory_budget`].
    pub fn build_within(scenario: &Scenario, memory_budget: usize) -> Result<Run> {
        let b = build::build(scenario, memory_budget)?;
        let mut run = Run { world: b.world, inputs: b.inputs, outputs: b.outputs, drives: b.drives, dt: b.dt };
        for k in 0..run.inputs.targets.len() {
            run.inputs.apply(&mut run.world, k)?;
        }
        stepping::apply_drives(&mut run.world, &run.drives, 0.0)?;
        Ok(run)
    }


    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.world.time()
    }
    /// Nominal sub-step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Number of inputs.
    pub fn input_count(&self) -> usize {
        self.inputs.targets.len()
    }
    /// Number of outputs.
    pub fn output_count(&self) -> usize {
        self.outputs.bindings.len()
    }
    /// Index of a named input.
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.inputs.names.iter().position(|n| n == name)
    }
    /// Index of a named output.
    pub fn output_index(&self, name: &str) -> Option<usize> {
        self.outputs.names.iter().position(|n| n == name)
    }
    /// Names of the inputs.
    pub fn input_names(&self) -> &[String] {
        &self.inputs.names
    }
    /// Names of the outputs.
    pub fn output_names(&self) -> &[String] {
        &self.outputs.names
    }

    /// Set input `i` (takes effect from the next sub-step).
    pub fn set_input(&mut self, i: usize, value: f64) -> Result<()> {
        if i >= self.inputs.targets.len() {
            return Err(LabError::Unknown(format!("input index {i} (the scenario has {})", self.inputs.targets.len())));
        }
        if !value.is_finite() {
            return Err(LabError::invalid(format!("input '{}' = {value}: must be finite", self.inputs.names[i])));
        }
        let old = self.inputs.targets[i].1;
        self.inputs.targets[i].1 = value;
        if let Err(e) = self.inputs.apply(&mut self.world, i) {
            self.inputs.targets[i].1 = old;
            return Err(e);
        }
        Ok(())
    }

    /// Current value of input `i`.
    pub fn input(&self, i: usize) -> Result<f64> {
        self.inputs.targets.get(i).map(|x| x.1).ok_or_else(|| LabError::Unknown(format!("input index {i}")))
    }

    /// Current value of output `i` (never allocates).
    pub fn output(&self, i: usize) -> Result<f64> {
        self.outputs.value(&self.world, i)
    }

    /// One communication step of length `h` (s): n = ceil(h/dt − 1e-9) equal sub-steps of
    /// h/n ≤ dt. Never allocates. On a core error the run stops after the last good sub-step.
    pub fn advance(&mut self, h: f64) -> Result<()> {
        let (n, sub) = self.substeps(h)?;
        stepping::substeps(&mut self.world, &self.drives, &mut self.outputs, n, sub)
    }

    /// The sub-steps a communication step of `h` (s) takes: (count, length (s)). Every
    /// driver (C ABI, FMU, CLI) steps by [`advance`](Self::advance), which uses this.
    pub fn substeps(&self, h: f64) -> Result<(u64, f64)> {
        stepping::plan(h, self.dt)
    }

    /// Take `n` sub-steps of the nominal dt. Never allocates.
    pub fn step(&mut self, n: u64) -> Result<()> {
        stepping::substeps(&mut self.world, &self.drives, &mut self.outputs, n, self.dt)
    }

    /// Advance to time `t` (s) (no-op when already there, within 1e-12 relative). A time
    /// before the current one is refused: time only runs forward (restore a saved state to
    /// go back).
    pub fn advance_to(&mut self, t: f64) -> Result<()> {
        let now = self.world.time();
        let h = t - now;
        let tolerance = 1e-12 * t.abs().max(now.abs()).max(1e-300);
        if h < -tolerance {
            return Err(LabError::Invalid(format!(
                "advance_to t = {t:e} s is before the current time {now:e} s: time only runs forward (restore a saved state to go back)"
            )));
        }
        if h <= tolerance {
            return Ok(());
        }
        self.advance(h)
    }

    /// Bytes a snapshot takes.
    pub fn state_size(&self) -> usize {
        self.world.state_size() + 8 * (self.inputs.targets.len() + self.outputs.derived.len()) + 16
    }

    /// Snapshot into `out` (never allocates); returns the bytes used.
    pub fn save_state(&self, out: &mut [u8]) -> Result<usize> {
        let need = self.state_size();
        if out.len() < need {
            return Err(LabError::Core(CoreError::CapacityExceeded { store: Store::State, capacity: out.len(), needed: need }));
        }
        let wn = self.world.save_state(&mut out[..need - 16 - 8 * (self.inputs.targets.len() + self.outputs.derived.len())])?;
        let mut at = wn;
        for x in self.inputs.targets.iter().map(|x| x.1).chain(self.outputs.derived.iter().copied()) {
            out[at..at + 8].copy_from_slice(&x.to_le_bytes());
            at += 8;
        }
        out[at..at + 8].copy_from_slice(&(wn as u64).to_le_bytes());
        at += 8;
        let sum = maizedem_core::checksum::fnv1a64(&out[..at]);
        out[at..at + 8].copy_from_slice(&sum.to_le_bytes());
        Ok(at + 8)
    }

    /// Restore a snapshot of this run (checksum and structure checked; on error the run is
    /// unchanged).
    pub fn load_state(&mut self, snap: &[u8]) -> Result<()> {
        let bad = |m: &str| LabError::Core(CoreError::BufferMismatch { what: if m.is_empty() { "snapshot" } else { "snapshot corrupted" } });
        let extra = 8 * (self.inputs.targets.len() + self.outputs.derived.len());
        if snap.len() < 16 + extra {
            return Err(bad("x"));
        }
        let (body, sum) = snap.split_at(snap.len() - 8);
        if maizedem_core::checksum::fnv1a64(body) != u64::from_le_bytes(sum.try_into().unwrap_or([0; 8])) {
            return Err(LabError::Core(CoreError::BufferMismatch { what: "snapshot checksum mismatch (corrupted)" }));
        }
        let wn = u64::from_le_bytes(body[body.len() - 8..].try_into().unwrap_or([0; 8])) as usize;
        if wn.checked_add(extra + 8) != Some(body.len()) {
            return Err(LabError::Core(CoreError::BufferMismatch { what: "snapshot is of a run with other inputs/outputs" }));
        }
        self.world.load_state(&body[..wn])?;
        let mut at = wn;
        let mut next = || {
            let x = f64::from_le_bytes(body[at..at + 8].try_into().unwrap_or([0; 8]));
            at += 8;
            x
        };
        for k in 0..self.inputs.targets.len() {
            self.inputs.targets[k].1 = next();
        }
        for k in 0..self.outputs.derived.len() {
            self.outputs.derived[k] = next();
        }
        Ok(())
    }

    /// Step on `threads` threads from now on (0: one per core). Results do not depend on
    /// it; without the feature `parallel` the run stays on one thread.
    pub fn set_threads(&mut self, threads: usize) -> Result<()> {
        Ok(self.world.set_threads(threads)?)
    }

    /// Threads a step runs on.
    pub fn threads(&self) -> usize {
        self.world.threads()
    }

    /// The world.
    pub fn world(&self) -> &World<Owned> {
        &self.world
    }

    /// Write `<stem>_particles.vtk` and `<stem>_bonds.vtk`.
    pub fn write_vtk(&self, stem: &Path) -> Result<()> {
        maizedem_core::vtk::write_files(&self.world, stem).map_err(|e| LabError::Io(format!("{}: {e}", stem.display())))
    }
}

#[cfg(test)]
mod tests {
    use crate::scenario::Scenario;

    /// A sphere falling from rest under 10 m/s², stepped at 0.1 ms; outputs follow.
    const FALL: &str = r#"
[scenario]
name = "fall"
duration = 0.1
[numerics]
dt = 1.0e-4
gravity = [0.0, 0.0, -10.0]
[[material]]
name = "grain"
youngs_modulus = 1.0e6
poisson_ratio = 0.3
density = 1000.0
[[sphere]]
name = "ball"
position = [0.0, 0.0, 1.0]
radius = 0.005
material = "grain"
"#;

    /// With symplectic Euler the falling speed after step k is g·k·h, so the mean over the
    /// steps k0+1 … k0+n of a window is g·h·(k0 + (n+1)/2) exactly.
    #[test]
    fn block_mean_holds_the_mean_of_the_last_closed_window() {
        let outputs = r#"
[[output]]
name = "fall_speed"
particle = "ball"
quantity = "velocity"
component = "norm"
[[output]]
name = "acquired_speed"
block_mean_of = "fall_speed"
window = 0.01
[[output]]
name = "peak_acquired_speed"
running_max = "acquired_speed"
"#;
        let mut run = super::Run::build(&Scenario::from_toml_str(&format!("{FALL}{outputs}")).unwrap()).unwrap();
        let (speed, acquired, peak) = (run.output_index("fall_speed").unwrap(), run.output_index("acquired_speed").unwrap(), run.output_index("peak_acquired_speed").unwrap());
        let (g, h) = (10.0, 1.0e-4);
        run.advance(0.0099).unwrap(); // 99 steps: no window closed yet
        assert_eq!(run.output(acquired).unwrap(), 0.0);
        run.advance(0.0151).unwrap(); // 250 steps: windows 1–100 and 101–200 closed
        assert!((run.output(speed).unwrap() - g * h * 250.0).abs() < 1e-12);
        let expected = g * h * (100.0 + 101.0 / 2.0);
        assert!((run.output(acquired).unwrap() - expected).abs() < 1e-12 * expected, "{} vs {expected}", run.output(acquired).unwrap());
        assert!((run.output(peak).unwrap() - expected).abs() < 1e-12 * expected);
    }

    /// Time runs forward only: the past is refused and leaves the run where it was; the
    /// present is a no-op; the future is reached to the step.
    #[test]
    fn advance_to_refuses_the_past() {
        let mut run = super::Run::build(&Scenario::from_toml_str(FALL).unwrap()).unwrap();
        run.advance_to(0.005).unwrap();
        let (t, hash) = (run.time(), run.world().state_hash());
        assert!((t - 0.005).abs() < 1e-12, "{t}");
        let err = run.advance_to(0.004).err().expect("the past is refused");
        assert!(matches!(err, crate::LabError::Invalid(_)) && err.to_string().contains("before the current time"), "{err}");
        assert_eq!((run.time(), run.world().state_hash()), (t, hash));
        run.advance_to(t).unwrap();
        assert_eq!(run.world().state_hash(), hash, "the present is a no-op");
        run.advance_to(0.0071).unwrap();
        assert!((run.time() - 0.0071).abs() < 1e-12);
    }

    /// A chain of 1e11 spheres (27 TB of buffers) is refused by the memory budget before
    /// anything is allocated; a small budget refuses a small world, and the default admits it.
    #[test]
    fn a_world_over_the_memory_budget_is_refused_before_allocation() {
        use maizedem_core::{Error as CoreError, Store};
        let huge = format!("{FALL}[[chain]]\nname = \"row\"\nstart = [0.0, 0.0, 0.0]\ndirection = [1.0, 0.0, 0.0]\ncount = 100000000000\nradius = 1.0e-3\nspacing = 2.0e-3\nmaterial = \"grain\"\n");
        let err = super::Run::build(&Scenario::from_toml_str(&huge).unwrap()).err().expect("refused");
        let crate::LabError::Core(CoreError::CapacityExceeded { store: Store::Memory, capacity, needed }) = err else { panic!("{err}") };
        assert!(needed > 10_000_000_000_000 && capacity == super::default_memory_budget(), "{err}");
        assert!(err.to_string().contains("memory budget exceeded"), "{err}");
        let small = Scenario::from_toml_str(FALL).unwrap();
        assert!(matches!(super::Run::build_within(&small, 100), Err(crate::LabError::Core(CoreError::CapacityExceeded { store: Store::Memory, capacity: 100, .. }))));
        assert!(super::Run::build(&small).is_ok());
    }

    #[test]
    fn block_mean_without_a_window_is_refused() {
        let text = format!("{FALL}[[output]]\nname = \"acquired\"\nblock_mean_of = \"time\"\n");
        let err = super::Run::build(&Scenario::from_toml_str(&text).unwrap()).err().expect("refused");
        assert!(err.to_string().contains("needs window"), "{err}");
    }
}
