//! Absurd but finite values given to the library directly (no scenario
//! validation): every step ends promptly and nothing panics; non-finite inputs are
//! refused by `Simulation::new`. Issue #12, cases 1-3.

use crate::common::{Fixed, boxed, rect, robot, robot_with, v, world};
use wallfollow_sim::{BodyParams, Pose, Simulation, WallSpec};

/// Runs `steps` steps of one robot driving both wheels at full speed forward and
/// a little turn; returns whether every final coordinate is finite.
fn run(walls: Vec<WallSpec>, body: BodyParams, gain: [f64; 2], pose: Pose, steps: usize) -> bool {
    let r = robot_with("r", pose, body, gain);
    let other = robot("o", Pose::new(0.9, 0.6, 0.0));
    let spec = world(walls, vec![r, other], 0.032, 1);
    let mut sim = Simulation::new(&spec, vec![boxed(Fixed::new(6.0, 5.0)), boxed(Fixed::new(1.0, 1.0))])
        .expect("a finite world is accepted");
    for _ in 0..steps {
        sim.step();
    }
    let p = sim.states()[0].pose;
    p.x.is_finite() && p.y.is_finite() && p.theta.is_finite()
}

fn room() -> Vec<WallSpec> {
    vec![rect(0.0, 0.0, 1.2, 0.9)]
}

#[test]
fn huge_gains_wheels_and_tiny_axles_run_in_bounded_time() {
    let d = BodyParams::default();
    let start = Pose::new(0.3, 0.3, 0.0);
    // each of these once took tens of seconds per step (or never ended): the
    // collision sub-steps grew with the turn per step
    assert!(run(room(), d, [1.0, 1e9], start, 3));
    assert!(run(room(), BodyParams { axle_m: 1e-12, ..d }, [1.0, 1.0], start, 3));
    run(room(), BodyParams { wheel_radius_m: 1e9, ..d }, [1.0, 1.0], start, 3);
    run(room(), BodyParams { wheel_radius_m: 1e300, ..d }, [1.0, 1.0], start, 3);
    run(room(), BodyParams { max_wheel_rad_s: 1e300, ..d }, [1e300, 1e300], start, 3);
}

#[test]
fn huge_coordinates_do_not_panic() {
    // a wall point at 1e19 once made a wall grid of 0 cells (index out of bounds)
    let far =
        vec![WallSpec { points: vec![v(0.0, 0.0), v(1.2, 0.0), v(1.2, 1e19), v(0.0, 0.9)], closed: true }];
    run(far, BodyParams::default(), [1.0, 1.0], Pose::new(0.3, 0.3, 0.0), 3);
    let huge = vec![rect(-1e300, -1e300, 1e300, 1e300)];
    run(huge, BodyParams::default(), [1.0, 1.0], Pose::new(0.3, 0.3, 0.0), 3);
    // a robot far from the room
    run(room(), BodyParams::default(), [1.0, 1.0], Pose::new(1e19, 0.3, 0.0), 3);
}

#[test]
fn non_finite_inputs_are_refused() {
    let d = BodyParams::default();
    let bad_bodies = [
        BodyParams { wheel_radius_m: f64::NAN, ..d },
        BodyParams { axle_m: f64::INFINITY, ..d },
        BodyParams { radius_m: 0.0, ..d },
    ];
    for body in bad_bodies {
        let spec = world(room(), vec![robot_with("r", Pose::new(0.3, 0.3, 0.0), body, [1.0, 1.0])], 0.032, 1);
        let e = Simulation::new(&spec, vec![boxed(Fixed::new(1.0, 1.0))]).err().expect("refused");
        assert!(e.to_string().contains("robot \"r\""), "{e}");
    }
    let spec = world(room(), vec![robot("r", Pose::new(f64::NAN, 0.3, 0.0))], 0.032, 1);
    assert!(Simulation::new(&spec, vec![boxed(Fixed::new(1.0, 1.0))]).is_err());
    let walls = vec![WallSpec { points: vec![v(0.0, 0.0), v(f64::INFINITY, 0.0)], closed: false }];
    let spec = world(walls, vec![robot("r", Pose::new(0.3, 0.3, 0.0))], 0.032, 1);
    let e = Simulation::new(&spec, vec![boxed(Fixed::new(1.0, 1.0))]).err().expect("refused");
    assert!(e.to_string().contains("wall 0"), "{e}");
}
