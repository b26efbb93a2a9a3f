//! Running a scenario: the simulation loop with its post-step hooks (metrics,
//! trajectory and detection logs streamed to disk), and the run's outputs.
//!
//! Every output is written to a temporary file in the output directory
//! ([`wallfollow_fsio::AtomicFile`]) and moved into place only when the whole run
//! succeeded, so a failed run writes nothing and never destroys the outputs of an
//! earlier one.

use crate::metrics::{ConvoyMetrics, Metrics, RobotMetrics, Role};
use crate::scenario::Scenario;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use wallfollow_fsio::AtomicFile;
use wallfollow_plot::{self as plot, PlotRobot, TrajectoryPlot};
pub use wallfollow_runlog::IR_COLUMNS;
use wallfollow_runlog::{IrRing, Source, WORLD_FORMAT, World};
use wallfollow_sim::{BoxedController, Provenance, SimError, Simulation};

/// Errors while running (not input errors: those are found before a run starts).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The simulator refused the world.
    #[error("{0}")]
    Sim(#[from] SimError),
    /// Writing an output failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Drawing a plot failed.
    #[error("plot: {0}")]
    Plot(String),
    /// A robot's pose, wheel speeds or clearance, or a metric, came out not finite
    /// (NaN or infinite): the run stops there and writes nothing, so a run never
    /// succeeds with NaN in its outputs. Scenario validation's bounds make this
    /// unreachable from a scenario file; a world built by a program can reach it.
    #[error(
        "robot \"{}\": {what} is not finite at step {step} of {steps}: no output written, the files of an \
         earlier run left as they were",
        crate::OneLine(robot)
    )]
    NonFinite {
        /// The robot's name.
        robot: String,
        /// What is not finite: `pose`, `wheel speeds`, `clearance` or `metric <name>`.
        what: String,
        /// The step (1-based) after which it was seen; for a metric, the last step.
        step: u64,
        /// Steps of the whole run.
        steps: u64,
    },
    /// The logs would be larger than [`RunOptions::max_output_bytes`]
    /// ([`estimate_output`]): refused before anything is written, an input error.
    #[error(
        "the run would write about {} of logs ({}), more than the limit of {} (--max-output-bytes {limit}): \
         use --no-logs, shorten the run, or raise --max-output-bytes",
        human_bytes(estimate.total()),
        estimate.describe(),
        human_bytes(*limit)
    )]
    TooLarge {
        /// The estimate.
        estimate: OutputEstimate,
        /// The limit, bytes.
        limit: u64,
    },
    /// The stop flag of [`run_to_dir_until`] was set (SIGINT or SIGTERM): the run
    /// ended early and wrote nothing.
    #[error(
        "interrupted at step {step} of {steps}: no output written, the files of an earlier run left as they were"
    )]
    Interrupted {
        /// Steps done when the flag was seen.
        step: u64,
        /// Steps of the whole run.
        steps: u64,
    },
}

impl RunError {
    /// [`ErrorKind::Input`](crate::ErrorKind::Input) for a run refused before it
    /// started ([`RunError::TooLarge`]); a failure otherwise.
    pub fn kind(&self) -> crate::ErrorKind {
        match self {
            RunError::TooLarge { .. } => crate::ErrorKind::Input,
            _ => crate::ErrorKind::Failure,
        }
    }
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io { path: path.to_path_buf(), source }
}

/// What to produce besides the metrics.
#[derive(Debug, Clone, Copy)]
pub struct RunOptions {
    /// Threads for sensing and control (results do not depend on it).
    pub threads: usize,
    /// Write trajectory.csv, detections.csv and ir.csv.
    pub logs: bool,
    /// Write trajectory.svg and trajectory.png.
    pub plots: bool,
    /// Largest estimated size of the logs ([`estimate_output`]) a run may write,
    /// bytes; a larger one is refused before anything is written
    /// ([`RunError::TooLarge`]). `u64::MAX`: no limit.
    pub max_output_bytes: u64,
}

/// Default [`RunOptions::max_output_bytes`]: 2 GB (2 x 10^9 bytes), a 5-hour run
/// of the paper's two robots or 10 minutes of 100 robots.
pub const DEFAULT_MAX_OUTPUT_BYTES: u64 = 2_000_000_000;

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions { threads: 1, logs: true, plots: true, max_output_bytes: DEFAULT_MAX_OUTPUT_BYTES }
    }
}

/// What a run is estimated to write ([`estimate_output`]), bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputEstimate {
    /// Rows of trajectory.csv (robots x steps).
    pub trajectory_rows: u64,
    /// Bytes of trajectory.csv.
    pub trajectory_bytes: u64,
    /// Rows of detections.csv (estimated).
    pub detection_rows: u64,
    /// Bytes of detections.csv.
    pub detections_bytes: u64,
    /// Rows of ir.csv (robots x steps).
    pub ir_rows: u64,
    /// Bytes of ir.csv.
    pub ir_bytes: u64,
}

impl OutputEstimate {
    /// The three logs, bytes.
    pub fn total(&self) -> u64 {
        self.trajectory_bytes.saturating_add(self.detections_bytes).saturating_add(self.ir_bytes)
    }

    fn describe(&self) -> String {
        format!(
            "trajectory.csv {} in {} rows, detections.csv {} in about {} rows, ir.csv {} in {} rows",
            human_bytes(self.trajectory_bytes),
            self.trajectory_rows,
            human_bytes(self.detections_bytes),
            self.detection_rows,
            human_bytes(self.ir_bytes),
            self.ir_rows
        )
    }
}

/// `n` bytes as `1.2 GB`, `340 MB`, `12 kB` or `512 B` (powers of 1000).
pub fn human_bytes(n: u64) -> String {
    let v = n as f64;
    if n >= 1_000_000_000 {
        format!("{:.1} GB", v / 1e9)
    } else if n >= 1_000_000 {
        format!("{:.0} MB", v / 1e6)
    } else if n >= 1_000 {
        format!("{:.0} kB", v / 1e3)
    } else {
        format!("{n} B")
    }
}

/// Bytes of one CSV record written by the logs' writer.
fn record_bytes(fields: &[&str]) -> u64 {
    let mut w = csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(Vec::new());
    // writing into memory cannot fail
    let _ = w.write_record(fields);
    w.into_inner().map_or(0, |v| v.len() as u64)
}

/// The logs' size, before a run (docs/scenarios.md, "Size of the outputs"):
///
/// - trajectory.csv: one row per robot per step, `steps x robots` rows; each
///   robot's row is measured by writing, with the logs' own CSV writer, a row of
///   that robot's name and the widest values it can hold (time at the end of the
///   run, coordinates at the arena's largest, wheel speeds at the limit x gain,
///   the longest mode name, the longest robot name as steered sender).
/// - detections.csv: per robot and step, `own + copies x heard` rows, where `own`
///   is 2 with own returns (the measured average is 1.5 on paper-fig4), `copies`
///   1.5 with reflections (1 without; 2.0 and 1.2 measured on paper-fig5 and
///   convoy-10) and `heard` the robots in reception range: the others, but at
///   most as many bodies as fit in a disc of `range_m` (`((range_m + r) / r)^2`
///   for the smallest body radius r); at most `max_messages` if capped, 0 with the
///   medium off. A row is measured like a trajectory row.
/// - ir.csv: one row per robot per step, `steps x robots` rows, each measured
///   with the time at the end, the robot's name and eight values of 4095.
///
/// summary.json and the plots are a few hundred kB whatever the run, and not
/// counted.
pub fn estimate_output(s: &Scenario) -> OutputEstimate {
    let steps = step_count(s);
    let n = s.world.robots.len() as u64;
    let t = format!("{:.3}", steps as f64 * s.world.dt_s);
    let coord =
        s.world.walls.iter().flat_map(|w| &w.points).map(|p| p.x.abs().max(p.y.abs())).fold(1.0, f64::max);
    let xy = format!("{:.6}", -coord);
    let longest = s.robots.iter().map(|r| r.name.as_str()).max_by_key(|n| n.len()).unwrap_or("");
    let modes = ["wall_follow", "wall_lost", "tracking", "avoiding", "target_lost", "braitenberg"];
    let mode = modes.iter().copied().max_by_key(|m| m.len()).unwrap_or("");
    let mut trajectory_bytes = 0u64;
    let mut ir_bytes = 0u64;
    for (spec, r) in s.world.robots.iter().zip(&s.robots) {
        let ir_row = [t.as_str(), &r.name, "4095", "4095", "4095", "4095", "4095", "4095", "4095", "4095"];
        ir_bytes = ir_bytes.saturating_add(record_bytes(&ir_row).saturating_mul(steps));
        let wheel = format!("{:.4}", -spec.body.max_wheel_rad_s * spec.motor_gain[0].max(spec.motor_gain[1]));
        let row = [
            t.as_str(),
            &r.name,
            &xy,
            &xy,
            "-3.141593",
            mode,
            &wheel,
            &wheel,
            "0.300000",
            &steps.to_string(),
            "4095",
            longest,
            "corner",
        ];
        trajectory_bytes = trajectory_bytes.saturating_add(record_bytes(&row).saturating_mul(steps));
    }
    let rab = &s.world.rab;
    let per_robot_step = if rab.enabled {
        let r_min = s.world.robots.iter().map(|r| r.body.radius_m).fold(f64::INFINITY, f64::min);
        let fit = ((rab.range_m + r_min) / r_min).powi(2);
        let heard = ((n.saturating_sub(1)) as f64).min(fit);
        let own = if rab.own_returns { 2.0 } else { 0.0 };
        let copies = if rab.reflections { 1.5 } else { 1.0 };
        let rows = own + copies * heard;
        if rab.max_messages > 0 { rows.min(rab.max_messages as f64) } else { rows }
    } else {
        0.0
    };
    let detection_rows = (per_robot_step * (n as f64) * steps as f64).ceil().min(u64::MAX as f64) as u64;
    let range = format!("{:.6}", rab.range_m / rab.wall_reflectivity.max(1e-9));
    let surface = format!(
        "wall{}.segment{}",
        s.world.walls.len(),
        s.world.walls.iter().map(|w| w.points.len()).max().unwrap_or(0)
    );
    let det_row = [
        t.as_str(),
        longest,
        "12",
        longest,
        "-3.141593",
        &range,
        "corner",
        if surface.len() > longest.len() { &surface } else { longest },
        "-3.141593",
        &range,
        "0",
    ];
    let detections_bytes = record_bytes(&det_row).saturating_mul(detection_rows);
    OutputEstimate {
        trajectory_rows: n.saturating_mul(steps),
        trajectory_bytes,
        detection_rows,
        detections_bytes,
        ir_rows: n.saturating_mul(steps),
        ir_bytes,
    }
}

/// summary.json: the run's identity and every robot's metrics. Fields are in
/// alphabetical order, the file's key order; robots by name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// String stability, when a follower follows a follower.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub convoy: Option<ConvoyMetrics>,
    /// Time step, s.
    pub dt_s: f64,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Each robot's metrics, by name.
    pub robots: BTreeMap<String, RobotMetrics>,
    /// The scenario's name.
    pub scenario: String,
    /// The world's seed.
    pub seed: u64,
    /// Steps simulated.
    pub steps: u64,
}

impl Summary {
    /// summary.json's text: pretty-printed JSON with a final newline.
    pub fn to_json(&self) -> String {
        // numbers (non-finite ones become null), strings and maps with string keys:
        // serialising cannot fail
        let mut text = serde_json::to_string_pretty(self).expect("summary.json serialises");
        text.push('\n');
        text
    }

    /// As a JSON value (for tools that walk every number, such as sweeps' results).
    pub fn to_value(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("summary.json serialises")
    }
}

/// The result of a run.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// summary.json's content.
    pub summary: Summary,
    /// Robots' paths (world m), decimated to 1 mm, for plots. A run to a directory
    /// without plots ([`RunOptions::plots`] false) does not record them: each path
    /// is then only the start point (they were its one memory growing with the run,
    /// 16 bytes per mm travelled per robot).
    pub paths: Vec<Vec<[f64; 2]>>,
    /// Robots' final poses (x m, y m, theta rad).
    pub final_poses: Vec<[f64; 3]>,
    /// Steps simulated.
    pub steps: u64,
}

impl RunResult {
    /// A robot's metric, if present.
    pub fn metric(&self, robot: &str, name: &str) -> Option<f64> {
        self.summary.robots.get(robot)?.value(name)
    }
}

/// How each robot is measured (its controller's [`crate::scenario::ControllerParams::role`]).
pub fn roles(s: &Scenario) -> Vec<Role> {
    s.robots.iter().map(|r| r.controller.role()).collect()
}

/// Number of steps the scenario runs.
pub fn step_count(s: &Scenario) -> u64 {
    (s.duration_s / s.world.dt_s).round().max(1.0) as u64
}

/// Builds the simulation of a scenario (with its `[media] wire`).
pub fn build(s: &Scenario) -> Result<Simulation, SimError> {
    let controllers: Vec<BoxedController> = s.robots.iter().map(|r| r.controller.build()).collect();
    let mut sim = Simulation::new(&s.world, controllers)?;
    sim.set_wire(s.wire);
    Ok(sim)
}

/// Columns of trajectory.csv, one row per robot per control step: time (s), robot
/// name, pose (m, m, rad), the controller's mode, wheel speeds (rad/s), clearance to
/// the nearest wall or body (m), contacts so far, the largest raw IR reading, and the
/// sender and provenance of the R&B detection the controller steered on (empty if
/// none).
pub const TRAJECTORY_COLUMNS: [&str; 13] = [
    "t",
    "robot",
    "x",
    "y",
    "theta",
    "mode",
    "left_rad_s",
    "right_rad_s",
    "clearance_m",
    "contacts",
    "ir_max",
    "steered_sender",
    "steered_provenance",
];

/// Columns of detections.csv, one row per R&B detection: time (s), receiving robot,
/// index of the detection in that step, sender, measured bearing (rad) and range
/// (m), true provenance (`direct`, `wall`, `corner`, `body`), the reflecting surface
/// (`wall<i>.segment<j>` or a robot's name), true bearing (rad) and path length (m)
/// of the signal, and whether the controller steered on it (0/1).
pub const DETECTIONS_COLUMNS: [&str; 11] = [
    "t",
    "robot",
    "index",
    "sender",
    "bearing_rad",
    "range_m",
    "provenance",
    "surface",
    "true_bearing_rad",
    "path_m",
    "steered",
];

fn csv_err(path: &Path) -> impl FnOnce(csv::Error) -> RunError + '_ {
    move |e| RunError::Io { path: path.to_path_buf(), source: e.into() }
}

/// The logs streamed during a run: into temporary files of the output directory
/// (`W` = [`AtomicFile`]) or into memory ([`simulate_logged`]), the same bytes.
struct Logs<W: Write> {
    traj: csv::Writer<W>,
    det: csv::Writer<W>,
    ir: csv::Writer<W>,
    traj_path: PathBuf,
    det_path: PathBuf,
    ir_path: PathBuf,
}

impl Logs<AtomicFile> {
    fn create(dir: &Path) -> Result<Self, RunError> {
        let traj_path = dir.join("trajectory.csv");
        let det_path = dir.join("detections.csv");
        let ir_path = dir.join(wallfollow_runlog::files::IR);
        let file = |p: &Path| AtomicFile::create(p).map_err(io_err(p));
        let (traj, det, ir) = (file(&traj_path)?, file(&det_path)?, file(&ir_path)?);
        Logs::with_writers([traj, det, ir], [traj_path, det_path, ir_path])
    }

    /// The three logs, whole, still to be committed.
    fn finish(self) -> Result<[AtomicFile; 3], RunError> {
        self.into_inner()
    }
}

impl Logs<Vec<u8>> {
    fn in_memory() -> Result<Self, RunError> {
        let names = ["trajectory.csv", "detections.csv", wallfollow_runlog::files::IR];
        Logs::with_writers([Vec::new(), Vec::new(), Vec::new()], names.map(PathBuf::from))
    }

    /// The three logs' bytes.
    fn into_bytes(self) -> Result<RunLogs, RunError> {
        let [trajectory_csv, detections_csv, ir_csv] = self.into_inner()?;
        Ok(RunLogs { trajectory_csv, detections_csv, ir_csv })
    }
}

impl<W: Write> Logs<W> {
    /// The logs' CSV writers on `[trajectory, detections, ir]` (`\n` line ends,
    /// fields quoted only when they must be: a name holding a comma, a quote or a
    /// line break, so names round-trip whatever they hold), headers written; the
    /// paths name them in errors.
    fn with_writers(writers: [W; 3], paths: [PathBuf; 3]) -> Result<Self, RunError> {
        let [traj, det, ir] =
            writers.map(|w| csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(w));
        let [traj_path, det_path, ir_path] = paths;
        let mut logs = Logs { traj, det, ir, traj_path, det_path, ir_path };
        logs.traj.write_record(TRAJECTORY_COLUMNS).map_err(csv_err(&logs.traj_path))?;
        logs.det.write_record(DETECTIONS_COLUMNS).map_err(csv_err(&logs.det_path))?;
        logs.ir.write_record(IR_COLUMNS).map_err(csv_err(&logs.ir_path))?;
        Ok(logs)
    }

    /// The three writers' outputs, flushed.
    fn into_inner(self) -> Result<[W; 3], RunError> {
        let traj = self
            .traj
            .into_inner()
            .map_err(|e| RunError::Io { path: self.traj_path, source: e.into_error() })?;
        let det = self
            .det
            .into_inner()
            .map_err(|e| RunError::Io { path: self.det_path, source: e.into_error() })?;
        let ir =
            self.ir.into_inner().map_err(|e| RunError::Io { path: self.ir_path, source: e.into_error() })?;
        Ok([traj, det, ir])
    }

    fn write_state(&mut self, sim: &Simulation, names: &[String], t: f64) -> Result<(), RunError> {
        let t = format!("{t:.3}");
        for (i, st) in sim.states().iter().enumerate() {
            let dets = sim.detections(i);
            let steered = st.decision.steered_to.and_then(|k| dets.get(k));
            let (sender, prov) = match steered {
                Some(d) => (
                    names.get(d.reading.sender as usize).map_or("?", |s| s.as_str()),
                    provenance_name(&d.provenance),
                ),
                None => ("", ""),
            };
            let ir_max = st.ir_raw.iter().copied().max().unwrap_or(0);
            self.traj
                .write_record([
                    t.as_str(),
                    names[i].as_str(),
                    &format!("{:.6}", st.pose.x),
                    &format!("{:.6}", st.pose.y),
                    &format!("{:.6}", st.pose.theta),
                    st.decision.mode.as_str(),
                    &format!("{:.4}", st.wheels.left_rad_s),
                    &format!("{:.4}", st.wheels.right_rad_s),
                    &format!("{:.6}", st.clearance_m),
                    &st.contacts.to_string(),
                    &ir_max.to_string(),
                    sender,
                    prov,
                ])
                .map_err(csv_err(&self.traj_path))?;
            let mut ir_row: [String; 10] = Default::default();
            ir_row[0].clone_from(&t);
            ir_row[1].clone_from(&names[i]);
            for (slot, v) in ir_row[2..].iter_mut().zip(st.ir_raw) {
                *slot = v.to_string();
            }
            self.ir.write_record(&ir_row).map_err(csv_err(&self.ir_path))?;
            for (k, d) in dets.iter().enumerate() {
                let sender = names.get(d.reading.sender as usize).map_or("?", |s| s.as_str());
                let surface = match d.provenance {
                    Provenance::Direct => String::new(),
                    Provenance::Wall(id) | Provenance::Corner(id) => {
                        format!("wall{}.segment{}", id.wall, id.segment)
                    }
                    Provenance::Body(j) => names.get(j as usize).cloned().unwrap_or_default(),
                };
                self.det
                    .write_record([
                        t.as_str(),
                        names[i].as_str(),
                        &k.to_string(),
                        sender,
                        &format!("{:.6}", d.reading.bearing_rad),
                        &format!("{:.6}", d.reading.range_m),
                        provenance_name(&d.provenance),
                        &surface,
                        &format!("{:.6}", d.true_bearing_rad),
                        &format!("{:.6}", d.path_m),
                        if st.decision.steered_to == Some(k) { "1" } else { "0" },
                    ])
                    .map_err(csv_err(&self.det_path))?;
            }
        }
        Ok(())
    }
}

/// The logs of a run in memory ([`simulate_logged`]), each byte for byte the file
/// [`run_to_dir`] writes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunLogs {
    /// trajectory.csv ([`TRAJECTORY_COLUMNS`]).
    pub trajectory_csv: Vec<u8>,
    /// detections.csv ([`DETECTIONS_COLUMNS`]).
    pub detections_csv: Vec<u8>,
    /// ir.csv ([`IR_COLUMNS`]).
    pub ir_csv: Vec<u8>,
}

/// Stable name of a provenance kind in logs.
pub fn provenance_name(p: &Provenance) -> &'static str {
    match p {
        Provenance::Direct => "direct",
        Provenance::Wall(_) => "wall",
        Provenance::Corner(_) => "corner",
        Provenance::Body(_) => "body",
    }
}

/// Runs a scenario in memory (no files): metrics and paths.
pub fn simulate(s: &Scenario, threads: usize) -> Result<RunResult, RunError> {
    simulate_until(s, threads, &AtomicBool::new(false))
}

/// [`simulate`], stopped early with [`RunError::Interrupted`] once `stop` is set
/// (checked before every step).
pub fn simulate_until(s: &Scenario, threads: usize, stop: &AtomicBool) -> Result<RunResult, RunError> {
    run_inner::<Vec<u8>>(s, threads, None, true, stop, u64::MAX, &mut |_| (), None)
}

/// [`simulate`] with the logs: the result (paths recorded) and trajectory.csv,
/// detections.csv and ir.csv in memory, byte for byte what [`run_to_dir`] writes
/// for the same scenario ([`world_json`] is its world.json). Refuses before
/// running, as [`run_to_dir`] does, logs estimated larger than
/// `max_output_bytes` ([`RunError::TooLarge`]); stops early with
/// [`RunError::Interrupted`] once `stop` is set (checked before every step).
pub fn simulate_logged(
    s: &Scenario,
    threads: usize,
    max_output_bytes: u64,
    stop: &AtomicBool,
) -> Result<(RunResult, RunLogs), RunError> {
    let estimate = estimate_output(s);
    if estimate.total() > max_output_bytes {
        return Err(RunError::TooLarge { estimate, limit: max_output_bytes });
    }
    let mut logs = Logs::in_memory()?;
    let result = run_inner(s, threads, Some(&mut logs), true, stop, u64::MAX, &mut |_| (), None)?;
    Ok((result, logs.into_bytes()?))
}

/// A run driven from outside the simulator: some robots' controllers replaced
/// (by ones whose wheels come from a link, say) and a pacer that decides when
/// each step may run (real time, or once every link asked for it).
pub struct Paced<'a> {
    /// One controller per robot of the scenario, in its order.
    pub controllers: Vec<BoxedController>,
    /// Robots (indices) whose controllers are behind a real wire: the world hands
    /// them its readings and applies their commands unquantised, whatever the
    /// scenario's `[media] wire` (the link's bytes quantise); the others get the
    /// scenario's wire.
    pub linked: Vec<usize>,
    /// Called before and after every step.
    pub pacer: &'a mut dyn Pacer,
}

/// When the steps of a [`Paced`] run happen.
pub trait Pacer {
    /// Called before step `step` (0-based) with the world as it is; returns
    /// `false` to end the run here. A run ended so is not interrupted: its outputs
    /// are written, for the steps done.
    fn before_step(&mut self, sim: &Simulation, step: u64) -> bool;
    /// Called after each step.
    fn after_step(&mut self, sim: &Simulation);
}

/// [`run_to_dir`] with the controllers and pacing of `paced`: the same files, for
/// the steps the pacer let run (summary.json's `steps` and `duration_s` say how
/// many).
pub fn run_paced_to_dir(
    s: &Scenario,
    out: &Path,
    opts: RunOptions,
    paced: Paced<'_>,
) -> Result<RunResult, RunError> {
    fs::create_dir_all(out).map_err(io_err(out))?;
    let mut logs = if opts.logs { Some(Logs::create(out)?) } else { None };
    let stop = AtomicBool::new(false);
    let result =
        run_inner(s, opts.threads, logs.as_mut(), opts.plots, &stop, u64::MAX, &mut |_| (), Some(paced))?;
    let mut outputs: Vec<AtomicFile> = Vec::new();
    if let Some(l) = logs {
        outputs.extend(l.finish()?);
    }
    outputs.push(whole_file(&out.join("summary.json"), result.summary.to_json().as_bytes())?);
    outputs.push(whole_file(
        &out.join(wallfollow_runlog::files::WORLD),
        world_json(s, Source::Simulation).as_bytes(),
    )?);
    if opts.plots {
        let (svg, png) = render_trajectory_plots(s, &result)?;
        outputs.push(whole_file(&out.join("trajectory.svg"), svg.as_bytes())?);
        outputs.push(whole_file(&out.join("trajectory.png"), &png)?);
    }
    for f in outputs {
        let path = f.path().to_path_buf();
        f.commit().map_err(io_err(&path))?;
    }
    Ok(result)
}

/// [`simulate`] for at most `max_steps` steps (the scenario's own count if
/// smaller), calling `after_step` with the world after each step (before the
/// step's metrics are taken). The loop, metrics and summary are those of
/// [`simulate`] and [`run_to_dir`]; the result's `steps` (and its summary's) are the
/// steps done. Used by the robustness oracle ([`crate::check`]).
pub fn simulate_steps(
    s: &Scenario,
    threads: usize,
    max_steps: u64,
    after_step: &mut dyn FnMut(&Simulation),
) -> Result<RunResult, RunError> {
    run_inner::<Vec<u8>>(s, threads, None, true, &AtomicBool::new(false), max_steps, after_step, None)
}

#[allow(clippy::too_many_arguments)] // one private loop, each caller names its arguments
fn run_inner<W: Write>(
    s: &Scenario,
    threads: usize,
    mut logs: Option<&mut Logs<W>>,
    record_paths: bool,
    stop: &AtomicBool,
    max_steps: u64,
    after_step: &mut dyn FnMut(&Simulation),
    paced: Option<Paced<'_>>,
) -> Result<RunResult, RunError> {
    let (mut sim, mut pacer) = match paced {
        Some(p) => {
            let mut sim = Simulation::new(&s.world, p.controllers)?;
            sim.set_wire(s.wire);
            for &i in p.linked.iter().filter(|&&i| i < s.world.robots.len()) {
                sim.set_robot_wire(i, wallfollow_sim::Wire::Ideal);
            }
            (sim, Some(p.pacer))
        }
        None => (build(s)?, None),
    };
    sim.set_threads(threads);
    let roles = roles(s);
    let mut metrics = Metrics::new(&s.world, &roles);
    let names: Vec<String> = s.robots.iter().map(|r| r.name.clone()).collect();
    let mut paths: Vec<Vec<[f64; 2]>> = s.world.robots.iter().map(|r| vec![[r.pose.x, r.pose.y]]).collect();
    let planned = step_count(s).min(max_steps);
    let mut steps = planned;
    for step in 0..planned {
        if stop.load(Ordering::Relaxed) {
            return Err(RunError::Interrupted { step, steps });
        }
        if let Some(p) = pacer.as_deref_mut()
            && !p.before_step(&sim, step)
        {
            steps = step;
            break;
        }
        sim.step();
        after_step(&sim);
        if let Some(p) = pacer.as_deref_mut() {
            p.after_step(&sim);
        }
        check_finite(&sim, &names, step + 1, planned)?;
        metrics.observe(&sim);
        for (path, st) in paths.iter_mut().zip(sim.states()).filter(|_| record_paths) {
            let last = path[path.len() - 1];
            // sqrt is exact in IEEE 754; std's hypot is the platform's C library
            let (dx, dy) = (last[0] - st.pose.x, last[1] - st.pose.y);
            if (dx * dx + dy * dy).sqrt() >= 1e-3 {
                path.push([st.pose.x, st.pose.y]);
            }
        }
        if let Some(l) = logs.as_deref_mut() {
            l.write_state(&sim, &names, sim.time_s())?;
        }
    }
    let mut robots = metrics.finish(&sim);
    for r in &s.robots {
        if let Some(m) = robots.get_mut(&r.name) {
            m.controller = r.controller.kind().to_owned();
        }
    }
    let summary = Summary {
        convoy: metrics.convoy(&sim),
        dt_s: s.world.dt_s,
        duration_s: if steps == planned { s.duration_s } else { steps as f64 * s.world.dt_s },
        robots,
        scenario: s.name.clone(),
        seed: s.world.seed,
        steps,
    };
    check_finite_metrics(&summary, steps)?;
    let final_poses = sim.states().iter().map(|st| [st.pose.x, st.pose.y, st.pose.theta]).collect();
    Ok(RunResult { summary, paths, final_poses, steps })
}

/// [`RunError::NonFinite`] for the first robot whose state after step `step` holds
/// a number that is not finite.
fn check_finite(sim: &Simulation, names: &[String], step: u64, steps: u64) -> Result<(), RunError> {
    for (i, st) in sim.states().iter().enumerate() {
        let what = if !(st.pose.x.is_finite() && st.pose.y.is_finite() && st.pose.theta.is_finite()) {
            "pose"
        } else if !(st.wheels.left_rad_s.is_finite() && st.wheels.right_rad_s.is_finite()) {
            "wheel speeds"
        } else if !st.clearance_m.is_finite() {
            "clearance"
        } else {
            continue;
        };
        return Err(RunError::NonFinite { robot: names[i].clone(), what: what.to_owned(), step, steps });
    }
    Ok(())
}

/// [`RunError::NonFinite`] for the first metric of `summary` that is not finite
/// (it would be written as `null`), robots in name order. A robot's absent
/// metrics are left out of summary.json, so a `null` there is a NaN or an
/// infinity. The convoy's string gains are not checked: they are `None` (`null`)
/// by design when a predecessor's deviation is 0 (an infinite gain, as in short
/// runs) and whenever they are not finite ([`ConvoyMetrics`]).
fn check_finite_metrics(summary: &Summary, steps: u64) -> Result<(), RunError> {
    let bad = |robot: &str, name: &str| RunError::NonFinite {
        robot: robot.to_owned(),
        what: format!("metric {name}"),
        step: steps,
        steps,
    };
    let value = summary.to_value();
    if let Some(robots) = value.get("robots").and_then(|r| r.as_object()) {
        for (robot, m) in robots {
            for (name, v) in m.as_object().into_iter().flatten() {
                if v.is_null() {
                    return Err(bad(robot, name));
                }
            }
        }
    }
    Ok(())
}

/// The trajectory plot of a run.
pub fn trajectory_plot<'a>(s: &'a Scenario, result: &'a RunResult) -> Vec<PlotRobot<'a>> {
    s.world
        .robots
        .iter()
        .enumerate()
        .map(|(i, r)| PlotRobot {
            name: &s.robots[i].name,
            color: s.robots[i].color.map_or_else(|| plot::default_color(i), |c| plot::Rgb(c[0], c[1], c[2])),
            path: &result.paths[i],
            start: [r.pose.x, r.pose.y, r.pose.theta],
            end: result.final_poses[i],
            radius_m: r.body.radius_m,
        })
        .collect()
}

/// Draws a run's trajectory plot (walls, paths, start and end poses; paper Fig. 4/5)
/// as SVG and PNG, and writes them atomically.
pub fn write_trajectory_plots(
    s: &Scenario,
    result: &RunResult,
    svg: &Path,
    png: &Path,
) -> Result<(), RunError> {
    let (svg_text, png_bytes) = render_trajectory_plots(s, result)?;
    wallfollow_fsio::write_atomic(svg, svg_text.as_bytes()).map_err(io_err(svg))?;
    wallfollow_fsio::write_atomic(png, &png_bytes).map_err(io_err(png))
}

/// A run's trajectory plot as an SVG document and a PNG image.
fn render_trajectory_plots(s: &Scenario, result: &RunResult) -> Result<(String, Vec<u8>), RunError> {
    let robots = trajectory_plot(s, result);
    let walls: Vec<(Vec<[f64; 2]>, bool)> =
        s.world.walls.iter().map(|w| (w.points.iter().map(|p| [p.x, p.y]).collect(), w.closed)).collect();
    let title = format!("{} (seed {})", s.name, s.world.seed);
    let tp = TrajectoryPlot { title: &title, walls: &walls, robots: &robots };
    let svg = plot::trajectory_svg(&tp).map_err(|e| RunError::Plot(e.to_string()))?;
    let png = plot::trajectory_png(&tp).map_err(|e| RunError::Plot(e.to_string()))?;
    Ok((svg, png))
}

/// Runs a scenario and writes DIR/summary.json, DIR/world.json, DIR/trajectory.csv,
/// DIR/detections.csv, DIR/ir.csv, DIR/trajectory.svg and DIR/trajectory.png.
pub fn run_to_dir(s: &Scenario, out: &Path, opts: RunOptions) -> Result<RunResult, RunError> {
    run_to_dir_until(s, out, opts, &AtomicBool::new(false))
}

/// [`run_to_dir`] that stops early once `stop` is set (by a signal handler, say):
/// the flag is checked before every step and before each output is drawn and
/// moved into place. A stopped run returns [`RunError::Interrupted`] having removed
/// its temporary files, so `out` holds exactly what it held before.
pub fn run_to_dir_until(
    s: &Scenario,
    out: &Path,
    opts: RunOptions,
    stop: &AtomicBool,
) -> Result<RunResult, RunError> {
    if opts.logs {
        let estimate = estimate_output(s);
        if estimate.total() > opts.max_output_bytes {
            return Err(RunError::TooLarge { estimate, limit: opts.max_output_bytes });
        }
    }
    fs::create_dir_all(out).map_err(io_err(out))?;
    let mut logs = if opts.logs { Some(Logs::create(out)?) } else { None };
    let result = run_inner(s, opts.threads, logs.as_mut(), opts.plots, stop, u64::MAX, &mut |_| (), None)?;
    let stopped = || {
        stop.load(Ordering::Relaxed)
            .then_some(RunError::Interrupted { step: result.steps, steps: result.steps })
    };
    // every output whole in its temporary file before any replaces an old one
    let mut outputs: Vec<AtomicFile> = Vec::new();
    if let Some(l) = logs {
        outputs.extend(l.finish()?);
    }
    let summary_path = out.join("summary.json");
    outputs.push(whole_file(&summary_path, result.summary.to_json().as_bytes())?);
    outputs.push(whole_file(
        &out.join(wallfollow_runlog::files::WORLD),
        world_json(s, Source::Simulation).as_bytes(),
    )?);
    if opts.plots {
        if let Some(e) = stopped() {
            return Err(e);
        }
        let (svg, png) = render_trajectory_plots(s, &result)?;
        outputs.push(whole_file(&out.join("trajectory.svg"), svg.as_bytes())?);
        outputs.push(whole_file(&out.join("trajectory.png"), &png)?);
    }
    // the last chance to stop: past it every output replaces its old file
    if let Some(e) = stopped() {
        return Err(e);
    }
    for f in outputs {
        let path = f.path().to_path_buf();
        f.commit().map_err(io_err(&path))?;
    }
    // drop outputs of an earlier run that this run did not produce, so DIR always
    // describes one run
    let skipped: &[&str] = match (opts.logs, opts.plots) {
        (true, true) => &[],
        (false, true) => &["trajectory.csv", "detections.csv", "ir.csv"],
        (true, false) => &["trajectory.svg", "trajectory.png"],
        (false, false) => &["trajectory.csv", "detections.csv", "ir.csv", "trajectory.svg", "trajectory.png"],
    };
    for name in skipped {
        let stale = out.join(name);
        if stale.exists() {
            fs::remove_file(&stale).map_err(io_err(&stale))?;
        }
    }
    Ok(result)
}

/// A robot's colour: the scenario's, or the plots' default for its index.
pub fn robot_color(s: &Scenario, i: usize) -> [u8; 3] {
    s.robots[i].color.unwrap_or_else(|| {
        let c = plot::default_color(i);
        [c.0, c.1, c.2]
    })
}

/// world.json of a run of `s` ([`wallfollow_runlog::World`]): the scenario as a
/// reader of the run directory needs it, walls, robots and IR ring resolved.
pub fn world_file(s: &Scenario, source: Source) -> World {
    use crate::scenario::ControllerSpec;
    let walls = s
        .world
        .walls
        .iter()
        .map(|w| wallfollow_runlog::Wall::new(w.points.iter().map(|p| [p.x, p.y]).collect(), w.closed))
        .collect();
    let robots = s
        .world
        .robots
        .iter()
        .zip(&s.robots)
        .enumerate()
        .map(|(i, (spec, r))| {
            let follower = match &r.controller {
                ControllerSpec::Track(f) => Some(f.follower()),
                _ => None,
            };
            wallfollow_runlog::Robot {
                name: r.name.clone(),
                color: robot_color(s, i),
                radius_m: spec.body.radius_m,
                start: [spec.pose.x, spec.pose.y, spec.pose.theta],
                controller: r.controller.kind().to_owned(),
                target: follower.and_then(|f| s.robots.get(f.target as usize)).map(|t| t.name.clone()),
                ir_threshold: follower.map(|f| f.avoid.ir_threshold),
            }
        })
        .collect();
    let ir = &s.world.ir;
    World {
        format: WORLD_FORMAT,
        wallfollow_version: env!("CARGO_PKG_VERSION").to_owned(),
        scenario: s.name.clone(),
        description: s.description.clone(),
        source,
        seed: s.world.seed,
        dt_s: s.world.dt_s,
        duration_s: s.duration_s,
        walls,
        robots,
        ir: IrRing {
            positions_m: ir.positions.map(|p| [p.x, p.y]),
            angles_rad: ir.angles_rad,
            // the 12-bit ADC
            max_raw: 4095,
        },
        rab_range_m: if s.world.rab.enabled { s.world.rab.range_m } else { 0.0 },
    }
}

/// world.json's text: pretty-printed JSON with a final newline.
pub fn world_json(s: &Scenario, source: Source) -> String {
    // numbers and strings: serialising cannot fail
    let mut text = serde_json::to_string_pretty(&world_file(s, source)).expect("world.json serialises");
    text.push('\n');
    text
}

/// `bytes` in a temporary file for `path`, to be committed.
fn whole_file(path: &Path, bytes: &[u8]) -> Result<AtomicFile, RunError> {
    let mut f = AtomicFile::create(path).map_err(io_err(path))?;
    f.write_all(bytes).map_err(io_err(path))?;
    Ok(f)
}
