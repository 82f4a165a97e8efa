//! Co-rotational bond kinematics.
//!
//! Each bond end carries a frame fixed to its particle (the bond frame at formation,
//! expressed in the particle's body frame). The current local frame is the mean of the two
//! end frames, turned by the shortest arc so its x-axis lies on the current chord A→B. The
//! local deformation is then the change of length and the rotation of each end frame
//! relative to that local frame. A rigid motion of the pair leaves all of it exactly zero,
//! so the bond is objective by construction and cannot drift (SPEC §9); for small strains
//! it is the deformation the incremental update of E.31–E.35 accumulates.

use super::Bond;
use crate::math::{quat_half, rotation_vector, shortest_arc, Quat, Vec3};

/// Deformation of a bond in its co-rotated local frame.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LocalDeformation {
    /// Current length minus rest length (m), stretch positive.
    pub elongation: f64,
    /// Rotation of end A relative to the local frame (rad, rotation vector).
    pub rotation_a: Vec3,
    /// Rotation of end B relative to the local frame (rad).
    pub rotation_b: Vec3,
}

/// Local deformation of `bond` and its current local frame (local → world).
///
/// Worked in end A's frame: with rel = A⁻¹B and h = √rel (the mean frame seen from A),
/// the local frame seen from A is L = arc(h·x̂ → A⁻¹·chord)·h, so θ_A = log(L⁻¹) and
/// θ_B = log(L⁻¹·rel) — one quaternion product fewer than working in world axes.
#[inline]
pub fn deformation(bond: &Bond, pa: &Vec3, qa: &Quat, pb: &Vec3, qb: &Quat) -> (LocalDeformation, Quat) {
    let frame_a = qa * bond.frame_in_a;
    let frame_b = qb * bond.frame_in_b;
    let rel = frame_a.inverse() * frame_b;
    let h = quat_half(&rel);
    let d = pb - pa;
    let length = d.norm();
    let chord_in_a = frame_a.inverse_transform_vector(&(d * (1.0 / length)));
    // h·x̂ is the first column of h's rotation matrix.
    let q = h.quaternion();
    let hx = Vec3::new(
        1.0 - 2.0 * (q.j * q.j + q.k * q.k),
        2.0 * (q.i * q.j + q.w * q.k),
        2.0 * (q.i * q.k - q.w * q.j),
    );
    let local = shortest_arc(&hx, &chord_in_a) * h;
    let inv = local.inverse();
    let def = LocalDeformation {
        elongation: length - bond.stiffness.length,
        rotation_a: rotation_vector(&inv),
        rotation_b: rotation_vector(&(inv * rel)),
    };
    (def, frame_a * local)
}

/// Bond frame at formation (x along A→B), and its expression in each particle's body frame.
pub fn initial_frames(pa: &Vec3, qa: &Quat, pb: &Vec3, qb: &Quat) -> (Quat, Quat) {
    let chord = (pb - pa).normalize();
    let frame = shortest_arc(&Vec3::x(), &chord);
    (qa.inverse() * frame, qb.inverse() * frame)
}
