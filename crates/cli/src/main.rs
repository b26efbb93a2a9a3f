//! `wallfollow`: the command-line tool. Thin: argument parsing, exit codes and
//! progress only; the work is in the library crates.
#![forbid(unsafe_code)]

use anyhow::Context;
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;
use wallfollow_experiment::report::{ReportError, run_paper_study, write_paper_report};
use wallfollow_experiment::run::{RunOptions, run_to_dir};
use wallfollow_experiment::scenario::{self, ScenarioError};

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

Exit codes: 0 success, 2 invalid input (nothing is written), 1 other failures.";

#[derive(Subcommand, Debug)]
enum Command {
    /// Simulate a scenario and write summary.json, trajectory.csv, detections.csv,
    /// trajectory.svg and trajectory.png into the output directory.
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
        /// Threads for sensing and control (results are identical for any count).
        #[arg(long, default_value_t = 1, value_name = "N")]
        threads: usize,
        /// Skip trajectory.csv and detections.csv.
        #[arg(long)]
        no_logs: bool,
        /// Skip trajectory.svg and trajectory.png.
        #[arg(long)]
        no_plots: bool,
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
    /// Check a scenario (with overrides) without running it.
    Validate {
        /// The scenario file (TOML).
        scenario: PathBuf,
        /// Overrides, as for `run`.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
    },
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
        /// Threads for sensing and control.
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Every robot also emits and receives range & bearing messages (reflections on).
        #[arg(long)]
        rab: bool,
    },
}

#[derive(Subcommand, Debug)]
enum Report {
    /// The paper's findings (sections 4.2-4.4): runs paper-fig4 and three variants of
    /// paper-fig5 over several seeds, checks each finding and writes
    /// DOCS/paper-report.md and DOCS/figures/paper-fig{4,5}.{svg,png}.
    /// Exits 1 if a finding does not hold.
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
}

/// Input errors exit with 2, everything else with 1.
fn exit_code(e: &anyhow::Error) -> u8 {
    let input = e.downcast_ref::<ScenarioError>().is_some()
        || matches!(e.downcast_ref::<ReportError>(), Some(ReportError::Scenario(_)));
    if input { 2 } else { 1 }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(exit_code(&e))
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run { scenario, out, seed, set, threads, no_logs, no_plots } => {
            let set = scenario::parse_overrides(&scenario, &set)?;
            let s = scenario::load(&scenario, &set, seed)?;
            let opts = RunOptions { threads, logs: !no_logs, plots: !no_plots };
            let result =
                run_to_dir(&s, &out, opts).with_context(|| format!("running {}", scenario.display()))?;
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
        Command::Bench { which: Bench::Swarm { robots, sim_seconds, threads, rab } } => {
            if robots == 0 || !(sim_seconds.is_finite() && sim_seconds > 0.0) {
                anyhow::bail!("--robots must be >= 1 and --sim-seconds > 0");
            }
            let v = wallfollow_experiment::bench::swarm(robots, sim_seconds, threads, rab)?;
            println!("{v}");
            Ok(())
        }
        Command::Report { which: Report::Paper { scenarios, seeds, docs } } => {
            if seeds.is_empty() {
                anyhow::bail!("--seeds: give at least one seed");
            }
            let study = run_paper_study(&scenarios, &seeds)?;
            let seed_list: Vec<String> = seeds.iter().map(u64::to_string).collect();
            let command = format!("wallfollow report paper --seeds {}", seed_list.join(","));
            let findings = write_paper_report(&study, &scenarios, &docs, &command)?;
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
