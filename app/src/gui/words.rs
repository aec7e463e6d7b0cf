//! Numbers in sentences as people write them: "1 floor", "2 floors".

/// `n` and its noun, singular for one.
pub fn count(n: usize, one: &str, many: &str) -> String {
    if n == 1 { format!("1 {one}") } else { format!("{n} {many}") }
}

#[cfg(test)]
mod tests {
    #[test]
    fn one_is_singular_and_the_rest_plural() {
        assert_eq!(super::count(1, "floor", "floors"), "1 floor");
        assert_eq!(super::count(0, "edit", "edits"), "0 edits");
        assert_eq!(super::count(282, "fingerprint", "fingerprints"), "282 fingerprints");
    }
}
