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
