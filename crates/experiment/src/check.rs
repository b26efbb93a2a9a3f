//! The robustness oracle of the scenario pipeline (issue #12): whatever the text of
//! a scenario file and its `--set` overrides, the pipeline either rejects them with
//! a clean one-line error, or runs them in bounded time to finite numbers.
//!
//! [`check_pipeline`] parses the text with the built-in controller kinds, applies
//! the overrides, validates, and, if the scenario is accepted, runs at most
//! `max_steps` steps of it in memory through [`crate::run::simulate_steps`] (the
//! loop, metrics and summary of `wallfollow run`, without the files), then checks
//! every number the run produced: poses, wheel speeds, clearances and R&B
//! detections after every step, and the final poses, paths, metrics and convoy
//! gains of the summary.
//!
//! The cargo-fuzz target `fuzz/fuzz_targets/scenario_pipeline.rs`, the regression
//! corpus `crates/experiment/tests/fuzz-regressions/` and the property tests in
//! `crates/experiment/tests/it/oracle.rs` all call it (docs/fuzzing.md).

use crate::run::{self, RunError};
use crate::scenario::{self, Override, Scenario, ScenarioError};
use wallfollow_sim::Simulation;

/// Largest number of steps a whole run of an accepted scenario may have
/// (`experiment.duration_s / experiment.dt_s`): the documented bound of validation,
/// [`crate::scenario::bounds::MAX_STEPS`] (10^8 steps). A scenario beyond it is
/// accepted but never finishes in practice, which the oracle counts as a hang.
pub const FULL_RUN_STEP_LIMIT: u64 = crate::scenario::bounds::MAX_STEPS;

/// Steps of the bounded run that the fuzz targets, the regression corpus and the
/// property tests ask for: enough for every robot to sense, decide and move (and
/// for the metrics to see motion) several times, few enough for the fuzzer to do
/// thousands of inputs a second.
pub const FUZZ_STEPS: u64 = 8;

/// How an input that satisfies the oracle ended.
#[derive(Debug)]
pub enum Outcome {
    /// Parsing, an override or validation rejected it (`wallfollow run` exits 2).
    Rejected(ScenarioError),
    /// Accepted, but the simulator refused the world (robots overlapping walls or
    /// each other, which validation leaves to it; `wallfollow run` exits 1).
    Failed(RunError),
    /// Accepted and ran to finite numbers.
    Ran {
        /// Robots in the world.
        robots: usize,
        /// Steps simulated (at most the `max_steps` asked for).
        steps: u64,
        /// Steps of the whole run ([`run::step_count`]).
        full_steps: u64,
    },
}

/// What breaks the oracle. A panic is not here: it unwinds out of
/// [`check_pipeline`] (the fuzzer and the test harness catch it).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OracleViolation {
    /// An accepted scenario produced a NaN or an infinity.
    #[error("non-finite {what} of robot {robot:?} at step {step}: {value}")]
    NonFinite {
        /// Which number (`pose.x`, `metric laps`, ...).
        what: String,
        /// The robot's name (empty for a number of the whole run).
        robot: String,
        /// The step after which it was seen (the run's steps for the summary).
        step: u64,
        /// The value.
        value: f64,
    },
    /// More steps were simulated than asked for.
    #[error("{steps} steps simulated, at most {max} allowed")]
    StepBudget {
        /// Steps simulated.
        steps: u64,
        /// The budget.
        max: u64,
    },
    /// An accepted scenario whose whole run has more than [`FULL_RUN_STEP_LIMIT`] steps.
    #[error(
        "accepted a run of {full_steps} steps (duration {duration_s} s / dt {dt_s} s), more than {limit}"
    )]
    Unbounded {
        /// [`run::step_count`] of the scenario.
        full_steps: u64,
        /// `experiment.duration_s`, s.
        duration_s: f64,
        /// `experiment.dt_s`, s.
        dt_s: f64,
        /// [`FULL_RUN_STEP_LIMIT`].
        limit: u64,
    },
    /// An accepted scenario whose run failed with [`RunError::NonFinite`] (exit 1,
    /// not 0, but validation's bounds are meant to make it unreachable from a file).
    #[error("accepted, then the run failed: {message}")]
    RunNonFinite {
        /// The run's error message.
        message: String,
    },
    /// An error message that is not one line (or is empty).
    #[error("error message is not one non-empty line: {message:?}")]
    MultiLine {
        /// The message.
        message: String,
    },
}

/// Runs scenario `text` (as if read from file `fuzz.toml`) with `overrides`
/// through parse, override, validate and at most `max_steps` steps of the run,
/// and checks the oracle: no panic, at most `max_steps` steps, every number
/// finite, or else a clean one-line error.
///
/// # Errors
/// The first [`OracleViolation`] found.
pub fn check_pipeline(
    text: &str,
    overrides: &[Override],
    max_steps: u64,
) -> Result<Outcome, OracleViolation> {
    let s = match scenario::parse(text, "fuzz.toml", overrides, None) {
        Ok(s) => s,
        Err(e) => {
            one_line(&e.to_string())?;
            return Ok(Outcome::Rejected(e));
        }
    };
    check_scenario(&s, max_steps)
}

/// [`check_pipeline`] from `--set` arguments as typed (`PATH=VALUE`): a malformed
/// one is a clean rejection, as on the command line.
///
/// # Errors
/// As [`check_pipeline`].
pub fn check_pipeline_args(text: &str, args: &[String], max_steps: u64) -> Result<Outcome, OracleViolation> {
    match scenario::parse_overrides(std::path::Path::new("fuzz.toml"), args) {
        Ok(overrides) => check_pipeline(text, &overrides, max_steps),
        Err(e) => {
            one_line(&e.to_string())?;
            Ok(Outcome::Rejected(e))
        }
    }
}

/// The run half of [`check_pipeline`], for a scenario already validated.
///
/// # Errors
/// As [`check_pipeline`].
pub fn check_scenario(s: &Scenario, max_steps: u64) -> Result<Outcome, OracleViolation> {
    let full_steps = run::step_count(s);
    if full_steps > FULL_RUN_STEP_LIMIT {
        return Err(OracleViolation::Unbounded {
            full_steps,
            duration_s: s.duration_s,
            dt_s: s.world.dt_s,
            limit: FULL_RUN_STEP_LIMIT,
        });
    }
    let names: Vec<&str> = s.robots.iter().map(|r| r.name.as_str()).collect();
    let mut first: Option<OracleViolation> = None;
    let mut observed = 0u64;
    let result = run::simulate_steps(s, 1, max_steps, &mut |sim| {
        observed += 1;
        if first.is_none() {
            first = step_violation(sim, &names).err();
        }
    });
    if let Some(v) = first {
        return Err(v);
    }
    let result = match result {
        Ok(r) => r,
        Err(e @ RunError::NonFinite { .. }) => {
            return Err(OracleViolation::RunNonFinite { message: e.to_string() });
        }
        Err(e) => {
            one_line(&e.to_string())?;
            return Ok(Outcome::Failed(e));
        }
    };
    for steps in [observed, result.steps, result.summary.steps] {
        if steps > max_steps {
            return Err(OracleViolation::StepBudget { steps, max: max_steps });
        }
    }
    let steps = result.steps;
    let whole = |what: String, robot: &str, value: f64| finite(what, robot, steps, value);
    for (i, (pose, path)) in result.final_poses.iter().zip(&result.paths).enumerate() {
        let robot = names.get(i).copied().unwrap_or("?");
        for (k, v) in ["final x", "final y", "final theta"].into_iter().zip(pose) {
            whole(k.to_owned(), robot, *v)?;
        }
        for p in path {
            whole("path x".to_owned(), robot, p[0])?;
            whole("path y".to_owned(), robot, p[1])?;
        }
    }
    for (robot, m) in &result.summary.robots {
        for def in crate::metrics::METRICS {
            if let Some(v) = m.value(def.key) {
                whole(format!("metric {}", def.key), robot, v)?;
            }
        }
    }
    if let Some(c) = &result.summary.convoy {
        // `None` is how the summary writes an infinite gain (docs/model.md)
        let gains = c.path_deviation_gains.iter().map(|(r, g)| ("path_deviation_gain", r.as_str(), g));
        let spacing = c.spacing_gains.iter().map(|(r, g)| ("spacing_gain", r.as_str(), g));
        for (what, robot, g) in gains.chain(spacing) {
            if let Some(v) = g {
                whole(format!("convoy {what}"), robot, *v)?;
            }
        }
        for (what, g) in [
            ("string_gain_path_deviation", c.string_gain_path_deviation),
            ("string_gain_spacing", c.string_gain_spacing),
        ] {
            if let Some(v) = g {
                whole(format!("convoy {what}"), "", v)?;
            }
        }
    }
    Ok(Outcome::Ran { robots: s.robots.len(), steps, full_steps })
}

/// The numbers of the world after a step: poses, wheel speeds, clearances and
/// detections.
fn step_violation(sim: &Simulation, names: &[&str]) -> Result<(), OracleViolation> {
    let step = sim.steps();
    for (i, st) in sim.states().iter().enumerate() {
        let robot = names.get(i).copied().unwrap_or("?");
        let at = |what: &str, value: f64| finite(what.to_owned(), robot, step, value);
        at("pose.x", st.pose.x)?;
        at("pose.y", st.pose.y)?;
        at("pose.theta", st.pose.theta)?;
        at("left_rad_s", st.wheels.left_rad_s)?;
        at("right_rad_s", st.wheels.right_rad_s)?;
        at("clearance_m", st.clearance_m)?;
        for d in sim.detections(i) {
            at("detection bearing_rad", d.reading.bearing_rad)?;
            at("detection range_m", d.reading.range_m)?;
            at("detection true_bearing_rad", d.true_bearing_rad)?;
            at("detection path_m", d.path_m)?;
        }
    }
    Ok(())
}

fn finite(what: String, robot: &str, step: u64, value: f64) -> Result<(), OracleViolation> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(OracleViolation::NonFinite { what, robot: robot.to_owned(), step, value })
    }
}

fn one_line(message: &str) -> Result<(), OracleViolation> {
    if message.is_empty() || message.contains(['\n', '\r']) {
        Err(OracleViolation::MultiLine { message: message.to_owned() })
    } else {
        Ok(())
    }
}

/// The fuzz input format, shared by the fuzz targets, the regression corpus and the
/// property tests: scenario text whose lines that start with `#set ` (TOML comments,
/// so the text still parses as written) are `--set` arguments, applied in order.
/// Returns the arguments.
pub fn set_lines(text: &str) -> Vec<String> {
    text.lines().filter_map(|l| l.strip_prefix("#set ")).map(|a| a.trim().to_owned()).collect()
}

/// [`check_pipeline_args`] on an input in the format of [`set_lines`].
///
/// # Errors
/// As [`check_pipeline`].
pub fn check_input(text: &str, max_steps: u64) -> Result<Outcome, OracleViolation> {
    check_pipeline_args(text, &set_lines(text), max_steps)
}

/// Values that break numeric code, as TOML: the largest and smallest floats,
/// subnormals, signed zero, NaN and infinities, integers at and past the 64-bit
/// limits, values at the edges of the scenario's ranges, and a few of the wrong
/// type (the fuzz targets and property tests put them on random fields).
pub const EXTREMES: &[&str] = &[
    "0",
    "-0.0",
    "1",
    "-1",
    "0.5",
    "2",
    "1e-12",
    "1e-9",
    "1e9",
    "1e19",
    "-1e19",
    "1e300",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "5e-324",
    "-5e-324",
    "2.2250738585072014e-308",
    "nan",
    "-nan",
    "inf",
    "-inf",
    "4095",
    "4096",
    "65535",
    "255",
    "256",
    "9007199254740993",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551615",
    "3.141592653589793",
    "6.283185307179586",
    "0.032",
    "true",
    "\"\"",
    "[]",
    "[1e19, 1e19]",
    "[nan, nan]",
    "[0.0, 0.0, 0.0]",
    "{}",
];

/// Optional numeric fields of a robot's tables (relative to the robot), which the
/// shipped scenarios mostly leave at their defaults.
const ROBOT_NUMBERS: &[&str] = &[
    "motor_gain.0",
    "motor_gain.1",
    "body.radius_m",
    "body.wheel_radius_m",
    "body.axle_m",
    "body.max_wheel_rad_s",
];

/// Optional numeric fields of each controller table.
const CONTROLLER_NUMBERS: &[(&str, &[&str])] = &[
    (
        "wall_follow",
        &[
            "distance_m",
            "forward_rad_s",
            "kp_phi",
            "kd_phi",
            "kp_r",
            "kd_r",
            "search_turn_rad_s",
            "lost_hold_s",
        ],
    ),
    (
        "track",
        &[
            "distance_m",
            "ir_threshold",
            "kp_phi",
            "kd_phi",
            "kp_d",
            "kd_d",
            "avoid_forward_rad_s",
            "avoid_turn_rad_s",
            "search_turn_rad_s",
            "lost_hold_s",
            "lookahead_m",
            "turn_gain",
            "smoothing_s",
            "feed_forward",
            "yield_margin_m",
            "yield_bearing_rad",
            "yield_max_s",
            "back_off_closing_m_s",
            "back_off_speed_m_s",
            "avoid_turn_budget_rad",
            "corner_tol_m",
            "corner_min_m",
            "avoid_robot_beside_range_m",
            "avoid_robot_beside_bearing_rad",
            "tracker.bearing_sigma_rad",
            "tracker.log_range_sigma",
            "tracker.gate",
            "tracker.accel_sigma",
            "tracker.coast_limit_s",
            "tracker.body_return_margin_m",
            "tracker.behind_wall_margin_m",
        ],
    ),
    ("braitenberg", &["bias", "max_speed_m_s"]),
];

/// Optional numeric fields of the whole world.
const WORLD_NUMBERS: &[&str] = &[
    "experiment.duration_s",
    "experiment.dt_s",
    "experiment.seed",
    "sensors.ir.noise_scale",
    "sensors.ir.body_reflection",
    "media.rab.range_m",
    "media.rab.wall_reflectivity",
    "media.rab.body_reflectivity",
    "media.rab.bearing_noise_deg",
    "media.rab.range_noise_sigma",
    "media.rab.own_range_sigma",
    "media.rab.loss_probability",
    "media.rab.max_messages",
];

/// Every numeric field of scenario `text` as a `--set` path: each number it holds
/// (array elements one by one, robots by name; a nested array such as a wall's
/// `[x, y]` point as a whole), and the optional numeric fields of
/// the world, of each robot and of its controller's table. Empty if `text` is not
/// a TOML document.
pub fn numeric_paths(text: &str) -> Vec<String> {
    let Ok(doc) = text.parse::<toml::Table>() else { return Vec::new() };
    let mut out: Vec<String> = WORLD_NUMBERS.iter().map(|p| (*p).to_owned()).collect();
    for (key, value) in &doc {
        if key == "robots" {
            continue;
        }
        numbers_in(key, value, &mut out);
    }
    let robots = doc.get("robots").and_then(toml::Value::as_array).map_or(&[][..], Vec::as_slice);
    for robot in robots {
        let (Some(t), Some(name)) = (robot.as_table(), robot.get("name").and_then(toml::Value::as_str))
        else {
            continue;
        };
        let prefix = format!("robots.{name}");
        for (key, value) in t {
            numbers_in(&format!("{prefix}.{key}"), value, &mut out);
        }
        out.extend(ROBOT_NUMBERS.iter().map(|k| format!("{prefix}.{k}")));
        let kind = t.get("controller").and_then(toml::Value::as_str).unwrap_or("");
        for (k, keys) in CONTROLLER_NUMBERS.iter().filter(|(k, _)| *k == kind) {
            out.extend(keys.iter().map(|f| format!("{prefix}.{k}.{f}")));
        }
    }
    out.sort();
    out.dedup();
    out
}

fn numbers_in(path: &str, value: &toml::Value, out: &mut Vec<String>) {
    match value {
        toml::Value::Integer(_) | toml::Value::Float(_) => out.push(path.to_owned()),
        toml::Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                match v {
                    // an override sets a nested array whole (a wall's `[x, y]`)
                    toml::Value::Array(_) => out.push(format!("{path}.{i}")),
                    _ => numbers_in(&format!("{path}.{i}"), v, out),
                }
            }
        }
        toml::Value::Table(t) => {
            for (k, v) in t {
                numbers_in(&format!("{path}.{k}"), v, out);
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FIG5: &str = include_str!("../../../scenarios/paper-fig5.toml");

    fn set(path: &str, value: &str) -> Override {
        Override { path: path.to_owned(), value: value.to_owned() }
    }

    #[test]
    fn a_shipped_scenario_runs_within_the_budget() {
        match check_pipeline(FIG5, &[], 5) {
            Ok(Outcome::Ran { robots: 2, steps: 5, full_steps: 3750 }) => {}
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_short_scenario_runs_its_own_steps() {
        let o = [set("experiment.duration_s", "0.064")];
        assert!(matches!(check_pipeline(FIG5, &o, 100), Ok(Outcome::Ran { steps: 2, .. })));
    }

    #[test]
    fn bad_input_is_a_clean_rejection() {
        assert!(matches!(check_pipeline("name = 1", &[], 5), Ok(Outcome::Rejected(_))));
        assert!(matches!(check_pipeline("[[[", &[], 5), Ok(Outcome::Rejected(_))));
        let o = [set("robots.nobody.pose.0", "1")];
        assert!(matches!(check_pipeline(FIG5, &o, 5), Ok(Outcome::Rejected(_))));
        let args = ["no equals sign".to_owned()];
        assert!(matches!(check_pipeline_args(FIG5, &args, 5), Ok(Outcome::Rejected(_))));
    }

    #[test]
    fn violations_are_found() {
        assert!(finite("x".into(), "r", 1, f64::NAN).is_err());
        assert!(finite("x".into(), "r", 1, f64::NEG_INFINITY).is_err());
        assert!(finite("x".into(), "r", 1, -0.0).is_ok());
        assert!(one_line("a\nb").is_err());
        assert!(one_line("").is_err());
        assert!(one_line("a: b").is_ok());
    }

    #[test]
    fn set_lines_are_the_overrides() {
        let text = "name = \"x\"\n#set experiment.dt_s=0.01\n# set not one\n#set  a.b = [1, 2] \n";
        assert_eq!(set_lines(text), ["experiment.dt_s=0.01", "a.b = [1, 2]"]);
    }

    #[test]
    fn numeric_paths_name_robots_and_array_elements() {
        let paths = numeric_paths(FIG5);
        for p in [
            "experiment.duration_s",
            "experiment.seed",
            "arena.walls.0.points.7",
            "robots.leader.pose.2",
            "robots.leader.motor_gain.1",
            "robots.leader.wall_follow.distance_m",
            "robots.follower.track.ir_threshold",
            "robots.follower.track.tracker.gate",
            "robots.follower.body.axle_m",
        ] {
            assert!(paths.iter().any(|q| q == p), "{p} missing from {paths:?}");
        }
        assert!(!paths.iter().any(|q| q == "robots.leader.track.distance_m"));
        // every path is one an override can set on the file
        for p in &paths {
            let o = [set(p, "0.5")];
            if let Err(ScenarioError::Override { message, .. }) = scenario::parse(FIG5, "f", &o, None) {
                panic!("{p}: {message}");
            }
        }
        assert!(numeric_paths("[[[").is_empty());
    }

    #[test]
    fn an_endless_run_is_a_violation() {
        let o = [set("experiment.duration_s", "1e300")];
        match check_pipeline(FIG5, &o, 5) {
            // the bounds of validation reject it, or else the oracle flags it
            Ok(Outcome::Rejected(_)) | Err(OracleViolation::Unbounded { .. }) => {}
            other => panic!("{other:?}"),
        }
    }
}
