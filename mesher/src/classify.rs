//! Sorting lattice nodes into cavity, wall and dummy nodes.

use crate::{BoundaryNode, Cavity, Lattice, MesherError, NodeKind, ParticleLayers};
use rayon::prelude::*;

/// Classifies every node of `lattice` against `cavity`.
///
/// A node with negative signed distance is a cavity node; one at distance `d` in `[0, dx)` is a
/// wall node, in `[dx, layers dx)` a dummy node; farther nodes are dropped. `layers` is the
/// number of boundary layers, [`crate::boundary_layers`] for the kernel in use.
///
/// Each z-slab of the lattice is classified in parallel; the result is in lattice order, so it
/// does not depend on the number of threads.
pub fn classify(
    cavity: &dyn Cavity,
    lattice: &Lattice,
    layers: usize,
) -> Result<ParticleLayers, MesherError> {
    let dx = lattice.dx;
    let reach = layers as f64 * dx;
    let [nx, ny, nz] = lattice.dims;
    let slabs: Vec<(Vec<[f64; 3]>, Vec<BoundaryNode>)> = (0..nz)
        .into_par_iter()
        .map(|k| {
            let mut cav = Vec::new();
            let mut bnd = Vec::new();
            for j in 0..ny {
                for i in 0..nx {
                    let p = lattice.node(i, j, k);
                    let sp = cavity.surface_point(p);
                    if sp.distance < 0.0 {
                        cav.push(p);
                    } else if sp.distance < reach {
                        let kind = if sp.distance < dx {
                            NodeKind::Wall
                        } else {
                            NodeKind::Dummy
                        };
                        bnd.push(BoundaryNode {
                            position: p,
                            normal: sp.normal,
                            distance: sp.distance,
                            kind,
                        });
                    }
                }
            }
            (cav, bnd)
        })
        .collect();
    let mut out = ParticleLayers {
        dx,
        ..Default::default()
    };
    for (c, b) in slabs {
        out.cavity.extend(c);
        out.boundary.extend(b);
    }
    if out.cavity.len() < 8 {
        return Err(MesherError::TooFewFluidNodes {
            fluid: out.cavity.len(),
            dx,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{boundary_layers, Pipe};

    #[test]
    fn pipe_layers_have_their_distances_and_volume() {
        let (r, dx) = (1.0e-3, 1.0e-3 / 8.0);
        let pipe = Pipe::new(r, 1.0e-3);
        let layers = boundary_layers(1.0);
        assert_eq!(layers, 3);
        let (lo, hi) = pipe.bounds();
        let lat = Lattice::covering(lo, hi, dx, layers as f64 * dx, [false, false, true]).unwrap();
        let pl = classify(&pipe, &lat, layers).unwrap();
        // The lattice cross-section approximates pi R^2: measured 208 nodes per layer against
        // 201.06, +3.45 % (the staircase of a circle on a lattice of R/dx = 8).
        let per_layer = pl.cavity.len() as f64 / 8.0;
        let exact = std::f64::consts::PI * 64.0;
        assert!(
            (per_layer / exact - 1.0).abs() < 0.04,
            "{per_layer} vs {exact}"
        );
        for b in &pl.boundary {
            let rr = (b.position[0].powi(2) + b.position[1].powi(2)).sqrt();
            assert!((b.distance - (rr - r)).abs() < 1e-12);
            match b.kind {
                NodeKind::Wall => assert!((0.0..dx).contains(&b.distance)),
                NodeKind::Dummy => assert!((dx..3.0 * dx).contains(&b.distance)),
                NodeKind::Cavity => unreachable!(),
            }
        }
        assert!(pl.count(NodeKind::Wall) > 0 && pl.count(NodeKind::Dummy) > 0);
    }

    #[test]
    fn period_must_be_whole_spacings() {
        let e = Lattice::covering([0.0; 3], [1.0, 1.0, 1.05], 0.1, 0.0, [false, false, true]);
        assert!(matches!(
            e,
            Err(MesherError::PeriodNotMultiple { axis: 'z', .. })
        ));
    }
}
