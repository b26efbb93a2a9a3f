//! No tunnelling: whatever the wheels are told and however long the step, a robot
//! never overlaps a wall or another robot, never leaves its room, never enters a
//! pillar, never changes side of a wall that splits the room, and its centre never
//! crosses a wall segment on the way.

use crate::common::*;
use proptest::prelude::*;
use proptest::test_runner::FileFailurePersistence;
use std::f64::consts::PI;
use wallfollow_control::{Controller, Decision, Mode, Readings, WheelCommand};
use wallfollow_sim::kinematics::{body_speeds, integrate};
use wallfollow_sim::simulation::CONTACT_TOLERANCE_M;
use wallfollow_sim::{
    BodyParams, BoxedController, Contact, Pose, RobotState, Segment, Simulation, Vec2, WallSpec,
};

/// Overlap tolerance of the checks, m.
const EPS: f64 = 1e-9;
/// The simulator integrates an arc as chords of at most this turn
/// (`MAX_SUBSTEP_TURN_RAD` in simulation/motion.rs); a move that turns less is one chord.
const SIM_CHORD_TURN_RAD: f64 = 0.2;

#[derive(Debug, Clone)]
struct Arena {
    w: f64,
    h: f64,
    /// Thin free-standing walls: 2-3 vertices, as fractions of the room.
    thin: Vec<Vec<(f64, f64)>>,
    /// Small pillars: centre (fractions), circumradius m, sides, phase.
    pillars: Vec<((f64, f64), f64, usize, f64)>,
    /// Thin walls across the whole room (from below the floor to above the
    /// ceiling): x of their ends as fractions. A robot can never change side.
    partitions: Vec<(f64, f64)>,
}

impl Arena {
    fn walls(&self) -> Vec<WallSpec> {
        let (w, h) = (self.w, self.h);
        let mut out = vec![rect(0.0, 0.0, w, h)];
        for t in &self.thin {
            out.push(open(t.iter().map(|&(x, y)| v(x * w, y * h)).collect()));
        }
        for p in self.pillars() {
            out.push(closed(p));
        }
        for &(a, b) in &self.partitions {
            out.push(open(vec![v(a * w, -0.05), v(b * w, h + 0.05)]));
        }
        out
    }

    fn pillars(&self) -> Vec<Vec<Vec2>> {
        self.pillars
            .iter()
            .map(|&((x, y), r, n, ph)| regular_polygon(v(x * self.w, y * self.h), r, n, ph))
            .collect()
    }

    /// For each partition, the side of it `p` is on.
    fn sides(&self, p: Vec2) -> Vec<bool> {
        self.partitions
            .iter()
            .map(|&(a, b)| {
                let (s, e) = (v(a * self.w, -0.05), v(b * self.w, self.h + 0.05));
                (e - s).cross(p - s) > 0.0
            })
            .collect()
    }
}

fn arena() -> impl Strategy<Value = Arena> {
    let frac = || (0.0..1.0f64, 0.0..1.0f64);
    (
        0.4..2.0f64,
        0.4..2.0f64,
        prop::collection::vec(prop::collection::vec(frac(), 2..=3), 0..=3),
        prop::collection::vec((frac(), 0.004..0.08f64, 3usize..=6, 0.0..PI), 0..=4),
        prop::collection::vec((0.1..0.9f64, 0.1..0.9f64), 0..=1),
    )
        .prop_map(|(w, h, thin, pillars, partitions)| Arena { w, h, thin, pillars, partitions })
}

/// What drives a robot.
#[derive(Debug, Clone)]
enum Drive {
    /// A fixed command, as multiples of the wheel limit (may be huge or not finite).
    Fixed(f64, f64),
    /// Spin in place at the limit, counter-clockwise if true.
    Spin(bool),
    /// A new random command every step.
    Random(u64),
}

fn wheel_fraction() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => Just(1.0),
        2 => Just(-1.0),
        1 => Just(0.0),
        4 => -1.0..1.0f64,
        1 => Just(1e12),
        1 => Just(f64::NAN),
        1 => Just(f64::NEG_INFINITY),
    ]
}

fn drive() -> impl Strategy<Value = Drive> {
    prop_oneof![
        4 => (wheel_fraction(), wheel_fraction()).prop_map(|(l, r)| Drive::Fixed(l, r)),
        2 => Just(Drive::Fixed(1.0, 1.0)),
        1 => any::<bool>().prop_map(Drive::Spin),
        3 => any::<u64>().prop_map(Drive::Random),
    ]
}

fn controller(d: &Drive, limit: f64) -> BoxedController {
    match *d {
        Drive::Fixed(l, r) => boxed(Fixed::new(l * limit, r * limit)),
        Drive::Spin(ccw) => {
            let w = if ccw { limit } else { -limit };
            boxed(Fixed::new(-w, w))
        }
        Drive::Random(seed) => boxed(RandomWheels::new(seed, limit)),
    }
}

type RobotDraw = ((f64, f64), f64, Drive, (f64, f64));

fn robots(max: usize) -> impl Strategy<Value = Vec<RobotDraw>> {
    prop::collection::vec(((0.0..1.0f64, 0.0..1.0f64), -PI..PI, drive(), (0.7..1.3f64, 0.7..1.3f64)), 1..=max)
}

fn body() -> impl Strategy<Value = BodyParams> {
    (prop_oneof![Just(0.035), 0.01..0.06f64], prop_oneof![Just(2.0 * PI), 1.0..1000.0f64, Just(1000.0)])
        .prop_map(|(radius_m, max_wheel_rad_s)| BodyParams {
            radius_m,
            max_wheel_rad_s,
            ..Default::default()
        })
}

fn dt() -> impl Strategy<Value = f64> {
    prop_oneof![Just(0.032), Just(0.5), 0.001..0.5f64]
}

/// The points of the intended centre path of a move (eq. (1) from `start` with the
/// applied wheels), fine enough that following them instead of the simulator's own
/// chords changes nothing at the scale of a body. `None` when the simulator's chords
/// may stray from the arc by a large part of a radius (long, gentle arcs), where the
/// path is not checkable from outside.
fn intended_path(start: Pose, vel: f64, w: f64, dt: f64, r: f64) -> Option<Vec<Vec2>> {
    let turn = (w * dt).abs();
    if turn <= SIM_CHORD_TURN_RAD {
        return Some(vec![start.position(), integrate(start, vel, w, dt).position()]);
    }
    let arc_r = (vel / w).abs();
    if arc_r * (1.0 - (0.5 * SIM_CHORD_TURN_RAD).cos()) >= 0.5 * r {
        return None;
    }
    // one turn covers every point of a longer circle
    let span = turn.min(2.0 * PI);
    let c = 1.0 - 0.25 * r / arc_r.max(1e-300);
    let alpha = if c <= -1.0 { SIM_CHORD_TURN_RAD } else { (2.0 * c.acos()).min(SIM_CHORD_TURN_RAD) };
    let k = (span / alpha).ceil().max(1.0) as usize;
    Some(
        (0..=k)
            .map(|j| integrate(start, vel, w, dt * (span / turn) * j as f64 / k as f64).position())
            .collect(),
    )
}

/// Checks that robot `i`'s centre went from `start` to its new pose without crossing
/// a wall: along the intended path when it was not stopped; along a prefix of it and
/// then straight to the final point (the slide) when it was.
fn check_path(
    segs: &[Segment],
    start: Pose,
    st: &RobotState,
    body: &BodyParams,
    dt: f64,
) -> Result<(), String> {
    let (vel, w) = body_speeds(body, st.wheels.left_rad_s, st.wheels.right_rad_s);
    let end = st.pose.position();
    let Some(path) = intended_path(start, vel, w, dt, body.radius_m) else { return Ok(()) };
    let chord_clear: Vec<bool> = path.windows(2).map(|c| !crosses_any(c[0], c[1], segs)).collect();
    if st.blocked_by.is_none() {
        let free_end = integrate(start, vel, w, dt).position();
        if (free_end - end).norm() > 1e-9 * (1.0 + (vel * dt).abs()) {
            return Err(format!("unblocked move ended at {end:?}, the arc ends at {free_end:?}"));
        }
        if let Some(k) = chord_clear.iter().position(|c| !c) {
            return Err(format!(
                "free path crosses a wall on chord {k} ({:?} -> {:?})",
                path[k],
                path[k + 1]
            ));
        }
        return Ok(());
    }
    // blocked: stopped somewhere along the path, then slid to `end`
    let spacing = 0.25 * body.radius_m;
    for (k, c) in path.windows(2).enumerate() {
        let n = ((c[1] - c[0]).norm() / spacing).ceil().max(1.0) as usize;
        for j in 0..=n {
            let s = c[0] + (c[1] - c[0]) * (j as f64 / n as f64);
            if (chord_clear[k] || !crosses_any(c[0], s, segs)) && !crosses_any(s, end, segs) {
                return Ok(());
            }
        }
        if !chord_clear[k] {
            break;
        }
    }
    Err(format!("no wall-free path from {:?} along the arc to {end:?}", start.position()))
}

/// Runs a world step by step and checks every invariant after every step.
/// `pairs`: also check that no two robots overlap.
fn run_and_check(
    arena: &Arena,
    robots: &[RobotDraw],
    body: BodyParams,
    dt: f64,
    steps: usize,
    pairs: bool,
) -> Result<(), TestCaseError> {
    let walls = arena.walls();
    let segs = segments_of(&walls);
    let pillars = arena.pillars();
    let (w, h) = (arena.w, arena.h);
    let r = body.radius_m;
    // keep the robots that start in a valid place
    let mut specs = Vec::new();
    let mut ctrls = Vec::new();
    for (i, &((fx, fy), th, ref d, gain)) in robots.iter().enumerate() {
        let p = v(fx * w, fy * h);
        let ok = dist_to_walls(p, &segs) > r + 1e-6
            && p.x > 0.0
            && p.x < w
            && p.y > 0.0
            && p.y < h
            && !pillars.iter().any(|poly| inside_polygon(p, poly))
            && specs
                .iter()
                .all(|s: &wallfollow_sim::RobotSpec| (s.pose.position() - p).norm() > 2.0 * r + 1e-6);
        if ok {
            specs.push(robot_with(&format!("r{i}"), Pose::new(p.x, p.y, th), body, [gain.0, gain.1]));
            ctrls.push(controller(d, body.max_wheel_rad_s));
        }
    }
    prop_assume!(!specs.is_empty());
    let spec = world(walls, specs, dt, 7);
    let mut sim = Simulation::new(&spec, ctrls).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let sides0: Vec<Vec<bool>> = sim.states().iter().map(|s| arena.sides(s.pose.position())).collect();
    // a robot that starts in contact has no contact event until it leaves and returns
    let touching0: Vec<bool> = sim.states().iter().map(|s| s.touching).collect();
    for step in 1..=steps {
        let before: Vec<Pose> = sim.states().iter().map(|s| s.pose).collect();
        sim.step();
        let states = sim.states();
        for (i, st) in states.iter().enumerate() {
            let p = st.pose.position();
            let ctx = || {
                format!("step {step}, robot {i}: {:?} -> {:?}, wheels {:?}", before[i], st.pose, st.wheels)
            };
            prop_assert!(p.x.is_finite() && p.y.is_finite() && st.pose.theta.is_finite(), "{}", ctx());
            let d = dist_to_walls(p, &segs);
            prop_assert!(d >= r - EPS, "overlaps a wall by {:e} m; {}", r - d, ctx());
            prop_assert!(p.x > 0.0 && p.x < w && p.y > 0.0 && p.y < h, "left the room; {}", ctx());
            prop_assert!(!pillars.iter().any(|poly| inside_polygon(p, poly)), "inside a pillar; {}", ctx());
            prop_assert_eq!(&arena.sides(p), &sides0[i], "crossed a partition; {}", ctx());
            for (j, o) in states.iter().enumerate().skip(i + 1).filter(|_| pairs) {
                let dd = (o.pose.position() - p).norm();
                prop_assert!(
                    dd >= 2.0 * r - EPS,
                    "robots {} and {} overlap by {:e} m; {}",
                    i,
                    j,
                    2.0 * r - dd,
                    ctx()
                );
            }
            if let Err(e) = check_path(&segs, before[i], st, &spec.robots[i].body, dt) {
                return Err(TestCaseError::fail(format!("{e}; {}", ctx())));
            }
            // the contact flag agrees with the geometry
            if st.clearance_m < CONTACT_TOLERANCE_M || st.blocked_by.is_some() {
                prop_assert!(
                    st.touching && (touching0[i] || st.contacts >= 1),
                    "contact not recorded; {}",
                    ctx()
                );
            }
        }
    }
    Ok(())
}

fn config() -> ProptestConfig {
    ProptestConfig {
        failure_persistence: Some(Box::new(FileFailurePersistence::WithSource("proptest-regressions"))),
        ..ProptestConfig::with_cases(32)
    }
}

proptest! {
    #![proptest_config(config())]

    /// Walls only: robots never overlap or cross a wall (robots may still overlap
    /// each other, see the next test).
    #[test]
    fn no_robot_overlaps_or_crosses_a_wall(
        arena in arena(),
        robots in robots(4),
        body in body(),
        dt in dt(),
    ) {
        run_and_check(&arena, &robots, body, dt, 40, false)?;
    }

    /// Robots never overlap each other either.
    #[test]
    fn no_two_robots_overlap(
        arena in arena(),
        robots in robots(4),
        body in body(),
        dt in dt(),
    ) {
        run_and_check(&arena, &robots, body, dt, 40, true)?;
    }

    /// Crowds (up to 12 robots) at the e-puck's own speed limit and control periods
    /// up to 0.1 s (moves of at most 1.3 cm): robots never overlap each other.
    #[test]
    fn no_two_robots_overlap_at_epuck_speeds(
        arena in arena(),
        robots in robots(12),
        dt in 0.001..0.1f64,
    ) {
        run_and_check(&arena, &robots, BodyParams::default(), dt, 200, true)?;
    }
}

/// A robot driven straight into a wall stops touching it and counts one contact,
/// however long it keeps pushing; backing off and hitting again counts a second.
#[test]
fn driving_into_a_wall_counts_contacts() {
    let walls = vec![rect(0.0, 0.0, 1.0, 1.0)];
    let spec = quiet_world(walls, vec![robot("a", Pose::new(0.5, 0.5, 0.0))], 0.032, 1);
    let mut sim = Simulation::new(&spec, vec![boxed(Fixed::new(6.0, 6.0))]).unwrap();
    for _ in 0..300 {
        sim.step();
    }
    let st = sim.states()[0];
    assert!(st.touching, "{st:?}");
    assert_eq!(st.contacts, 1, "{st:?}");
    assert!(matches!(st.blocked_by, Some(Contact::Wall(id)) if id.wall == 0 && id.segment == 1), "{st:?}");
    assert!(st.clearance_m < CONTACT_TOLERANCE_M && st.clearance_m >= -EPS, "{st:?}");
    assert!((st.pose.x - (1.0 - 0.035)).abs() < 1e-5, "{st:?}");

    // back off for 20 steps, then hit again
    struct BackThenForth(usize);
    impl Controller for BackThenForth {
        fn step(&mut self, _: &Readings<'_>) -> Decision {
            self.0 += 1;
            let w = if self.0 <= 20 { -6.0 } else { 6.0 };
            Decision {
                wheels: WheelCommand { left_rad_s: w, right_rad_s: w },
                mode: Mode::Tracking,
                steered_to: None,
            }
        }
    }
    let spec = quiet_world(spec.walls.clone(), vec![robot("a", st.pose)], 0.032, 1);
    let mut sim = Simulation::new(&spec, vec![boxed(BackThenForth(0))]).unwrap();
    assert!(sim.states()[0].touching, "starts touching: {:?}", sim.states()[0]);
    for _ in 0..20 {
        sim.step();
    }
    assert!(!sim.states()[0].touching, "{:?}", sim.states()[0]);
    for _ in 0..100 {
        sim.step();
    }
    let st = sim.states()[0];
    assert!(st.touching && st.contacts == 1, "one new contact event after backing off: {st:?}");
}

/// Two robots driven head on stop touching, each recording the other.
#[test]
fn head_on_robots_touch_and_stop() {
    let walls = vec![rect(-1.0, -1.0, 1.0, 1.0)];
    let robots = vec![robot("a", Pose::new(-0.3, 0.0, 0.0)), robot("b", Pose::new(0.3, 0.0, PI))];
    let spec = quiet_world(walls, robots, 0.032, 1);
    let mut sim =
        Simulation::new(&spec, vec![boxed(Fixed::new(6.0, 6.0)), boxed(Fixed::new(6.0, 6.0))]).unwrap();
    for _ in 0..200 {
        sim.step();
    }
    let s = sim.states();
    let gap = (s[0].pose.position() - s[1].pose.position()).norm() - 0.07;
    assert!((-EPS..CONTACT_TOLERANCE_M).contains(&gap), "gap {gap}");
    assert!(s[0].touching && s[1].touching && s[0].contacts == 1 && s[1].contacts == 1, "{s:?}");
    assert_eq!(s[0].blocked_by, Some(Contact::Robot(1)));
    assert_eq!(s[1].blocked_by, Some(Contact::Robot(0)));
}

/// A robot committed earlier in a step moves far (10 m in one step); a robot
/// committed later must still see it where it now is. (Regression: the contact
/// query looked for other robots only near their start-of-step positions, widened
/// by a fixed 5 cm.)
#[test]
fn a_fast_robot_is_seen_where_it_arrived() {
    let walls = vec![rect(-11.0, -1.0, 1.0, 1.0)];
    let body = BodyParams { max_wheel_rad_s: 1000.0, ..Default::default() };
    let dt = 0.5;
    // robot 0: from x = -10 to x = 0 in one step (20 m/s)
    let w0 = 20.0 / body.wheel_radius_m;
    // robot 1: from y = -0.2 up to y = 0 (0.4 m/s): right into robot 0's arrival point
    let w1 = 0.4 / body.wheel_radius_m;
    let robots = vec![
        robot_with("fast", Pose::new(-10.0, 0.0, 0.0), body, [1.0, 1.0]),
        robot_with("slow", Pose::new(0.0, -0.2, 0.5 * PI), body, [1.0, 1.0]),
    ];
    let spec = quiet_world(walls, robots, dt, 1);
    let mut sim = Simulation::new(&spec, vec![boxed(Fixed::new(w0, w0)), boxed(Fixed::new(w1, w1))]).unwrap();
    sim.step();
    let s = sim.states();
    assert!((s[0].pose.x - 0.0).abs() < 1e-9 && s[0].pose.y.abs() < 1e-9, "{:?}", s[0]);
    let gap = (s[0].pose.position() - s[1].pose.position()).norm() - 2.0 * body.radius_m;
    assert!(gap >= -EPS, "robot 1 overlaps robot 0 by {:.4} m: {:?} / {:?}", -gap, s[0].pose, s[1].pose);
    assert_eq!(s[1].blocked_by, Some(Contact::Robot(0)));
}

/// Also a robot's clearance sees a robot that arrived from far away this step.
#[test]
fn clearance_sees_a_robot_that_arrived_from_far() {
    let walls = vec![rect(-11.0, -1.0, 1.0, 1.0)];
    let body = BodyParams { max_wheel_rad_s: 1000.0, ..Default::default() };
    let w0 = 20.0 / body.wheel_radius_m;
    let robots = vec![
        robot_with("fast", Pose::new(-10.0, 0.0, 0.0), body, [1.0, 1.0]),
        robot_with("still", Pose::new(0.06, 0.0, 0.0), body, [1.0, 1.0]),
    ];
    let spec = quiet_world(walls, robots, 0.5, 1);
    let mut sim =
        Simulation::new(&spec, vec![boxed(Fixed::new(w0, w0)), boxed(Fixed::new(0.0, 0.0))]).unwrap();
    sim.step();
    let s = sim.states();
    let gap = (s[0].pose.position() - s[1].pose.position()).norm() - 2.0 * body.radius_m;
    assert!((-EPS..CONTACT_TOLERANCE_M).contains(&gap), "gap {gap}: {:?}", s[0]);
    assert!(
        s[1].clearance_m < CONTACT_TOLERANCE_M,
        "robot 1's clearance {} ignores robot 0",
        s[1].clearance_m
    );
    assert!(s[1].touching, "{:?}", s[1]);
}

/// The path check itself: a robot that jumped across a thin wall, or ended its free
/// move off its arc, is caught.
#[test]
fn the_path_check_catches_a_jump_across_a_wall() {
    let segs = segments_of(&[open(vec![v(0.0, -1.0), v(0.0, 1.0)])]);
    let body = BodyParams::default();
    let start = Pose::new(-0.1, 0.0, 0.0);
    let run = |end: Pose, wheels: f64, blocked: Option<Contact>| {
        let st = RobotState {
            pose: end,
            wheels: WheelCommand { left_rad_s: wheels, right_rad_s: wheels },
            decision: Decision { wheels: WheelCommand::default(), mode: Mode::Tracking, steered_to: None },
            ir_raw: [0; 8],
            clearance_m: 0.1,
            touching: blocked.is_some(),
            blocked_by: blocked,
            contacts: 0,
        };
        check_path(&segs, start, &st, &body, 1.0)
    };
    let w = 0.2 / body.wheel_radius_m; // 0.2 m in 1 s
    assert!(run(Pose::new(0.1, 0.0, 0.0), w, None).is_err(), "free move across the wall");
    assert!(run(Pose::new(0.1, 0.0, 0.0), w, Some(Contact::Robot(1))).is_err(), "stopped beyond the wall");
    assert!(run(Pose::new(-0.2, 0.0, 0.0), w, None).is_err(), "free move off its arc");
    assert!(run(Pose::new(-0.05, 0.01, 0.0), w, Some(Contact::Robot(1))).is_ok(), "stopped, then slid");
    let w = 0.05 / body.wheel_radius_m;
    assert!(run(Pose::new(-0.05, 0.0, 0.0), w, None).is_ok(), "free move");
}
