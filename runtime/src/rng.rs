//! The seeded generator of fault injection: the planner's SplitMix64, so
//! that one fixed algorithm serves every reproducible choice in bladec.

pub use bladec_planner::rng::SplitMix64;
