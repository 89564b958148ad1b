//! Landmarks (Hoffmann, Porteous and Sebastia 2004; Richter, Helmert and
//! Westphal 2008): facts, or disjunctions of facts, that every plan makes
//! true at some point, with orderings between them ([`graph`]), and the
//! landmark-count heuristic LAMA uses over them ([`count`]).

pub mod count;
pub mod graph;

pub use count::{LandmarkCount, Reached};
pub use graph::{Landmark, LandmarkGraph, Ordering, OrderingKind};
