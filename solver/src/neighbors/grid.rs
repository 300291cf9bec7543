//! The uniform cell grid and the counting sort of particles by cell.

use crate::math::{Real, Vec3};
use rayon::prelude::*;

/// A uniform grid of cells at least one kernel support wide, row-major with x fastest.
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

/// The cells (at most 27) whose particles can be within one support of a point in a given cell.
#[derive(Clone, Copy, Debug)]
pub struct Stencil {
    cells: [u32; 27],
    len: usize,
}

impl Stencil {
    /// The cell indices, each at most once.
    #[inline(always)]
    pub fn cells(&self) -> &[u32] {
        &self.cells[..self.len]
    }
}

impl CellGrid {
    /// A grid over `[lo, hi]` with cells at least `support` wide. On a periodic axis `hi - lo`
    /// is the period.
    pub fn new(lo: Vec3, hi: Vec3, support: Real, periodic: [bool; 3]) -> Self {
        let mut dims = [1usize; 3];
        let mut inv_cell = Vec3::zeros();
        for a in 0..3 {
            let len = (hi[a] - lo[a]).max(support);
            let n = if periodic[a] {
                (len / support).floor().max(1.0) as usize
            } else {
                (len / support).ceil().max(1.0) as usize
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

    /// The neighbouring cells of cell `c`, including itself, each listed once even where a
    /// periodic axis has fewer than three cells.
    #[inline]
    pub fn stencil(&self, c: [usize; 3]) -> Stencil {
        let axis = |a: usize| -> ([usize; 3], usize) {
            let n = self.dims[a];
            let i = c[a];
            if self.periodic[a] {
                match n {
                    1 => ([0, 0, 0], 1),
                    2 => ([0, 1, 0], 2),
                    _ => ([(i + n - 1) % n, i, (i + 1) % n], 3),
                }
            } else {
                let lo = i.saturating_sub(1);
                let hi = (i + 1).min(n - 1);
                ([lo, lo + 1, lo + 2], hi - lo + 1)
            }
        };
        let (xs, nx) = axis(0);
        let (ys, ny) = axis(1);
        let (zs, nz) = axis(2);
        let mut s = Stencil {
            cells: [0; 27],
            len: 0,
        };
        for &z in &zs[..nz] {
            for &y in &ys[..ny] {
                for &x in &xs[..nx] {
                    s.cells[s.len] = self.index([x, y, z]) as u32;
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
        assert_eq!(g.dims(), [10, 10, 2]);
        let s = g.stencil([0, 5, 1]);
        assert_eq!(s.cells().len(), 2 * 3 * 2);
        let mut c = s.cells().to_vec();
        c.sort();
        c.dedup();
        assert_eq!(c.len(), s.cells().len());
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
