//! Arenas of our own (issue #5: the follower must not be tuned to the paper's),
//! loaded from their files: scenarios/arenas/ (a room with a curved wall, a room
//! with two pillars, a thin free-standing wall, a room with a 45 degree corner) and
//! the test's own tests/it/arenas/ (a square and a round pillar the robots go
//! round). The path follower with the gated tracker keeps clear of the walls and of
//! its leader and stays near the leader's path: nearer than the paper's pursuit
//! follower along curved walls and round the thin wall's ends; in the acute corner
//! it does not get stuck.

use std::path::{Path, PathBuf};
use wallfollow_experiment::run::{RunResult, simulate};
use wallfollow_experiment::scenario::{self, Override};

/// A shipped arena, scenarios/arenas/`name`.toml.
fn shipped(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../../scenarios/arenas/{name}.toml"))
}

/// An arena of these tests, tests/it/arenas/`name`.toml.
fn own(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("tests/it/arenas/{name}.toml"))
}

fn o(path: &str, value: &str) -> Override {
    Override { path: path.into(), value: value.into() }
}

/// The arena at `path` for `duration_s` with the follower's `mode` and `filter`.
fn run(path: &Path, duration_s: &str, mode: &str, filter: &str, seed: u64) -> RunResult {
    let overrides = [
        o("experiment.duration_s", duration_s),
        o("robots.follower.track.mode", mode),
        o("robots.follower.track.mirror_filter", filter),
    ];
    let s = scenario::load(path, &overrides, Some(seed)).expect("arena loads");
    simulate(&s, 1).expect("runs")
}

/// Over 60 s: contacts 0, the target hardly lost, path deviation RMS under 12 mm
/// and, with `beat_paper`, smaller than the paper's follower's.
fn check(name: &str, path: PathBuf, beat_paper: bool) {
    for seed in [1, 2] {
        let gated = run(&path, "60", "path", "gated", seed);
        let paper = run(&path, "60", "pursuit", "farther", seed);
        let m = |r: &RunResult, k: &str| r.metric("follower", k).expect(k);
        assert_eq!(m(&gated, "contacts"), 0.0, "{name} seed {seed}: follower contacts");
        assert_eq!(gated.metric("leader", "contacts"), Some(0.0), "{name} seed {seed}: leader contacts");
        assert!(m(&gated, "target_lost_fraction") < 0.01, "{name} seed {seed}");
        let (a, b) = (m(&gated, "path_deviation_rms_m"), m(&paper, "path_deviation_rms_m"));
        assert!(
            a < 0.012 && (a < b || !beat_paper),
            "{name} seed {seed}: path deviation {a} vs the paper's {b}"
        );
    }
}

#[test]
fn curved_wall() {
    // a 0.9 m room whose right side is a half-circle of radius 0.45 m (24 sides)
    check("curved wall", shipped("curved-room"), true);
}

#[test]
fn square_and_round_pillars() {
    // round convex corners the two followers are alike (the pursuit follower cuts
    // inside, path following rounds the corner off a little)
    check("square pillar", own("square-pillar"), false);
    check("round pillar", own("round-pillar"), true);
    // along the room wall past two pillars
    check("pillars", shipped("pillars"), false);
}

#[test]
fn thin_free_standing_wall() {
    // an 80 cm wall of no thickness, the leader circling it (wall on its left): two
    // hairpin turns round the ends per lap, where only mirrors off the far side may
    // reach the follower
    check("thin wall", shipped("thin-wall"), true);
}

#[test]
fn acute_corner_does_not_trap_the_follower() {
    // a room with a 45 degree corner: between its two walls the stronger IR side
    // alternates; the follower must not dither there but keep up with its leader
    // (a quarter lap is about 90 cm: a trapped follower falls a lap behind)
    for seed in [1, 5] {
        let r = run(&shipped("acute-45"), "90", "path", "gated", seed);
        let laps = |robot: &str| r.metric(robot, "laps").expect("laps");
        assert!(
            laps("follower") > laps("leader") - 0.25,
            "seed {seed}: follower {} laps, leader {}",
            laps("follower"),
            laps("leader")
        );
    }
}
