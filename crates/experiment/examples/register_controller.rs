//! Adding a controller of your own: a wall bouncer, defined in this file,
//! registered as `controller = "bouncer"` with a `[robots.bouncer]` table, run from
//! a TOML scenario through the same loader and validation as the shipped
//! controllers, and logging its own modes (`cruising`, `bouncing`) through
//! `Mode::Custom`.
//!
//!     cargo run -p wallfollow-experiment --example register_controller
//!
//! It exits non-zero if the scenario is not validated, if the robot never bounces,
//! if it touches a wall, or if a bad `[robots.bouncer]` value is not reported on
//! its line.
#![forbid(unsafe_code)]

use std::process::ExitCode;

use serde::Deserialize;
use wallfollow_control::{Controller, Decision, IR_COUNT, Mode, Readings, WheelCommand};
use wallfollow_experiment::run::{self, RunOptions};
use wallfollow_experiment::scenario::{
    ControllerKind, ControllerParams, ControllerSpec, Registry, RobotContext, ScenarioError,
};
use wallfollow_sim::BoxedController;

// ---- 1. The controller: readings in, wheel speeds out (could live in its own crate).

/// The bouncer's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
struct BouncerParams {
    /// Forward wheel speed while cruising, rad/s.
    forward_rad_s: f64,
    /// Wheel speed of the turn on the spot while bouncing, rad/s.
    turn_rad_s: f64,
    /// Raw IR value (0..=4095) of a front sensor above which it bounces.
    ir_threshold: u16,
}

/// Drives straight until one of the four front sensors sees a wall, then turns on
/// the spot until none does.
struct Bouncer {
    params: BouncerParams,
}

/// Indices of the front IR sensors (ps0, ps1, ps6, ps7).
const FRONT: [usize; 4] = [0, 1, 6, 7];

impl Controller for Bouncer {
    fn step(&mut self, readings: &Readings<'_>) -> Decision {
        let p = self.params;
        debug_assert_eq!(readings.ir_raw.len(), IR_COUNT);
        let blocked = FRONT.iter().any(|&k| readings.ir_raw[k] > p.ir_threshold);
        let (wheels, mode) = if blocked {
            (WheelCommand { left_rad_s: p.turn_rad_s, right_rad_s: -p.turn_rad_s }, Mode::Custom("bouncing"))
        } else {
            (
                WheelCommand { left_rad_s: p.forward_rad_s, right_rad_s: p.forward_rad_s },
                Mode::Custom("cruising"),
            )
        };
        Decision { wheels, mode, steered_to: None }
    }
}

// ---- 2. Its scenario kind: the `[robots.bouncer]` table and its validation.

/// `[robots.bouncer]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBouncer {
    forward_rad_s: Option<f64>,
    turn_rad_s: Option<f64>,
    ir_threshold: Option<u16>,
}

impl ControllerParams for BouncerParams {
    fn build(&self) -> BoxedController {
        Box::new(Bouncer { params: *self })
    }
    // `role` keeps its default: only the common metrics (contacts, clearance).
}

struct BouncerKind;

impl ControllerKind for BouncerKind {
    type Table = RawBouncer;

    fn name(&self) -> &'static str {
        "bouncer"
    }

    fn configure(
        &self,
        table: Option<RawBouncer>,
        r: &RobotContext<'_>,
    ) -> Result<ControllerSpec, ScenarioError> {
        let raw = table.unwrap_or_default();
        let max = r.body().max_wheel_rad_s;
        let forward_rad_s = r.positive("forward_rad_s", raw.forward_rad_s, 0.5 * max)?;
        if forward_rad_s > max {
            return Err(r.error("forward_rad_s", format!("must not exceed the wheel limit {max} rad/s")));
        }
        Ok(ControllerSpec::custom(
            "bouncer",
            BouncerParams {
                forward_rad_s,
                turn_rad_s: r.positive("turn_rad_s", raw.turn_rad_s, 0.3 * max)?.min(max),
                ir_threshold: raw.ir_threshold.unwrap_or(200),
            },
        ))
    }
}

// ---- 3. A program that registers it and runs a scenario.

const SCENARIO: &str = r#"
name = "bouncer-demo"

[experiment]
duration_s = 40.0
seed = 3

[[arena.walls]]
points = [[0.0, 0.0], [1.0, 0.0], [1.0, 0.8], [0.0, 0.8]]
closed = true

[[robots]]
name = "bot"
pose = [0.5, 0.4, 0.6]
controller = "bouncer"

[robots.bouncer]
forward_rad_s = 3.0
"#;

fn main() -> ExitCode {
    match demo() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("register_controller: {e}");
            ExitCode::FAILURE
        }
    }
}

fn demo() -> Result<(), String> {
    // the one registration line
    let registry = Registry::builtin().with(BouncerKind);

    let scenario = registry.parse(SCENARIO, "bouncer-demo.toml", &[], None).map_err(|e| e.to_string())?;
    if scenario.robots[0].controller.kind() != "bouncer" {
        return Err(format!("unexpected controller {:?}", scenario.robots[0].controller));
    }

    let out = std::env::temp_dir().join(format!("wallfollow-custom-controller-{}", std::process::id()));
    let opts = RunOptions { threads: 1, logs: true, plots: false, ..Default::default() };
    let result = run::run_to_dir(&scenario, &out, opts).map_err(|e| e.to_string())?;
    let trajectory = std::fs::read_to_string(out.join("trajectory.csv")).map_err(|e| e.to_string())?;
    std::fs::remove_dir_all(&out).map_err(|e| e.to_string())?;

    // the mode column (6th) holds the controller's own mode names
    let modes: Vec<&str> = trajectory.lines().skip(1).filter_map(|l| l.split(',').nth(5)).collect();
    let bounces = modes.windows(2).filter(|w| w[0] == "cruising" && w[1] == "bouncing").count();
    let bot = result.summary.robots.get("bot").ok_or("summary.json has no robot \"bot\"")?;
    let contacts = bot.contacts;
    println!(
        "bot: {} steps, {bounces} bounces, {contacts} contacts, controller {:?}",
        modes.len(),
        bot.controller
    );
    if bot.controller != "bouncer" {
        return Err(format!("summary.json names the controller {:?}", bot.controller));
    }
    if bounces < 3 {
        return Err(format!("expected the bouncer to bounce at least 3 times, got {bounces}"));
    }
    if modes.iter().any(|m| *m != "cruising" && *m != "bouncing") {
        return Err("trajectory.csv has a mode that is not the bouncer's".to_owned());
    }
    if contacts != 0 {
        return Err(format!("the bouncer touched a wall ({contacts} contacts)"));
    }

    // its table is validated like the shipped controllers' tables: one line
    // naming the file, the line and the dotted field
    let line = SCENARIO.lines().position(|l| l.starts_with("forward_rad_s")).map_or(0, |i| i + 1);
    let bad = SCENARIO.replace("forward_rad_s = 3.0", "forward_rad_s = -1.0");
    match registry.parse(&bad, "bouncer-demo.toml", &[], None) {
        Err(e)
            if e.to_string()
                == format!(
                    "bouncer-demo.toml:{line}: robots.bot.bouncer.forward_rad_s: must be a finite number > 0, got -1"
                ) => {}
        other => return Err(format!("a negative speed was not reported as expected: {other:?}")),
    }
    let typo = SCENARIO.replace("forward_rad_s = 3.0", "forward_rad = 3.0");
    match registry.parse(&typo, "bouncer-demo.toml", &[], None) {
        Err(e)
            if e.to_string().starts_with(&format!(
                "bouncer-demo.toml:{line}: robots.bot.bouncer.forward_rad: unknown field"
            )) => {}
        other => return Err(format!("a misspelt field was not reported as expected: {other:?}")),
    }
    // without the registration its table is an unknown field
    match wallfollow_experiment::scenario::parse(SCENARIO, "bouncer-demo.toml", &[], None) {
        Err(e) if e.to_string().contains("unknown field `bouncer`") => Ok(()),
        other => Err(format!("an unregistered kind was accepted: {other:?}")),
    }
}
