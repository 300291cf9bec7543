//! The cubic lattice the particles are placed on.

use crate::MesherError;

/// A cubic lattice of spacing `dx`: node `(i, j, k)` sits at `origin + (i + 1/2, j + 1/2, k + 1/2) dx`.
///
/// Nodes sit at cell centres so that a flat face of a box-aligned cavity lies exactly halfway
/// between the last fluid layer and the first wall layer.
#[derive(Clone, Debug, PartialEq)]
pub struct Lattice {
    /// Lower corner of the lattice box, m.
    pub origin: [f64; 3],
    /// Node spacing, m.
    pub dx: f64,
    /// Number of nodes along each axis.
    pub dims: [usize; 3],
    /// Axes along which the lattice wraps around (its box length is then the period).
    pub periodic: [bool; 3],
}

impl Lattice {
    /// A lattice covering `[lo, hi]` plus `margin` on every non-periodic axis; on a periodic axis
    /// it covers `[lo, hi)` exactly, which must hold a whole number of spacings.
    pub fn covering(
        lo: [f64; 3],
        hi: [f64; 3],
        dx: f64,
        margin: f64,
        periodic: [bool; 3],
    ) -> Result<Self, MesherError> {
        if !(dx.is_finite() && dx > 0.0) {
            return Err(MesherError::BadSpacing { dx });
        }
        let mut origin = [0.0; 3];
        let mut dims = [0; 3];
        for a in 0..3 {
            let len = hi[a] - lo[a];
            if periodic[a] {
                let ratio = len / dx;
                let n = ratio.round();
                if n < 1.0 || (ratio - n).abs() > 1e-6 * ratio.max(1.0) {
                    return Err(MesherError::PeriodNotMultiple {
                        axis: ['x', 'y', 'z'][a],
                        period: len,
                        dx,
                        ratio,
                    });
                }
                origin[a] = lo[a];
                dims[a] = n as usize;
            } else {
                // Start the lattice one margin below the box, so that a face on the box's lower
                // side lies exactly halfway between two node layers (CAD faces are mostly
                // axis-aligned); a box whose length is a whole number of spacings then gets
                // whole layers, and a symmetric one a symmetric lattice.
                let n = ((len + 2.0 * margin) / dx - 1e-9).ceil().max(1.0);
                origin[a] = lo[a] - margin;
                dims[a] = n as usize;
            }
        }
        Ok(Self {
            origin,
            dx,
            dims,
            periodic,
        })
    }

    /// Total number of nodes.
    pub fn len(&self) -> usize {
        self.dims.iter().product()
    }

    /// Whether the lattice has no nodes.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Position of node `(i, j, k)`, m.
    pub fn node(&self, i: usize, j: usize, k: usize) -> [f64; 3] {
        let idx = [i, j, k];
        std::array::from_fn(|a| self.origin[a] + (idx[a] as f64 + 0.5) * self.dx)
    }

    /// Period along each axis, m (zero on non-periodic axes).
    pub fn period(&self) -> [f64; 3] {
        std::array::from_fn(|a| {
            if self.periodic[a] {
                self.dims[a] as f64 * self.dx
            } else {
                0.0
            }
        })
    }
}
