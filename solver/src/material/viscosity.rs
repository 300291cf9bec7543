//! Kinematic viscosity as a function of shear rate (generalised Newtonian fluid).

use crate::math::Real;

/// Kinematic viscosity law `nu(gdot)`, m^2/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ViscosityModel {
    /// Constant viscosity.
    Newtonian {
        /// Kinematic viscosity, m^2/s.
        nu: Real,
    },
    /// Cross model: `nu = nu_inf + (nu0 - nu_inf) / (1 + (k gdot)^m)`.
    Cross {
        /// Zero-shear viscosity, m^2/s.
        nu0: Real,
        /// Infinite-shear viscosity, m^2/s.
        nu_inf: Real,
        /// Time constant, s.
        k: Real,
        /// Rate index, dimensionless.
        m: Real,
    },
}

impl ViscosityModel {
    /// Kinematic viscosity at shear rate `gdot` (1/s).
    #[inline(always)]
    pub fn nu(&self, gdot: Real) -> Real {
        match *self {
            Self::Newtonian { nu } => nu,
            Self::Cross { nu0, nu_inf, k, m } => {
                let kg = k * gdot;
                // powf is the expensive part: skip it for the common m = 1.
                let t = if m == 1.0 { kg } else { kg.powf(m) };
                nu_inf + (nu0 - nu_inf) / (1.0 + t)
            }
        }
    }

    /// The largest viscosity the law can give (its zero-shear value), m^2/s: it bounds the
    /// viscous time step.
    pub fn nu_max(&self) -> Real {
        match *self {
            Self::Newtonian { nu } => nu,
            Self::Cross { nu0, .. } => nu0,
        }
    }

    /// Whether the viscosity depends on the shear rate.
    pub fn is_shear_dependent(&self) -> bool {
        matches!(self, Self::Cross { k, .. } if *k > 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cross_limits_and_midpoint() {
        let c = ViscosityModel::Cross {
            nu0: 1e-3,
            nu_inf: 1e-5,
            k: 0.01,
            m: 0.7,
        };
        assert_eq!(c.nu(0.0), 1e-3);
        assert!(
            (c.nu(1e12) - 1e-5) / 1e-5 < 1e-3,
            "high-shear limit {}",
            c.nu(1e12)
        );
        // At k gdot = 1 the viscosity is halfway between the limits, for any m.
        let mid = c.nu(100.0);
        assert!((mid - 0.5 * (1e-3 + 1e-5)).abs() < 1e-12, "{mid}");
        // Monotone decreasing.
        let mut last = c.nu(0.0);
        for i in 1..100 {
            let v = c.nu(1.3f64.powi(i) as Real);
            assert!(v < last);
            last = v;
        }
        let n = ViscosityModel::Newtonian { nu: 2e-6 };
        assert_eq!(n.nu(1e6), 2e-6);
        assert!(!n.is_shear_dependent() && c.is_shear_dependent());
        let k0 = ViscosityModel::Cross {
            nu0: 1e-3,
            nu_inf: 1e-5,
            k: 0.0,
            m: 1.0,
        };
        assert!(!k0.is_shear_dependent());
    }
}
