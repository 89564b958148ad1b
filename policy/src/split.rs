//! The held-out split, by demo: every segment of a demo is on the same
//! side, so no held-out frame has a near-duplicate neighbour in training.
//! A demo is held out when a seeded hash of its id falls under the
//! fraction, so the split depends only on the seed and the ids (not on
//! file order or on which other demos are present).

/// FNV-1a of the id, mixed with the seed by SplitMix64's finaliser, in `[0, 1)`.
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

/// Whether each demo (by id) is held out. With two or more demos both
/// sides get at least one.
pub fn held_out(ids: &[&str], seed: u64, fraction: f64) -> Vec<bool> {
    let keys: Vec<f64> = ids.iter().map(|id| unit(seed, id)).collect();
    let mut out: Vec<bool> = keys.iter().map(|&u| u < fraction).collect();
    if ids.len() >= 2 && (out.iter().all(|&h| h) || out.iter().all(|&h| !h)) {
        // Too few demos for the fraction to show: the lowest hash alone is held out.
        let lowest = keys.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)).map_or(0, |(i, _)| i);
        out = (0..ids.len()).map(|i| i == lowest).collect();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_split_is_seeded_and_near_the_fraction() {
        let ids: Vec<String> = (0..2000).map(|i| format!("calvin-demo-{i:05}")).collect();
        let refs: Vec<&str> = ids.iter().map(String::as_str).collect();
        let a = held_out(&refs, 1, 0.2);
        let share = a.iter().filter(|&&h| h).count() as f64 / a.len() as f64;
        assert!((share - 0.2).abs() < 0.03, "{share}");
        assert_eq!(a, held_out(&refs, 1, 0.2));
        let differ = a.iter().zip(held_out(&refs, 2, 0.2)).filter(|(x, y)| **x != *y).count();
        assert!(differ > 300, "another seed, another split: {differ}");
        assert_eq!(held_out(&["a", "b"], 1, 0.0).iter().filter(|&&h| h).count(), 1, "both sides get a demo");
    }
}
