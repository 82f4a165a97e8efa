//! The row unit as a machine model steps it: named inputs (the machine's speeds), named
//! outputs (torques, the ear, detachment, breakage, energies), the settling phase and the
//! settled snapshot (docs/row_unit.md). An FMU binds these names.
//!
//! This file drives a [`Run`], so it sits below `run` in the module order (the scenario
//! builder in `ru/mod.rs` does not use it).

use maizedem_core::Vec3;

use super::{bodies, data, number, Speeds, Spin};
use crate::error::{LabError, Result};
use crate::run::Run;
use crate::scenario::Scenario;

/// Named inputs: (name, unit, description). Each may change between communication steps.
pub const INPUTS: &[(&str, &str, &str)] = &[
    ("forward_speed", "m/s", "forward speed of the unit (+Y), every body of the unit"),
    ("stalk_roller_speed", "rpm", "speed of both stalk rollers (inner sides moving down; negative = reversing)"),
    ("chopper_speed", "rpm", "speed of the chopping blade"),
    ("chain_speed", "m/s", "speed of the gathering chains (inner strands moving rearward)"),
];

/// Named outputs: (name, unit, description), in the order of [`RowUnit::outputs`].
pub const OUTPUTS: &[(&str, &str, &str)] = &[
    ("time", "s", "engine time"),
    ("roller_left_torque", "N·m", "torque of the plant resisting the left stalk roller (about its axis, + = against its spin)"),
    ("roller_right_torque", "N·m", "torque of the plant resisting the right stalk roller"),
    ("chopper_torque", "N·m", "torque of the plant resisting the chopping blade"),
    ("ear_force", "N", "magnitude of the external force on the ear without its weight (contacts, the shank bond, damping)"),
    ("ear_speed", "m/s", "speed of the ear's centre of mass"),
    ("detached", "1", "1 once the shank–ear bond has broken"),
    ("detachment_time", "s", "engine time at the end of the communication step in which the ear came off (−1 before)"),
    ("cut_pieces", "1", "pieces of two or more bonded stalk/shank particles cut off the plant"),
    ("loose_particles", "1", "single particles with no intact bond (chopped debris)"),
    ("broken_bonds", "1", "bonds broken since the start, all classes"),
    ("work_roller_left", "J", "work done by the left stalk roller on the plant"),
    ("work_roller_right", "J", "work done by the right stalk roller"),
    ("work_chopper", "J", "work done by the chopping blade"),
    ("work_deck", "J", "work done by the deck plates and the row divider"),
    ("work_chains", "J", "work done by the four chain sprockets' lugs"),
    ("work_support", "J", "work done by the support (fixed: ≈ 0)"),
    ("kinetic_energy", "J", "kinetic energy of the plant"),
    ("bond_energy", "J", "elastic energy in the intact bonds"),
    ("contact_energy", "J", "elastic energy in the contacts"),
    ("dissipated_energy", "J", "energy dissipated since the start (damping, friction, plasticity)"),
    ("released_energy", "J", "strain energy released by bonds breaking since the start"),
    ("potential_energy", "J", "gravity and the support loads' potential (m g z + 8.77 N × z of the support spheres)"),
];

/// What [`RowUnit::settle`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settled {
    /// Engine time when the ear's speed had stayed below the limit for the hold time (s).
    pub time: f64,
    /// Ear speed then (m/s).
    pub ear_speed: f64,
    /// Largest ear speed during the hold (m/s).
    pub hold_max: f64,
}

/// The row unit: a [`Run`] of the RU scenario with the machine's named inputs and outputs.
pub struct RowUnit {
    run: Run,
    speeds: Speeds,
    /// (geometry index, spin) of each moving body, and its input indices (vy, ω).
    driven: Vec<(u32, Spin, usize, Option<usize>)>,
    ear: u32,
    shank_ear_class: usize,
    support_loads: Vec<(u32, f64)>,
    detachment_time: f64,
}

impl RowUnit {
    /// Build the row unit of experiment spec `spec` (e.g. `"RU?resolution=coarse&seed=1"`).
    pub fn new(spec: &str) -> Result<RowUnit> {
        let scenario = crate::catalogue::load(spec)?;
        Self::from_scenario(&scenario)
    }

    /// From a built RU scenario.
    pub fn from_scenario(scenario: &Scenario) -> Result<RowUnit> {
        Self::from_scenario_within(scenario, crate::run::default_memory_budget())
    }

    /// [`Self::from_scenario`] with the world's buffers limited to `memory_budget` bytes
    /// ([`Run::build_within`]).
    pub fn from_scenario_within(scenario: &Scenario, memory_budget: usize) -> Result<RowUnit> {
        let file = scenario.file();
        let run = Run::build_within(scenario, memory_budget)?;
        let geo = |n: &str| file.geometry.iter().position(|g| g.name == n).map(|i| i as u32).ok_or_else(|| LabError::Invalid(format!("RU: no geometry body {n}")));
        let input = |n: String| run.input_index(&n).ok_or_else(|| LabError::Invalid(format!("RU: no input {n}")));
        let mut driven = Vec::new();
        for (body, spin) in bodies()? {
            let w = match spin.axis() {
                Some(1) => Some(input(format!("{body}.wy"))?),
                Some(_) => Some(input(format!("{body}.wz"))?),
                None => None,
            };
            driven.push((geo(body)?, spin, input(format!("{body}.vy"))?, w));
        }
        let ear = file.clumps.iter().position(|c| c.name == "ear").ok_or_else(|| LabError::Invalid("RU: no ear clump".into()))? as u32;
        let shank_ear_class = file.bond_classes.iter().position(|c| c.name == crate::plant::BondKind::ShankEar.class_name(6)).ok_or_else(|| LabError::Invalid("RU: no shank–ear bond class".into()))?;
        let mut support_loads = Vec::new();
        for l in &file.loads {
            let i = file.spheres.iter().position(|s| s.name.as_deref() == Some(l.particle.as_str())).ok_or_else(|| LabError::Invalid(format!("RU: load on unknown sphere {}", l.particle)))?;
            support_loads.push((i as u32, -l.force[2]));
        }
        let speeds = Speeds::thesis()?;
        let mut ru = RowUnit { run, speeds, driven, ear, shank_ear_class, support_loads, detachment_time: -1.0 };
        ru.set_speeds(speeds)?;
        Ok(ru)
    }

    /// The run.
    pub fn run(&self) -> &Run {
        &self.run
    }

    /// Step on `threads` threads from now on ([`Run::set_threads`]; results do not depend on it).
    pub fn set_threads(&mut self, threads: usize) -> Result<()> {
        self.run.set_threads(threads)
    }

    /// The speeds now.
    pub fn speeds(&self) -> Speeds {
        self.speeds
    }

    /// Set every body's velocity from `s` (takes effect from the next sub-step).
    pub fn set_speeds(&mut self, s: Speeds) -> Result<()> {
        for x in [s.forward, s.roller, s.chopper, s.chain] {
            if !x.is_finite() {
                return Err(LabError::Invalid(format!("RU: speed {x} is not finite")));
            }
        }
        for &(_, spin, vy, w) in &self.driven {
            self.run.set_input(vy, s.forward)?;
            if let (Some(w), Some(a)) = (w, spin.axis()) {
                self.run.set_input(w, spin.omega(&s)[a])?;
            }
        }
        self.speeds = s;
        Ok(())
    }

    /// Set a named input (see [`INPUTS`]; rpm for the rotors).
    pub fn set_input(&mut self, name: &str, value: f64) -> Result<()> {
        let mut s = self.speeds;
        match name {
            "forward_speed" => s.forward = value,
            "stalk_roller_speed" => s.roller = super::rpm(value),
            "chopper_speed" => s.chopper = super::rpm(value),
            "chain_speed" => s.chain = value,
            _ => return Err(LabError::Unknown(format!("RU input '{name}' (known: {})", INPUTS.iter().map(|i| i.0).collect::<Vec<_>>().join(", ")))),
        }
        self.set_speeds(s)
    }

    /// One communication step of `h` s.
    pub fn advance(&mut self, h: f64) -> Result<()> {
        self.run.advance(h)?;
        if self.detachment_time < 0.0 && self.run.world().diagnostics().broken_per_class[self.shank_ear_class] > 0 {
            self.detachment_time = self.run.time();
        }
        Ok(())
    }

    /// Settle the plant with the unit standing (all speeds zero): advance in steps of the
    /// check interval until the ear's speed has stayed below the limit for the hold time
    /// (data/row_unit.toml [settling]); an error if that does not happen within its max
    /// time. The speeds are restored afterwards.
    pub fn settle(&mut self) -> Result<Settled> {
        let d = data()?;
        let limit = number(&d, "settling", "ear_speed_limit_m_per_s")?;
        let hold = number(&d, "settling", "hold_s")?;
        let h = number(&d, "settling", "check_interval_s")?;
        let max_time = number(&d, "settling", "max_time_s")?;
        self.settle_with(limit, hold, h, max_time)
    }

    /// [`Self::settle`] with its parameters given.
    pub fn settle_with(&mut self, limit: f64, hold: f64, h: f64, max_time: f64) -> Result<Settled> {
        let keep = self.speeds;
        self.set_speeds(Speeds::STILL)?;
        let t0 = self.run.time();
        let mut below_since: Option<f64> = None;
        let mut hold_max: f64 = 0.0;
        loop {
            self.advance(h)?;
            let v = self.ear_speed();
            let t = self.run.time();
            if v < limit {
                let since = *below_since.get_or_insert(t);
                hold_max = hold_max.max(v);
                if t - since >= hold - 1e-12 {
                    self.set_speeds(keep)?;
                    return Ok(Settled { time: t, ear_speed: v, hold_max });
                }
            } else {
                below_since = None;
                hold_max = 0.0;
            }
            if t - t0 >= max_time {
                self.set_speeds(keep)?;
                return Err(LabError::Invalid(format!("RU: the plant did not settle within {max_time} s: the ear's speed is {v:.3e} m/s, the limit {limit:e} m/s held for {hold} s (5.5)")));
            }
        }
    }

    /// Snapshot of the whole state (world, inputs, derived outputs) with the detachment time.
    pub fn save_state(&self) -> Result<Vec<u8>> {
        let mut buf = vec![0u8; self.run.state_size()];
        let n = self.run.save_state(&mut buf)?;
        buf.truncate(n);
        buf.extend_from_slice(&self.detachment_time.to_le_bytes());
        for x in [self.speeds.forward, self.speeds.roller, self.speeds.chopper, self.speeds.chain] {
            buf.extend_from_slice(&x.to_le_bytes());
        }
        Ok(buf)
    }

    /// Restore a snapshot of [`Self::save_state`] (of a row unit built from the same spec).
    pub fn load_state(&mut self, snap: &[u8]) -> Result<()> {
        if snap.len() < 40 {
            return Err(LabError::Invalid("RU snapshot too short".into()));
        }
        let (body, tail) = snap.split_at(snap.len() - 40);
        let f = |k: usize| f64::from_le_bytes(tail[8 * k..8 * k + 8].try_into().unwrap_or([0; 8]));
        self.run.load_state(body)?;
        self.detachment_time = f(0);
        self.speeds = Speeds { forward: f(1), roller: f(2), chopper: f(3), chain: f(4) };
        Ok(())
    }

    /// The ear's speed (m/s).
    pub fn ear_speed(&self) -> f64 {
        self.run.world().clumps()[self.ear as usize].velocity.norm()
    }

    /// Resisting torque on body `k` of [`bodies`] about its spin axis (+ = against its
    /// nominal spin).
    fn resisting_torque(&self, k: usize) -> f64 {
        let (b, spin, _, _) = self.driven[k];
        let g = &self.run.world().geometry_bodies()[b as usize];
        match spin.axis() {
            Some(a) => -g.torque[a] * spin.omega(&Speeds { forward: 0.0, roller: 1.0, chopper: 1.0, chain: 1.0 })[a].signum(),
            None => 0.0,
        }
    }

    fn work_of(&self, names: &[&str]) -> f64 {
        let w = self.run.world();
        let list = bodies().unwrap_or_default();
        self.driven.iter().zip(&list).filter(|(_, (n, _))| names.contains(n)).map(|((b, ..), _)| w.geometry_bodies()[*b as usize].work).sum()
    }

    /// Gravity and support-load potential (J): Σ m g z over free particles and clumps,
    /// + F z over the support spheres.
    pub fn potential_energy(&self) -> f64 {
        let w = self.run.world();
        let g = w.config().gravity;
        let mut u = 0.0;
        for p in w.particles() {
            if p.motion != maizedem_core::Motion::ClumpMember {
                u -= p.mass * g.dot(&p.position);
            }
        }
        for c in w.clumps() {
            u -= c.mass * g.dot(&c.position);
        }
        for &(i, f) in &self.support_loads {
            u += f * w.particles()[i as usize].position.z;
        }
        u
    }

    /// (cut pieces of ≥ 2 particles, loose single particles): the connected components of
    /// the intact-bond graph (a clump one node; fixed spheres left out) other than the one
    /// holding the support spheres.
    pub fn pieces(&self) -> (usize, usize) {
        let w = self.run.world();
        let ps = w.particles();
        let node = |i: u32| {
            let p = &ps[i as usize];
            if p.clump != u32::MAX {
                ps.len() + p.clump as usize
            } else {
                i as usize
            }
        };
        let mut parent: Vec<usize> = (0..ps.len() + w.clumps().len()).collect();
        fn find(p: &mut [usize], mut x: usize) -> usize {
            while p[x] != x {
                p[x] = p[p[x]];
                x = p[x];
            }
            x
        }
        for b in w.bonds().iter().filter(|b| b.is_intact()) {
            let (ra, rb) = (find(&mut parent, node(b.a)), find(&mut parent, node(b.b)));
            if ra != rb {
                parent[ra] = rb;
            }
        }
        let root = self.support_loads.first().map(|&(i, _)| find(&mut parent, node(i)));
        let mut size = vec![0usize; parent.len()];
        for i in 0..ps.len() as u32 {
            if ps[i as usize].clump == u32::MAX && ps[i as usize].motion != maizedem_core::Motion::Fixed {
                let r = find(&mut parent, i as usize);
                size[r] += 1;
            }
        }
        let (mut pieces, mut loose) = (0, 0);
        for (r, &s) in size.iter().enumerate() {
            if Some(r) == root || s == 0 {
                continue;
            }
            if s >= 2 {
                pieces += 1;
            } else {
                loose += 1;
            }
        }
        (pieces, loose)
    }

    /// Every output of [`OUTPUTS`], in order.
    pub fn outputs(&self) -> Vec<f64> {
        let w = self.run.world();
        let d = w.diagnostics();
        let ear = &w.clumps()[self.ear as usize];
        let weight: Vec3 = w.config().gravity * ear.mass;
        let (pieces, loose) = self.pieces();
        vec![
            d.time,
            self.resisting_torque(0),
            self.resisting_torque(1),
            self.resisting_torque(3),
            (ear.force - weight).norm(),
            ear.velocity.norm(),
            if self.detachment_time >= 0.0 { 1.0 } else { 0.0 },
            self.detachment_time,
            pieces as f64,
            loose as f64,
            d.broken_total() as f64,
            self.work_of(&["roller_left"]),
            self.work_of(&["roller_right"]),
            self.work_of(&["chopper"]),
            self.work_of(&["deck"]),
            self.work_of(&["chain_left_front", "chain_left_rear", "chain_right_front", "chain_right_rear"]),
            w.geometry_bodies()[0].work,
            d.kinetic_energy,
            d.bond_energy,
            d.contact_energy,
            d.dissipated_energy,
            d.released_energy,
            self.potential_energy(),
        ]
    }

    /// A named output (see [`OUTPUTS`]) or a per-class broken-bond count `broken_bonds.<class>`.
    pub fn output(&self, name: &str) -> Result<f64> {
        if let Some(k) = OUTPUTS.iter().position(|o| o.0 == name) {
            return Ok(self.outputs()[k]);
        }
        match self.run.output_index(name) {
            Some(i) if name.starts_with("broken_bonds.") => self.run.output(i),
            _ => Err(LabError::Unknown(format!("RU output '{name}'"))),
        }
    }
}
