//! Plan validation over the lifted IR (being written).
