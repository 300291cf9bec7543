//! The pair loop over a particle's neighbours, and periodic minimum-image displacement.

use super::Stencil;
use crate::lanes::{Lanes, Simd, LANES};
use crate::math::{Real, Vec3};

/// How a pair displacement `x_a - x_b` is wrapped: chosen per scene, resolved at compile time
/// so that a scene without periodic axes pays nothing for them.
pub trait Wrap: Copy + Send + Sync {
    /// Whether `apply` returns its argument (no periodic axis): the SIMD scan handles only this.
    const IDENTITY: bool = false;

    /// The displacement to use for the pair.
    fn apply(&self, d: Vec3) -> Vec3;
}

/// No periodic axis: the displacement as it is.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoWrap;

impl Wrap for NoWrap {
    const IDENTITY: bool = true;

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

/// Candidates held in a [`NeighbourBatch`]: a cell-sorted row of the stencil holds about 20
/// candidates at h = dx, the whole stencil about 300 for 110 neighbours.
pub const BATCH: usize = 96;

/// Slots in a batch: [`BATCH`] and the slack of the SIMD scan's last store of four.
const SLOTS: usize = BATCH + LANES - 1;

/// Neighbours of one particle, a batch at a time: indices and displacements `x_a - x_b`,
/// padded to a whole number of [`LANES`].
pub struct NeighbourBatch {
    /// Index of each neighbour in the cell-sorted arrays (with slack for the SIMD scan's
    /// stores of four).
    index: [u32; SLOTS],
    /// Its displacement `x_a - x_b`, one array per axis (x, y, z), m.
    disp: [[Real; SLOTS]; 3],
    /// Neighbours in the batch rounded up to whole lanes: the slots past the neighbours hold
    /// the padding.
    padded: usize,
}

impl NeighbourBatch {
    /// The batch [`LANES`] neighbours at a time: their indices and displacements in lanes.
    #[inline(always)]
    pub fn lanes(&self) -> impl Iterator<Item = ([usize; LANES], [Lanes; 3])> + '_ {
        (0..self.padded).step_by(LANES).map(|k| {
            let ib = std::array::from_fn(|l| self.index[k + l] as usize);
            let d = [0, 1, 2].map(|c| Lanes::new(std::array::from_fn(|l| self.disp[c][k + l])));
            (ib, d)
        })
    }
}

/// Calls `f` on batches holding every particle `b` of the cell-sorted `pos` within
/// `sqrt(r2max)` of `xa` (excluding r = 0), for pair loops that run over several neighbours at
/// once. Each batch is padded to a whole number of [`LANES`] with particle `pad` (a valid index)
/// at twice the support, where the kernel and its gradient vanish exactly, so padded slots add
/// nothing to a kernel-weighted sum.
///
/// The scan writes each candidate and advances by whether it is a neighbour: no branch on the
/// distance test (about one candidate in three passes it, at random: a branch the predictor
/// cannot learn). Storing only the index and recomputing the displacement in the pair loop
/// measured 5-10 % slower. Where `simd` allows AVX2 and no axis is periodic, the scan takes
/// four candidates at a time ([`super::avx2`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn for_each_neighbour_batch<W: Wrap, F: FnMut(&NeighbourBatch)>(
    simd: Simd,
    wrap: W,
    xa: &Vec3,
    stencil: &Stencil,
    start: &[u32],
    pos: &[Vec3],
    r2max: Real,
    pad: u32,
    mut f: F,
) {
    let far = 2.0 * r2max.sqrt();
    let mut batch = NeighbourBatch {
        index: [pad; SLOTS],
        disp: [[far; SLOTS], [0.0; SLOTS], [0.0; SLOTS]],
        padded: 0,
    };
    // Pads the first `n` slots to whole lanes and hands the batch to `f`.
    macro_rules! flush {
        ($n:expr) => {{
            let n = $n;
            batch.padded = n.div_ceil(LANES) * LANES;
            for k in n..batch.padded {
                batch.index[k] = pad;
                batch.disp[0][k] = far;
                batch.disp[1][k] = 0.0;
                batch.disp[2][k] = 0.0;
            }
            f(&batch);
        }};
    }
    #[cfg(not(all(target_arch = "x86_64", not(feature = "f32"))))]
    let _ = simd;
    let mut n = 0;
    for &(first, end) in stencil.rows() {
        let mut s = start[first as usize] as usize;
        let e = start[end as usize] as usize;
        while s < e {
            if n + (e - s) > BATCH && n > 0 {
                flush!(n);
                n = 0;
            }
            let take = (e - s).min(BATCH - n);
            #[allow(unused_mut)]
            let mut scanned = 0;
            #[cfg(all(target_arch = "x86_64", not(feature = "f32")))]
            if simd.avx2() && W::IDENTITY {
                let (index, disp) = (&mut batch.index, &mut batch.disp);
                // SAFETY: `simd` says this runs in the AVX2 copy; n + take <= BATCH.
                (n, scanned) =
                    unsafe { super::avx2::scan(xa, pos, s, take, r2max, index, disp, n) };
            }
            for (j, xb) in pos[s + scanned..s + take].iter().enumerate() {
                let j = j + scanned;
                let d = wrap.apply(xa - xb);
                let r2 = d.norm_squared();
                batch.index[n] = (s + j) as u32;
                batch.disp[0][n] = d.x;
                batch.disp[1][n] = d.y;
                batch.disp[2][n] = d.z;
                n += (r2 < r2max && r2 > 0.0) as usize;
            }
            s += take;
        }
    }
    if n > 0 {
        flush!(n);
    }
}
