//! Stepping a run: sub-steps of the world with the rigid drives posed before each and the
//! derived outputs updated after each.

use maizedem_core::math::quat_from_rotation_vector;
use maizedem_core::{timestep, Error as CoreError, Owned, Quat, Vec3, World};

use super::bindings::Outputs;
use crate::error::{LabError, Result};

/// Particles moved as one rigid body on a prescribed rotation (kinematic driving).
#[derive(Clone, Debug)]
pub(super) struct RigidDrive {
    pub(super) particles: Vec<(u32, Vec3, Quat)>,
    pub(super) center: Vec3,
    pub(super) omega: Vec3,
}


/// Put rigidly driven particles on their pose at time `t`.
pub(super) fn apply_drives(world: &mut World<Owned>, drives: &[RigidDrive], t: f64) -> Result<()> {
    for d in drives {
        let rot = quat_from_rotation_vector(&(d.omega * t));
        for &(i, x0, q0) in &d.particles {
            let x = d.center + rot * (x0 - d.center);
            world.set_particle_kinematics(i, x, rot * q0, d.omega.cross(&(x - d.center)), d.omega)?;
        }
    }
    Ok(())
}

/// The sub-steps of a communication step of length `h` (s) for a nominal step `dt`: the
/// engine's one rule ([`timestep::substeps`]), n = ceil(h/dt − 1e-9) equal sub-steps of h/n.
pub(super) fn plan(h: f64, dt: f64) -> Result<(u64, f64)> {
    match timestep::substeps(h, dt) {
        Ok(s) => Ok((s.count, s.dt)),
        Err(CoreError::InvalidParameter { name: "communication_step", .. }) => {
            Err(LabError::invalid(format!("communication step {h} s: must be > 0 and finite")))
        }
        Err(CoreError::InvalidParameter { name: "substeps", value }) => {
            Err(LabError::invalid(format!("communication step {h} s would take {value:e} sub-steps of {dt:e} s")))
        }
        Err(e) => Err(e.into()),
    }
}

/// Take `n` sub-steps of `dt` (never allocates); on a core error the world stays after the
/// last good sub-step.
pub(super) fn substeps(world: &mut World<Owned>, drives: &[RigidDrive], outputs: &mut Outputs, n: u64, dt: f64) -> Result<()> {
    for _ in 0..n {
        if !drives.is_empty() {
            let t = world.time();
            apply_drives(world, drives, t)?;
        }
        world.step(dt)?;
        outputs.update_derived(world, dt);
    }
    Ok(())
}
