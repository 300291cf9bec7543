//! Parameters of the pair terms, computed once per scene, and the pass context they build.

use crate::kernel::QuinticSpline;
use crate::math::{Real, Vec3};
use crate::neighbors::{CellGrid, Wrap};
use crate::passes::StepContext;
use crate::scene::Scene;

/// Parameters of the pair terms, computed once per scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairParams {
    /// Body force per unit mass (gravity included), m/s^2.
    pub body_force: Vec3,
    /// Density-diffusion coefficient `delta h c`, m^2/s (0: off).
    pub density_diffusion: Real,
    /// Strength `4 u_ref^2` (m^2/s^2) and range `dx` (m) of the wall repulsion (zeros: off).
    pub repulsion: (Real, Real),
    /// `1 / W(dx)` and the exponent n of the artificial stress (zeros: off).
    pub artificial_stress: (Real, i32),
    /// `alpha c` (m/s) and `beta` of the artificial viscosity (zeros: off).
    pub artificial_viscosity: (Real, Real),
    /// Factors of the viscous and the artificial-viscosity terms of fluid-wall pairs: 1, or 0
    /// for free-slip walls (and for the artificial viscosity's with `walls: false`).
    pub wall_terms: (Real, Real),
}

impl PairParams {
    /// The parameters of `scene` with its kernel.
    pub fn of(scene: &Scene, kernel: &QuinticSpline) -> Self {
        let method = &scene.method;
        // The implicit step has none of the explicit step's options: every term off.
        let o = method.solver.explicit().copied().unwrap_or_default();
        let c = scene.material.eos.sound_speed();
        let (dx, u_ref) = (scene.geometry.dx, scene.process.u_ref);
        Self {
            body_force: scene.process.body_force,
            density_diffusion: o.density_diffusion * kernel.h() * c,
            repulsion: if o.wall_repulsion {
                (4.0 * u_ref * u_ref, dx)
            } else {
                (0.0, 0.0)
            },
            artificial_stress: match o.artificial_stress {
                Some(a) => (1.0 / kernel.w(dx), a.n),
                None => (0.0, 0),
            },
            artificial_viscosity: match o.artificial_viscosity {
                Some((alpha, beta)) => (alpha * c, beta),
                None => (0.0, 0.0),
            },
            wall_terms: (
                if method.no_slip == crate::passes::boundary::NoSlip::Free {
                    0.0
                } else {
                    1.0
                },
                if o.artificial_viscosity_walls {
                    1.0
                } else {
                    0.0
                },
            ),
        }
    }

    /// The context of a pass over the given neighbour lists.
    pub fn context<'a, W: Wrap>(
        &self,
        kernel: QuinticSpline,
        grid: &'a CellGrid,
        (fluid_start, boundary_start): (&'a [u32], &'a [u32]),
        wrap: W,
    ) -> StepContext<'a, W> {
        StepContext {
            kernel,
            grid,
            fluid_start,
            boundary_start,
            wrap,
            body_force: self.body_force,
            density_diffusion: self.density_diffusion,
            repulsion: self.repulsion,
            artificial_stress: self.artificial_stress,
            artificial_viscosity: self.artificial_viscosity,
            wall_terms: self.wall_terms,
        }
    }
}
