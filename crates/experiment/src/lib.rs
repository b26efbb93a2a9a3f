//! Experiments of wallfollow: scenario files (parse, override, validate) and what is
//! built on them (runs, metrics, writers, plots).
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod bench;
pub mod compare;
pub mod metrics;
pub mod perf;
pub mod plot;
pub mod report;
pub mod run;
pub mod scenario;
pub mod stats;
pub mod sweep;
