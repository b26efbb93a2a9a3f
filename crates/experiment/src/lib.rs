//! Experiments of wallfollow: scenario files (parse, override, validate) and what is
//! built on them (runs, metrics, writers, reports). Plots are drawn by
//! `wallfollow-plot`; campaigns (sweeps) live in `wallfollow-campaign`.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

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
