//! The pair loop over a particle's neighbours, and periodic minimum-image displacement.

use super::Stencil;
use crate::math::{Real, Vec3};

/// How a pair displacement `x_a - x_b` is wrapped: chosen per scene, resolved at compile time
/// so that a scene without periodic axes pays nothing for them.
pub trait Wrap: Copy + Send + Sync {
    /// The displacement to use for the pair.
    fn apply(&self, d: Vec3) -> Vec3;
}

/// No periodic axis: the displacement as it is.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoWrap;

impl Wrap for NoWrap {
    #[inline(always)]
    fn apply(&self, d: Vec3) -> Vec3 {
        d
    }
}

/// Minimum-image displacement on the periodic axes. The period must be at least two kernel
/// supports, so that a pair interacts through at most one image.
#[derive(Clone, Copy, Debug)]
pub struct MinImage {
    period: Vec3,
    half: Vec3,
}

impl MinImage {
    /// Periods per axis, m; zero for a non-periodic axis.
    pub fn new(period: Vec3) -> Self {
        let half = period.map(|p| if p > 0.0 { 0.5 * p } else { Real::INFINITY });
        Self { period, half }
    }
}

impl Wrap for MinImage {
    #[inline(always)]
    fn apply(&self, mut d: Vec3) -> Vec3 {
        for a in 0..3 {
            if d[a] > self.half[a] {
                d[a] -= self.period[a];
            } else if d[a] < -self.half[a] {
                d[a] += self.period[a];
            }
        }
        d
    }
}

/// Calls `f(b, x_ab, r^2)` for every particle `b` of the cell-sorted `pos` (cell ranges in
/// `start`) within `sqrt(r2max)` of `xa`, excluding coincident points (r = 0, the particle itself).
#[inline(always)]
pub fn for_each_neighbour<W: Wrap, F: FnMut(usize, Vec3, Real)>(
    wrap: W,
    xa: &Vec3,
    stencil: &Stencil,
    start: &[u32],
    pos: &[Vec3],
    r2max: Real,
    mut f: F,
) {
    for &(first, end) in stencil.rows() {
        let s = start[first as usize] as usize;
        let e = start[end as usize] as usize;
        for (b, xb) in pos[s..e].iter().enumerate() {
            let d = wrap.apply(xa - xb);
            let r2 = d.norm_squared();
            if r2 < r2max && r2 > 0.0 {
                f(s + b, d, r2);
            }
        }
    }
}
