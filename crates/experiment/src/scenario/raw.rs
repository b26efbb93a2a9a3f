//! The scenario file as written: serde structures that mirror the TOML tables one
//! to one. Every table denies unknown fields. Values whose errors need a better
//! message than serde's (enumerations, integers with a range) are read as strings
//! or generic TOML values and checked in `validate.rs`.

use serde::Deserialize;

/// Exactly `N` numbers (serde's fixed arrays would silently drop extra elements).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Exact<const N: usize>(pub(crate) [f64; N]);

impl<const N: usize> std::ops::Deref for Exact<N> {
    type Target = [f64; N];
    fn deref(&self) -> &[f64; N] {
        &self.0
    }
}

impl<'de, const N: usize> Deserialize<'de> for Exact<N> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = Vec::<f64>::deserialize(d)?;
        let n = v.len();
        <[f64; N]>::try_from(v)
            .map(Exact)
            .map_err(|_| serde::de::Error::custom(format!("expected exactly {N} numbers, got {n}")))
    }
}

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawScenario {
    pub(crate) name: String,
    pub(crate) description: Option<String>,
    pub(crate) experiment: RawExperiment,
    pub(crate) arena: Option<RawArena>,
    pub(crate) robots: Option<Vec<RawRobot>>,
    #[serde(default)]
    pub(crate) sensors: RawSensors,
    #[serde(default)]
    pub(crate) media: RawMedia,
}

/// `[experiment]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawExperiment {
    pub(crate) duration_s: f64,
    pub(crate) seed: toml::Value,
    pub(crate) dt_s: Option<f64>,
}

/// `[arena]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawArena {
    pub(crate) walls: Option<Vec<RawWall>>,
}

/// `[[arena.walls]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawWall {
    pub(crate) points: Vec<Exact<2>>,
    #[serde(default)]
    pub(crate) closed: bool,
}

/// `[[robots]]`: the robot's own fields, and the controller tables
/// (`[robots.<kind>]`) of the registered kinds, kept as TOML for their kind to
/// deserialise. Any other field is an error, as with `deny_unknown_fields`.
#[derive(Debug)]
pub(crate) struct RawRobot {
    pub(crate) name: String,
    pub(crate) pose: Exact<3>,
    pub(crate) controller: String,
    pub(crate) motor_gain: Option<Exact<2>>,
    pub(crate) color: Option<String>,
    pub(crate) body: Option<RawBody>,
    pub(crate) latency_s: Option<f64>,
    /// `(kind, table)` for each controller table present, in file order.
    pub(crate) tables: Vec<(String, toml::Value)>,
}

impl RawRobot {
    /// The table of controller kind `kind`, if present.
    pub(crate) fn table(&self, kind: &str) -> Option<&toml::Value> {
        self.tables.iter().find(|(k, _)| k == kind).map(|(_, v)| v)
    }
}

/// A robot's own fields, in the order the unknown-field message lists them
/// (the registered controller tables follow).
pub(crate) const ROBOT_FIELDS: [&str; 7] =
    ["name", "pose", "controller", "motor_gain", "color", "body", "latency_s"];

thread_local! {
    /// The controller kinds' names while a scenario is deserialised ([`with_kinds`]).
    static KINDS: std::cell::RefCell<Vec<&'static str>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Runs `f` (which deserialises a scenario) with `kinds` as the controller tables
/// a robot may have.
pub(crate) fn with_kinds<R>(kinds: Vec<&'static str>, f: impl FnOnce() -> R) -> R {
    let before = KINDS.with(|k| k.replace(kinds));
    let r = f();
    KINDS.with(|k| k.replace(before));
    r
}

/// A key of a `[[robots]]` table.
enum RobotKey {
    Field(usize),
    Kind(String),
}

struct RobotKeySeed;

impl<'de> serde::de::DeserializeSeed<'de> for RobotKeySeed {
    type Value = RobotKey;
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<RobotKey, D::Error> {
        d.deserialize_identifier(self)
    }
}

impl serde::de::Visitor<'_> for RobotKeySeed {
    type Value = RobotKey;
    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("field identifier")
    }
    fn visit_str<E: serde::de::Error>(self, key: &str) -> Result<RobotKey, E> {
        if let Some(i) = ROBOT_FIELDS.iter().position(|f| *f == key) {
            return Ok(RobotKey::Field(i));
        }
        KINDS.with(|kinds| {
            let kinds = kinds.borrow();
            if kinds.contains(&key) {
                return Ok(RobotKey::Kind(key.to_owned()));
            }
            // serde's own message for an unknown field
            let all: Vec<String> =
                ROBOT_FIELDS.iter().chain(kinds.iter()).map(|f| format!("`{f}`")).collect();
            Err(E::custom(format_args!("unknown field `{key}`, expected one of {}", all.join(", "))))
        })
    }
}

struct RobotVisitor;

impl<'de> serde::de::Visitor<'de> for RobotVisitor {
    type Value = RawRobot;
    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("struct RawRobot")
    }
    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<RawRobot, A::Error> {
        use serde::de::Error as _;
        let (mut name, mut pose, mut controller, mut motor_gain, mut color, mut body, mut latency_s) =
            (None, None, None, None, None, None, None);
        let mut tables = Vec::new();
        while let Some(key) = map.next_key_seed(RobotKeySeed)? {
            match key {
                RobotKey::Field(0) => name = Some(map.next_value()?),
                RobotKey::Field(1) => pose = Some(map.next_value()?),
                RobotKey::Field(2) => controller = Some(map.next_value()?),
                RobotKey::Field(3) => motor_gain = map.next_value()?,
                RobotKey::Field(4) => color = map.next_value()?,
                RobotKey::Field(5) => body = map.next_value()?,
                RobotKey::Field(_) => latency_s = map.next_value()?,
                RobotKey::Kind(kind) => tables.push((kind, map.next_value()?)),
            }
        }
        Ok(RawRobot {
            name: name.ok_or_else(|| A::Error::missing_field("name"))?,
            pose: pose.ok_or_else(|| A::Error::missing_field("pose"))?,
            controller: controller.ok_or_else(|| A::Error::missing_field("controller"))?,
            motor_gain,
            color,
            body,
            latency_s,
            tables,
        })
    }
}

impl<'de> Deserialize<'de> for RawRobot {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_struct("RawRobot", &ROBOT_FIELDS, RobotVisitor)
    }
}

/// Deserialises table `kind` of robot `robot` (`robots[robot].<kind>`) of the
/// scenario `text` as a `T`, `None` if absent; an error carries the span of the
/// offending value in `text`. Nothing else of the file is checked.
pub(crate) fn table_at<T: serde::de::DeserializeOwned>(
    text: &str,
    robot: usize,
    kind: &str,
) -> Result<Option<T>, toml::de::Error> {
    use serde::de::{DeserializeSeed, IgnoredAny, MapAccess, SeqAccess, Visitor};
    use std::marker::PhantomData;

    struct Root<'k, T>(usize, &'k str, PhantomData<T>);
    struct Robots<'k, T>(usize, &'k str, PhantomData<T>);
    struct Robot<'k, T>(&'k str, PhantomData<T>);

    impl<'de, T: serde::de::DeserializeOwned> Visitor<'de> for Root<'_, T> {
        type Value = Option<T>;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("a scenario")
        }
        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Option<T>, A::Error> {
            let mut found = None;
            while let Some(key) = map.next_key::<String>()? {
                if key == "robots" {
                    found = map.next_value_seed(Robots(self.0, self.1, PhantomData))?;
                } else {
                    map.next_value::<IgnoredAny>()?;
                }
            }
            Ok(found)
        }
    }
    impl<'de, T: serde::de::DeserializeOwned> DeserializeSeed<'de> for Robots<'_, T> {
        type Value = Option<T>;
        fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<Option<T>, D::Error> {
            d.deserialize_seq(self)
        }
    }
    impl<'de, T: serde::de::DeserializeOwned> Visitor<'de> for Robots<'_, T> {
        type Value = Option<T>;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("an array of robots")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Option<T>, A::Error> {
            let mut found = None;
            let mut i = 0;
            loop {
                if i == self.0 {
                    match seq.next_element_seed(Robot(self.1, PhantomData))? {
                        Some(t) => found = t,
                        None => break,
                    }
                } else if seq.next_element::<IgnoredAny>()?.is_none() {
                    break;
                }
                i += 1;
            }
            Ok(found)
        }
    }
    impl<'de, T: serde::de::DeserializeOwned> DeserializeSeed<'de> for Robot<'_, T> {
        type Value = Option<T>;
        fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<Option<T>, D::Error> {
            d.deserialize_map(self)
        }
    }
    impl<'de, T: serde::de::DeserializeOwned> Visitor<'de> for Robot<'_, T> {
        type Value = Option<T>;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("a robot")
        }
        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Option<T>, A::Error> {
            let mut found = None;
            while let Some(key) = map.next_key::<String>()? {
                if key == self.0 {
                    found = Some(map.next_value::<T>()?);
                } else {
                    map.next_value::<IgnoredAny>()?;
                }
            }
            Ok(found)
        }
    }

    let de = toml::de::Deserializer::parse(text)?;
    serde::Deserializer::deserialize_map(de, Root::<T>(robot, kind, PhantomData))
}

/// `[robots.body]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawBody {
    pub(crate) radius_m: Option<f64>,
    pub(crate) wheel_radius_m: Option<f64>,
    pub(crate) axle_m: Option<f64>,
    pub(crate) max_wheel_rad_s: Option<f64>,
}

/// `[robots.wall_follow]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawWallFollow {
    pub(crate) side: Option<String>,
    pub(crate) distance_m: Option<f64>,
    pub(crate) forward_rad_s: Option<f64>,
    pub(crate) kp_phi: Option<f64>,
    pub(crate) kd_phi: Option<f64>,
    pub(crate) kp_r: Option<f64>,
    pub(crate) kd_r: Option<f64>,
    pub(crate) search_turn_rad_s: Option<f64>,
    pub(crate) lost_hold_s: Option<f64>,
    pub(crate) sensing: Option<String>,
}

/// `[robots.track]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawTrack {
    pub(crate) target: Option<String>,
    pub(crate) distance_m: Option<f64>,
    pub(crate) ir_threshold: Option<toml::Value>,
    pub(crate) mirror_filter: Option<String>,
    pub(crate) kp_phi: Option<f64>,
    pub(crate) kd_phi: Option<f64>,
    pub(crate) kp_d: Option<f64>,
    pub(crate) kd_d: Option<f64>,
    pub(crate) avoid_forward_rad_s: Option<f64>,
    pub(crate) avoid_turn_rad_s: Option<f64>,
    pub(crate) search_turn_rad_s: Option<f64>,
    pub(crate) lost_hold_s: Option<f64>,
    pub(crate) mode: Option<String>,
    pub(crate) lookahead_m: Option<f64>,
    pub(crate) turn_gain: Option<f64>,
    pub(crate) smoothing_s: Option<f64>,
    pub(crate) feed_forward: Option<f64>,
    pub(crate) yield_margin_m: Option<f64>,
    pub(crate) yield_bearing_rad: Option<f64>,
    pub(crate) yield_max_s: Option<f64>,
    pub(crate) back_off_closing_m_s: Option<f64>,
    pub(crate) back_off_speed_m_s: Option<f64>,
    pub(crate) avoid_turn_budget_rad: Option<f64>,
    pub(crate) corner_tol_m: Option<f64>,
    pub(crate) corner_min_m: Option<f64>,
    pub(crate) avoid_robot_beside_range_m: Option<f64>,
    pub(crate) avoid_robot_beside_bearing_rad: Option<f64>,
    pub(crate) tracker: Option<RawTracker>,
}

/// `[robots.track.tracker]`: the gated tracker's parameters.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawTracker {
    pub(crate) bearing_sigma_rad: Option<f64>,
    pub(crate) log_range_sigma: Option<f64>,
    pub(crate) gate: Option<f64>,
    pub(crate) accel_sigma: Option<f64>,
    pub(crate) coast_limit_s: Option<f64>,
    pub(crate) body_return_margin_m: Option<f64>,
    pub(crate) behind_wall_margin_m: Option<f64>,
    pub(crate) blended: Option<bool>,
}

/// `[robots.braitenberg]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawBraitenberg {
    pub(crate) bias: Option<f64>,
    pub(crate) max_speed_m_s: Option<f64>,
}

/// `[sensors]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawSensors {
    pub(crate) ir: Option<RawIr>,
}

/// `[sensors.ir]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawIr {
    pub(crate) noise_scale: Option<f64>,
    pub(crate) body_reflection: Option<f64>,
    pub(crate) sample_period_s: Option<f64>,
}

/// `[media]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawMedia {
    pub(crate) rab: Option<RawRab>,
    pub(crate) wire: Option<String>,
}

/// `[media.rab]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRab {
    pub(crate) enabled: Option<bool>,
    pub(crate) reflections: Option<bool>,
    pub(crate) own_returns: Option<bool>,
    pub(crate) range_m: Option<f64>,
    pub(crate) wall_reflectivity: Option<f64>,
    pub(crate) body_reflectivity: Option<f64>,
    pub(crate) bearing_noise_deg: Option<f64>,
    pub(crate) range_noise: Option<String>,
    pub(crate) range_noise_sigma: Option<f64>,
    pub(crate) own_range_sigma: Option<f64>,
    pub(crate) loss_probability: Option<f64>,
    pub(crate) max_messages: Option<toml::Value>,
    pub(crate) reception: Option<String>,
    pub(crate) board_lobe_exponent: Option<f64>,
    pub(crate) board_emit_period_s: Option<f64>,
    pub(crate) board_emit_drift: Option<f64>,
    pub(crate) board_emit_jitter_s: Option<f64>,
    pub(crate) board_data_bits: Option<i64>,
    pub(crate) board_queue_len: Option<i64>,
}
