//! Numbers in sentences as people write them: "1 floor", "2 floors", "(3.25, 4.10) m".

/// `n` and its noun, singular for one.
pub fn count(n: usize, one: &str, many: &str) -> String {
    if n == 1 { format!("1 {one}") } else { format!("{n} {many}") }
}

/// A floor position to the centimetre, with its unit: `(3.25, 4.10) m` (never `-0.00`).
pub fn position_m((x_m, y_m): (f64, f64)) -> String {
    let cm = |v: f64| (v * 100.0).round() / 100.0 + 0.0;
    format!("({:.2}, {:.2}) m", cm(x_m), cm(y_m))
}

#[cfg(test)]
mod tests {
    #[test]
    fn one_is_singular_and_the_rest_plural() {
        assert_eq!(super::count(1, "floor", "floors"), "1 floor");
        assert_eq!(super::count(0, "edit", "edits"), "0 edits");
        assert_eq!(super::count(282, "fingerprint", "fingerprints"), "282 fingerprints");
    }

    #[test]
    fn a_position_is_written_to_the_centimetre() {
        assert_eq!(super::position_m((3.25, 4.1)), "(3.25, 4.10) m");
        assert_eq!(super::position_m((-0.004, 12.0)), "(0.00, 12.00) m");
    }
}
