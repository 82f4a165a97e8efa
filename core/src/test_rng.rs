//! A pseudo-random stream for unit tests (no rand dependency in them).

use crate::math::{quat_from_rotation_vector, Quat, Vec3};

/// 64-bit LCG (Knuth's MMIX constants): values in [−1, 1).
pub(crate) struct Lcg(pub(crate) u64);

impl Lcg {
    pub(crate) fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    pub(crate) fn vec(&mut self) -> Vec3 {
        Vec3::new(self.next(), self.next(), self.next())
    }

    /// A random bond at rest: A within 1 cm of the origin, B at a rest length of 1–2 mm in a
    /// random direction, both turned by up to 3 rad: (pa, pb, qa, qb, rest length).
    pub(crate) fn bond_pose(&mut self) -> (Vec3, Vec3, Quat, Quat, f64) {
        let pa = self.vec() * 0.01;
        let rest = 1e-3 * (1.0 + self.next().abs());
        let pb = pa + self.vec().normalize() * rest;
        let qa = quat_from_rotation_vector(&(self.vec() * 3.0));
        let qb = quat_from_rotation_vector(&(self.vec() * 3.0));
        (pa, pb, qa, qb, rest)
    }
}
