//! Reports: the measured documents of `wallfollow report` and the benchmark they
//! build on, so the docs never hold a hand-typed number.
//!
//! - [`paper`]: the paper's findings over several seeds (`docs/paper-report.md`);
//! - [`compare`]: beyond the paper, followers and convoys compared (`docs/compare.md`);
//! - [`ir_leader`]: the wall follower on IR sensors against the R&B leader
//!   (`docs/ir-leader.md`);
//! - [`performance`]: the swarm benchmark and the paper scenario timed
//!   (`docs/performance.md`);
//! - [`bench`](mod@bench): the swarm workload that `wallfollow bench swarm` runs;
//! - [`kernel`]: the workload's minimal kernel, the lower bound `bench swarm --kernel` runs.

pub mod bench;
pub mod compare;
pub mod floor;
pub mod ir_leader;
pub mod kernel;
pub mod paper;
pub mod performance;

use crate::run::RunError;
use crate::scenario::ScenarioError;
use std::path::PathBuf;

/// Errors of a report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A scenario is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A run failed.
    #[error(transparent)]
    Run(#[from] RunError),
    /// Writing the report failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

impl ReportError {
    /// [`ErrorKind::Input`](crate::ErrorKind::Input) for an invalid scenario, else
    /// [`ErrorKind::Failure`](crate::ErrorKind::Failure).
    pub fn kind(&self) -> crate::ErrorKind {
        match self {
            ReportError::Scenario(e) => e.kind(),
            ReportError::Run(_) | ReportError::Io { .. } => crate::ErrorKind::Failure,
        }
    }
}
