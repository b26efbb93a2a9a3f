//! Metrics of a run, computed from ground truth after every step (definitions in
//! ../shared/guide/modeling.md and docs/model.md#metrics).
//!
//! The metrics are a post-step hook around the simulator: they read the world's
//! state and never change it.

mod contour;

pub use contour::{Contour, contours};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use wallfollow_control::Mode;
use wallfollow_sim::{Segment, Simulation, Vec2, WallSpec, WorldSpec};

/// What a robot is measured as.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Role {
    /// A wall follower with set point `R` (rim clearance), m.
    WallFollower {
        /// Set point `R`, m.
        distance_m: f64,
    },
    /// A follower of robot `target` at distance `D` (centre to centre), m.
    Follower {
        /// Index of the target robot.
        target: usize,
        /// Set point `D`, m.
        distance_m: f64,
    },
    /// Only the common metrics (contacts, clearance).
    Other,
}

/// One metric of a robot in summary.json: written once here, beside its
/// computation, and read by the reports for their labels and units
/// (docs/model.md#metrics holds the full definitions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricDef {
    /// Key in summary.json (and in results.csv after the robot's name), SI unit last.
    pub key: &'static str,
    /// Short label for tables.
    pub label: &'static str,
    /// Unit shown in tables ("" for counts and ratios).
    pub unit: &'static str,
    /// Factor from the stored SI value to the shown unit.
    pub scale: f64,
    /// Which robots have it.
    pub robots: &'static str,
    /// What it measures, in one sentence.
    pub definition: &'static str,
}

/// Every per-robot metric of summary.json except `controller` (a name, not a
/// measurement), in summary.json's order.
pub const METRICS: &[MetricDef] = &[
    MetricDef {
        key: "avoidance_fraction",
        label: "avoidance",
        unit: "%",
        scale: 100.0,
        robots: "followers",
        definition: "Fraction of all steps spent in `Mode::Avoiding`.",
    },
    MetricDef {
        key: "concave_path_deviation_max_m",
        label: "path deviation max, concave corners",
        unit: "mm",
        scale: 1000.0,
        robots: "followers",
        definition: "Largest path deviation within a corner zone whose vertex is concave as seen from the follower.",
    },
    MetricDef {
        key: "contacts",
        label: "contacts",
        unit: "",
        scale: 1.0,
        robots: "every robot",
        definition: "Contact events over the run (a blocked move).",
    },
    MetricDef {
        key: "convex_avoidance_fraction",
        label: "avoidance near convex corners",
        unit: "%",
        scale: 100.0,
        robots: "followers",
        definition: "Fraction of the steps in convex-corner zones spent avoiding (0 without such steps).",
    },
    MetricDef {
        key: "convex_path_deviation_max_m",
        label: "path deviation max, convex corners",
        unit: "mm",
        scale: 1000.0,
        robots: "followers",
        definition: "Largest path deviation within a corner zone whose vertex is convex as seen from the follower.",
    },
    MetricDef {
        key: "laps",
        label: "laps",
        unit: "",
        scale: 1.0,
        robots: "wall followers and followers",
        definition: "Net progress round the contour nearest the start (a face boundary of the walls' arrangement) over its length.",
    },
    MetricDef {
        key: "min_clearance_m",
        label: "min clearance",
        unit: "mm",
        scale: 1000.0,
        robots: "every robot",
        definition: "Smallest rim clearance to walls or other bodies over the run.",
    },
    MetricDef {
        key: "mirror_lock_fraction",
        label: "mirror lock",
        unit: "%",
        scale: 100.0,
        robots: "followers",
        definition: "Fraction of all steps in which the detection steered toward was a reflected copy.",
    },
    MetricDef {
        key: "path_deviation_max_m",
        label: "path deviation max",
        unit: "mm",
        scale: 1000.0,
        robots: "followers",
        definition: "Largest distance from the follower's centre to its target's trail (last metre).",
    },
    MetricDef {
        key: "path_deviation_rms_m",
        label: "path deviation RMS",
        unit: "mm",
        scale: 1000.0,
        robots: "followers",
        definition: "RMS distance from the follower's centre to its target's trail (last metre).",
    },
    MetricDef {
        key: "spacing_error_rms_m",
        label: "spacing error RMS",
        unit: "mm",
        scale: 1000.0,
        robots: "followers",
        definition: "RMS of the centre-to-centre distance to the target minus `D`.",
    },
    MetricDef {
        key: "straight_avoidance_fraction",
        label: "avoidance on straights",
        unit: "%",
        scale: 100.0,
        robots: "followers",
        definition: "Fraction of the steps on straight stretches spent avoiding (0 without such steps).",
    },
    MetricDef {
        key: "straight_path_deviation_max_m",
        label: "path deviation max, straights",
        unit: "mm",
        scale: 1000.0,
        robots: "followers",
        definition: "Largest path deviation on straight stretches (outside every corner zone).",
    },
    MetricDef {
        key: "straight_path_deviation_rms_m",
        label: "path deviation RMS, straights",
        unit: "mm",
        scale: 1000.0,
        robots: "followers",
        definition: "RMS path deviation on straight stretches (outside every corner zone).",
    },
    MetricDef {
        key: "straight_wall_distance_error_max_m",
        label: "wall distance error max, straights",
        unit: "mm",
        scale: 1000.0,
        robots: "wall followers",
        definition: "Largest wall distance error more than `R + 3b` from every corner vertex.",
    },
    MetricDef {
        key: "straight_wall_distance_error_rms_m",
        label: "wall distance error RMS, straights",
        unit: "mm",
        scale: 1000.0,
        robots: "wall followers",
        definition: "RMS wall distance error more than `R + 3b` from every corner vertex.",
    },
    MetricDef {
        key: "target_lost_fraction",
        label: "target lost",
        unit: "%",
        scale: 100.0,
        robots: "followers",
        definition: "Fraction of all steps spent in `Mode::TargetLost`.",
    },
    MetricDef {
        key: "turn_reversals_per_m",
        label: "turn reversals",
        unit: "/m",
        scale: 1.0,
        robots: "followers",
        definition: "Sign changes of the turn rate over 0.25 s windows (dead band 0.1 rad/s), per metre travelled.",
    },
    MetricDef {
        key: "wall_distance_error_max_m",
        label: "wall distance error max",
        unit: "mm",
        scale: 1000.0,
        robots: "wall followers",
        definition: "Largest `|e|`, `e` = rim clearance to the walls minus `R`.",
    },
    MetricDef {
        key: "wall_distance_error_rms_m",
        label: "wall distance error RMS",
        unit: "mm",
        scale: 1000.0,
        robots: "wall followers",
        definition: "RMS of `e` = rim clearance to the walls minus `R`.",
    },
    MetricDef {
        key: "zigzag_rms_m",
        label: "zigzag RMS",
        unit: "mm",
        scale: 1000.0,
        robots: "wall followers and followers",
        definition: "RMS of the signed lateral deviation on straights, band-limited to wavelengths of a few cm to 40 cm of travel ([`zigzag_rms`]): a follower's to its target's trail, a wall follower's own wall distance error.",
    },
];

/// The definition of metric `key`.
///
/// # Panics
/// If `key` is not in [`METRICS`] (a programming error: the reports name metrics
/// by constant keys, and a unit test checks them).
pub fn metric(key: &str) -> &'static MetricDef {
    METRICS.iter().find(|m| m.key == key).unwrap_or_else(|| panic!("no metric {key:?}"))
}

/// A robot's metrics, summary.json's `robots.<name>` object. Which fields a robot
/// has depends on how it is measured ([`Role`]); absent ones are left out of the
/// file. Fields are in alphabetical order, summary.json's key order.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RobotMetrics {
    /// Fraction of all steps spent in `Mode::Avoiding`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub avoidance_fraction: Option<f64>,
    /// Largest path deviation within a corner zone whose vertex is concave as seen from the follower.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub concave_path_deviation_max_m: Option<f64>,
    /// Contact events over the run (a blocked move).
    pub contacts: u64,
    /// The controller's kind (`wall_follow`, `track`, ...).
    pub controller: String,
    /// Fraction of the steps in convex-corner zones spent avoiding (0 without such steps).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub convex_avoidance_fraction: Option<f64>,
    /// Largest path deviation within a corner zone whose vertex is convex as seen from the follower.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub convex_path_deviation_max_m: Option<f64>,
    /// Net progress round the contour nearest the start (a face boundary of the walls' arrangement) over its length.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub laps: Option<f64>,
    /// Smallest rim clearance to walls or other bodies over the run.
    pub min_clearance_m: f64,
    /// Fraction of all steps in which the detection steered toward was a reflected copy.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mirror_lock_fraction: Option<f64>,
    /// Largest distance from the follower's centre to its target's trail (last metre).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path_deviation_max_m: Option<f64>,
    /// RMS distance from the follower's centre to its target's trail (last metre).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path_deviation_rms_m: Option<f64>,
    /// RMS of the centre-to-centre distance to the target minus `D`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spacing_error_rms_m: Option<f64>,
    /// Fraction of the steps on straight stretches spent avoiding (0 without such steps).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub straight_avoidance_fraction: Option<f64>,
    /// Largest path deviation on straight stretches (outside every corner zone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub straight_path_deviation_max_m: Option<f64>,
    /// RMS path deviation on straight stretches (outside every corner zone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub straight_path_deviation_rms_m: Option<f64>,
    /// Largest wall distance error more than `R + 3b` from every corner vertex.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub straight_wall_distance_error_max_m: Option<f64>,
    /// RMS wall distance error more than `R + 3b` from every corner vertex.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub straight_wall_distance_error_rms_m: Option<f64>,
    /// Fraction of all steps spent in `Mode::TargetLost`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_lost_fraction: Option<f64>,
    /// Sign changes of the turn rate over 0.25 s windows (dead band 0.1 rad/s), per metre travelled.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn_reversals_per_m: Option<f64>,
    /// Largest `|e|`, `e` = rim clearance to the walls minus `R`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_distance_error_max_m: Option<f64>,
    /// RMS of `e` = rim clearance to the walls minus `R`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_distance_error_rms_m: Option<f64>,
    /// RMS of the signed lateral deviation on straights, band-limited to wavelengths of a few cm to 40 cm of travel ([`zigzag_rms`]): a follower's to its target's trail, a wall follower's own wall distance error.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zigzag_rms_m: Option<f64>,
}

impl RobotMetrics {
    /// The value of metric `key` ([`METRICS`]), if this robot has it.
    pub fn value(&self, key: &str) -> Option<f64> {
        match key {
            "avoidance_fraction" => self.avoidance_fraction,
            "concave_path_deviation_max_m" => self.concave_path_deviation_max_m,
            "contacts" => Some(self.contacts as f64),
            "convex_avoidance_fraction" => self.convex_avoidance_fraction,
            "convex_path_deviation_max_m" => self.convex_path_deviation_max_m,
            "laps" => self.laps,
            "min_clearance_m" => Some(self.min_clearance_m),
            "mirror_lock_fraction" => self.mirror_lock_fraction,
            "path_deviation_max_m" => self.path_deviation_max_m,
            "path_deviation_rms_m" => self.path_deviation_rms_m,
            "spacing_error_rms_m" => self.spacing_error_rms_m,
            "straight_avoidance_fraction" => self.straight_avoidance_fraction,
            "straight_path_deviation_max_m" => self.straight_path_deviation_max_m,
            "straight_path_deviation_rms_m" => self.straight_path_deviation_rms_m,
            "straight_wall_distance_error_max_m" => self.straight_wall_distance_error_max_m,
            "straight_wall_distance_error_rms_m" => self.straight_wall_distance_error_rms_m,
            "target_lost_fraction" => self.target_lost_fraction,
            "turn_reversals_per_m" => self.turn_reversals_per_m,
            "wall_distance_error_max_m" => self.wall_distance_error_max_m,
            "wall_distance_error_rms_m" => self.wall_distance_error_rms_m,
            "zigzag_rms_m" => self.zigzag_rms_m,
            _ => None,
        }
    }
}

/// String stability of a convoy, summary.json's `convoy` object
/// ([`Metrics::convoy`], docs/model.md#convoys-and-string-stability).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConvoyMetrics {
    /// Followers in the run.
    pub followers: u64,
    /// Per follower of a follower, `gamma_i` of path deviation (`None`: infinite).
    pub path_deviation_gains: BTreeMap<String, Option<f64>>,
    /// Per follower of a follower, `gamma_i` of spacing (`None`: infinite).
    pub spacing_gains: BTreeMap<String, Option<f64>>,
    /// Largest `gamma_i` of path deviation (`None`: infinite).
    pub string_gain_path_deviation: Option<f64>,
    /// Largest `gamma_i` of spacing (`None`: infinite).
    pub string_gain_spacing: Option<f64>,
}

/// A corner of the arena: a polyline vertex where the wall turns by more than 5
/// degrees, or the end of an open wall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Corner {
    /// The vertex, m.
    pub at: Vec2,
    /// Previous and next vertices (`None` at an open end).
    pub prev: Option<Vec2>,
    /// Next vertex.
    pub next: Option<Vec2>,
}

impl Corner {
    /// Whether the corner is concave as seen from `p`: `p` lies inside the angle of
    /// less than 180 degrees that the two walls make. Open ends are convex.
    pub fn is_concave_from(&self, p: Vec2) -> bool {
        let (Some(a), Some(c)) = (self.prev, self.next) else { return false };
        let b = self.at;
        let turn = (b - a).cross(c - b);
        let l1 = (b - a).cross(p - a);
        let l2 = (c - b).cross(p - b);
        if turn > 0.0 { l1 > 0.0 && l2 > 0.0 } else { l1 < 0.0 && l2 < 0.0 }
    }
}

/// The corners of the arena (see [`Corner`]).
pub fn corners(walls: &[WallSpec]) -> Vec<Corner> {
    let mut out = Vec::new();
    for w in walls {
        let n = w.points.len();
        for k in 0..n {
            let (prev, next) = if w.closed {
                (Some(w.points[(k + n - 1) % n]), Some(w.points[(k + 1) % n]))
            } else {
                (k.checked_sub(1).map(|j| w.points[j]), w.points.get(k + 1).copied())
            };
            let b = w.points[k];
            let keep = match (prev, next) {
                (Some(a), Some(c)) => {
                    let (u, v) = ((b - a).normalized(), (c - b).normalized());
                    // libm's atan2 (deterministic across machines, docs/model.md)
                    wallfollow_control::math::atan2(u.cross(v), u.dot(v)).abs() > 5f64.to_radians()
                }
                _ => true,
            };
            if keep {
                out.push(Corner { at: b, prev, next });
            }
        }
    }
    out
}

/// Running sums of a signal: RMS and max of its absolute value.
#[derive(Debug, Clone, Copy, Default)]
pub struct Stat {
    sum2: f64,
    n: u64,
    max_abs: f64,
}

impl Stat {
    /// Adds a sample.
    pub fn add(&mut self, x: f64) {
        self.sum2 += x * x;
        self.n += 1;
        self.max_abs = self.max_abs.max(x.abs());
    }
    /// Root mean square (0 without samples).
    pub fn rms(&self) -> f64 {
        if self.n == 0 { 0.0 } else { (self.sum2 / self.n as f64).sqrt() }
    }
    /// Largest absolute sample (0 without samples).
    pub fn max(&self) -> f64 {
        self.max_abs
    }
    /// Number of samples.
    pub fn count(&self) -> u64 {
        self.n
    }
}

#[derive(Debug, Clone)]
struct WallAcc {
    distance_m: f64,
    err: Stat,
    straight: Stat,
    /// The signed wall distance error `e` on straight stretches, as (step, arc
    /// length travelled m, `e` m), `e` positive when farther from the wall than `R`:
    /// the series of the wall follower's own zigzag, `zigzag_rms_m` ([`zigzag_rms`],
    /// the same band as a follower's; docs/model.md#metrics). That zigzag is the
    /// floor a smooth follower's zigzag cannot go below: a follower is measured
    /// against its leader's trail, and it cannot see millimetre wiggles through
    /// range & bearing noise to copy them, so driving smoothly leaves the leader's
    /// wiggle in its score. Streamed ([`Zigzag`]): its memory is the long window
    /// (about 200 resampled values), whatever the run's length.
    straight_series: Zigzag,
    /// Distance the centre travelled, m, and where it was at the last step.
    travelled: f64,
    last_pos: Option<Vec2>,
}

#[derive(Debug, Clone, Default)]
struct FollowAcc {
    spacing: Stat,
    deviation: Stat,
    straight_dev: Stat,
    concave_max: f64,
    convex_max: f64,
    steps: u64,
    mirror_steps: u64,
    avoid_steps: u64,
    /// steps and avoidance steps near convex corners, and on straight stretches
    convex_steps: u64,
    convex_avoid_steps: u64,
    straight_steps: u64,
    straight_avoid_steps: u64,
    lost_steps: u64,
    /// signed path deviation on straight stretches, as (step, arc length travelled
    /// m, deviation m), streamed into the zigzag ([`Zigzag`], [`zigzag_rms`])
    straight_series: Zigzag,
    last_turn_sign: i8,
    reversals: u64,
    /// heading change accumulated in the current turn-rate window, rad, and its steps
    turn_acc: f64,
    turn_steps: u64,
    last_theta: Option<f64>,
    /// corner zone radius for this follower, m
    zone_m: f64,
    travelled: f64,
    /// integrals over arc length of the squared path deviation and spacing error, m^3
    dev_l2: f64,
    spacing_l2: f64,
    last_pos: Option<Vec2>,
}

/// A robot's accumulated metrics.
#[derive(Debug, Clone)]
struct RobotAcc {
    role: Role,
    min_clearance: f64,
    wall: Option<WallAcc>,
    follow: Option<FollowAcc>,
    /// A wall follower's or follower's progress along the contour nearest its start
    /// (a face boundary of the walls' arrangement, [`contour`]), for its laps.
    lap: Option<LapAcc>,
}

/// Progress along a contour (arc length, m, signed).
#[derive(Debug, Clone)]
struct LapAcc {
    contour: Contour,
    last_s: f64,
    progress: f64,
}

impl LapAcc {
    /// Follows the robot at `p` along the contour.
    /// A position from which no part of the contour is seen (through a wall, which
    /// ground truth never does) leaves the progress unchanged.
    fn advance(&mut self, p: Vec2) {
        if let Some((_, s)) = self.contour.project(p) {
            self.progress += self.contour.delta(self.last_s, s);
            self.last_s = s;
        }
    }

    fn laps(&self) -> f64 {
        if self.contour.loop_len() > 0.0 { self.progress.abs() / self.contour.loop_len() } else { 0.0 }
    }
}

/// All metrics of a run.
#[derive(Debug, Clone)]
pub struct Metrics {
    robots: Vec<RobotAcc>,
    corners: Vec<Corner>,
    /// Every wall segment, for the wall distance.
    segments: Vec<Vec<Segment>>,
    /// Leaders' trajectories (for path deviation), one per robot that is a target.
    trails: Vec<Vec<Vec2>>,
    body_length: Vec<f64>,
    dt: f64,
    step: u64,
}

/// A follower is "at a corner" within this distance of where the chain's wall
/// follower turns (issue #3 defines the concave-corner deviation within 15 cm of
/// a concave corner), m. That turning
/// point is the leader's set-point distance (`R` + body radius) from the vertex, so
/// the zone is a disc of radius `CORNER_ZONE_M + R + body radius` around the vertex.
pub const CORNER_ZONE_M: f64 = 0.15;
/// Window over which a follower's turn rate is measured for turn reversals, s.
pub const TURN_WINDOW_S: f64 = 0.25;
/// Turn rates smaller than this count as straight (no sign), rad/s.
pub const TURN_DEAD_BAND_RAD_S: f64 = 0.1;

/// Smallest move that extends a trail, m.
const TRAIL_STEP_M: f64 = 0.002;
/// Path deviation is measured to the leader's trajectory over its last metre.
pub const TRAIL_WINDOW_M: f64 = 1.0;
/// Length of the straight line prepended to a leader's trail, m.
const TRAIL_BACK_M: f64 = 1.0;

/// The last [`TRAIL_WINDOW_M`] of a trail (points are about [`TRAIL_STEP_M`] apart).
fn recent(trail: &[Vec2]) -> &[Vec2] {
    &trail[trail.len().saturating_sub(recent_len())..]
}

/// Points of [`recent`]: [`TRAIL_WINDOW_M`] / [`TRAIL_STEP_M`] + 2.
fn recent_len() -> usize {
    (TRAIL_WINDOW_M / TRAIL_STEP_M) as usize + 2
}

impl Metrics {
    /// Metrics for the robots of `world` with the given roles (same order).
    pub fn new(world: &WorldSpec, roles: &[Role]) -> Self {
        let corners = corners(&world.walls);
        let contours = contours(&world.walls);
        let segments: Vec<Vec<Segment>> = world.walls.iter().map(wall_segments).collect();
        let robots = world
            .robots
            .iter()
            .zip(roles)
            .enumerate()
            .map(|(i, (r, role))| {
                let wall = match role {
                    Role::WallFollower { distance_m } if !segments.is_empty() => Some(WallAcc {
                        distance_m: *distance_m,
                        err: Stat::default(),
                        straight: Stat::default(),
                        straight_series: Zigzag::default(),
                        travelled: 0.0,
                        last_pos: None,
                    }),
                    _ => None,
                };
                let follow = matches!(role, Role::Follower { .. }).then(|| FollowAcc {
                    zone_m: CORNER_ZONE_M + chain_offset(world, roles, i),
                    ..Default::default()
                });
                let p = r.pose.position();
                let lap = matches!(role, Role::WallFollower { .. } | Role::Follower { .. })
                    .then(|| contour::nearest(&contours, p))
                    .flatten()
                    .and_then(|c| {
                        let (_, s) = c.project(p)?;
                        Some(LapAcc { contour: c.clone(), last_s: s, progress: 0.0 })
                    });
                RobotAcc { role: *role, min_clearance: f64::INFINITY, wall, follow, lap }
            })
            .collect();
        let mut trails = vec![Vec::new(); world.robots.len()];
        for (i, r) in world.robots.iter().enumerate() {
            // the leader's path extends back along its initial heading, where its
            // followers start
            let back = wallfollow_sim::Vec2::from_angle(r.pose.theta) * TRAIL_BACK_M;
            trails[i].push(r.pose.position() - back);
            trails[i].push(r.pose.position());
        }
        Metrics {
            robots,
            corners,
            segments,
            trails,
            body_length: world.robots.iter().map(|r| 2.0 * r.body.radius_m).collect(),
            dt: world.dt_s,
            step: 0,
        }
    }

    /// Whether `p` is more than `margin` from every corner vertex.
    fn straight(&self, p: Vec2, margin: f64) -> bool {
        self.corners.iter().all(|c| (c.at - p).norm() > margin)
    }

    /// Distance from `p` to the nearest wall, m.
    fn wall_distance(&self, p: Vec2) -> f64 {
        self.segments
            .iter()
            .map(|w| w.iter().map(|s| (s.closest_point(p).0 - p).norm()).fold(f64::INFINITY, f64::min))
            .fold(f64::INFINITY, f64::min)
    }

    /// Reads the state after a step.
    pub fn observe(&mut self, sim: &Simulation) {
        self.step += 1;
        let turn_window = (TURN_WINDOW_S / self.dt).round().max(1.0) as u64;
        let states = sim.states();
        // extend trails
        for (i, st) in states.iter().enumerate() {
            let p = st.pose.position();
            let trail = &mut self.trails[i];
            if trail.last().is_none_or(|q| (*q - p).norm() >= TRAIL_STEP_M) {
                trail.push(p);
                // only the last `recent` points are ever read: keep at most twice
                // as many, so a trail's memory does not grow with the run
                let keep = recent_len();
                if trail.len() >= 2 * keep {
                    trail.drain(..trail.len() - keep);
                }
            }
        }
        for i in 0..self.robots.len() {
            let st = &states[i];
            let p = st.pose.position();
            let radius = sim.robots()[i].body.radius_m;
            let body_len = self.body_length[i];
            let role = self.robots[i].role;
            self.robots[i].min_clearance = self.robots[i].min_clearance.min(st.clearance_m);
            if let Some(lap) = self.robots[i].lap.as_mut() {
                lap.advance(p);
            }
            match role {
                Role::WallFollower { .. } => {
                    let wd = self.wall_distance(p);
                    let straight = {
                        let acc = self.robots[i].wall.as_ref();
                        let margin = acc.map_or(0.0, |a| a.distance_m) + radius + body_len;
                        self.straight(p, margin)
                    };
                    let step = self.step;
                    if let Some(acc) = self.robots[i].wall.as_mut() {
                        if let Some(q) = acc.last_pos {
                            acc.travelled += (p - q).norm();
                        }
                        acc.last_pos = Some(p);
                        let e = wd - radius - acc.distance_m;
                        acc.err.add(e);
                        if straight {
                            acc.straight.add(e);
                            // signed: positive when farther from the wall than R
                            acc.straight_series.push(step, acc.travelled, e);
                        }
                    }
                }
                Role::Follower { target, distance_m } => {
                    let tp = states[target].pose.position();
                    let trail = recent(&self.trails[target]);
                    let dev = polyline_distance(trail, p);
                    let zone = self.robots[i].follow.as_ref().map_or(CORNER_ZONE_M, |f| f.zone_m);
                    let near = |concave: bool| {
                        self.corners
                            .iter()
                            .any(|c| (c.at - p).norm() <= zone && c.is_concave_from(p) == concave)
                    };
                    let (near_concave, near_convex) = (near(true), near(false));
                    let straight = self.straight(p, zone);
                    let det = sim.detections(i);
                    let st_dec = st.decision;
                    let step = self.step;
                    let f = self.robots[i].follow.as_mut().expect("follower accumulator");
                    f.steps += 1;
                    f.spacing.add((tp - p).norm() - distance_m);
                    f.deviation.add(dev);
                    if near_concave {
                        f.concave_max = f.concave_max.max(dev);
                    }
                    if near_convex {
                        f.convex_max = f.convex_max.max(dev);
                    }
                    let ds = f.last_pos.map_or(0.0, |q| (p - q).norm());
                    if straight {
                        f.straight_dev.add(dev);
                        // signed deviation: positive to the left of the leader's path,
                        // at the arc length travelled after this step
                        let s = f.travelled + ds;
                        f.straight_series.push(step, s, signed_polyline_distance(trail, p));
                    }
                    let avoiding = st_dec.mode == Mode::Avoiding;
                    if near_convex {
                        f.convex_steps += 1;
                        f.convex_avoid_steps += u64::from(avoiding);
                    }
                    if straight {
                        f.straight_steps += 1;
                        f.straight_avoid_steps += u64::from(avoiding);
                    }
                    match st_dec.mode {
                        Mode::Avoiding => f.avoid_steps += 1,
                        Mode::TargetLost => f.lost_steps += 1,
                        _ => {}
                    }
                    if let Some(k) = st_dec.steered_to
                        && det.get(k).is_some_and(|d| d.provenance.is_reflection())
                    {
                        f.mirror_steps += 1;
                    }
                    // turn reversals per metre: sign changes of the turn rate measured
                    // over TURN_WINDOW_S windows (a dead band ignores near-straight driving)
                    if let Some(th) = f.last_theta {
                        f.turn_acc += wallfollow_control::math::wrap_angle(st.pose.theta - th);
                        f.turn_steps += 1;
                    }
                    f.last_theta = Some(st.pose.theta);
                    if f.turn_steps >= turn_window {
                        let rate = f.turn_acc / (f.turn_steps as f64 * self.dt);
                        f.turn_acc = 0.0;
                        f.turn_steps = 0;
                        let sign = if rate > TURN_DEAD_BAND_RAD_S {
                            1
                        } else if rate < -TURN_DEAD_BAND_RAD_S {
                            -1
                        } else {
                            0
                        };
                        if sign != 0 {
                            if f.last_turn_sign != 0 && sign != f.last_turn_sign {
                                f.reversals += 1;
                            }
                            f.last_turn_sign = sign;
                        }
                    }
                    if f.last_pos.is_some() {
                        f.travelled += ds;
                        let e_s = (tp - p).norm() - distance_m;
                        f.dev_l2 += dev * dev * ds;
                        f.spacing_l2 += e_s * e_s * ds;
                    }
                    f.last_pos = Some(p);
                }
                Role::Other => {}
            }
        }
    }

    /// String stability of a convoy (modeling.md): for each follower whose target is
    /// itself a follower, `gamma_i = ||e_i||_2 / ||e_{i-1}||_2` over arc length, for
    /// path deviation and for spacing: the largest of each and the per-follower gains.
    /// `None` when no follower follows a follower.
    pub fn convoy(&self, sim: &Simulation) -> Option<ConvoyMetrics> {
        let mut g_dev: Vec<(String, f64)> = Vec::new();
        let mut g_spc: Vec<(String, f64)> = Vec::new();
        for (i, acc) in self.robots.iter().enumerate() {
            let (Role::Follower { target, .. }, Some(f)) = (acc.role, &acc.follow) else { continue };
            let Some(prev) = self.robots.get(target).and_then(|r| r.follow.as_ref()) else { continue };
            let ratio = |a: f64, b: f64| if b > 0.0 { (a / b).sqrt() } else { f64::INFINITY };
            let name = sim.robots()[i].name.clone();
            g_dev.push((name.clone(), ratio(f.dev_l2, prev.dev_l2)));
            g_spc.push((name, ratio(f.spacing_l2, prev.spacing_l2)));
        }
        if g_dev.is_empty() {
            return None;
        }
        let max = |v: &[(String, f64)]| gain(v.iter().map(|x| x.1).fold(f64::NEG_INFINITY, f64::max));
        let per = |v: &[(String, f64)]| v.iter().map(|(n, g)| (n.clone(), gain(*g))).collect();
        Some(ConvoyMetrics {
            followers: self.robots.iter().filter(|r| r.follow.is_some()).count() as u64,
            path_deviation_gains: per(&g_dev),
            spacing_gains: per(&g_spc),
            string_gain_path_deviation: max(&g_dev),
            string_gain_spacing: max(&g_spc),
        })
    }

    /// The per-robot metrics, by robot name (`controller` left empty: the run fills
    /// it in).
    pub fn finish(&self, sim: &Simulation) -> BTreeMap<String, RobotMetrics> {
        let mut out = BTreeMap::new();
        for (i, acc) in self.robots.iter().enumerate() {
            let st = &sim.states()[i];
            let mut m = RobotMetrics {
                contacts: st.contacts,
                min_clearance_m: acc.min_clearance.min(st.clearance_m),
                ..RobotMetrics::default()
            };
            if let Some(w) = &acc.wall {
                m.wall_distance_error_rms_m = Some(w.err.rms());
                m.wall_distance_error_max_m = Some(w.err.max());
                m.straight_wall_distance_error_rms_m = Some(w.straight.rms());
                m.straight_wall_distance_error_max_m = Some(w.straight.max());
                // its own zigzag, m: what a follower driving straight scores
                m.zigzag_rms_m = Some(w.straight_series.rms());
            }
            m.laps = acc.lap.as_ref().map(LapAcc::laps);
            if let Some(f) = &acc.follow {
                let steps = f.steps.max(1) as f64;
                let frac = |a: u64, n: u64| if n == 0 { 0.0 } else { a as f64 / n as f64 };
                m.spacing_error_rms_m = Some(f.spacing.rms());
                m.path_deviation_rms_m = Some(f.deviation.rms());
                m.path_deviation_max_m = Some(f.deviation.max());
                m.straight_path_deviation_rms_m = Some(f.straight_dev.rms());
                m.straight_path_deviation_max_m = Some(f.straight_dev.max());
                m.concave_path_deviation_max_m = Some(f.concave_max);
                m.convex_path_deviation_max_m = Some(f.convex_max);
                m.zigzag_rms_m = Some(f.straight_series.rms());
                let per_m = if f.travelled > 0.0 { f.reversals as f64 / f.travelled } else { 0.0 };
                m.turn_reversals_per_m = Some(per_m);
                m.mirror_lock_fraction = Some(f.mirror_steps as f64 / steps);
                m.avoidance_fraction = Some(f.avoid_steps as f64 / steps);
                m.convex_avoidance_fraction = Some(frac(f.convex_avoid_steps, f.convex_steps));
                m.straight_avoidance_fraction = Some(frac(f.straight_avoid_steps, f.straight_steps));
                m.target_lost_fraction = Some(f.lost_steps as f64 / steps);
            }
            out.insert(sim.robots()[i].name.clone(), m);
        }
        out
    }
}

/// A string gain as summary.json holds it: `None` (null) when the follower ahead
/// never moved and the ratio is infinite.
fn gain(g: f64) -> Option<f64> {
    g.is_finite().then_some(g)
}

/// The segments of a wall (with the closing one of a closed wall).
fn wall_segments(w: &WallSpec) -> Vec<Segment> {
    let mut pts = w.points.clone();
    if w.closed {
        pts.push(w.points[0]);
    }
    pts.windows(2).map(|p| Segment::new(p[0], p[1])).collect()
}

/// Centre distance from the walls at which the wall follower leading `i`'s chain
/// drives (`R` + body radius), m; 0 when the chain has no wall follower.
fn chain_offset(world: &WorldSpec, roles: &[Role], i: usize) -> f64 {
    let mut j = i;
    for _ in 0..roles.len() {
        match roles[j] {
            Role::Follower { target, .. } if target < roles.len() => j = target,
            Role::WallFollower { distance_m } => return distance_m + world.robots[j].body.radius_m,
            _ => return 0.0,
        }
    }
    0.0
}

/// Longest wavelength of lateral motion the zigzag keeps, m of travel: the window
/// of the moving average it subtracts. Section 4.3's wave, a follower swinging
/// between its target and a mirror target across the wall and back, has
/// wavelengths of some 10-30 cm of travel at the paper's speed and distances
/// (Fig. 5); 40 cm keeps it and drops drifts along a straight wall
/// (docs/model.md#metrics).
pub const ZIGZAG_LONG_M: f64 = 0.40;
/// Window of the moving average that smooths the zigzag's signal first, m of travel:
/// wiggles shorter than a few cm (a 2.6 mm step's noise, not a wave) are dropped.
pub const ZIGZAG_SHORT_M: f64 = 0.02;
/// Spacing at which the zigzag's signal is resampled along the robot's path, m.
pub const ZIGZAG_STEP_M: f64 = 0.002;

/// The zigzag of a lateral signal `(step, arc length m, value m)` sampled on
/// straight stretches (docs/model.md#metrics): within each run of consecutive steps
/// the signal is resampled every [`ZIGZAG_STEP_M`] of the robot's own travel
/// (linear interpolation; a robot turning on the spot adds nothing), smoothed by a
/// centred moving average over `2 round(ZIGZAG_SHORT_M / (2 step)) + 1` samples (2.2
/// cm), and its centred moving average over `2 round(ZIGZAG_LONG_M / (2 step)) + 1`
/// samples (40.2 cm) is subtracted: a band of wavelengths from a few cm to about
/// 40 cm of travel (gain 0.87-1.2 from 10 to 40 cm, 0.7 at 5 cm and 50 cm, 0.25 at
/// 1 m), the same at any speed or time step. RMS of the result over all runs, without the
/// half long window at each end of a run (runs shorter than the long window add
/// nothing); 0 without samples.
pub fn zigzag_rms(series: &[(u64, f64, f64)]) -> f64 {
    let mut z = Zigzag::default();
    for &(step, s, v) in series {
        z.push(step, s, v);
    }
    z.rms()
}

/// [`zigzag_rms`] streamed: samples go in one at a time ([`Zigzag::push`]) and only
/// the current run's last `2 round(ZIGZAG_LONG_M / (2 ZIGZAG_STEP_M)) + 2` prefix
/// sums of the resampled signal are kept (202 numbers, 1.6 KB), so its memory does
/// not grow with the run. It does the same arithmetic in the same order as the
/// whole-series computation, so the result is identical to the last bit.
#[derive(Debug, Clone, Default)]
pub struct Zigzag {
    /// Step of the last sample, `None` before the first.
    last_step: Option<u64>,
    /// The current run: arc length of its first sample, m; arc length and value of
    /// its last sample that advanced.
    s0: f64,
    s_prev: f64,
    v_prev: f64,
    /// Resampled values of the current run so far.
    len: usize,
    /// Prefix sums of the resampled values: `prefix[i]` is the sum of the first `i`,
    /// for `i` from `first`.
    prefix: std::collections::VecDeque<f64>,
    first: usize,
    stat: Stat,
}

impl Zigzag {
    /// Adds the sample `(step, arc length m, value m)`; a step that does not follow
    /// the previous sample's starts a new run.
    pub fn push(&mut self, step: u64, s: f64, v: f64) {
        let consecutive = self.last_step.is_some_and(|l| l.checked_add(1) == Some(step));
        self.last_step = Some(step);
        if !consecutive {
            (self.s0, self.s_prev, self.v_prev) = (s, s, v);
            self.len = 0;
            self.first = 0;
            self.prefix.clear();
            self.prefix.push_back(0.0);
            self.sample(v);
            return;
        }
        // resampled every ZIGZAG_STEP_M of travel (linear interpolation; samples that
        // do not advance are skipped)
        if s <= self.s_prev {
            return;
        }
        loop {
            let target = self.s0 + self.len as f64 * ZIGZAG_STEP_M;
            if target > s {
                break;
            }
            let x = self.v_prev + (v - self.v_prev) * (target - self.s_prev) / (s - self.s_prev);
            self.sample(x);
        }
        (self.s_prev, self.v_prev) = (s, v);
    }

    /// One resampled value of the current run: once the long window around a value
    /// is complete, its band-passed value goes into the RMS.
    fn sample(&mut self, x: f64) {
        let half_long = (ZIGZAG_LONG_M / (2.0 * ZIGZAG_STEP_M)).round() as usize;
        let half_short = (ZIGZAG_SHORT_M / (2.0 * ZIGZAG_STEP_M)).round() as usize;
        let last = self.prefix.back().copied().unwrap_or(0.0);
        self.prefix.push_back(last + x);
        self.len += 1;
        let g = self.len - 1;
        if g >= 2 * half_long {
            let k = g - half_long;
            let p = |i: usize| self.prefix[i - self.first];
            let mean = |k: usize, h: usize| (p(k + h + 1) - p(k - h)) / (2 * h + 1) as f64;
            let v = mean(k, half_short) - mean(k, half_long);
            self.stat.add(v);
        }
        // the next value needs prefix sums from index g + 1 - 2 half_long on
        while self.prefix.len() > 2 * half_long + 2 {
            self.prefix.pop_front();
            self.first += 1;
        }
    }

    /// The zigzag so far, m (0 without samples).
    pub fn rms(&self) -> f64 {
        self.stat.rms()
    }
}

/// The whole-series computation [`Zigzag`] streams, kept to check it against.
#[cfg(test)]
fn zigzag_rms_whole(series: &[(u64, f64, f64)]) -> f64 {
    let half_long = (ZIGZAG_LONG_M / (2.0 * ZIGZAG_STEP_M)).round() as usize;
    let half_short = (ZIGZAG_SHORT_M / (2.0 * ZIGZAG_STEP_M)).round() as usize;
    let mut stat = Stat::default();
    let mut start = 0;
    while start < series.len() {
        let mut end = start + 1;
        while end < series.len() && series[end].0 == series[end - 1].0 + 1 {
            end += 1;
        }
        let grid = resample(&series[start..end], ZIGZAG_STEP_M);
        if grid.len() > 2 * half_long {
            let mut prefix = Vec::with_capacity(grid.len() + 1);
            prefix.push(0.0);
            for v in &grid {
                prefix.push(prefix[prefix.len() - 1] + v);
            }
            let mean = |k: usize, h: usize| (prefix[k + h + 1] - prefix[k - h]) / (2 * h + 1) as f64;
            for k in half_long..grid.len() - half_long {
                stat.add(mean(k, half_short) - mean(k, half_long));
            }
        }
        start = end;
    }
    stat.rms()
}

/// Values of `(step, arc length, value)` samples at arc lengths `s_0 + k step`
/// (linear interpolation between samples; samples that do not advance are skipped).
#[cfg(test)]
fn resample(run: &[(u64, f64, f64)], step: f64) -> Vec<f64> {
    let Some(&(_, s0, v0)) = run.first() else { return Vec::new() };
    let mut out = vec![v0];
    let (mut s_prev, mut v_prev) = (s0, v0);
    for &(_, s, v) in &run[1..] {
        if s <= s_prev {
            continue;
        }
        loop {
            let target = s0 + out.len() as f64 * step;
            if target > s {
                break;
            }
            out.push(v_prev + (v - v_prev) * (target - s_prev) / (s - s_prev));
        }
        (s_prev, v_prev) = (s, v);
    }
    out
}

/// Distance from `p` to a polyline, m (infinity for an empty one).
pub fn polyline_distance(line: &[Vec2], p: Vec2) -> f64 {
    signed_polyline_distance(line, p).abs()
}

/// Distance from `p` to a polyline, positive when `p` lies to the left of it.
pub fn signed_polyline_distance(line: &[Vec2], p: Vec2) -> f64 {
    match line.len() {
        0 => f64::INFINITY,
        1 => (line[0] - p).norm(),
        _ => {
            let mut best = (f64::INFINITY, 1.0);
            for w in line.windows(2) {
                let seg = wallfollow_sim::Segment::new(w[0], w[1]);
                let (c, _) = seg.closest_point(p);
                let d = (c - p).norm();
                if d < best.0 {
                    let side = (w[1] - w[0]).cross(p - w[0]);
                    best = (d, if side >= 0.0 { 1.0 } else { -1.0 });
                }
            }
            best.0 * best.1
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corners_of_a_notched_room() {
        let w = WallSpec {
            points: [
                [0.0, 0.0],
                [1.2, 0.0],
                [1.2, 0.9],
                [0.8, 0.9],
                [0.8, 0.55],
                [0.4, 0.55],
                [0.4, 0.9],
                [0.0, 0.9],
            ]
            .iter()
            .map(|p| Vec2::new(p[0], p[1]))
            .collect(),
            closed: true,
        };
        let c = corners(&[w]);
        assert_eq!(c.len(), 8);
        // seen from inside the room: room corners and notch mouth concave, notch floor convex
        assert!(c[0].is_concave_from(Vec2::new(0.1, 0.1)));
        assert!(c[3].is_concave_from(Vec2::new(0.9, 0.8)));
        assert!(!c[4].is_concave_from(Vec2::new(0.9, 0.45)));
        assert!(!c[5].is_concave_from(Vec2::new(0.3, 0.45)));
    }

    /// `f(s)` sampled every 2.6 mm of travel (the paper's 8 cm/s at 32 ms) over `len` m,
    /// one straight run.
    fn along(len: f64, f: impl Fn(f64) -> f64) -> Vec<(u64, f64, f64)> {
        (0..=(len / 0.0026) as u64).map(|k| (k, k as f64 * 0.0026, f(k as f64 * 0.0026))).collect()
    }

    /// The streamed zigzag equals the whole-series one to the last bit, on runs
    /// with gaps, repeated arc lengths and noise.
    #[test]
    fn streamed_zigzag_is_bit_identical_to_the_whole_series() {
        let mut series = Vec::new();
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut step, mut s) = (0u64, 0.0);
        for _ in 0..20_000 {
            step += if rnd() < 0.002 { 2 + (rnd() * 5.0) as u64 } else { 1 };
            s += if rnd() < 0.05 { 0.0 } else { rnd() * 0.006 };
            series.push((step, s, 0.01 * (s * 40.0).sin() + 0.002 * (rnd() - 0.5)));
        }
        for n in [0, 1, 150, 201, 202, 203, 500, 5_000, 20_000] {
            let a = zigzag_rms(&series[..n]);
            let b = zigzag_rms_whole(&series[..n]);
            assert_eq!(a.to_bits(), b.to_bits(), "{n}: {a} vs {b}");
        }
        assert!(zigzag_rms(&series) > 0.0);
    }

    #[test]
    fn zigzag_keeps_waves_of_a_few_cm_to_40_cm_and_drops_the_rest() {
        use std::f64::consts::TAU;
        let wave = |lambda: f64| move |s: f64| 0.01 * (TAU * s / lambda).sin();
        // a drift and a slow swing along the wall: not a zigzag
        assert!(zigzag_rms(&along(1.0, |s| 0.02 * s - 0.005)) < 1e-9);
        assert!(zigzag_rms(&along(1.0, wave(2.0))) < 0.15 * 0.01 / 2f64.sqrt());
        // the paper's wave, 10-20 cm: kept (a 1 cm amplitude is 7.1 mm RMS)
        for lambda in [0.1, 0.15, 0.2, 0.3, 0.4] {
            let gain = zigzag_rms(&along(1.2, wave(lambda))) / (0.01 / 2f64.sqrt());
            assert!((0.8..1.3).contains(&gain), "{lambda} m: gain {gain}");
        }
        // a wiggle of 1 cm: mostly dropped
        assert!(zigzag_rms(&along(1.0, wave(0.01))) < 0.15 * 0.01 / 2f64.sqrt());
        // the same wave at another speed (samples 1 mm apart): the same zigzag
        let slow: Vec<(u64, f64, f64)> =
            (0..=1200).map(|k| (k, k as f64 * 0.001, wave(0.15)(k as f64 * 0.001))).collect();
        let fast = zigzag_rms(&along(1.2, wave(0.15)));
        assert!((zigzag_rms(&slow) - fast).abs() < 0.03 * fast);
        // a run shorter than the long window, or a gap in the steps, adds nothing
        assert_eq!(zigzag_rms(&along(0.35, wave(0.15))), 0.0);
        let mut split = along(0.6, wave(0.15));
        for x in &mut split[115..] {
            x.0 += 1;
        }
        assert_eq!(zigzag_rms(&split), 0.0);
    }

    /// paper-fig5 as shipped (120 s: the zigzag needs straight stretches longer than
    /// its 40 cm window, and 10 s hold one) with seed 7 and `overrides`: (leader's,
    /// follower's) `zigzag_rms_m`, m.
    fn fig5_zigzags(overrides: &[(&str, &str)]) -> (f64, f64) {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-fig5.toml");
        let o: Vec<crate::scenario::Override> = overrides
            .iter()
            .map(|&(p, v)| crate::scenario::Override { path: p.into(), value: v.into() })
            .collect();
        let s = crate::scenario::load(&path, &o, Some(7)).expect("paper-fig5 loads");
        let r = crate::run::simulate(&s, 1).expect("paper-fig5 runs");
        let z = |robot: &str| {
            r.metric(robot, "zigzag_rms_m").unwrap_or_else(|| panic!("{robot}: no zigzag_rms_m"))
        };
        (z("leader"), z("follower"))
    }

    #[test]
    fn wall_follower_zigzag_comes_from_its_noisy_wall_estimates() {
        let (leader, follower) = fig5_zigzags(&[]);
        assert!(leader.is_finite() && leader > 0.0, "leader's zigzag {leader}");
        assert!(follower.is_finite() && follower > 0.0, "follower's zigzag {follower}");
        // without noise or losses on its own wall returns the leader wiggles less
        let (quiet, _) = fig5_zigzags(&[
            ("media.rab.own_range_sigma", "0"),
            ("media.rab.bearing_noise_deg", "0"),
            ("media.rab.loss_probability", "0"),
        ]);
        assert!(quiet < 0.6 * leader, "leader's zigzag {quiet} m noise-free vs {leader} m");
    }

    #[test]
    fn every_metric_is_defined_once_and_read_by_its_key() {
        // a robot with every field: its summary.json keys are METRICS' keys (and
        // `controller`), in the table's order
        let full = RobotMetrics {
            avoidance_fraction: Some(0.0),
            concave_path_deviation_max_m: Some(1.0),
            contacts: 2,
            controller: "track".into(),
            convex_avoidance_fraction: Some(3.0),
            convex_path_deviation_max_m: Some(4.0),
            laps: Some(5.0),
            min_clearance_m: 6.0,
            mirror_lock_fraction: Some(7.0),
            path_deviation_max_m: Some(8.0),
            path_deviation_rms_m: Some(9.0),
            spacing_error_rms_m: Some(10.0),
            straight_avoidance_fraction: Some(11.0),
            straight_path_deviation_max_m: Some(12.0),
            straight_path_deviation_rms_m: Some(13.0),
            straight_wall_distance_error_max_m: Some(14.0),
            straight_wall_distance_error_rms_m: Some(15.0),
            target_lost_fraction: Some(16.0),
            turn_reversals_per_m: Some(17.0),
            wall_distance_error_max_m: Some(18.0),
            wall_distance_error_rms_m: Some(19.0),
            zigzag_rms_m: Some(20.0),
        };
        let json = serde_json::to_value(&full).unwrap();
        let keys: Vec<&str> = json.as_object().unwrap().keys().map(String::as_str).collect();
        let mut defined: Vec<&str> = METRICS.iter().map(|m| m.key).collect();
        defined.push("controller");
        defined.sort_unstable();
        assert_eq!(keys, defined);
        let table: Vec<&str> = METRICS.iter().map(|m| m.key).collect();
        let mut sorted = table.clone();
        sorted.sort_unstable();
        assert_eq!(table, sorted, "METRICS in summary.json's order");
        for m in METRICS {
            assert_eq!(full.value(m.key), json[m.key].as_f64(), "{}", m.key);
            assert!(!m.label.is_empty() && !m.definition.is_empty() && m.scale > 0.0, "{}", m.key);
        }
        assert_eq!(full.value("controller"), None);
        // absent fields stay out of the file, and a file reads back as it was written
        let wall = RobotMetrics { contacts: 1, min_clearance_m: 0.5, laps: Some(2.0), ..Default::default() };
        let text = serde_json::to_string(&wall).unwrap();
        assert_eq!(text, r#"{"contacts":1,"controller":"","laps":2.0,"min_clearance_m":0.5}"#);
        assert_eq!(serde_json::from_str::<RobotMetrics>(&text).unwrap(), wall);
    }

    #[test]
    fn signed_distance_sides() {
        let l = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0)];
        assert!(signed_polyline_distance(&l, Vec2::new(0.5, 0.2)) > 0.0);
        assert!(signed_polyline_distance(&l, Vec2::new(0.5, -0.2)) < 0.0);
    }
}
