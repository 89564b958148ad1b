//! Seeded minibatches: which examples an epoch sees and in which order,
//! from the runtime's SplitMix64, so a seed fixes the whole schedule.

use bladec_planner::rng::SplitMix64;

/// `take` indices of `0..n` for one epoch (all of them, shuffled, when
/// `take >= n`; otherwise a uniform sample without replacement), cut into
/// batches of `batch`.
pub fn epoch(n: usize, take: usize, batch: usize, rng: &mut SplitMix64) -> Vec<Vec<usize>> {
    let mut idx: Vec<usize> = (0..n).collect();
    let take = take.min(n);
    for i in 0..take {
        let j = i + rng.below(n - i);
        idx.swap(i, j);
    }
    idx.truncate(take);
    idx.chunks(batch.max(1)).map(<[usize]>::to_vec).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_epoch_is_a_seeded_sample_in_batches() {
        let a = epoch(10, 7, 3, &mut SplitMix64::new(5));
        assert_eq!(a.iter().map(Vec::len).collect::<Vec<_>>(), [3, 3, 1]);
        let mut all: Vec<usize> = a.concat();
        all.sort_unstable();
        all.dedup();
        assert_eq!(all.len(), 7, "no index twice");
        assert_eq!(a, epoch(10, 7, 3, &mut SplitMix64::new(5)));
        assert_eq!(epoch(4, 9, 4, &mut SplitMix64::new(1)).concat().len(), 4);
    }
}
