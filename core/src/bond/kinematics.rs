//! Co-rotational bond kinematics.
//!
//! Each bond end carries a frame fixed to its particle (the bond frame at formation,
//! expressed in the particle's body frame). The current local frame is the mean of the two
//! end frames, turned by the shortest arc so its x-axis lies on the current chord A→B. The
//! local deformation is then the change of length and the rotation of each end frame
//! relative to that local frame. A rigid motion of the pair leaves all of it exactly zero,
//! so the bond is objective by construction and cannot drift (SPEC §9); for small strains
//! it is the deformation the incremental update of E.31–E.35 accumulates.
//!
//! This is the hottest loop of a bonded run. Rotation vectors and the shortest arc do not
//! depend on a quaternion's length, so the half rotation, the arc and the local frame are
//! kept unnormalised: no square root or division is spent on them, only one division when
//! the local frame becomes the rotation matrix that turns the loads into world axes.
//! [`super::lanes`] repeats these operations on several bonds at once, in the same order.

use super::Bond;
use crate::math::{rotation_vector_of, shortest_arc, Mat3, Quat, Quaternion, Vec3};

/// Deformation of a bond in its co-rotated local frame.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct LocalDeformation {
    /// Current length minus rest length (m), stretch positive.
    pub elongation: f64,
    /// Rotation of end A relative to the local frame (rad, rotation vector).
    pub rotation_a: Vec3,
    /// Rotation of end B relative to the local frame (rad).
    pub rotation_b: Vec3,
    /// Rate of the elongation (m/s), stretching positive. Filled only for a law that reads
    /// rates ([`super::LawKind::reads_rates`]: the viscous law); zero otherwise.
    pub elongation_rate: f64,
    /// Angular velocity of end B relative to end A in the local frame (rad/s); as
    /// `elongation_rate`, zero unless the law reads rates.
    pub rotation_rate: Vec3,
}

/// Local deformation of `bond` and the rotation matrix of its current local frame
/// (local → world).
///
/// Worked in end A's frame: with rel = A⁻¹B and h = √rel (the mean frame seen from A),
/// the local frame seen from A is L = arc(h·x̂ → A⁻¹·chord)·h, so θ_A = log(L⁻¹) and
/// θ_B = log(L⁻¹·rel) — one quaternion product fewer than working in world axes.
#[inline]
pub fn deformation(bond: &Bond, pa: &Vec3, qa: &Quat, pb: &Vec3, qb: &Quat) -> (LocalDeformation, Mat3) {
    let frame_a = qa * bond.frame_in_a;
    let frame_b = qb * bond.frame_in_b;
    let rel = *(frame_a.inverse() * frame_b).quaternion();
    // h = 1 + rel (rel taken with w ≥ 0) is √rel times |1 + rel|.
    let rel_short = if rel.w < 0.0 { -rel } else { rel };
    let h = Quaternion::new(rel_short.w + 1.0, rel_short.i, rel_short.j, rel_short.k);
    let d = pb - pa;
    let length = d.norm();
    let chord_in_a = frame_a.inverse_transform_vector(&d);
    // |h|²·(h·x̂): the first column of h's rotation matrix times |h|², so |hx| = |h|².
    let h_norm2 = h.norm_squared();
    let hx = Vec3::new(
        h.w * h.w + h.i * h.i - h.j * h.j - h.k * h.k,
        2.0 * (h.i * h.j + h.w * h.k),
        2.0 * (h.i * h.k - h.w * h.j),
    );
    // Shortest arc hx → chord, scaled by |hx|·|chord|: (|a||b| + a·b, a × b).
    let c = h_norm2 * length + hx.dot(&chord_in_a);
    let arc = if c > 1e-12 * h_norm2 * length {
        let axis = hx.cross(&chord_in_a);
        Quaternion::new(c, axis.x, axis.y, axis.z)
    } else {
        // Chord opposite to the mean frame's axis (a bond turned half round): the unit form
        // picks a perpendicular axis.
        *shortest_arc(&(hx / h_norm2), &(chord_in_a / length)).quaternion()
    };
    let local = arc * h;
    let inv = local.conjugate();
    let def = LocalDeformation {
        elongation: length - bond.stiffness.length,
        rotation_a: rotation_vector_of(&inv),
        rotation_b: rotation_vector_of(&(inv * rel)),
        ..LocalDeformation::default()
    };
    (def, rotation_matrix_of(&(frame_a.quaternion() * local)))
}

/// Rotation matrix of the rotation that the nonzero quaternion `q` represents, whatever its
/// length (one division instead of normalising).
#[inline]
fn rotation_matrix_of(q: &Quaternion<f64>) -> Mat3 {
    let s = 2.0 / q.norm_squared();
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    let (xx, yy, zz) = (s * x * x, s * y * y, s * z * z);
    let (xy, xz, yz) = (s * x * y, s * x * z, s * y * z);
    let (wx, wy, wz) = (s * w * x, s * w * y, s * w * z);
    Mat3::new(
        1.0 - yy - zz, xy - wz, xz + wy,
        xy + wz, 1.0 - xx - zz, yz - wx,
        xz - wy, yz + wx, 1.0 - xx - yy,
    )
}

/// Bond frame at formation (x along A→B), and its expression in each particle's body frame.
pub fn initial_frames(pa: &Vec3, qa: &Quat, pb: &Vec3, qb: &Quat) -> (Quat, Quat) {
    let chord = (pb - pa).normalize();
    let frame = shortest_arc(&Vec3::x(), &chord);
    (qa.inverse() * frame, qb.inverse() * frame)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bond::{BondClass, BondStiffness};
    use crate::math::{quat_from_rotation_vector, quat_half, rotation_vector};

    /// The definition, in unit quaternions throughout (what `deformation` computes without
    /// normalising).
    fn deformation_unit(bond: &Bond, pa: &Vec3, qa: &Quat, pb: &Vec3, qb: &Quat) -> (LocalDeformation, Quat) {
        let frame_a = qa * bond.frame_in_a;
        let frame_b = qb * bond.frame_in_b;
        let rel = frame_a.inverse() * frame_b;
        let h = quat_half(&rel);
        let d = pb - pa;
        let length = d.norm();
        let chord_in_a = frame_a.inverse_transform_vector(&(d / length));
        let local = shortest_arc(&(h * Vec3::x()), &chord_in_a) * h;
        let inv = local.inverse();
        let def = LocalDeformation {
            elongation: length - bond.stiffness.length,
            rotation_a: rotation_vector(&inv),
            rotation_b: rotation_vector(&(inv * rel)),
            ..LocalDeformation::default()
        };
        (def, frame_a * local)
    }

    use crate::test_rng::Lcg;

    /// Random bonds at random poses, each end turned by up to ~0.6 rad and B moved by up to
    /// ~0.6 rest lengths:
    /// the unnormalised kernel equals the unit-quaternion definition to round-off.
    #[test]
    fn unnormalised_kernel_matches_unit_quaternion_definition() {
        let mut rng = Lcg(7);
        let class = BondClass::elastic(1e9, 0.3);
        for case in 0..2000 {
            let (pa, pb0, qa0, qb0, rest) = rng.bond_pose();
            let (fa, fb) = initial_frames(&pa, &qa0, &pb0, &qb0);
            let mut bond = Bond::EMPTY;
            bond.frame_in_a = fa;
            bond.frame_in_b = fb;
            bond.stiffness = BondStiffness::new(&class, 0.5e-3, 0.5e-3, rest);
            let scale = [1e-9, 1e-5, 1e-2, 0.35][case % 4];
            let pb = pb0 + rng.vec() * (scale * rest);
            let qa = quat_from_rotation_vector(&(rng.vec() * scale)) * qa0;
            let qb = quat_from_rotation_vector(&(rng.vec() * scale)) * qb0;
            let (def, r) = deformation(&bond, &pa, &qa, &pb, &qb);
            let (want, frame) = deformation_unit(&bond, &pa, &qa, &pb, &qb);
            let tol_angle = 1e-14 + 1e-12 * want.rotation_a.norm().max(want.rotation_b.norm());
            assert!((def.rotation_a - want.rotation_a).norm() <= tol_angle, "case {case}: {def:?} vs {want:?}");
            assert!((def.rotation_b - want.rotation_b).norm() <= tol_angle, "case {case}: {def:?} vs {want:?}");
            assert!((def.elongation - want.elongation).abs() <= 1e-15 * rest, "case {case}");
            assert!((r - frame.to_rotation_matrix().into_inner()).abs().max() <= 1e-14, "case {case}: {r} vs {frame:?}");
        }
    }
}
