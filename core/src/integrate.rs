//! Time integration of particles, clumps and geometry.
//!
//! Forces are always evaluated at the start-of-step state (x_n), so detection, bond and
//! contact stages are the same for every integrator:
//! - [`Integrator::ExplicitEuler`], the thesis's Eq. 2.1–2.2: x += v_n dt, v += a_n dt.
//!   It is not stable for an undamped oscillator at any dt; use it with bond damping ι > 0,
//!   as the thesis does.
//! - [`Integrator::SymplecticEuler`] (default): v += a_n dt, x += v dt — the leapfrog /
//!   Störmer–Verlet scheme with velocities at half steps; symplectic, second order in x.
//!   Energies are reported at t_n with v_n = (v_{n−½} + v_{n+½}) / 2, which is the
//!   velocity-Verlet velocity, so the reported total energy is conserved without damping.
//!
//! Rotations: spheres are isotropic (ω += τ/I dt); clumps integrate the angular momentum
//! (L += τ dt) and the orientation by the implicit midpoint rule with ω = R I⁻¹ Rᵀ L, so a
//! free clump keeps L exactly and its rotational energy to O(dt²).

use crate::body::{Clump, Motion, Particle};
use crate::geometry::GeometryBody;
use crate::math::{normalized, quat_from_rotation_vector, Quat, Vec3};

/// Time integration scheme.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Integrator {
    /// Forward Euler (thesis Eq. 2.1–2.2).
    ExplicitEuler,
    /// Symplectic Euler / leapfrog.
    #[default]
    SymplecticEuler,
}

/// Rotate `q` by the world-frame rotation vector `w·dt`.
#[inline]
pub fn rotate(q: &Quat, w: &Vec3, dt: f64) -> Quat {
    let r = quat_from_rotation_vector(&(w * dt));
    let out = *(r * q).quaternion();
    // Renormalise: keeps |q| = 1 to round-off over millions of steps. The product of two
    // unit quaternions is unit to round-off, where one Newton step for 1/|q| is exact and
    // saves a square root and a division per particle and step.
    let n2 = out.norm_squared();
    if libm::fabs(n2 - 1.0) < 1e-8 {
        Quat::new_unchecked(out * (0.5 * (3.0 - n2)))
    } else {
        normalized(out)
    }
}

/// Kinetic energy contributions of one step.
#[derive(Clone, Copy, Debug, Default)]
pub struct StepEnergy {
    /// Translational + rotational kinetic energy at t_n (J), with the (scaled) masses.
    pub kinetic: f64,
}

/// Advance free particles (not clump members) by one step. `s` is the density (mass)
/// scaling factor applied to inertia (not to weight).
pub fn particles(ps: &mut [Particle], dt: f64, s: f64, scheme: Integrator) -> StepEnergy {
    let mut ke = 0.0;
    for p in ps.iter_mut() {
        if let Some(e) = particle(p, dt, s, scheme) {
            ke += e;
        }
    }
    StepEnergy { kinetic: ke }
}

/// Advance one particle (see [`particles`]); a free particle's kinetic energy at t_n.
#[inline]
pub fn particle(p: &mut Particle, dt: f64, s: f64, scheme: Integrator) -> Option<f64> {
    match p.motion {
        Motion::Free => {
            let m = s * p.mass;
            let i = s * p.inertia;
            let a = p.force / m;
            let alpha = p.torque / i;
            match scheme {
                Integrator::ExplicitEuler => {
                    let ke = 0.5 * (m * p.velocity.norm_squared() + i * p.angular_velocity.norm_squared());
                    p.position += p.velocity * dt;
                    p.orientation = rotate(&p.orientation, &p.angular_velocity, dt);
                    p.velocity += a * dt;
                    p.angular_velocity += alpha * dt;
                    Some(ke)
                }
                Integrator::SymplecticEuler => {
                    let v_old = p.velocity;
                    let w_old = p.angular_velocity;
                    p.velocity += a * dt;
                    p.angular_velocity += alpha * dt;
                    let vm = 0.5 * (v_old + p.velocity);
                    let wm = 0.5 * (w_old + p.angular_velocity);
                    let ke = 0.5 * (m * vm.norm_squared() + i * wm.norm_squared());
                    p.position += p.velocity * dt;
                    p.orientation = rotate(&p.orientation, &p.angular_velocity, dt);
                    Some(ke)
                }
            }
        }
        Motion::Prescribed => {
            p.position += p.velocity * dt;
            p.orientation = rotate(&p.orientation, &p.angular_velocity, dt);
            None
        }
        Motion::Fixed => {
            p.velocity = Vec3::zeros();
            p.angular_velocity = Vec3::zeros();
            None
        }
        Motion::ClumpMember => None,
    }
}

/// Midpoint orientation update of a rigid body with angular momentum `l`.
#[inline]
fn clump_orientation(c: &Clump, l: &Vec3, dt: f64, s: f64) -> (Quat, Vec3) {
    // Implicit midpoint: ω evaluated at the mid orientation; 3 fixed-point sweeps.
    let mut w = c.omega_from_momentum(&c.orientation, l, s);
    let mut q_new = rotate(&c.orientation, &w, dt);
    for _ in 0..3 {
        let q_mid = rotate(&c.orientation, &w, 0.5 * dt);
        w = c.omega_from_momentum(&q_mid, l, s);
        q_new = rotate(&c.orientation, &w, dt);
    }
    (q_new, w)
}

/// Advance clumps by one step; returns their kinetic energy at t_n.
pub fn clumps(cs: &mut [Clump], dt: f64, s: f64, scheme: Integrator) -> StepEnergy {
    let mut ke = 0.0;
    for c in cs.iter_mut() {
        match c.motion {
            Motion::Free => {
                let m = s * c.mass;
                let a = c.force / m;
                let w_old = c.omega_from_momentum(&c.orientation, &c.angular_momentum, s);
                match scheme {
                    Integrator::ExplicitEuler => {
                        ke += 0.5 * (m * c.velocity.norm_squared() + c.angular_momentum.dot(&w_old));
                        c.position += c.velocity * dt;
                        c.orientation = rotate(&c.orientation, &w_old, dt);
                        c.velocity += a * dt;
                        c.angular_momentum += c.torque * dt;
                        c.angular_velocity = c.omega_from_momentum(&c.orientation, &c.angular_momentum, s);
                    }
                    Integrator::SymplecticEuler => {
                        let v_old = c.velocity;
                        let l_old = c.angular_momentum;
                        c.velocity += a * dt;
                        c.angular_momentum += c.torque * dt;
                        let vm = 0.5 * (v_old + c.velocity);
                        let lm = 0.5 * (l_old + c.angular_momentum);
                        let wm = c.omega_from_momentum(&c.orientation, &lm, s);
                        ke += 0.5 * (m * vm.norm_squared() + lm.dot(&wm));
                        c.position += c.velocity * dt;
                        let l = c.angular_momentum;
                        let (q, _) = clump_orientation(c, &l, dt, s);
                        c.orientation = q;
                        c.angular_velocity = c.omega_from_momentum(&c.orientation, &c.angular_momentum, s);
                    }
                }
            }
            Motion::Prescribed => {
                c.position += c.velocity * dt;
                c.orientation = rotate(&c.orientation, &c.angular_velocity, dt);
            }
            Motion::Fixed | Motion::ClumpMember => {
                c.velocity = Vec3::zeros();
                c.angular_velocity = Vec3::zeros();
                c.angular_momentum = Vec3::zeros();
            }
        }
    }
    StepEnergy { kinetic: ke }
}

/// Place clump members on their clump's pose and velocity.
pub fn place_members(cs: &[Clump], ps: &mut [Particle]) {
    for c in cs {
        let first = c.first_member as usize;
        for p in &mut ps[first..first + c.member_count as usize] {
            let r = c.orientation.transform_vector(&p.clump_offset);
            p.position = c.position + r;
            p.velocity = c.velocity + c.angular_velocity.cross(&r);
            p.angular_velocity = c.angular_velocity;
            p.orientation = c.orientation;
        }
    }
}

/// Advance geometry poses with their prescribed velocities.
pub fn geometry(bodies: &mut [GeometryBody], dt: f64) {
    for b in bodies {
        b.position += b.velocity * dt;
        b.orientation = rotate(&b.orientation, &b.angular_velocity, dt);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A million turns keep |q| = 1 to a few ulp (the Newton renormalisation), the turns add
    /// up to the rotation about a fixed axis, and a quaternion off unit length (the fallback
    /// branch) comes back unit.
    #[test]
    fn rotate_keeps_unit_length_and_composes() {
        let axis = Vec3::new(0.2, -0.7, 0.4).normalize();
        let (w, dt, n) = (axis * 3.0, 1e-6, 1_000_000);
        let mut q = Quat::identity();
        let mut worst = 0.0f64;
        for _ in 0..n {
            q = rotate(&q, &w, dt);
            worst = worst.max(libm::fabs(q.quaternion().norm() - 1.0));
        }
        assert!(worst <= 4.0 * f64::EPSILON, "|q| drifted by {worst:e}");
        let want = quat_from_rotation_vector(&(w * (dt * n as f64)));
        assert!(q.angle_to(&want) < 1e-9, "{q:?} vs {want:?}");
        let off = Quat::new_unchecked(nalgebra::Quaternion::new(1.1, 0.2, 0.0, 0.0));
        let back = rotate(&off, &w, dt);
        assert!(libm::fabs(back.quaternion().norm() - 1.0) <= 2.0 * f64::EPSILON);
    }
}
