//! A two-level preconditioner for the implicit step's pressure equation: Jacobi plus a coarse
//! correction on aggregates of particles (docs/method.md, section 20).
//!
//! Jacobi-preconditioned CG needs a number of iterations that grows with the length of the
//! melt in particles: the smooth modes of `-L` (a pressure that varies slowly along a strip)
//! are what it resolves last. The coarse level solves for those modes directly. The particles
//! are grouped into aggregates, one per cell of a box grid whose cells are `edge` wide (at
//! least the kernel's support, so that an aggregate's neighbours are among the 26 cells around
//! it); `P` holds a 1 where particle `a` belongs to aggregate `I`. With `A = -L + shift` and
//! `M` the particle masses (`M A` symmetric), the coarse matrix is the Galerkin product
//!
//! ```text
//! A_c = P^T M A P,   z = D^-1 r + P A_c^-1 P^T M r   (additive: B = D^-1 + P A_c^-1 P^T M)
//! ```
//!
//! `M B` is symmetric and positive, so the preconditioned CG is still CG. `A_c` is assembled
//! once a step from the pressure equation's pair coefficients, in one pass over the pairs; its
//! system (a few hundred to a few thousand unknowns) is solved by Jacobi CG to a tight
//! tolerance at every application.

use crate::math::{Real, Vec3};
use crate::passes::neighbour_list::PairList;
use crate::passes::MIN_CHUNK;
use rayon::prelude::*;

/// No aggregate (a particle that is not an unknown; an empty cell).
const NONE: u32 = u32::MAX;

/// Most coarse neighbours an aggregate keeps (26 and itself with cells a support wide; more
/// only across a periodic seam). An aggregate with more turns the coarse level off for the
/// step.
const SLOTS: usize = 64;

/// The coarse cells' edge over the kernel's support: the fastest of 1.25, 1.5, 1.75 and 2 on
/// the strip's throughput benchmark (narrower cells make the coarse system larger and its
/// one-thread solve dearer, wider ones the outer iterations more; docs/method.md, section 20).
pub const EDGE_OVER_SUPPORT: Real = 1.5;

/// The coarse solve's relative tolerance: tight, so that the preconditioner is the same
/// linear map at every iteration of the outer CG.
const COARSE_TOLERANCE: Real = 1e-8;

/// The aggregates, the coarse matrix and the coarse solve's scratch; reused step to step.
#[derive(Default)]
pub struct TwoLevel {
    /// Aggregate of each particle, or [`NONE`].
    agg: Vec<u32>,
    /// Aggregate of each box cell, or [`NONE`] (kept all [`NONE`] between builds).
    cell: Vec<u32>,
    /// The box cells given an aggregate this build.
    used: Vec<u32>,
    /// Aggregate `I` holds `members[start[I]..start[I + 1]]`.
    start: Vec<u32>,
    members: Vec<u32>,
    /// Off-diagonal entries of `A_c`: row `I` has `lens[I]` of them, from `I * SLOTS`.
    cols: Vec<u32>,
    vals: Vec<Real>,
    lens: Vec<u32>,
    diag: Vec<Real>,
    rc: Vec<Real>,
    xc: Vec<Real>,
    pc: Vec<Real>,
    qc: Vec<Real>,
    zc: Vec<Real>,
    /// Whether the coarse level is on this step.
    active: bool,
    /// Coarse iterations since the last [`TwoLevel::take_iterations`].
    iterations: u64,
}

impl TwoLevel {
    /// Number of aggregates this step (0 with the coarse level off).
    pub fn aggregates(&self) -> usize {
        if self.active {
            self.lens.len()
        } else {
            0
        }
    }

    /// Coarse CG iterations since the last call.
    pub fn take_iterations(&mut self) -> u64 {
        std::mem::take(&mut self.iterations)
    }

    /// Heap memory held, bytes.
    pub fn bytes(&self) -> usize {
        fn b<T>(v: &Vec<T>) -> usize {
            v.capacity() * std::mem::size_of::<T>()
        }
        [
            &self.agg,
            &self.cell,
            &self.used,
            &self.start,
            &self.members,
            &self.cols,
            &self.lens,
        ]
        .into_iter()
        .map(b)
        .sum::<usize>()
            + [
                &self.vals, &self.diag, &self.rc, &self.xc, &self.pc, &self.qc, &self.zc,
            ]
            .into_iter()
            .map(b)
            .sum::<usize>()
    }

    /// Groups the unknowns (`unknown(a)`) at `pos` into aggregates of cells `edge` wide (at
    /// least the support of the pairs in `fluid`) and assembles `A_c` from the coefficients
    /// `coef` of `-L` (per pair of `fluid`, as [`crate::passes::pressure_poisson::apply`]
    /// reads them), the masses and the diagonal `shift`. Returns whether the coarse level is
    /// on (off without unknowns, or with an aggregate of more than [`SLOTS`] neighbours).
    pub fn build(
        &mut self,
        fluid: &PairList,
        (pos, mass): (&[Vec3], &[Real]),
        unknown: impl Fn(usize) -> bool + Sync,
        (coef, shift): (&[Real], Real),
        edge: Real,
    ) -> bool {
        self.active = false;
        let n = fluid.rows();
        let (lo, hi) = (0..n)
            .into_par_iter()
            .with_min_len(4096)
            .filter(|&a| unknown(a))
            .fold(
                || (Vec3::repeat(Real::MAX), Vec3::repeat(Real::MIN)),
                |(lo, hi), a| (lo.inf(&pos[a]), hi.sup(&pos[a])),
            )
            .reduce(
                || (Vec3::repeat(Real::MAX), Vec3::repeat(Real::MIN)),
                |(l0, h0), (l1, h1)| (l0.inf(&l1), h0.sup(&h1)),
            );
        if lo.x > hi.x {
            return false;
        }
        // Cells of the box; a box of far more cells than particles (a sparse, sprawling
        // cavity) gets wider cells.
        let mut edge = edge;
        let dims = loop {
            let d = (hi - lo) / edge;
            let dims = [d.x as usize + 1, d.y as usize + 1, d.z as usize + 1];
            if dims.iter().product::<usize>() <= 8 * n + 4096 {
                break dims;
            }
            edge *= 2.0;
        };
        let cells = dims.iter().product::<usize>();
        if self.cell.len() < cells {
            self.cell.resize(cells, NONE);
        }
        self.agg.resize(n, NONE);
        self.used.clear();
        let cell_of = |p: &Vec3| {
            let c = (p - lo) / edge;
            let i = (c.x as usize).min(dims[0] - 1);
            let j = (c.y as usize).min(dims[1] - 1);
            let k = (c.z as usize).min(dims[2] - 1);
            (k * dims[1] + j) * dims[0] + i
        };
        for (a, (g, p)) in self.agg.iter_mut().zip(pos).enumerate() {
            *g = if unknown(a) {
                let c = cell_of(p);
                if self.cell[c] == NONE {
                    self.cell[c] = self.used.len() as u32;
                    self.used.push(c as u32);
                }
                self.cell[c]
            } else {
                NONE
            };
        }
        for &c in &self.used {
            self.cell[c as usize] = NONE;
        }
        let nc = self.used.len();
        // Members by aggregate (a counting sort).
        self.start.clear();
        self.start.resize(nc + 1, 0);
        for &i in &self.agg {
            if i != NONE {
                self.start[i as usize + 1] += 1;
            }
        }
        for i in 0..nc {
            self.start[i + 1] += self.start[i];
        }
        self.members.resize(self.start[nc] as usize, 0);
        self.lens.clear();
        self.lens.resize(nc, 0);
        for (a, &i) in self.agg.iter().enumerate() {
            if i != NONE {
                let at = self.start[i as usize] + self.lens[i as usize];
                self.members[at as usize] = a as u32;
                self.lens[i as usize] += 1;
            }
        }
        // The rows of A_c: a pair (a, b) of weight w = m_a c_ab adds w to the diagonal of a's
        // aggregate and, where b is an unknown of another aggregate, -w to that column.
        self.cols.resize(nc * SLOTS, 0);
        self.vals.resize(nc * SLOTS, 0.0);
        self.diag.resize(nc, 0.0);
        let (agg, start, members) = (&self.agg, &self.start, &self.members);
        let full = self
            .cols
            .par_chunks_mut(SLOTS)
            .zip(self.vals.par_chunks_mut(SLOTS))
            .zip(self.lens.par_iter_mut().zip(self.diag.par_iter_mut()))
            .enumerate()
            .with_min_len(MIN_CHUNK)
            .map(|(i, ((cols, vals), (len, diag)))| {
                let mut l = 0;
                let mut d = 0.0;
                for &a in &members[start[i] as usize..start[i + 1] as usize] {
                    let a = a as usize;
                    d += mass[a] * shift;
                    for k in fluid.row(a) {
                        let w = mass[a] * coef[k];
                        if w == 0.0 {
                            continue;
                        }
                        let j = agg[fluid.index[k] as usize];
                        if j == NONE {
                            d += w;
                            continue;
                        }
                        if j as usize == i {
                            continue;
                        }
                        d += w;
                        match cols[..l].iter().position(|&c| c == j) {
                            Some(s) => vals[s] -= w,
                            None if l < SLOTS => {
                                cols[l] = j;
                                vals[l] = -w;
                                l += 1;
                            }
                            None => return true,
                        }
                    }
                }
                *len = l as u32;
                *diag = d;
                false
            })
            .reduce(|| false, |x, y| x || y);
        if full {
            return false;
        }
        for v in [
            &mut self.rc,
            &mut self.xc,
            &mut self.pc,
            &mut self.qc,
            &mut self.zc,
        ] {
            v.resize(nc, 0.0);
        }
        self.active = nc > 0;
        self.active
    }

    /// `z = B r`: the Jacobi part `dinv r`, plus the coarse correction when it is on.
    pub fn precondition(&mut self, dinv: &[Real], mass: &[Real], r: &[Real], z: &mut [Real]) {
        z.par_iter_mut()
            .zip(r.par_iter().zip(dinv.par_iter()))
            .with_min_len(4096)
            .for_each(|(z, (&r, &d))| *z = r * d);
        if self.active {
            self.correct(mass, r, z);
        }
    }

    /// `z += P A_c^-1 P^T M r`, the coarse correction.
    pub fn correct(&mut self, mass: &[Real], r: &[Real], z: &mut [Real]) {
        let (start, members) = (&self.start, &self.members);
        self.rc
            .par_iter_mut()
            .enumerate()
            .with_min_len(MIN_CHUNK)
            .for_each(|(i, s)| {
                *s = members[start[i] as usize..start[i + 1] as usize]
                    .iter()
                    .map(|&a| mass[a as usize] * r[a as usize])
                    .sum();
            });
        self.iterations += self.coarse_solve() as u64;
        let (agg, xc) = (&self.agg, &self.xc);
        z.par_iter_mut()
            .zip(agg.par_iter())
            .with_min_len(4096)
            .for_each(|(z, &i)| {
                if i != NONE {
                    *z += xc[i as usize];
                }
            });
    }

    /// `qc = A_c x`.
    fn coarse_apply(&self, x: &[Real], q: &mut [Real]) {
        for (i, q) in q.iter_mut().enumerate() {
            let row = i * SLOTS..i * SLOTS + self.lens[i] as usize;
            let mut s = self.diag[i] * x[i];
            for (&c, &v) in self.cols[row.clone()].iter().zip(&self.vals[row]) {
                s += v * x[c as usize];
            }
            *q = s;
        }
    }

    /// Solves `A_c xc = rc` by Jacobi CG from zero; returns the iterations taken.
    fn coarse_solve(&mut self) -> usize {
        let nc = self.rc.len();
        let dot = |a: &[Real], b: &[Real]| a.iter().zip(b).map(|(x, y)| x * y).sum::<Real>();
        self.xc.fill(0.0);
        let mut r = std::mem::take(&mut self.rc);
        let (mut p, mut q, mut z) = (
            std::mem::take(&mut self.pc),
            std::mem::take(&mut self.qc),
            std::mem::take(&mut self.zc),
        );
        let target = COARSE_TOLERANCE * dot(&r, &r).sqrt();
        let mut it = 0;
        if target > 0.0 {
            for ((z, r), d) in z.iter_mut().zip(&r).zip(&self.diag) {
                *z = r / d;
            }
            p.copy_from_slice(&z);
            let mut rz = dot(&r, &z);
            while it < 4 * nc + 100 {
                it += 1;
                self.coarse_apply(&p, &mut q);
                let pq = dot(&p, &q);
                if pq <= 0.0 || !pq.is_finite() {
                    break;
                }
                let alpha = rz / pq;
                for i in 0..nc {
                    self.xc[i] += alpha * p[i];
                    r[i] -= alpha * q[i];
                }
                if dot(&r, &r).sqrt() <= target {
                    break;
                }
                for ((z, r), d) in z.iter_mut().zip(&r).zip(&self.diag) {
                    *z = r / d;
                }
                let rz_new = dot(&r, &z);
                let beta = rz_new / rz;
                rz = rz_new;
                for (p, z) in p.iter_mut().zip(&z) {
                    *p = z + beta * *p;
                }
            }
        }
        self.rc = r;
        (self.pc, self.qc, self.zc) = (p, q, z);
        it
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::krylov::{self, Space, Stop};
    use crate::passes::neighbour_list::Factors;
    use crate::passes::pressure_poisson as ppe;
    use crate::passes::testing::{lattice, Cloud};
    use crate::passes::StepContext;

    /// A slab of lattice particles `nx` long, 8 wide and 4 thick (h = dx = 1, support 3),
    /// whose particles at x = nx - 1 are a free surface (`p = 0`), with a compressibility
    /// shift; the source a smooth profile along the slab. Returns the iterations of Jacobi CG
    /// and of two-level CG, checked against Jacobi CG's solution.
    fn slab_iterations(nx: usize) -> [u32; 2] {
        let cloud = Cloud::new(lattice([nx, 8, 4]), 3.0);
        let ctx: StepContext<'_, _> = cloud.context(1.0);
        let m = cloud.pos.len();
        let pos = &cloud.pos;
        let mut fl = PairList::default();
        let f = Factors {
            lap_grad: true,
            w: false,
        };
        fl.build(&ctx, m, |a| pos[a], |_| true, ctx.fluid_start, pos, f);
        let (rho, mass) = (vec![1000.0; m], vec![1000.0; m]);
        let role: Vec<u8> = pos
            .iter()
            .map(|p| {
                if p.x > (nx - 1) as Real - 0.5 {
                    ppe::role::SURFACE
                } else {
                    ppe::role::INTERIOR
                }
            })
            .collect();
        let mut coef = Vec::new();
        ppe::coefficients(&fl, &mass, &rho, &mut coef);
        ppe::restrict(&fl, &role, &mut coef);
        let shift = 1e-9;
        let mut dinv = Vec::new();
        ppe::inverse_diagonal(&fl, &coef, shift, &mut dinv);
        let b: Vec<Real> = pos
            .iter()
            .zip(&role)
            .map(|(p, &r)| {
                if r == ppe::role::INTERIOR {
                    1.0 + (p.x * 0.1).sin() + 0.1 * p.y
                } else {
                    0.0
                }
            })
            .collect();
        let bn = b
            .iter()
            .zip(&mass)
            .map(|(b, m)| m * b * b)
            .sum::<Real>()
            .sqrt();
        let stop = Stop {
            tol: 1e-9,
            x_weight: 0.0,
            floor: bn,
            max_iterations: 5000,
        };
        let op = |x: &[Real], y: &mut [Real]| ppe::apply(&fl, &coef, shift, x, y);
        let mut jacobi = vec![0.0; m];
        let rj = krylov::cg(
            &mut Space::default(),
            op,
            &b,
            &mut jacobi,
            &dinv,
            &mass,
            stop,
            |_, _| {},
        );
        assert!(rj.converged);
        let mut two = TwoLevel::default();
        assert!(two.build(
            &fl,
            (pos, &mass),
            |a| role[a] == ppe::role::INTERIOR,
            (&coef, shift),
            EDGE_OVER_SUPPORT * 3.0,
        ));
        // The coarse matrix is the Galerkin product: `P^T M A P xc = A_c xc`.
        let nc = two.aggregates();
        let xc: Vec<Real> = (0..nc).map(|i| ((i * 7919) % 13) as Real - 6.0).collect();
        let spread = |a: usize| match two.agg[a] {
            NONE => 0.0,
            i => xc[i as usize],
        };
        let px: Vec<Real> = (0..m).map(spread).collect();
        let mut y = vec![0.0; m];
        op(&px, &mut y);
        let mut galerkin = vec![0.0; nc];
        for a in 0..m {
            if two.agg[a] != NONE {
                galerkin[two.agg[a] as usize] += mass[a] * y[a];
            }
        }
        let mut coarse = vec![0.0; nc];
        two.coarse_apply(&xc, &mut coarse);
        let max = |v: &mut dyn Iterator<Item = Real>| v.fold(0.0, Real::max);
        let scale = max(&mut galerkin.iter().map(|x| x.abs()));
        let off = max(&mut galerkin.iter().zip(&coarse).map(|(a, b)| (a - b).abs()));
        assert!(
            off < 1e-9 * scale,
            "A_c off the Galerkin product by {off:e} of {scale:e}"
        );
        let mut x = vec![0.0; m];
        let report = krylov::cg_with(
            &mut Space::default(),
            op,
            &b,
            &mut x,
            |r, z| two.precondition(&dinv, &mass, r, z),
            &mass,
            stop,
            |_, _| {},
        );
        let norm = |v: &[Real]| v.iter().map(|x| x * x).sum::<Real>().sqrt();
        let diff: Vec<Real> = x.iter().zip(&jacobi).map(|(a, b)| a - b).collect();
        let rel = norm(&diff) / norm(&jacobi);
        println!(
            "{nx} long, {m} unknowns, {nc} aggregates: Jacobi CG {} iterations, two-level CG \
             {report:?}, relative difference {rel:.2e}",
            rj.iterations
        );
        assert!(report.converged);
        assert!(rel < 1e-6, "{rel}");
        [rj.iterations, report.iterations]
    }

    /// Jacobi CG's iterations grow with the slab's length; two-level CG's hardly do.
    #[test]
    fn two_level_cg_needs_iterations_independent_of_length() {
        let short = slab_iterations(40);
        let long = slab_iterations(160);
        println!("iterations, Jacobi and two-level: 40 long {short:?}, 160 long {long:?}");
        assert!(long[0] * 10 > short[0] * 22, "Jacobi: {short:?} {long:?}");
        assert!(
            long[1] * 10 < short[1] * 12,
            "two-level: {short:?} {long:?}"
        );
        assert!(long[1] * 3 < long[0], "{long:?}");
    }
}
