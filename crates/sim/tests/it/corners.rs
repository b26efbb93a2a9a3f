//! The paper's wall follower (eq. (4)-(7), default parameters, R = 5 cm from the
//! rim, wall on the right) at corners of arenas the paper did not try: an acute
//! corner, a free-standing pillar, the ends of a thin wall, curved walls. Over 60 s
//! simulated with the default (noisy) sensors, the robot must go round the contour
//! (at least one lap), never touch anything, and hold its rim within
//! [`BAND_M`] of R on the straight and curved parts.

use crate::common::*;
use std::f64::consts::PI;
use wallfollow_control::{Mode, WallFollow, WallFollowParams};
use wallfollow_sim::{Pose, Segment, Simulation, Vec2, WallSpec};

/// The set point R: rim to wall, m.
const R: f64 = 0.05;
/// The e-puck's radius, m.
const BODY: f64 = 0.035;
/// Allowed |rim distance - R| on straight and curved parts, m.
const BAND_M: f64 = 0.02;
/// A part of a wall is a corner within this distance of a vertex where the contour
/// turns by more than [`CORNER_TURN_RAD`] (or of an open end), m: two body lengths.
const CORNER_ZONE_M: f64 = 0.15;
/// Vertices turning less than this are not corners (a 48-gon turns 7.5 deg).
const CORNER_TURN_RAD: f64 = 0.2;
/// Simulated time, s.
const SECONDS: f64 = 60.0;
/// Time allowed to settle on the wall at the start, s.
const SETTLE_S: f64 = 3.0;
const DT: f64 = 0.032;

/// The corner vertices of some walls: where the contour turns sharply, and open ends.
fn corners(walls: &[WallSpec]) -> Vec<Vec2> {
    let mut out = Vec::new();
    for w in walls {
        let n = w.points.len();
        for k in 0..n {
            let p = w.points[k];
            let (prev, next) = if w.closed {
                (w.points[(k + n - 1) % n], w.points[(k + 1) % n])
            } else if k == 0 || k == n - 1 {
                out.push(p);
                continue;
            } else {
                (w.points[k - 1], w.points[k + 1])
            };
            let turn = angle_diff((next - p).angle(), (p - prev).angle()).abs();
            if turn > CORNER_TURN_RAD {
                out.push(p);
            }
        }
    }
    out
}

/// What a run of 60 s did.
#[derive(Debug)]
struct Outcome {
    /// Signed turns round the reference point (positive counter-clockwise).
    laps: f64,
    /// Largest step backwards of the angle round the reference point, rad.
    max_regress_rad: f64,
    contacts: u64,
    min_clearance_m: f64,
    /// Largest |rim distance - R| on straight/curved parts after settling, m.
    max_err_m: f64,
    /// RMS of the same, m.
    rms_err_m: f64,
    /// Fraction of steps without a wall return (`Mode::WallLost`).
    lost_fraction: f64,
    /// Where the largest error was (pose, time s).
    worst: (Pose, f64),
}

fn follow(walls: Vec<WallSpec>, start: Pose, centre: Vec2, seed: u64) -> Outcome {
    let segs: Vec<Segment> = segments_of(&walls);
    let corner_pts = corners(&walls);
    let spec = world(walls, vec![robot("leader", start)], DT, seed);
    let mut sim = Simulation::new(&spec, vec![boxed(WallFollow::new(WallFollowParams::default()))]).unwrap();
    let steps = (SECONDS / DT).round() as usize;
    let mut angle = (start.position() - centre).angle();
    let mut total = 0.0;
    let (mut best_fwd, mut max_regress) = (0.0f64, 0.0f64);
    let (mut max_err, mut sum2, mut n_err) = (0.0f64, 0.0, 0usize);
    let mut worst = (start, 0.0);
    let mut min_clear = f64::INFINITY;
    let mut lost = 0usize;
    for k in 1..=steps {
        sim.step();
        let st = sim.states()[0];
        let p = st.pose.position();
        let a = (p - centre).angle();
        total += angle_diff(a, angle);
        angle = a;
        min_clear = min_clear.min(st.clearance_m);
        if st.decision.mode == Mode::WallLost {
            lost += 1;
        }
        // nearest wall point, and whether it lies on a straight or curved part
        let (mut d, mut q) = (f64::INFINITY, p);
        for s in &segs {
            let (c, _) = s.closest_point(p);
            let dc = (c - p).norm();
            if dc < d {
                (d, q) = (dc, c);
            }
        }
        let t = k as f64 * DT;
        let on_part = corner_pts.iter().all(|&c| (c - q).norm() > CORNER_ZONE_M);
        if t > SETTLE_S && on_part {
            let e = (d - BODY - R).abs();
            if e > max_err {
                max_err = e;
                worst = (st.pose, t);
            }
            sum2 += e * e;
            n_err += 1;
        }
        best_fwd = best_fwd.max(total.abs());
        max_regress = max_regress.max(best_fwd - total.abs());
    }
    let st = sim.states()[0];
    Outcome {
        laps: total / (2.0 * PI),
        max_regress_rad: max_regress,
        contacts: st.contacts,
        min_clearance_m: min_clear,
        max_err_m: max_err,
        rms_err_m: if n_err > 0 { (sum2 / n_err as f64).sqrt() } else { f64::NAN },
        lost_fraction: lost as f64 / steps as f64,
        worst,
    }
}

/// Checks an outcome: at least one lap in the expected sense (+1 counter-clockwise,
/// -1 clockwise), no going back, no contact, rim within the band on the parts.
fn check(name: &str, o: &Outcome, sense: f64) {
    eprintln!("{name}: {o:?}");
    let mut bad = Vec::new();
    if o.laps * sense < 1.0 {
        bad.push(format!("{:.2} laps in the expected sense (want >= 1)", o.laps * sense));
    }
    if o.max_regress_rad > 0.5 {
        bad.push(format!("went back {:.2} rad round the contour", o.max_regress_rad));
    }
    if o.lost_fraction > 0.15 {
        bad.push(format!("no wall return in {:.0}% of the steps", o.lost_fraction * 100.0));
    }
    if o.contacts > 0 || o.min_clearance_m <= 0.0 {
        bad.push(format!("{} contacts, min clearance {:.4} m", o.contacts, o.min_clearance_m));
    }
    if o.rms_err_m.is_nan() || o.max_err_m > BAND_M {
        bad.push(format!(
            "rim {:.1} mm off R on a straight/curved part (rms {:.1} mm), worst at t = {:.2} s {:?}",
            o.max_err_m * 1e3,
            o.rms_err_m * 1e3,
            o.worst.1,
            o.worst.0
        ));
    }
    assert!(bad.is_empty(), "{name}: {}", bad.join("; "));
}

/// Start: rim R from a wall along `dir` (unit), wall on the right, at point `foot`
/// of the wall.
fn start_along(foot: Vec2, dir: Vec2) -> Pose {
    let left = dir.perp();
    let p = foot + left * (R + BODY);
    Pose::new(p.x, p.y, dir.angle())
}

/// Runs an arena with three noise seeds and checks each.
fn check_seeds(name: &str, walls: Vec<WallSpec>, start: Pose, centre: Vec2, sense: f64) {
    for seed in 1..=3 {
        let o = follow(walls.clone(), start, centre, seed);
        check(&format!("{name} (seed {seed})"), &o, sense);
    }
}

/// The incentre of a triangle: inside the contour a wall follower runs in it.
fn incentre(a: Vec2, b: Vec2, c: Vec2) -> Vec2 {
    let (la, lb, lc) = ((c - b).norm(), (c - a).norm(), (b - a).norm());
    (a * la + b * lb + c * lc) * (1.0 / (la + lb + lc))
}

#[test]
fn acute_corner_35_degrees() {
    // a right triangle with a 35 deg corner at the origin; inside, counter-clockwise.
    // At R = 5 cm the robot turns 0.085 / sin(17.5 deg) = 28 cm from the apex.
    let a = 35f64.to_radians();
    let (p, q, r) = (v(0.0, 0.0), v(1.2, 0.0), v(1.2, 1.2 * a.tan()));
    let start = start_along(v(0.6, 0.0), v(1.0, 0.0));
    check_seeds("acute corner 35 deg", vec![closed(vec![p, q, r])], start, incentre(p, q, r), 1.0);
}

#[test]
fn acute_spike_30_degrees() {
    // a pillar with a 30 deg tip at the origin; outside it, clockwise round the tip
    let t = 15f64.to_radians().tan();
    let spike = closed(vec![v(0.0, 0.0), v(0.8, -0.8 * t), v(0.8, 0.8 * t)]);
    let start = start_along(v(0.4, 0.4 * t), v(1.0, t).normalized());
    check_seeds("acute spike 30 deg", vec![spike], start, v(0.6, 0.0), -1.0);
}

#[test]
fn free_standing_pillar() {
    // a 50 cm square pillar; outside it, clockwise
    let pillar = rect(-0.25, -0.25, 0.25, 0.25);
    check_seeds("square pillar", vec![pillar], start_along(v(0.0, 0.25), v(1.0, 0.0)), v(0.0, 0.0), -1.0);
}

#[test]
fn thin_wall_ends() {
    // an 80 cm thin wall; round both ends, clockwise
    let wall = open(vec![v(-0.4, 0.0), v(0.4, 0.0)]);
    check_seeds("thin wall", vec![wall], start_along(v(0.0, 0.0), v(1.0, 0.0)), v(0.0, 0.0), -1.0);
}

#[test]
fn inside_a_circle() {
    // a round room of radius 0.4 m (48 sides); inside, counter-clockwise
    let room = closed(regular_polygon(v(0.0, 0.0), 0.4, 48, 0.0));
    let foot = v(0.0, -0.4 * (PI / 48.0).cos()); // mid-side at the bottom
    check_seeds("inside a circle r = 0.4 m", vec![room], start_along(foot, v(1.0, 0.0)), v(0.0, 0.0), 1.0);
}

#[test]
fn outside_a_circle() {
    // a round pillar of radius 0.4 m (48 sides); outside, clockwise
    let pillar = closed(regular_polygon(v(0.0, 0.0), 0.4, 48, 0.0));
    let foot = v(0.0, 0.4 * (PI / 48.0).cos());
    check_seeds(
        "outside a circle r = 0.4 m",
        vec![pillar],
        start_along(foot, v(1.0, 0.0)),
        v(0.0, 0.0),
        -1.0,
    );
}

#[test]
fn room_with_concave_and_convex_corners() {
    // an L-shaped room (five concave corners, one convex), counter-clockwise
    let room = closed(vec![v(0.0, 0.0), v(1.0, 0.0), v(1.0, 0.5), v(0.5, 0.5), v(0.5, 1.0), v(0.0, 1.0)]);
    check_seeds("L-shaped room", vec![room], start_along(v(0.5, 0.0), v(1.0, 0.0)), v(0.25, 0.25), 1.0);
}
