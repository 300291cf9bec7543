//! The uniform cell grid and the counting sort of particles by cell.

use crate::math::{Real, Vec3};
use rayon::prelude::*;

/// Cells per kernel support: a cell is at least `support / REACH` wide, and the stencil reaches
/// `REACH` cells each way. With REACH = 1 the 27 candidate cells hold 27/4.19 = 6.4 times the
/// particles inside the support sphere; with 2, (5/2)^3 = 15.6 supports cubed, 3.7 times: 42 %
/// fewer distance tests per pair found, and the 25 rows of 5 cells are each one contiguous run
/// of the cell-sorted particles.
pub const REACH: usize = 2;

/// Rows in a stencil: (2 REACH + 1)^2, twice over for a wrapped periodic x axis.
const MAX_ROWS: usize = 2 * (2 * REACH + 1) * (2 * REACH + 1);

/// A uniform grid of cells at least `support / REACH` wide, row-major with x fastest.
///
/// On a periodic axis the grid spans exactly one period with a whole number of cells. Points
/// outside the grid on a non-periodic axis are clamped into the edge cells: clamping never moves
/// two points further apart in cell index, so neighbours are still found.
#[derive(Clone, Debug)]
pub struct CellGrid {
    lo: Vec3,
    inv_cell: Vec3,
    dims: [usize; 3],
    periodic: [bool; 3],
}

/// The cells whose particles can be within one support of a point in a given cell, as runs of
/// consecutive cell indices (rows along x): `first..end`, each cell in at most one run.
#[derive(Clone, Copy, Debug)]
pub struct Stencil {
    rows: [(u32, u32); MAX_ROWS],
    len: usize,
}

impl Stencil {
    /// The runs of cells `first..end`; the particles of a run are contiguous in a cell-sorted
    /// array, from `start[first]` to `start[end]`.
    #[inline(always)]
    pub fn rows(&self) -> &[(u32, u32)] {
        &self.rows[..self.len]
    }

    /// Every cell of the stencil, once.
    pub fn cells(&self) -> impl Iterator<Item = u32> + '_ {
        self.rows().iter().flat_map(|&(a, b)| a..b)
    }
}

impl CellGrid {
    /// A grid over `[lo, hi]` with cells at least `support / REACH` wide, for neighbours
    /// within `support`. On a periodic axis `hi - lo` is the period.
    pub fn new(lo: Vec3, hi: Vec3, support: Real, periodic: [bool; 3]) -> Self {
        let mut dims = [1usize; 3];
        let mut inv_cell = Vec3::zeros();
        let cell = support / REACH as Real;
        for a in 0..3 {
            let len = (hi[a] - lo[a]).max(cell);
            let n = if periodic[a] {
                (len / cell).floor().max(1.0) as usize
            } else {
                (len / cell).ceil().max(1.0) as usize
            };
            dims[a] = n;
            inv_cell[a] = n as Real / len;
        }
        Self {
            lo,
            inv_cell,
            dims,
            periodic,
        }
    }

    /// Number of cells along each axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Total number of cells.
    pub fn n_cells(&self) -> usize {
        self.dims.iter().product()
    }

    /// Integer cell coordinates of a point (clamped into the grid).
    #[inline(always)]
    pub fn coords(&self, p: &Vec3) -> [usize; 3] {
        std::array::from_fn(|a| {
            let c = ((p[a] - self.lo[a]) * self.inv_cell[a]).floor();
            (c.max(0.0) as usize).min(self.dims[a] - 1)
        })
    }

    /// Linear index of a cell.
    #[inline(always)]
    pub fn index(&self, c: [usize; 3]) -> usize {
        c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])
    }

    /// Linear cell index of a point.
    #[inline(always)]
    pub fn cell_of(&self, p: &Vec3) -> usize {
        self.index(self.coords(p))
    }

    /// The neighbouring cells of cell `c` (`REACH` each way), including itself, each listed
    /// once even where a periodic axis has fewer than `2 REACH + 1` cells.
    #[inline]
    pub fn stencil(&self, c: [usize; 3]) -> Stencil {
        const W: usize = 2 * REACH + 1;
        // The distinct cell coordinates along axis `a`, in increasing order where unwrapped.
        let axis = |a: usize| -> ([usize; W], usize) {
            let (n, i) = (self.dims[a], c[a]);
            let mut out = [0; W];
            if self.periodic[a] && n > W {
                for (d, o) in out.iter_mut().enumerate() {
                    *o = (i + n + d - REACH) % n;
                }
                (out, W)
            } else if self.periodic[a] {
                for (d, o) in out.iter_mut().enumerate().take(n) {
                    *o = d;
                }
                (out, n)
            } else {
                let lo = i.saturating_sub(REACH);
                let hi = (i + REACH).min(n - 1);
                for (d, o) in out.iter_mut().enumerate().take(hi - lo + 1) {
                    *o = lo + d;
                }
                (out, hi - lo + 1)
            }
        };
        // Runs of consecutive x cells.
        let (xs, nx) = axis(0);
        let mut runs = [(0usize, 0usize); 2];
        let mut n_runs = 0;
        for &x in &xs[..nx] {
            if n_runs > 0 && runs[n_runs - 1].1 == x {
                runs[n_runs - 1].1 = x + 1;
            } else {
                // The first run, or a wrapped axis restarting at 0.
                runs[n_runs] = (x, x + 1);
                n_runs += 1;
            }
        }
        let (ys, ny) = axis(1);
        let (zs, nz) = axis(2);
        let mut s = Stencil {
            rows: [(0, 0); MAX_ROWS],
            len: 0,
        };
        for &z in &zs[..nz] {
            for &y in &ys[..ny] {
                for &(x0, x1) in &runs[..n_runs] {
                    let first = self.index([x0, y, z]) as u32;
                    s.rows[s.len] = (first, first + (x1 - x0) as u32);
                    s.len += 1;
                }
            }
        }
        s
    }
}

/// Where each cell's particles start in a cell-sorted particle array.
#[derive(Clone, Debug, Default)]
pub struct CellList {
    /// `start[c]..start[c + 1]` are the particles of cell `c`.
    pub start: Vec<u32>,
    keys: Vec<u32>,
    cursor: Vec<u32>,
    perm: Vec<u32>,
}

impl CellList {
    /// Heap memory held, bytes.
    pub fn bytes(&self) -> usize {
        4 * (self.start.capacity()
            + self.keys.capacity()
            + self.cursor.capacity()
            + self.perm.capacity())
    }

    /// Bins `pos` into `grid` by a stable counting sort. Returns the permutation that sorts the
    /// particles by cell (new index i takes old index `perm[i]`), or `None` when they already
    /// are in cell order, as they mostly are from one step to the next.
    ///
    /// After a `Some`, the caller must reorder its arrays by the permutation: `start` describes
    /// the sorted order. Scratch space is kept between calls, so a step allocates nothing.
    pub fn sort(&mut self, grid: &CellGrid, pos: &[Vec3]) -> Option<&[u32]> {
        let n_cells = grid.n_cells();
        self.keys.resize(pos.len(), 0);
        self.keys
            .par_iter_mut()
            .zip(pos.par_iter())
            .with_min_len(4096)
            .for_each(|(k, p)| *k = grid.cell_of(p) as u32);
        self.start.clear();
        self.start.resize(n_cells + 1, 0);
        for &k in &self.keys {
            self.start[k as usize + 1] += 1;
        }
        for c in 0..n_cells {
            self.start[c + 1] += self.start[c];
        }
        if self.keys.windows(2).all(|w| w[0] <= w[1]) {
            return None;
        }
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.start[..n_cells]);
        self.perm.resize(pos.len(), 0);
        for (i, &k) in self.keys.iter().enumerate() {
            let slot = &mut self.cursor[k as usize];
            self.perm[*slot as usize] = i as u32;
            *slot += 1;
        }
        Some(&self.perm)
    }

    /// The permutation of the last [`Self::sort`] that returned one.
    pub fn permutation(&self) -> &[u32] {
        &self.perm
    }
}

/// Reorders `v` by `perm` through the scratch buffer `tmp` (no allocation once `tmp` has grown).
pub fn permute<T: Copy + Send + Sync>(v: &mut Vec<T>, perm: &[u32], tmp: &mut Vec<T>) {
    tmp.clear();
    tmp.par_extend(perm.par_iter().with_min_len(4096).map(|&i| v[i as usize]));
    std::mem::swap(v, tmp);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stencil_has_no_duplicates_on_short_periodic_axes() {
        let g = CellGrid::new(
            Vec3::zeros(),
            Vec3::new(10.0, 10.0, 2.5),
            1.0,
            [false, false, true],
        );
        // Cells of support / REACH = 0.5: z has 5 cells, exactly the stencil's width.
        assert_eq!(g.dims(), [20, 20, 5]);
        let s = g.stencil([0, 5, 1]);
        let mut c: Vec<u32> = s.cells().collect();
        assert_eq!(c.len(), 3 * 5 * 5);
        c.sort();
        c.dedup();
        assert_eq!(c.len(), 3 * 5 * 5);
    }

    #[test]
    fn counting_sort_orders_by_cell() {
        let g = CellGrid::new(Vec3::zeros(), Vec3::new(4.0, 4.0, 4.0), 1.0, [false; 3]);
        let pos: Vec<Vec3> = (0..200)
            .map(|i| {
                let f = i as Real;
                Vec3::new((f * 0.37) % 4.0, (f * 0.71) % 4.0, (f * 0.13) % 4.0)
            })
            .collect();
        let mut cl = CellList::default();
        let perm = cl.sort(&g, &pos).expect("unsorted input").to_vec();
        let sorted: Vec<Vec3> = perm.iter().map(|&i| pos[i as usize]).collect();
        for c in 0..g.n_cells() {
            for p in &sorted[cl.start[c] as usize..cl.start[c + 1] as usize] {
                assert_eq!(g.cell_of(p), c);
            }
        }
        assert!(
            cl.sort(&g, &sorted).is_none(),
            "sorted input needs no permutation"
        );
    }
}
