//! The registers the lane kernel runs on: [`Reg`], one f64 per lane, and its
//! implementations — SSE2 (2 lanes, every x86-64), AVX (4 lanes, chosen at run time where
//! the CPU has it) and plain arrays elsewhere.
//!
//! Every operation is one IEEE operation per lane (no fused multiply-add), so each lane
//! rounds as the scalar code does, whatever the register.

use core::ops::{Add, BitAnd, Div, Mul, Neg, Sub};

/// The most lanes a register holds (the chunk the kernel's entry takes).
pub const MAX_LANES: usize = 4;

/// One f64 per lane.
pub trait Reg: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self> {
    /// A lane mask, from a comparison.
    type Mask: Copy + BitAnd<Output = Self::Mask>;
    /// Lanes.
    const N: usize;
    /// `x` in every lane.
    fn splat(x: f64) -> Self;
    /// Lane l from `a[l]` (the first [`Self::N`] of `a`).
    fn load(a: &[f64; MAX_LANES]) -> Self;
    /// Lane l into `a[l]` (the first [`Self::N`] of `a`).
    fn store(self, a: &mut [f64; MAX_LANES]);
    /// `self < o` per lane (false where either is NaN).
    fn lt(self, o: Self) -> Self::Mask;
    /// `a` where `m`, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Correctly rounded square root, as libm's.
    fn sqrt(self) -> Self;
    /// Bit l set where lane l of `m` is true.
    fn bits(m: Self::Mask) -> u32;
}

/// The four arithmetic operators of an x86 register newtype, each one intrinsic.
#[cfg(target_arch = "x86_64")]
macro_rules! intrinsic_ops {
    ($t:ident: $($tr:ident $f:ident $intr:ident),*) => {$(
        impl $tr for $t {
            type Output = $t;
            #[inline(always)]
            fn $f(self, o: $t) -> $t {
                // SAFETY: see the type's documentation.
                $t(unsafe { $intr(self.0, o.0) })
            }
        }
    )*};
}

#[cfg(target_arch = "x86_64")]
pub use x86::{Avx, Sse2};

#[cfg(target_arch = "x86_64")]
#[allow(unused_unsafe)] // SSE2 intrinsics are safe on x86-64 since Rust 1.87, unsafe before
mod x86 {
    use super::*;
    use core::arch::x86_64::*;

    /// Two lanes in SSE2 (every x86-64 CPU).
    #[derive(Clone, Copy)]
    pub struct Sse2(__m128d);
    /// A mask of [`Sse2`].
    #[derive(Clone, Copy)]
    pub struct Sse2Mask(__m128d);

    // SAFETY (every `unsafe` on Sse2): SSE2 is part of the x86-64 baseline.
    intrinsic_ops!(Sse2: Add add _mm_add_pd, Sub sub _mm_sub_pd, Mul mul _mm_mul_pd, Div div _mm_div_pd);
    impl Neg for Sse2 {
        type Output = Sse2;
        /// −x flips the sign bit, as the scalar negation does.
        #[inline(always)]
        fn neg(self) -> Sse2 {
            Sse2(unsafe { _mm_xor_pd(self.0, _mm_set1_pd(-0.0)) })
        }
    }
    impl BitAnd for Sse2Mask {
        type Output = Sse2Mask;
        #[inline(always)]
        fn bitand(self, o: Sse2Mask) -> Sse2Mask {
            Sse2Mask(unsafe { _mm_and_pd(self.0, o.0) })
        }
    }
    impl Reg for Sse2 {
        type Mask = Sse2Mask;
        const N: usize = 2;
        #[inline(always)]
        fn splat(x: f64) -> Sse2 {
            Sse2(unsafe { _mm_set1_pd(x) })
        }
        #[inline(always)]
        fn load(a: &[f64; MAX_LANES]) -> Sse2 {
            // SAFETY: reads 2 of the 4 f64 of `a`.
            Sse2(unsafe { _mm_loadu_pd(a.as_ptr()) })
        }
        #[inline(always)]
        fn store(self, a: &mut [f64; MAX_LANES]) {
            // SAFETY: writes 2 of the 4 f64 of `a`.
            unsafe { _mm_storeu_pd(a.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn lt(self, o: Sse2) -> Sse2Mask {
            Sse2Mask(unsafe { _mm_cmplt_pd(self.0, o.0) })
        }
        #[inline(always)]
        fn select(m: Sse2Mask, a: Sse2, b: Sse2) -> Sse2 {
            Sse2(unsafe { _mm_or_pd(_mm_and_pd(m.0, a.0), _mm_andnot_pd(m.0, b.0)) })
        }
        #[inline(always)]
        fn sqrt(self) -> Sse2 {
            Sse2(unsafe { _mm_sqrt_pd(self.0) })
        }
        #[inline(always)]
        fn bits(m: Sse2Mask) -> u32 {
            (unsafe { _mm_movemask_pd(m.0) }) as u32
        }
    }

    /// Four lanes in AVX. Its operations call AVX intrinsics: they may only run inside a
    /// function compiled with `#[target_feature(enable = "avx")]` on a CPU that has AVX
    /// (`super::super::Kernel::Avx` is only ever chosen so), into which they all inline.
    #[derive(Clone, Copy)]
    pub struct Avx(__m256d);
    /// A mask of [`Avx`].
    #[derive(Clone, Copy)]
    pub struct AvxMask(__m256d);

    // SAFETY (every `unsafe` on Avx): see the type; the caller guarantees AVX.
    intrinsic_ops!(Avx: Add add _mm256_add_pd, Sub sub _mm256_sub_pd, Mul mul _mm256_mul_pd, Div div _mm256_div_pd);
    impl Neg for Avx {
        type Output = Avx;
        /// −x flips the sign bit, as the scalar negation does.
        #[inline(always)]
        fn neg(self) -> Avx {
            Avx(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
        }
    }
    impl BitAnd for AvxMask {
        type Output = AvxMask;
        #[inline(always)]
        fn bitand(self, o: AvxMask) -> AvxMask {
            AvxMask(unsafe { _mm256_and_pd(self.0, o.0) })
        }
    }
    impl Reg for Avx {
        type Mask = AvxMask;
        const N: usize = 4;
        #[inline(always)]
        fn splat(x: f64) -> Avx {
            Avx(unsafe { _mm256_set1_pd(x) })
        }
        #[inline(always)]
        fn load(a: &[f64; MAX_LANES]) -> Avx {
            // SAFETY: reads the 4 f64 of `a`.
            Avx(unsafe { _mm256_loadu_pd(a.as_ptr()) })
        }
        #[inline(always)]
        fn store(self, a: &mut [f64; MAX_LANES]) {
            // SAFETY: writes the 4 f64 of `a`.
            unsafe { _mm256_storeu_pd(a.as_mut_ptr(), self.0) }
        }
        #[inline(always)]
        fn lt(self, o: Avx) -> AvxMask {
            AvxMask(unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0) })
        }
        #[inline(always)]
        fn select(m: AvxMask, a: Avx, b: Avx) -> Avx {
            Avx(unsafe { _mm256_blendv_pd(b.0, a.0, m.0) })
        }
        #[inline(always)]
        fn sqrt(self) -> Avx {
            Avx(unsafe { _mm256_sqrt_pd(self.0) })
        }
        #[inline(always)]
        fn bits(m: AvxMask) -> u32 {
            (unsafe { _mm256_movemask_pd(m.0) }) as u32
        }
    }
}

/// Two lanes as plain arrays (targets without the x86-64 registers).
#[derive(Clone, Copy)]
pub struct Portable([f64; 2]);

macro_rules! portable_ops {
    ($($tr:ident $f:ident $op:tt),*) => {$(
        impl $tr for Portable {
            type Output = Portable;
            #[inline(always)]
            fn $f(self, o: Portable) -> Portable {
                Portable([self.0[0] $op o.0[0], self.0[1] $op o.0[1]])
            }
        }
    )*};
}
portable_ops!(Add add +, Sub sub -, Mul mul *, Div div /);
impl Neg for Portable {
    type Output = Portable;
    #[inline(always)]
    fn neg(self) -> Portable {
        Portable(self.0.map(|x| -x))
    }
}
/// A mask of [`Portable`].
#[derive(Clone, Copy)]
pub struct PortableMask([bool; 2]);
impl BitAnd for PortableMask {
    type Output = PortableMask;
    #[inline(always)]
    fn bitand(self, o: PortableMask) -> PortableMask {
        PortableMask([self.0[0] & o.0[0], self.0[1] & o.0[1]])
    }
}
impl Reg for Portable {
    type Mask = PortableMask;
    const N: usize = 2;
    #[inline(always)]
    fn splat(x: f64) -> Portable {
        Portable([x; 2])
    }
    #[inline(always)]
    fn load(a: &[f64; MAX_LANES]) -> Portable {
        Portable([a[0], a[1]])
    }
    #[inline(always)]
    fn store(self, a: &mut [f64; MAX_LANES]) {
        a[..2].copy_from_slice(&self.0);
    }
    #[inline(always)]
    fn lt(self, o: Portable) -> PortableMask {
        PortableMask([self.0[0] < o.0[0], self.0[1] < o.0[1]])
    }
    #[inline(always)]
    fn select(m: PortableMask, a: Portable, b: Portable) -> Portable {
        Portable([if m.0[0] { a.0[0] } else { b.0[0] }, if m.0[1] { a.0[1] } else { b.0[1] }])
    }
    #[inline(always)]
    fn sqrt(self) -> Portable {
        Portable(self.0.map(libm::sqrt))
    }
    #[inline(always)]
    fn bits(m: PortableMask) -> u32 {
        m.0[0] as u32 | (m.0[1] as u32) << 1
    }
}
