//! The one value parser every numeric option of every subcommand goes through: a finite number within a
//! stated range, refused by clap with that range before any command runs. Whole numbers use clap's own
//! ranged parsers (`value_parser!(u32).range(..)`), which say their range the same way. Beside it, the
//! options several subcommands share.

use lumisurvey_core::text::Compact;

/// `--decoder`, of `decode-audio` and `decode-image` alike.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DecoderKind {
    /// The production decoder.
    Robust,
    /// The paper's algorithm exactly, as a baseline.
    Paper,
}

/// A parser for a finite `f64` from `min` to `max`, both included.
pub fn number(min: f64, max: f64) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    move |text: &str| {
        let range = || format!("{} to {}", Compact(min), Compact(max));
        match text.trim().parse::<f64>() {
            Ok(v) if v.is_finite() && (min..=max).contains(&v) => Ok(v),
            Ok(v) if v.is_finite() => Err(format!("{} is outside {}", Compact(v), range())),
            _ => Err(format!("not a finite number: expected {}", range())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_in_range_pass_and_the_rest_name_the_range() {
        let p = number(100.0, 100_000.0);
        assert_eq!(p("4000"), Ok(4000.0));
        assert_eq!(p("1e-300"), Err("1e-300 is outside 100 to 100000".into()));
        assert_eq!(p("nan"), Err("not a finite number: expected 100 to 100000".into()));
        assert_eq!(p("inf"), Err("not a finite number: expected 100 to 100000".into()));
        assert_eq!(p("-1e300").unwrap_err(), "-1e300 is outside 100 to 100000");
        assert!(p("loud").is_err());
    }
}
