//! Scenario files: parse a TOML scenario, apply `--set` overrides, validate it, and
//! turn it into the simulator's [`WorldSpec`] plus one controller per robot.
//!
//! # Format
//! The file format (every table and field, units, defaults and ranges) is documented
//! once, in the repository's `docs/scenarios.md`; the private `raw` module's types
//! mirror it one to one.
//!
//! Every table rejects unknown fields. Controller parameters that depend on the
//! body (the wall follower's body radius and wheel limit, the follower's wheel
//! limit, the Braitenberg wheel radius) are taken from the robot's `[robots.body]`.
//! Defaults are those of [`WallFollowParams`], [`PursuitParams`], [`PathParams`],
//! [`BraitenbergParams`],
//! [`wallfollow_sim::BodyParams`], [`wallfollow_sim::IrParams`] and
//! [`wallfollow_sim::RabParams`].
//!
//! # Controller kinds
//! What `controller = "<kind>"` means, and how its `[robots.<kind>]` table is
//! validated, is a [`ControllerKind`] listed in a [`Registry`]. [`load`] and
//! [`parse`] use [`Registry::builtin`] (`wall_follow`, `track`, `braitenberg`); a
//! program with its own controller registers its kind with [`Registry::with`] and
//! loads through [`Registry::load`] / [`Registry::parse`]
//! (`crates/experiment/examples/register_controller.rs`).
//!
//! # Overrides
//! `--set PATH=VALUE` ([`Override`]) sets a field before the file is deserialised
//! and validated. `robots.<name>.…` addresses the robot called `<name>`; a number
//! addresses an array element (`robots.leader.pose.2=1.57`). VALUE is a TOML value,
//! or a bare string if it does not parse as one. Missing tables are created.
//!
//! # Errors
//! Every [`ScenarioError`] displays as one line naming the file, the place (a line
//! or the `--set` that caused it) and the dotted field, e.g.
//! `scenarios/x.toml:12: robots.follower.track.target: unknown robot "leadr" (robots are: leader, follower)`.

mod board;
pub mod bounds;
mod builtin;
mod error;
mod locate;
mod overrides;
mod raw;
mod registry;
mod validate;

#[cfg(test)]
mod tests;

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use wallfollow_control::{BraitenbergParams, FollowerParams, PathParams, PursuitParams, WallFollowParams};
use wallfollow_sim::{BoxedController, Wire, WorldSpec};

use crate::metrics::Role;
pub use error::{Location, Problem, ScenarioError};
pub use overrides::apply_override;
pub use registry::{ControllerKind, ControllerParams, CustomController, Registry, RobotContext};

/// A validated scenario, ready to simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Short name (`name` in the file), used in output file names.
    pub name: String,
    /// Free text (`description`).
    pub description: Option<String>,
    /// Simulated time, s (`experiment.duration_s`, e.g. 120).
    pub duration_s: f64,
    /// The world: walls, robots (file order; index = R&B id), sensors, medium,
    /// time step and seed.
    pub world: WorldSpec,
    /// Per robot, in the same order as `world.robots`: name, colour and controller.
    pub robots: Vec<RobotEntry>,
    /// What lies between the world and the controllers (`[media] wire`, default
    /// [`Wire::Ideal`]; `"epuck2"` quantises as an e-puck2's link does).
    pub wire: Wire,
}

impl Scenario {
    /// Index (= R&B id) of the robot called `name`.
    pub fn robot_index(&self, name: &str) -> Option<usize> {
        self.robots.iter().position(|r| r.name == name)
    }
}

/// What the experiment layer needs about a robot beyond its [`wallfollow_sim::RobotSpec`].
#[derive(Debug, Clone, PartialEq)]
pub struct RobotEntry {
    /// Unique name, as in the file.
    pub name: String,
    /// Plot colour (sRGB), if the file gives one.
    pub color: Option<[u8; 3]>,
    /// Controller and its parameters.
    pub controller: ControllerSpec,
}

/// A robot's controller and its parameters: a built-in kind's, or any other
/// registered kind's ([`ControllerSpec::custom`]).
#[derive(Debug, Clone, PartialEq)]
pub enum ControllerSpec {
    /// The leader's wall follower, eq. (4)-(7).
    WallFollow(WallFollowParams),
    /// A follower (`controller = "track"`); its target is the index (R&B id) of the
    /// robot followed.
    Track(FollowerSpec),
    /// Braitenberg obstacle avoidance (benchmark workload).
    Braitenberg(BraitenbergParams),
    /// A kind registered by the program ([`Registry::with`]).
    Custom(CustomController),
}

impl ControllerSpec {
    /// The parameters, whatever the kind.
    pub fn params(&self) -> &dyn ControllerParams {
        match self {
            ControllerSpec::WallFollow(p) => p,
            ControllerSpec::Track(p) => p,
            ControllerSpec::Braitenberg(p) => p,
            ControllerSpec::Custom(c) => c.params(),
        }
    }

    /// A fresh controller (no derivative or search state).
    pub fn build(&self) -> BoxedController {
        self.params().build()
    }

    /// How the run's metrics treat the robot.
    pub fn role(&self) -> Role {
        self.params().role()
    }

    /// Whether the controller reads range & bearing messages
    /// ([`ControllerParams::needs_rab`]): `wall_follow` with `sensing = "ir"` and
    /// `braitenberg` do not, `track` does.
    pub fn needs_rab(&self) -> bool {
        self.params().needs_rab()
    }

    /// The `controller` name used in scenario files: `wall_follow`, `track`,
    /// `braitenberg` or a registered kind's name.
    pub fn kind(&self) -> &'static str {
        match self {
            ControllerSpec::WallFollow(_) => "wall_follow",
            ControllerSpec::Track(_) => "track",
            ControllerSpec::Braitenberg(_) => "braitenberg",
            ControllerSpec::Custom(c) => c.kind(),
        }
    }
}

/// A follower's controller, from `[robots.track]`: `mode = "pursuit"` (the default)
/// is the paper's follower, `mode = "path"` the path follower.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FollowerSpec {
    /// The paper's follower, eq. (8)-(9).
    Pursuit(PursuitParams),
    /// The path follower (beyond the paper).
    Path(PathParams),
}

impl FollowerSpec {
    /// What both followers have: target, spacing `D`, mirror filter, avoidance.
    pub fn follower(&self) -> &FollowerParams {
        match self {
            FollowerSpec::Pursuit(p) => &p.follower,
            FollowerSpec::Path(p) => &p.follower,
        }
    }

    /// The scenario's `mode`: `pursuit` or `path`.
    pub fn mode(&self) -> &'static str {
        match self {
            FollowerSpec::Pursuit(_) => "pursuit",
            FollowerSpec::Path(_) => "path",
        }
    }
}

/// A command-line override `PATH=VALUE` (`--set robots.leader.wall_follow.distance_m=0.06`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Override {
    /// Dotted path; `robots.<name>.…` addresses a robot by name.
    pub path: String,
    /// The value as written: a TOML value, or a bare string.
    pub value: String,
}

impl fmt::Display for Override {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}", self.path, self.value)
    }
}

/// A `--set` argument that is not `PATH=VALUE`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--set {text:?}: {reason} (expected PATH=VALUE, e.g. experiment.duration_s=30)")]
pub struct ParseOverrideError {
    /// The argument as given.
    pub text: String,
    /// What is wrong with it.
    pub reason: String,
}

impl FromStr for Override {
    type Err = ParseOverrideError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = |reason: String| ParseOverrideError { text: s.to_owned(), reason };
        let (path, value) = s.split_once('=').ok_or_else(|| err("no `=`".to_owned()))?;
        let path = path.trim();
        if path.is_empty() {
            return Err(err("empty path".to_owned()));
        }
        toml_edit::Key::parse(path)
            .map_err(|e| err(format!("invalid path: {}", overrides::one_line(e.message()))))?;
        Ok(Override { path: path.to_owned(), value: value.to_owned() })
    }
}

/// Parses `--set` arguments for the scenario at `path`: a malformed one is a
/// [`ScenarioError::Override`] naming the file and the argument.
pub fn parse_overrides(path: &Path, args: &[String]) -> Result<Vec<Override>, ScenarioError> {
    args.iter()
        .map(|text| {
            text.parse::<Override>().map_err(|e| ScenarioError::Override {
                origin: path.display().to_string(),
                text: text.clone(),
                path: text.split_once('=').map_or(text.as_str(), |(p, _)| p).trim().to_owned(),
                message: format!("{} (expected PATH=VALUE, e.g. experiment.duration_s=30)", e.reason),
            })
        })
        .collect()
}

/// Reads, overrides and validates the scenario file at `path`, with the built-in
/// controller kinds. `seed`, if given, replaces `experiment.seed`.
///
/// # Errors
/// [`ScenarioError::Io`] if the file cannot be read, else as [`parse`].
pub fn load(path: &Path, overrides: &[Override], seed: Option<u64>) -> Result<Scenario, ScenarioError> {
    Registry::builtin().load(path, overrides, seed)
}

/// Parses scenario `text`, applies `overrides` in order, validates, and builds the
/// scenario, with the built-in controller kinds. `origin` (the file name) starts
/// every error message; `seed`, if given, replaces `experiment.seed`.
///
/// # Errors
/// The first problem found, as one line: TOML syntax, an override that cannot be
/// applied, an unknown field, a wrong type, or a value that is not allowed.
pub fn parse(
    text: &str,
    origin: &str,
    overrides: &[Override],
    seed: Option<u64>,
) -> Result<Scenario, ScenarioError> {
    Registry::builtin().parse(text, origin, overrides, seed)
}

/// [`parse`] with the controller kinds of `registry`.
fn parse_with(
    registry: &Registry,
    text: &str,
    origin: &str,
    overrides: &[Override],
    seed: Option<u64>,
) -> Result<Scenario, ScenarioError> {
    let syntax = |e: toml_edit::TomlError| {
        let location = match e.span() {
            Some(span) => {
                let (line, column) = locate::line_column(text, span.start);
                Location::Line { line, column: Some(column) }
            }
            None => Location::Unknown,
        };
        ScenarioError::Syntax {
            origin: origin.to_owned(),
            location,
            message: overrides::one_line(e.message()),
        }
    };
    let original = toml_edit::Document::parse(text).map_err(syntax)?;
    let mut doc = text.parse::<toml_edit::DocumentMut>().map_err(syntax)?;

    let mut applied = Vec::with_capacity(overrides.len());
    for o in overrides {
        let path =
            overrides::apply(&mut doc, &o.path, &o.value).map_err(|message| ScenarioError::Override {
                origin: origin.to_owned(),
                text: o.to_string(),
                path: o.path.clone(),
                message,
            })?;
        applied.push(locate::Applied { path, text: o.to_string() });
    }

    let merged = doc.to_string();
    let names = locate::robot_names(doc.as_table());
    let ctx = locate::Context::new(origin, text, original.as_table(), &applied, names);
    let raw: raw::RawScenario = raw::with_kinds(registry.names(), || toml::from_str(&merged))
        .map_err(|e| deserialize_error(&ctx, &merged, &e))?;
    validate::build(&ctx, raw, seed, &merged, registry)
}

/// Turns a deserialiser error (a span into the overridden text) into an error on
/// a field.
fn deserialize_error(ctx: &locate::Context<'_>, merged: &str, e: &toml::de::Error) -> ScenarioError {
    let mut path = match (e.span(), toml_edit::Document::parse(merged)) {
        (Some(span), Ok(doc)) => locate::path_at(doc.as_table(), &span),
        _ => locate::FieldPath::root(),
    };
    let mut message = overrides::one_line(e.message()).replace("expected f64", "expected a number");
    let missing = message.strip_prefix("missing field `").and_then(|rest| rest.split_once('`'));
    if let Some((field, _)) = missing {
        path = path.k(field);
        message = "required, but missing".to_owned();
    }
    // the deserialiser only fails on shape: unknown or missing fields, wrong types
    ctx.shape_error(&path, message)
}
