//! Neighbour search: a uniform cell grid (broad phase) and a half pair list with a
//! skin (Verlet list) that stores each pair's contact history next to it.

pub mod grid;
pub mod pair_kernel;
pub mod pairs;

pub use grid::CellGrid;
pub use pair_kernel::PairKernel;
pub use pairs::{Pair, PairList};
