//! The leader's wall sensing disturbed by a close follower (paper section 4.3, the
//! convex-mirror body returns of rab/body_reflection.rs): the leader steers on its nearest own
//! return; a follower's body return must lose to the wall when the follower keeps
//! its distance and win when it comes close.

use crate::common::*;
use wallfollow_control::{WallFollow, WallFollowParams};
use wallfollow_sim::{Detection, Pose, Provenance, Simulation};

/// The leader's centre distance to the wall: R + body radius, m.
const WALL_D: f64 = 0.085;
const BODY: f64 = 0.035;

/// A wall follower at its set point along a straight wall (wall on the right) and a
/// stationary robot `behind` m behind it (centre to centre), noise off. Returns the
/// leader's own returns after one step and the one its controller steered on.
fn leader_with_follower(behind: f64) -> (Vec<Detection>, Option<Detection>) {
    let walls = vec![open(vec![v(-2.0, 0.0), v(2.0, 0.0)])];
    let robots = vec![
        robot("leader", Pose::new(0.5, WALL_D, 0.0)),
        robot("follower", Pose::new(0.5 - behind, WALL_D, 0.0)),
    ];
    let spec = quiet_world(walls, robots, 0.032, 1);
    let ctrls = vec![boxed(WallFollow::new(WallFollowParams::default())), boxed(Fixed::new(0.0, 0.0))];
    let mut sim = Simulation::new(&spec, ctrls).unwrap();
    sim.step();
    let det = sim.detections(0);
    let own: Vec<Detection> = det.iter().copied().filter(|d| d.reading.sender == 0).collect();
    let steered = sim.states()[0].decision.steered_to.map(|k| det[k]);
    (own, steered)
}

fn nearest(own: &[Detection]) -> Detection {
    *own.iter().min_by(|a, b| a.reading.range_m.total_cmp(&b.reading.range_m)).expect("some own return")
}

#[test]
fn a_follower_10_cm_behind_does_not_disturb_the_leader() {
    let (own, steered) = leader_with_follower(0.10);
    let body =
        own.iter().find(|d| d.provenance == Provenance::Body(1)).expect("the follower returns the signal");
    let wall = own.iter().find(|d| matches!(d.provenance, Provenance::Wall(_))).expect("a wall return");
    assert!((wall.reading.range_m - WALL_D).abs() < 1e-12, "{wall:?}");
    assert!(body.reading.range_m > wall.reading.range_m, "body {body:?} vs wall {wall:?}");
    assert!((body.path_m - 2.0 * (0.10 - BODY)).abs() < 1e-12, "{body:?}");
    let n = nearest(&own);
    assert!(matches!(n.provenance, Provenance::Wall(_)), "nearest own return {n:?}");
    assert_eq!(steered.map(|d| d.provenance), Some(n.provenance), "the controller steers on the nearest");
}

#[test]
fn a_follower_touching_close_becomes_the_nearest_return() {
    // 2 mm between the rims
    let (own, steered) = leader_with_follower(2.0 * BODY + 0.002);
    let n = nearest(&own);
    assert_eq!(n.provenance, Provenance::Body(1), "own returns {own:?}");
    assert_eq!(steered.map(|d| d.provenance), Some(Provenance::Body(1)));
}
