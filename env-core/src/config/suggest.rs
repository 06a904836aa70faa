//! "Did you mean" suggestions for misspelt keys and choices.

/// Optimal-string-alignment distance (Levenshtein plus adjacent transpositions), so that the
/// most common typo, two swapped letters (`platfrom`), costs 1 instead of 2.
pub(crate) fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    // Three rolling rows: the transposition step looks two rows back.
    let mut prev2 = vec![0usize; b.len() + 1];
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0usize; b.len() + 1];
    for i in 1..=a.len() {
        cur[0] = i;
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut d = (prev[j] + 1).min(cur[j - 1] + 1).min(prev[j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                d = d.min(prev2[j - 2] + 1);
            }
            cur[j] = d;
        }
        std::mem::swap(&mut prev2, &mut prev);
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The candidate closest to `word`, if it is close enough to be a plausible typo: a
/// case-insensitive match, or an edit distance of at most 3 that does not rewrite the whole
/// word (otherwise `x` would "suggest" `y`). Ties go to the first candidate, so callers pass
/// candidates in a deterministic order.
pub(crate) fn closest<'a, I>(word: &str, candidates: I) -> Option<&'a str>
where
    I: IntoIterator<Item = &'a str>,
{
    let lower = word.to_lowercase();
    let mut best: Option<(usize, &'a str)> = None;
    for cand in candidates {
        if cand == word {
            continue;
        }
        let d = edit_distance(&lower, &cand.to_lowercase());
        let plausible = d == 0 || (d <= 3 && d < lower.chars().count().max(cand.chars().count()));
        if plausible && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, cand));
        }
    }
    best.map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances() {
        assert_eq!(edit_distance("", ""), 0);
        assert_eq!(edit_distance("abc", ""), 3);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("platfrom_mass", "platform_mass"), 1);
        assert_eq!(edit_distance("distnce", "distance"), 1);
    }

    #[test]
    fn suggestions() {
        let c = ["platform_mass", "platform_radius", "wheel_mass"];
        assert_eq!(closest("platfrom_mass", c), Some("platform_mass"));
        assert_eq!(closest("Platform_Mass", c), Some("platform_mass"));
        assert_eq!(closest("wheel_mas", c), Some("wheel_mass"));
        assert_eq!(closest("completely_else", c), None);
        assert_eq!(closest("x", ["y", "kp"]), None);
        assert_eq!(closest("kp", ["ki"]), Some("ki"));
        // The exact key is never suggested for itself.
        assert_eq!(closest("wheel_mass", c), None);
    }
}
