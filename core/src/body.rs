//! Bodies: spheres (particles) and rigid multi-sphere clumps.

use crate::math::{zero, Mat3, Quat, Vec3};

/// Index meaning "none" in u32 index fields.
pub const NONE: u32 = u32::MAX;

/// How a particle or clump moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    /// Integrated from forces.
    Free,
    /// Held in place (position and orientation); velocity zero. Clamped ends.
    Fixed,
    /// Moves with the velocity / angular velocity the caller sets (or the pose the caller
    /// sets between steps); forces on it are still computed and reported.
    Prescribed,
    /// Member of a rigid clump: its pose follows the clump.
    ClumpMember,
}

/// One sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Particle {
    /// Centre position (m).
    pub position: Vec3,
    /// Velocity (m/s). With the symplectic integrator this is the half-step velocity.
    pub velocity: Vec3,
    /// Angular velocity (rad/s), world frame.
    pub angular_velocity: Vec3,
    /// Orientation (body → world).
    pub orientation: Quat,
    /// Total force of the last force evaluation (N), external and gravity included.
    pub force: Vec3,
    /// Total torque of the last force evaluation (N·m).
    pub torque: Vec3,
    /// Persistent external force set by the caller (N).
    pub external_force: Vec3,
    /// Persistent external torque set by the caller (N·m).
    pub external_torque: Vec3,
    /// Non-viscous damping coefficient ι acting on this particle in the last step: the
    /// largest of its intact bonds' classes (0 without bonds).
    pub damping: f64,
    /// Physical radius (m).
    pub radius: f64,
    /// Mass (kg), unscaled (density scaling is applied by the integrator).
    pub mass: f64,
    /// Moment of inertia about the centre (kg·m²), 2/5 m r² for a solid sphere.
    pub inertia: f64,
    /// Material index.
    pub material: u16,
    /// Particle type id (user tag; bond classes are chosen from type pairs).
    pub type_id: u16,
    /// How it moves.
    pub motion: Motion,
    /// Clump index for members, else [`NONE`].
    pub clump: u32,
    /// Centre offset in the clump's body frame (members only) (m).
    pub clump_offset: Vec3,
}

impl Particle {
    /// An unused slot (for initialising caller-provided buffers).
    pub const EMPTY: Particle = Particle {
        position: Vec3::new(0.0, 0.0, 0.0),
        velocity: Vec3::new(0.0, 0.0, 0.0),
        angular_velocity: Vec3::new(0.0, 0.0, 0.0),
        orientation: Quat::new_unchecked(nalgebra::Quaternion::new(1.0, 0.0, 0.0, 0.0)),
        force: Vec3::new(0.0, 0.0, 0.0),
        torque: Vec3::new(0.0, 0.0, 0.0),
        external_force: Vec3::new(0.0, 0.0, 0.0),
        external_torque: Vec3::new(0.0, 0.0, 0.0),
        damping: 0.0,
        radius: 0.0,
        mass: 0.0,
        inertia: 0.0,
        material: 0,
        type_id: 0,
        motion: Motion::Free,
        clump: NONE,
        clump_offset: Vec3::new(0.0, 0.0, 0.0),
    };
}

/// Description of a new sphere.
#[derive(Clone, Copy, Debug)]
pub struct SphereDesc {
    /// Centre (m).
    pub position: Vec3,
    /// Radius (m).
    pub radius: f64,
    /// Material index (its density gives the mass).
    pub material: u16,
    /// Type id.
    pub type_id: u16,
    /// Motion mode (Free, Fixed or Prescribed).
    pub motion: Motion,
    /// Initial velocity (m/s).
    pub velocity: Vec3,
    /// Initial angular velocity (rad/s).
    pub angular_velocity: Vec3,
}

impl SphereDesc {
    /// A free sphere at rest.
    pub fn new(position: Vec3, radius: f64, material: u16) -> Self {
        SphereDesc {
            position,
            radius,
            material,
            type_id: 0,
            motion: Motion::Free,
            velocity: zero(),
            angular_velocity: zero(),
        }
    }
    /// Set the type id.
    pub fn type_id(mut self, t: u16) -> Self {
        self.type_id = t;
        self
    }
    /// Set the motion mode.
    pub fn motion(mut self, m: Motion) -> Self {
        self.motion = m;
        self
    }
    /// Set the initial velocity.
    pub fn velocity(mut self, v: Vec3) -> Self {
        self.velocity = v;
        self
    }
    /// Set the initial angular velocity.
    pub fn angular_velocity(mut self, w: Vec3) -> Self {
        self.angular_velocity = w;
        self
    }
}

/// A rigid clump of overlapping spheres. Its members are the particles
/// `first_member .. first_member + member_count`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clump {
    /// Centre of mass (m).
    pub position: Vec3,
    /// Velocity of the centre of mass (m/s).
    pub velocity: Vec3,
    /// Orientation of the principal frame (body → world).
    pub orientation: Quat,
    /// Angular momentum about the centre of mass, world frame (kg·m²/s).
    pub angular_momentum: Vec3,
    /// Angular velocity, world frame (rad/s) (derived from the angular momentum).
    pub angular_velocity: Vec3,
    /// Total force of the last evaluation (N).
    pub force: Vec3,
    /// Total torque about the centre of mass of the last evaluation (N·m).
    pub torque: Vec3,
    /// Mass (kg), unscaled.
    pub mass: f64,
    /// Principal moments of inertia (kg·m²), unscaled.
    pub principal_inertia: Vec3,
    /// First member particle.
    pub first_member: u32,
    /// Number of members.
    pub member_count: u32,
    /// Motion mode (Free, Fixed or Prescribed).
    pub motion: Motion,
    /// Σ normal stiffness (N/m) of its members' contacts in this step: each contact's
    /// dashpot gets the share S_n,i / ΣS_n of the clump's mass (see `world::inertial`).
    /// Scratch: recomputed before the contact forces of every step, so not in a snapshot.
    pub contact_stiffness: f64,
    /// Σ normal spring force (N) of its members' contacts in this step (scratch, as above).
    pub contact_spring_force: f64,
    /// Deepest overlap (m) among its members' contacts in this step (scratch, as above).
    pub contact_depth: f64,
}

impl Clump {
    /// An unused slot.
    pub const EMPTY: Clump = Clump {
        position: Vec3::new(0.0, 0.0, 0.0),
        velocity: Vec3::new(0.0, 0.0, 0.0),
        orientation: Quat::new_unchecked(nalgebra::Quaternion::new(1.0, 0.0, 0.0, 0.0)),
        angular_momentum: Vec3::new(0.0, 0.0, 0.0),
        angular_velocity: Vec3::new(0.0, 0.0, 0.0),
        force: Vec3::new(0.0, 0.0, 0.0),
        torque: Vec3::new(0.0, 0.0, 0.0),
        mass: 0.0,
        principal_inertia: Vec3::new(0.0, 0.0, 0.0),
        first_member: 0,
        member_count: 0,
        motion: Motion::Free,
        contact_stiffness: 0.0,
        contact_spring_force: 0.0,
        contact_depth: 0.0,
    };

    /// Local exponent q = d ln F / d ln δ of its contacts this step: the summed normal spring
    /// force F against the deepest overlap δ, whose derivative is the summed stiffness. One
    /// Hertz contact, or several equally deep, give 1.5; members engaging one after another
    /// (a convex body of spheres lying on a sheet) give more. None without contact.
    pub fn contact_exponent(&self) -> Option<f64> {
        if self.contact_spring_force > 0.0 {
            Some(self.contact_depth * self.contact_stiffness / self.contact_spring_force)
        } else {
            None
        }
    }

    /// World-frame inertia tensor (kg·m²), unscaled.
    pub fn inertia_world(&self) -> Mat3 {
        let r = self.orientation.to_rotation_matrix();
        r.matrix() * Mat3::from_diagonal(&self.principal_inertia) * r.matrix().transpose()
    }

    /// Angular velocity for angular momentum `l` at orientation `q` (inertia scaled by `s`).
    #[inline]
    pub fn omega_from_momentum(&self, q: &Quat, l: &Vec3, s: f64) -> Vec3 {
        let lb = q.inverse_transform_vector(l);
        let wb = Vec3::new(
            lb.x / (s * self.principal_inertia.x),
            lb.y / (s * self.principal_inertia.y),
            lb.z / (s * self.principal_inertia.z),
        );
        q.transform_vector(&wb)
    }
}

/// How the mass of a new clump is given.
#[derive(Clone, Copy, Debug)]
pub enum ClumpMass {
    /// From a density (kg/m³) and the volume of the union of the member spheres.
    Density(f64),
    /// A given total mass (kg), distributed as the union volume is (uniform density).
    Total(f64),
}

/// Mass properties of a union of spheres of uniform density 1: volume, centroid and
/// inertia tensor about the centroid (per unit density).
///
/// Exact when no two spheres overlap; otherwise integrated on a regular grid of
/// `grid`³ cell centres over the bounding box (relative error ~1/grid²).
pub fn union_mass_properties(centres: &[Vec3], radii: &[f64], grid: usize) -> (f64, Vec3, Mat3) {
    let n = centres.len();
    let mut overlap = false;
    for i in 0..n {
        for j in i + 1..n {
            if (centres[i] - centres[j]).norm() < radii[i] + radii[j] {
                overlap = true;
            }
        }
    }
    let pi = core::f64::consts::PI;
    if !overlap {
        let mut vol = 0.0;
        let mut first = zero();
        for i in 0..n {
            let v = 4.0 / 3.0 * pi * radii[i] * radii[i] * radii[i];
            vol += v;
            first += centres[i] * v;
        }
        let c = first / vol;
        let mut inertia = Mat3::zeros();
        for i in 0..n {
            let v = 4.0 / 3.0 * pi * radii[i] * radii[i] * radii[i];
            let d = centres[i] - c;
            let own = 0.4 * v * radii[i] * radii[i];
            inertia += Mat3::identity() * (own + v * d.norm_squared()) - d * d.transpose() * v;
        }
        return (vol, c, inertia);
    }
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for i in 0..n {
        lo = lo.inf(&(centres[i] - Vec3::repeat(radii[i])));
        hi = hi.sup(&(centres[i] + Vec3::repeat(radii[i])));
    }
    let h = (hi - lo) / grid as f64;
    let cell = h.x * h.y * h.z;
    let mut vol = 0.0;
    let mut first = zero();
    let mut second = Mat3::zeros(); // ∫ x xᵀ
    for ix in 0..grid {
        for iy in 0..grid {
            for iz in 0..grid {
                let p = lo + Vec3::new((ix as f64 + 0.5) * h.x, (iy as f64 + 0.5) * h.y, (iz as f64 + 0.5) * h.z);
                let inside = (0..n).any(|i| (p - centres[i]).norm_squared() <= radii[i] * radii[i]);
                if inside {
                    vol += cell;
                    first += p * cell;
                    second += p * p.transpose() * cell;
                }
            }
        }
    }
    let c = first / vol;
    // Inertia about c: ∫ (|r|² I − r rᵀ), r = x − c.
    let cov = second - c * c.transpose() * vol;
    let inertia = Mat3::identity() * cov.trace() - cov;
    (vol, c, inertia)
}
