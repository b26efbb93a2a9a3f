//! A wallfollow run directory read into typed data, for viewers and exporters.
//!
//! A run directory (`wallfollow run --out DIR`, `wallfollow robot --out DIR`,
//! `wallfollow fake-epuck --out DIR`, or a sweep's `runs/<id>/`) holds:
//!
//! - `world.json` ([`World`]): the scenario as a reader needs it, resolved: walls
//!   as polylines and segments, robots' names, colours, radii and start poses,
//!   the IR ring. Written by this crate's format, so no reader parses scenarios.
//! - `trajectory.csv`: one row per robot per control step (period): time, pose,
//!   mode, wheel speeds, clearance, contacts, largest IR value, the steered
//!   detection's sender and provenance.
//! - `detections.csv`: one row per R&B detection.
//! - `ir.csv` ([`IR_COLUMNS`]): one row per robot per step, the eight raw IR
//!   values.
//! - `summary.json`: the run's metrics (its layout depends on the source: kept as
//!   JSON).
//!
//! Runs on real robots have no ground truth: poses from odometry, and the
//! provenance, surface, true bearing, path length, clearance and contacts columns
//! are empty. The reader keeps such values as `None`; [`RunLog::ground_truth`] says
//! which kind of run it is.
//!
//! Every error is one line naming the file (and the line of a CSV file).
#![forbid(unsafe_code)]

mod read;
mod world;

pub use read::{Detection, IrTrack, Provenance, RunLog, Track};
pub use world::{IrRing, Robot, Source, WORLD_FORMAT, Wall, World};

use std::path::PathBuf;

/// Columns of ir.csv, one row per robot per control step: time (s), robot name,
/// and the raw readings of the eight IR proximity sensors ps0..ps7 (0..4095,
/// larger is nearer; sensor directions in world.json's `ir`).
pub const IR_COLUMNS: [&str; 10] = ["t", "robot", "ir0", "ir1", "ir2", "ir3", "ir4", "ir5", "ir6", "ir7"];

/// File names in a run directory.
pub mod files {
    /// The resolved scenario ([`crate::World`]).
    pub const WORLD: &str = "world.json";
    /// Poses and modes.
    pub const TRAJECTORY: &str = "trajectory.csv";
    /// R&B detections.
    pub const DETECTIONS: &str = "detections.csv";
    /// Raw IR readings ([`crate::IR_COLUMNS`]).
    pub const IR: &str = "ir.csv";
    /// Metrics.
    pub const SUMMARY: &str = "summary.json";
}

/// Why a run directory cannot be read. Each is one line naming the file.
#[derive(Debug, thiserror::Error)]
pub enum RunLogError {
    /// The directory does not exist (or is not a directory).
    #[error("{}: no such directory", .0.display())]
    NoDir(PathBuf),
    /// The directory holds no run.
    #[error(
        "{}: not a run directory (no summary.json and trajectory.csv): give the --out directory of \
         `wallfollow run`, `wallfollow robot` or `wallfollow fake-epuck`",
        .0.display()
    )]
    NotRunDir(PathBuf),
    /// A file the reader needs is missing.
    #[error("{}: missing ({why})", path.display())]
    Missing {
        /// The file.
        path: PathBuf,
        /// What it is for, or how to get it.
        why: &'static str,
    },
    /// A file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A CSV file does not hold what it should.
    #[error("{}:{line}: {message}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// The line (1-based; the header is line 1).
        line: u64,
        /// What is wrong.
        message: String,
    },
    /// A JSON file does not hold what it should.
    #[error("{}: {message}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}
