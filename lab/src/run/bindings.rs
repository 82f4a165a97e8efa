//! What a run's inputs drive and its outputs read: bindings resolved once at build, then
//! evaluated against the world without allocating.

use maizedem_core::math::rotation_vector;
use maizedem_core::{Owned, Quat, Vec3, World};

use crate::error::{LabError, Result};

/// Which vector component an output reads.
#[derive(Clone, Copy, Debug)]
pub(super) enum Component {
    X,
    Y,
    Z,
    Norm,
}

impl Component {
    pub(super) fn parse(c: Option<&str>, what: &str) -> Result<Self> {
        Ok(match c.unwrap_or("norm") {
            "x" => Component::X,
            "y" => Component::Y,
            "z" => Component::Z,
            "norm" => Component::Norm,
            other => return Err(LabError::invalid(format!("{what}: component '{other}' is not x, y, z or norm"))),
        })
    }
    pub(super) fn of(self, v: &Vec3) -> f64 {
        match self {
            Component::X => v.x,
            Component::Y => v.y,
            Component::Z => v.z,
            Component::Norm => v.norm(),
        }
    }
    pub(super) fn index(self) -> usize {
        match self {
            Component::X => 0,
            Component::Y => 1,
            Component::Z => 2,
            Component::Norm => 0,
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub(super) enum BodyQuantity {
    Position,
    Displacement,
    Velocity,
    AngularVelocity,
    Rotation,
    Force,
    Torque,
    Work,
    AngularMomentum,
}

impl BodyQuantity {
    pub(super) fn parse(q: &str, what: &str) -> Result<Self> {
        Ok(match q {
            "position" => BodyQuantity::Position,
            "displacement" => BodyQuantity::Displacement,
            "velocity" => BodyQuantity::Velocity,
            "angular_velocity" => BodyQuantity::AngularVelocity,
            "rotation" => BodyQuantity::Rotation,
            "force" => BodyQuantity::Force,
            "torque" => BodyQuantity::Torque,
            "work" => BodyQuantity::Work,
            "angular_momentum" => BodyQuantity::AngularMomentum,
            other => return Err(LabError::invalid(format!("{what}: unknown quantity '{other}'"))),
        })
    }
}

#[derive(Clone, Copy, Debug)]
pub(super) enum BondQuantity {
    Axial,
    Shear,
    Moment,
    Tensile,
    Intact,
}

#[derive(Clone, Copy, Debug)]
pub(super) enum Binding {
    Standard(usize),
    BrokenClass(usize),
    Particle { index: u32, q: BodyQuantity, c: Component, x0: Vec3, q0: Quat },
    Geometry { index: u32, q: BodyQuantity, c: Component, x0: Vec3, q0: Quat },
    Clump { index: u32, q: BodyQuantity, c: Component, x0: Vec3, q0: Quat },
    Bond { index: usize, q: BondQuantity },
    AllBonds { q: BondQuantity },
    RunningMax { slot: usize, of: usize },
    TimePositive { slot: usize, of: usize },
    Sample { slot: usize, of: usize, at: f64 },
    Change { slot: usize, of: usize, at: f64 },
    Ratio { num: usize, den: usize },
    /// Slots: [integral, elapsed, held mean].
    BlockMean { slot: usize, of: usize, window: f64 },
}

#[derive(Clone, Copy, Debug)]
pub(super) enum InputTarget {
    GeometryVelocity { body: u32, axis: usize, angular: bool },
    ParticleForce { particle: u32, axis: usize, torque: bool },
    ParticleVelocity { particle: u32, axis: usize },
}

/// The inputs a master drives: names and (target, current value).
pub(super) struct Inputs {
    pub(super) names: Vec<String>,
    pub(super) targets: Vec<(InputTarget, f64)>,
}

impl Inputs {
    pub(super) fn apply(&self, world: &mut World<Owned>, k: usize) -> Result<()> {
        let (target, value) = self.targets[k];
        match target {
            InputTarget::GeometryVelocity { body, axis, angular } => {
                let g = world.geometry_bodies()[body as usize];
                let (mut v, mut wv) = (g.velocity, g.angular_velocity);
                if angular {
                    wv[axis] = value;
                } else {
                    v[axis] = value;
                }
                world.set_body_velocity(body, v, wv)?;
            }
            InputTarget::ParticleForce { particle, axis, torque } => {
                let p = world.particles()[particle as usize];
                let (mut f, mut t) = (p.external_force, p.external_torque);
                if torque {
                    t[axis] = value;
                } else {
                    f[axis] = value;
                }
                world.set_external_load(particle, f, t)?;
            }
            InputTarget::ParticleVelocity { particle, axis } => {
                let p = world.particles()[particle as usize];
                let mut v = p.velocity;
                v[axis] = value;
                world.set_particle_kinematics(particle, p.position, p.orientation, v, p.angular_velocity)?;
            }
        }
        Ok(())
    }
}

/// The outputs: names, bindings, the state of derived outputs, and the tool they measure.
pub(super) struct Outputs {
    pub(super) names: Vec<String>,
    pub(super) bindings: Vec<Binding>,
    pub(super) derived: Vec<f64>,
    /// (geometry body, unit tool axis, start position).
    pub(super) tool: Option<(u32, Vec3, Vec3)>,
}

impl Outputs {
    /// Current value of output `i` (never allocates).
    pub(super) fn value(&self, w: &World<Owned>, i: usize) -> Result<f64> {
        let b = self.bindings.get(i).ok_or_else(|| LabError::Unknown(format!("output index {i}")))?;
        Ok(self.evaluate(w, b))
    }

    fn evaluate(&self, w: &World<Owned>, b: &Binding) -> f64 {
        let d = w.diagnostics();
        match *b {
            Binding::Standard(k) => match k {
                0 => d.time,
                1 => d.kinetic_energy,
                2 => d.bond_energy,
                3 => d.contact_energy,
                4 => d.dissipated_energy,
                5 => d.broken_total() as f64,
                6 => d.contacts as f64,
                7 => d.geometry_contacts as f64,
                8 => self.tool.map_or(0.0, |(b, axis, x0)| (w.geometry_bodies()[b as usize].position - x0).dot(&axis)),
                9 => self.tool.map_or(0.0, |(b, axis, _)| -w.geometry_bodies()[b as usize].force.dot(&axis)),
                10 => self.tool.map_or(0.0, |(b, _, _)| w.geometry_bodies()[b as usize].work),
                _ => f64::NAN,
            },
            Binding::BrokenClass(k) => d.broken_per_class.get(k).copied().unwrap_or(0) as f64,
            Binding::Particle { index, q, c, x0, q0 } => {
                let p = &w.particles()[index as usize];
                body_value(&BodyState { position: p.position, velocity: p.velocity, angular_velocity: p.angular_velocity, orientation: p.orientation, force: p.force, torque: p.torque, angular_momentum: None, work: None }, q, c, &x0, &q0)
            }
            Binding::Geometry { index, q, c, x0, q0 } => {
                let g = &w.geometry_bodies()[index as usize];
                body_value(&BodyState { position: g.position, velocity: g.velocity, angular_velocity: g.angular_velocity, orientation: g.orientation, force: g.force, torque: g.torque, angular_momentum: None, work: Some(g.work) }, q, c, &x0, &q0)
            }
            Binding::Clump { index, q, c, x0, q0 } => {
                let cl = &w.clumps()[index as usize];
                body_value(&BodyState { position: cl.position, velocity: cl.velocity, angular_velocity: cl.angular_velocity, orientation: cl.orientation, force: cl.force, torque: cl.torque, angular_momentum: Some(cl.angular_momentum), work: None }, q, c, &x0, &q0)
            }
            Binding::Bond { index, q } => bond_value(&w.bonds()[index], q),
            Binding::AllBonds { q } => w.bonds().iter().filter(|b| b.is_intact()).map(|b| bond_value(b, q)).fold(0.0, f64::max),
            Binding::RunningMax { slot, .. } | Binding::TimePositive { slot, .. } | Binding::Sample { slot, .. } => self.derived[slot],
            Binding::BlockMean { slot, .. } => self.derived[slot + 2],
            Binding::Change { slot, of, .. } => self.evaluate(w, &self.bindings[of]) - self.derived[slot],
            Binding::Ratio { num, den } => {
                let d = self.evaluate(w, &self.bindings[den]);
                if d == 0.0 {
                    0.0
                } else {
                    self.evaluate(w, &self.bindings[num]) / d
                }
            }
        }
    }


    /// Update derived outputs after a sub-step of length `h`.
    pub(super) fn update_derived(&mut self, w: &World<Owned>, h: f64) {
        let t = w.time();
        for k in 0..self.bindings.len() {
            match self.bindings[k] {
                Binding::RunningMax { slot, of } => {
                    let v = self.evaluate(w, &self.bindings[of]);
                    self.derived[slot] = self.derived[slot].max(v);
                }
                Binding::TimePositive { slot, of } if self.evaluate(w, &self.bindings[of]) > 0.0 => {
                    self.derived[slot] += h;
                }
                Binding::Sample { slot, of, at } | Binding::Change { slot, of, at } if t <= at + 0.5 * h => {
                    self.derived[slot] = self.evaluate(w, &self.bindings[of]);
                }
                Binding::BlockMean { slot, of, window } => {
                    // The value after the sub-step stands for the whole sub-step.
                    self.derived[slot] += h * self.evaluate(w, &self.bindings[of]);
                    self.derived[slot + 1] += h;
                    if self.derived[slot + 1] >= window * (1.0 - 1e-9) {
                        self.derived[slot + 2] = self.derived[slot] / self.derived[slot + 1];
                        self.derived[slot] = 0.0;
                        self.derived[slot + 1] = 0.0;
                    }
                }
                _ => {}
            }
        }
    }
}

/// What a particle, geometry body or clump offers to a probe.
struct BodyState {
    position: Vec3,
    velocity: Vec3,
    angular_velocity: Vec3,
    orientation: Quat,
    force: Vec3,
    torque: Vec3,
    angular_momentum: Option<Vec3>,
    work: Option<f64>,
}

/// Value of body quantity `q`, component `c`, relative to the start pose (x0, q0); a
/// quantity the body does not have reads 0.
fn body_value(b: &BodyState, q: BodyQuantity, c: Component, x0: &Vec3, q0: &Quat) -> f64 {
    let v = match q {
        BodyQuantity::Position => b.position,
        BodyQuantity::Displacement => b.position - x0,
        BodyQuantity::Velocity => b.velocity,
        BodyQuantity::AngularVelocity => b.angular_velocity,
        BodyQuantity::Rotation => rotation_vector(&(b.orientation * q0.inverse())),
        BodyQuantity::Force => b.force,
        BodyQuantity::Torque => b.torque,
        BodyQuantity::AngularMomentum => b.angular_momentum.unwrap_or_else(Vec3::zeros),
        BodyQuantity::Work => return b.work.unwrap_or(0.0),
    };
    c.of(&v)
}

fn bond_value(b: &maizedem_core::Bond, q: BondQuantity) -> f64 {
    if !b.is_intact() {
        return 0.0;
    }
    match q {
        BondQuantity::Axial => b.load.axial(),
        BondQuantity::Shear => b.load.shear(),
        BondQuantity::Moment => b.load.moment_a.norm().max(b.load.moment_b.norm()),
        BondQuantity::Tensile => b.stresses().tensile,
        BondQuantity::Intact => 1.0,
    }
}

