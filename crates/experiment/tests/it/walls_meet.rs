//! Laps when walls touch and cross (issue #11): the lap counter follows the contour
//! the robot goes round, along parts of several walls. The arenas are test data in
//! tests/it/arenas/; the unit tests of `metrics::contour` check joined polylines,
//! walls crossing the room and separate pillars on driven paths.

use std::path::PathBuf;
use wallfollow_experiment::run::{RunResult, simulate};
use wallfollow_experiment::scenario;

fn run(arena: &str) -> RunResult {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("tests/it/arenas/{arena}.toml"));
    let s = scenario::load(&path, &[], None).expect("arena loads");
    simulate(&s, 1).expect("runs")
}

fn laps(r: &RunResult, robot: &str) -> f64 {
    r.metric(robot, "laps").unwrap_or_else(|| panic!("{robot}: no laps"))
}

#[test]
fn laps_round_a_room_with_a_fin_from_its_outer_wall() {
    // 120 s at about 8 cm/s is two laps of the room and both sides of the fin (about
    // 4.5 m at the leader's centre distance of 8.5 cm); before the fix the count
    // stayed near 0.05
    let r = run("t-fin");
    let (leader, follower) = (laps(&r, "leader"), laps(&r, "follower"));
    assert!(leader >= 1.9, "leader {leader} laps");
    assert!(follower >= 1.9 && follower <= leader + 0.1, "follower {follower} laps, leader {leader}");
}

#[test]
fn laps_round_a_free_standing_cross() {
    // the cross's loop is 3.2 m of wall (about 3.6 m at the leader's centre distance,
    // round the tips and inside the crossing's corners): more than two laps in 120 s
    let r = run("cross");
    let l = laps(&r, "leader");
    assert!(l >= 2.2, "leader {l} laps");
}
