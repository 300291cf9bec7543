//! The step as a list of passes, decided once per scene.
//!
//! Set-up turns the scene into a [`Pipeline`]: which passes run, in which order, with their
//! parameters computed once (kernel constants, `1 / W(dx)`, the wall-repulsion strength, the
//! momentum variant). The step runs the list and nothing else, so a scene pays only for what it
//! uses, and `sprue check` prints what will run. Each [`Pass`] says what it reads and writes, so
//! that another integrator can reuse the passes and a halo exchange can be slotted in between.

use crate::kernel::QuinticSpline;
use crate::math::{Real, Vec3};
use crate::neighbors::{CellGrid, Wrap};
use crate::passes::artificial_stress::ArtificialStress;
use crate::passes::momentum::{PressureForm, ViscousForm};
use crate::passes::StepContext;
use crate::scene::Scene;

/// One pass of the step. The arrays named are the simulation's: the fluid's `pos`, `vel`,
/// `rho` (the committed state), the workspace's `pos_new`, `vel_pred`, `rho_pred` (the state the
/// rates are evaluated at), the rates `acc`, `drho` (of the committed state) and `acc_new`,
/// `drho_new` (of the new one), and the per-particle fields `p`, `mu`, `gdot`, `tau`, `art`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pass {
    /// Leapfrog drift. Reads `pos`, `vel`, `acc` (and `xsph`, `shift`); writes `pos_new`.
    Drift,
    /// Counting sort of the fluid by the cell of `pos_new`. Permutes every per-particle array;
    /// writes the cell lists and the cells with fluid near.
    Sort,
    /// Predicted velocity and density. Reads `vel`, `acc`, `rho`, `drho`; writes `vel_pred`,
    /// `rho_pred`.
    Predict,
    /// Equation of state. Reads `rho_pred`; writes `p`, and `mu = rho nu` when the viscosity
    /// does not depend on shear (`constant_nu`).
    Eos {
        /// The kinematic viscosity of a shear-independent melt, m^2/s.
        constant_nu: Option<Real>,
    },
    /// Inflow buffer pressure from the melt in front. Reads `pos_new`, `kind`, `p`; writes the
    /// buffer's `p` and `rho_pred`.
    InflowPressure,
    /// Wall state. Reads the fluid's `pos_new`, `vel_pred`, `rho_pred`, `p`; writes the wall
    /// pressure, density, ghost velocity and Shepard sum.
    WallPressure,
    /// Velocity gradient, shear rate and viscosity. Reads `pos_new`, `vel_pred`, `rho_pred`,
    /// the wall state; writes `gdot`, `mu` (and `tau`).
    VelocityGradient,
    /// Artificial stress. Reads `p`, `tau`, `rho_pred`; writes `art`.
    ArtificialStress(ArtificialStress),
    /// Extra stress extrapolated to the walls. Reads `pos_new`, `tau`, the Shepard sums; writes
    /// the wall `tau`.
    WallStress,
    /// Momentum and continuity, one pair loop. Reads the evaluated state and the wall state;
    /// writes `acc_new`, `drho_new`.
    Momentum(MomentumVariant),
    /// XSPH velocity correction. Reads `pos_new`, `vel_pred`, `rho_pred`; writes `xsph`.
    Xsph(Real),
    /// Prescribed motion of the inflow buffer at the end of the step. Reads `pos`, `kind`,
    /// `rho_pred`; writes the buffer's `acc_new`, `drho_new`, `drho`, `rho`.
    InflowMotion,
    /// Final kick with the stability monitor, then the commit of the new state and the clock.
    /// Reads everything above; writes `pos`, `vel`, `rho`, `acc`, `drho`, the time.
    Kick,
    /// Shepard filter of the density every `every` steps. Reads `pos`, `rho`, `mass`; writes
    /// `rho`.
    DensityReinit {
        /// Steps between filters.
        every: u64,
    },
    /// Particle shift for the next drift. Reads `pos`, `vel`, `rho`, the boundary; writes
    /// `shift`.
    Shifting(Real),
    /// Buffer particles past the gate face become melt; new ones are seeded behind. Appends to
    /// every per-particle array.
    InflowRelease,
    /// The next time step from the state just committed.
    TimeStep,
    /// Implicit step: the committed state copied into the arrays the shared passes read (the
    /// wall pass), and for a Newtonian melt `mu = rho nu`. Reads `pos`, `vel`, `rho`; writes
    /// `pos_new`, `vel_pred`, `rho_pred`, `mu`.
    ImplicitState {
        /// The kinematic viscosity of a Newtonian melt, m^2/s (None: the velocity-gradient
        /// pass sets `mu`).
        nu: Option<Real>,
    },
    /// Implicit step: the step's neighbour lists (fluid-fluid and fluid-wall pairs with their
    /// kernel factors; with ghost walls, each boundary particle's fluid neighbours and ghost
    /// weights). Reads `pos`, the cell lists, the boundary, the wall Shepard sums; writes the
    /// lists.
    NeighbourList,
    /// Shear rate and viscosity of a shear-thinning melt from the implicit step's neighbour
    /// lists, with the mirrored wall velocity its viscous solve uses. Reads `vel`, `rho`, the
    /// lists and their mirror factors; writes `gdot`, `mu`.
    MirroredShear,
    /// Implicit step with a free surface or an inflow: the role of each particle in the
    /// solves (buffer, surface, interior). Reads the lists, `kind`, `rho`, `mass`; writes the
    /// roles.
    FreeSurface,
    /// Implicit step: the backward-Euler viscous predictor with the body force and the
    /// gradient of `p`. Reads `vel`, `p`, `mu`, `rho`, `mass`, the wall pressure, the lists and
    /// the warm start; writes `vel_pred` (v*) and the next warm start. Stops the run if the
    /// solve does not converge.
    ViscousPredictor,
    /// Implicit step: the pressure Poisson equation for the increment `dp`. Reads `vel_pred`,
    /// `rho`, `mass`, the wall density, the lists; writes `dp`. Stops the run if the solve does
    /// not converge.
    PressureIncrement,
    /// Implicit step: the projection `v^{n+1} = v* - dt G dp / rho`. Reads `dp`, `rho`, `mass`,
    /// the lists; writes `vel_pred`.
    Projection,
    /// Implicit step: `x^{n+1} = x^n + dt v^{n+1}`, melt carried past a wall's surface put back
    /// on it ([`crate::passes::wall_contact`]), the stability monitor, then the commit.
    /// Reads `pos`, `vel_pred`, `dp`; writes `pos`, `vel`, `p` (`+= dp`), the warm start,
    /// `pos_new` (the committed positions, for the sort), the clock.
    Advect,
}

impl Pass {
    /// Its name, as `sprue check` and the benchmarks print it.
    pub fn name(&self) -> &'static str {
        match self {
            Pass::Drift => "drift",
            Pass::Sort => "sort",
            Pass::Predict => "predict",
            Pass::Eos { .. } => "eos",
            Pass::InflowPressure => "inflow pressure",
            Pass::WallPressure => "wall pressure",
            Pass::VelocityGradient => "velocity gradient",
            Pass::ArtificialStress(_) => "artificial stress",
            Pass::WallStress => "wall stress",
            Pass::Momentum(_) => "momentum+continuity",
            Pass::Xsph(_) => "xsph",
            Pass::InflowMotion => "inflow motion",
            Pass::Kick => "kick",
            Pass::DensityReinit { .. } => "density reinit",
            Pass::Shifting(_) => "shifting",
            Pass::InflowRelease => "inflow release",
            Pass::TimeStep => "time step",
            Pass::ImplicitState { .. } => "implicit state",
            Pass::NeighbourList => "neighbour list",
            Pass::MirroredShear => "shear rate",
            Pass::FreeSurface => "free surface",
            Pass::ViscousPredictor => "viscous predictor",
            Pass::PressureIncrement => "pressure increment",
            Pass::Projection => "projection",
            Pass::Advect => "advect",
        }
    }
}

/// Which pair loop the momentum pass runs: each combination is its own monomorphised loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MomentumVariant {
    /// The consistent pressure gradient (confined flow) rather than the symmetric one.
    pub consistent: bool,
    /// The viscous term.
    pub viscous: ViscousForm,
    /// delta-SPH density diffusion.
    pub diffusion: bool,
    /// Artificial stress between fluid particles.
    pub artificial_stress: bool,
    /// Monaghan's artificial viscosity.
    pub artificial_viscosity: bool,
}

/// Which optional work a scene's step does, decided once before the time loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Features {
    /// Shear rate and viscosity are evaluated every step (shear-dependent viscosity or stress form).
    pub shear_in_step: bool,
    /// The stress form is used: extra stress per particle, extrapolated to walls.
    pub stress: bool,
    /// Artificial stress against the tensile instability.
    pub artificial_stress: bool,
    /// The extra stress tau is computed each step (the stress form, or the full-stress
    /// artificial stress).
    pub extra_stress: bool,
    /// The scene has boundary particles.
    pub walls: bool,
    /// Particles drift with the XSPH-smoothed velocity.
    pub xsph: bool,
    /// Particles are shifted down the concentration gradient after each step.
    pub shifting: bool,
    /// Boundary particles whose cell has no fluid in its stencil skip the wall pass.
    pub skip_far_boundary: bool,
    /// The scene has an inflow buffer.
    pub inflow: bool,
    /// The scene runs the implicit step (`"solver": "implicit"`).
    pub implicit: bool,
    /// The melt has a free surface (an inflow, or a cavity not full at the start).
    pub free_surface: bool,
}

impl Features {
    /// What a scene needs, with or without boundary particles and an inflow.
    pub fn of(scene: &Scene, walls: bool, inflow: bool) -> Self {
        let method = &scene.method;
        let stress = method.viscous_form == ViscousForm::Stress;
        // The full-stress artificial stress needs the extra stress every step.
        let art_tau = method.artificial_stress.is_some_and(|a| !a.from_pressure);
        Self {
            shear_in_step: stress || art_tau || scene.material.viscosity.is_shear_dependent(),
            stress,
            artificial_stress: method.artificial_stress.is_some(),
            extra_stress: stress || art_tau,
            walls,
            xsph: method.xsph > 0.0,
            shifting: method.shifting > 0.0,
            skip_far_boundary: true,
            inflow,
            implicit: scene.method.solver.implicit().is_some(),
            free_surface: inflow || scene.process.initial != crate::scene::InitialFill::Full,
        }
    }
}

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
        let c = scene.material.eos.sound_speed();
        let (dx, u_ref) = (scene.geometry.dx, scene.process.u_ref);
        Self {
            body_force: scene.process.body_force,
            density_diffusion: method.density_diffusion * kernel.h() * c,
            repulsion: if method.wall_repulsion {
                (4.0 * u_ref * u_ref, dx)
            } else {
                (0.0, 0.0)
            },
            artificial_stress: match method.artificial_stress {
                Some(a) => (1.0 / kernel.w(dx), a.n),
                None => (0.0, 0),
            },
            artificial_viscosity: match method.artificial_viscosity {
                Some((alpha, beta)) => (alpha * c, beta),
                None => (0.0, 0.0),
            },
            wall_terms: (
                if method.no_slip == crate::passes::boundary::NoSlip::Free {
                    0.0
                } else {
                    1.0
                },
                if method.artificial_viscosity_walls {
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

/// The passes of a scene's step, in order, and the parameters they share.
#[derive(Clone, Debug, PartialEq)]
pub struct Pipeline {
    passes: Vec<Pass>,
    /// Where the rate evaluation (equation of state to the inflow motion) sits in `passes`:
    /// set-up runs it alone for the initial rates.
    rates: std::ops::Range<usize>,
    /// What the scene uses.
    pub features: Features,
    /// Parameters of the pair terms.
    pub params: PairParams,
}

impl Pipeline {
    /// The pipeline of `scene` with the given features.
    pub fn new(scene: &Scene, kernel: &QuinticSpline, features: Features) -> Self {
        let (f, method) = (features, &scene.method);
        if f.implicit {
            return Self::implicit(scene, kernel, features);
        }
        let mut passes = vec![Pass::Drift, Pass::Sort, Pass::Predict];
        let start = passes.len();
        let constant_nu = (!f.shear_in_step).then(|| scene.material.viscosity.nu(0.0));
        passes.push(Pass::Eos { constant_nu });
        let mut push = |on: bool, pass: Pass| {
            if on {
                passes.push(pass)
            }
        };
        push(f.inflow, Pass::InflowPressure);
        push(f.walls, Pass::WallPressure);
        push(f.shear_in_step, Pass::VelocityGradient);
        if let Some(a) = method.artificial_stress {
            push(true, Pass::ArtificialStress(a));
        }
        push(f.stress && f.walls, Pass::WallStress);
        push(
            true,
            Pass::Momentum(MomentumVariant {
                consistent: method.pressure_form == PressureForm::Consistent,
                viscous: method.viscous_form,
                diffusion: method.density_diffusion > 0.0,
                artificial_stress: f.artificial_stress,
                artificial_viscosity: method.artificial_viscosity.is_some(),
            }),
        );
        push(f.xsph, Pass::Xsph(method.xsph));
        push(f.inflow, Pass::InflowMotion);
        let end = passes.len();
        passes.push(Pass::Kick);
        if method.density_reinit > 0 {
            passes.push(Pass::DensityReinit {
                every: method.density_reinit as u64,
            });
        }
        if f.shifting {
            passes.push(Pass::Shifting(method.shifting));
        }
        if f.inflow {
            passes.push(Pass::InflowRelease);
        }
        passes.push(Pass::TimeStep);
        Self {
            passes,
            rates: start..end,
            features,
            params: PairParams::of(scene, kernel),
        }
    }

    /// The implicit step (docs/method.md, section 20): no rate evaluation; the passes from the
    /// committed state to the next one.
    fn implicit(scene: &Scene, kernel: &QuinticSpline, features: Features) -> Self {
        let viscosity = &scene.material.viscosity;
        let mut passes = vec![Pass::ImplicitState {
            nu: (!viscosity.is_shear_dependent()).then(|| viscosity.nu(0.0)),
        }];
        if features.walls {
            passes.push(Pass::WallPressure);
        }
        // A shear-thinning melt: the viscosity of the committed velocity (lagged one step; the
        // viscous solve itself is linear), with the mirrored wall velocity of a viscous melt's
        // solve from the step's lists, or Adami's ghost velocity from the wall pass.
        let mirrored = super::implicit::mirrored_shear(scene, kernel.h());
        let shear = viscosity.is_shear_dependent();
        if shear && !mirrored {
            passes.push(Pass::VelocityGradient);
        }
        passes.push(Pass::NeighbourList);
        if shear && mirrored {
            passes.push(Pass::MirroredShear);
        }
        if features.free_surface {
            passes.push(Pass::FreeSurface);
        }
        passes.extend([
            Pass::ViscousPredictor,
            Pass::PressureIncrement,
            Pass::Projection,
        ]);
        passes.push(Pass::Advect);
        if features.inflow {
            passes.push(Pass::InflowRelease);
        }
        passes.push(Pass::Sort);
        if features.shifting {
            passes.push(Pass::Shifting(scene.method.shifting));
        }
        passes.push(Pass::TimeStep);
        Self {
            passes,
            rates: 0..0,
            features,
            params: PairParams::of(scene, kernel),
        }
    }

    /// Every pass of the step, in order.
    pub fn passes(&self) -> &[Pass] {
        &self.passes
    }

    /// The pass at `index`.
    pub(super) fn pass(&self, index: usize) -> Pass {
        self.passes[index]
    }

    /// The indices of the rate evaluation's passes.
    pub(super) fn rates(&self) -> std::ops::Range<usize> {
        self.rates.clone()
    }
}

impl std::fmt::Display for Pipeline {
    /// `drift > sort > predict > eos > ... > time step`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, p) in self.passes.iter().enumerate() {
            if i > 0 {
                f.write_str(" > ")?;
            }
            f.write_str(p.name())?;
        }
        Ok(())
    }
}
