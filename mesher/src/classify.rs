//! Sorting lattice nodes into cavity, wall and dummy nodes.

use crate::{BoundaryNode, Cavity, Lattice, MesherError, NodeKind, ParticleLayers};
use rayon::prelude::*;

/// Classifies every node of `lattice` against `cavity`.
///
/// 1. Inside test, one lattice row along x at a time ([`Cavity::inside_row`]: one ray per row
///    for a mesh), rows in parallel: the cavity nodes.
/// 2. The band: outside nodes within `layers` lattice steps (in every axis) of a cavity node,
///    found by dilating the cavity mask; only these can lie within a kernel support of fluid.
/// 3. Distance and normal ([`Cavity::surface_point`]) for band nodes only: a node at distance
///    `d` in `[0, dx)` is a wall node, in `[dx, layers dx)` a dummy node; farther ones are dropped.
///
/// The result is in lattice order (x fastest), independent of the number of threads.
pub fn classify(
    cavity: &dyn Cavity,
    lattice: &Lattice,
    layers: usize,
) -> Result<ParticleLayers, MesherError> {
    let dx = lattice.dx;
    let reach = layers as f64 * dx;
    let [nx, ny, nz] = lattice.dims;
    let xs: Vec<f64> = (0..nx).map(|i| lattice.node(i, 0, 0)[0]).collect();
    // 1. Inside mask, row by row.
    let mut inside = vec![false; lattice.len()];
    inside
        .par_chunks_mut(nx)
        .enumerate()
        .for_each(|(row, out)| {
            let (j, k) = (row % ny, row / ny);
            let p = lattice.node(0, j, k);
            cavity.inside_row(p[1], p[2], &xs, out);
        });
    // 2. Band: dilate the mask by `layers` along each axis in turn.
    let mut band: Vec<u8> = inside.iter().map(|&b| u8::from(b)).collect();
    for axis in 0..3 {
        band = dilate(&band, lattice, axis, layers);
    }
    // 3. Classify, z-slab by z-slab.
    let slab = nx * ny;
    let slabs: Vec<(Vec<[f64; 3]>, Vec<BoundaryNode>)> = (0..nz)
        .into_par_iter()
        .map(|k| {
            let mut cav = Vec::new();
            let mut bnd = Vec::new();
            for j in 0..ny {
                for i in 0..nx {
                    let idx = i + nx * j + slab * k;
                    let p = lattice.node(i, j, k);
                    if inside[idx] {
                        cav.push(p);
                        continue;
                    }
                    if band[idx] == 0 {
                        continue;
                    }
                    let sp = cavity.surface_point(p);
                    cavity.note_outside_query(&sp);
                    let d = sp.distance.abs();
                    if d < reach {
                        let kind = if d < dx {
                            NodeKind::Wall
                        } else {
                            NodeKind::Dummy
                        };
                        bnd.push(BoundaryNode {
                            position: p,
                            normal: sp.normal,
                            distance: d,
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

/// Max filter of radius `r` lattice steps along `axis` (wrapping on a periodic axis).
fn dilate(mask: &[u8], lattice: &Lattice, axis: usize, r: usize) -> Vec<u8> {
    let dims = lattice.dims;
    let stride = [1, dims[0], dims[0] * dims[1]][axis];
    let n = dims[axis] as isize;
    let periodic = lattice.periodic[axis];
    let mut out = vec![0u8; mask.len()];
    out.par_chunks_mut(dims[0])
        .enumerate()
        .for_each(|(row, line)| {
            let (j, k) = (row % dims[1], row / dims[1]);
            for (i, o) in line.iter_mut().enumerate() {
                let idx = i + dims[0] * (j + dims[1] * k);
                let c = [i, j, k][axis] as isize;
                let mut v = 0;
                for d in -(r as isize)..=(r as isize) {
                    let mut cc = c + d;
                    if periodic {
                        cc = cc.rem_euclid(n);
                    } else if cc < 0 || cc >= n {
                        continue;
                    }
                    v |= mask[(idx as isize + (cc - c) * stride as isize) as usize];
                }
                *o = v;
            }
        });
    out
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
