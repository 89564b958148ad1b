//! Packed states and the state registry: every state is stored once, as
//! `words` u64s in one contiguous arena; a hash table of ids gives
//! duplicate detection without a heap allocation per state.

use hashbrown::HashTable;

pub type StateId = u32;

/// A multiply-xorshift hash over the words (states are already well mixed bitsets).
pub fn hash_words(words: &[u64]) -> u64 {
    let mut h: u64 = 0x9E37_79B9_7F4A_7C15;
    for &w in words {
        h = (h ^ w).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        h ^= h >> 31;
    }
    h
}

pub struct StateRegistry {
    words: usize,
    data: Vec<u64>,
    table: HashTable<StateId>,
}

impl StateRegistry {
    pub fn new(num_facts: usize) -> Self {
        StateRegistry { words: num_facts.div_ceil(64).max(1), data: Vec::new(), table: HashTable::new() }
    }

    pub fn words(&self) -> usize {
        self.words
    }

    pub fn get(&self, id: StateId) -> &[u64] {
        let start = id as usize * self.words;
        &self.data[start..start + self.words]
    }

    /// The id of `state`, inserting it if new; `true` when it was new.
    pub fn insert(&mut self, state: &[u64]) -> (StateId, bool) {
        let hash = hash_words(state);
        let (words, data) = (self.words, &self.data);
        if let Some(&id) = self.table.find(hash, |&id| &data[id as usize * words..(id as usize + 1) * words] == state) {
            return (id, false);
        }
        let id = (self.data.len() / self.words) as StateId;
        self.data.extend_from_slice(state);
        let (words, data) = (self.words, &self.data);
        self.table.insert_unique(hash, id, |&i| hash_words(&data[i as usize * words..(i as usize + 1) * words]));
        (id, true)
    }

    pub fn len(&self) -> usize {
        self.data.len() / self.words
    }

    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Bytes held (arena and table), for the memory limit.
    pub fn bytes(&self) -> usize {
        self.data.capacity() * 8 + self.table.capacity() * 8
    }
}

pub fn has(state: &[u64], f: usize) -> bool {
    state[f / 64] & (1 << (f % 64)) != 0
}

pub fn set(state: &mut [u64], f: usize) {
    state[f / 64] |= 1 << (f % 64);
}

pub fn clear(state: &mut [u64], f: usize) {
    state[f / 64] &= !(1 << (f % 64));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registry_deduplicates() {
        let mut r = StateRegistry::new(130);
        let mut a = vec![0u64; r.words()];
        set(&mut a, 129);
        let (ia, new_a) = r.insert(&a);
        let (ib, new_b) = r.insert(&a.clone());
        assert!(new_a && !new_b);
        assert_eq!(ia, ib);
        set(&mut a, 3);
        assert_eq!(r.insert(&a), (1, true));
        assert!(has(r.get(1), 3) && has(r.get(1), 129) && !has(r.get(0), 3));
    }
}
