//! Neighbour search: a uniform cell grid with particles sorted by cell.

#[cfg(all(target_arch = "x86_64", not(feature = "f32")))]
mod avx2;
mod grid;
#[cfg(test)]
mod naive;
mod search;

pub use grid::{permute, CellGrid, CellList, Stencil};
pub use search::{
    for_each_neighbour, for_each_neighbour_batch, MinImage, NeighbourBatch, NoWrap, Wrap, BATCH,
};
