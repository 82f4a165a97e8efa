//! Analytic and mesh geometry with prescribed rigid motion.
//!
//! A [`GeometryBody`] has a pose (origin position + orientation), a velocity and an angular
//! velocity about its origin, which the caller sets (any time between steps); the world
//! advances the pose with them every step. Its [`Shape`]s are given in the body frame.
//! Reaction force and torque (about the body origin) are summed every step.

pub mod closest;

use crate::math::{Quat, Vec3};

/// A shape in its body's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// Infinite plane through `point` with unit `normal`; particles are kept on the
    /// normal's side (a half-space wall).
    Plane {
        /// A point of the plane (m).
        point: Vec3,
        /// Unit normal towards the free side.
        normal: Vec3,
    },
    /// Solid finite cylinder (lateral surface and flat caps), touched from outside.
    Cylinder {
        /// Centre of the axis segment (m).
        center: Vec3,
        /// Unit axis.
        axis: Vec3,
        /// Radius (m).
        radius: f64,
        /// Half of the length (m).
        half_length: f64,
    },
    /// One triangle of a mesh (two-sided).
    Triangle {
        /// Vertices (m).
        vertices: [Vec3; 3],
    },
}

impl Shape {
    /// A sphere (centre in the body frame, radius) holding the whole shape; none for a plane.
    pub fn bounding_sphere(&self) -> Option<(Vec3, f64)> {
        match self {
            Shape::Plane { .. } => None,
            Shape::Cylinder { center, radius, half_length, .. } => Some((*center, libm::sqrt(radius * radius + half_length * half_length))),
            Shape::Triangle { vertices } => {
                let c = (vertices[0] + vertices[1] + vertices[2]) / 3.0;
                let r = vertices.iter().fold(0.0f64, |m, v| m.max((v - c).norm()));
                Some((c, r))
            }
        }
    }
}

/// A shape and the body it belongs to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeEntry {
    /// Owning geometry body.
    pub body: u32,
    /// The shape, body frame.
    pub shape: Shape,
}

impl ShapeEntry {
    /// An unused slot.
    pub const EMPTY: ShapeEntry = ShapeEntry {
        body: 0,
        shape: Shape::Plane { point: Vec3::new(0.0, 0.0, 0.0), normal: Vec3::new(0.0, 0.0, 1.0) },
    };
}

/// A rigid geometry body moved by the caller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeometryBody {
    /// Origin position (m).
    pub position: Vec3,
    /// Orientation (body → world).
    pub orientation: Quat,
    /// Velocity of the origin (m/s).
    pub velocity: Vec3,
    /// Angular velocity about the origin (rad/s), world frame.
    pub angular_velocity: Vec3,
    /// Material index.
    pub material: u16,
    /// Reaction force of the last evaluation: sum of contact forces the particles exert on it (N).
    pub force: Vec3,
    /// Reaction torque about the origin of the last evaluation (N·m).
    pub torque: Vec3,
    /// Work done by the body on the particles since creation (J).
    pub work: f64,
    /// Pose at the last geometry-list build, and the reach (m) then: the farthest a body
    /// point that can touch a particle lies from the origin (its shapes' extent, or the
    /// particles' distance if nearer). Together they bound how far any touched body point
    /// has moved since.
    pub(crate) built_position: Vec3,
    pub(crate) built_orientation: Quat,
    pub(crate) reach: f64,
}

impl GeometryBody {
    /// An unused slot.
    pub const EMPTY: GeometryBody = GeometryBody {
        position: Vec3::new(0.0, 0.0, 0.0),
        orientation: Quat::new_unchecked(nalgebra::Quaternion::new(1.0, 0.0, 0.0, 0.0)),
        velocity: Vec3::new(0.0, 0.0, 0.0),
        angular_velocity: Vec3::new(0.0, 0.0, 0.0),
        material: 0,
        force: Vec3::new(0.0, 0.0, 0.0),
        torque: Vec3::new(0.0, 0.0, 0.0),
        work: 0.0,
        built_position: Vec3::new(0.0, 0.0, 0.0),
        built_orientation: Quat::new_unchecked(nalgebra::Quaternion::new(1.0, 0.0, 0.0, 0.0)),
        reach: 0.0,
    };

    /// A body at rest at `position` with identity orientation.
    pub fn at(position: Vec3, material: u16) -> Self {
        GeometryBody { position, material, ..Self::EMPTY }
    }

    /// Velocity of the body point at world position `x` (m/s).
    #[inline]
    pub fn point_velocity(&self, x: &Vec3) -> Vec3 {
        self.velocity + self.angular_velocity.cross(&(x - self.position))
    }
}

/// Result of a sphere–shape proximity query (world frame).
#[derive(Clone, Copy, Debug)]
pub struct Proximity {
    /// Unit normal from the shape towards the sphere centre.
    pub normal: Vec3,
    /// Distance from the sphere centre to the shape surface (m), negative inside a solid.
    pub distance: f64,
    /// Closest point on the shape surface (m).
    pub point: Vec3,
}

/// Proximity of the point `x` (world) to `shape` of `body`.
#[inline]
pub fn proximity(shape: &Shape, body: &GeometryBody, x: &Vec3) -> Proximity {
    let local = body.orientation.inverse_transform_vector(&(x - body.position));
    let p = closest::query(shape, &local);
    Proximity {
        normal: body.orientation.transform_vector(&p.normal),
        distance: p.distance,
        point: body.position + body.orientation.transform_vector(&p.point),
    }
}
