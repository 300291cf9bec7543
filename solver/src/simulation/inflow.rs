//! The inflow gate of a filling scene: the buffer's prescribed motion, and the release of
//! buffer particles into the cavity (docs/method.md, inflow).

use crate::math::{Real, Vec3};
use crate::scene::Inflow;

/// The inflow gate of a filling scene.
#[derive(Clone, Debug)]
pub(crate) struct InflowState {
    pub spec: Inflow,
    pub gate: sprue_mesher::Gate,
    /// Speed at profile value 1 once the ramp is over, m/s: the profile times this carries
    /// the flow rate U A.
    pub profile_scale: Real,
    /// Unit normal of the gate, into the cavity.
    pub normal: Vec3,
    /// A point of the gate face, m.
    pub centre: Vec3,
    /// Depth of the buffer behind the face, m.
    pub depth: Real,
    /// Buffer particles released into the cavity so far.
    pub released: u64,
}

impl InflowState {
    /// Speed of the buffer column through `x` at time `t` (developed profile), m/s.
    pub fn speed(&self, x: &Vec3, t: Real) -> Real {
        let q = [x.x as f64, x.y as f64, x.z as f64];
        self.gate.profile(q) as Real * self.profile_scale * self.spec.speed_at(t) / self.spec.speed
    }

    /// Its rate of change, m/s^2.
    pub fn accel(&self, x: &Vec3, t: Real) -> Real {
        let q = [x.x as f64, x.y as f64, x.z as f64];
        self.gate.profile(q) as Real * self.profile_scale * self.spec.accel_at(t) / self.spec.speed
    }
}
