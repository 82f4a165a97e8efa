//! Small vector/rotation helpers on top of nalgebra (f64 everywhere).
//!
//! Rotation angles are always taken with `atan2(|v|, w)` forms, never `acos` of a dot
//! product: `acos` has a noise floor of ~1e-8 rad near zero (SPEC §9), which shows up as
//! spurious moments in lightly loaded bonds.

pub use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// 3-vector of f64 (m, m/s, N, ... by context).
pub type Vec3 = Vector3<f64>;
/// Unit quaternion (orientation / rotation).
pub type Quat = UnitQuaternion<f64>;
/// 3×3 matrix (inertia tensors, frames).
pub type Mat3 = Matrix3<f64>;

/// Zero vector.
#[inline]
pub fn zero() -> Vec3 {
    Vec3::zeros()
}

/// Rotation vector (axis × angle, rad) of a unit quaternion, accurate near zero.
///
/// Uses the shorter of the two equivalent rotations (angle in [0, π]).
#[inline]
pub fn rotation_vector(q: &Quat) -> Vec3 {
    let q = q.quaternion();
    let (w, v) = if q.w < 0.0 { (-q.w, -q.imag()) } else { (q.w, q.imag()) };
    let s = v.norm();
    if s < 1e-300 {
        return zero();
    }
    // angle = 2 atan2(|v|, w); axis = v/|v|
    let angle = 2.0 * libm::atan2(s, w);
    v * (angle / s)
}

/// Unit quaternion for the rotation vector `r` (axis × angle, rad), exact for any angle.
#[inline]
pub fn quat_from_rotation_vector(r: &Vec3) -> Quat {
    let angle = r.norm();
    if angle < 1e-300 {
        return Quat::identity();
    }
    let half = 0.5 * angle;
    let s = libm::sin(half) / angle;
    Quat::new_unchecked(Quaternion::new(libm::cos(half), r.x * s, r.y * s, r.z * s))
}

/// Half of the rotation `q` (the rotation with the same axis and half the angle, shorter arc).
#[inline]
pub fn quat_half(q: &Quat) -> Quat {
    let raw = q.quaternion();
    let raw = if raw.w < 0.0 { -*raw } else { *raw };
    // (1 + q)/|1 + q| halves the angle; w ≥ 0 keeps 1 + q away from zero.
    let h = Quaternion::new(raw.w + 1.0, raw.i, raw.j, raw.k);
    Quat::new_normalize(h)
}

/// Shortest-arc rotation taking unit vector `from` onto unit vector `to`.
///
/// Well conditioned unless the vectors are nearly opposite, which never happens for the
/// small per-step or per-bond corrections this is used for; that case falls back to a
/// half turn about any perpendicular axis.
#[inline]
pub fn shortest_arc(from: &Vec3, to: &Vec3) -> Quat {
    let c = from.dot(to);
    let axis = from.cross(to);
    if c < -1.0 + 1e-12 {
        let perp = if libm::fabs(from.x) < 0.9 { Vec3::x() } else { Vec3::y() };
        let ax = from.cross(&perp).normalize();
        return Quat::new_unchecked(Quaternion::new(0.0, ax.x, ax.y, ax.z));
    }
    Quat::new_normalize(Quaternion::new(1.0 + c, axis.x, axis.y, axis.z))
}

/// Square root (libm, so the crate stays no_std).
#[inline]
pub fn sqrt(x: f64) -> f64 {
    libm::sqrt(x)
}

/// Normalise `v`, returning zero for a (near) zero vector instead of NaN.
#[inline]
pub fn normalize_or_zero(v: &Vec3) -> Vec3 {
    let n = v.norm();
    if n > 1e-300 {
        v / n
    } else {
        zero()
    }
}

/// True when every component is finite.
#[inline]
pub fn is_finite(v: &Vec3) -> bool {
    v.x.is_finite() && v.y.is_finite() && v.z.is_finite()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_vector_round_trip_small_and_large() {
        for &ang in &[1e-12, 1e-8, 1e-3, 1.0, 3.0] {
            let r = Vec3::new(0.3, -0.5, 0.8).normalize() * ang;
            let q = quat_from_rotation_vector(&r);
            let back = rotation_vector(&q);
            assert!((back - r).norm() <= 1e-15 + 1e-12 * ang, "angle {ang}: {back:?} vs {r:?}");
        }
    }

    #[test]
    fn half_rotation_composes_to_whole() {
        let q = quat_from_rotation_vector(&Vec3::new(0.4, 1.1, -0.2));
        let h = quat_half(&q);
        assert!((h * h).angle_to(&q) < 1e-14);
    }

    #[test]
    fn shortest_arc_maps_vectors() {
        let a = Vec3::new(1.0, 2.0, 3.0).normalize();
        let b = Vec3::new(-0.5, 0.1, 0.9).normalize();
        let q = shortest_arc(&a, &b);
        assert!((q * a - b).norm() < 1e-14);
    }
}
