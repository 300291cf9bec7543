//! The state of a simulation between two steps, as a checkpoint carries it: what a resumed run
//! needs to take exactly the steps the uninterrupted one would have taken.
//!
//! The geometry's particles (walls, dummies, cavity nodes), the grid and the pipeline follow
//! from the scene, so a resume builds them anew with [`Simulation::new`] and takes the rest
//! from the snapshot: the fluid in its cell order with its cell list, the carried columns of the
//! shared fields and of the scheme (what a step reads of the one before: accelerations, rates,
//! shifts, pressure, warm starts), the wall state, the inflow's count, the clock, the time step
//! and its limit. Scratch columns are left out: a step writes them before it reads them.

use super::core::{StepFields, Walls};
use super::Simulation;
use crate::columns::Columns;
use crate::integrate::StepStats;
use crate::math::Real;
use crate::particles::{kind, FluidSet};
use crate::timestep::Limit;
use serde::{Deserialize, Serialize};

/// A simulation's state between two steps (see the module's documentation).
#[derive(Serialize, Deserialize)]
pub struct Snapshot {
    fluid: FluidSet,
    fields: StepFields,
    walls: Walls,
    fluid_start: Vec<u32>,
    released: Option<u64>,
    next_id: u32,
    time: Real,
    steps: u64,
    dt: Real,
    limit: Limit,
    stats: StepStats,
    /// The scheme's name and what it carries.
    scheme: (String, Vec<u8>),
    /// Boundary particles and cavity nodes of the geometry it ran in: a check that the scene
    /// it is put back on builds the same particle set.
    boundary_len: usize,
    cavity_len: usize,
}

impl Snapshot {
    /// Simulated time of the snapshot, s.
    pub fn time(&self) -> Real {
        self.time
    }
    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }
}

impl Simulation {
    /// The state between two steps, for a checkpoint.
    pub fn snapshot(&self) -> Snapshot {
        let c = &self.core;
        let mut fluid = c.fluid.clone();
        fluid.drop_scratch();
        let mut fields = c.fields.clone();
        fields.drop_scratch();
        Snapshot {
            fluid,
            fields,
            walls: c.walls.clone(),
            fluid_start: c.fluid_cells.start.clone(),
            released: c.inflow.as_ref().map(|i| i.released),
            next_id: c.next_id,
            time: c.time,
            steps: c.steps,
            dt: c.dt,
            limit: c.limit,
            stats: c.stats,
            scheme: (self.scheme.name().into(), self.scheme.carry()),
            boundary_len: c.boundary.len(),
            cavity_len: self.cavity_nodes.len(),
        }
    }

    /// Puts `snap` back on a simulation just built from its scene (or from a scene changed in
    /// what does not change the particle set). With `retime`, the next time step is worked out
    /// again from the state's figures, for a scene whose time-step factors changed. Says what
    /// does not fit when the scene builds another particle set.
    pub fn restore(&mut self, snap: Snapshot, retime: bool) -> Result<(), String> {
        self.fits(&snap)?;
        let n = snap.fluid.len();
        let buffer = snap
            .fluid
            .kind
            .iter()
            .filter(|&&k| kind::is_buffer(k))
            .count();
        let shifting = self.core.params.shifting > 0.0;
        let c = &mut self.core;
        c.fluid = snap.fluid;
        c.fluid.fit(n, &|_| true);
        // Room for a full cavity, as at set-up: releasing inflow particles never reallocates.
        let room = (self.cavity_nodes.len() + buffer).saturating_sub(n);
        c.fluid.reserve(room);
        c.fields = snap.fields;
        c.fields.fit(n, &|name| name != "shift" || shifting);
        c.walls = snap.walls;
        c.fluid_cells.start = snap.fluid_start;
        if let (Some(inf), Some(released)) = (c.inflow.as_mut(), snap.released) {
            inf.released = released;
        }
        self.scheme.restore(&snap.scheme.1, n)?;
        let c = &mut self.core;
        c.next_id = snap.next_id;
        c.time = snap.time;
        c.steps = snap.steps;
        c.dt = snap.dt;
        c.limit = snap.limit;
        c.stats = snap.stats;
        if retime {
            (c.dt, c.limit) = self.scheme.next_dt(c);
        }
        Ok(())
    }

    /// Whether `snap` fits the particle set, gate and scheme this simulation was built with.
    fn fits(&self, snap: &Snapshot) -> Result<(), String> {
        let c = &self.core;
        let fits = [
            ("boundary particles", snap.boundary_len, c.boundary.len()),
            ("cavity nodes", snap.cavity_len, self.cavity_nodes.len()),
            ("cells", snap.fluid_start.len(), c.grid.n_cells() + 1),
        ];
        for (what, saved, now) in fits {
            if saved != now {
                return Err(format!(
                    "the checkpoint has {saved} {what}, the scene builds {now}: it describes \
                     another geometry or spacing"
                ));
            }
        }
        if snap.released.is_some() != c.inflow.is_some() {
            return Err("the checkpoint and the scene differ in having an inflow".into());
        }
        if snap.scheme.0 != self.scheme.name() {
            return Err("the checkpoint and the scene use different solvers".into());
        }
        Ok(())
    }
}
