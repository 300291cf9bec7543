//! The fill-time map and the filling figures of a run (docs/method.md, section 16).
//!
//! Every cavity node of the mesher starts unfilled (`fill_time = -1`). Every `interval` of
//! simulated time, each node not yet filled gets the Shepard sum of the fluid at its position,
//! `sum_b (m_b/rho_b) W(x_node - x_b)`; when it reaches 0.5 the node's fill time is the current
//! time. Only unfilled nodes are visited, so the cost falls as the mold fills.

use crate::math::{Real, Vec3};
use crate::particles::kind;
use crate::Simulation;
use rayon::prelude::*;
use std::fmt::Write;

/// Shepard sum at which a node counts as filled.
const FILLED: Real = 0.5;

/// Fill-time map of the cavity nodes, and the history of the filling. A checkpoint carries
/// all of it but the nodes, which are the simulation's.
#[derive(serde::Serialize, serde::Deserialize)]
pub struct FillMap {
    #[serde(skip)]
    nodes: Vec<Vec3>,
    fill_time: Vec<Real>,
    pending: Vec<u32>,
    interval: Real,
    next: Real,
    /// `fill.csv` text.
    csv: String,
    /// (t, fill fraction) of every update.
    history: Vec<(Real, Real)>,
    /// (t, mean gate pressure) of every update.
    gate_pressure: Vec<(Real, Real)>,
    /// Time at which the fill fraction first reached the full fraction.
    filled_at: Option<Real>,
}

/// Column names of `fill.csv`.
pub const COLUMNS: &str =
    "t_s,fill_fraction,injected_mass_kg,cavity_fluid_mass_kg,gate_pressure_pa,max_pressure_pa";

impl FillMap {
    /// A map over the simulation's cavity nodes, updated every `interval` seconds.
    pub fn new(sim: &Simulation, interval: Real) -> Self {
        let nodes = sim.cavity_nodes().to_vec();
        let n = nodes.len();
        Self {
            nodes,
            fill_time: vec![-1.0; n],
            pending: (0..n as u32).collect(),
            interval,
            next: 0.0,
            csv: format!("{COLUMNS}\n"),
            history: Vec::new(),
            gate_pressure: Vec::new(),
            filled_at: None,
        }
    }

    /// Puts a map read from a checkpoint back on the simulation's cavity nodes; `None` if the
    /// cavity has another number of nodes than the map.
    pub fn on_nodes_of(mut self, sim: &Simulation) -> Option<Self> {
        (self.fill_time.len() == sim.cavity_nodes().len()).then(|| {
            self.nodes = sim.cavity_nodes().to_vec();
            self
        })
    }

    /// Updates the map if its interval has passed (or `force`); returns whether it did.
    pub fn update(&mut self, sim: &Simulation, full_fraction: Real, force: bool) -> bool {
        let t = sim.time();
        if !force && t < self.next {
            return false;
        }
        self.next = t + self.interval;
        let filled: Vec<bool> = self
            .pending
            .par_iter()
            .with_min_len(256)
            .map(|&i| sim.fluid_shepard(&self.nodes[i as usize]) >= FILLED)
            .collect();
        for (&i, &f) in self.pending.iter().zip(&filled) {
            if f {
                self.fill_time[i as usize] = t;
            }
        }
        let mut k = 0;
        self.pending.retain(|_| {
            k += 1;
            !filled[k - 1]
        });
        let frac = self.fraction();
        if frac >= full_fraction && self.filled_at.is_none() {
            self.filled_at = Some(t);
        }
        let (gate_p, max_p) = pressures(sim);
        let f = sim.fluid();
        let cavity_mass: Real = f
            .mass
            .iter()
            .zip(&f.kind)
            .filter(|(_, &k)| k == kind::FLUID)
            .map(|(m, _)| m)
            .sum();
        let injected = sim.released() as Real * f.mass.first().copied().unwrap_or(0.0);
        let _ = writeln!(
            self.csv,
            "{t:.6e},{frac:.6},{injected:.6e},{cavity_mass:.6e},{gate_p:.6e},{max_p:.6e}"
        );
        self.history.push((t, frac));
        self.gate_pressure.push((t, gate_p));
        true
    }

    /// Fraction of the cavity nodes filled.
    pub fn fraction(&self) -> Real {
        1.0 - self.pending.len() as Real / self.nodes.len().max(1) as Real
    }

    /// Time at which the cavity counted as full.
    pub fn filled_at(&self) -> Option<Real> {
        self.filled_at
    }

    /// A short shot: the fill fraction has grown by less than 0.1 % over the last 5 % of the
    /// elapsed time (and at least 20 updates), before reaching the full fraction.
    pub fn stalled(&self) -> bool {
        let Some(&(t, f)) = self.history.last() else {
            return false;
        };
        if self.filled_at.is_some() || self.history.len() < 20 {
            return false;
        }
        let since = t * 0.95;
        let past = self.history.iter().rev().find(|(tt, _)| *tt <= since);
        past.is_some_and(|&(_, f0)| f - f0 < 1e-3)
    }

    /// Node positions, m.
    pub fn nodes(&self) -> &[Vec3] {
        &self.nodes
    }

    /// Fill time of each node, s (-1: never reached).
    pub fn fill_time(&self) -> &[Real] {
        &self.fill_time
    }

    /// `fill.csv` contents.
    pub fn csv(&self) -> &str {
        &self.csv
    }

    /// (t, fill fraction) of every update.
    pub fn history(&self) -> &[(Real, Real)] {
        &self.history
    }

    /// (t, mean gate pressure) of every update.
    pub fn gate_pressure(&self) -> &[(Real, Real)] {
        &self.gate_pressure
    }

    /// Centre of the largest connected region of unfilled nodes (26-neighbourhood on the
    /// lattice), with its share of the nodes; `None` when every node is filled.
    pub fn largest_unfilled(&self, dx: Real) -> Option<(Vec3, Real)> {
        if self.pending.is_empty() {
            return None;
        }
        use std::collections::HashMap;
        let key = |p: &Vec3| -> [i64; 3] { std::array::from_fn(|a| (p[a] / dx).floor() as i64) };
        let index: HashMap<[i64; 3], usize> = self
            .pending
            .iter()
            .enumerate()
            .map(|(k, &i)| (key(&self.nodes[i as usize]), k))
            .collect();
        let mut seen = vec![false; self.pending.len()];
        let mut best = (0usize, Vec3::zeros());
        for s in 0..self.pending.len() {
            if seen[s] {
                continue;
            }
            let (mut stack, mut count, mut sum) = (vec![s], 0usize, Vec3::zeros());
            seen[s] = true;
            while let Some(k) = stack.pop() {
                let p = self.nodes[self.pending[k] as usize];
                count += 1;
                sum += p;
                let c = key(&p);
                for d in 0..27 {
                    let o = [d % 3 - 1, (d / 3) % 3 - 1, d / 9 - 1].map(|v: i64| v);
                    if let Some(&m) = index.get(&[c[0] + o[0], c[1] + o[1], c[2] + o[2]]) {
                        if !seen[m] {
                            seen[m] = true;
                            stack.push(m);
                        }
                    }
                }
            }
            if count > best.0 {
                best = (count, sum / count as Real);
            }
        }
        Some((best.1, best.0 as Real / self.nodes.len() as Real))
    }
}

/// Mean pressure of the fluid within two spacings in front of the gate, and the largest
/// fluid pressure, Pa.
fn pressures(sim: &Simulation) -> (Real, Real) {
    let f = sim.fluid();
    let eos = sim.eos();
    let dx = sim.scene().geometry.dx;
    let mut max_p = Real::MIN;
    let (mut sum, mut n) = (0.0, 0usize);
    let gate = sim.gate();
    let radius = sim.scene().process.inflow.map_or(0.0, |i| i.area.sqrt());
    let implicit = sim.carried_pressure();
    for (i, ((x, &rho), &k)) in f.pos.iter().zip(&f.rho).zip(&f.kind).enumerate() {
        if k != kind::FLUID {
            continue;
        }
        // The implicit step carries its pressure; the explicit one's follows from the density.
        let p = implicit.map_or_else(|| eos.pressure(rho), |p| p[i]);
        max_p = max_p.max(p);
        if let Some((c, nrm)) = gate {
            let s = (x - c).dot(&nrm);
            if (0.0..2.0 * dx).contains(&s) && (x - c - nrm * s).norm() < radius {
                sum += p;
                n += 1;
            }
        }
    }
    (
        if n > 0 { sum / n as Real } else { 0.0 },
        if max_p == Real::MIN { 0.0 } else { max_p },
    )
}
