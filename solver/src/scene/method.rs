//! How the equations are discretised, stepped and kept stable: the forms of the pressure and
//! viscous terms, the walls, the optional corrections, the time-step factors, the stability
//! bound.

use super::error::Check;
use super::raw::{ArtificialStressFrom, RawScene, RawSlip};
use super::{SceneError, Solver};
use crate::forms::ArtificialStress;
use crate::forms::NoSlip;
use crate::forms::{PressureForm, ViscousForm};
use crate::math::Real;
use crate::timestep::TimeStepFactors;

/// How the equations are discretised, stepped and kept stable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Method {
    /// The time integrator: explicit (default) or implicit.
    pub solver: Solver,
    /// Pressure-gradient form.
    pub pressure_form: PressureForm,
    /// Viscous-term form.
    pub viscous_form: ViscousForm,
    /// No-slip treatment at walls.
    pub no_slip: NoSlip,
    /// Coefficient A of the particle shift `-A h |v| dt grad C` after each step (0: off).
    pub shifting: Real,
    /// Time-step safety factors.
    pub time_step: TimeStepFactors,
    /// Largest `|rho/rho0 - 1|` before the run is stopped as unstable.
    pub max_density_error: Real,
}

/// The explicit step's own options: its stabilisers and wall terms. The JSON keeps them at the
/// top level (`xsph`, `density_diffusion`, `walls.repulsion`, ...); an implicit scene that sets
/// one is refused with the field, and the implicit step's type has no place for them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExplicitOptions {
    /// Lennard-Jones repulsion from the wall layer.
    pub wall_repulsion: bool,
    /// Whether the wall pressure may be negative (false: clamped at zero).
    pub wall_tension: bool,
    /// delta of the delta-SPH density diffusion (0: off).
    pub density_diffusion: Real,
    /// XSPH factor epsilon of the drift velocity (0: off).
    pub xsph: Real,
    /// Steps between Shepard re-initialisations of the density (0: off).
    pub density_reinit: u32,
    /// Artificial stress against the tensile instability (off: None).
    pub artificial_stress: Option<ArtificialStress>,
    /// Monaghan's artificial viscosity (alpha, beta) for approaching pairs (off: None).
    pub artificial_viscosity: Option<(Real, Real)>,
    /// Whether the artificial viscosity acts on fluid-wall pairs too (never with free slip).
    pub artificial_viscosity_walls: bool,
}

impl Default for ExplicitOptions {
    /// Every stabiliser off, walls that may pull.
    fn default() -> Self {
        Self {
            wall_repulsion: false,
            wall_tension: true,
            density_diffusion: 0.0,
            xsph: 0.0,
            density_reinit: 0,
            artificial_stress: None,
            artificial_viscosity: None,
            artificial_viscosity_walls: false,
        }
    }
}

/// The explicit step's options the scene file sets, by their JSON paths.
fn explicit_options_given(raw: &RawScene) -> Vec<&'static str> {
    let set = [
        ("density_diffusion", raw.density_diffusion != 0.0),
        ("xsph", raw.xsph != 0.0),
        ("density_reinit", raw.density_reinit != 0),
        ("walls.repulsion", raw.walls.repulsion),
        ("walls.tension", !raw.walls.tension),
        ("artificial_stress", raw.artificial_stress.is_some()),
        ("artificial_viscosity", raw.artificial_viscosity.is_some()),
    ];
    set.iter().filter(|(_, on)| *on).map(|(f, _)| *f).collect()
}

/// The time-step factors and the density-error bound, `(time_step, max_density_error)`:
/// checked before the output and the fill, [`Method::from_raw`] the rest after them.
pub(super) fn stepping(
    ck: &Check<'_>,
    raw: &RawScene,
) -> Result<(TimeStepFactors, Real), SceneError> {
    let ts = &raw.time_step;
    let time_step = TimeStepFactors {
        cfl: unit_factor(ck, "time_step.cfl", ts.cfl)?,
        viscous: unit_factor(ck, "time_step.viscous", ts.viscous)?,
        force: unit_factor(ck, "time_step.force", ts.force)?,
    };
    let max_density_error = ck.positive(
        "stability.max_density_error",
        raw.stability.max_density_error,
        "the density-error bound",
    )?;
    Ok((time_step, max_density_error))
}

impl Method {
    /// The method of the scene, with the step factors of [`stepping`].
    pub(super) fn from_raw(
        ck: &Check<'_>,
        raw: &RawScene,
        (time_step, max_density_error): (TimeStepFactors, Real),
        solver: Solver,
    ) -> Result<Self, SceneError> {
        let shifting = ck.non_negative(
            "shifting",
            raw.shifting,
            "the shifting coefficient A (2 is usual)",
        )?;
        if shifting > 10.0 {
            return Err(ck.fail(
                "shifting",
                shifting,
                "a shifting coefficient above 10 moves particles further than they travel; 2 is usual",
            ));
        }
        let no_slip = no_slip(ck, raw, &solver)?;
        let pressure_form = PressureForm::from(raw.momentum.pressure);
        let solver = match solver {
            Solver::Explicit(_) => {
                Solver::Explicit(explicit_options(ck, raw, no_slip, pressure_form)?)
            }
            Solver::Implicit(settings) => {
                if let Some(&field) = explicit_options_given(raw).first() {
                    return Err(ck.fail(
                        field,
                        "set",
                        format!(
                            "solver = implicit does not yet support {field}, one of the explicit \
                             step's options: remove it, or use solver = explicit"
                        ),
                    ));
                }
                Solver::Implicit(settings)
            }
        };
        Ok(Self {
            solver,
            pressure_form,
            viscous_form: raw.momentum.viscosity.into(),
            no_slip,
            shifting,
            time_step,
            max_density_error,
        })
    }
}

/// The walls' no-slip: the implicit step's viscous solve holds the melt at the surface itself
/// with the mirrored velocity (docs/method.md, section 20); the explicit step keeps Adami's
/// ghost velocity.
fn no_slip(ck: &Check<'_>, raw: &RawScene, solver: &Solver) -> Result<NoSlip, SceneError> {
    let no_slip = match (raw.walls.slip, raw.walls.no_slip) {
        (RawSlip::NoSlip, Some(n)) => n.into(),
        (RawSlip::NoSlip, None) if solver.implicit().is_some() => NoSlip::Mirror,
        (RawSlip::NoSlip, None) => NoSlip::Ghost,
        (RawSlip::Free, None) => NoSlip::Free,
        (RawSlip::Free, Some(n)) => {
            return Err(ck.fail(
                "walls.no_slip",
                format!("{n:?}").to_lowercase(),
                "says how walls hold the fluid back, and walls.slip = \"free\" says they do \
                     not: give one of them",
            ))
        }
    };
    if no_slip == NoSlip::Mirror && solver.implicit().is_none() {
        return Err(ck.fail(
            "walls.no_slip",
            "mirror",
            "the mirrored wall velocity is the implicit step's (solver = \"implicit\"); the \
                 explicit step's walls are \"ghost\" or \"zero\"",
        ));
    }
    Ok(no_slip)
}

/// The explicit step's options, each checked.
fn explicit_options(
    ck: &Check<'_>,
    raw: &RawScene,
    no_slip: NoSlip,
    pressure_form: PressureForm,
) -> Result<ExplicitOptions, SceneError> {
    let density_diffusion = ck.non_negative(
        "density_diffusion",
        raw.density_diffusion,
        "the delta-SPH coefficient delta (0.1 is usual)",
    )?;
    if density_diffusion > 1.0 {
        return Err(ck.fail(
            "density_diffusion",
            density_diffusion,
            "delta above 1 over-diffuses the density; 0.1 is usual",
        ));
    }
    let xsph = ck.non_negative("xsph", raw.xsph, "the XSPH factor epsilon (0.5 is usual)")?;
    if xsph > 1.0 {
        return Err(ck.fail(
            "xsph",
            xsph,
            "an XSPH factor above 1 moves particles faster than their neighbours; 0.5 is usual",
        ));
    }
    let (artificial_stress, artificial_viscosity) = artificial(ck, raw)?;
    if pressure_form == PressureForm::Consistent
        && (artificial_stress.is_some() || artificial_viscosity.is_some())
    {
        return Err(ck.fail(
            "momentum.pressure",
            "consistent",
            "the consistent pressure form is for confined flow; artificial stress and \
             artificial viscosity belong to free-surface flow with the symmetric form: set \
             momentum.pressure = \"symmetric\"",
        ));
    }
    Ok(ExplicitOptions {
        artificial_viscosity_walls: raw.artificial_viscosity.as_ref().is_some_and(|a| a.walls)
            && no_slip != NoSlip::Free,
        wall_repulsion: raw.walls.repulsion,
        wall_tension: raw.walls.tension,
        density_diffusion,
        xsph,
        density_reinit: raw.density_reinit,
        artificial_stress,
        artificial_viscosity,
    })
}

/// Artificial stress and artificial viscosity, each checked.
#[allow(clippy::type_complexity)]
fn artificial(
    ck: &Check<'_>,
    raw: &RawScene,
) -> Result<(Option<ArtificialStress>, Option<(Real, Real)>), SceneError> {
    let artificial_stress = match &raw.artificial_stress {
        None => None,
        Some(a) => {
            if !(a.eps > 0.0 && a.eps <= 1.0) {
                return Err(ck.fail(
                    "artificial_stress.eps",
                    a.eps,
                    "must lie in (0, 1]; 0.2-0.3 is usual (Monaghan 2000)",
                ));
            }
            if !(a.n >= 1.0 && a.n <= 8.0 && a.n.fract() == 0.0) {
                return Err(ck.fail(
                    "artificial_stress.n",
                    a.n,
                    "must be a whole number from 1 to 8; 4 is usual",
                ));
            }
            Some(ArtificialStress {
                eps: a.eps as Real,
                n: a.n as i32,
                from_pressure: a.from == ArtificialStressFrom::Pressure,
            })
        }
    };
    let artificial_viscosity = match &raw.artificial_viscosity {
        None => None,
        Some(av) => {
            let alpha = ck.non_negative(
                "artificial_viscosity.alpha",
                av.alpha,
                "alpha (0.01-0.1 is usual)",
            )?;
            let beta =
                ck.non_negative("artificial_viscosity.beta", av.beta, "beta (0 or 2 alpha)")?;
            Some((alpha, beta))
        }
    };
    Ok((artificial_stress, artificial_viscosity))
}

fn unit_factor(ck: &Check<'_>, field: &str, v: f64) -> Result<Real, SceneError> {
    if v.is_finite() && v > 0.0 && v <= 1.0 {
        Ok(v as Real)
    } else {
        Err(ck.fail(field, v, "a time-step factor must lie in (0, 1]"))
    }
}
