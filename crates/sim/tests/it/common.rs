//! Shared builders for the integration tests: walls, robots, quiet sensors, simple
//! controllers and a little independent geometry (so the checks do not reuse the
//! simulator's own predicates).

use rand::RngExt;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;
use wallfollow_control::{Controller, Decision, Mode, Readings, WheelCommand};
use wallfollow_sim::{
    BodyParams, BoxedController, IrParams, Pose, RabParams, RangeNoise, RobotSpec, Segment, Vec2, WallSpec,
    WorldSpec,
};

/// A point.
pub fn v(x: f64, y: f64) -> Vec2 {
    Vec2::new(x, y)
}

/// A closed polyline (room or pillar).
pub fn closed(points: Vec<Vec2>) -> WallSpec {
    WallSpec { points, closed: true }
}

/// An open polyline (thin free-standing wall).
pub fn open(points: Vec<Vec2>) -> WallSpec {
    WallSpec { points, closed: false }
}

/// The axis-aligned rectangle `[x0, x1] x [y0, y1]`, counter-clockwise.
pub fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> WallSpec {
    closed(vec![v(x0, y0), v(x1, y0), v(x1, y1), v(x0, y1)])
}

/// Vertices of a regular `n`-gon of circumradius `radius` around `c`, counter-clockwise,
/// the first at angle `phase`.
pub fn regular_polygon(c: Vec2, radius: f64, n: usize, phase: f64) -> Vec<Vec2> {
    (0..n)
        .map(|k| {
            let a = phase + 2.0 * PI * k as f64 / n as f64;
            c + Vec2::from_angle(a) * radius
        })
        .collect()
}

/// A robot with the default e-puck body and perfect motors.
pub fn robot(name: &str, pose: Pose) -> RobotSpec {
    robot_with(name, pose, BodyParams::default(), [1.0, 1.0])
}

/// A robot with the given body and motor gains.
pub fn robot_with(name: &str, pose: Pose, body: BodyParams, motor_gain: [f64; 2]) -> RobotSpec {
    RobotSpec { name: name.to_string(), pose, body, motor_gain, latency_s: 0.0 }
}

/// IR sensors without noise.
pub fn quiet_ir() -> IrParams {
    IrParams { noise_scale: 0.0, ..Default::default() }
}

/// Range & bearing without noise or losses (reflections and own returns on).
pub fn quiet_rab() -> RabParams {
    RabParams {
        bearing_noise_rad: 0.0,
        range_noise: RangeNoise::Inverse { sigma: 0.0 },
        own_range_sigma: 0.0,
        loss_probability: 0.0,
        ..Default::default()
    }
}

/// A world with the default (noisy) sensors.
pub fn world(walls: Vec<WallSpec>, robots: Vec<RobotSpec>, dt_s: f64, seed: u64) -> WorldSpec {
    WorldSpec { walls, robots, dt_s, seed, ir: IrParams::default(), rab: RabParams::default() }
}

/// A world whose sensors draw no noise and lose no packets.
pub fn quiet_world(walls: Vec<WallSpec>, robots: Vec<RobotSpec>, dt_s: f64, seed: u64) -> WorldSpec {
    WorldSpec { walls, robots, dt_s, seed, ir: quiet_ir(), rab: quiet_rab() }
}

/// Boxes a controller for [`wallfollow_sim::Simulation::new`].
pub fn boxed<C: Controller + Send + 'static>(c: C) -> BoxedController {
    Box::new(c)
}

/// Always the same wheel command (which may be out of range or not finite).
#[derive(Debug, Clone, Copy)]
pub struct Fixed(pub WheelCommand);

impl Fixed {
    /// Left and right wheel speeds, rad/s.
    pub fn new(left_rad_s: f64, right_rad_s: f64) -> Self {
        Fixed(WheelCommand { left_rad_s, right_rad_s })
    }
}

impl Controller for Fixed {
    fn step(&mut self, _: &Readings<'_>) -> Decision {
        Decision { wheels: self.0, mode: Mode::Tracking, steered_to: None }
    }
}

/// A new random wheel command every step: often an extreme (full speed either way,
/// spinning, stopped, far beyond the limit), otherwise uniform in the limit.
#[derive(Debug, Clone)]
pub struct RandomWheels {
    rng: ChaCha8Rng,
    limit: f64,
}

impl RandomWheels {
    /// Commands scaled to `limit` rad/s, drawn from a stream seeded with `seed`.
    pub fn new(seed: u64, limit: f64) -> Self {
        RandomWheels { rng: ChaCha8Rng::seed_from_u64(seed), limit }
    }

    fn wheel(&mut self) -> f64 {
        let l = self.limit;
        match self.rng.random_range(0..6u32) {
            0 => l,
            1 => -l,
            2 => 1e3 * l,
            3 => 0.0,
            _ => self.rng.random_range(-l..=l),
        }
    }
}

impl Controller for RandomWheels {
    fn step(&mut self, _: &Readings<'_>) -> Decision {
        let wheels = if self.rng.random_range(0..4u32) == 0 {
            // spin in place, either way
            let w = if self.rng.random::<bool>() { self.limit } else { -self.limit };
            WheelCommand { left_rad_s: -w, right_rad_s: w }
        } else {
            WheelCommand { left_rad_s: self.wheel(), right_rad_s: self.wheel() }
        };
        Decision { wheels, mode: Mode::Tracking, steered_to: None }
    }
}

/// All segments of the given walls, built independently of `Walls`.
pub fn segments_of(walls: &[WallSpec]) -> Vec<Segment> {
    let mut out = Vec::new();
    for w in walls {
        let n = w.points.len();
        let count = if w.closed && n >= 3 { n } else { n.saturating_sub(1) };
        for k in 0..count {
            out.push(Segment::new(w.points[k], w.points[(k + 1) % n]));
        }
    }
    out
}

/// Distance from `p` to the segment `a b`.
pub fn dist_point_segment(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    let d = b - a;
    let l2 = d.dot(d);
    let t = if l2 > 0.0 { ((p - a).dot(d) / l2).clamp(0.0, 1.0) } else { 0.0 };
    (a + d * t - p).norm()
}

/// Distance from `p` to the nearest of `segs`.
pub fn dist_to_walls(p: Vec2, segs: &[Segment]) -> f64 {
    segs.iter().map(|s| dist_point_segment(p, s.a, s.b)).fold(f64::INFINITY, f64::min)
}

fn orient(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    (b - a).cross(c - a)
}

/// Whether the segments `p q` and `a b` cross properly (each one's endpoints strictly
/// on both sides of the other's line).
pub fn segments_cross(p: Vec2, q: Vec2, a: Vec2, b: Vec2) -> bool {
    let d1 = orient(a, b, p);
    let d2 = orient(a, b, q);
    let d3 = orient(p, q, a);
    let d4 = orient(p, q, b);
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

/// Whether the segment `p q` crosses any of `segs`.
pub fn crosses_any(p: Vec2, q: Vec2, segs: &[Segment]) -> bool {
    segs.iter().any(|s| segments_cross(p, q, s.a, s.b))
}

/// Whether `p` lies strictly inside the polygon (even-odd rule).
pub fn inside_polygon(p: Vec2, poly: &[Vec2]) -> bool {
    let mut inside = false;
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if p.x < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// Angle difference wrapped to (-pi, pi].
pub fn angle_diff(a: f64, b: f64) -> f64 {
    wallfollow_control::math::wrap_angle(a - b)
}
