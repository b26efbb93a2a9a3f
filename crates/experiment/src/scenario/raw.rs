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

/// `[[robots]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRobot {
    pub(crate) name: String,
    pub(crate) pose: Exact<3>,
    pub(crate) controller: String,
    pub(crate) motor_gain: Option<Exact<2>>,
    pub(crate) color: Option<String>,
    pub(crate) body: Option<RawBody>,
    pub(crate) wall_follow: Option<RawWallFollow>,
    pub(crate) track: Option<RawTrack>,
    pub(crate) braitenberg: Option<RawBraitenberg>,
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
}

/// `[media]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawMedia {
    pub(crate) rab: Option<RawRab>,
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
}
