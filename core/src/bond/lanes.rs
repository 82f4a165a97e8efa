//! The elastic bond kernel ([`super::kinematics::deformation`], [`super::elastic`] and the
//! turn of the loads into world axes) on [`LANES`] bonds at once.
//!
//! Each lane does exactly the IEEE operations of the one-bond path, in the same order (the
//! products, dots and crosses are spelled out as nalgebra evaluates them), so a lane's result
//! is bit-identical to that path (`lane_kernel_is_bit_identical_to_one_bond_path` in
//! `world::step` checks it): a change to either must be made to both. The one-bond path's
//! rare branches (the shortest arc's half-turn fallback, the
//! atan2 form of a rotation vector) are not taken here: a lane that would take one is
//! reported not `ok`, and the caller evaluates that bond alone.

use super::{Bond, LocalLoad};
use crate::math::{Quat, Vec3};

pub use simd::LANES;
use simd::{F, M};

/// One f64 per lane in one SIMD register, by the intrinsics: left to LLVM's vectoriser the
/// kernel came out mostly scalar plus shuffles. Every operation is one IEEE operation per
/// lane (no fused multiply-add), so it rounds as the scalar code does.
#[cfg(target_arch = "x86_64")]
#[allow(unused_unsafe)] // the intrinsics are safe where their feature is on, unsafe before Rust 1.87
mod simd {
    #[cfg(not(target_feature = "avx"))]
    use core::arch::x86_64::{
        __m128d as R, _mm_add_pd as add, _mm_and_pd as and, _mm_andnot_pd as andnot, _mm_cmplt_pd as cmplt, _mm_div_pd as div,
        _mm_loadu_pd as loadu, _mm_movemask_pd as movemask, _mm_mul_pd as mul, _mm_or_pd as or, _mm_set1_pd as set1,
        _mm_sqrt_pd as sqrt, _mm_storeu_pd as storeu, _mm_sub_pd as sub, _mm_xor_pd as xor,
    };
    #[cfg(target_feature = "avx")]
    use core::arch::x86_64::{
        __m256d as R, _mm256_add_pd as add, _mm256_and_pd as and, _mm256_blendv_pd as blendv, _mm256_cmp_pd as cmp,
        _mm256_div_pd as div, _mm256_loadu_pd as loadu, _mm256_movemask_pd as movemask, _mm256_mul_pd as mul,
        _mm256_set1_pd as set1, _mm256_sqrt_pd as sqrt, _mm256_storeu_pd as storeu, _mm256_sub_pd as sub, _mm256_xor_pd as xor,
        _CMP_LT_OQ,
    };

    /// Bonds per call of [`super::elastic`]: the f64 of one register (four with AVX, two in
    /// SSE2).
    #[cfg(target_feature = "avx")]
    pub const LANES: usize = 4;
    /// Bonds per call of [`super::elastic`] (see the AVX value).
    #[cfg(not(target_feature = "avx"))]
    pub const LANES: usize = 2;

    /// One f64 per lane.
    #[derive(Clone, Copy)]
    pub struct F(R);
    /// A lane mask (all bits set where true), from a comparison.
    #[derive(Clone, Copy)]
    pub struct M(R);

    macro_rules! op {
        ($tr:ident, $f:ident, $intr:ident) => {
            impl core::ops::$tr for F {
                type Output = F;
                #[inline(always)]
                fn $f(self, o: F) -> F {
                    // SAFETY: the instruction set of the intrinsic is enabled (cfg above).
                    F(unsafe { $intr(self.0, o.0) })
                }
            }
        };
    }
    op!(Add, add, add);
    op!(Sub, sub, sub);
    op!(Mul, mul, mul);
    op!(Div, div, div);

    impl core::ops::Neg for F {
        type Output = F;
        /// −x flips the sign bit, as the scalar negation does.
        #[inline(always)]
        fn neg(self) -> F {
            // SAFETY: as above.
            F(unsafe { xor(self.0, set1(-0.0)) })
        }
    }

    impl core::ops::BitAnd for M {
        type Output = M;
        #[inline(always)]
        fn bitand(self, o: M) -> M {
            // SAFETY: as above.
            M(unsafe { and(self.0, o.0) })
        }
    }

    impl M {
        /// Per lane.
        #[inline(always)]
        pub fn to_bools(self) -> [bool; LANES] {
            // SAFETY: as above.
            let bits = unsafe { movemask(self.0) };
            core::array::from_fn(|l| bits & (1 << l) != 0)
        }
    }

    impl F {
        #[inline(always)]
        pub fn splat(x: f64) -> F {
            // SAFETY: as above.
            F(unsafe { set1(x) })
        }
        #[inline(always)]
        pub fn from_array(a: [f64; LANES]) -> F {
            // SAFETY: as above; reads LANES f64 from `a`.
            F(unsafe { loadu(a.as_ptr()) })
        }
        #[inline(always)]
        pub fn to_array(self) -> [f64; LANES] {
            let mut a = [0.0; LANES];
            // SAFETY: as above; writes LANES f64 into `a`.
            unsafe { storeu(a.as_mut_ptr(), self.0) };
            a
        }
        /// `self < o` per lane (false where either is NaN).
        #[inline(always)]
        pub fn lt(self, o: F) -> M {
            // SAFETY: as above.
            #[cfg(target_feature = "avx")]
            return M(unsafe { cmp::<_CMP_LT_OQ>(self.0, o.0) });
            #[cfg(not(target_feature = "avx"))]
            return M(unsafe { cmplt(self.0, o.0) });
        }
        /// `a` where `m`, else `b`.
        #[inline(always)]
        pub fn select(m: M, a: F, b: F) -> F {
            // SAFETY: as above.
            #[cfg(target_feature = "avx")]
            return F(unsafe { blendv(b.0, a.0, m.0) });
            #[cfg(not(target_feature = "avx"))]
            return F(unsafe { or(and(m.0, a.0), andnot(m.0, b.0)) });
        }
        /// Correctly rounded, as libm's.
        #[inline(always)]
        pub fn sqrt(self) -> F {
            // SAFETY: as above.
            F(unsafe { sqrt(self.0) })
        }
    }
}

/// The same lanes as plain arrays elsewhere.
#[cfg(not(target_arch = "x86_64"))]
mod simd {
    /// Bonds per call of [`super::elastic`].
    pub const LANES: usize = 2;

    /// One f64 per lane.
    #[derive(Clone, Copy)]
    pub struct F([f64; LANES]);
    /// One bool per lane.
    #[derive(Clone, Copy)]
    pub struct M([bool; LANES]);

    macro_rules! op {
        ($tr:ident, $f:ident, $op:tt) => {
            impl core::ops::$tr for F {
                type Output = F;
                #[inline(always)]
                fn $f(self, o: F) -> F {
                    F(core::array::from_fn(|l| self.0[l] $op o.0[l]))
                }
            }
        };
    }
    op!(Add, add, +);
    op!(Sub, sub, -);
    op!(Mul, mul, *);
    op!(Div, div, /);

    impl core::ops::Neg for F {
        type Output = F;
        #[inline(always)]
        fn neg(self) -> F {
            F(self.0.map(|x| -x))
        }
    }

    impl core::ops::BitAnd for M {
        type Output = M;
        #[inline(always)]
        fn bitand(self, o: M) -> M {
            M(core::array::from_fn(|l| self.0[l] & o.0[l]))
        }
    }

    impl M {
        #[inline(always)]
        pub fn to_bools(self) -> [bool; LANES] {
            self.0
        }
    }

    impl F {
        #[inline(always)]
        pub fn splat(x: f64) -> F {
            F([x; LANES])
        }
        #[inline(always)]
        pub fn from_array(a: [f64; LANES]) -> F {
            F(a)
        }
        #[inline(always)]
        pub fn to_array(self) -> [f64; LANES] {
            self.0
        }
        #[inline(always)]
        pub fn lt(self, o: F) -> M {
            M(core::array::from_fn(|l| self.0[l] < o.0[l]))
        }
        #[inline(always)]
        pub fn select(m: M, a: F, b: F) -> F {
            F(core::array::from_fn(|l| if m.0[l] { a.0[l] } else { b.0[l] }))
        }
        #[inline(always)]
        pub fn sqrt(self) -> F {
            F(self.0.map(libm::sqrt))
        }
    }
}

impl F {
    /// `f(lane)` per lane.
    #[inline(always)]
    fn gather(f: impl Fn(usize) -> f64) -> F {
        let mut r = [0.0; LANES];
        for (l, x) in r.iter_mut().enumerate() {
            *x = f(l);
        }
        F::from_array(r)
    }
}

#[derive(Clone, Copy)]
struct V3 {
    x: F,
    y: F,
    z: F,
}

impl V3 {
    #[inline(always)]
    fn gather(v: [&Vec3; LANES]) -> V3 {
        V3 { x: F::gather(|l| v[l].x), y: F::gather(|l| v[l].y), z: F::gather(|l| v[l].z) }
    }
    #[inline(always)]
    fn sub(self, o: V3) -> V3 {
        V3 { x: self.x - o.x, y: self.y - o.y, z: self.z - o.z }
    }
    #[inline(always)]
    fn add(self, o: V3) -> V3 {
        V3 { x: self.x + o.x, y: self.y + o.y, z: self.z + o.z }
    }
    #[inline(always)]
    fn scale(self, s: F) -> V3 {
        V3 { x: self.x * s, y: self.y * s, z: self.z * s }
    }
    #[inline(always)]
    fn neg(self) -> V3 {
        V3 { x: -self.x, y: -self.y, z: -self.z }
    }
    /// nalgebra's `dot` of 3-vectors: (x + y) + z.
    #[inline(always)]
    fn dot(self, o: V3) -> F {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// nalgebra's `cross`.
    #[inline(always)]
    fn cross(self, b: V3) -> V3 {
        V3 { x: self.y * b.z - self.z * b.y, y: self.z * b.x - self.x * b.z, z: self.x * b.y - self.y * b.x }
    }
    /// Per lane.
    #[inline(always)]
    fn lanes(&self) -> [Vec3; LANES] {
        let (x, y, z) = (self.x.to_array(), self.y.to_array(), self.z.to_array());
        core::array::from_fn(|l| Vec3::new(x[l], y[l], z[l]))
    }
}

#[derive(Clone, Copy)]
struct Q {
    w: F,
    i: F,
    j: F,
    k: F,
}

impl Q {
    #[inline(always)]
    fn gather(q: [&Quat; LANES]) -> Q {
        Q { w: F::gather(|l| q[l].w), i: F::gather(|l| q[l].i), j: F::gather(|l| q[l].j), k: F::gather(|l| q[l].k) }
    }
    /// nalgebra's quaternion product, term for term.
    #[inline(always)]
    fn mul(self, b: Q) -> Q {
        let a = self;
        Q {
            w: a.w * b.w - a.i * b.i - a.j * b.j - a.k * b.k,
            i: a.w * b.i + a.i * b.w + a.j * b.k - a.k * b.j,
            j: a.w * b.j - a.i * b.k + a.j * b.w + a.k * b.i,
            k: a.w * b.k + a.i * b.j - a.j * b.i + a.k * b.w,
        }
    }
    #[inline(always)]
    fn conj(self) -> Q {
        Q { w: self.w, i: -self.i, j: -self.j, k: -self.k }
    }
    #[inline(always)]
    fn imag(self) -> V3 {
        V3 { x: self.i, y: self.j, z: self.k }
    }
    /// nalgebra's `norm_squared` of the coordinates [i, j, k, w]: (i² + k²) + (j² + w²).
    #[inline(always)]
    fn norm_squared(self) -> F {
        (self.i * self.i + self.k * self.k) + (self.j * self.j + self.w * self.w)
    }
    /// nalgebra's `UnitQuaternion * Vector3`.
    #[inline(always)]
    fn transform(self, v: V3) -> V3 {
        let qv = self.imag();
        let t = qv.cross(v).scale(F::splat(2.0));
        let cross = qv.cross(t);
        t.scale(self.w).add(cross).add(v)
    }
}

/// [`crate::math::rotation_vector_of`] by its series; the mask is false where that takes
/// the atan2 form instead.
#[inline(always)]
fn rotation_vector_series(q: Q) -> (V3, M) {
    let neg = q.w.lt(F::splat(0.0));
    let w = F::select(neg, -q.w, q.w);
    let v = q.imag();
    let v = V3 { x: F::select(neg, -v.x, v.x), y: F::select(neg, -v.y, v.y), z: F::select(neg, -v.z, v.z) };
    let s2 = v.dot(v);
    let ok = s2.lt(F::splat(crate::math::SERIES_T2) * w * w);
    let inv_w = F::splat(1.0) / w;
    let t2 = s2 * inv_w * inv_w;
    let c = |x: f64| F::splat(x);
    let atan_over_t = c(1.0) - t2 * (c(1.0 / 3.0) - t2 * (c(1.0 / 5.0) - t2 * (c(1.0 / 7.0) - t2 * (c(1.0 / 9.0) - t2 * c(1.0 / 11.0)))));
    (v.scale(c(2.0) * inv_w * atan_over_t), ok)
}

/// Rows of [`super::kinematics`]'s `rotation_matrix_of`.
#[inline(always)]
fn rotation_matrix(q: Q) -> [V3; 3] {
    let s = F::splat(2.0) / q.norm_squared();
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    let (xx, yy, zz) = (s * x * x, s * y * y, s * z * z);
    let (xy, xz, yz) = (s * x * y, s * x * z, s * y * z);
    let (wx, wy, wz) = (s * w * x, s * w * y, s * w * z);
    let one = F::splat(1.0);
    [
        V3 { x: one - yy - zz, y: xy - wz, z: xz + wy },
        V3 { x: xy + wz, y: one - xx - zz, z: yz - wx },
        V3 { x: xz - wy, y: yz + wx, z: one - xx - yy },
    ]
}

/// nalgebra's `Matrix3 * Vector3` for a matrix given by its rows.
#[inline(always)]
fn mat_vec(m: &[V3; 3], v: V3) -> V3 {
    V3 { x: m[0].x * v.x + m[0].y * v.y + m[0].z * v.z, y: m[1].x * v.x + m[1].y * v.y + m[1].z * v.z, z: m[2].x * v.x + m[2].y * v.y + m[2].z * v.z }
}

/// One lane's result of [`elastic`].
#[derive(Clone, Copy, Debug, Default)]
pub struct Lane {
    /// Local end loads (what [`super::elastic::Elastic`] returns).
    pub load: LocalLoad,
    /// Strain energy (J).
    pub strain_energy: f64,
    /// Force on end A in world axes (B gets its negative).
    pub force: Vec3,
    /// Torque on A in world axes.
    pub torque_a: Vec3,
    /// Torque on B in world axes.
    pub torque_b: Vec3,
}

/// Elastic loads of bonds `b` (whatever their class or status) between particles at
/// positions `pa`, `pb` and orientations `qa`, `qb` into `out`: per lane the result of the
/// one-bond path; false where that path takes a rare branch (that lane of `out` is garbage).
#[inline(always)]
pub fn elastic(b: [&Bond; LANES], pa: [&Vec3; LANES], qa: [&Quat; LANES], pb: [&Vec3; LANES], qb: [&Quat; LANES], out: &mut [Lane; LANES]) -> [bool; LANES] {
    let frame_a = Q::gather(qa).mul(Q::gather(b.map(|b| &b.frame_in_a)));
    let frame_b = Q::gather(qb).mul(Q::gather(b.map(|b| &b.frame_in_b)));
    let rel = frame_a.conj().mul(frame_b);
    // h = 1 + rel, rel taken with w ≥ 0 (see kinematics).
    let neg = rel.w.lt(F::splat(0.0));
    let h = Q {
        w: F::select(neg, -rel.w, rel.w) + F::splat(1.0),
        i: F::select(neg, -rel.i, rel.i),
        j: F::select(neg, -rel.j, rel.j),
        k: F::select(neg, -rel.k, rel.k),
    };
    let d = V3::gather(pb).sub(V3::gather(pa));
    let length = d.dot(d).sqrt();
    let chord_in_a = frame_a.conj().transform(d);
    let h_norm2 = h.norm_squared();
    let two = F::splat(2.0);
    let hx = V3 { x: h.w * h.w + h.i * h.i - h.j * h.j - h.k * h.k, y: two * (h.i * h.j + h.w * h.k), z: two * (h.i * h.k - h.w * h.j) };
    let c = h_norm2 * length + hx.dot(chord_in_a);
    let arc_ok = (F::splat(1e-12) * h_norm2 * length).lt(c);
    let axis = hx.cross(chord_in_a);
    let local = Q { w: c, i: axis.x, j: axis.y, k: axis.z }.mul(h);
    let inv = local.conj();
    let (ta, ok_a) = rotation_vector_series(inv);
    let (tb, ok_b) = rotation_vector_series(inv.mul(rel));
    let r = rotation_matrix(frame_a.mul(local));
    let dl = length - F::gather(|l| b[l].stiffness.length);
    // elastic::beam_loads and strain_energy.
    let (k1, k3) = (F::gather(|l| b[l].stiffness.k1), F::gather(|l| b[l].stiffness.k3));
    let (k4, k5, k6) = (F::gather(|l| b[l].stiffness.k4), F::gather(|l| b[l].stiffness.k5), F::gather(|l| b[l].stiffness.k6));
    let sy = ta.y + tb.y;
    let sz = ta.z + tb.z;
    let force_b = V3 { x: k1 * dl, y: -k3 * sz, z: k3 * sy };
    let moment_a = V3 { x: k4 * (ta.x - tb.x), y: k5 * ta.y + k6 * tb.y, z: k5 * ta.z + k6 * tb.z };
    let moment_b = V3 { x: k4 * (tb.x - ta.x), y: k6 * ta.y + k5 * tb.y, z: k6 * ta.z + k5 * tb.z };
    let energy = F::splat(0.5) * (force_b.x * dl + moment_a.dot(ta) + moment_b.dot(tb));
    let force = mat_vec(&r, force_b);
    let torque_a = mat_vec(&r, moment_a).neg();
    let torque_b = mat_vec(&r, moment_b).neg();
    let (fb, ma, mb, e) = (force_b.lanes(), moment_a.lanes(), moment_b.lanes(), energy.to_array());
    let (f, ta, tb) = (force.lanes(), torque_a.lanes(), torque_b.lanes());
    for (l, o) in out.iter_mut().enumerate() {
        *o = Lane { load: LocalLoad { force_b: fb[l], moment_a: ma[l], moment_b: mb[l] }, strain_energy: e[l], force: f[l], torque_a: ta[l], torque_b: tb[l] };
    }
    (arc_ok & ok_a & ok_b).to_bools()
}
