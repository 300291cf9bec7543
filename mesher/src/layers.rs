//! The classified lattice nodes: what the mesher hands to the solver.

/// What a lattice node becomes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum NodeKind {
    /// Inside the cavity: a fluid particle, or a node of the fill-time map.
    Cavity = 0,
    /// First layer outside the surface: signed distance in `[0, dx)`.
    Wall = 1,
    /// Deeper layers, out to the kernel support: they complete the support of near-wall fluid.
    Dummy = 2,
}

/// A wall or dummy node.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundaryNode {
    /// Position, m.
    pub position: [f64; 3],
    /// Unit outward normal of the mold surface at the nearest surface point (pointing away from
    /// the cavity).
    pub normal: [f64; 3],
    /// Distance to the mold surface, m (positive: the node is outside the cavity).
    pub distance: f64,
    /// [`NodeKind::Wall`] or [`NodeKind::Dummy`].
    pub kind: NodeKind,
}

/// Cavity nodes and boundary nodes of one lattice.
#[derive(Clone, Debug, Default)]
pub struct ParticleLayers {
    /// Node spacing, m.
    pub dx: f64,
    /// Cavity nodes, in lattice order (x fastest).
    pub cavity: Vec<[f64; 3]>,
    /// Wall and dummy nodes, in lattice order (x fastest).
    pub boundary: Vec<BoundaryNode>,
}

impl ParticleLayers {
    /// Number of boundary nodes of the given kind.
    pub fn count(&self, kind: NodeKind) -> usize {
        match kind {
            NodeKind::Cavity => self.cavity.len(),
            _ => self.boundary.iter().filter(|b| b.kind == kind).count(),
        }
    }
}
