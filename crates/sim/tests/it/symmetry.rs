//! Mirror symmetry: mirroring a world left-right (x -> -x, heading theta -> pi - theta)
//! and mirroring every controller (the wall follower's side switched, other
//! controllers' wheels swapped) mirrors the trajectories.
//!
//! Noise is off: a mirrored world draws the same numbers, but they would act with
//! the wrong sign (a bearing error to the left is mirrored to the right). The IR
//! sensors are not quite mirror-symmetric either (Webots mounting angles: ps0 at
//! -17.2 deg, ps7 at +17.1 deg), so the controllers here do not use them. Exact
//! (bit-for-bit) symmetry is not expected: `sin(pi - theta)` is not `sin(theta)` to
//! the last bit, and the spatial grids are laid out from the other side, so rounding
//! differs; we compare with a tolerance and require the differences to stay at
//! rounding level.

use crate::common::*;
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use std::f64::consts::PI;
use wallfollow_control::{Controller, Decision, Readings, Side, WallFollow, WallFollowParams};
use wallfollow_sim::{BodyParams, BoxedController, Pose, RobotSpec, Simulation, Vec2, WallSpec, WorldSpec};

/// Largest allowed mismatch between a pose and the mirror of its mirror, m or rad.
const TOL: f64 = 1e-6;

fn mirror_point(p: Vec2) -> Vec2 {
    v(-p.x, p.y)
}

fn mirror_pose(p: Pose) -> Pose {
    Pose::new(-p.x, p.y, wallfollow_control::math::wrap_angle(PI - p.theta))
}

/// The mirrored world: walls with the same vertex order (so segment ids agree),
/// robots mirrored, motor gains swapped (the left motor becomes the right one).
fn mirror_world(w: &WorldSpec) -> WorldSpec {
    WorldSpec {
        walls: w
            .walls
            .iter()
            .map(|s| WallSpec {
                points: s.points.iter().map(|&p| mirror_point(p)).collect(),
                closed: s.closed,
            })
            .collect(),
        robots: w
            .robots
            .iter()
            .map(|r| RobotSpec {
                pose: mirror_pose(r.pose),
                motor_gain: [r.motor_gain[1], r.motor_gain[0]],
                ..r.clone()
            })
            .collect(),
        ..w.clone()
    }
}

/// A controller whose wheels are swapped: the mirror image of `C` (for controllers
/// that do not look at their sensors).
struct Swapped<C>(C);

impl<C: Controller> Controller for Swapped<C> {
    fn step(&mut self, r: &Readings<'_>) -> Decision {
        let mut d = self.0.step(r);
        core::mem::swap(&mut d.wheels.left_rad_s, &mut d.wheels.right_rad_s);
        d
    }
}

/// How a robot is driven, and its mirror.
#[derive(Debug, Clone, Copy)]
enum Drive {
    Follow(Side),
    Fixed(f64, f64),
    Random(u64),
}

impl Drive {
    fn controller(self, mirrored: bool) -> BoxedController {
        match self {
            Drive::Follow(side) => {
                let side = if mirrored { side.mirrored() } else { side };
                boxed(WallFollow::new(WallFollowParams { side, ..Default::default() }))
            }
            Drive::Fixed(l, r) if mirrored => boxed(Fixed::new(r, l)),
            Drive::Fixed(l, r) => boxed(Fixed::new(l, r)),
            Drive::Random(seed) if mirrored => boxed(Swapped(RandomWheels::new(seed, 2.0 * PI))),
            Drive::Random(seed) => boxed(RandomWheels::new(seed, 2.0 * PI)),
        }
    }
}

/// Runs a world and its mirror side by side; returns the largest mismatch seen
/// (position m, heading rad), failing at the first step beyond [`TOL`].
fn compare(spec: &WorldSpec, drives: &[Drive], steps: usize) -> Result<(f64, f64), String> {
    let mspec = mirror_world(spec);
    let mut a = Simulation::new(spec, drives.iter().map(|d| d.controller(false)).collect())
        .map_err(|e| e.to_string())?;
    let mut b = Simulation::new(&mspec, drives.iter().map(|d| d.controller(true)).collect())
        .map_err(|e| e.to_string())?;
    let (mut dp, mut dth) = (0.0f64, 0.0f64);
    for step in 1..=steps {
        a.step();
        b.step();
        for (i, (sa, sb)) in a.states().iter().zip(b.states()).enumerate() {
            let m = mirror_pose(sa.pose);
            let e_p = (m.position() - sb.pose.position()).norm();
            let e_th = angle_diff(m.theta, sb.pose.theta).abs();
            dp = dp.max(e_p);
            dth = dth.max(e_th);
            if e_p > TOL || e_th > TOL || sa.contacts != sb.contacts {
                return Err(format!(
                    "step {step}, robot {i} ({:?}): {:?} mirrors to {m:?}, mirrored run at {:?} (|dp| {e_p:e}, |dth| {e_th:e}, contacts {} / {})",
                    drives[i], sa.pose, sb.pose, sa.contacts, sb.contacts
                ));
            }
        }
    }
    Ok((dp, dth))
}

/// An irregular room: concave and convex corners, a slanted wall, a pillar and a
/// thin wall, nothing symmetric about x = 0 or any other vertical line.
fn irregular_room() -> Vec<WallSpec> {
    vec![
        closed(vec![
            v(0.0, 0.0),
            v(1.6, 0.0),
            v(1.6, 0.6),
            v(1.1, 0.75),
            v(1.3, 1.3),
            v(0.2, 1.2),
            v(0.0, 0.7),
        ]),
        closed(regular_polygon(v(0.55, 0.55), 0.12, 5, 0.3)),
        open(vec![v(1.2, 1.0), v(0.8, 1.05)]),
    ]
}

#[test]
fn the_wall_follower_mirrors_with_its_side() {
    // wall on the right along the floor, heading +x, rim 5 cm from the wall
    let robots = vec![robot("leader", Pose::new(0.3, 0.085, 0.0))];
    let spec = quiet_world(irregular_room(), robots, 0.032, 3);
    let (dp, dth) = compare(&spec, &[Drive::Follow(Side::Right)], 1875).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("mirror mismatch: position {dp:e} m, heading {dth:e} rad");
    assert!(dp < TOL && dth < TOL, "{dp:e} {dth:e}");
    // and round the pillar, wall on the left, with a second robot driving blind
    let robots = vec![robot("a", Pose::new(0.55, 0.368, 0.0)), robot("b", Pose::new(1.3, 0.3, 2.0))];
    let spec = quiet_world(irregular_room(), robots, 0.032, 3);
    let (dp, dth) = compare(&spec, &[Drive::Follow(Side::Left), Drive::Fixed(6.0, 4.0)], 1875)
        .unwrap_or_else(|e| panic!("{e}"));
    eprintln!("mirror mismatch: position {dp:e} m, heading {dth:e} rad");
    assert!(dp < TOL && dth < TOL, "{dp:e} {dth:e}");
}

fn star_room() -> impl Strategy<Value = Vec<Vec2>> {
    prop::collection::vec(0.5..1.2f64, 5..=9).prop_map(|radii| {
        let n = radii.len();
        radii
            .iter()
            .enumerate()
            .map(|(k, &r)| v(0.3, 0.1) + Vec2::from_angle(2.0 * PI * k as f64 / n as f64) * r)
            .collect()
    })
}

fn drive() -> impl Strategy<Value = Drive> {
    prop_oneof![
        Just(Drive::Follow(Side::Right)),
        Just(Drive::Follow(Side::Left)),
        (-8.0..8.0f64, -8.0..8.0f64).prop_map(|(l, r)| Drive::Fixed(l, r)),
        Just(Drive::Fixed(7.0, 7.0)),
        any::<u64>().prop_map(Drive::Random),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig {
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("proptest-regressions"))),
        ..ProptestConfig::with_cases(32)
    })]

    /// Random star-shaped rooms, a few robots each following a wall (either side) or
    /// driving blind into walls and each other (contacts and slides mirror too).
    #[test]
    fn random_worlds_mirror(
        room in star_room(),
        robots in prop::collection::vec(((-0.5..0.5f64, -0.5..0.5f64), -PI..PI, drive(), (0.8..1.2f64, 0.8..1.2f64)), 1..=3),
        dt in prop_oneof![Just(0.032), 0.005..0.1f64],
    ) {
        let walls = vec![closed(room)];
        let segs = segments_of(&walls);
        let mut specs: Vec<RobotSpec> = Vec::new();
        let mut drives = Vec::new();
        for (i, &((x, y), th, d, g)) in robots.iter().enumerate() {
            let p = v(0.3 + x, 0.1 + y);
            if dist_to_walls(p, &segs) > 0.036
                && inside_polygon(p, &walls[0].points)
                && specs.iter().all(|s| (s.pose.position() - p).norm() > 0.071)
            {
                specs.push(robot_with(&format!("r{i}"), Pose::new(p.x, p.y, th), BodyParams::default(), [g.0, g.1]));
                drives.push(d);
            }
        }
        prop_assume!(!specs.is_empty());
        let spec = quiet_world(walls, specs, dt, 5);
        if let Err(e) = compare(&spec, &drives, 300) {
            return Err(TestCaseError::fail(e));
        }
    }
}
