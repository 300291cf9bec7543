//! The discretisation choices a scene names and the passes implement: the forms of the
//! pressure and viscous terms, the walls' no-slip, the artificial stress. Configuration
//! (`scene/`) and physics (`passes/`) both use these types; neither defines them for the other.

use crate::math::Real;

/// The pressure-gradient form of the momentum equation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PressureForm {
    /// `-sum m_b (p_a/rho_a^2 + p_b/rho_b^2) grad W`: conserves momentum (the paper's).
    Symmetric,
    /// `-sum m_b (p_b - p_a)/(rho_a rho_b) grad W`: blind to a uniform pressure.
    Consistent,
}

/// The viscous term of the momentum equation (the momentum pass takes it as a compile-time
/// constant).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViscousForm {
    /// Morris et al. (1997) Laplacian form.
    Morris,
    /// Monaghan-Cleary-Gingold central pair force: conserves angular momentum, so a free
    /// surface in rigid rotation (a bending jet) feels no viscous drag.
    Central,
    /// Divergence of the extra stress `tau = 2 mu d` (the paper's).
    Stress,
}

impl ViscousForm {
    /// How much faster than `nu k^2` the form damps its fastest mode, for the viscous time step.
    /// The central form tends to `nu (lap v + 2 grad div v)`: a longitudinal wave decays at
    /// `3 nu k^2`, so its stable step is a third of the Morris form's (measured: the Re = 0.25
    /// jet at the Morris form's viscous step grew a lateral wobble at its falling tip, 0.65 D at
    /// 0.075 s, and blew up at 0.107 s; with a third of the step it stays straight).
    pub fn fastest_decay(self) -> Real {
        match self {
            ViscousForm::Central => 3.0,
            ViscousForm::Morris | ViscousForm::Stress => 1.0,
        }
    }
}

/// How the boundary enforces no-slip in the viscous terms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoSlip {
    /// Adami's ghost velocity, mirrored from the fluid's Shepard average.
    Ghost,
    /// Boundary particles keep zero velocity (Morris et al. 1997).
    Zero,
    /// The implicit step's viscous solve: each wall pair takes the velocity that extrapolates
    /// the fluid particle's linearly to zero on the mold surface, from the two distances to
    /// it (Morris et al. 1997, their artificial boundary velocity). Elsewhere (the wall
    /// pass, the shear rate) it acts as [`NoSlip::Ghost`].
    Mirror,
    /// Free slip: no viscous or artificial-viscosity force from the walls (the pressure alone
    /// keeps the fluid out), and the ghost velocity is the fluid's own average, so the shear
    /// rate sees no wall shear either.
    Free,
}

/// Coefficients of the artificial stress.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArtificialStress {
    /// Strength, eps (0.2-0.3).
    pub eps: Real,
    /// Exponent n of `f_ab = W(r) / W(dx)`.
    pub n: i32,
    /// Build `R` from the pressure alone rather than the full stress.
    pub from_pressure: bool,
}
