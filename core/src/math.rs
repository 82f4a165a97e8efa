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

/// Below this squared ratio t² = |v|²/w² of a unit quaternion (t < 0.032, angles < 3.6°:
/// every bond in practice) `rotation_vector` takes atan by its series, whose first omitted
/// term is then below 1e-19 relative: the same value to round-off. libm's atan2, sin and cos
/// took about 15 % of a bonded step's time (perf, TB of IN-5).
pub(crate) const SERIES_T2: f64 = 1e-3;

/// The same for `quat_from_rotation_vector`, on the squared half angle h² (h < 0.01 rad: every
/// step's turn of a particle): first omitted terms of cos h and sin h below 1e-26 relative.
const SERIES_HALF_ANGLE2: f64 = 1e-4;

/// Rotation vector (axis × angle, rad) of a unit quaternion, accurate near zero.
///
/// Uses the shorter of the two equivalent rotations (angle in [0, π]).
#[inline]
pub fn rotation_vector(q: &Quat) -> Vec3 {
    rotation_vector_of(q.quaternion())
}

/// Rotation vector of the rotation a nonzero quaternion of any length represents: the
/// angle depends only on |v|/w and the axis on v/|v|, so no normalisation is needed.
#[inline]
pub fn rotation_vector_of(q: &Quaternion<f64>) -> Vec3 {
    let (w, v) = if q.w < 0.0 { (-q.w, -q.imag()) } else { (q.w, q.imag()) };
    let s2 = v.norm_squared();
    if s2 < SERIES_T2 * w * w {
        // angle / |v| = 2 atan(t) / (t w), t = |v|/w; atan(t)/t = Σ (−t²)^k / (2k + 1).
        let inv_w = 1.0 / w;
        let t2 = s2 * inv_w * inv_w;
        let atan_over_t = 1.0 - t2 * (1.0 / 3.0 - t2 * (1.0 / 5.0 - t2 * (1.0 / 7.0 - t2 * (1.0 / 9.0 - t2 * (1.0 / 11.0)))));
        return v * (2.0 * inv_w * atan_over_t);
    }
    let s = libm::sqrt(s2);
    // angle = 2 atan2(|v|, w); axis = v/|v|
    let angle = 2.0 * libm::atan2(s, w);
    v * (angle / s)
}

/// Unit quaternion for the rotation vector `r` (axis × angle, rad), exact for any angle.
#[inline]
pub fn quat_from_rotation_vector(r: &Vec3) -> Quat {
    let angle2 = r.norm_squared();
    let h2 = 0.25 * angle2;
    if h2 < SERIES_HALF_ANGLE2 {
        // cos h and sin h / (2h) by their series.
        let cos_h = 1.0 - h2 * (0.5 - h2 * (1.0 / 24.0 - h2 * (1.0 / 720.0 - h2 * (1.0 / 40320.0))));
        let sin_h_over_angle = 0.5 * (1.0 - h2 * (1.0 / 6.0 - h2 * (1.0 / 120.0 - h2 * (1.0 / 5040.0 - h2 * (1.0 / 362880.0)))));
        return Quat::new_unchecked(Quaternion::new(cos_h, r.x * sin_h_over_angle, r.y * sin_h_over_angle, r.z * sin_h_over_angle));
    }
    let angle = libm::sqrt(angle2);
    let half = 0.5 * angle;
    let s = libm::sin(half) / angle;
    Quat::new_unchecked(Quaternion::new(libm::cos(half), r.x * s, r.y * s, r.z * s))
}

/// `q / |q|` as a unit quaternion: one division, where nalgebra's `new_normalize` divides
/// each of the four components.
#[inline]
pub fn normalized(q: Quaternion<f64>) -> Quat {
    Quat::new_unchecked(q * (1.0 / libm::sqrt(q.norm_squared())))
}

/// Half of the rotation `q` (the rotation with the same axis and half the angle, shorter arc).
#[inline]
pub fn quat_half(q: &Quat) -> Quat {
    let raw = q.quaternion();
    let raw = if raw.w < 0.0 { -*raw } else { *raw };
    // (1 + q)/|1 + q| halves the angle; w ≥ 0 keeps 1 + q away from zero.
    let h = Quaternion::new(raw.w + 1.0, raw.i, raw.j, raw.k);
    normalized(h)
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
    normalized(Quaternion::new(1.0 + c, axis.x, axis.y, axis.z))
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

    /// The series branches against libm's closed forms, on both sides of their thresholds.
    #[test]
    fn series_branches_agree_with_closed_forms_to_round_off() {
        let axis = Vec3::new(0.3, -0.5, 0.8).normalize();
        let mut angle = 1e-10;
        while angle < 0.2 {
            let r = axis * angle;
            let half = 0.5 * angle;
            let s = libm::sin(half) / angle;
            let closed = Quaternion::new(libm::cos(half), r.x * s, r.y * s, r.z * s);
            let q = quat_from_rotation_vector(&r);
            assert!((q.quaternion() - closed).norm() <= 4.0 * f64::EPSILON, "angle {angle}: {q:?} vs {closed:?}");
            let v = closed.imag();
            let closed_back = v * (2.0 * libm::atan2(v.norm(), closed.w) / v.norm());
            let back = rotation_vector(&Quat::new_unchecked(closed));
            assert!((back - closed_back).norm() <= 4.0 * f64::EPSILON * angle, "angle {angle}: {back:?} vs {closed_back:?}");
            angle *= 1.37;
        }
    }

    #[test]
    fn normalized_is_unit_and_keeps_direction() {
        let q = Quaternion::new(3.0, -1.0, 0.5, 2.0);
        let u = normalized(q);
        assert!((u.quaternion().norm() - 1.0).abs() <= 2.0 * f64::EPSILON);
        assert!((u.quaternion() * q.norm() - q).norm() <= 8.0 * f64::EPSILON);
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
