//! `wallfollow view`: a run directory as one self-contained replay page
//! (replay.html: no network, opens from disk), and a sweep directory as an index
//! page of its results whose rows open each run's replay.
//!
//! The page's code lives in `web/` (HTML, CSS, JavaScript, tested with
//! `node --test crates/view/web/test/`) and is embedded at build time. The run's
//! data is packed as quantised integer columns (positions to 10 µm, headings to
//! 2π/65536, times to 1 ms, detection bearings to 2π/4096 and ranges to 1 mm, or
//! 2π/256 and 2 cm above [`FINE_DETECTIONS`] detections), delta-coded where
//! smooth, byte-shuffled, zlib-compressed and base64-encoded ([`pack`]); the page
//! inflates it with the browser's own `DecompressionStream`.
#![forbid(unsafe_code)]

pub mod pack;
mod replay;
mod sweep;

pub use replay::{BEARING_STEPS, FINE_DETECTIONS, RANGE_STEP_M, Replay, XY_STEP_M, replay_html};
pub use sweep::{SweepIndex, is_sweep_dir, sweep_html, write_sweep_index};

use std::path::{Path, PathBuf};
use wallfollow_runlog::{RunLog, RunLogError};

/// Why a page could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The run directory cannot be read (an input error).
    #[error(transparent)]
    Run(#[from] RunLogError),
    /// A sweep directory's results.csv or sweep.json does not hold what it should
    /// (an input error).
    #[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Sweep {
        /// The file.
        path: PathBuf,
        /// The line of a CSV file.
        line: Option<u64>,
        /// What is wrong.
        message: String,
    },
    /// Writing the page failed.
    #[error("{}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

impl ViewError {
    /// Whether the input is at fault (exit 2), not the machine.
    pub fn is_input(&self) -> bool {
        !matches!(self, ViewError::Write { .. })
    }
}

/// What [`write_replay`] wrote.
#[derive(Debug, Clone)]
pub struct Written {
    /// The page.
    pub path: PathBuf,
    /// Its size, bytes.
    pub bytes: usize,
    /// Poses (trajectory rows) in it.
    pub poses: usize,
    /// Detections in it.
    pub detections: usize,
}

/// Reads the run directory `dir` and writes its replay page to `out` (default
/// `dir/replay.html`), atomically.
pub fn write_replay(dir: &Path, out: Option<&Path>) -> Result<Written, ViewError> {
    let run = RunLog::read(dir)?;
    let r = replay_html(&run);
    let path = out.map_or_else(|| dir.join("replay.html"), Path::to_path_buf);
    wallfollow_fsio::write_atomic(&path, r.html.as_bytes())
        .map_err(|source| ViewError::Write { path: path.clone(), source })?;
    Ok(Written { path, bytes: r.html.len(), poses: r.poses, detections: r.detections })
}
