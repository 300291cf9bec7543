//! The uniform cell grid and the counting sort of particles by cell.

use crate::math::{Real, Vec3};
use rayon::prelude::*;

/// Cells per kernel support: a cell is at least `support / REACH` wide, and the stencil reaches
/// `REACH` cells each way. With REACH = 1 the 27 candidate cells hold 27/4.19 = 6.4 times the
/// particles inside the support sphere; with 2, (5/2)^3 = 15.6 supports cubed, 3.7 times: 42 %
/// fewer distance tests per pair found, and the 25 rows of 5 cells are each one contiguous run
/// of the cell-sorted particles.
pub const REACH: usize = 2;

/// Cells of a stencil along one axis.
const AXIS_CELLS: usize = 2 * REACH + 1;

/// Rows of a stencil on an unwrapped grid.
const ROWS: usize = AXIS_CELLS * AXIS_CELLS;

/// Sub-slabs per cell across y and z for the reach table of [`CellGrid::stencil_around`].
const SUB: usize = 4;

/// Rows in a stencil: (2 REACH + 1)^2, twice over for a wrapped periodic x axis.
const MAX_ROWS: usize = 2 * ROWS;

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
    /// Reach of each stencil row from each sub-slab of a cell ([`reach_table`]); empty on a
    /// grid with a periodic axis (not trimmed).
    reach2: Vec<Real>,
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
            // A periodic axis holds a whole number of cells, at least `cell` wide; a bounded
            // one cells of exactly `cell`, its last cell reaching past `hi` (cells narrower
            // than support / REACH would let a stencil miss neighbours near the support).
            if periodic[a] {
                let n = (len / cell).floor().max(1.0) as usize;
                dims[a] = n;
                inv_cell[a] = n as Real / len;
            } else {
                dims[a] = (len / cell).ceil().max(1.0) as usize;
                inv_cell[a] = 1.0 / cell;
            }
        }
        Self {
            lo,
            inv_cell,
            dims,
            periodic,
            reach2: if periodic.iter().any(|&p| p) {
                Vec::new()
            } else {
                reach_table(cell, support * support)
            },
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
        // Truncating a non-negative value is its floor (and needs no call into libm).
        std::array::from_fn(|a| {
            let c = (p[a] - self.lo[a]) * self.inv_cell[a];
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
        const W: usize = AXIS_CELLS;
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

    /// The stencil of the cell holding `p`, trimmed to the sphere of the grid's support around
    /// `p`: a row (y, z) is dropped, and the x cells at its ends are, when they lie beyond the
    /// support from `p`. The cell stencil's 25 rows of 5 cells hold 3.7 times the particles
    /// of the support sphere; trimmed, 2.8 times (25 % fewer distance tests). Each row's reach
    /// is looked up for the quarter of the cell p sits in across y and z, so the trimming costs
    /// a few compares per row; in x it uses p itself. Every particle within the support is
    /// still listed. Points outside the grid and grids with a periodic axis get the whole
    /// [`Self::stencil`].
    #[inline]
    pub fn stencil_around(&self, p: &Vec3) -> Stencil {
        let f = (p - self.lo).component_mul(&self.inv_cell);
        let inside = (0..3).all(|a| f[a] >= 0.0 && f[a] < self.dims[a] as Real);
        if self.reach2.is_empty() || !inside {
            return self.stencil(self.coords(p));
        }
        let c: [usize; 3] = std::array::from_fn(|a| f[a] as usize);
        let frac = |a: usize| f[a] - c[a] as Real;
        let sub = |a: usize| ((frac(a) * SUB as Real) as usize).min(SUB - 1);
        let reach2 = &self.reach2[(sub(2) * SUB + sub(1)) * ROWS..][..ROWS];
        // Squared x distances from p to the cells 2 and 1 below its own and 1 and 2 above,
        // shortened by a millionth of a cell against round-off.
        let w = 1.0 / self.inv_cell[0];
        let fx = frac(0);
        let gx = [fx + 1.0, fx, 1.0 - fx, 2.0 - fx].map(|g| {
            let g = (g - 1e-6).max(0.0) * w;
            g * g
        });
        let (nx, ny, nz) = (self.dims[0], self.dims[1], self.dims[2]);
        let mut s = Stencil {
            rows: [(0, 0); MAX_ROWS],
            len: 0,
        };
        let mut row = 0;
        for dz in 0..AXIS_CELLS {
            let z = (c[2] + dz).wrapping_sub(REACH);
            for dy in 0..AXIS_CELLS {
                let y = (c[1] + dy).wrapping_sub(REACH);
                let r2 = reach2[row];
                row += 1;
                if y >= ny || z >= nz {
                    continue;
                }
                // Branch-free: end cells out of reach trimmed, the row kept while r2 > 0.
                let left =
                    (c[0] + (gx[0] >= r2) as usize + (gx[1] >= r2) as usize).saturating_sub(REACH);
                let right =
                    (c[0] + REACH - (gx[3] >= r2) as usize - (gx[2] >= r2) as usize).min(nx - 1);
                let base = self.index([0, y, z]);
                s.rows[s.len] = ((base + left) as u32, (base + right + 1) as u32);
                s.len += (r2 > 0.0) as usize;
            }
        }
        s
    }
}

/// For [`CellGrid::stencil_around`]: the support squared less the squared y-z distance from
/// each of `SUB x SUB` sub-slabs of a cell to each stencil row (negative: out of reach),
/// row-major over (dz, dy), sub-slab index `sz * SUB + sy`.
fn reach_table(cell: Real, support2: Real) -> Vec<Real> {
    let gap = |s: usize, d: usize| -> Real {
        let (lo, hi) = (s as Real / SUB as Real, (s + 1) as Real / SUB as Real);
        let d = d as Real - REACH as Real;
        let g = (d - hi).max(lo - (d + 1.0)).max(0.0);
        (g - 1e-6).max(0.0) * cell
    };
    let mut t = Vec::with_capacity(SUB * SUB * ROWS);
    for sz in 0..SUB {
        for sy in 0..SUB {
            for dz in 0..AXIS_CELLS {
                for dy in 0..AXIS_CELLS {
                    let (gy, gz) = (gap(sy, dy), gap(sz, dz));
                    t.push(support2 - gy * gy - gz * gz);
                }
            }
        }
    }
    t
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
    fn trimmed_stencil_drops_cells_beyond_the_support() {
        // Completeness is tested against brute force (neighbors::naive); here, that the
        // trimming trims: cells listed, averaged over points spread through interior cells.
        let g = CellGrid::new(Vec3::zeros(), Vec3::repeat(10.0), 1.0, [false; 3]);
        let (mut full, mut trimmed) = (0usize, 0usize);
        for i in 0..1000 {
            let f = i as Real;
            let p = Vec3::new(
                3.0 + (f * 0.618).fract() * 4.0,
                3.0 + (f * 0.414).fract() * 4.0,
                3.0 + (f * 0.732).fract() * 4.0,
            );
            full += g.stencil(g.coords(&p)).cells().count();
            trimmed += g.stencil_around(&p).cells().count();
        }
        let ratio = trimmed as Real / full as Real;
        println!("trimmed stencil: {ratio:.3} of the cells of the whole one");
        assert!(ratio < 0.85, "{ratio}");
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
