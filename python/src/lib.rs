//! `wallfollow._wallfollow`: the native module of the `wallfollow` Python package
//! (python/README.md). Thin: every scenario check, run, metric, log and sweep is
//! the Rust crates' (`wallfollow-experiment`, `wallfollow-sim`,
//! `wallfollow-campaign`); this module converts arguments and results and holds
//! the Python controllers (`controller.rs`). The package's `__init__.py` adds the
//! DataFrames and plots on top.
//!
//! The GIL is released during every long piece of Rust work (runs, sweeps,
//! simulation steps without Python controllers): other Python threads run
//! meanwhile.
#![forbid(unsafe_code)]
// the Python-facing items are documented by their docstrings (and the .pyi stubs)
#![allow(missing_docs)]

mod controller;
mod errors;
mod interrupt;
mod scenario;
mod simulation;

use pyo3::prelude::*;
use pyo3::types::PyBytes;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use wallfollow_experiment::run::{self, RunOptions};

pub use errors::{RunError, ScenarioError, WallfollowError};
use scenario::PyScenario;

/// What one run produced: summary.json's text, the logs (in memory, or the files
/// in `out`), each robot's path (decimated to 1 mm, m) and final pose.
#[pyclass(module = "wallfollow", name = "RunOutput", frozen)]
pub struct RunOutput {
    /// The scenario run.
    #[pyo3(get)]
    scenario: Py<PyScenario>,
    /// summary.json's text, byte for byte.
    #[pyo3(get)]
    summary_json: String,
    /// trajectory.csv's bytes when the run kept its logs in memory (`out=None`).
    #[pyo3(get)]
    trajectory_csv: Option<Py<PyBytes>>,
    /// detections.csv's bytes when the run kept its logs in memory.
    #[pyo3(get)]
    detections_csv: Option<Py<PyBytes>>,
    /// ir.csv's bytes when the run kept its logs in memory.
    #[pyo3(get)]
    ir_csv: Option<Py<PyBytes>>,
    /// The output directory, if the run wrote one.
    #[pyo3(get)]
    out: Option<PathBuf>,
    /// Per robot (scenario order), its path as (x m, y m) points 1 mm apart or more.
    #[pyo3(get)]
    paths: Vec<Vec<(f64, f64)>>,
    /// Per robot, its final pose (x m, y m, theta rad).
    #[pyo3(get)]
    final_poses: Vec<(f64, f64, f64)>,
    /// Steps simulated.
    #[pyo3(get)]
    steps: u64,
}

/// Runs a scenario (a `Scenario`, or a scenario file loaded with `overrides`
/// and `seed` as `load` does) as `wallfollow run` does. With `out`, writes exactly the
/// CLI's files there (summary.json, world.json, and trajectory.csv, detections.csv
/// and ir.csv with `logs`, trajectory.svg and .png with `plots`); without it, keeps the logs in
/// memory (`logs`) and writes nothing. `threads` >= 1 (results do not depend on
/// it); `max_output_bytes` as the CLI's `--max-output-bytes` (0: no limit). The
/// GIL is released while the run goes; Ctrl-C (`KeyboardInterrupt`) stops it
/// within a step, with nothing written to `out`.
#[pyfunction]
#[pyo3(signature = (scenario, out=None, overrides=None, seed=None, threads=1, logs=true, plots=true, max_output_bytes=run::DEFAULT_MAX_OUTPUT_BYTES))]
#[allow(clippy::too_many_arguments)] // Python keyword arguments
fn run_scenario(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    out: Option<PathBuf>,
    overrides: Option<&Bound<'_, PyAny>>,
    seed: Option<u64>,
    threads: usize,
    logs: bool,
    plots: bool,
    max_output_bytes: u64,
) -> PyResult<RunOutput> {
    let scenario = scenario::scenario_arg(scenario, overrides, seed)?;
    let sc = scenario.bind(py).get();
    let threads = errors::threads(threads)?;
    let max_output_bytes = if max_output_bytes == 0 { u64::MAX } else { max_output_bytes };
    let s = &sc.inner;
    let stop = AtomicBool::new(false);
    let context = format!("running {}", sc.path.display());
    let (result, logs) = match &out {
        Some(dir) => {
            let opts = RunOptions { threads, logs, plots, max_output_bytes };
            let r =
                interrupt::detach_until_interrupt(py, &stop, || run::run_to_dir_until(s, dir, opts, &stop))?;
            (r.map_err(|e| errors::to_py(&e, e.kind(), Some(&context)))?, None)
        }
        None if logs => {
            let r = interrupt::detach_until_interrupt(py, &stop, || {
                run::simulate_logged(s, threads, max_output_bytes, &stop)
            })?;
            let (r, l) = r.map_err(|e| errors::to_py(&e, e.kind(), Some(&context)))?;
            (r, Some(l))
        }
        None => {
            let r = interrupt::detach_until_interrupt(py, &stop, || run::simulate_until(s, threads, &stop))?;
            (r.map_err(|e| errors::to_py(&e, e.kind(), Some(&context)))?, None)
        }
    };
    let bytes = |b: &[u8]| Some(PyBytes::new(py, b).unbind());
    let (trajectory_csv, detections_csv, ir_csv) = match logs {
        Some(l) => (bytes(&l.trajectory_csv), bytes(&l.detections_csv), bytes(&l.ir_csv)),
        None => (None, None, None),
    };
    Ok(RunOutput {
        scenario,
        summary_json: result.summary.to_json(),
        trajectory_csv,
        detections_csv,
        ir_csv,
        out,
        paths: result.paths.iter().map(|p| p.iter().map(|q| (q[0], q[1])).collect()).collect(),
        final_poses: result.final_poses.iter().map(|p| (p[0], p[1], p[2])).collect(),
        steps: result.steps,
    })
}

/// What a sweep did: runs in it, run now, skipped (already in the journal),
/// failed (in all of results.csv), the results file and the wall-clock time, s.
#[pyclass(module = "wallfollow", name = "SweepOutput", frozen)]
pub struct SweepOutput {
    #[pyo3(get)]
    runs: usize,
    #[pyo3(get)]
    ran: usize,
    #[pyo3(get)]
    skipped: usize,
    #[pyo3(get)]
    failed: usize,
    #[pyo3(get)]
    results: PathBuf,
    #[pyo3(get)]
    wall_s: f64,
}

/// Runs the sweep spec at `spec` into the directory `out` as `wallfollow sweep
/// SPEC --out OUT --jobs JOBS` does (resumable: runs already in `out`'s journal
/// are skipped), with the GIL released. `keep_runs` and `retry_failed` as the
/// CLI's flags.
#[pyfunction]
#[pyo3(signature = (spec, out, jobs=2, keep_runs=false, retry_failed=false))]
fn run_sweep(
    py: Python<'_>,
    spec: PathBuf,
    out: PathBuf,
    jobs: usize,
    keep_runs: bool,
    retry_failed: bool,
) -> PyResult<SweepOutput> {
    use wallfollow_campaign as sweep;
    let jobs = errors::threads(jobs)?;
    let spec = sweep::Spec::load(&spec).map_err(|e| errors::to_py(&e, e.kind(), None))?;
    let opts = sweep::SweepOptions { jobs, keep_runs, retry_failed, ..Default::default() };
    let r = py
        .detach(|| sweep::run_sweep(&spec, &out, &opts, &sweep::Quiet))
        .map_err(|e| errors::to_py(&e, e.kind(), None))?;
    Ok(SweepOutput {
        runs: r.runs,
        ran: r.ran,
        skipped: r.skipped,
        failed: r.failed,
        results: r.results,
        wall_s: r.wall_s,
    })
}

/// The native module.
#[pymodule]
fn _wallfollow(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("WallfollowError", py.get_type::<WallfollowError>())?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("RunError", py.get_type::<RunError>())?;
    m.add_class::<PyScenario>()?;
    m.add_class::<RunOutput>()?;
    m.add_class::<SweepOutput>()?;
    m.add_class::<simulation::PySimulation>()?;
    m.add_class::<controller::PyReadings>()?;
    m.add_class::<controller::PyRabReading>()?;
    m.add_function(wrap_pyfunction!(scenario::load, m)?)?;
    m.add_function(wrap_pyfunction!(run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(run_sweep, m)?)?;
    m.add("DEFAULT_MAX_OUTPUT_BYTES", run::DEFAULT_MAX_OUTPUT_BYTES)?;
    Ok(())
}
