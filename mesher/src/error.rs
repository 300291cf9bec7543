//! Errors of the mesher.

/// Why a lattice could not be laid over a cavity.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MesherError {
    /// The spacing is not a positive finite length.
    #[error("particle spacing dx = {dx} m must be a positive, finite length")]
    BadSpacing {
        /// The spacing given, m.
        dx: f64,
    },
    /// A periodic axis must hold a whole number of lattice spacings.
    #[error(
        "the period along {axis} ({period} m) is not a whole number of spacings dx = {dx} m \
         ({ratio:.4} spacings); choose dx = period / n"
    )]
    PeriodNotMultiple {
        /// Axis name, `x`, `y` or `z`.
        axis: char,
        /// Period, m.
        period: f64,
        /// Spacing, m.
        dx: f64,
        /// period / dx.
        ratio: f64,
    },
    /// Too few nodes fall inside the cavity for a meaningful simulation.
    #[error("only {fluid} lattice nodes fall inside the cavity at dx = {dx} m; use a smaller dx")]
    TooFewFluidNodes {
        /// Cavity nodes found.
        fluid: usize,
        /// Spacing, m.
        dx: f64,
    },
}
