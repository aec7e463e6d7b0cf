//! Text for people: numbers that may be extreme, and bytes from a file, made safe to put in a one-line message.
//!
//! - [`Compact`] prints a number as `{}` does while that is short (`4000`, `0.25`, `-20`), and in scientific
//!   form past that (`1e-300`, `1.5e20`), so that a message about a wild value stays one short line.
//! - [`Escaped`] prints text with every control character escaped (`\n`, `\u{1b}`), so that a name or a chunk
//!   ID read from a file can neither break a message onto two lines nor write to the terminal.

use std::fmt;

/// A number printed compactly: plain where that takes at most 12 characters, else in scientific form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compact(pub f64);

impl fmt::Display for Compact {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        let plain = format!("{v}");
        if plain.len() <= 12 || !v.is_finite() {
            return f.write_str(&plain);
        }
        // Scientific with the fewest digits that still read back as the same number, up to six.
        let scientific = (0..=5).map(|digits| format!("{v:.digits$e}")).find(|s| s.parse::<f64>() == Ok(v));
        match scientific {
            Some(s) => f.write_str(&s),
            None => write!(f, "{v:.6e}"),
        }
    }
}

/// Text with its control characters escaped as Rust writes them (`\n`, `\t`, `\u{1b}`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Escaped<'a>(pub &'a str);

impl fmt::Display for Escaped<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for c in self.0.chars() {
            if c.is_control() {
                write!(f, "{}", c.escape_default())?;
            } else {
                write!(f, "{c}")?;
            }
        }
        Ok(())
    }
}

/// Bytes read from a file (a chunk ID, a field), as text: invalid UTF-8 replaced, control characters escaped.
pub fn escape_bytes(bytes: &[u8]) -> String {
    Escaped(&String::from_utf8_lossy(bytes)).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_numbers_print_plainly_and_long_ones_in_scientific_form() {
        for (v, want) in [
            (4000.0, "4000"),
            (0.25, "0.25"),
            (-20.0, "-20"),
            (1e-300, "1e-300"),
            (1e300, "1e300"),
            (1.5e20, "1.5e20"),
            (-2.5e-9, "-2.5e-9"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
        ] {
            assert_eq!(Compact(v).to_string(), want, "{v:e}");
        }
        let third = Compact(1.0 / 3.0 * 1e-10).to_string();
        assert!(third.len() <= 12, "{third}");
    }

    #[test]
    fn control_characters_are_escaped_and_the_rest_kept() {
        assert_eq!(Escaped("da\nta\u{1b}[2J é").to_string(), "da\\nta\\u{1b}[2J é");
        assert_eq!(escape_bytes(b"d\xffa\r"), "d\u{fffd}a\\r");
    }
}
