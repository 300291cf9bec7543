//! The figures of a scheme's linear solves (the implicit step's): iterations and residuals of its solves, per frame and over the
//! run, and the counts `summary.json` reports.

use crate::krylov;

/// Which Krylov method solves the viscous predictor: set by the walls' no-slip treatment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ViscousSolver {
    /// Conjugate gradients: zero wall velocity, a symmetric system.
    Cg,
    /// BiCGStab: the ghost velocity inside the product, a non-symmetric system.
    BiCgStab,
}

impl ViscousSolver {
    /// `"cg"` or `"bicgstab"`.
    pub fn name(self) -> &'static str {
        match self {
            ViscousSolver::Cg => "cg",
            ViscousSolver::BiCgStab => "bicgstab",
        }
    }
}

/// Iteration counts and final residuals of the implicit solves over a run of steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolveFigures {
    /// Steps counted.
    pub steps: u64,
    /// Viscous solve: iterations summed over the steps, the most in one step, the residuals
    /// summed, the largest.
    pub viscous_iterations: u64,
    /// The most iterations of one viscous solve.
    pub viscous_max: u32,
    /// Sum of the viscous solves' final relative residuals.
    pub viscous_residual_sum: f64,
    /// The largest final relative residual of a viscous solve.
    pub viscous_residual_max: f64,
    /// Pressure solve: iterations summed over the steps.
    pub pressure_iterations: u64,
    /// The most iterations of one pressure solve.
    pub pressure_max: u32,
    /// Sum of the pressure solves' final relative residuals.
    pub pressure_residual_sum: f64,
    /// The largest final relative residual of a pressure solve.
    pub pressure_residual_max: f64,
    /// Iterations of the solves that take the density part out of the pressure (free-surface
    /// scenes), summed over the steps.
    pub density_iterations: u64,
    /// Iterations of the coarse solves inside the pressure solves' two-level preconditioner
    /// ([`crate::two_level`]), summed over the steps.
    #[serde(default)]
    pub coarse_iterations: u64,
}

impl SolveFigures {
    pub(crate) fn add(
        &mut self,
        viscous: &krylov::Report,
        pressure: &krylov::Report,
        density: &krylov::Report,
        coarse: u64,
    ) {
        self.steps += 1;
        self.coarse_iterations += coarse;
        self.density_iterations += density.iterations as u64;
        self.viscous_iterations += viscous.iterations as u64;
        self.viscous_max = self.viscous_max.max(viscous.iterations);
        self.viscous_residual_sum += viscous.residual as f64;
        self.viscous_residual_max = self.viscous_residual_max.max(viscous.residual as f64);
        self.pressure_iterations += pressure.iterations as u64;
        self.pressure_max = self.pressure_max.max(pressure.iterations);
        self.pressure_residual_sum += pressure.residual as f64;
        self.pressure_residual_max = self.pressure_residual_max.max(pressure.residual as f64);
    }

    /// Mean iterations of a viscous solve.
    pub fn viscous_mean(&self) -> f64 {
        self.viscous_iterations as f64 / self.steps.max(1) as f64
    }
    /// Mean final relative residual of a viscous solve.
    pub fn viscous_residual_mean(&self) -> f64 {
        self.viscous_residual_sum / self.steps.max(1) as f64
    }
    /// Mean iterations of a pressure solve.
    pub fn pressure_mean(&self) -> f64 {
        self.pressure_iterations as f64 / self.steps.max(1) as f64
    }
    /// Mean final relative residual of a pressure solve.
    pub fn pressure_residual_mean(&self) -> f64 {
        self.pressure_residual_sum / self.steps.max(1) as f64
    }
}

/// The implicit step's figures: since the last frame, and over the run.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolveLog {
    /// The steps since the last frame.
    pub frame: SolveFigures,
    /// Every step of the run.
    pub total: SolveFigures,
    /// The viscous solver.
    pub viscous_solver: Option<ViscousSolver>,
    /// Fluid-fluid pairs of the last neighbour list.
    pub fluid_pairs: usize,
    /// Aggregates of the last step's two-level preconditioner (0: Jacobi alone).
    #[serde(default)]
    pub aggregates: usize,
    /// Fluid-wall pairs of the last neighbour list.
    pub wall_pairs: usize,
    /// Steps whose pressure kept the density part of its increment (its solve did not
    /// converge).
    pub density_fallbacks: u64,
    /// Particles put back on a wall's surface after an advection, summed over the steps
    /// ([`crate::passes::wall_contact`]).
    pub wall_contacts: u64,
}
