//! `wallfollow`: the command-line tool. Thin: argument parsing, exit codes and
//! progress only; the work is in the library crates.
#![forbid(unsafe_code)]
// The doc comments on the clap types below are the `--help` text, written for a
// terminal: `<id>` and `<METRIC>` there are placeholders, not HTML.
#![allow(rustdoc::invalid_html_tags)]

use anyhow::Context;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use wallfollow_campaign::{self as sweep, SweepError};
use wallfollow_experiment::report::kernel::KernelFeatures;
use wallfollow_experiment::report::paper::{
    board_overrides, run_paper_study, run_paper_study_with, write_paper_report_with,
};
use wallfollow_experiment::report::{ReportError, bench, compare, ir_leader, performance as perf};
use wallfollow_experiment::run::{RunError, RunOptions, run_to_dir_until};
use wallfollow_experiment::scenario::{self, ScenarioError};
use wallfollow_experiment::{ErrorKind, OneLine};
use wallfollow_link::driver::{self, Connect, DriveError, DriveOptions};
use wallfollow_link::fake::{FakeError, FakeOptions, FaultSpec, FaultSpecError, run_fake};
use wallfollow_link::transport::{LinkUrl, UrlError};

mod progress;

/// Multi-robot wall following on simulated e-puck robots, after "Wall-following
/// Control of Multi-Robot Based on Moving Target Tracking and Obstacle Avoidance".
///
/// A scenario file (TOML) describes the arena, the robots and their controllers;
/// `wallfollow run` simulates it and writes metrics, logs and plots.
#[derive(Parser, Debug)]
#[command(name = "wallfollow", version, about, long_about = None, after_help = EXAMPLES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

const EXAMPLES: &str = "\
Examples:
  wallfollow run scenarios/paper-fig4.toml --out out/fig4
      one leader following walls (paper Fig. 4); plot in out/fig4/trajectory.svg
  wallfollow run scenarios/paper-fig4.toml --out out/r6 --set robots.leader.wall_follow.distance_m=0.06
  wallfollow validate scenarios/paper-fig4.toml
  wallfollow view out/fig4
      a self-contained replay of the run in out/fig4/replay.html
  wallfollow sweep sweeps/paper-mirror.toml --out out/mirror
      a parameter sweep over seeds, in parallel and resumable (docs/campaigns.md)

Exit codes: 0 success, 2 invalid input (nothing is written), 1 other failures.";

#[derive(Subcommand, Debug)]
enum Command {
    /// Simulate a scenario and write summary.json, world.json, trajectory.csv,
    /// detections.csv, ir.csv, trajectory.svg and trajectory.png into the output
    /// directory. SIGINT (Ctrl-C)
    /// or SIGTERM stops the run within a step: it removes its temporary files,
    /// leaves the directory as it was and exits 1 (a second signal exits at once).
    Run {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// Output directory (created if missing; files in it are replaced only when
        /// the run succeeds).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Seed for every noise stream, replacing `experiment.seed`.
        #[arg(long, value_name = "N")]
        seed: Option<u64>,
        /// Override a scenario field by its dotted path; robots by name, e.g.
        /// `--set robots.leader.wall_follow.distance_m=0.06`,
        /// `--set experiment.duration_s=30`. Repeatable, applied in order.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Threads for sensing and control (results are identical for any count);
        /// at least 1, and more than 4 x the cores (at least 8) are reduced to that,
        /// with a warning.
        #[arg(long, default_value_t = 1, value_name = "N", value_parser = at_least_one)]
        threads: usize,
        /// Skip trajectory.csv, detections.csv and ir.csv.
        #[arg(long)]
        no_logs: bool,
        /// Skip trajectory.svg and trajectory.png.
        #[arg(long)]
        no_plots: bool,
        /// Largest estimated size of trajectory.csv + detections.csv + ir.csv, bytes: a run
        /// whose logs would be larger exits 2 before writing anything
        /// (docs/scenarios.md, "Size of the outputs"); 0 means no limit.
        #[arg(long, value_name = "BYTES", default_value_t = wallfollow_experiment::run::DEFAULT_MAX_OUTPUT_BYTES)]
        max_output_bytes: u64,
    },
    /// Benchmarks; each prints one JSON line.
    Bench {
        #[command(subcommand)]
        which: Bench,
    },
    /// Regenerate a report in the docs from fresh runs.
    Report {
        #[command(subcommand)]
        which: Report,
    },
    /// Run a parameter sweep: every grid point of a sweep spec times every seed, in
    /// parallel; writes DIR/results.csv (one row per run). Killed and started
    /// again, it resumes (docs/campaigns.md).
    Sweep(SweepArgs),
    /// Join the output directories of a sweep's shards into one results.csv,
    /// checking that no run is missing or duplicated.
    Merge(MergeArgs),
    /// Plot a metric of a sweep against a parameter (mean and interquartile range
    /// over the seeds) as SVG.
    Plot(PlotArgs),
    /// Run a scenario's controllers on real e-puck2 robots, one link per robot
    /// (docs/robots.md). Runs for the scenario's duration or until SIGINT/SIGTERM,
    /// then stops the robots and exits 0; writes trajectory.csv (wheel odometry),
    /// detections.csv (what the R&B boards reported), ir.csv (every sensor packet's
    /// IR values), link.csv (per period: bytes, round-trip time, late periods),
    /// summary.json and world.json. The robots get zero speeds
    /// on any error, on exit, and whenever no fresh sensor packet came for 200 ms.
    Robot {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// A robot's link: NAME=serial:///dev/rfcomm0 (Bluetooth or USB, advanced
        /// sercom; needed for the R&B board) or NAME=tcp://HOST or NAME=tcp://HOST:PORT (WiFi, port
        /// 1000 by default). One for every robot of the scenario.
        #[arg(long = "connect", value_name = "NAME=URL", required = true)]
        connect: Vec<String>,
        /// Output directory (created if missing).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Overrides, as for `run`.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Do not pace the periods on the clock: each starts when the last ended
        /// (for `wallfollow fake-epuck --lockstep`, whose world advances one period
        /// per sensor request).
        #[arg(long)]
        lockstep: bool,
        /// How long to try to get a failed link back (zero speeds sent first)
        /// before giving up with exit 1, s.
        #[arg(long, default_value_t = 5.0, value_name = "S")]
        reconnect_s: f64,
    },
    /// A simulated e-puck2 behind the real wire protocols: each `--robot` is
    /// served on a link (`tcp://HOST:PORT` behaves as the WiFi firmware, `pty` as
    /// the Bluetooth serial port, advanced sercom v2), its wheels driven from the
    /// link and its sensors (IR, motor steps, the R&B board's registers) from the
    /// world; the other robots run their own controllers. Prints `NAME listening
    /// on URL` per robot once ready, runs in real time (or, with --lockstep, one
    /// control period per sensor request of every linked robot) until the
    /// scenario's duration or SIGINT/SIGTERM, then writes the world's ground truth
    /// (the files of `run`), commands.csv (every speed command received, with
    /// its time) and sensors.csv (every sensor packet sent) into DIR, and exits 0.
    /// See crates/link/README.md.
    FakeEpuck {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// A robot to serve: `NAME=tcp://HOST:PORT` or `NAME=pty`. Repeatable.
        #[arg(long = "robot", value_name = "NAME=URL", required = true)]
        robots: Vec<String>,
        /// Output directory.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Advance the world one control period per sensor request (deterministic)
        /// instead of in real time.
        #[arg(long)]
        lockstep: bool,
        /// Seed for every noise stream, replacing `experiment.seed`.
        #[arg(long, value_name = "N")]
        seed: Option<u64>,
        /// Overrides, as for `run`.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Skip trajectory.svg and trajectory.png.
        #[arg(long)]
        no_plots: bool,
        /// A fault to commit on robot NAME's link, for testing a driver: SPEC is
        /// `KIND[:MS][@T[+D]]`, from world time T s (0 if not given) for D s of wall
        /// time (without +D: one reply for garbage and truncate, the rest of the
        /// run for the others). KIND: `stall` (commands executed, no replies),
        /// `drop` (link gone both ways; TCP closed and refused), `deaf` (input left
        /// unread, no replies), `garbage` (junk with/instead of a reply), `truncate`
        /// (half a reply), `delay:MS` (replies MS ms late, in order). Every fault
        /// that started is a row of DIR/faults.csv (with the time of the last good
        /// sensor reply before it). Repeatable. See docs/robots.md.
        #[arg(long = "fault", value_name = "NAME=SPEC")]
        faults: Vec<String>,
    },
    /// Write a run's replay page: one self-contained HTML file (no network; open
    /// it from disk) with the arena, the robots and their trails, modes,
    /// detections and IR, and the run's metrics (crates/view/README.md). Given a
    /// sweep's directory (run with --keep-runs), writes every kept run's replay and
    /// an index page of the results table.
    View {
        /// A run directory (the --out of `run`, `robot` or `fake-epuck`), or a
        /// sweep's --out directory.
        dir: PathBuf,
        /// The page [default: DIR/replay.html; for a sweep DIR/index.html].
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// Export a run directory (`run`, `robot` or `fake-epuck` --out DIR) to
    /// another tool's format. `--mcap FILE`: an MCAP file with JSON channels
    /// (poses, transforms, modes, detections with their provenance and rays, IR
    /// readings, the walls and robots as a 3D scene) that Foxglove and Lichtblick
    /// open (docs/mcap.md). The same run gives the same bytes; FILE is replaced
    /// only when the whole file is written.
    Export {
        /// The run directory.
        run_dir: PathBuf,
        /// The MCAP file to write.
        #[arg(long, value_name = "FILE", required = true)]
        mcap: PathBuf,
    },
    /// Check a scenario (with overrides) without running it.
    Validate {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// Overrides, as for `run`.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
    },
}

/// `bench swarm --reception`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum ReceptionArg {
    /// Every copy of a message is a separate detection.
    Ideal,
    /// The e-RandB board model with its default parameters.
    Board,
}

#[derive(Subcommand, Debug)]
enum Bench {
    /// The swarm workload of the Enki/ARGoS comparison (docs/performance.md):
    /// N e-pucks with IR sensors and a Braitenberg controller on a grid.
    Swarm {
        /// Number of robots.
        #[arg(long, default_value_t = 1000)]
        robots: usize,
        /// Simulated time, s (control step 0.1 s).
        #[arg(long, default_value_t = 60.0)]
        sim_seconds: f64,
        /// Threads for sensing and control (at most 4 x the cores, at least 8, as
        /// for `run`).
        #[arg(long, default_value_t = 1, value_parser = at_least_one)]
        threads: usize,
        /// Every robot also emits and receives range & bearing messages (reflections on).
        #[arg(long)]
        rab: bool,
        /// The range & bearing reception model (with --rab): `ideal` (every copy a
        /// detection) or `board` (the e-RandB board's frames; docs/model.md).
        #[arg(long, value_enum, default_value_t = ReceptionArg::Ideal, requires = "rab")]
        reception: ReceptionArg,
        /// With --rab: no reflected copies of other robots' messages (off walls or
        /// bodies), to measure what they cost.
        #[arg(long, requires = "rab")]
        no_reflections: bool,
        /// With --rab: robots do not receive their own returns (off walls, corners
        /// and bodies), to measure what they cost.
        #[arg(long, requires = "rab")]
        no_own_returns: bool,
        /// With --rab: how much of a signal a body reflects, 0-1 (0: no body
        /// reflections).
        #[arg(long, requires = "rab", value_parser = unit_fraction)]
        body_reflectivity: Option<f64>,
        /// Instead of the simulator, the workload's minimal kernel (IR rays,
        /// Braitenberg, kinematics; no contacts, no noise; one thread): the lower
        /// bound the IR path is measured against (docs/performance.md).
        #[arg(long, conflicts_with = "rab")]
        kernel: bool,
        /// Features added to the kernel, comma separated: `noise` (Gaussian noise
        /// on the readings), `contacts` (moves stopped at the first contact,
        /// clearances).
        #[arg(long, value_enum, value_delimiter = ',', requires = "kernel", value_name = "FEATURE,...")]
        kernel_with: Vec<KernelFeatureArg>,
    },
}

/// `bench swarm --kernel-with`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum KernelFeatureArg {
    /// Gaussian noise on every reading.
    Noise,
    /// Moves stopped at the first contact, clearances and the contact count.
    Contacts,
}

/// A fraction in [0, 1].
fn unit_fraction(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if (0.0..=1.0).contains(&v) => Ok(v),
        Ok(v) => Err(format!("must be in [0, 1], got {v}")),
        Err(e) => Err(format!("not a number ({e})")),
    }
}

#[derive(Subcommand, Debug)]
enum Report {
    /// The paper's findings (sections 4.2-4.4): runs paper-fig4 and three variants of
    /// paper-fig5 over several seeds, checks each finding and writes
    /// DOCS/paper-report.md and DOCS/figures/paper-fig{4,5}.{svg,png}; the same
    /// runs again with the board reception model, reported beside them.
    /// Exits 1 if a finding does not hold with the ideal (default) model.
    Paper {
        /// Directory holding paper-fig4.toml and paper-fig5.toml.
        #[arg(long, default_value = "scenarios", value_name = "DIR")]
        scenarios: PathBuf,
        /// Seeds to run, comma separated.
        #[arg(long, value_delimiter = ',', default_values_t = [1u64, 2, 3, 4, 5], value_name = "N,N,...")]
        seeds: Vec<u64>,
        /// Docs directory to write into.
        #[arg(long, default_value = "docs", value_name = "DIR")]
        docs: PathBuf,
    },
    /// Beyond the paper (issue #5): the paper's follower against pursuit + gated,
    /// path + farther and path + gated on paper-fig5, and convoys of growing length;
    /// the designs on paper-fig5 and the arenas again on the board reception model
    /// (same seeds); writes DOCS/compare.md and DOCS/figures/compare-*.svg. Exits 1 if
    /// a target (the ideal model's) is missed.
    Compare {
        /// Directory holding paper-fig5.toml, convoy-10.toml and arenas/ (the arenas of
        /// our own).
        #[arg(long, default_value = "scenarios", value_name = "DIR")]
        scenarios: PathBuf,
        /// Seeds to run, comma separated.
        #[arg(long, value_delimiter = ',', default_values_t = [1u64, 2, 3, 4, 5, 6, 7, 8, 9, 10], value_name = "N,N,...")]
        seeds: Vec<u64>,
        /// Docs directory to write into.
        #[arg(long, default_value = "docs", value_name = "DIR")]
        docs: PathBuf,
    },
    /// The wall follower on its IR sensors (sensing = "ir", no R&B board) against
    /// the R&B leader (issue #17): paper-fig4 and every arena of SCENARIOS/arenas, as
    /// shipped and with the leader alone, over several seeds; writes DOCS/ir-leader.md.
    IrLeader {
        /// Directory holding paper-fig4.toml and arenas/.
        #[arg(long, default_value = "scenarios", value_name = "DIR")]
        scenarios: PathBuf,
        /// Seeds to run, comma separated.
        #[arg(long, value_delimiter = ',', default_values_t = [1u64, 2, 3, 4, 5], value_name = "N,N,...")]
        seeds: Vec<u64>,
        /// Docs directory to write into.
        #[arg(long, default_value = "docs", value_name = "DIR")]
        docs: PathBuf,
    },
    /// The board reception model measured (docs/model.md, "The board model,
    /// measured"): runs the grid of SPEC (lobe exponent x emission period x
    /// reflections, its seeds) in parallel and writes DOCS/board-model.md.
    Board {
        /// The sweep spec whose grid is run.
        #[arg(long, default_value = "sweeps/board-lobe-period.toml", value_name = "FILE")]
        spec: PathBuf,
        /// Docs directory to write into.
        #[arg(long, default_value = "docs", value_name = "DIR")]
        docs: PathBuf,
    },
    /// Performance (issue #4): the swarm benchmark from 1 to 100,000 robots, threads,
    /// range & bearing at scale and the paper scenario; writes DOCS/performance.md.
    /// Each figure is the median of whole-process runs of `wallfollow bench swarm`.
    /// Use a release build on a quiet machine.
    Performance {
        /// Whole-process runs per figure.
        #[arg(long, default_value_t = 5)]
        runs: usize,
        /// Directory holding paper-fig5.toml.
        #[arg(long, default_value = "scenarios", value_name = "DIR")]
        scenarios: PathBuf,
        /// Docs directory to write into.
        #[arg(long, default_value = "docs", value_name = "DIR")]
        docs: PathBuf,
    },
}

/// Runs this executable's `bench swarm` for one case (as `case.processes` identical
/// processes at once) and times the whole processes, until the last one ends.
fn measure_swarm(case: &perf::SwarmCase) -> Result<perf::SwarmSample, perf::PerfError> {
    let failed = |e: &dyn std::fmt::Display| perf::PerfError::Measure(e.to_string());
    let exe = std::env::current_exe().map_err(|e| failed(&e))?;
    let mut cmd = std::process::Command::new(exe);
    cmd.args(["bench", "swarm", "--robots", &case.robots.to_string()]).args([
        "--sim-seconds",
        &case.sim_seconds.to_string(),
        "--threads",
        &case.threads.to_string(),
    ]);
    let (o, d) = (&case.opts, bench::SwarmOptions::default());
    if case.rab {
        cmd.arg("--rab");
        if !o.reflections {
            cmd.arg("--no-reflections");
        }
        if !o.own_returns {
            cmd.arg("--no-own-returns");
        }
        if o.body_reflectivity != d.body_reflectivity {
            cmd.args(["--body-reflectivity", &o.body_reflectivity.to_string()]);
        }
    } else if let Some(k) = o.kernel {
        cmd.arg("--kernel");
        let with: Vec<&str> = [(k.noise, "noise"), (k.contacts, "contacts")]
            .into_iter()
            .filter_map(|(on, name)| on.then_some(name))
            .collect();
        if !with.is_empty() {
            cmd.args(["--kernel-with", &with.join(",")]);
        }
    }
    cmd.stdout(std::process::Stdio::piped()).stderr(std::process::Stdio::piped());
    let start = std::time::Instant::now();
    let children = (0..case.processes.max(1)).map(|_| cmd.spawn()).collect::<Result<Vec<_>, _>>();
    let outs = children
        .map_err(|e| failed(&e))?
        .into_iter()
        .map(|c| c.wait_with_output())
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| failed(&e))?;
    let wall_s = start.elapsed().as_secs_f64();
    let out = &outs[0];
    if let Some(failed) = outs.iter().find(|o| !o.status.success()) {
        return Err(perf::PerfError::Measure(String::from_utf8_lossy(&failed.stderr).into_owned()));
    }
    let r: bench::SwarmReport = serde_json::from_slice(&out.stdout)
        .map_err(|e| failed(&format!("the line of `wallfollow bench swarm`: {e}")))?;
    Ok(perf::SwarmSample {
        wall_s,
        steps: r.steps,
        peak_rss_bytes: r.peak_rss_bytes,
        messages_per_robot_step: r.messages_per_robot_step,
        sim_wall_s: r.wall_s,
    })
}

/// A count of threads or jobs: a whole number >= 1 (clap names the flag in the error).
fn at_least_one(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(0) => Err("must be at least 1".to_owned()),
        Ok(n) => Ok(n),
        Err(e) => Err(format!("not a whole number ({e})")),
    }
}

/// `n` threads or jobs for `flag`, reduced to [`sweep::max_parallelism`] with a
/// one-line warning on stderr when it asks for more (results do not depend on it).
fn capped(flag: &str, n: usize) -> usize {
    let cap = sweep::max_parallelism();
    if n > cap {
        eprintln!("warning: {flag} {n} is more than {cap} (4 x the cores, at least 8): using {cap}");
        cap
    } else {
        n
    }
}

/// A flag that the first SIGINT or SIGTERM sets (the run then stops at its next
/// step, removes its temporary files and exits 1); a second one ends the process at
/// once (exit 130), as the default action would.
fn stop_on_signals() -> std::io::Result<Arc<AtomicBool>> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [SIGINT, SIGTERM] {
        // registered first, so it sees the flag as it was before this signal
        signal_hook::flag::register_conditional_shutdown(signal, 130, Arc::clone(&stop))?;
        signal_hook::flag::register(signal, Arc::clone(&stop))?;
    }
    Ok(stop)
}

/// Input errors exit with 2, everything else with 1: the kind of the first library
/// error in the chain (an error of the binary's own is a failure).
/// Bad input of `export` (the run directory, or FILE not writable) is exit 2; a
/// failure while writing (disk full) exit 1.
#[cfg(feature = "mcap")]
fn export_error_kind(cause: &(dyn std::error::Error + 'static)) -> Option<ErrorKind> {
    if cause.downcast_ref::<wallfollow_runlog::RunLogError>().is_some() {
        return Some(ErrorKind::Input);
    }
    let e = cause.downcast_ref::<wallfollow_mcap::ExportError>()?;
    Some(if e.is_input() { ErrorKind::Input } else { ErrorKind::Failure })
}

#[cfg(not(feature = "mcap"))]
fn export_error_kind(_cause: &(dyn std::error::Error + 'static)) -> Option<ErrorKind> {
    None
}

fn exit_code(e: &anyhow::Error) -> u8 {
    let kind = e.chain().find_map(|cause| {
        cause
            .downcast_ref::<ScenarioError>()
            .map(ScenarioError::kind)
            .or_else(|| cause.downcast_ref::<ReportError>().map(ReportError::kind))
            .or_else(|| cause.downcast_ref::<SweepError>().map(SweepError::kind))
            .or_else(|| cause.downcast_ref::<perf::PerfError>().map(perf::PerfError::kind))
            .or_else(|| cause.downcast_ref::<RunError>().map(RunError::kind))
            .or_else(|| cause.downcast_ref::<DriveError>().map(DriveError::kind))
            .or_else(|| cause.downcast_ref::<FakeError>().map(FakeError::kind))
            .or_else(|| {
                cause
                    .downcast_ref::<wallfollow_view::ViewError>()
                    .map(|e| if e.is_input() { ErrorKind::Input } else { ErrorKind::Failure })
            })
            .or_else(|| export_error_kind(cause))
    });
    if kind == Some(ErrorKind::Input) { 2 } else { 1 }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return clap_exit(&e),
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // one line whatever the messages hold (user text escaped, [`OneLine`])
            eprintln!("error: {}", OneLine(&format!("{e:#}")));
            ExitCode::from(exit_code(&e))
        }
    }
}

/// `--help` and `--version` as clap prints them; a usage error as one line on
/// stderr (clap's lines joined with "; ", user text escaped), exit code 2.
fn clap_exit(e: &clap::Error) -> ExitCode {
    use clap::error::ErrorKind as Clap;
    if matches!(
        e.kind(),
        Clap::DisplayHelp | Clap::DisplayVersion | Clap::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        let _ = e.print();
        return ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2));
    }
    let text = e.render().to_string();
    let lines: Vec<&str> = text.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    eprintln!("{}", OneLine(&lines.join("; ")));
    ExitCode::from(2)
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run { scenario, out, seed, set, threads, no_logs, no_plots, max_output_bytes } => {
            let set = scenario::parse_overrides(&scenario, &set)?;
            let s = scenario::load(&scenario, &set, seed)?;
            let max_output_bytes = if max_output_bytes == 0 { u64::MAX } else { max_output_bytes };
            let opts = RunOptions {
                threads: capped("--threads", threads),
                logs: !no_logs,
                plots: !no_plots,
                max_output_bytes,
            };
            let stop = stop_on_signals().context("cannot install the SIGINT/SIGTERM handlers")?;
            let result = run_to_dir_until(&s, &out, opts, &stop)
                .with_context(|| format!("running {}", scenario.display()))?;
            println!(
                "{}: {} steps ({} s simulated at dt {} s); wrote {}",
                s.name,
                result.steps,
                result.steps as f64 * s.world.dt_s,
                s.world.dt_s,
                out.join("summary.json").display()
            );
            if !no_plots {
                println!("plot: {}", out.join("trajectory.svg").display());
            }
            Ok(())
        }
        Command::Bench {
            which:
                Bench::Swarm {
                    robots,
                    sim_seconds,
                    threads,
                    rab,
                    reception,
                    no_reflections,
                    no_own_returns,
                    body_reflectivity,
                    kernel,
                    kernel_with,
                },
        } => {
            if robots == 0 || !(sim_seconds.is_finite() && sim_seconds > 0.0) {
                anyhow::bail!("--robots must be >= 1 and --sim-seconds > 0");
            }
            let d = bench::SwarmOptions::default();
            let opts = bench::SwarmOptions {
                rab,
                board: reception == ReceptionArg::Board,
                reflections: !no_reflections,
                own_returns: !no_own_returns,
                body_reflectivity: body_reflectivity.unwrap_or(d.body_reflectivity),
                kernel: kernel.then(|| KernelFeatures {
                    noise: kernel_with.contains(&KernelFeatureArg::Noise),
                    contacts: kernel_with.contains(&KernelFeatureArg::Contacts),
                }),
            };
            let report = bench::swarm_opts(robots, sim_seconds, capped("--threads", threads), &opts)?;
            println!("{}", serde_json::to_string(&report)?);
            Ok(())
        }
        Command::Report { which: Report::Compare { scenarios, seeds, docs } } => {
            if seeds.is_empty() {
                anyhow::bail!("--seeds: give at least one seed");
            }
            let c = compare::run_comparison(&scenarios, &seeds, &[2, 3, 5, 10])?;
            let seed_list: Vec<String> = seeds.iter().map(u64::to_string).collect();
            let command = format!("wallfollow report compare --seeds {}", seed_list.join(","));
            let checks = compare::write_comparison(&c, &docs, &command)?;
            let mut missed = 0;
            for (t, ok) in &checks {
                println!("[{}] {t}", if *ok { "met" } else { "MISSED" });
                missed += usize::from(!ok);
            }
            println!("wrote {}", docs.join("compare.md").display());
            if missed > 0 {
                anyhow::bail!("{missed} target(s) missed");
            }
            Ok(())
        }
        Command::Report { which: Report::IrLeader { scenarios, seeds, docs } } => {
            if seeds.is_empty() {
                anyhow::bail!("--seeds: give at least one seed");
            }
            let study = ir_leader::run_ir_leader_study(&scenarios, &seeds)?;
            let seed_list: Vec<String> = seeds.iter().map(u64::to_string).collect();
            let command = format!("wallfollow report ir-leader --seeds {}", seed_list.join(","));
            ir_leader::write_ir_leader_report(&study, &docs, &command)?;
            println!("wrote {}", docs.join("ir-leader.md").display());
            Ok(())
        }
        Command::Report { which: Report::Board { spec, docs } } => {
            let sweep = wallfollow_campaign::Spec::load(&spec)?;
            let study = wallfollow_campaign::board::run_board_study(&sweep)?;
            let name = spec.display().to_string();
            let command = format!("wallfollow report board --spec {name}");
            wallfollow_campaign::board::write_board_report(&study, &docs, &name, &command)?;
            println!("wrote {}", docs.join("board-model.md").display());
            Ok(())
        }
        Command::Report { which: Report::Performance { runs, scenarios, docs } } => {
            let command = format!("wallfollow report performance --runs {runs}");
            perf::write_performance_report(&docs, &scenarios, &measure_swarm, runs.max(1), &command)?;
            println!("wrote {}", docs.join("performance.md").display());
            Ok(())
        }
        Command::Report { which: Report::Paper { scenarios, seeds, docs } } => {
            if seeds.is_empty() {
                anyhow::bail!("--seeds: give at least one seed");
            }
            let study = run_paper_study(&scenarios, &seeds)?;
            let board = run_paper_study_with(&scenarios, &seeds, &board_overrides())?;
            let seed_list: Vec<String> = seeds.iter().map(u64::to_string).collect();
            let command = format!("wallfollow report paper --seeds {}", seed_list.join(","));
            let findings = write_paper_report_with(&study, Some(&board), &scenarios, &docs, &command)?;
            for f in board.findings() {
                println!(
                    "[board model: {}] {}: {}",
                    if f.holds { "holds" } else { "fails" },
                    f.id,
                    f.evidence
                );
            }
            let mut failed = 0;
            for f in &findings {
                println!("[{}] {}: {}", if f.holds { "holds" } else { "FAILS" }, f.id, f.evidence);
                failed += usize::from(!f.holds);
            }
            println!("wrote {}", docs.join("paper-report.md").display());
            if failed > 0 {
                anyhow::bail!("{failed} finding(s) do not hold");
            }
            Ok(())
        }
        Command::Sweep(args) => sweep_command(args),
        Command::Merge(args) => {
            let r = sweep::merge(&args.dirs, &args.out)?;
            println!("merged {} shard(s): {} runs; wrote {}", args.dirs.len(), r.runs, r.results.display());
            runs_ok(r.failed, r.runs, &r.results)
        }
        Command::Plot(args) => {
            let req =
                sweep::PlotRequest { dir: args.dir, x: args.x, y: args.y, group: args.group, out: args.out };
            println!("plot: {}", sweep::plot(&req)?.display());
            Ok(())
        }
        Command::Robot { scenario, connect, out, set, lockstep, reconnect_s } => {
            robot_command(&scenario, &connect, &out, &set, DriveOptions { lockstep, reconnect_s })
        }
        Command::FakeEpuck { scenario, robots, out, lockstep, seed, set, no_plots, faults } => {
            let set = scenario::parse_overrides(&scenario, &set)?;
            let s = scenario::load(&scenario, &set, seed)?;
            let mut links = Vec::new();
            for r in &robots {
                let (name, url) = r
                    .split_once('=')
                    .ok_or_else(|| FakeError::BadUrl { name: r.clone(), why: "expected NAME=URL".into() })?;
                let url: LinkUrl = url
                    .parse()
                    .map_err(|e: UrlError| FakeError::BadUrl { name: name.to_owned(), why: e.to_string() })?;
                links.push((name.to_owned(), url));
            }
            let mut fault_specs = Vec::new();
            for f in &faults {
                let (name, spec) = f.split_once('=').ok_or_else(|| FakeError::BadFault {
                    name: f.clone(),
                    why: "expected NAME=SPEC".into(),
                })?;
                let spec: FaultSpec = spec.parse().map_err(|e: FaultSpecError| FakeError::BadFault {
                    name: name.to_owned(),
                    why: e.to_string(),
                })?;
                fault_specs.push((name.to_owned(), spec));
            }
            let opts = FakeOptions { robots: links, lockstep, plots: !no_plots, faults: fault_specs };
            let stop = stop_on_signals().context("cannot install the SIGINT/SIGTERM handlers")?;
            let report = run_fake(&s, &opts, &out, stop, |name, url| {
                use std::io::Write;
                println!("{name} listening on {url}");
                let _ = std::io::stdout().flush();
            })
            .with_context(|| format!("fake-epuck {}", scenario.display()))?;
            for (name, malformed, dropped) in &report.counters {
                println!("{name}: {malformed} malformed inputs, {dropped} WiFi commands dropped");
            }
            println!(
                "{}: {} steps ({} s simulated); {} commands received; wrote {}",
                s.name,
                report.result.steps,
                report.result.steps as f64 * s.world.dt_s,
                report.commands.len(),
                out.join("summary.json").display()
            );
            Ok(())
        }
        Command::View { dir, out } => {
            if wallfollow_view::is_sweep_dir(&dir) {
                let ix = wallfollow_view::write_sweep_index(&dir, out.as_deref())?;
                println!("wrote {} ({} runs, {} replays)", ix.path.display(), ix.rows, ix.replays);
            } else {
                let w = wallfollow_view::write_replay(&dir, out.as_deref())?;
                println!(
                    "wrote {} ({}, {} poses, {} detections)",
                    w.path.display(),
                    wallfollow_experiment::run::human_bytes(w.bytes as u64),
                    w.poses,
                    w.detections
                );
            }
            Ok(())
        }
        Command::Export { run_dir, mcap } => export_mcap(&run_dir, &mcap),
        Command::Validate { scenario, set } => {
            let set = scenario::parse_overrides(&scenario, &set)?;
            let s = scenario::load(&scenario, &set, None)?;
            println!(
                "{}: ok ({} walls, {} robots, {} s at dt {} s)",
                scenario.display(),
                s.world.walls.len(),
                s.robots.len(),
                s.duration_s,
                s.world.dt_s
            );
            Ok(())
        }
    }
}

/// `wallfollow export RUN_DIR --mcap FILE`.
#[cfg(feature = "mcap")]
fn export_mcap(run_dir: &std::path::Path, file: &std::path::Path) -> anyhow::Result<()> {
    let log = wallfollow_runlog::RunLog::read(run_dir)?;
    let stats = wallfollow_mcap::export(&log, file)?;
    println!(
        "{}: {} messages on {} channels, {} bytes",
        file.display(),
        stats.messages,
        stats.topics.len(),
        stats.bytes
    );
    Ok(())
}

/// `wallfollow export` in a build without the `mcap` feature.
#[cfg(not(feature = "mcap"))]
fn export_mcap(_run_dir: &std::path::Path, _file: &std::path::Path) -> anyhow::Result<()> {
    anyhow::bail!("this wallfollow was built without MCAP export: build it with `--features mcap`")
}

/// A flag that every SIGINT or SIGTERM sets. Unlike `run`'s, a second signal does
/// not end the process at once: the robots must get their zero speeds first, which
/// takes one control period.
fn stop_flag_on_signals() -> std::io::Result<Arc<AtomicBool>> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [SIGINT, SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop))?;
    }
    Ok(stop)
}

/// `wallfollow robot`: every input checked (scenario, links, R&B on WiFi) before
/// any link is opened.
fn robot_command(
    scenario: &std::path::Path,
    connect: &[String],
    out: &std::path::Path,
    set: &[String],
    opts: DriveOptions,
) -> anyhow::Result<()> {
    let set = scenario::parse_overrides(scenario, set)?;
    let s = scenario::load(scenario, &set, None)?;
    let connects = connect.iter().map(|c| c.parse::<Connect>()).collect::<Result<Vec<_>, _>>()?;
    let urls = driver::plan(&s, &connects)?;
    if !(opts.reconnect_s.is_finite() && opts.reconnect_s >= 0.0) {
        anyhow::bail!("--reconnect-s must be a number of seconds >= 0");
    }
    let stop = stop_flag_on_signals().context("cannot install the SIGINT/SIGTERM handlers")?;
    let result = driver::drive(&s, &urls, out, opts, &stop)?;
    let periods: u64 = result.summary.robots.values().map(|r| r.periods).max().unwrap_or(0);
    let late: u64 = result.summary.robots.values().map(|r| r.late_periods).sum();
    println!(
        "{}: {} periods of {} s on {} robots ({} late); wrote {}",
        s.name,
        periods,
        s.world.dt_s,
        result.summary.robots.len(),
        late,
        out.join("summary.json").display()
    );
    if let Some(e) = result.error {
        return Err(e.into());
    }
    Ok(())
}

#[derive(clap::Args, Debug)]
struct SweepArgs {
    /// The sweep spec (TOML): `base` scenario, `seeds = [...]` or `replicates = N`,
    /// `[set]` overrides for every run, `[grid]` of dotted paths to lists of values.
    spec: PathBuf,
    /// Output directory: results.csv, journal.jsonl, sweep.json, timing.csv. Runs
    /// already in its journal are skipped, so the same command resumes a killed sweep.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Runs at a time [default: all cores]; at least 1, and more than 4 x the
    /// cores (at least 8) are reduced to that, with a warning.
    #[arg(long, value_name = "N", value_parser = at_least_one, conflicts_with = "slurm")]
    jobs: Option<usize>,
    /// Run only slice K of N (the runs whose index mod N is K; K from 0, as
    /// $SLURM_ARRAY_TASK_ID); join the slices with `wallfollow merge`.
    #[arg(long, value_name = "K/N", conflicts_with = "slurm")]
    shard: Option<String>,
    /// Keep each run's full outputs (summary.json, logs, plots) in DIR/runs/<id>/.
    #[arg(long)]
    keep_runs: bool,
    /// Run again the runs recorded as failed.
    #[arg(long)]
    retry_failed: bool,
    /// Instead of running, write an sbatch job array (one task per shard) and a
    /// merge job to DIR/slurm/.
    #[arg(long)]
    slurm: bool,
    /// Array tasks (shards) for --slurm [default: the number of runs, at most 32].
    #[arg(long, value_name = "N", requires = "slurm", value_parser = clap::value_parser!(u32).range(1..))]
    array_size: Option<u32>,
    /// CPUs per array task for --slurm (runs at a time in each task).
    #[arg(long, value_name = "N", requires = "slurm", default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    cpus_per_task: u32,
    /// An extra #SBATCH option for --slurm, e.g. --sbatch=--partition=short. Repeatable.
    #[arg(long = "sbatch", value_name = "OPTION", requires = "slurm", allow_hyphen_values = true)]
    sbatch: Vec<String>,
    /// With --slurm: submit the array and the merge job (`afterok`) with sbatch.
    #[arg(long, requires = "slurm")]
    submit: bool,
}

#[derive(clap::Args, Debug)]
struct MergeArgs {
    /// The shards' output directories.
    #[arg(required = true, value_name = "DIR")]
    dirs: Vec<PathBuf>,
    /// Directory for the merged results.csv (and journal, timing.csv).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

#[derive(clap::Args, Debug)]
struct PlotArgs {
    /// A sweep's output directory (with results.csv).
    dir: PathBuf,
    /// The parameter along x: a grid parameter's dotted path, or `seed`.
    #[arg(long, value_name = "PARAM")]
    x: String,
    /// The metric along y, a results.csv column such as `follower.zigzag_rms_m`.
    #[arg(long, value_name = "METRIC")]
    y: String,
    /// A parameter whose values get one series each.
    #[arg(long, value_name = "PARAM")]
    group: Option<String>,
    /// The SVG file [default: DIR/plot-<METRIC>-vs-<PARAM>.svg].
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

fn sweep_command(a: SweepArgs) -> anyhow::Result<()> {
    let spec = sweep::Spec::load(&a.spec)?;
    if a.slurm {
        let exe = std::env::current_exe().context("cannot locate the wallfollow binary")?;
        let array_size = a.array_size.map_or(spec.runs().clamp(1, 32), |n| n as usize);
        let opts = sweep::slurm::SlurmOptions {
            array_size,
            cpus_per_task: a.cpus_per_task as usize,
            sbatch_args: a.sbatch,
            exe,
        };
        let scripts = sweep::slurm::write_scripts(&spec, &a.out, &opts)?;
        println!(
            "wrote {} ({} tasks) and {}",
            scripts.array.display(),
            scripts.shards,
            scripts.merge.display()
        );
        if a.submit {
            let (array, merge) = sweep::slurm::submit(&scripts)?;
            println!("submitted array job {array} and merge job {merge} (afterok:{array})");
            println!("results: {}", scripts.out.join("results.csv").display());
        }
        return Ok(());
    }
    let mut opts =
        sweep::SweepOptions { keep_runs: a.keep_runs, retry_failed: a.retry_failed, ..Default::default() };
    if let Some(j) = a.jobs {
        opts.jobs = capped("--jobs", j);
    }
    if let Some(text) = &a.shard {
        opts.shard = sweep::Shard::parse_for(text, &a.spec)?;
    }
    let r = sweep::run_sweep(&spec, &a.out, &opts, &progress::Bar::new())?;
    let per_run = |s: f64| if r.ran > 0 { s / r.ran as f64 * 1e3 } else { 0.0 };
    println!(
        "{}: {} runs (shard {}): {} run now, {} already done, {} failed; {:.2} s with {} jobs \
         (per run: {:.2} ms simulating, {:.3} ms building the scenario); wrote {}",
        a.spec.display(),
        r.runs,
        opts.shard,
        r.ran,
        r.skipped,
        r.failed,
        r.wall_s,
        opts.jobs,
        per_run(r.sim_s),
        per_run(r.setup_s),
        r.results.display()
    );
    runs_ok(r.failed, r.runs, &r.results)
}

/// A sweep or merge whose runs partly failed exits 1, naming where to look.
fn runs_ok(failed: usize, runs: usize, results: &std::path::Path) -> anyhow::Result<()> {
    if failed > 0 {
        anyhow::bail!("{failed} of {runs} runs failed (status \"failed\" in {})", results.display());
    }
    Ok(())
}
