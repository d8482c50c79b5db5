//! "Did you mean …?": the closest declared name to a misspelled one, by edit distance.

/// Names longer than this get no suggestion: comparing huge identifiers would cost more than
/// the hint is worth (a 10 MB identifier must not take quadratic time).
const MAX_SUGGESTED_LENGTH: usize = 64;

/// The candidate closest to `wanted`, if it is close enough to be a likely typo: equal up to
/// ASCII case, or within an edit distance of a third of the name's length (so one- and
/// two-letter names, where any other short name would be "close", get case fixes only).
/// Ties go to the earliest candidate, so the answer follows declaration order.
pub(super) fn maybe_close_name<'n>(
    wanted: &str,
    candidates: impl IntoIterator<Item = &'n str>,
) -> Option<&'n str> {
    let wanted_len = wanted.chars().count();
    if wanted_len == 0 || wanted_len > MAX_SUGGESTED_LENGTH {
        return None;
    }
    let limit = wanted_len / 3;
    let wanted_chars: Vec<char> = wanted.chars().collect();
    let mut best: Option<(usize, &'n str)> = None;
    for candidate in candidates {
        if candidate == wanted {
            continue;
        }
        if candidate.eq_ignore_ascii_case(wanted) {
            return Some(candidate);
        }
        let candidate_len = candidate.chars().count();
        if candidate_len.abs_diff(wanted_len) > limit || candidate_len > MAX_SUGGESTED_LENGTH {
            continue;
        }
        let distance = edit_distance(&wanted_chars, candidate);
        if distance <= limit && best.is_none_or(|(known, _)| distance < known) {
            best = Some((distance, candidate));
        }
    }
    best.map(|(_, name)| name)
}

/// Levenshtein distance (insert, delete, substitute, all cost 1), two rows of memory.
fn edit_distance(wanted: &[char], candidate: &str) -> usize {
    let mut previous: Vec<usize> = (0..=wanted.len()).collect();
    let mut current = vec![0; wanted.len() + 1];
    for (row, c) in candidate.chars().enumerate() {
        current[0] = row + 1;
        for (column, &w) in wanted.iter().enumerate() {
            let substitute = previous[column] + usize::from(w != c);
            current[column + 1] = substitute.min(previous[column + 1] + 1).min(current[column] + 1);
        }
        std::mem::swap(&mut previous, &mut current);
    }
    previous[wanted.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_counts_edits() {
        let chars = |s: &str| s.chars().collect::<Vec<_>>();
        assert_eq!(edit_distance(&chars("Objct"), "Object"), 1);
        assert_eq!(edit_distance(&chars("kitten"), "sitting"), 3);
        assert_eq!(edit_distance(&chars(""), "abc"), 3);
        assert_eq!(edit_distance(&chars("same"), "same"), 0);
    }

    #[test]
    fn suggests_the_closest_name_or_none() {
        let names = ["Location", "Object", "ObjectAt"];
        assert_eq!(maybe_close_name("Objct", names), Some("Object"));
        assert_eq!(maybe_close_name("objectat", names), Some("ObjectAt"));
        assert_eq!(maybe_close_name("Robot", names), None);
        assert_eq!(maybe_close_name("x", ["y", "z"]), None);
        assert_eq!(maybe_close_name("X", ["y", "x"]), Some("x"));
        assert_eq!(maybe_close_name("cub", ["cube", "tub"]), Some("cube"));
        assert_eq!(maybe_close_name(&"a".repeat(100), ["a"]), None);
    }
}
