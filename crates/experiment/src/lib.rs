//! Experiments of wallfollow: scenario files (parse, override, validate) and what is
//! built on them (runs, metrics, writers, reports). Plots are drawn by
//! `wallfollow-plot`; campaigns (sweeps) live in `wallfollow-campaign`.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod check;
pub mod metrics;
pub mod report;
pub mod run;
pub mod scenario;
pub mod stats;

/// What an error means for the user, and so the command line's exit code: bad input
/// (2) or a failure (1). Each library error type says its kind (`kind()`), so no
/// one classifies errors by their messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The input is wrong (a scenario, a sweep spec, an argument), found before
    /// anything ran or was written: exit code 2.
    Input,
    /// Anything else (I/O, a run or a measurement that failed): exit code 1.
    Failure,
}

/// Text shown on one line: control characters (newlines, carriage returns, tabs,
/// escapes...) as Rust escapes (`\n`, `\r`, `\t`, `\u{1b}`), everything else as it
/// is. Error messages show user text (file names, `--set` overrides, names and
/// values from a scenario) through it, so that every message is one line.
#[derive(Debug, Clone, Copy)]
pub struct OneLine<'a>(pub &'a str);

impl std::fmt::Display for OneLine<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        use std::fmt::Write;
        for c in self.0.chars() {
            if c.is_control() {
                write!(f, "{}", c.escape_debug())?;
            } else {
                f.write_char(c)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::OneLine;

    #[test]
    fn one_line_escapes_control_characters_only() {
        assert_eq!(OneLine("a\nb\r\tc\u{1b}[0m").to_string(), "a\\nb\\r\\tc\\u{1b}[0m");
        assert_eq!(OneLine("C:\\x \"q\" é ünïcode").to_string(), "C:\\x \"q\" é ünïcode");
        assert_eq!(OneLine("").to_string(), "");
    }
}
