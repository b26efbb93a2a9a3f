//! Controller kinds: what a `controller = "<kind>"` in a scenario file means.
//!
//! A kind ([`ControllerKind`]) names itself (the `controller` value and its
//! `[robots.<kind>]` table), says how its table deserialises, and validates that
//! table into a [`ControllerSpec`]. The spec's parameters ([`ControllerParams`])
//! build the controller and say how the run measures it ([`Role`]).
//!
//! A [`Registry`] lists the kinds a scenario may use: [`Registry::builtin`] holds
//! `wall_follow`, `track` and `braitenberg` (`builtin.rs`), and a program using the
//! library adds its own with [`Registry::with`], then loads scenarios through
//! [`Registry::load`] or [`Registry::parse`]. Adding a controller is thus its
//! module plus one registration; `crates/experiment/examples/register_controller.rs`
//! is a worked example.

use std::fmt;
use std::sync::Arc;

use serde::de::DeserializeOwned;
use wallfollow_sim::{BodyParams, BoxedController};

use super::locate::{Context, FieldPath};
use super::{ControllerSpec, Override, Scenario, ScenarioError, raw, validate};
use crate::metrics::Role;

/// A controller's validated parameters: they build a fresh controller and say how
/// the run measures the robot.
pub trait ControllerParams: fmt::Debug + Send + Sync + 'static {
    /// A fresh controller (no derivative or search state).
    fn build(&self) -> BoxedController;

    /// How the run's metrics treat this robot (default: only the common metrics,
    /// contacts and clearance).
    fn role(&self) -> Role {
        Role::Other
    }

    /// Whether the controller reads range & bearing messages ([`Readings::rab`]).
    /// A link to a real robot that cannot deliver them (the e-puck2's WiFi: neither
    /// sensor packet carries R&B data) must refuse a controller that does. The
    /// default is `true`, the safe answer for a kind that does not say.
    ///
    /// [`Readings::rab`]: wallfollow_control::Readings::rab
    fn needs_rab(&self) -> bool {
        true
    }
}

/// One `controller = "<name>"` value of the scenario format.
///
/// The robot's `[robots.<name>]` table (if present) is deserialised into
/// [`ControllerKind::Table`] with serde; give it `#[serde(deny_unknown_fields)]` so
/// a misspelt field is an error. Type errors and unknown fields are reported like
/// every other scenario error, as one line naming the file, the line and the
/// dotted field; semantic checks use the [`RobotContext`] helpers to do the same.
pub trait ControllerKind: Send + Sync + 'static {
    /// The table as written, e.g. a struct of `Option` fields.
    type Table: DeserializeOwned;

    /// The `controller` value and the name of its table, e.g. `"wall_follow"`.
    fn name(&self) -> &'static str;

    /// Validates the robot's table (`None` if the file has none) into its spec:
    /// one of the built-in [`ControllerSpec`] variants, or
    /// [`ControllerSpec::custom`] for any other kind.
    ///
    /// # Errors
    /// The first value that is not allowed, made with [`RobotContext::error`].
    fn configure(
        &self,
        table: Option<Self::Table>,
        robot: &RobotContext<'_>,
    ) -> Result<ControllerSpec, ScenarioError>;
}

/// The spec of a controller whose kind is not built in: its kind's name and its
/// parameters.
#[derive(Clone)]
pub struct CustomController {
    kind: &'static str,
    params: Arc<dyn ControllerParams>,
}

impl CustomController {
    /// The kind's name (the `controller` value).
    pub fn kind(&self) -> &'static str {
        self.kind
    }

    /// The validated parameters.
    pub fn params(&self) -> &dyn ControllerParams {
        &*self.params
    }
}

impl fmt::Debug for CustomController {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("CustomController").field("kind", &self.kind).field("params", &self.params).finish()
    }
}

/// Equal when the kinds are and the parameters print the same (`Debug`).
impl PartialEq for CustomController {
    fn eq(&self, other: &Self) -> bool {
        self.kind == other.kind
            && (Arc::ptr_eq(&self.params, &other.params)
                || format!("{:?}", self.params) == format!("{:?}", other.params))
    }
}

impl ControllerSpec {
    /// The spec of a robot of kind `kind` with parameters `params`.
    pub fn custom(kind: &'static str, params: impl ControllerParams) -> Self {
        ControllerSpec::Custom(CustomController { kind, params: Arc::new(params) })
    }
}

/// What a kind sees of the robot whose table it validates, and helpers that make
/// errors name the file, the line (or `--set`) and the dotted field.
pub struct RobotContext<'a> {
    pub(crate) ctx: &'a Context<'a>,
    /// `robots[i]`.
    pub(crate) robot: FieldPath,
    /// `robots[i].<kind>`.
    pub(crate) table: FieldPath,
    pub(crate) body: &'a BodyParams,
    pub(crate) names: &'a [&'a str],
    pub(crate) index: usize,
    pub(crate) kind: &'static str,
    /// The scenario text after overrides (what was deserialised).
    pub(crate) merged: &'a str,
}

impl RobotContext<'_> {
    /// The robot's index (= R&B id), in file order.
    pub fn index(&self) -> usize {
        self.index
    }

    /// Every robot's name, in file order.
    pub fn robot_names(&self) -> &[&str] {
        self.names
    }

    /// The robot's body (`[robots.body]`, validated, defaults filled in).
    pub fn body(&self) -> &BodyParams {
        self.body
    }

    /// An error on `field` of the kind's table (`""`: the table itself), e.g.
    /// `test.toml:12: robots.bot.bouncer.speed_m_s: must be > 0`.
    pub fn error(&self, field: &str, message: impl Into<String>) -> ScenarioError {
        self.ctx.error(&self.path(field), message)
    }

    /// `v` if it is a finite number > 0, `default` if absent.
    ///
    /// # Errors
    /// `must be a finite number > 0, got …` on `field`.
    pub fn positive(&self, field: &str, v: Option<f64>, default: f64) -> Result<f64, ScenarioError> {
        validate::opt(self.ctx, &self.path(field), v, default, validate::positive)
    }

    /// `v` if it is a finite number >= 0, `default` if absent.
    ///
    /// # Errors
    /// `must be a finite number >= 0, got …` on `field`.
    pub fn non_negative(&self, field: &str, v: Option<f64>, default: f64) -> Result<f64, ScenarioError> {
        validate::opt(self.ctx, &self.path(field), v, default, validate::non_negative)
    }

    /// `v` if it is finite, `default` if absent.
    ///
    /// # Errors
    /// `must be a finite number, got …` on `field`.
    pub fn finite(&self, field: &str, v: Option<f64>, default: f64) -> Result<f64, ScenarioError> {
        validate::opt(self.ctx, &self.path(field), v, default, validate::finite)
    }

    /// `name` if it is one of `allowed`; `what` names the value in the error.
    ///
    /// # Errors
    /// `unknown <what> "<name>" (expected one of: …)` on `field`.
    pub fn one_of<'n>(
        &self,
        field: &str,
        what: &str,
        name: &str,
        allowed: &[&'n str],
    ) -> Result<&'n str, ScenarioError> {
        validate::one_of(self.ctx, &self.path(field), what, name, allowed)
    }

    fn path(&self, field: &str) -> FieldPath {
        if field.is_empty() { self.table.clone() } else { self.table.k(field) }
    }

    /// A deserialiser error of this robot's table, as a scenario error on the
    /// field it points at.
    pub(crate) fn table_error(&self, e: &toml::de::Error) -> ScenarioError {
        if e.span().is_some() {
            super::deserialize_error(self.ctx, self.merged, e)
        } else {
            self.ctx.error(&self.table, super::overrides::one_line(e.message()))
        }
    }
}

/// Robot `robot`'s table `name` (whose value is `value`) as a `T`. A table that
/// does not deserialise is deserialised again from the scenario text `merged`,
/// whose spans locate the offending value in the error.
pub(crate) fn parse_table<T: DeserializeOwned>(
    merged: &str,
    robot: usize,
    name: &str,
    value: &toml::Value,
) -> Result<T, toml::de::Error> {
    value.clone().try_into::<T>().map_err(|e| match raw::table_at::<T>(merged, robot, name) {
        Err(spanned) => spanned,
        Ok(_) => e,
    })
}

/// A kind with its table type erased, so kinds of different types share a list.
pub(crate) trait DynKind: Send + Sync {
    fn name(&self) -> &'static str;
    /// Deserialises the table only (unknown fields, types), with a located error.
    fn check_table(&self, merged: &str, robot: usize, value: &toml::Value) -> Result<(), toml::de::Error>;
    /// Deserialises and validates the table.
    fn configure(
        &self,
        value: Option<&toml::Value>,
        robot: &RobotContext<'_>,
    ) -> Result<ControllerSpec, ScenarioError>;
}

impl<K: ControllerKind> DynKind for K {
    fn name(&self) -> &'static str {
        ControllerKind::name(self)
    }

    fn check_table(&self, merged: &str, robot: usize, value: &toml::Value) -> Result<(), toml::de::Error> {
        parse_table::<K::Table>(merged, robot, ControllerKind::name(self), value).map(drop)
    }

    fn configure(
        &self,
        value: Option<&toml::Value>,
        robot: &RobotContext<'_>,
    ) -> Result<ControllerSpec, ScenarioError> {
        let table = value
            .map(|v| parse_table::<K::Table>(robot.merged, robot.index, robot.kind, v))
            .transpose()
            .map_err(|e| robot.table_error(&e))?;
        ControllerKind::configure(self, table, robot)
    }
}

/// The controller kinds a scenario may name. The default is [`Registry::builtin`].
#[derive(Clone)]
pub struct Registry {
    kinds: Vec<Arc<dyn DynKind>>,
}

impl Default for Registry {
    fn default() -> Self {
        Registry::builtin()
    }
}

impl fmt::Debug for Registry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.names()).finish()
    }
}

impl Registry {
    /// The built-in kinds, in this order: `wall_follow`, `track`, `braitenberg`.
    pub fn builtin() -> Self {
        super::builtin::register(Registry { kinds: Vec::new() })
    }

    /// This registry and `kind`, after the kinds already in it.
    ///
    /// # Panics
    /// If the name is empty, already registered, or one of a robot's own fields
    /// (`name`, `pose`, `controller`, `motor_gain`, `color`, `body`, `latency_s`): a
    /// programming error, not an input error.
    #[must_use]
    pub fn with(mut self, kind: impl ControllerKind) -> Self {
        let name = ControllerKind::name(&kind);
        assert!(!name.is_empty(), "a controller kind needs a name");
        assert!(!raw::ROBOT_FIELDS.contains(&name), "controller kind {name:?} would shadow a robot field");
        assert!(!self.names().contains(&name), "controller kind {name:?} is registered twice");
        self.kinds.push(Arc::new(kind));
        self
    }

    /// The kinds' names, in registration order.
    pub fn names(&self) -> Vec<&'static str> {
        self.kinds.iter().map(|k| k.name()).collect()
    }

    pub(crate) fn get(&self, name: &str) -> Option<&dyn DynKind> {
        self.kinds.iter().find(|k| k.name() == name).map(|k| &**k)
    }

    /// [`super::load`] with this registry's kinds.
    ///
    /// # Errors
    /// As [`super::load`].
    pub fn load(
        &self,
        path: &std::path::Path,
        overrides: &[Override],
        seed: Option<u64>,
    ) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path)
            .map_err(|error| ScenarioError::Io { path: path.to_owned(), error })?;
        self.parse(&text, &path.display().to_string(), overrides, seed)
    }

    /// [`super::parse`] with this registry's kinds.
    ///
    /// # Errors
    /// As [`super::parse`].
    pub fn parse(
        &self,
        text: &str,
        origin: &str,
        overrides: &[Override],
        seed: Option<u64>,
    ) -> Result<Scenario, ScenarioError> {
        super::parse_with(self, text, origin, overrides, seed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use wallfollow_control::Braitenberg;

    #[derive(Debug, Default, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct RawSpin {
        speed: Option<f64>,
    }

    #[derive(Debug, Clone, PartialEq)]
    struct Spin(f64);

    impl ControllerParams for Spin {
        fn build(&self) -> BoxedController {
            Box::new(Braitenberg::new(wallfollow_control::BraitenbergParams::default()))
        }
    }

    struct SpinKind;

    impl ControllerKind for SpinKind {
        type Table = RawSpin;
        fn name(&self) -> &'static str {
            "spin"
        }
        fn configure(
            &self,
            t: Option<RawSpin>,
            r: &RobotContext<'_>,
        ) -> Result<ControllerSpec, ScenarioError> {
            let speed = r.positive("speed", t.and_then(|t| t.speed), 1.0)?;
            Ok(ControllerSpec::custom("spin", Spin(speed)))
        }
    }

    const TEXT: &str = "name = \"s\"\n[experiment]\nduration_s = 1.0\nseed = 1\n\
        [[arena.walls]]\npoints = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]\nclosed = true\n\
        [[robots]]\nname = \"a\"\npose = [0.6, 0.3, 0.0]\ncontroller = \"spin\"\n\
        [robots.spin]\nspeed = 2.0\n";

    fn registry() -> Registry {
        Registry::builtin().with(SpinKind)
    }

    #[test]
    fn a_registered_kind_is_parsed_and_measured_as_other() {
        let s = registry().parse(TEXT, "t.toml", &[], None).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.robots[0].controller, ControllerSpec::custom("spin", Spin(2.0)));
        assert_eq!(s.robots[0].controller.kind(), "spin");
        assert_eq!(s.robots[0].controller.role(), Role::Other);
        assert_eq!(registry().names(), ["wall_follow", "track", "braitenberg", "spin"]);
    }

    #[test]
    fn a_registered_kinds_errors_name_the_line_or_the_override_and_the_field() {
        let bad = TEXT.replace("speed = 2.0", "speed = \"fast\"");
        let e = registry().parse(&bad, "t.toml", &[], None).map(drop).unwrap_err().to_string();
        assert_eq!(e, "t.toml:13: robots.a.spin.speed: invalid type: string \"fast\", expected a number");
        let set: Override = "robots.a.spin.speed=-1".parse().unwrap_or_else(|e| panic!("{e}"));
        let e = registry().parse(TEXT, "t.toml", &[set], None).map(drop).unwrap_err().to_string();
        assert_eq!(
            e,
            "t.toml: --set robots.a.spin.speed=-1: robots.a.spin.speed: must be a finite number > 0, got -1"
        );
        let e = super::super::parse(TEXT, "t.toml", &[], None).map(drop).unwrap_err().to_string();
        assert!(e.starts_with("t.toml:12: robots.a.spin: unknown field `spin`"), "{e}");
        let other = TEXT.replace("controller = \"spin\"", "controller = \"spun\"");
        let e = registry().parse(&other, "t.toml", &[], None).map(drop).unwrap_err().to_string();
        assert!(e.ends_with("\"track\", \"braitenberg\", \"spin\")"), "{e}");
    }

    #[test]
    #[should_panic(expected = "registered twice")]
    fn a_kind_registered_twice_is_a_programming_error() {
        let _ = registry().with(SpinKind);
    }
}
