//! The implicit step's pressure increment and projection (docs/method.md, section 20): a
//! pressure Poisson equation for the increment `dp` that makes the predicted velocity
//! divergence-free (Cummins & Rudman 1999, incremental form), then the projection.
//!
//! ```text
//! -(L dp)_a = -(div v*)_a / dt
//! (L dp)_a  = sum_b m_b 8 / (rho_a + rho_b)^2 F_ab (dp_a - dp_b)         ~ div (grad dp / rho)
//! (div v)_a = -(1/rho_a) [ sum_b m_b v_ab . grad_a W_ab + sum_w m_w v_a . grad_a W_aw ]
//! v^{n+1}_a = v*_a - dt sum_b m_b (dp_b - dp_a) / (rho_a rho_b) grad_a W_ab
//! ```
//!
//! with `F_ab = x_ab . grad_a W_ab / (r^2 + eta^2)`. The walls are Neumann boundaries: wall
//! pairs stay out of the Laplacian and of the projection's gradient (a wall takes the increment
//! of the particle it meets), while the divergence sees the walls at rest, so the flux through
//! them drives the increment. Rows weighted by the masses, `-L` is symmetric positive
//! semi-definite with the constants in its null space (no Dirichlet boundary in a confined
//! flow): the source's mass-weighted mean is removed, and so is the increment's.
//!
//! With a free surface or an inflow, each fluid particle has a [`role`]: interior particles
//! carry the unknowns; at a surface particle (the melt front) `p = dp = 0` (Dirichlet); an
//! inflow buffer particle has its velocity prescribed, stays out of the Laplacian like a wall
//! (Neumann) and takes the pressure of the melt in front by a Shepard average. Their rows of
//! `-L` are zeroed by [`restrict`], so that a Krylov solve started from zero there never moves
//! them. The Dirichlet rows, and the melt's compressibility `dp / (K dt^2)` on the diagonal
//! once the front has met the last walls, make the equation definite: no mean is removed.
//!
//! In a runny melt the solve takes a share of the start's pressure on whole ([`whole_share`],
//! the pressure form): it then solves for `P = theta p^n + dp` from `v* + dt G (theta p^n) / rho`.

use super::neighbour_list::{for_each_row_mut, PairList};
use super::MIN_CHUNK;
use crate::math::{Real, Vec3};
use rayon::prelude::*;

/// The part a fluid particle plays in the implicit step's solves.
pub mod role {
    /// Velocity and pressure unknown.
    pub const INTERIOR: u8 = 0;
    /// At the free surface: velocity unknown, `p = dp = 0`.
    pub const SURFACE: u8 = 1;
    /// Inflow buffer: velocity prescribed, pressure from the melt in front.
    pub const PRESCRIBED: u8 = 2;
}

/// Below this kernel sum `sum_b V_b W_ab` (fluid, buffer and walls, the particle itself
/// included) a particle may be at the free surface: 1 in the bulk, about 0.5 on a flat surface
/// at h = dx; the value of the output's free-surface flag.
pub const SURFACE_SUM: Real = 0.85;

/// The scan ball of the free-surface test: radius, and distance of its centre along the
/// outward normal, in particle spacings.
pub const SCAN_RADIUS: Real = 1.5;

/// Where the particles are, for the free-surface test's scan ball: the spacing and the
/// displacement `x_b - x_a` to a fluid neighbour (periodic images applied).
pub struct Scan<F> {
    /// Particle spacing, m.
    pub dx: Real,
    /// `x_b - x_a` for fluid neighbour `b` of `a`.
    pub to_fluid: F,
}

/// The role of each fluid particle (`out`), from its kernel sum over the fluid and wall lists
/// (both with `w`; the lists leave the particle itself out, whose `V_a W(0)` is `w0` times its
/// volume), written to `sums`, and whether it is an inflow buffer particle; returns the number
/// of surface particles.
///
/// A low kernel sum alone also flags the particles around a hole of a spacing or two inside the
/// melt, where the particles have drawn apart: a Dirichlet row `p = 0` there, deep in a melt at
/// megapascals, pulls the melt into the hole and the step blows up. So a particle is at the
/// surface only if, besides, the ball of radius [`SCAN_RADIUS`] dx that touches it on its
/// outward side (along `-sum_b V_b grad W_ab` over the melt) holds no melt: open space, not a
/// hole (the scan of Marrone et al. 2010, as a ball). On a flat lattice surface the nearest
/// neighbours are 1.80 dx from the ball's centre. The walls count in the sum, so that the melt
/// along a wall is not a candidate, but not in the scan: at the front, where the melt meets a
/// wall that runs on ahead of it, the ball lies partly in the wall.
pub fn roles<F>(
    (fluid, wall): (&PairList, &PairList),
    (mass, rho): (&[Real], &[Real]),
    (w0, wall_volume): (Real, Real),
    buffer: impl Fn(usize) -> bool + Sync,
    scan: &Scan<F>,
    (out, sums): (&mut Vec<u8>, &mut Vec<Real>),
) -> usize
where
    F: Fn(usize, usize) -> Vec3 + Sync,
{
    let radius = SCAN_RADIUS * scan.dx;
    let r2 = radius * radius;
    let open = |a: usize| -> bool {
        let mut g = Vec3::zeros();
        for k in fluid.row(a) {
            let b = fluid.index[k] as usize;
            g += fluid.grad[k] * (mass[b] / rho[b]);
        }
        let norm = g.norm();
        if norm == 0.0 {
            return true;
        }
        // grad_a W_ab points from a to b: the outward normal is minus the sum.
        let centre = -g * (radius / norm);
        fluid.row(a).all(|k| {
            let d = (scan.to_fluid)(a, fluid.index[k] as usize) - centre;
            d.norm_squared() >= r2
        })
    };
    out.resize(fluid.rows(), role::INTERIOR);
    sums.resize(fluid.rows(), 1.0);
    out.par_iter_mut()
        .zip(sums.par_iter_mut())
        .enumerate()
        .with_min_len(MIN_CHUNK)
        .map(|(a, (r, sum_a))| {
            if buffer(a) {
                *r = role::PRESCRIBED;
                *sum_a = 1.0;
                return 0;
            }
            let mut sum = mass[a] / rho[a] * w0;
            for k in fluid.row(a) {
                let b = fluid.index[k] as usize;
                sum += mass[b] / rho[b] * fluid.w[k];
            }
            for k in wall.row(a) {
                sum += wall_volume * wall.w[k];
            }
            *sum_a = sum;
            let surface = sum < SURFACE_SUM && open(a);
            *r = if surface {
                role::SURFACE
            } else {
                role::INTERIOR
            };
            usize::from(surface)
        })
        .sum()
}

/// Interior particles that no chain of interior neighbours joins to a surface particle (a
/// few particles boxed in by the buffer and the walls) have no Dirichlet row in their part of
/// `-L`, which is then singular: they join the surface. Does nothing without surface
/// particles (a full cavity, whose `-L` is made regular by removing the mean). `queue` is
/// scratch. Returns how many particles joined the surface.
pub fn close_islands(fluid: &PairList, role: &mut [u8], queue: &mut Vec<u32>) -> usize {
    const REACHED: u8 = 0x80;
    queue.clear();
    queue.extend((0..role.len() as u32).filter(|&a| role[a as usize] == role::SURFACE));
    if queue.is_empty() {
        return 0;
    }
    let mut head = 0;
    while head < queue.len() {
        let a = queue[head] as usize;
        head += 1;
        for k in fluid.row(a) {
            let b = fluid.index[k] as usize;
            if role[b] == role::INTERIOR {
                role[b] |= REACHED;
                queue.push(b as u32);
            }
        }
    }
    let mut joined = 0;
    for r in role.iter_mut() {
        if *r == role::INTERIOR {
            *r = role::SURFACE;
            joined += 1;
        } else {
            *r &= !REACHED;
        }
    }
    joined
}

/// Zeroes the coefficients of `-L` in the rows of surface and buffer particles, and in the
/// columns of buffer particles (out of the Laplacian, as the walls are).
pub fn restrict(fluid: &PairList, role: &[u8], coef: &mut [Real]) {
    for_each_row_mut(&fluid.start, coef, &|a, row: &mut [Real]| {
        if role[a] != role::INTERIOR {
            row.fill(0.0);
            return;
        }
        for (c, k) in row.iter_mut().zip(fluid.row(a)) {
            if role[fluid.index[k] as usize] == role::PRESCRIBED {
                *c = 0.0;
            }
        }
    });
}

/// `out = from`, except at each buffer particle: the Shepard average `sum_b V_b W_ab from_b /
/// sum_b V_b W_ab` over its neighbours in the melt (list with `w`), zero where it has none.
pub fn extrapolate_to_buffer(
    fluid: &PairList,
    role: &[u8],
    (mass, rho): (&[Real], &[Real]),
    from: &[Real],
    out: &mut [Real],
) {
    out.par_iter_mut()
        .enumerate()
        .with_min_len(MIN_CHUNK)
        .for_each(|(a, o)| {
            if role[a] != role::PRESCRIBED {
                *o = from[a];
                return;
            }
            let (mut s, mut wsum) = (0.0, 0.0);
            for k in fluid.row(a) {
                let b = fluid.index[k] as usize;
                if role[b] != role::PRESCRIBED {
                    let w = mass[b] / rho[b] * fluid.w[k];
                    s += w * from[b];
                    wsum += w;
                }
            }
            *o = if wsum > 0.0 { s / wsum } else { 0.0 };
        });
}

/// The pair coefficients `-8 m_b F_ab / (rho_a + rho_b)^2` (positive) of `-L`.
pub fn coefficients(fluid: &PairList, mass: &[Real], rho: &[Real], out: &mut Vec<Real>) {
    out.resize(fluid.room(), 0.0);
    for_each_row_mut(&fluid.start, out, &|a, row: &mut [Real]| {
        for (c, k) in row.iter_mut().zip(fluid.row(a)) {
            let b = fluid.index[k] as usize;
            let s = rho[a] + rho[b];
            *c = -8.0 * mass[b] * fluid.lap[k] / (s * s);
        }
    });
}

/// `y = -L x + shift x`, the shift the compressibility `1 / (K dt^2)` or zero. A row without
/// coefficients (zeroed by [`restrict`]) holds `x = 0` in the solves, since its inverse
/// diagonal is zero, so the shift leaves it at zero too.
pub fn apply(fluid: &PairList, coef: &[Real], shift: Real, x: &[Real], y: &mut [Real]) {
    y.par_iter_mut()
        .enumerate()
        .with_min_len(MIN_CHUNK)
        .for_each(|(a, y)| {
            let xa = x[a];
            let mut s = 0.0;
            for k in fluid.row(a) {
                s += coef[k] * (xa - x[fluid.index[k] as usize]);
            }
            *y = s + shift * xa;
        });
}

/// The inverse diagonal of `-L + shift` (zero for a row without coefficients).
pub fn inverse_diagonal(fluid: &PairList, coef: &[Real], shift: Real, out: &mut Vec<Real>) {
    out.resize(fluid.rows(), 0.0);
    out.par_iter_mut()
        .enumerate()
        .with_min_len(MIN_CHUNK)
        .for_each(|(a, d)| {
            let s: Real = fluid.row(a).map(|k| coef[k]).sum();
            *d = if s > 0.0 { 1.0 / (s + shift) } else { 0.0 };
        });
}

/// The divergence of `vel` at each fluid particle, walls at rest.
pub fn divergence(
    lists: (&PairList, &PairList),
    vel: &[Vec3],
    (rho, mass): (&[Real], &[Real]),
    (wall_rho, wall_volume): (&[Real], Real),
    out: &mut [Real],
) {
    let (fl, wl) = lists;
    out.par_iter_mut()
        .enumerate()
        .with_min_len(MIN_CHUNK)
        .for_each(|(a, d)| {
            let va = vel[a];
            let mut s = 0.0;
            for k in fl.row(a) {
                let b = fl.index[k] as usize;
                s += mass[b] * (va - vel[b]).dot(&fl.grad[k]);
            }
            for k in wl.row(a) {
                let w = wl.index[k] as usize;
                s += wall_rho[w] * wall_volume * va.dot(&wl.grad[k]);
            }
            *d = -s / rho[a];
        });
}

/// Below this share the solve keeps the increment form exactly ([`whole_share`]): the whole
/// part would change the pressure by less than a millionth.
pub const WHOLE_SHARE_MIN: Real = 1e-6;

/// The share `theta = exp(-nu0 dt / h^2)` of the start's pressure that the solve takes on
/// whole, from the melt's zero-shear viscosity `nu0` (the most it can have), or zero below
/// [`WHOLE_SHARE_MIN`].
///
/// The solve finds `P = theta p^n + dp` from the velocity `V = v* + dt G (theta p^n) / rho`
/// (the *pressure form*) rather than `dp` from `v*` (the *increment form*, `theta = 0`). The two
/// agree where `L = D G`; they differ in how the approximate projection's mismatch `M = L^-1 D G`
/// acts on the pressure. Left to itself (no viscosity), a pressure mode of `M`'s eigenvalue
/// `lambda` grows by the roots of `z^2 - 2 (1 - lambda) z + (1 - lambda) = 0` a step in the
/// increment form, stable only for `0 < lambda < 4/3`, and by `z = 1 - lambda` in the pressure
/// form, stable for `0 < lambda < 2` (docs/method.md, section 20). In a runny melt the increment
/// form grew such a mode in the thin plate's gate channel, where every particle is a spacing or
/// two from a wall or the front. In a viscous melt (`nu0 dt / h^2` of 10^2 to 10^3, the strip and
/// the PP plate) the predictor damps the modes, and the pressure form's `dt G (1 - M) p^n`, with
/// `p^n` at megapascals, blew the strip up in seven steps: there the increment form is kept. The
/// zero-shear viscosity, not the local one: taken per particle, the share reached 0.02 where the
/// PP melt thins at the walls, and the PP plate's gate pressure fell to a third.
pub fn whole_share(nu0: Real, dt: Real, h: Real) -> Real {
    let theta = (-nu0 * dt / (h * h)).exp();
    if theta < WHOLE_SHARE_MIN {
        0.0
    } else {
        theta
    }
}

/// `vel -= dt (G dp) / rho`, the consistent gradient over fluid pairs.
///
/// A buffer particle (`role`, empty for none) keeps its prescribed velocity.
pub fn project(
    fluid: &PairList,
    dt: Real,
    dp: &[Real],
    (rho, mass): (&[Real], &[Real]),
    role: &[u8],
    vel: &mut [Vec3],
) {
    vel.par_iter_mut()
        .enumerate()
        .with_min_len(MIN_CHUNK)
        .for_each(|(a, v)| {
            if role.get(a) == Some(&role::PRESCRIBED) {
                return;
            }
            let mut g = Vec3::zeros();
            for k in fluid.row(a) {
                let b = fluid.index[k] as usize;
                g += fluid.grad[k] * (mass[b] * (dp[b] - dp[a]) / (rho[a] * rho[b]));
            }
            *v -= g * dt;
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::passes::neighbour_list::Factors;
    use crate::passes::testing::{lattice, Cloud};
    use crate::passes::StepContext;

    /// A lattice cube of `n^3` particles `spacing` apart (rho = 1000, m = 1000), its lists (at
    /// h = 1).
    fn cube(n: usize, spacing: Real) -> (Cloud, PairList, PairList) {
        let pos = lattice([n; 3]).into_iter().map(|p| p * spacing).collect();
        let cloud = Cloud::new(pos, 3.0);
        let ctx: StepContext<'_, _> = cloud.context(1.0);
        let m = cloud.pos.len();
        let (mut fl, mut wl) = (PairList::default(), PairList::default());
        let pos = &cloud.pos;
        let f = Factors {
            lap_grad: true,
            w: true,
        };
        fl.build(&ctx, m, |a| pos[a], |_| true, ctx.fluid_start, pos, f);
        wl.build(&ctx, m, |a| pos[a], |_| true, ctx.boundary_start, &[], f);
        (cloud, fl, wl)
    }

    /// A melt drawn apart by 12 % each way (kernel sums about 0.7, below [`SURFACE_SUM`]
    /// everywhere) is still interior where the scan ball finds melt: only the particles of the
    /// cube's six faces are at the surface.
    #[test]
    fn drawn_apart_melt_is_not_a_surface_but_open_faces_are() {
        let (n, spread) = (9, 1.12);
        let (cloud, fl, wl) = cube(n, spread);
        let (m, pos) = (cloud.pos.len(), &cloud.pos);
        let (rho, mass) = (vec![1000.0; m], vec![1000.0; m]);
        let scan = Scan {
            dx: 1.0,
            to_fluid: |a: usize, b: usize| pos[b] - pos[a],
        };
        let (mut role, mut sums) = (Vec::new(), Vec::new());
        let w0 = crate::kernel::QuinticSpline::new(1.0).w(0.0);
        let surface = roles(
            (&fl, &wl),
            (&mass, &rho),
            (w0, 1.0),
            |_| false,
            &scan,
            (&mut role, &mut sums),
        );
        let hi = (n - 1) as Real * spread;
        let on_face = |p: &Vec3| p.iter().any(|&c| c < 0.5 || c > hi - 0.5);
        let faces = pos.iter().filter(|p| on_face(p)).count();
        let low = sums.iter().filter(|&&s| s < SURFACE_SUM).count();
        let inner_max = pos
            .iter()
            .zip(&sums)
            .filter(|(p, _)| !on_face(p))
            .map(|(_, &s)| s)
            .fold(0.0, Real::max);
        println!("{m} particles: {low} with a kernel sum below {SURFACE_SUM} (inside, at most {inner_max:.3}), {surface} at the surface, {faces} on the faces");
        assert!(inner_max < SURFACE_SUM, "the test needs a drawn-apart melt");
        assert_eq!(surface, faces);
        for (p, r) in pos.iter().zip(&role) {
            assert_eq!(*r == role::SURFACE, on_face(p), "at {p:?}");
        }
    }

    fn centre(cloud: &Cloud, n: usize) -> usize {
        let c = Vec3::repeat((n / 2) as Real);
        (0..cloud.pos.len())
            .min_by(|&i, &j| {
                (cloud.pos[i] - c)
                    .norm()
                    .total_cmp(&(cloud.pos[j] - c).norm())
            })
            .unwrap()
    }

    /// The share is one in an inviscid melt, `exp(-1)` at `nu0 dt / h^2 = 1`, 0.78 in the
    /// paper's melt at its time step, and zero in the strip's and the PP plate's melts, which
    /// keep the increment form exactly.
    #[test]
    fn whole_share_fades_with_the_viscous_number() {
        let h: Real = 5.0e-4;
        assert_eq!(whole_share(0.0, 1e-4, h), 1.0);
        assert!((whole_share(1.0, h * h, h) - (-1.0 as Real).exp()).abs() < 1e-6);
        let paper = whole_share(1.0e-3, 6.26e-5, h);
        assert!((paper - 0.778).abs() < 1e-3, "{paper}");
        assert_eq!(whole_share(1.0, 6.0e-4, h), 0.0);
        assert_eq!(whole_share(0.7213, 6.25e-5, h), 0.0);
    }

    /// Inside the fluid, `-L` of `x^2 + 2 y z` is `-2 / rho`, the divergence of `(x, 2 z, 0)`
    /// is 1, and the projection's gradient of `x^2` is `2 x`: the lattice sums at h = dx
    /// (measured within 0.46 %, 0.10 % and 0.10 %).
    #[test]
    fn operators_approximate_laplacian_divergence_and_gradient() {
        let n = 14;
        let (cloud, fl, wl) = cube(n, 1.0);
        let m = cloud.pos.len();
        let (rho, mass) = (vec![1000.0; m], vec![1000.0; m]);
        let mut coef = Vec::new();
        coefficients(&fl, &mass, &rho, &mut coef);
        let q: Vec<Real> = cloud
            .pos
            .iter()
            .map(|p| p.x * p.x + 2.0 * p.y * p.z)
            .collect();
        let mut y = vec![0.0; m];
        apply(&fl, &coef, 0.0, &q, &mut y);
        let a = centre(&cloud, n);
        let lap_err = (y[a] / (-2.0 / 1000.0) - 1.0).abs();
        let vel: Vec<Vec3> = cloud
            .pos
            .iter()
            .map(|p| Vec3::new(p.x, 2.0 * p.z, 0.0))
            .collect();
        let mut div = vec![0.0; m];
        divergence((&fl, &wl), &vel, (&rho, &mass), (&[], 1.0), &mut div);
        let div_err = (div[a] - 1.0).abs();
        let sq: Vec<Real> = cloud.pos.iter().map(|p| p.x * p.x).collect();
        let mut v = vec![Vec3::zeros(); m];
        // v -= dt G p / rho with dt = rho: v = -G p.
        project(&fl, 1000.0, &sq, (&rho, &mass), &[], &mut v);
        let grad_err =
            (-v[a] - Vec3::new(2.0 * cloud.pos[a].x, 0.0, 0.0)).norm() / (2.0 * cloud.pos[a].x);
        println!("at the centre of a {n}^3 lattice: -L {:.5e} (want {:.5e}, {lap_err:.1e}); div {:.5} ({div_err:.1e}); grad {:?} ({grad_err:.1e})", y[a], -2e-3, div[a], -v[a]);
        assert!(lap_err < 0.005 && div_err < 0.005 && grad_err < 0.005);
    }
}
