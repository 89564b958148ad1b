//! The held-out split, by demo: every frame of a demo is on the same side,
//! so no held-out frame has a near-duplicate neighbour in training. A demo
//! is held out when a seeded hash of its id falls under the fraction, so
//! the split depends only on the seed and the ids (not on file order or
//! on which other demos are present).

use crate::dataset::Dataset;

/// FNV-1a of the id, mixed with the seed by SplitMix64's finaliser.
fn unit(seed: u64, id: &str) -> f64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in id.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    let mut z = h ^ seed.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// Demo indices for training and for held-out evaluation. With two or
/// more demos both sides get at least one.
pub fn by_demo(data: &Dataset, seed: u64, held_out: f64) -> (Vec<usize>, Vec<usize>) {
    let mut keyed: Vec<(f64, usize)> = data.demos.iter().enumerate().map(|(i, d)| (unit(seed, &d.id), i)).collect();
    let (mut test, mut train): (Vec<usize>, Vec<usize>) = (Vec::new(), Vec::new());
    for &(u, i) in &keyed {
        if u < held_out {
            test.push(i);
        } else {
            train.push(i);
        }
    }
    if keyed.len() >= 2 && (test.is_empty() || train.is_empty()) {
        // Too few demos for the fraction to show: the lowest hash is held out.
        keyed.sort_by(|a, b| a.0.total_cmp(&b.0));
        test = vec![keyed[0].1];
        train = keyed[1..].iter().map(|k| k.1).collect();
        train.sort_unstable();
    }
    (train, test)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hash_is_uniform_enough_and_seeded() {
        let ids: Vec<String> = (0..2000).map(|i| format!("calvin-demo-{i:05}")).collect();
        let share = ids.iter().filter(|id| unit(1, id) < 0.2).count() as f64 / ids.len() as f64;
        assert!((share - 0.2).abs() < 0.03, "{share}");
        let differ = ids.iter().filter(|id| (unit(1, id) < 0.2) != (unit(2, id) < 0.2)).count();
        assert!(differ > 300, "another seed, another split: {differ}");
    }
}
