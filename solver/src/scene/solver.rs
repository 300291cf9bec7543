//! `"solver"`: which time integrator a scene runs, and the implicit one's solver settings.
//!
//! ```json
//! "solver": "implicit"
//! "solver": { "kind": "implicit", "tolerance": 1e-6, "max_iterations": 2000, "rotational": true,
//!             "bulk_modulus": 1e9, "preconditioner": "two_level" }
//! ```
//!
//! Absent, or `"explicit"`: the weakly compressible leapfrog step (docs/method.md, section 17).
//! `"implicit"`: the incremental pressure-correction step for very viscous confined flow
//! (docs/method.md, section 20). Its own raw struct and rules live here, apart from the rest of
//! the scene.

use super::{PressureForm, Scene, SceneError, ViscousForm};
use crate::math::Real;
use serde::de::Error as _;
use serde::{Deserialize, Deserializer};

/// Default tolerance of both linear solves (relative residuals, docs/method.md section 20).
pub const DEFAULT_TOLERANCE: f64 = 1e-6;
/// Default cap on the iterations of each linear solve.
pub const DEFAULT_MAX_ITERATIONS: u32 = 2000;
/// Default bulk modulus of the melt, Pa: polymer melts are 1-2 GPa (PP about 1 GPa at 230 C).
pub const DEFAULT_BULK_MODULUS: f64 = 1e9;

/// The `"solver"` field as written: a name, or an object with the kind and its settings.
#[derive(Debug, Clone, PartialEq)]
pub struct RawSolver {
    /// `explicit` or `implicit`.
    pub kind: SolverKind,
    /// Relative residual at which the implicit step's solves stop.
    pub tolerance: Option<f64>,
    /// Most iterations of each of the implicit step's solves.
    pub max_iterations: Option<u32>,
    /// The rotational pressure correction (default true).
    pub rotational: Option<bool>,
    /// The melt's bulk modulus, Pa.
    pub bulk_modulus: Option<f64>,
    /// The pressure solves' preconditioner.
    pub preconditioner: Option<Preconditioner>,
}

/// The preconditioner of the implicit step's pressure solves (docs/method.md, section 20).
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Preconditioner {
    /// Jacobi (the inverse diagonal): its iterations grow with the melt's length in particles.
    Jacobi,
    /// Jacobi plus a coarse correction on aggregates of particles ([`crate::two_level`]), with
    /// a free surface or an inflow; a confined scene (no Dirichlet row) keeps Jacobi.
    #[default]
    TwoLevel,
}

/// Which integrator.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum SolverKind {
    /// Weakly compressible, explicit leapfrog.
    #[default]
    Explicit,
    /// Incremental pressure correction: implicit viscosity, pressure Poisson equation.
    Implicit,
}

/// The object form of `"solver"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSolverObject {
    kind: SolverKind,
    tolerance: Option<f64>,
    max_iterations: Option<u32>,
    rotational: Option<bool>,
    bulk_modulus: Option<f64>,
    preconditioner: Option<Preconditioner>,
}

impl<'de> Deserialize<'de> for RawSolver {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let value = serde_json::Value::deserialize(d)?;
        let object = match value {
            serde_json::Value::String(_) => {
                let kind = SolverKind::deserialize(value).map_err(D::Error::custom)?;
                return Ok(Self {
                    kind,
                    tolerance: None,
                    max_iterations: None,
                    rotational: None,
                    bulk_modulus: None,
                    preconditioner: None,
                });
            }
            serde_json::Value::Object(_) => {
                RawSolverObject::deserialize(value).map_err(D::Error::custom)?
            }
            other => {
                return Err(D::Error::custom(format!(
                    "expected \"explicit\", \"implicit\" or an object such as {{\"kind\": \
                     \"implicit\", \"tolerance\": 1e-6, \"max_iterations\": 2000}}, found {other}"
                )))
            }
        };
        Ok(Self {
            kind: object.kind,
            tolerance: object.tolerance,
            max_iterations: object.max_iterations,
            rotational: object.rotational,
            bulk_modulus: object.bulk_modulus,
            preconditioner: object.preconditioner,
        })
    }
}

/// The time integrator of a validated scene.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Solver {
    /// Weakly compressible, explicit kick-drift-kick leapfrog.
    #[default]
    Explicit,
    /// Incremental pressure correction for confined, very viscous flow.
    Implicit(ImplicitSettings),
}

impl Solver {
    /// The implicit settings, if the scene runs the implicit step.
    pub fn implicit(&self) -> Option<&ImplicitSettings> {
        match self {
            Solver::Explicit => None,
            Solver::Implicit(s) => Some(s),
        }
    }

    /// `"explicit"` or `"implicit"`.
    pub fn name(&self) -> &'static str {
        match self {
            Solver::Explicit => "explicit",
            Solver::Implicit(_) => "implicit",
        }
    }
}

/// The implicit step's linear-solver settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImplicitSettings {
    /// Relative residual at which each solve stops.
    pub tolerance: Real,
    /// Most iterations of each solve before the run stops as not converged.
    pub max_iterations: u32,
    /// The rotational pressure correction: the pressure's increment is the projection's less
    /// `mu div v*` (Timmermans, Minev & Van de Vosse 1996).
    pub rotational: bool,
    /// The melt's bulk modulus `K`, Pa, with a free surface or an inflow: the pressure equation
    /// carries the compressibility `dp / (K dt^2)`, which keeps it regular when the last of the
    /// front meets the walls (a cavity filled, still fed by the gate, packs).
    pub bulk_modulus: Real,
    /// The pressure solves' preconditioner.
    pub preconditioner: Preconditioner,
}

fn invalid(file: &str, field: &str, value: impl std::fmt::Display, rule: &str) -> SceneError {
    SceneError::Invalid {
        file: file.to_string(),
        field: field.to_string(),
        value: value.to_string(),
        rule: rule.to_string(),
    }
}

/// The field's own rules.
pub(super) fn validate(raw: Option<&RawSolver>, file: &str) -> Result<Solver, SceneError> {
    let Some(raw) = raw else {
        return Ok(Solver::Explicit);
    };
    if raw.kind == SolverKind::Explicit {
        if raw.tolerance.is_some()
            || raw.max_iterations.is_some()
            || raw.rotational.is_some()
            || raw.bulk_modulus.is_some()
            || raw.preconditioner.is_some()
        {
            return Err(invalid(
                file,
                "solver",
                "explicit with implicit settings",
                "the explicit step solves no linear system: remove solver.tolerance, \
                 solver.max_iterations, solver.rotational, solver.bulk_modulus and \
                 solver.preconditioner, or set \
                 solver.kind = \"implicit\"",
            ));
        }
        return Ok(Solver::Explicit);
    }
    let tolerance = raw.tolerance.unwrap_or(DEFAULT_TOLERANCE);
    if !(tolerance.is_finite() && tolerance > 0.0 && tolerance < 1.0) {
        return Err(invalid(
            file,
            "solver.tolerance",
            tolerance,
            "the relative residual of the implicit solves must lie in (0, 1); 1e-6 is the default",
        ));
    }
    let max_iterations = raw.max_iterations.unwrap_or(DEFAULT_MAX_ITERATIONS);
    if max_iterations == 0 {
        return Err(invalid(
            file,
            "solver.max_iterations",
            max_iterations,
            "each implicit solve needs at least one iteration; 2000 is the default",
        ));
    }
    let bulk_modulus = raw.bulk_modulus.unwrap_or(DEFAULT_BULK_MODULUS);
    if !(bulk_modulus.is_finite() && bulk_modulus > 0.0) {
        return Err(invalid(
            file,
            "solver.bulk_modulus",
            bulk_modulus,
            "the melt's bulk modulus must be a positive number of pascals; polymer melts are \
             1e9-2e9",
        ));
    }
    Ok(Solver::Implicit(ImplicitSettings {
        tolerance: tolerance as Real,
        max_iterations,
        rotational: raw.rotational.unwrap_or(true),
        bulk_modulus: bulk_modulus as Real,
        preconditioner: raw.preconditioner.unwrap_or_default(),
    }))
}

/// What the implicit step does not yet do, refused with the field to change: it runs the Morris
/// viscous form and the consistent pressure gradient, without the explicit step's stabilisers.
pub(super) fn check_supported(scene: &Scene) -> Result<(), SceneError> {
    if scene.method.solver.implicit().is_none() {
        return Ok(());
    }
    let file = scene.source.as_str();
    let no = |field: &str, value: &str, what: &str| {
        Err(invalid(
            file,
            field,
            value,
            &format!("solver = implicit does not yet support {what}"),
        ))
    };
    if scene.method.viscous_form != ViscousForm::Morris {
        return no(
            "momentum.viscosity",
            &format!("{:?}", scene.method.viscous_form).to_lowercase(),
            "this viscous form: its viscous operator is the Morris form; set \
             momentum.viscosity = \"morris\"",
        );
    }
    if scene.method.no_slip == crate::passes::boundary::NoSlip::Free {
        return no(
            "walls.slip",
            "free",
            "free-slip walls: its viscous solve holds the fluid at the walls",
        );
    }
    if scene.method.pressure_form != PressureForm::Consistent {
        return no(
            "momentum.pressure",
            "symmetric",
            "the symmetric pressure gradient: it projects with the consistent gradient; set \
             momentum.pressure = \"consistent\"",
        );
    }
    // Free-surface and stabilisation terms of the explicit step; `walls.tension = false`
    // clamps the wall pressure at zero, which the implicit step's zero-mean pressure is not.
    let m = &scene.method;
    let explicit_only: [(&str, bool); 5] = [
        ("density_diffusion", m.density_diffusion > 0.0),
        ("xsph", m.xsph > 0.0),
        ("density_reinit", m.density_reinit > 0),
        ("walls.repulsion", m.wall_repulsion),
        ("walls.tension", !m.wall_tension),
    ];
    for (field, on) in explicit_only {
        if on {
            return no(
                field,
                "set",
                &format!("{field}: remove it, or use solver = explicit"),
            );
        }
    }
    Ok(())
}
