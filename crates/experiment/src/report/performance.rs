//! `wallfollow report performance`: measures the swarm benchmark (benchmark.md)
//! and the paper scenario, and writes docs/performance.md with the method, the
//! machine, the figures, the targets of issue #4 and the peers' published figures
//! side by side. Nothing in that file is typed by hand.

use crate::report::bench::SwarmOptions;
use crate::report::kernel::KernelFeatures;
use crate::run::{build, step_count};
use crate::scenario::{self, ScenarioError};
use crate::stats::median;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;
use wallfollow_sim::SimError;

/// Why the performance report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PerfError {
    /// The paper scenario is invalid (or missing).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The simulator refused the paper scenario's world.
    #[error("{0}")]
    Sim(#[from] SimError),
    /// A measurement failed: the benchmark process could not be started, failed, or
    /// printed no result line (what went wrong, as [`Measure`] says it).
    #[error("{0}")]
    Measure(String),
    /// Writing the report failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

impl PerfError {
    /// [`ErrorKind::Input`](crate::ErrorKind::Input) for an invalid scenario, else
    /// [`ErrorKind::Failure`](crate::ErrorKind::Failure).
    pub fn kind(&self) -> crate::ErrorKind {
        match self {
            PerfError::Scenario(e) => e.kind(),
            PerfError::Sim(_) | PerfError::Measure(_) | PerfError::Io { .. } => crate::ErrorKind::Failure,
        }
    }
}

/// One swarm configuration to measure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwarmCase {
    /// Robots.
    pub robots: usize,
    /// Simulated seconds.
    pub sim_seconds: f64,
    /// Threads.
    pub threads: usize,
    /// Range & bearing on (every robot emits, reflections on).
    pub rab: bool,
    /// Identical processes started at once (1 normally; 2 measures what the machine
    /// gives two independent single-threaded runs, the ceiling of a 2-thread run).
    pub processes: usize,
    /// With `rab`: which of the medium's paths are on (to cost each kind), and
    /// otherwise whether the minimal kernel runs instead of the simulator
    /// (`SwarmOptions::rab` and `board` are not read: `rab` above says it).
    pub opts: SwarmOptions,
}

impl SwarmCase {
    /// `robots` for `sim_seconds` on one thread, IR only, through the simulator.
    pub fn ir(robots: usize, sim_seconds: f64) -> Self {
        SwarmCase { robots, sim_seconds, threads: 1, rab: false, processes: 1, opts: SwarmOptions::default() }
    }
}

/// One whole-process measurement of a swarm case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwarmSample {
    /// Whole-process wall time, s (start-up included).
    pub wall_s: f64,
    /// Steps simulated.
    pub steps: u64,
    /// Peak resident memory of the process, bytes.
    pub peak_rss_bytes: u64,
    /// Range & bearing detections received per robot-step (0 without R&B).
    pub messages_per_robot_step: f64,
    /// Wall time of the simulation inside the process (world built, all steps;
    /// no start-up), s.
    pub sim_wall_s: f64,
}

/// Simulated time of the threads table at N = 1000 and at N = 10,000, s.
const THREADS_SECONDS_1000: f64 = 300.0;
const THREADS_SECONDS_10000: f64 = 60.0;

/// Simulated time of the cost-against-N comparison, s.
const FLAT_SECONDS: f64 = 30.0;

/// Measures a case once (the CLI runs `wallfollow bench swarm` as a child process).
pub type Measure<'a> = dyn Fn(&SwarmCase) -> Result<SwarmSample, PerfError> + 'a;

/// The peers' figures (benchmark.md, measured on this machine kind, single-threaded):
/// N, Enki robot-steps/s, ARGoS3 built-in e-puck robot-steps/s.
pub const PEERS: [(usize, f64, f64); 4] =
    [(1, 214e3, 120e3), (10, 208e3, 204e3), (100, 135e3, 152e3), (1000, 30.8e3, 110e3)];

/// Median of `runs` measurements: (wall s, steps, peak RSS).
fn measure_median(
    measure: &Measure<'_>,
    case: &SwarmCase,
    runs: usize,
) -> Result<(f64, u64, u64), PerfError> {
    let samples = &measure_rounds(measure, std::slice::from_ref(case), runs)?[0];
    let rss = samples.iter().map(|s| s.peak_rss_bytes).max().unwrap_or(0);
    Ok((median_wall(samples), samples.last().map_or(0, |s| s.steps), rss))
}

/// Measures several cases in turn, `runs` rounds of one run each, so that a drift
/// of the machine's speed affects them alike: per case, every round's sample.
fn measure_rounds(
    measure: &Measure<'_>,
    cases: &[SwarmCase],
    runs: usize,
) -> Result<Vec<Vec<SwarmSample>>, PerfError> {
    let mut out = vec![Vec::new(); cases.len()];
    for _ in 0..runs {
        for (case, samples) in cases.iter().zip(out.iter_mut()) {
            samples.push(measure(case)?);
        }
    }
    Ok(out)
}

/// Median wall time of some samples, s.
fn median_wall(samples: &[SwarmSample]) -> f64 {
    median(&samples.iter().map(|s| s.wall_s).collect::<Vec<_>>())
}

/// Median over rounds of `work(b) / wall(b)` against `work(a) / wall(a)`: how many
/// times faster `b` ran than `a` in the same round. `work_*` is robot-steps per run.
fn paired_ratio(a: &[SwarmSample], work_a: f64, b: &[SwarmSample], work_b: f64) -> f64 {
    let r: Vec<f64> = a.iter().zip(b).map(|(x, y)| (work_b / y.wall_s) / (work_a / x.wall_s)).collect();
    median(&r)
}

/// `v` to `decimals` places, or to as many more (at most 4) as it takes for the
/// printed figure to lie on the same side of `threshold` as `v` itself: a
/// speed-up of 1.797 printed as "1.80x" beside "missed" for a target of 1.8x
/// reads as a contradiction.
fn against(v: f64, decimals: usize, threshold: f64) -> String {
    let mut d = decimals;
    loop {
        let s = format!("{v:.d$}");
        let shown: f64 = s.parse().unwrap_or(v);
        if d >= 4 || shown.partial_cmp(&threshold) == v.partial_cmp(&threshold) {
            return s;
        }
        d += 1;
    }
}

/// Median wall time of the paper-fig5 simulation (world built, all steps, no logs
/// or metrics), s, over `runs` runs.
pub fn paper_simulation_s(scenarios: &Path, runs: usize) -> Result<f64, PerfError> {
    let s = scenario::load(&scenarios.join("paper-fig5.toml"), &[], None)?;
    let steps = step_count(&s);
    let mut v = Vec::new();
    for _ in 0..runs {
        let t = Instant::now();
        let mut sim = build(&s)?;
        for _ in 0..steps {
            sim.step();
        }
        v.push(t.elapsed().as_secs_f64());
    }
    Ok(median(&v))
}

/// What this machine is (CPU model and core count, from /proc/cpuinfo).
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_owned())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{cpu}, {cores} cores")
}

/// Runs every measurement and writes `docs/performance.md`. `runs` is the number
/// of whole-process runs per figure (medians are quoted).
pub fn write_performance_report(
    docs: &Path,
    scenarios: &Path,
    measure: &Measure<'_>,
    runs: usize,
    command: &str,
) -> Result<String, PerfError> {
    // the same reference run at the start and at the end shows how much the machine's
    // speed drifted while the report ran (a shared virtual machine's does)
    let reference = SwarmCase::ir(1000, 10.0);
    let (ref_start, _, _) = measure_median(measure, &reference, 3)?;
    let mut md = String::new();
    let _ = writeln!(md, "# Performance\n");
    let _ = writeln!(
        md,
        "Generated by `{command}` on {}: do not edit by hand. Each figure is the median of {runs} \
         whole-process runs of `wallfollow bench swarm` (start-up included), release build. The \
         configurations of a table run in turn, round after round, so that a drift of the machine's speed \
         touches them alike.\n",
        machine()
    );
    let _ = writeln!(
        md,
        "## Method\n\nThe workload of ../shared/guide/benchmark.md: N e-pucks on a grid 0.25 m apart in a \
         square room, headings from SplitMix64(42), each reading its 8 IR sensors (rays against walls and \
         other robots) and driving a Braitenberg controller, control step 0.1 s, through the same simulator \
         path as `wallfollow run` (sensors, contacts, exact kinematics), no logging. Simulated time: 600 s for \
         N <= 100, 60 s for N = 1000, less for the larger swarms (the cost per robot-step is what is compared). \
         Robot-steps/s = N x steps / wall s; RTF = simulated s / wall s.\n"
    );
    // single-threaded scaling
    let _ = writeln!(
        md,
        "## Single-threaded, IR only\n\n| N | simulated s | wall s | robot-steps/s | ns / robot-step | RTF | peak RSS (MiB) | Enki | ARGoS3 |\n|---|---|---|---|---|---|---|---|---|"
    );
    let sizes: [(usize, f64); 6] =
        [(1, 600.0), (10, 600.0), (100, 600.0), (1000, 60.0), (10_000, 20.0), (100_000, 4.0)];
    // every whole-process run of N = 1000, 60 s, one thread (this table and the
    // Threads table measure that configuration): robot-steps/s
    let mut at_1000_runs: Vec<f64> = Vec::new();
    let mut rss_100k = 0u64;
    // all sizes in turn, round after round, so that a drift of the machine's speed
    // touches them alike
    let cases: Vec<SwarmCase> = sizes.iter().map(|&(n, secs)| SwarmCase::ir(n, secs)).collect();
    let rounds = measure_rounds(measure, &cases, runs)?;
    for (&(n, secs), samples) in sizes.iter().zip(&rounds) {
        let wall = median_wall(samples);
        let steps = samples[0].steps;
        let rss = samples.iter().map(|s| s.peak_rss_bytes).max().unwrap_or(0);
        let rs = (n as u64 * steps) as f64 / wall;
        let ns = 1e9 / rs;
        if n == 1000 {
            at_1000_runs.extend(samples.iter().map(|s| (n as u64 * s.steps) as f64 / s.wall_s));
        }
        if n == 100_000 {
            rss_100k = rss;
        }
        let peer = PEERS.iter().find(|p| p.0 == n);
        let (enki, argos) = match peer {
            Some(&(_, e, a)) => {
                (format!("{:.0}k ({:.1}x)", e / 1e3, rs / e), format!("{:.0}k ({:.1}x)", a / 1e3, rs / a))
            }
            None => ("".into(), "".into()),
        };
        let _ = writeln!(
            md,
            "| {n} | {secs} | {wall:.3} | {:.0}k | {ns:.0} | {:.0} | {:.1} | {enki} | {argos} |",
            rs / 1e3,
            steps as f64 * 0.1 / wall,
            rss as f64 / 1048576.0
        );
    }
    let _ = writeln!(
        md,
        "\nPeer columns: their robot-steps/s (benchmark.md, same workload and machine kind) and this \
         project's multiple of it.\n"
    );
    // scaling at equal simulated time: the cost of a robot-step depends on how often
    // robots are near walls and each other, which changes as the swarm mixes, so N
    // is compared over the same simulated time
    let _ = writeln!(
        md,
        "## Cost per robot-step against N\n\nEvery N over the same {FLAT_SECONDS} s of simulated time (the \
         swarm's state, how often robots are near walls and each other, changes over a run), the sizes run in \
         turn, round after round; ns per robot-step of the simulation inside the process (no start-up: the \
         small swarms' runs are short), medians.\n\n\
         | N | ns / robot-step |\n|---|---|"
    );
    let mut ns_per = Vec::new();
    let flat_sizes = [100, 1000, 10_000, 100_000];
    let cases: Vec<SwarmCase> = flat_sizes.iter().map(|&n| SwarmCase::ir(n, FLAT_SECONDS)).collect();
    let rounds = measure_rounds(measure, &cases, runs.min(3))?;
    for (&n, samples) in flat_sizes.iter().zip(&rounds) {
        let ns = median_ns(samples, n);
        ns_per.push(ns);
        let _ = writeln!(md, "| {n} | {ns:.0} |");
    }
    let flat =
        ns_per.iter().copied().fold(0.0, f64::max) / ns_per.iter().copied().fold(f64::INFINITY, f64::min);
    let _ = writeln!(md);
    // threads, against what the machine gives two independent processes
    let _ = writeln!(
        md,
        "## Threads\n\nThe last column is what the machine itself gives: two identical single-threaded \
         processes started together, their combined robot-steps/s against one alone (the slower of the two \
         sets the time). No threading of one process can beat it. Runs of {THREADS_SECONDS_1000} s simulated \
         at N = 1000 and {THREADS_SECONDS_10000} s at N = 10000, a second or more each, so that the start-up and \
         the host's jitter, which swing the ratio of two runs of a fraction of a second by a tenth or more, weigh \
         little.\n\n\
         | N | threads | robot-steps/s | speed-up | two processes at once |\n|---|---|---|---|---|"
    );
    let mut speedups = Vec::new();
    let mut ceilings = Vec::new();
    for (n, secs) in [(1000, THREADS_SECONDS_1000), (10_000, THREADS_SECONDS_10000)] {
        let one = SwarmCase::ir(n, secs);
        let two = SwarmCase { threads: 2, ..one };
        let pair = SwarmCase { processes: 2, ..one };
        let rounds = measure_rounds(measure, &[one, two, pair], runs)?;
        let work = (n as u64 * rounds[0][0].steps) as f64;
        if n == 1000 {
            at_1000_runs.extend(rounds[0].iter().map(|s| work / s.wall_s));
        }
        let rate = |k: usize| work / median_wall(&rounds[k]);
        let speedup = paired_ratio(&rounds[0], work, &rounds[1], work);
        let ceiling = paired_ratio(&rounds[0], work, &rounds[2], 2.0 * work);
        let _ = writeln!(md, "| {n} | 1 | {:.0}k | 1.00x | |", rate(0) / 1e3);
        let _ = writeln!(md, "| {n} | 2 | {:.0}k | {speedup:.2}x | {ceiling:.2}x |", rate(1) / 1e3);
        speedups.push(speedup);
        ceilings.push(ceiling);
    }
    let _ = writeln!(
        md,
        "\nThe three configurations of a size run in turn, round after round; a speed-up is the median over \
         rounds of the ratio within a round."
    );
    // range & bearing
    let case_ir = SwarmCase::ir(1000, 20.0);
    let case_rab = SwarmCase { rab: true, ..case_ir };
    let rounds = measure_rounds(measure, &[case_ir, case_rab], runs)?;
    let ns = |k: usize| median_wall(&rounds[k]) * 1e9 / (1000 * rounds[k][0].steps) as f64;
    let (ns_ir, ns_rab) = (ns(0), ns(1));
    let messages = rounds[1][0].messages_per_robot_step;
    // the cost ratio, paired within rounds
    let rab_ratio = 1.0 / paired_ratio(&rounds[0], 1.0, &rounds[1], 1.0);
    let per_message = (ns_rab - ns_ir) / messages.max(1e-9);
    // the floor with the outputs unchanged: the per-message work alone, for as
    // many messages as a robot is sent (received ones over 1 - loss)
    let sent = crate::report::floor::sent_of_received(messages);
    let floor_ns = crate::report::floor::per_message_ns(sent, runs);
    let floor_ratio = 1.0 + floor_ns * sent / ns_ir;
    let _ = writeln!(
        md,
        "\n## Range & bearing at scale\n\nN = 1000, every robot emitting each step, reflections off walls and \
         bodies on: {ns_rab:.0} ns per robot-step against {ns_ir:.0} ns IR only ({rab_ratio:.1}x, median of the \
         ratios within rounds that run both in turn). Each robot receives \
         {messages:.1} messages per step (direct paths and reflections, after losses), so range & bearing \
         costs {per_message:.0} ns per received message, everything included: the neighbourhood, the line of \
         sight, the reflections and, per message, an arctangent for the bearing, two Gaussian draws and an \
         exponential for the noise, and the draws for loss and delivery order.\n\n\
         That per-message work alone, whatever the geometry (the same functions and random generator as the \
         medium, in a loop: `crates/experiment/src/report/floor.rs`), costs {floor_ns:.0} ns a message, \
         {:.0} ns per robot-step for the {sent:.1} messages a robot is sent before losses: {:.0}% of what \
         range & bearing adds to a step. A medium with the same outputs, to the last bit, must still do it, so \
         with outputs unchanged range & bearing costs at least {floor_ratio:.1}x IR only here.\n",
        floor_ns * sent,
        100.0 * floor_ns * sent / (ns_rab - ns_ir).max(1e-9),
    );
    let kinds = rab_by_path_kind(&mut md, measure, runs)?;
    let rab_flat = rab_against_n(&mut md, measure, runs.min(3))?;
    let kernel = ir_against_kernel(&mut md, measure, runs)?;
    // paper scenario
    let paper = paper_simulation_s(scenarios, 20)?;
    let _ = writeln!(
        md,
        "## The paper scenario\n\npaper-fig5 (2 robots, reflections on, 120 s simulated): {:.1} ms of wall time \
         for the simulation itself (median of 20 in-process runs: world built and stepped, no logs, no \
         metrics), {:.0}x real time.\n",
        paper * 1e3,
        120.0 / paper
    );
    // targets
    let per_robot = rss_100k as f64 / 100_000.0;
    let at_1000 = median(&at_1000_runs);
    let sp = speedups.iter().copied().fold(f64::INFINITY, f64::min);
    let row = |name: &str, target: &str, got: String, met: bool| {
        format!("| {name} | {target} | {got} | {} |\n", if met { "met" } else { "**missed**" })
    };
    let _ = writeln!(md, "## Targets (issue #4)\n\n| target | wanted | measured | |\n|---|---|---|---|");
    md.push_str(&row(
        "single-threaded, N = 1000",
        ">= 1.5M robot-steps/s",
        format!(
            "{}M ({}% of the target; median of the {} single-threaded runs at N = 1000 in the two tables above)",
            against(at_1000 / 1e6, 2, 1.5),
            against(at_1000 / 1.5e6 * 100.0, 0, 100.0),
            at_1000_runs.len()
        ),
        at_1000 >= 1.5e6,
    ));
    let ceiling = ceilings.iter().copied().fold(f64::INFINITY, f64::min);
    md.push_str(&row(
        "2 threads, N >= 1000",
        ">= 1.8x",
        format!("{}x (worst of N = 1000, 10000; two processes at once: {ceiling:.2}x)", against(sp, 2, 1.8)),
        sp >= 1.8,
    ));
    md.push_str(&row(
        "cost per robot-step, N = 100 to 100,000",
        "rises <= 1.5x",
        format!("{}x (largest / smallest, equal simulated time)", against(flat, 2, 1.5)),
        flat <= 1.5,
    ));
    md.push_str(&row(
        "R&B at N = 1000",
        "<= 3x IR only",
        format!("{}x", against(rab_ratio, 1, 3.0)),
        rab_ratio <= 3.0,
    ));
    md.push_str(&row(
        "paper scenario",
        "< 20 ms",
        format!("{} ms", against(paper * 1e3, 1, 20.0)),
        paper < 0.020,
    ));
    md.push_str(&row(
        "memory, N = 100,000, no logging",
        "< 2 KiB per robot",
        format!("{per_robot:.0} B per robot (peak RSS / N)"),
        per_robot < 2048.0,
    ));
    md.push_str(
        "| no allocation in the hot loop | none per step | counted by a test (`crates/sim/tests/it/alloc.rs`) | met |\n",
    );
    md.push('\n');
    let _ = writeln!(md, "## Targets (issue #15)\n\n| target | wanted | measured | |\n|---|---|---|---|");
    md.push_str(&row(
        "R&B with reflections, N = 1000",
        "<= 3x IR only per robot-step",
        format!(
            "{}x (section \"Range & bearing at scale\"; by path kind: {:.1}x; the per-message \
             work alone, the floor with outputs unchanged: {floor_ratio:.1}x)",
            against(rab_ratio, 1, 3.0),
            kinds.full_ratio
        ),
        rab_ratio <= 3.0,
    ));
    let ir_met = kernel.sim_rate >= 2.0e6 || kernel.fraction >= 0.7;
    md.push_str(&row(
        "IR only, N = 1000, one thread",
        ">= 2.0M robot-steps/s or >= 0.7 of the same-run kernel",
        format!(
            "{}M robot-steps/s, {} of the kernel's {:.2}M (section \"The IR path against a minimal kernel\")",
            against(kernel.sim_rate / 1e6, 2, 2.0),
            against(kernel.fraction, 2, 0.7),
            kernel.kernel_rate / 1e6
        ),
        ir_met,
    ));
    for (k, n) in [1000, 10_000].into_iter().enumerate() {
        md.push_str(&row(
            &format!("2 threads, N = {n}"),
            ">= 1.8x",
            format!("{}x (two processes at once: {:.2}x)", against(speedups[k], 2, 1.8), ceilings[k]),
            speedups[k] >= 1.8,
        ));
    }
    md.push_str(&row(
        "cost per robot-step, N = 100 to 100,000, IR only",
        "rises <= 1.5x",
        format!("{}x (largest / smallest)", against(flat, 2, 1.5)),
        flat <= 1.5,
    ));
    md.push_str(&row(
        "cost per robot-step, N = 100 to 100,000, with R&B",
        "rises <= 1.5x",
        format!("{}x (largest / smallest)", against(rab_flat, 2, 1.5)),
        rab_flat <= 1.5,
    ));
    md.push_str(
        "| no allocation in the hot loop | none per step | counted by a test (`crates/sim/tests/it/alloc.rs`) | met |\n",
    );
    md.push('\n');
    let (ref_end, _, _) = measure_median(measure, &reference, 3)?;
    let _ = writeln!(
        md,
        "Machine drift: the same reference run (N = 1000, 10 s simulated, median of 3) took {ref_start:.3} s \
         at the start of this report and {ref_end:.3} s at its end ({:+.0}%). On a shared virtual machine \
         the speed of the host varies; figures measured minutes apart differ by about that much.\n",
        (ref_end / ref_start - 1.0) * 100.0
    );
    md.push_str(PROFILE_NOTES);
    let path = docs.join("performance.md");
    std::fs::create_dir_all(docs).map_err(|source| PerfError::Io { path: docs.to_path_buf(), source })?;
    wallfollow_fsio::write_atomic(&path, md.as_bytes())
        .map_err(|source| PerfError::Io { path: path.clone(), source })?;
    Ok(md)
}

/// Median over rounds of the in-process simulation time, ns per robot-step.
fn median_ns(samples: &[SwarmSample], robots: usize) -> f64 {
    median(&samples.iter().map(|s| s.sim_wall_s * 1e9 / (robots as u64 * s.steps) as f64).collect::<Vec<_>>())
}

/// What the R&B breakdown found: the full medium's cost against IR only, per
/// robot-step (paired within rounds).
struct PathKinds {
    full_ratio: f64,
}

/// Writes the cost of each kind of range & bearing path at N = 1000: the medium
/// built up one kind at a time (direct paths; + wall images; + body reflections;
/// + own returns), each step's cost the difference to the one before.
fn rab_by_path_kind(md: &mut String, measure: &Measure<'_>, runs: usize) -> Result<PathKinds, PerfError> {
    let (n, secs) = (1000, 20.0);
    let ir = SwarmCase::ir(n, secs);
    let with = |reflections: bool, body: f64, own: bool| SwarmCase {
        rab: true,
        opts: SwarmOptions {
            reflections,
            body_reflectivity: body,
            own_returns: own,
            ..SwarmOptions::default()
        },
        ..ir
    };
    let body = SwarmOptions::default().body_reflectivity;
    let rows: [(&str, SwarmCase); 5] = [
        ("IR only (no R&B)", ir),
        ("direct paths (`--no-reflections --no-own-returns`)", with(false, body, false)),
        (
            "+ wall images of other robots' messages (`--no-own-returns --body-reflectivity 0`)",
            with(true, 0.0, false),
        ),
        ("+ reflections off bodies (`--no-own-returns`)", with(true, body, false)),
        ("+ own returns: wall feet, corners, bodies (`--rab`, everything)", with(true, body, true)),
    ];
    let cases: Vec<SwarmCase> = rows.iter().map(|r| r.1).collect();
    let rounds = measure_rounds(measure, &cases, runs)?;
    let _ = writeln!(
        md,
        "## Range & bearing by path kind\n\nN = 1000, {secs} s simulated, one thread, the medium built up one \
         kind of path at a time (`wallfollow bench swarm --rab` and the flags given); ns per robot-step of the \
         simulation inside the process (no start-up), medians over rounds; each row adds the difference to \
         the row above. A corner return (off a wall vertex) is one of a robot's own returns, so it is costed \
         with them: the shipped arenas' and this room's other paths have no corner kind.\n\n\
         | paths | ns / robot-step | adds | messages / robot-step | x IR only |\n|---|---|---|---|---|"
    );
    let mut prev = None;
    for (k, (name, _)) in rows.iter().enumerate() {
        let ns = median_ns(&rounds[k], n);
        let ratio = 1.0 / paired_ratio(&rounds[0], 1.0, &rounds[k], 1.0);
        let adds = prev.map_or(String::new(), |p: f64| format!("{:+.0}", ns - p));
        let _ = writeln!(
            md,
            "| {name} | {ns:.0} | {adds} | {:.1} | {ratio:.1}x |",
            rounds[k][0].messages_per_robot_step
        );
        prev = Some(ns);
    }
    let _ = writeln!(md);
    Ok(PathKinds { full_ratio: 1.0 / paired_ratio(&rounds[0], 1.0, &rounds[4], 1.0) })
}

/// Simulated time of the cost-against-N comparison with range & bearing, s.
const RAB_FLAT_SECONDS: f64 = 2.0;

/// Writes the cost per robot-step against N with range & bearing on (every robot
/// emitting, reflections on); returns the largest over the smallest.
fn rab_against_n(md: &mut String, measure: &Measure<'_>, runs: usize) -> Result<f64, PerfError> {
    let sizes = [100, 1000, 10_000, 100_000];
    let cases: Vec<SwarmCase> =
        sizes.iter().map(|&n| SwarmCase { rab: true, ..SwarmCase::ir(n, RAB_FLAT_SECONDS) }).collect();
    let rounds = measure_rounds(measure, &cases, runs)?;
    let _ = writeln!(
        md,
        "## Cost per robot-step against N, with range & bearing\n\nEvery N over the same {RAB_FLAT_SECONDS} s \
         of simulated time, every robot emitting, reflections on, one thread; ns per robot-step of the \
         simulation inside the process (no start-up: the small swarms' runs are short), median of {runs}, \
         the sizes in turn, round after round.\n\n| N | ns / robot-step | messages / robot-step |\n|---|---|---|"
    );
    let mut ns = Vec::new();
    for (&n, samples) in sizes.iter().zip(&rounds) {
        let v = median_ns(samples, n);
        ns.push(v);
        let _ = writeln!(md, "| {n} | {v:.0} | {:.1} |", samples[0].messages_per_robot_step);
    }
    let _ = writeln!(md);
    Ok(ns.iter().copied().fold(0.0, f64::max) / ns.iter().copied().fold(f64::INFINITY, f64::min))
}

/// What the kernel comparison found (N = 1000, one thread).
struct KernelFigures {
    /// The simulator's IR-only robot-steps/s, median.
    sim_rate: f64,
    /// The minimal kernel's robot-steps/s, median.
    kernel_rate: f64,
    /// The simulator's speed as a fraction of the kernel's, median over rounds.
    fraction: f64,
}

/// Writes the IR path against the minimal kernel (`bench swarm --kernel`) and the
/// kernel with the real path's features added one at a time, at N = 1000.
fn ir_against_kernel(
    md: &mut String,
    measure: &Measure<'_>,
    runs: usize,
) -> Result<KernelFigures, PerfError> {
    let (n, secs) = (1000, 60.0);
    let sim = SwarmCase::ir(n, secs);
    let kernel = |noise: bool, contacts: bool| SwarmCase {
        opts: SwarmOptions { kernel: Some(KernelFeatures { noise, contacts }), ..SwarmOptions::default() },
        ..sim
    };
    let rows: [(&str, SwarmCase); 4] = [
        ("kernel: 24 rays, response table, Braitenberg, exact arc (`--kernel`)", kernel(false, false)),
        ("+ Gaussian noise on the readings (`--kernel-with noise`)", kernel(true, false)),
        ("+ moves stopped at contacts, clearances (`--kernel-with noise,contacts`)", kernel(true, true)),
        (
            "the simulator, IR only: + sub-steps and slides, the conflict pass and re-planning, the \
             controller and the robots' state (`wallfollow bench swarm`)",
            sim,
        ),
    ];
    let cases: Vec<SwarmCase> = rows.iter().map(|r| r.1).collect();
    let rounds = measure_rounds(measure, &cases, runs)?;
    let work = (n as u64 * rounds[0][0].steps) as f64;
    let _ = writeln!(
        md,
        "## The IR path against a minimal kernel\n\nA lower bound for the IR-only workload, shipped as a \
         bench mode (`wallfollow bench swarm --kernel`, `crates/experiment/src/report/kernel.rs`): the same \
         robots, rays, response table, controller weights and arcs, written as one loop over flat arrays, \
         no contacts, no noise, no logging, one thread. Then the simulator's features added one at a time, \
         so each row's difference to the row above is what that feature costs. N = {n}, {secs} s \
         simulated, whole-process runs (start-up included), medians of {runs}; \"of the kernel\" is the \
         median over rounds of the row's speed against the kernel's in the same round.\n\n\
         | path | robot-steps/s | ns / robot-step | adds | of the kernel |\n|---|---|---|---|---|"
    );
    let mut prev = None;
    for (k, (name, _)) in rows.iter().enumerate() {
        let rate = work / median_wall(&rounds[k]);
        let ns = 1e9 / rate;
        let of = paired_ratio(&rounds[0], work, &rounds[k], work);
        let adds = prev.map_or(String::new(), |p: f64| format!("{:+.0}", ns - p));
        let _ = writeln!(md, "| {name} | {:.0}k | {ns:.0} | {adds} | {of:.2} |", rate / 1e3);
        prev = Some(ns);
    }
    let _ = writeln!(md);
    Ok(KernelFigures {
        sim_rate: work / median_wall(&rounds[3]),
        kernel_rate: work / median_wall(&rounds[0]),
        fraction: paired_ratio(&rounds[0], work, &rounds[3], work),
    })
}

/// What the profiles show (perf record on the swarm workload); qualitative, the
/// numbers are the generated ones above.
const PROFILE_NOTES: &str = "## Where the time goes\n\n\
`perf record` and `valgrind --tool=callgrind` on `wallfollow bench swarm --robots 1000` (IR only) put about \
two fifths of a step in the IR sensors (`IrScratch::gather` collects the walls and bodies near a robot once, \
then `IrModel::distance_in` casts 24 rays, 3 per sensor, against them, and the noise adds eight Gaussian \
draws, whose common case is inlined where they are drawn), a fifth in move planning \
(`WorldView::plan_move_near`, `first_contact`, the heading's sine and cosine) and a quarter in the conflict \
and clearance pass; the controller is small. The simulator's crate builds as one codegen unit in release \
builds, so its hot path inlines across its modules. Body queries read one contiguous span \
of discs per row of grid cells. Work that would be done twice is done once, with results unchanged to the \
last bit: the sine and cosine of a robot's heading come from its last move's integration when that computed \
them for the same heading; a move is swept against the bodies the IR sensors gathered (they hold every body \
the move can touch, in the grid's order) instead of querying the grid again; and one query per robot \
answers both whether its planned move meets another's and its clearance. A step has two parallel phases \
(sense, decide and plan; then conflicts and clearances) and a short serial part: the grid rebuild, the \
in-order re-planning of conflicting moves and the clearances near them. The table \"The IR path against a \
minimal kernel\" shows what each feature of the real path costs beyond the kernel.\n\n\
With range & bearing on, each receiver gathers its neighbourhood within 0.8 m once and indexes the bodies by \
the directions they cover, so a line-of-sight test looks at the one or two bodies in the path's direction, \
not the whole neighbourhood. The gathering runs in three passes: the bodies within reach; their distances, \
reflection thresholds and direction pseudo-angles, in a loop without branches that the compiler runs two \
bodies at a time (its square roots and divisions were most of the gathering); then the direction index. The \
noise streams are ChaCha8, which picks its AVX2 code at run time (the same stream). A reflection off a body is tried only where it could be strong enough (the \
bound `d_s + d_r + 2 d_s d_r / a <= rho range` in `RabMedium::receive_with`, found through a per-step index of close \
pairs); a property test checks that the pruned reception equals the exhaustive one, detection for \
detection. What remains is the gather itself and the work of each received message (the bearing's \
arctangent, the noise draws).\n\n\
Threads: rayon's workers sleep when idle, and on this machine a worker asleep when a phase's blocks were \
pushed from inside the pool was woken too late to take part in most phases. So a step runs on one worker \
while the others stay awake, and `wallfollow bench swarm` hands all its steps to the threads at once \
(`Simulation::step_n`, the same steps as calling `step` repeatedly). Within a phase each thread owns a \
contiguous part of the robots, the same every step (so its caches keep them), takes blocks from the front of \
its part and, when it is done, takes small blocks from the ends of the others' parts, so a phase ends a few \
robots after the first thread runs out of work. A step has one parallel phase for sensing, deciding and \
planning (which also recomputes the clearances near the last step's re-planned robots) and one for \
conflicts and clearances; the grid is re-indexed from the cells the robots' moves recorded, so the serial \
part of a step is mostly the in-order re-planning of conflicting moves (with many conflicts, the ones no \
earlier conflicting robot can touch are re-planned ahead, in parallel). What keeps the speed-up below the \
two-process figure is that serial part and the hand-over at the start and end of each phase.\n\n\
Reproduce: `wallfollow report performance` (this file); the hot pieces alone: \
`cargo bench -p wallfollow-sim --bench hot`; the paper scenario: `cargo bench -p wallfollow-experiment --bench paper`; \
one configuration: `wallfollow bench swarm --robots N --sim-seconds S [--threads T] [--rab]`; the kernel: \
`wallfollow bench swarm --kernel [--kernel-with noise,contacts]`; one kind of R&B path off: `--rab` with \
`--no-reflections`, `--no-own-returns` or `--body-reflectivity 0`.\n";

#[cfg(test)]
mod tests {
    use super::against;

    #[test]
    fn a_figure_is_printed_on_its_side_of_the_target() {
        // two places unless they would round onto or across the target
        assert_eq!(against(1.7971, 2, 1.8), "1.797");
        assert_eq!(against(1.8004, 2, 1.8), "1.8004");
        assert_eq!(against(1.8, 2, 1.8), "1.80");
        assert_eq!(against(1.84, 2, 1.8), "1.84");
        assert_eq!(against(2.96, 1, 3.0), "2.96");
        assert_eq!(against(3.04, 1, 3.0), "3.04");
        assert_eq!(against(9.7, 1, 3.0), "9.7");
        // at most four places, even where they do not separate it
        assert_eq!(against(1.799_999_9, 2, 1.8), "1.8000");
    }
}
