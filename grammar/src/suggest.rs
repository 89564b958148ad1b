//! "Did you mean" suggestions: the closest candidate by edit distance,
//! case-insensitively, when it is close enough to be a plausible typo.

/// Optimal string alignment distance (Levenshtein plus adjacent swaps).
pub fn distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().flat_map(char::to_lowercase).collect();
    let b: Vec<char> = b.chars().flat_map(char::to_lowercase).collect();
    let (n, m) = (a.len(), b.len());
    let mut d = vec![vec![0usize; m + 1]; n + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for (j, cell) in d[0].iter_mut().enumerate() {
        *cell = j;
    }
    for i in 1..=n {
        for j in 1..=m {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            d[i][j] = (d[i - 1][j] + 1).min(d[i][j - 1] + 1).min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                d[i][j] = d[i][j].min(d[i - 2][j - 2] + 1);
            }
        }
    }
    d[n][m]
}

fn normalized(s: &str) -> String {
    s.chars().filter(|c| !matches!(c, '-' | '_' | '?' | ':')).flat_map(char::to_lowercase).collect()
}

/// [`distance`] when it is at most `limit`, else `None`; rows stop as soon
/// as none of their cells is within the limit, so comparing a name with
/// thousands of candidates costs a few cells each.
fn distance_within(a: &[char], b: &[char], limit: usize) -> Option<usize> {
    let (n, m) = (a.len(), b.len());
    if n.abs_diff(m) > limit {
        return None;
    }
    let mut before: Vec<usize> = Vec::new();
    let mut prev: Vec<usize> = (0..=m).collect();
    let mut row = vec![0usize; m + 1];
    for i in 1..=n {
        row[0] = i;
        for j in 1..=m {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            row[j] = (prev[j] + 1).min(row[j - 1] + 1).min(prev[j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                row[j] = row[j].min(before[j - 2] + 1);
            }
        }
        if row.iter().min().is_some_and(|&least| least > limit) {
            return None;
        }
        before = std::mem::replace(&mut prev, std::mem::take(&mut row));
        row = vec![0usize; m + 1];
    }
    Some(prev[m]).filter(|&d| d <= limit)
}

/// The candidate closest to `name`, if plausibly a typo of it. Names that
/// differ only by `-`/`_` or by an `is-` prefix (`is-lifted` vs `lifted`)
/// count as close, since those are the slips LLM-written domains make.
pub fn closest<'c>(name: &str, candidates: impl IntoIterator<Item = &'c str>) -> Option<&'c str> {
    let target = normalized(name);
    let target_chars: Vec<char> = target.chars().collect();
    let stripped = |s: &str| -> String { normalized(s.strip_prefix("is-").or_else(|| s.strip_prefix("is_")).unwrap_or(s)) };
    let stripped_name = stripped(name);
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        if c.eq_ignore_ascii_case(name) {
            continue;
        }
        let nc = normalized(c);
        let nc_chars: Vec<char> = nc.chars().collect();
        // Very short names (`?y`) are one substitution from any other short
        // name: for them only a dropped or doubled character counts.
        let (lt, lc) = (target_chars.len(), nc_chars.len());
        let longest = lt.max(lc);
        let limit = if longest <= 2 { usize::from(lt != lc) } else { (longest / 3).max(1) };
        // An `is-` prefix is at most 3 characters of difference.
        let same = nc == target || (lt.abs_diff(lc) <= 3 && stripped(c) == stripped_name);
        let dist = if same { Some(0) } else { distance_within(&target_chars, &nc_chars, limit) };
        if let Some(dist) = dist {
            if best.is_none_or(|(d, _)| dist < d) {
                best = Some((dist, c));
            }
        }
    }
    best.map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_typos_and_prefix_slips() {
        assert_eq!(closest("is-lifted", ["lifted", "is-open"]), Some("lifted"));
        assert_eq!(closest("on-tabel", ["on-table", "clear"]), Some("on-table"));
        assert_eq!(closest("lift_block", ["lift-block"]), Some("lift-block"));
        assert_eq!(closest("xyz", ["on-table", "clear"]), None);
        assert_eq!(closest("?y", ["?x"]), None);
        assert_eq!(closest("qq", ["q"]), Some("q"));
        assert_eq!(closest("?Y", ["?y"]), None, "same name up to case is not a suggestion");
        assert_eq!(closest(":predicate", [":predicates", ":types"]), Some(":predicates"));
    }

    #[test]
    fn distance_counts_swaps_as_one() {
        assert_eq!(distance("abcd", "abdc"), 1);
        assert_eq!(distance("", "abc"), 3);
    }

    proptest::proptest! {
        #[test]
        fn bounded_distance_agrees_with_the_full_one(a in "[abc-]{0,8}", b in "[abc-]{0,8}", limit in 0usize..5) {
            let (x, y): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
            let full = distance(&a, &b);
            proptest::prop_assert_eq!(distance_within(&x, &y, limit), Some(full).filter(|&d| d <= limit));
        }
    }
}
