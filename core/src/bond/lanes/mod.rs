//! The elastic bond kernel ([`super::kinematics::deformation`], [`super::elastic`] and the
//! turn of the loads into world axes) on [`LANES`] bonds at once, on the registers of a
//! [`Kernel`]: AVX (four bonds per register) where the CPU has it at run time, else SSE2
//! (two, twice), else plain arrays. The kernel is one generic function over the register trait of `simd.rs`.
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

mod simd;
use simd::Reg;
pub use simd::MAX_LANES as LANES;

/// Which registers the kernel runs on. Every choice gives the same bits (each lane repeats
/// the one-bond path's operations); they differ in speed only.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Kernel {
    /// Two lanes of plain arrays (targets other than x86-64).
    Portable,
    /// Two lanes of SSE2 (every x86-64 CPU).
    Sse2,
    /// Four lanes of AVX, where the CPU has it.
    Avx,
}

impl Kernel {
    /// The fastest kernel this CPU runs: AVX where the build enables it or (with `std`) the
    /// CPU reports it at run time, else SSE2 on x86-64, else the portable one.
    pub fn best() -> Kernel {
        if Kernel::Avx.supported() {
            Kernel::Avx
        } else if Kernel::Sse2.supported() {
            Kernel::Sse2
        } else {
            Kernel::Portable
        }
    }

    /// Whether this CPU runs the kernel (without `std`, AVX only where the build enables it).
    pub fn supported(self) -> bool {
        match self {
            Kernel::Portable => true,
            Kernel::Sse2 => cfg!(target_arch = "x86_64"),
            Kernel::Avx => avx_available(),
        }
    }
}

#[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
fn avx_available() -> bool {
    true
}
#[cfg(all(target_arch = "x86_64", not(target_feature = "avx"), feature = "std"))]
fn avx_available() -> bool {
    std::is_x86_feature_detected!("avx")
}
#[cfg(not(all(target_arch = "x86_64", any(target_feature = "avx", feature = "std"))))]
fn avx_available() -> bool {
    false
}

/// Lanes `OFF..OFF + R::N` of `f(lane)`.
#[inline(always)]
fn gather<R: Reg, const OFF: usize>(f: impl Fn(usize) -> f64) -> R {
    let mut a = [0.0; LANES];
    for (l, x) in a.iter_mut().take(R::N).enumerate() {
        *x = f(OFF + l);
    }
    R::load(&a)
}

/// The lanes of `x`.
#[inline(always)]
fn lanes<R: Reg>(x: R) -> [f64; LANES] {
    let mut a = [0.0; LANES];
    x.store(&mut a);
    a
}

#[derive(Clone, Copy)]
struct V3<F> {
    x: F,
    y: F,
    z: F,
}

impl<F: Reg> V3<F> {
    #[inline(always)]
    fn gather<const OFF: usize>(v: &[&Vec3; LANES]) -> Self {
        V3 { x: gather::<F, OFF>(|l| v[l].x), y: gather::<F, OFF>(|l| v[l].y), z: gather::<F, OFF>(|l| v[l].z) }
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        V3 { x: self.x - o.x, y: self.y - o.y, z: self.z - o.z }
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        V3 { x: self.x + o.x, y: self.y + o.y, z: self.z + o.z }
    }
    #[inline(always)]
    fn scale(self, s: F) -> Self {
        V3 { x: self.x * s, y: self.y * s, z: self.z * s }
    }
    #[inline(always)]
    fn neg(self) -> Self {
        V3 { x: -self.x, y: -self.y, z: -self.z }
    }
    /// nalgebra's `dot` of 3-vectors: (x + y) + z.
    #[inline(always)]
    fn dot(self, o: Self) -> F {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// nalgebra's `cross`.
    #[inline(always)]
    fn cross(self, b: Self) -> Self {
        V3 { x: self.y * b.z - self.z * b.y, y: self.z * b.x - self.x * b.z, z: self.x * b.y - self.y * b.x }
    }
    /// Per lane.
    #[inline(always)]
    fn lanes(&self) -> [Vec3; LANES] {
        let (x, y, z) = (lanes(self.x), lanes(self.y), lanes(self.z));
        core::array::from_fn(|l| Vec3::new(x[l], y[l], z[l]))
    }
}

#[derive(Clone, Copy)]
struct Q<F> {
    w: F,
    i: F,
    j: F,
    k: F,
}

impl<F: Reg> Q<F> {
    #[inline(always)]
    fn gather<const OFF: usize>(q: &[&Quat; LANES]) -> Self {
        Q { w: gather::<F, OFF>(|l| q[l].w), i: gather::<F, OFF>(|l| q[l].i), j: gather::<F, OFF>(|l| q[l].j), k: gather::<F, OFF>(|l| q[l].k) }
    }
    /// nalgebra's quaternion product, term for term.
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        let a = self;
        Q {
            w: a.w * b.w - a.i * b.i - a.j * b.j - a.k * b.k,
            i: a.w * b.i + a.i * b.w + a.j * b.k - a.k * b.j,
            j: a.w * b.j - a.i * b.k + a.j * b.w + a.k * b.i,
            k: a.w * b.k + a.i * b.j - a.j * b.i + a.k * b.w,
        }
    }
    #[inline(always)]
    fn conj(self) -> Self {
        Q { w: self.w, i: -self.i, j: -self.j, k: -self.k }
    }
    #[inline(always)]
    fn imag(self) -> V3<F> {
        V3 { x: self.i, y: self.j, z: self.k }
    }
    /// nalgebra's `norm_squared` of the coordinates [i, j, k, w]: (i² + k²) + (j² + w²).
    #[inline(always)]
    fn norm_squared(self) -> F {
        (self.i * self.i + self.k * self.k) + (self.j * self.j + self.w * self.w)
    }
    /// nalgebra's `UnitQuaternion * Vector3`.
    #[inline(always)]
    fn transform(self, v: V3<F>) -> V3<F> {
        let qv = self.imag();
        let t = qv.cross(v).scale(F::splat(2.0));
        let cross = qv.cross(t);
        t.scale(self.w).add(cross).add(v)
    }
}

/// [`crate::math::rotation_vector_of`] by its series; the mask is false where that takes
/// the atan2 form instead.
#[inline(always)]
fn rotation_vector_series<F: Reg>(q: Q<F>) -> (V3<F>, F::Mask) {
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
fn rotation_matrix<F: Reg>(q: Q<F>) -> [V3<F>; 3] {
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
fn mat_vec<F: Reg>(m: &[V3<F>; 3], v: V3<F>) -> V3<F> {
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
/// positions `pa`, `pb` and orientations `qa`, `qb` into `out`, on `kernel` (which must be
/// [`Kernel::supported`]: else the portable one runs): per lane the result of the one-bond
/// path; false where that path takes a rare branch (that lane of `out` is garbage).
#[inline]
pub fn elastic(kernel: Kernel, b: [&Bond; LANES], pa: [&Vec3; LANES], qa: [&Quat; LANES], pb: [&Vec3; LANES], qb: [&Quat; LANES], out: &mut [Lane; LANES]) -> [bool; LANES] {
    let (b, pa, qa, pb, qb) = (&b, &pa, &qa, &pb, &qb);
    let bits = match kernel {
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx if avx_available() => {
            // SAFETY: the CPU has AVX (checked just above).
            unsafe { elastic_avx(b, pa, qa, pb, qb, out) }
        }
        #[cfg(target_arch = "x86_64")]
        Kernel::Sse2 => elastic_on::<simd::Sse2, 0>(b, pa, qa, pb, qb, out) | elastic_on::<simd::Sse2, 2>(b, pa, qa, pb, qb, out),
        _ => elastic_on::<simd::Portable, 0>(b, pa, qa, pb, qb, out) | elastic_on::<simd::Portable, 2>(b, pa, qa, pb, qb, out),
    };
    core::array::from_fn(|l| bits & (1 << l) != 0)
}

/// The four lanes on AVX: the kernel and every register operation inline into this
/// function, compiled for AVX.
///
/// # Safety
/// The CPU must have AVX.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn elastic_avx(b: &[&Bond; LANES], pa: &[&Vec3; LANES], qa: &[&Quat; LANES], pb: &[&Vec3; LANES], qb: &[&Quat; LANES], out: &mut [Lane; LANES]) -> u32 {
    elastic_on::<simd::Avx, 0>(b, pa, qa, pb, qb, out)
}

/// Lanes `OFF..OFF + F::N` of [`elastic`] on registers `F`; bit l of the result for lane l.
#[inline(always)]
fn elastic_on<F: Reg, const OFF: usize>(b: &[&Bond; LANES], pa: &[&Vec3; LANES], qa: &[&Quat; LANES], pb: &[&Vec3; LANES], qb: &[&Quat; LANES], out: &mut [Lane; LANES]) -> u32 {
    let frame_a = Q::<F>::gather::<OFF>(qa).mul(Q::gather::<OFF>(&b.map(|b| &b.frame_in_a)));
    let frame_b = Q::<F>::gather::<OFF>(qb).mul(Q::gather::<OFF>(&b.map(|b| &b.frame_in_b)));
    let rel = frame_a.conj().mul(frame_b);
    // h = 1 + rel, rel taken with w ≥ 0 (see kinematics).
    let neg = rel.w.lt(F::splat(0.0));
    let h = Q {
        w: F::select(neg, -rel.w, rel.w) + F::splat(1.0),
        i: F::select(neg, -rel.i, rel.i),
        j: F::select(neg, -rel.j, rel.j),
        k: F::select(neg, -rel.k, rel.k),
    };
    let d = V3::<F>::gather::<OFF>(pb).sub(V3::gather::<OFF>(pa));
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
    let dl = length - gather::<F, OFF>(|l| b[l].stiffness.length);
    // elastic::beam_loads and strain_energy.
    let (k1, k3) = (gather::<F, OFF>(|l| b[l].stiffness.k1), gather::<F, OFF>(|l| b[l].stiffness.k3));
    let (k4, k5, k6) = (gather::<F, OFF>(|l| b[l].stiffness.k4), gather::<F, OFF>(|l| b[l].stiffness.k5), gather::<F, OFF>(|l| b[l].stiffness.k6));
    let sy = ta.y + tb.y;
    let sz = ta.z + tb.z;
    let force_b = V3 { x: k1 * dl, y: -k3 * sz, z: k3 * sy };
    let moment_a = V3 { x: k4 * (ta.x - tb.x), y: k5 * ta.y + k6 * tb.y, z: k5 * ta.z + k6 * tb.z };
    let moment_b = V3 { x: k4 * (tb.x - ta.x), y: k6 * ta.y + k5 * tb.y, z: k6 * ta.z + k5 * tb.z };
    let energy = F::splat(0.5) * (force_b.x * dl + moment_a.dot(ta) + moment_b.dot(tb));
    let force = mat_vec(&r, force_b);
    let torque_a = mat_vec(&r, moment_a).neg();
    let torque_b = mat_vec(&r, moment_b).neg();
    let (fb, ma, mb, e) = (force_b.lanes(), moment_a.lanes(), moment_b.lanes(), lanes(energy));
    let (f, ta, tb) = (force.lanes(), torque_a.lanes(), torque_b.lanes());
    for (l, o) in out.iter_mut().skip(OFF).take(F::N).enumerate() {
        *o = Lane { load: LocalLoad { force_b: fb[l], moment_a: ma[l], moment_b: mb[l] }, strain_energy: e[l], force: f[l], torque_a: ta[l], torque_b: tb[l] };
    }
    F::bits(arc_ok & ok_a & ok_b) << OFF
}
