//! Four [`Real`]s in SIMD lanes, for the pair loops that run four neighbours at a time.
//!
//! A plain array with element-wise operations, written so that LLVM's vectoriser turns each
//! into one vector instruction for whatever the enclosing function is compiled for: two SSE2
//! registers on the baseline x86-64 target, one AVX register inside a function compiled with
//! `#[target_feature(enable = "avx2,fma")]` (see [`with_best_simd`]). A SIMD crate (`wide`,
//! which this replaced) picks its instructions when the crate is compiled, so a portable binary
//! could not use AVX where the machine has it.

use crate::math::{Real, Vec3};
use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Sub, SubAssign};

/// Lanes in [`Lanes`].
pub const LANES: usize = 4;

/// Four [`Real`]s, one pair of particles per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct Lanes(pub [Real; LANES]);

/// Which lanes passed a comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mask([bool; LANES]);

impl Lanes {
    /// The same value in every lane.
    #[inline(always)]
    pub fn splat(x: Real) -> Self {
        Self([x; LANES])
    }

    /// One value per lane.
    #[inline(always)]
    pub fn new(x: [Real; LANES]) -> Self {
        Self(x)
    }

    #[inline(always)]
    fn map(self, f: impl Fn(Real) -> Real) -> Self {
        Self(self.0.map(f))
    }

    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(Real, Real) -> Real) -> Self {
        Self(std::array::from_fn(|l| f(self.0[l], o.0[l])))
    }

    /// Square root per lane.
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        self.map(Real::sqrt)
    }

    /// The larger of the two per lane (either one where a lane is NaN: one `maxpd`).
    #[inline(always)]
    pub fn fast_max(self, o: Self) -> Self {
        self.zip(o, |a, b| if a > b { a } else { b })
    }

    /// The smaller of the two per lane (either one where a lane is NaN: one `minpd`).
    #[inline(always)]
    pub fn fast_min(self, o: Self) -> Self {
        self.zip(o, |a, b| if a < b { a } else { b })
    }

    /// The lanes where `self < o`.
    #[inline(always)]
    pub fn cmp_lt(self, o: Self) -> Mask {
        Mask(std::array::from_fn(|l| self.0[l] < o.0[l]))
    }

    /// The sum of the lanes, in the order ((0 + 1) + (2 + 3)).
    #[inline(always)]
    pub fn reduce_add(self) -> Real {
        let [a, b, c, d] = self.0;
        (a + b) + (c + d)
    }
}

impl Mask {
    /// `then` in the lanes of the mask, `otherwise` in the others.
    #[inline(always)]
    pub fn blend(self, then: Lanes, otherwise: Lanes) -> Lanes {
        Lanes(std::array::from_fn(|l| {
            if self.0[l] {
                then.0[l]
            } else {
                otherwise.0[l]
            }
        }))
    }
}

macro_rules! lane_op {
    ($trait:ident, $f:ident, $assign:ident, $fa:ident, $op:tt) => {
        impl $trait for Lanes {
            type Output = Lanes;
            #[inline(always)]
            fn $f(self, o: Lanes) -> Lanes {
                self.zip(o, |a, b| a $op b)
            }
        }
        impl $assign for Lanes {
            #[inline(always)]
            fn $fa(&mut self, o: Lanes) {
                *self = *self $op o;
            }
        }
    };
}
lane_op!(Add, add, AddAssign, add_assign, +);
lane_op!(Sub, sub, SubAssign, sub_assign, -);
lane_op!(Mul, mul, MulAssign, mul_assign, *);
lane_op!(Div, div, DivAssign, div_assign, /);

/// `value(b)` for each of [`LANES`] indices `b`, one per lane.
#[inline(always)]
pub fn gather(ib: &[usize; LANES], value: impl Fn(usize) -> Real) -> Lanes {
    Lanes::new(std::array::from_fn(|l| value(ib[l])))
}

/// The vectors `v[b]` of [`LANES`] indices `b` in lanes, one array of lanes per axis.
#[inline(always)]
pub fn gather_vec(ib: &[usize; LANES], v: &[Vec3]) -> [Lanes; 3] {
    [0, 1, 2].map(|c| gather(ib, |b| v[b][c]))
}

/// Which SIMD instructions the code being compiled may use, handed by [`with_best_simd`] to
/// its function as a constant, so that code written for AVX2 (the neighbour scan's
/// compaction) is compiled, and runs, only inside the AVX2 copy.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Simd {
    avx2: bool,
}

impl Simd {
    /// The baseline target's instructions only (SSE2 on x86-64).
    pub const BASELINE: Simd = Simd { avx2: false };

    /// Whether AVX2 and FMA may be used.
    #[inline(always)]
    pub fn avx2(self) -> bool {
        self.avx2
    }
}

/// Runs `f` compiled for the best SIMD instructions this machine has: inside a function with
/// AVX2 and FMA enabled where the CPU has them (checked once, then cached by `std`), else for
/// the baseline target; `f` is told which. `f` must be `#[inline(always)]` all the way down to
/// its pair loop (closures too), so that the loop is compiled into the enabled function. Called
/// once per particle, never per pair.
#[inline(always)]
pub fn with_best_simd<R>(f: impl FnOnce(Simd) -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2,fma")]
        unsafe fn avx2<R>(f: impl FnOnce(Simd) -> R) -> R {
            f(Simd { avx2: true })
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has the features the function is compiled for (checked above).
            return unsafe { avx2(f) };
        }
    }
    f(Simd::BASELINE)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_act_lane_by_lane() {
        let a = Lanes::new([1.0, -2.0, 9.0, 0.25]);
        let b = Lanes::splat(2.0);
        assert_eq!((a + b).0, [3.0, 0.0, 11.0, 2.25]);
        assert_eq!((a - b).0, [-1.0, -4.0, 7.0, -1.75]);
        assert_eq!((a * b).0, [2.0, -4.0, 18.0, 0.5]);
        assert_eq!((a / b).0, [0.5, -1.0, 4.5, 0.125]);
        assert_eq!(a.fast_max(b).0, [2.0, 2.0, 9.0, 2.0]);
        assert_eq!(a.fast_min(b).0, [1.0, -2.0, 2.0, 0.25]);
        assert_eq!(
            Lanes::new([4.0, 9.0, 0.0, 1.0]).sqrt().0,
            [2.0, 3.0, 0.0, 1.0]
        );
        assert_eq!(a.cmp_lt(b).blend(a, b).0, [1.0, -2.0, 2.0, 0.25]);
        assert_eq!(a.reduce_add(), 8.25);
        assert_eq!(with_best_simd(|_| (a * a).reduce_add()), 86.0625);
    }
}
