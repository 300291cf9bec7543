//! The melt: reference density, viscosity law, equation of state.

use super::error::Check;
use super::raw::{RawEos, RawScene, RawViscosity};
use super::SceneError;
use crate::material::{EquationOfState, ViscosityModel};
use crate::math::Real;

/// The melt.
#[derive(Clone, Debug)]
pub struct Material {
    /// Reference density, kg/m^3.
    pub rho0: Real,
    /// Viscosity law.
    pub viscosity: ViscosityModel,
    /// Equation of state (with `rho0`).
    pub eos: EquationOfState,
}

/// The reference density and the viscosity law of `fluid`, checked before the process the
/// equation of state is then checked against.
pub(super) fn fluid(ck: &Check<'_>, raw: &RawScene) -> Result<(Real, ViscosityModel), SceneError> {
    let rho0 = ck.positive(
        "fluid.rho0",
        raw.fluid.rho0,
        "the reference density (kg/m^3)",
    )?;
    let viscosity = match raw.fluid.viscosity {
        RawViscosity::Newtonian { nu } => ViscosityModel::Newtonian {
            nu: ck.non_negative("fluid.viscosity.nu", nu, "the kinematic viscosity (m^2/s)")?,
        },
        RawViscosity::Cross { nu0, nu_inf, k, m } => {
            let nu0 = ck.positive(
                "fluid.viscosity.nu0",
                nu0,
                "the zero-shear viscosity (m^2/s)",
            )?;
            let nu_inf = ck.non_negative(
                "fluid.viscosity.nu_inf",
                nu_inf,
                "the infinite-shear viscosity (m^2/s)",
            )?;
            if nu_inf > nu0 {
                return Err(ck.fail(
                    "fluid.viscosity.nu_inf",
                    nu_inf,
                    format!("a shear-thinning fluid needs nu_inf <= nu0 (= {nu0})"),
                ));
            }
            let k = ck.non_negative("fluid.viscosity.k", k, "the Cross time constant (s)")?;
            let m = ck.positive("fluid.viscosity.m", m, "the Cross rate index")?;
            ViscosityModel::Cross { nu0, nu_inf, k, m }
        }
    };
    Ok((rho0, viscosity))
}

impl Material {
    /// The melt of [`fluid`] with its equation of state.
    pub(super) fn from_raw(
        ck: &Check<'_>,
        raw: &RawScene,
        (rho0, viscosity): (Real, ViscosityModel),
    ) -> Result<Self, SceneError> {
        let eos = match raw.eos {
            RawEos::Linear { c } => {
                let c = ck.positive("eos.c", c, "the speed of sound (m/s)")?;
                EquationOfState::Linear { rho0, c }
            }
            RawEos::Quadratic { c } => {
                let c = ck.positive("eos.c", c, "the speed of sound (m/s)")?;
                EquationOfState::Quadratic { rho0, c }
            }
        };
        Ok(Self {
            rho0,
            viscosity,
            eos,
        })
    }
}
