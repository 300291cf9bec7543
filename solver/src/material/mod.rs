//! Constitutive laws of the melt: equation of state and viscosity.

mod eos;
mod viscosity;

pub use eos::EquationOfState;
pub use viscosity::ViscosityModel;
