//! The inflow gate of a filling scene: the buffer's prescribed motion, and the release of
//! buffer particles into the cavity (docs/method.md, inflow).

use super::core::Core;
use crate::columns::Columns;
use crate::math::{Real, Vec3};
use crate::particles::kind;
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

impl Core {
    /// Releases the buffer particles that crossed the gate face into the cavity and seeds a new
    /// buffer particle one buffer depth behind each, with the gate velocity and rho0. Every
    /// column of the melt, of the shared fields and of the scheme's `own` grows with it.
    pub(super) fn release_inflow(&mut self, own: &mut dyn Columns) {
        let Some(mut inf) = self.inflow.take() else {
            return;
        };
        let n = self.fluid.len();
        for i in 0..n {
            let s_face = (self.fluid.pos[i] - inf.centre).dot(&inf.normal);
            let k = self.fluid.kind[i];
            if k == kind::FLUID {
                // Melt behind the face, inside the gate: back into the buffer's motion.
                let u = inf.speed(&self.fluid.pos[i], self.time);
                if s_face < 0.0 && inf.speed(&self.fluid.pos[i], Real::MAX) > 0.0 {
                    self.fluid.kind[i] = kind::RETURNED;
                    self.fluid.vel[i] = inf.normal * u;
                    // Its last acceleration was the melt's: the next kick must not apply it.
                    self.fields.acc[i] = inf.normal * inf.accel(&self.fluid.pos[i], self.time);
                    inf.released -= 1;
                }
                continue;
            }
            if s_face < 0.0 {
                continue;
            }
            inf.released += 1;
            if k == kind::RETURNED {
                self.fluid.kind[i] = kind::FLUID;
                continue;
            }
            self.fluid.kind[i] = kind::FLUID;
            self.seed(&inf, i, own);
        }
        self.inflow = Some(inf);
    }

    /// A new buffer particle one buffer depth behind particle `i`.
    fn seed(&mut self, inf: &InflowState, i: usize, own: &mut dyn Columns) {
        let m = self.fluid.len();
        self.fluid.grow(m);
        self.fields.grow(m);
        own.grow(m);
        let f = &mut self.fluid;
        let seed = f.pos[i] - inf.normal * inf.depth;
        f.pos[m] = seed;
        f.vel[m] = inf.normal * inf.speed(&seed, self.time);
        f.rho[m] = self.params.rho0;
        f.mass[m] = f.mass[i];
        f.id[m] = self.next_id;
        f.kind[m] = kind::INFLOW;
        self.fields.acc[m] = inf.normal * inf.accel(&seed, self.time);
        self.next_id += 1;
    }
}
