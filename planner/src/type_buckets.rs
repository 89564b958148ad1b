//! Type-based exploration (Xie, Müller, Holte and Imai, AAAI 2014): an open
//! list that buckets states by a "type" (here (h, g)) and serves a random
//! state of a random bucket. Greedy search alone keeps expanding the
//! plateau of its best h; mixing this list in visits states at every depth
//! and h, which is what escapes long plateaus (driverlog, visitall).

use crate::rng::SplitMix64;
use crate::state::StateId;
use std::collections::HashMap;

pub(crate) struct TypeBuckets {
    index: HashMap<(u64, u64), usize>,
    buckets: Vec<((u64, u64), Vec<StateId>)>,
    len: usize,
    rng: SplitMix64,
}

impl TypeBuckets {
    pub(crate) fn new(seed: u64) -> Self {
        TypeBuckets { index: HashMap::new(), buckets: Vec::new(), len: 0, rng: SplitMix64::new(seed) }
    }

    pub(crate) fn len(&self) -> usize {
        self.len
    }

    pub(crate) fn push(&mut self, key: (u64, u64), id: StateId) {
        let buckets = &mut self.buckets;
        let at = *self.index.entry(key).or_insert_with(|| {
            buckets.push((key, Vec::new()));
            buckets.len() - 1
        });
        self.buckets[at].1.push(id);
        self.len += 1;
    }

    pub(crate) fn pop(&mut self) -> Option<StateId> {
        if self.buckets.is_empty() {
            return None;
        }
        let b = self.rng.below(self.buckets.len());
        let states = &mut self.buckets[b].1;
        let id = states.swap_remove(self.rng.below(states.len()));
        self.len -= 1;
        if states.is_empty() {
            let (key, _) = self.buckets.swap_remove(b);
            self.index.remove(&key);
            if let Some((moved, _)) = self.buckets.get(b) {
                self.index.insert(*moved, b);
            }
        }
        Some(id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serves_every_state_once() {
        let mut t = TypeBuckets::new(7);
        for i in 0..100u32 {
            t.push(((i % 7) as u64, (i % 3) as u64), i);
        }
        let mut seen: Vec<StateId> = std::iter::from_fn(|| t.pop()).collect();
        seen.sort();
        assert_eq!(seen, (0..100).collect::<Vec<_>>());
        assert_eq!(t.len(), 0);
    }
}
