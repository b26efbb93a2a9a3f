//! Experiment campaigns: parameter sweeps and Monte Carlo runs of a scenario, in
//! parallel, resumable after any crash, split into shards for a cluster, merged and
//! plotted.
//!
//! # The spec
//! A sweep is described by a TOML file ([`Spec`]):
//! ```toml
//! base = "../scenarios/paper-fig5.toml"   # absolute, or relative to this file
//! seeds = [1, 2, 3]                       # or: replicates = 20 (seeds 1 to 20)
//! [set]                                   # optional: overrides applied to every run
//! "experiment.duration_s" = 30.0
//! [grid]                                  # optional: every combination is one grid point
//! "robots.follower.track.mirror_filter" = ["none", "farther"]
//! "media.rab.reflections" = [true, false]
//! ```
//! Keys of `[set]` and `[grid]` are the dotted paths of `wallfollow run --set`
//! (robots by name); the values are TOML values. Every grid point × seed is one run.
//! Grid points are numbered in row-major order (the first parameter varies slowest),
//! and run `index = point × seeds + seed index`; its id is the index zero-padded
//! ([`Spec::run_id`]), so ids never depend on the machine, the shard split or the
//! number of jobs.
//!
//! # Outputs
//! A sweep's output directory holds
//! - `sweep.json`: the [`Manifest`] (which sweep, which shard, the columns);
//! - `journal.jsonl`: one [`Record`] per finished run, appended with one write and
//!   one `fsync` each: the source of truth ([`journal`]);
//! - `results.csv`: one row per run, sorted by run id, rewritten atomically (`wallfollow_fsio`
//!   temporary file, fsync, rename) from the journal; columns `run`, each grid parameter, `seed`,
//!   `status` (`ok` or `failed`), each metric as `<robot>.<metric>` (robots in
//!   scenario order, then `convoy.*` and other groups; metrics sorted), then `error`;
//! - `timing.csv`: host and seconds spent per run (kept out of results.csv so that
//!   it is byte-identical on any machine);
//! - `sweep.lock`: locked while a sweep writes into the directory, so that a
//!   second sweep into it stops at once with an input error naming the holder's
//!   pid (an advisory lock, released by the operating system however the holder
//!   ends);
//! - `runs/<id>/` with `--keep-runs`: each run's full outputs ([`wallfollow_experiment::run::run_to_dir`]).
//!
//! Killing a sweep at any moment leaves whole rows only; running it again skips the
//! runs in the journal. [`merge()`] joins shard directories, [`slurm`] writes
//! (and submits) a Slurm job array, [`plot()`] draws a metric against a parameter.
#![forbid(unsafe_code)]

pub mod board;
mod exec;
pub mod journal;
mod lock;
mod merge;
mod plot;
pub mod slurm;
mod spec;

use std::path::PathBuf;

pub use exec::{Progress, Quiet, SweepOptions, SweepReport, run_sweep};
pub use journal::{Manifest, Record, Status};
pub use lock::LOCK;
pub use merge::{MergeReport, merge};
pub use plot::{PlotRequest, plot};
pub use spec::{Level, Param, RunPlan, Shard, Spec, replicate_seeds};

use wallfollow_experiment::{ErrorKind, OneLine};

/// The most threads a run, or jobs a sweep, uses: 4 × the cores the process may use
/// (`std::thread::available_parallelism`), and at least 8. Results never depend on
/// the count; beyond the cores more threads only cost time (a run with 1,024
/// threads took 12.8 times as long), so larger requests are reduced to this.
pub fn max_parallelism() -> usize {
    (4 * std::thread::available_parallelism().map_or(1, usize::from)).max(8)
}
use wallfollow_experiment::scenario::ScenarioError;

/// Why a sweep, a merge or a plot could not be done. [`SweepError::is_input`] tells
/// input errors (the command line exits 2, nothing ran) from the rest. The spec's
/// text in a message is shown with its control characters escaped ([`OneLine`]).
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The spec file cannot be read.
    #[error("{}: cannot read the sweep spec: {error}", path.display())]
    SpecIo {
        /// The path given.
        path: PathBuf,
        /// What the operating system said.
        error: std::io::Error,
    },
    /// The spec is malformed: TOML syntax, an unknown key, a value of the wrong type,
    /// an empty list of values, an unreadable base scenario...
    #[error("{}{}: {}: {}", OneLine(origin), line_suffix(*line), OneLine(key), OneLine(message))]
    Spec {
        /// The spec file.
        origin: String,
        /// 1-based line of the offending key or value, if known.
        line: Option<usize>,
        /// The key (`base`, `seeds`, `grid."media.rab.reflections"`...).
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The scenario of a grid point cannot be built: a dotted path that does not
    /// exist, a value of the wrong type, an invalid base scenario.
    #[error("{}{}: {}: {error}", OneLine(origin), line_suffix(*line), OneLine(key))]
    Scenario {
        /// The spec file.
        origin: String,
        /// 1-based line of the grid value or key responsible, if known.
        line: Option<usize>,
        /// The key and value responsible (`grid."media.rab.reflections" = "yes"`), or
        /// `base` when the base scenario itself is invalid.
        key: String,
        /// The scenario's own error (naming the base file and the `--set` applied).
        error: Box<ScenarioError>,
    },
    /// A `--shard` that is not `K/N` with `0 <= K < N`.
    #[error("{}: --shard {text:?}: {message}", OneLine(origin))]
    Shard {
        /// The spec file.
        origin: String,
        /// The argument as given.
        text: String,
        /// What is wrong.
        message: String,
    },
    /// The output directory holds something else (another sweep, another shard).
    #[error("{}: {message}", dir.display())]
    OutDir {
        /// The directory.
        dir: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Merging shards: a run missing or duplicated, shards of different sweeps.
    #[error("merge: {0}")]
    Merge(String),
    /// Plotting: a parameter or metric that results.csv does not have, no data.
    #[error("{}: {message}", path.display())]
    PlotInput {
        /// The results file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// What the operating system said.
        error: std::io::Error,
    },
    /// Drawing a plot failed.
    #[error("{0}")]
    Plot(#[from] wallfollow_plot::PlotError),
    /// Starting the worker threads, or submitting to Slurm, failed.
    #[error("{0}")]
    Other(String),
}

impl SweepError {
    /// Bad input (found before any run started: the spec, the output directory, the
    /// shards to merge, the columns to plot) or a failure.
    pub fn kind(&self) -> ErrorKind {
        if self.is_input() { ErrorKind::Input } else { ErrorKind::Failure }
    }

    /// Whether the error is bad input (exit code 2): found before any run started.
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            SweepError::SpecIo { .. }
                | SweepError::Spec { .. }
                | SweepError::Scenario { .. }
                | SweepError::Shard { .. }
                | SweepError::OutDir { .. }
                | SweepError::Merge(_)
                | SweepError::PlotInput { .. }
        )
    }
}

fn line_suffix(line: Option<usize>) -> String {
    line.map_or_else(String::new, |l| format!(":{l}"))
}

/// `io::Error` -> [`SweepError::Io`] for `path`.
pub(crate) fn io_err(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> SweepError + '_ {
    move |error| SweepError::Io { path: path.to_path_buf(), error }
}
