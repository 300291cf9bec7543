//! The inflow gate of a filling scene: the buffer's prescribed motion, and the release of
//! buffer particles into the cavity (docs/method.md, inflow).

use super::Simulation;
use crate::math::{Real, Vec3};
use crate::particles::kind;
use crate::scene::Inflow;
use rayon::prelude::*;

/// The inflow gate of a filling scene.
#[derive(Clone, Debug)]
pub(super) struct InflowState {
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

impl Simulation {
    /// Sets the rates of the inflow buffer particles to the gate's prescribed motion at `t`, and
    /// their density to the one extrapolated with their pressure from the melt in front. Under
    /// the continuity equation the buffer would compress against its own channel walls; pinned
    /// at rho0 it carried the gate's compression into the cavity without pressure (the thin
    /// plate then packed 1.2-2.2x denser than its density said).
    pub(super) fn prescribe_inflow(&mut self, t: Real) {
        let Some(inf) = &self.inflow else { return };
        let (f, ws) = (&mut self.fluid, &mut self.ws);
        ws.acc_new
            .par_iter_mut()
            .zip(ws.drho_new.par_iter_mut())
            .zip(ws.drho.par_iter_mut())
            .zip(f.rho.par_iter_mut())
            .enumerate()
            .with_min_len(4096)
            .for_each(|(i, (((acc, drho_new), drho), rho))| {
                if kind::is_buffer(f.kind[i]) {
                    *acc = inf.normal * inf.accel(&f.pos[i], t);
                    // The density extrapolated with the pressure (from the melt in front): a
                    // buffer particle becomes melt with the density of the melt it joins.
                    *rho = ws.rho_pred[i];
                    *drho_new = 0.0;
                    *drho = 0.0;
                }
            });
    }

    /// Releases the buffer particles that crossed the gate face into the cavity and seeds a new
    /// buffer particle one buffer depth behind each, with the gate velocity and rho0.
    pub(super) fn release_inflow(&mut self) {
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
                    self.ws.acc[i] = inf.normal * inf.accel(&self.fluid.pos[i], self.time);
                    inf.released -= 1;
                }
                continue;
            }
            if s_face < 0.0 {
                continue;
            }
            if k == kind::RETURNED {
                self.fluid.kind[i] = kind::FLUID;
                inf.released += 1;
                continue;
            }
            self.fluid.kind[i] = kind::FLUID;
            inf.released += 1;
            let f = &mut self.fluid;
            let seed = f.pos[i] - inf.normal * inf.depth;
            let a = inf.normal * inf.accel(&seed, self.time);
            f.pos.push(seed);
            f.vel.push(inf.normal * inf.speed(&seed, self.time));
            f.rho.push(self.scene.material.rho0);
            f.mass.push(f.mass[i]);
            f.id.push(self.next_id);
            f.kind.push(kind::INFLOW);
            self.next_id += 1;
            self.ws.grow_by_one(a, self.pipeline.features);
        }
        self.inflow = Some(inf);
    }
}
