//! O(N^2) neighbour search, the reference the grid search is tested against.

use super::{for_each_neighbour, CellGrid, CellList, MinImage, Wrap};
use crate::math::{Real, Vec3};

/// All pairs (a, b), a != b, within `radius`, with minimum-image wrapping.
fn brute_force(pos: &[Vec3], radius: Real, wrap: MinImage) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for a in 0..pos.len() {
        for b in 0..pos.len() {
            let r2 = wrap.apply(pos[a] - pos[b]).norm_squared();
            if a != b && r2 < radius * radius {
                out.push((a, b));
            }
        }
    }
    out
}

#[test]
fn grid_search_matches_brute_force_with_periodic_axes() {
    // A box 5 x 3 x 2.6 supports, periodic in x and z (z has only two cells).
    let support = 1.0;
    let (lo, hi) = (Vec3::zeros(), Vec3::new(5.0, 3.0, 2.6));
    let periodic = [true, false, true];
    let grid = CellGrid::new(lo, hi, support, periodic);
    let wrap = MinImage::new(Vec3::new(5.0, 0.0, 2.6));
    let mut seed = 12345u64;
    let mut rnd = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) as Real
    };
    let mut pos: Vec<Vec3> = (0..600)
        .map(|_| Vec3::new(5.0 * rnd(), 3.0 * rnd(), 2.6 * rnd()))
        .collect();
    let mut cells = CellList::default();
    if let Some(perm) = cells.sort(&grid, &pos) {
        pos = perm.iter().map(|&i| pos[i as usize]).collect();
    }
    let mut found = Vec::new();
    for (a, xa) in pos.iter().enumerate() {
        let st = grid.stencil(grid.coords(xa));
        for_each_neighbour(
            wrap,
            xa,
            &st,
            &cells.start,
            &pos,
            support * support,
            |b, _, _| found.push((a, b)),
        );
    }
    found.sort();
    let want = brute_force(&pos, support, wrap);
    assert!(
        want.len() > 5000,
        "enough pairs to mean something: {}",
        want.len()
    );
    assert_eq!(found, want);
}
