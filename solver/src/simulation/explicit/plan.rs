//! The explicit step's plan: which passes it runs, in which order, with their parameters,
//! decided once per scene so that a scene pays only for what it uses.

use crate::math::Real;
use crate::passes::artificial_stress::ArtificialStress;
use crate::passes::momentum::{PressureForm, ViscousForm};
use crate::scene::{ExplicitOptions, Scene};

/// One pass of the explicit step. The arrays named are the simulation's: the fluid's `pos`, `vel`,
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
}

impl Features {
    /// What a scene needs, with or without boundary particles and an inflow.
    pub fn of(scene: &Scene, options: &ExplicitOptions, walls: bool, inflow: bool) -> Self {
        let method = &scene.method;
        let stress = method.viscous_form == ViscousForm::Stress;
        // The full-stress artificial stress needs the extra stress every step.
        let art_tau = options.artificial_stress.is_some_and(|a| !a.from_pressure);
        Self {
            shear_in_step: stress || art_tau || scene.material.viscosity.is_shear_dependent(),
            stress,
            artificial_stress: options.artificial_stress.is_some(),
            extra_stress: stress || art_tau,
            walls,
            xsph: options.xsph > 0.0,
            shifting: method.shifting > 0.0,
            skip_far_boundary: true,
            inflow,
        }
    }
}

/// The passes of a scene's explicit step, in order.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    passes: Vec<Pass>,
    /// Where the rate evaluation (equation of state to the inflow motion) sits in `passes`:
    /// set-up runs it alone for the initial rates.
    rates: std::ops::Range<usize>,
    /// What the scene uses.
    pub features: Features,
}

impl Plan {
    /// The plan of `scene` with the given features.
    pub fn new(scene: &Scene, options: &ExplicitOptions, features: Features) -> Self {
        let (f, method, o) = (features, &scene.method, options);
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
        if let Some(a) = o.artificial_stress {
            push(true, Pass::ArtificialStress(a));
        }
        push(f.stress && f.walls, Pass::WallStress);
        push(
            true,
            Pass::Momentum(MomentumVariant {
                consistent: method.pressure_form == PressureForm::Consistent,
                viscous: method.viscous_form,
                diffusion: o.density_diffusion > 0.0,
                artificial_stress: f.artificial_stress,
                artificial_viscosity: o.artificial_viscosity.is_some(),
            }),
        );
        push(f.xsph, Pass::Xsph(o.xsph));
        push(f.inflow, Pass::InflowMotion);
        let end = passes.len();
        passes.push(Pass::Kick);
        if o.density_reinit > 0 {
            passes.push(Pass::DensityReinit {
                every: o.density_reinit as u64,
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
        }
    }

    /// Every pass of the step, in order.
    pub fn passes(&self) -> &[Pass] {
        &self.passes
    }

    /// The pass at `index`.
    pub fn pass(&self, index: usize) -> Pass {
        self.passes[index]
    }

    /// The indices of the rate evaluation's passes.
    pub fn rates(&self) -> std::ops::Range<usize> {
        self.rates.clone()
    }
}
