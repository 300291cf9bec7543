//! The floating-point type of the solver and its vector aliases, chosen once for the crate.
//!
//! `Real` is `f64` unless the `f32` feature is on, so that the precision can be measured
//! against run time without touching the passes.

/// The solver's floating-point type.
#[cfg(not(feature = "f32"))]
pub type Real = f64;
/// The solver's floating-point type.
#[cfg(feature = "f32")]
pub type Real = f32;

/// Name of [`Real`], for reports.
pub const REAL_NAME: &str = if cfg!(feature = "f32") { "f32" } else { "f64" };

/// A 3-vector of [`Real`].
pub type Vec3 = nalgebra::Vector3<Real>;
/// A 3x3 matrix of [`Real`].
pub type Mat3 = nalgebra::Matrix3<Real>;

/// Converts a mesher position (always f64) to a solver vector.
pub fn vec3(p: [f64; 3]) -> Vec3 {
    Vec3::new(p[0] as Real, p[1] as Real, p[2] as Real)
}
