//! A neighbour list for one step, in compressed rows (CSR), for the implicit step's solves.
//!
//! The viscous and pressure solves apply their operators tens to hundreds of times a step on
//! the same positions. Scanning the cell stencil and evaluating the kernel each time would
//! repeat the same work: instead, once per step, each row lists its neighbours with
//!
//! - `index`: the neighbour's index in the cell-sorted arrays;
//! - `lap`: `x_ab . grad_a W_ab / (r^2 + 0.01 h^2)`, the Laplacian factor of the Morris
//!   viscous operator and of the pressure equation (1/m^5, negative);
//! - `grad`: `grad_a W_ab` (1/m^4), for the divergence and the consistent gradient;
//! - `w`: `W_ab` (1/m^3), for Shepard weights.
//!
//! The arrays are allocated once and reused. Each row has room for its length at the last
//! build plus [`SLACK`]: one pass over the stencils fills the rows in parallel (the rows split
//! recursively with their slices, no locks), and only when a row has outgrown its room (at the
//! first build, or after particles crowd) is the list laid out again and filled a second time.

use super::{StepContext, MIN_CHUNK};
use crate::lanes::{with_best_simd, Lanes};
use crate::math::{Real, Vec3};
use crate::neighbors::{for_each_neighbour_batch, Wrap};
use rayon::prelude::*;

/// Room for this many pairs more than a row held at the last build.
pub const SLACK: usize = 12;

/// Which factors a list keeps besides the neighbour index.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Factors {
    /// `lap` and `grad`.
    pub lap_grad: bool,
    /// `w`.
    pub w: bool,
}

/// One list of pairs, in rows.
#[derive(Default, Debug)]
pub struct PairList {
    /// Row `a` has room `start[a]..start[a + 1]` of the pair arrays.
    pub start: Vec<usize>,
    /// Row `a` holds `len[a]` pairs, from `start[a]`.
    pub len: Vec<u32>,
    /// Neighbour index of each pair.
    pub index: Vec<u32>,
    /// `x_ab . grad_a W_ab / (r^2 + 0.01 h^2)`, 1/m^5 (empty unless asked for).
    pub lap: Vec<Real>,
    /// `grad_a W_ab`, 1/m^4 (empty unless asked for).
    pub grad: Vec<Vec3>,
    /// `W_ab`, 1/m^3 (empty unless asked for).
    pub w: Vec<Real>,
    /// Pairs in the list.
    pairs: usize,
    /// Builds so far, and those that had to lay the rows out again.
    pub builds: (u64, u64),
}

/// The slices of one run of rows.
struct Rows<'a> {
    index: &'a mut [u32],
    lap: &'a mut [Real],
    grad: &'a mut [Vec3],
    w: &'a mut [Real],
}

/// Splits a slice that may be empty (a factor the list does not keep).
fn split_opt<T>(v: &mut [T], k: usize) -> (&mut [T], &mut [T]) {
    if v.is_empty() {
        (&mut [], &mut [])
    } else {
        v.split_at_mut(k)
    }
}

impl Rows<'_> {
    fn split_at(self, k: usize) -> (Self, Self) {
        let (i0, i1) = self.index.split_at_mut(k);
        let (l0, l1) = split_opt(self.lap, k);
        let (g0, g1) = split_opt(self.grad, k);
        let (w0, w1) = split_opt(self.w, k);
        (
            Rows {
                index: i0,
                lap: l0,
                grad: g0,
                w: w0,
            },
            Rows {
                index: i1,
                lap: l1,
                grad: g1,
                w: w1,
            },
        )
    }
}

impl PairList {
    /// A list of the given rows of neighbour indices, without factors: a hand-made list for
    /// tests.
    #[cfg(test)]
    pub fn of_rows(rows: &[&[u32]]) -> Self {
        let mut start = vec![0];
        for r in rows {
            start.push(start.last().unwrap() + r.len());
        }
        Self {
            start,
            len: rows.iter().map(|r| r.len() as u32).collect(),
            index: rows.iter().flat_map(|r| r.iter().copied()).collect(),
            pairs: rows.iter().map(|r| r.len()).sum(),
            ..Default::default()
        }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.len.len()
    }

    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.pairs
    }

    /// Room for pairs in the arrays: the length of a per-pair array over this list.
    pub fn room(&self) -> usize {
        self.start.last().copied().unwrap_or(0)
    }

    /// Whether the list holds no pair.
    pub fn is_empty(&self) -> bool {
        self.pairs == 0
    }

    /// The pair range of row `a`.
    #[inline(always)]
    pub fn row(&self, a: usize) -> std::ops::Range<usize> {
        self.start[a]..self.start[a] + self.len[a] as usize
    }

    /// Heap memory held, bytes.
    pub fn bytes(&self) -> usize {
        self.start.capacity() * std::mem::size_of::<usize>()
            + (self.len.capacity() + self.index.capacity()) * 4
            + (self.lap.capacity() + self.w.capacity()) * std::mem::size_of::<Real>()
            + self.grad.capacity() * std::mem::size_of::<Vec3>()
    }

    /// Lays the rows out with room for their lengths `len` plus [`SLACK`].
    fn lay_out(&mut self, factors: Factors) {
        let rows = self.len.len();
        self.start.resize(rows + 1, 0);
        self.start[0] = 0;
        for a in 0..rows {
            self.start[a + 1] = self.start[a] + self.len[a] as usize + SLACK;
        }
        let room = self.start[rows];
        self.index.resize(room, 0);
        let keep = |on: bool| if on { room } else { 0 };
        self.lap.resize(keep(factors.lap_grad), 0.0);
        self.grad.resize(keep(factors.lap_grad), Vec3::zeros());
        self.w.resize(keep(factors.w), 0.0);
    }

    /// Rebuilds the list: row `a` (of `rows`) from the particle at `centre(a)`, or empty where
    /// `active(a)` is false, against the cell-sorted `pos` (cell ranges `start`): every
    /// neighbour within the kernel support, in the order the stencil lists them, with the
    /// `factors` asked for.
    #[allow(clippy::too_many_arguments)]
    pub fn build<W: Wrap>(
        &mut self,
        ctx: &StepContext<'_, W>,
        rows: usize,
        centre: impl Fn(usize) -> Vec3 + Sync,
        active: impl Fn(usize) -> bool + Sync,
        start: &[u32],
        pos: &[Vec3],
        factors: Factors,
    ) {
        let r2max = ctx.support2();
        let k = ctx.kernel;
        let eta2 = 0.01 * k.h() * k.h();
        if self.len.len() != rows {
            self.len.clear();
            self.len.resize(rows, 0);
        }
        let fresh = self.index.is_empty() && rows > 0;
        self.lay_out(factors);
        // Fills a row's room; its length is the neighbours found, which may exceed the room.
        let fill_row = |a: usize, out: Rows<'_>| -> u32 {
            if !active(a) {
                return 0;
            }
            let xa = centre(a);
            let st = ctx.grid.stencil_around(&xa);
            let room = out.index.len();
            let mut j = 0;
            with_best_simd(
                #[inline(always)]
                |simd| {
                    for_each_neighbour_batch(
                        simd,
                        ctx.wrap,
                        &xa,
                        &st,
                        start,
                        pos,
                        r2max,
                        0,
                        #[inline(always)]
                        |batch| {
                            for (ib, d) in batch.lanes() {
                                let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                                let r = r2.sqrt();
                                let f = if factors.lap_grad {
                                    k.dw_over_r_lanes(r)
                                } else {
                                    Lanes::splat(0.0)
                                };
                                let wk = if factors.w {
                                    k.w_lanes(r)
                                } else {
                                    Lanes::splat(0.0)
                                };
                                for (l, &b) in ib.iter().enumerate() {
                                    // Padding sits at twice the support.
                                    if r2.0[l] >= r2max {
                                        continue;
                                    }
                                    if j < room {
                                        out.index[j] = b as u32;
                                        if factors.lap_grad {
                                            let fl = f.0[l];
                                            out.lap[j] = r2.0[l] * fl / (r2.0[l] + eta2);
                                            out.grad[j] =
                                                Vec3::new(d[0].0[l], d[1].0[l], d[2].0[l]) * fl;
                                        }
                                        if factors.w {
                                            out.w[j] = wk.0[l];
                                        }
                                    }
                                    j += 1;
                                }
                            }
                        },
                    )
                },
            );
            j as u32
        };
        let fill_all = |list: &mut PairList| -> bool {
            let PairList {
                start: row_start,
                len,
                index,
                lap,
                grad,
                w,
                ..
            } = list;
            let out = Rows {
                index,
                lap,
                grad,
                w,
            };
            fill(row_start, len, 0, rows, out, &fill_row);
            // Whether every row fitted its room.
            len.par_iter()
                .enumerate()
                .with_min_len(4096)
                .all(|(a, &l)| l as usize <= row_start[a + 1] - row_start[a])
        };
        self.builds.0 += 1;
        if !fill_all(self) {
            if !fresh {
                self.builds.1 += 1;
            }
            self.lay_out(factors);
            let fitted = fill_all(self);
            debug_assert!(fitted, "the second fill has room for every row");
        }
        self.pairs = self.len.iter().map(|&l| l as usize).sum();
    }
}

/// Fills rows `lo..hi` (their room in `out`, their lengths in `len`), splitting in halves in
/// parallel.
fn fill(
    start: &[usize],
    len: &mut [u32],
    lo: usize,
    hi: usize,
    out: Rows<'_>,
    fill_row: &(impl Fn(usize, Rows<'_>) -> u32 + Sync),
) {
    if hi - lo <= MIN_CHUNK {
        let mut rest = out;
        for a in lo..hi {
            let (row, tail) = rest.split_at(start[a + 1] - start[a]);
            len[a - lo] = fill_row(a, row);
            rest = tail;
        }
        return;
    }
    let mid = lo + (hi - lo) / 2;
    let (left, right) = out.split_at(start[mid] - start[lo]);
    let (len_l, len_r) = len.split_at_mut(mid - lo);
    rayon::join(
        || fill(start, len_l, lo, mid, left, fill_row),
        || fill(start, len_r, mid, hi, right, fill_row),
    );
}

/// Calls `f(a, slice)` with each row's room of a per-pair array `data` (rows by `start`), in
/// parallel: the rows split recursively with the slices, no locks.
pub fn for_each_row_mut<T: Send>(
    start: &[usize],
    data: &mut [T],
    f: &(impl Fn(usize, &mut [T]) + Sync),
) {
    fn go<T: Send>(
        start: &[usize],
        lo: usize,
        hi: usize,
        data: &mut [T],
        f: &(impl Fn(usize, &mut [T]) + Sync),
    ) {
        if hi - lo <= MIN_CHUNK {
            let mut rest = data;
            for a in lo..hi {
                let (row, tail) = rest.split_at_mut(start[a + 1] - start[a]);
                f(a, row);
                rest = tail;
            }
            return;
        }
        let mid = lo + (hi - lo) / 2;
        let (left, right) = data.split_at_mut(start[mid] - start[lo]);
        rayon::join(
            || go(start, lo, mid, left, f),
            || go(start, mid, hi, right, f),
        );
    }
    let rows = start.len().saturating_sub(1);
    go(start, 0, rows, data, f);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::passes::testing::{rnd_vec, Cloud};

    /// Every pair within the support, each once per row, with its factors, against brute force
    /// over a disordered cloud (rows 0..n of the cloud itself, every fifth row inactive).
    #[test]
    fn rows_hold_every_neighbour_with_its_factors() {
        let mut seed = 5;
        let pos: Vec<Vec3> = (0..1200).map(|_| rnd_vec(&mut seed) * 7.0).collect();
        let cloud = Cloud::new(pos, 3.0);
        let ctx = cloud.context(1.0);
        let k = ctx.kernel;
        let n = cloud.pos.len();
        let mut list = PairList::default();
        let all = Factors {
            lap_grad: true,
            w: true,
        };
        // Built twice: the second build reuses the first's layout.
        for _ in 0..2 {
            list.build(
                &ctx,
                n,
                |a| cloud.pos[a],
                |a| a % 5 != 0,
                &cloud.cells.start,
                &cloud.pos,
                all,
            );
        }
        assert_eq!(list.builds, (2, 0));
        let mut pairs = 0;
        for a in 0..n {
            let mut want: Vec<(u32, Real, Vec3, Real)> = Vec::new();
            if a % 5 != 0 {
                for b in 0..n {
                    let d = cloud.pos[a] - cloud.pos[b];
                    let r2 = d.norm_squared();
                    if r2 > 0.0 && r2 < 9.0 {
                        let f = k.dw_over_r(r2.sqrt());
                        want.push((b as u32, r2 * f / (r2 + 0.01), d * f, k.w(r2.sqrt())));
                    }
                }
            }
            let mut got: Vec<(u32, Real, Vec3, Real)> = list
                .row(a)
                .map(|p| (list.index[p], list.lap[p], list.grad[p], list.w[p]))
                .collect();
            got.sort_by_key(|g| g.0);
            assert_eq!(got.len(), want.len(), "row {a}");
            for (g, w) in got.iter().zip(&want) {
                assert_eq!(g.0, w.0);
                assert!((g.1 - w.1).abs() <= 1e-12 * w.1.abs().max(1e-12));
                assert!((g.2 - w.2).norm() <= 1e-12 * w.2.norm().max(1e-12));
                assert!((g.3 - w.3).abs() <= 1e-12 * w.3.abs().max(1e-12));
            }
            pairs += got.len();
        }
        println!(
            "neighbour list: {pairs} pairs in {n} rows match brute force; room for {}",
            list.room()
        );
        assert!(pairs > 50_000 && pairs == list.len());
    }
}
