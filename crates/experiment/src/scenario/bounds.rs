//! The physical and numeric bounds of every number a scenario file sets, as one
//! table ([`BOUNDS`]): data, not checks scattered through the validator.
//!
//! Each row names a field (robots as `<name>`), its unit, its sign rule (what the
//! field means: a radius is > 0, a time is >= 0, a gain may have either sign), the
//! range a real e-puck or a sensible experiment allows, with a wide margin, and the
//! reason for that range. `validate.rs` checks every number against its row by
//! key ([`bound`]); the "Bounds" section of `docs/scenarios.md` is generated from
//! this table ([`markdown_table`]) and a unit test fails when the two differ.
//!
//! The ranges keep every accepted scenario's run bounded in time by robots x steps
//! and its numbers finite: no product of a gain and an error, of a wheel speed and a
//! radius, of a speed and a time step overflows, and no coordinate is so large that
//! the simulator's geometry loses its millimetres.

/// The key of a row of [`BOUNDS`], as the validator writes it; a macro so that a
/// unit test can list every key the validator uses.
macro_rules! b {
    ($key:literal) => {
        $key
    };
}
pub(crate) use b;

/// What a field's sign may be, checked before its range (with the message the
/// format has always given: `must be a finite number > 0, got …`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sign {
    /// Any finite number.
    Any,
    /// A finite number >= 0.
    NonNegative,
    /// A finite number > 0.
    Positive,
    /// A whole number (a TOML integer).
    Integer,
}

/// One row of [`BOUNDS`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// The field, dotted, robots as `<name>` (e.g. `robots.<name>.body.axle_m`).
    pub field: &'static str,
    /// Unit of the value and of `min`/`max` (`-` if none).
    pub unit: &'static str,
    /// Sign rule, checked first.
    pub sign: Sign,
    /// Smallest value allowed (inclusive).
    pub min: f64,
    /// Largest value allowed (inclusive).
    pub max: f64,
    /// Why these limits: the real e-puck's value or what a sensible experiment uses.
    pub reason: &'static str,
}

const fn row(
    field: &'static str,
    unit: &'static str,
    sign: Sign,
    min: f64,
    max: f64,
    reason: &'static str,
) -> Bound {
    Bound { field, unit, sign, min, max, reason }
}

/// Most steps a run may have (`round(duration_s / dt_s)`): 10^8 steps are 37 days
/// at the e-puck's 32 ms and about 15 minutes of one robot's run time.
pub const MAX_STEPS: u64 = 100_000_000;

use Sign::{Any, Integer, NonNegative, Positive};

// Shared limits, each with its reason.
const COORD_M: f64 = 1e3;
const GAIN: f64 = 1e5;
const WHEEL_RATE: f64 = 1e3;
const LENGTH_M: f64 = 10.0;
const TIME_S: f64 = 1e4;
const ANGLE_RAD: f64 = std::f64::consts::TAU;

const R_COORD: &str = "a 2 km square holds any arena; coordinates this small keep sub-millimetre precision";
const R_GAIN: &str =
    "defaults are 0.1-200; wheel commands are scaled to max_wheel_rad_s, so larger gains only saturate";
const R_WHEEL_RATE: &str =
    "wheel commands are scaled to max_wheel_rad_s (e-puck 6.28 rad/s); 1000 is any plausible value";
const R_LENGTH: &str = "the R&B board's range is about 0.8 m; 10 m covers any controller distance";
const R_TIME: &str = "a controller time constant; 10^4 s is longer than any run of the paper (120 s)";
const R_ANGLE: &str = "a bearing from straight ahead: a full turn covers every direction";

/// Every bounded number of the scenario format, in the order of `docs/scenarios.md`.
#[rustfmt::skip]
pub const BOUNDS: &[Bound] = &[
    row("experiment.duration_s", "s", Positive, 0.0, 1e6,
        "11.6 days of simulated time; also at most 10^8 steps (duration_s / dt_s)"),
    row("experiment.dt_s", "s", Positive, 1e-4, 1.0,
        "the e-puck's control step is 32 ms; 0.1 ms to 1 s spans every sensible period"),
    row("arena.walls[i].points[j]", "m", Any, -COORD_M, COORD_M,
        R_COORD),
    row("robots", "robots", Integer, 1.0, 100_000.0,
        "the swarm benchmark runs up to 100,000 robots (a real e-RandB id has 2 bytes: 65,536)"),
    row("robots.<name>.pose[0..1]", "m", Any, -COORD_M, COORD_M,
        R_COORD),
    row("robots.<name>.pose[2]", "rad", Any, -1e3, 1e3,
        "a heading; beyond 160 turns it is a typo and its sine loses precision"),
    row("robots.<name>.motor_gain", "-", Positive, 0.01, 10.0,
        "real motors differ by a few percent (paper section 3); 1 % to 10 x is any plausible motor"),
    row("robots.<name>.latency_s", "s", NonNegative, 0.0, 1.0,
        "a sensing-to-actuation delay (default 0); the e-puck's loop runs at 10-50 Hz, so 1 s is tens of periods"),
    row("robots.<name>.body.radius_m", "m", Positive, 1e-3, 1.0,
        "e-puck body 35 mm"),
    row("robots.<name>.body.wheel_radius_m", "m", Positive, 1e-3, 0.5,
        "e-puck wheel 20.5 mm"),
    row("robots.<name>.body.axle_m", "m", Positive, 1e-3, 2.0,
        "e-puck axle 53 mm"),
    row("robots.<name>.body.max_wheel_rad_s", "rad/s", Positive, 1e-3, 100.0,
        "e-puck 6.28 rad/s (1000 steps/s); 100 rad/s is a fast hobby motor"),
    row("robots.<name>.wall_follow.distance_m", "m", Positive, 0.0, LENGTH_M,
        R_LENGTH),
    row("robots.<name>.wall_follow.forward_rad_s", "rad/s", Any, -WHEEL_RATE, WHEEL_RATE,
        R_WHEEL_RATE),
    row("robots.<name>.wall_follow.kp_phi", "(rad/s)/rad", Any, -GAIN, GAIN,
        R_GAIN),
    row("robots.<name>.wall_follow.kd_phi", "(rad/s)/(rad/s)", Any, -GAIN, GAIN,
        R_GAIN),
    row("robots.<name>.wall_follow.kp_r", "(rad/s)/m", Any, -GAIN, GAIN,
        R_GAIN),
    row("robots.<name>.wall_follow.kd_r", "(rad/s)/(m/s)", Any, -GAIN, GAIN,
        R_GAIN),
    row("robots.<name>.wall_follow.search_turn_rad_s", "rad/s", Any, -WHEEL_RATE, WHEEL_RATE,
        R_WHEEL_RATE),
    row("robots.<name>.wall_follow.lost_hold_s", "s", NonNegative, 0.0, TIME_S,
        R_TIME),
    row("robots.<name>.track.distance_m", "m", Positive, 0.0, LENGTH_M,
        R_LENGTH),
    row("robots.<name>.track.ir_threshold", "raw IR count", Integer, 0.0, 4095.0,
        "the IR sensors' 12-bit raw range"),
    row("robots.<name>.track.lookahead_m", "m", Positive, 0.0, LENGTH_M,
        R_LENGTH),
    row("robots.<name>.track.turn_gain", "rad/s per rad", Any, -GAIN, GAIN,
        R_GAIN),
    row("robots.<name>.track.smoothing_s", "s", NonNegative, 0.0, TIME_S,
        R_TIME),
    row("robots.<name>.track.feed_forward", "-", NonNegative, 0.0, 10.0,
        "a fraction of the target's speed (default 0.5); 10 x is far beyond useful"),
    row("robots.<name>.track.corner_tol_m", "m", Positive, 0.0, LENGTH_M,
        R_LENGTH),
    row("robots.<name>.track.corner_min_m", "m", NonNegative, 0.0, LENGTH_M,
        R_LENGTH),
    row("robots.<name>.track.yield_margin_m", "m", NonNegative, 0.0, LENGTH_M,
        R_LENGTH),
    row("robots.<name>.track.yield_bearing_rad", "rad", NonNegative, 0.0, ANGLE_RAD,
        R_ANGLE),
    row("robots.<name>.track.yield_max_s", "s", NonNegative, 0.0, TIME_S,
        R_TIME),
    row("robots.<name>.track.back_off_closing_m_s", "m/s", NonNegative, 0.0, 10.0,
        "e-puck top speed 0.13 m/s; 10 m/s is any ground robot"),
    row("robots.<name>.track.back_off_speed_m_s", "m/s", NonNegative, 0.0, 10.0,
        "e-puck top speed 0.13 m/s; 10 m/s is any ground robot"),
    row("robots.<name>.track.avoid_turn_budget_rad", "rad", NonNegative, 0.0, 1e3,
        "a turn (default π/2); 1000 rad is 160 turns, no budget at all"),
    row("robots.<name>.track.kp_phi", "(rad/s)/rad", Any, -GAIN, GAIN,
        R_GAIN),
    row("robots.<name>.track.kd_phi", "(rad/s)/(rad/s)", Any, -GAIN, GAIN,
        R_GAIN),
    row("robots.<name>.track.kp_d", "(rad/s)/m", Any, -GAIN, GAIN,
        R_GAIN),
    row("robots.<name>.track.kd_d", "(rad/s)/(m/s)", Any, -GAIN, GAIN,
        R_GAIN),
    row("robots.<name>.track.avoid_forward_rad_s", "rad/s", Any, -WHEEL_RATE, WHEEL_RATE,
        R_WHEEL_RATE),
    row("robots.<name>.track.avoid_turn_rad_s", "rad/s", Any, -WHEEL_RATE, WHEEL_RATE,
        R_WHEEL_RATE),
    row("robots.<name>.track.avoid_robot_beside_range_m", "m", NonNegative, 0.0, LENGTH_M,
        R_LENGTH),
    row("robots.<name>.track.avoid_robot_beside_bearing_rad", "rad", NonNegative, 0.0, ANGLE_RAD,
        R_ANGLE),
    row("robots.<name>.track.search_turn_rad_s", "rad/s", Any, -WHEEL_RATE, WHEEL_RATE,
        R_WHEEL_RATE),
    row("robots.<name>.track.lost_hold_s", "s", NonNegative, 0.0, TIME_S,
        R_TIME),
    row("robots.<name>.track.tracker.bearing_sigma_rad", "rad", Positive, 0.0, ANGLE_RAD,
        "a bearing's standard deviation (default 0.05); a full turn means no bearing at all"),
    row("robots.<name>.track.tracker.log_range_sigma", "ln m", Positive, 0.0, 10.0,
        "default 0.35; σ = 10 is a factor e^10 on the range"),
    row("robots.<name>.track.tracker.gate", "-", Positive, 0.0, 1e6,
        "a squared Mahalanobis distance (default 9.2); 10^6 gates nothing"),
    row("robots.<name>.track.tracker.accel_sigma", "m/s²", Positive, 0.0, 1e3,
        "default 0.15; an e-puck accelerates at well under 10 m/s²"),
    row("robots.<name>.track.tracker.coast_limit_s", "s", NonNegative, 0.0, TIME_S,
        R_TIME),
    row("robots.<name>.track.tracker.body_return_margin_m", "m", NonNegative, 0.0, LENGTH_M,
        R_LENGTH),
    row("robots.<name>.track.tracker.behind_wall_margin_m", "m", NonNegative, 0.0, LENGTH_M,
        R_LENGTH),
    row("robots.<name>.braitenberg.bias", "wheel command", Any, -1e3, 1e3,
        "wheel commands are clamped to [-1, 1], so larger values only saturate"),
    row("robots.<name>.braitenberg.max_speed_m_s", "m/s", Positive, 0.0, 10.0,
        "e-puck top speed 0.13 m/s; 10 m/s is any ground robot"),
    row("sensors.ir.noise_scale", "-", NonNegative, 0.0, 100.0,
        "a multiplier of the measured noise (default 1); 100 x buries every reading"),
    row("sensors.ir.body_reflection", "-", Positive, 0.0, 1.0,
        "a fraction of a white wall's reflection"),
    row("sensors.ir.sample_period_s", "s", NonNegative, 0.0, 10.0,
        "0 = every control period; the e-puck2 updates at 100 Hz, or 20 Hz (0.05 s) with the R&B board"),
    row("media.rab.range_m", "m", Positive, 0.0, 100.0,
        "the e-RandB reaches about 0.8 m (ARGoS); 100 m keeps reception local, so its cost does not grow as robots^2"),
    row("media.rab.wall_reflectivity", "-", Positive, 0.0, 1.0,
        "a fraction of intensity (range is divided by it, so not 0)"),
    row("media.rab.body_reflectivity", "-", NonNegative, 0.0, 1.0,
        "a fraction of intensity"),
    row("media.rab.bearing_noise_deg", "deg", NonNegative, 0.0, 360.0,
        "a bearing's standard deviation (default 2°); a full turn means no bearing at all"),
    row("media.rab.range_noise_sigma", "ln units", NonNegative, 0.0, 10.0,
        "default 0.3; σ = 10 is a factor e^10 on the range"),
    row("media.rab.own_range_sigma", "ln units", NonNegative, 0.0, 10.0,
        "default 0.03; σ = 10 is a factor e^10 on the range"),
    row("media.rab.loss_probability", "-", NonNegative, 0.0, 0.999_999,
        "a probability below 1 (1 would lose every message)"),
    row("media.rab.max_messages", "messages", Integer, 0.0, 1e9,
        "0 = no cap; the real board delivers about 5"),
    row("media.rab.board_lobe_exponent", "-", Positive, 0.0, 100.0,
        "the exponent k of cos^k (default 0.5); k = 100 is a 7° beam"),
    row("media.rab.board_emit_period_s", "s", NonNegative, 0.0, 10.0,
        "0 (the control period) or at least 1 ms: a frame lasts 6-15 ms, so shorter periods overlap every frame"),
    row("media.rab.board_emit_drift", "-", NonNegative, 0.0, 0.5,
        "a clock error (default 1 %); beyond 50 % a period could shrink towards 0"),
    row("media.rab.board_emit_jitter_s", "s", NonNegative, 0.0, 1.0,
        "frames sent up to this late (default 1 ms)"),
    row("media.rab.board_queue_len", "messages", Integer, 1.0, 1e6,
        "the firmware keeps 10 (QUEUESIZEFINAL)"),
];

/// Shortest `board_emit_period_s` other than 0, s (its row's reason).
pub const MIN_EMIT_PERIOD_S: f64 = 1e-3;

/// The row of `field` (as written in [`BOUNDS`]).
///
/// Every key the validator uses is in the table (a unit test reads
/// `validate.rs` and checks it); an unknown key gives `None`, which the validator
/// treats as unbounded beyond the sign rule.
pub fn bound(field: &str) -> Option<&'static Bound> {
    BOUNDS.iter().find(|b| b.field == field)
}

/// A number for messages and the docs: plain where short, in exponent form
/// (`1e9`, `1e-4`) where plain digits would be long.
pub fn fmt_num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-3..1e6).contains(&a) {
        let s = format!("{v}");
        if s.len() <= 10 { s } else { format!("{v:.4}") }
    } else {
        format!("{v:e}")
    }
}

impl Bound {
    /// `[min, max] unit`, e.g. `0.001 ..= 0.5 m`; a lower end of 0 with a
    /// [`Sign::Positive`] rule reads `> 0`.
    pub fn range_text(&self) -> String {
        let lo = if self.sign == Sign::Positive && self.min == 0.0 {
            "> 0".to_owned()
        } else {
            format!("≥ {}", fmt_num(self.min))
        };
        let unit = if self.unit == "-" { String::new() } else { format!(" {}", self.unit) };
        format!("{lo}, ≤ {}{unit}", fmt_num(self.max))
    }

    /// Whether `v` (already of the right sign) is inside the range.
    pub fn contains(&self, v: f64) -> bool {
        v >= self.min && v <= self.max
    }

    /// The message for `v` outside the range (a value of the right sign).
    pub fn message(&self, v: f64) -> String {
        let unit = if self.unit == "-" { String::new() } else { format!(" {}", self.unit) };
        let (side, limit) = if v < self.min { ("at least", self.min) } else { ("at most", self.max) };
        format!("must be {side} {}{unit} ({}), got {}", fmt_num(limit), self.reason, fmt_num(v))
    }
}

/// The "Bounds" table of `docs/scenarios.md`, generated from [`BOUNDS`].
pub fn markdown_table() -> String {
    let mut s = String::from("| field | unit | allowed | reason |\n|---|---|---|---|\n");
    for b in BOUNDS {
        let sign = match b.sign {
            Sign::Integer => "integer, ",
            _ => "",
        };
        s.push_str(&format!("| `{}` | {} | {sign}{} | {} |\n", b.field, b.unit, b.range_text(), b.reason));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Marks the generated table in docs/scenarios.md.
    const BEGIN: &str = "<!-- bounds table: generated from crates/experiment/src/scenario/bounds.rs -->\n";
    const END: &str = "<!-- end of bounds table -->";

    fn docs_path() -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/scenarios.md")
    }

    /// The doc's table is the table generated from [`BOUNDS`]. With
    /// `WALLFOLLOW_BLESS=1` the test rewrites the doc's table instead.
    #[test]
    fn docs_bounds_table_matches_the_code() {
        let path = docs_path();
        let doc = std::fs::read_to_string(&path).expect("docs/scenarios.md");
        let start =
            doc.find(BEGIN).expect("docs/scenarios.md has the bounds table's begin marker") + BEGIN.len();
        let end =
            start + doc[start..].find(END).expect("docs/scenarios.md has the bounds table's end marker");
        let want = markdown_table();
        if std::env::var_os("WALLFOLLOW_BLESS").is_some() {
            let new = format!("{}{want}{}", &doc[..start], &doc[end..]);
            std::fs::write(&path, new).expect("write docs/scenarios.md");
            return;
        }
        assert_eq!(
            &doc[start..end],
            want,
            "docs/scenarios.md's bounds table differs from BOUNDS: run \
             `WALLFOLLOW_BLESS=1 cargo test -p wallfollow-experiment bounds` to regenerate it"
        );
    }

    /// Every key validate.rs looks up is a row, and every row is looked up.
    #[test]
    fn every_row_is_used_and_every_key_exists() {
        let src = [include_str!("validate.rs"), include_str!("board.rs")].concat();
        let used: Vec<&str> = src.split("b!(\"").skip(1).filter_map(|s| s.split('"').next()).collect();
        assert!(used.len() > 40, "{used:?}");
        for key in &used {
            assert!(bound(key).is_some(), "validate.rs uses {key}, which BOUNDS lacks");
        }
        for b in BOUNDS {
            assert!(used.contains(&b.field), "BOUNDS has {}, which validate.rs never checks", b.field);
            assert!(b.min <= b.max && b.min.is_finite() && b.max.is_finite(), "{}", b.field);
        }
    }

    #[test]
    fn numbers_print_short() {
        assert_eq!(fmt_num(0.5), "0.5");
        assert_eq!(fmt_num(1e9), "1e9");
        assert_eq!(fmt_num(1e-4), "1e-4");
        assert_eq!(fmt_num(100_000.0), "100000");
        assert_eq!(fmt_num(std::f64::consts::TAU), "6.2832");
    }
}
