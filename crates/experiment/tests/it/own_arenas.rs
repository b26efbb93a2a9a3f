//! Arenas of our own (issue #5: the follower must not be tuned to the paper's): a
//! room with a curved wall, a square pillar, a round pillar, a thin free-standing
//! wall and a room with a 45 degree corner. The path follower with the gated
//! tracker keeps clear of the walls and of its leader and stays near the leader's
//! path: nearer than the paper's pursuit follower along curved walls and round the
//! thin wall's ends; in the acute corner it does not get stuck.

use std::fmt::Write as _;
use wallfollow_experiment::run::{RunResult, simulate};
use wallfollow_experiment::scenario::{self, Override};

/// A scenario text: closed walls (polylines), a right-hand wall follower at `lead`
/// and a follower 15 cm behind it; walls reflect the range & bearing signal.
fn arena(walls: &[Vec<(f64, f64)>], lead: (f64, f64)) -> String {
    arena_with(walls, true, "right", lead)
}

/// [`arena`] with open or closed walls and the wall on the leader's `side`.
fn arena_with(walls: &[Vec<(f64, f64)>], closed: bool, side: &str, lead: (f64, f64)) -> String {
    let mut s = String::from("name = \"own\"\n[experiment]\nduration_s = 60.0\nseed = 1\n");
    for w in walls {
        let pts: Vec<String> = w.iter().map(|(x, y)| format!("[{x:.4}, {y:.4}]")).collect();
        let _ = writeln!(s, "[[arena.walls]]\npoints = [{}]\nclosed = {closed}", pts.join(", "));
    }
    let _ = write!(
        s,
        "[[robots]]\nname = \"leader\"\npose = [{:.4}, {:.4}, 0.0]\ncontroller = \"wall_follow\"\n\
         motor_gain = [1.0, 0.98]\n[robots.wall_follow]\nside = \"{side}\"\ndistance_m = 0.05\n\
         [[robots]]\nname = \"follower\"\npose = [{:.4}, {:.4}, 0.0]\ncontroller = \"track\"\n\
         motor_gain = [0.97, 1.0]\n[robots.track]\ntarget = \"leader\"\ndistance_m = 0.10\n\
         [media.rab]\nreflections = true\n",
        lead.0,
        lead.1,
        lead.0 - 0.15,
        lead.1
    );
    s
}

fn run(text: &str, mode: &str, filter: &str, seed: u64) -> RunResult {
    let o = |p: &str, v: &str| Override { path: format!("robots.follower.track.{p}"), value: v.into() };
    let s = scenario::parse(text, "own", &[o("mode", mode), o("mirror_filter", filter)], Some(seed))
        .expect("valid");
    simulate(&s, 1).expect("runs")
}

fn polygon(c: (f64, f64), r: f64, n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|k| {
            let a = -2.0 * std::f64::consts::PI * k as f64 / n as f64;
            (c.0 + r * a.cos(), c.1 + r * a.sin())
        })
        .collect()
}

/// Contacts 0, the target hardly lost, path deviation RMS under 12 mm and, with
/// `beat_paper`, smaller than the paper's follower's.
fn check(name: &str, text: &str, beat_paper: bool) {
    for seed in [1, 2] {
        let path = run(text, "path", "gated", seed);
        let paper = run(text, "pursuit", "farther", seed);
        let m = |r: &RunResult, k: &str| r.metric("follower", k).expect(k);
        assert_eq!(m(&path, "contacts"), 0.0, "{name} seed {seed}: follower contacts");
        assert_eq!(path.metric("leader", "contacts"), Some(0.0), "{name} seed {seed}: leader contacts");
        assert!(m(&path, "target_lost_fraction") < 0.01, "{name} seed {seed}");
        let (a, b) = (m(&path, "path_deviation_rms_m"), m(&paper, "path_deviation_rms_m"));
        assert!(
            a < 0.012 && (a < b || !beat_paper),
            "{name} seed {seed}: path deviation {a} vs the paper's {b}"
        );
    }
}

#[test]
fn curved_wall() {
    // a 0.9 m room whose right side is a half-circle of radius 0.45 m (24 sides)
    let mut room = vec![(0.0, 0.0), (0.9, 0.0)];
    room.extend((1..24).map(|k| {
        let a = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * k as f64 / 24.0;
        (0.9 + 0.45 * a.cos(), 0.45 + 0.45 * a.sin())
    }));
    room.extend([(0.9, 0.9), (0.0, 0.9)]);
    check("curved wall", &arena(&[room], (0.4, 0.085)), true);
}

#[test]
fn square_and_round_pillars() {
    let room = vec![(-0.9, -0.7), (0.9, -0.7), (0.9, 0.7), (-0.9, 0.7)];
    let square = vec![(-0.2, 0.2), (0.2, 0.2), (0.2, -0.2), (-0.2, -0.2)];
    // round convex corners the two followers are alike (the pursuit follower cuts
    // inside, path following rounds the corner off a little)
    check("square pillar", &arena(&[room.clone(), square], (0.0, 0.285)), false);
    check("round pillar", &arena(&[room, polygon((0.0, 0.0), 0.3, 32)], (0.0, 0.385)), true);
}

#[test]
fn thin_free_standing_wall() {
    // an 80 cm wall of no thickness, the leader circling it (wall on its left): two
    // hairpin turns round the ends per lap, where only mirrors off the far side may
    // reach the follower
    check("thin wall", &arena_with(&[vec![(0.3, 0.5), (1.1, 0.5)]], false, "left", (0.6, 0.415)), true);
}

#[test]
fn acute_corner_does_not_trap_the_follower() {
    // a room with a 45 degree corner: between its two walls the stronger IR side
    // alternates; the follower must not dither there but keep up with its leader
    // (a quarter lap is about 90 cm: a trapped follower falls a lap behind)
    let room = vec![(0.0, 0.0), (1.2, 0.0), (0.3, 0.9), (0.0, 0.9)];
    let text = arena(&[room], (0.3, 0.085));
    let o = |p: &str, v: &str| Override { path: p.into(), value: v.into() };
    for seed in [1, 5] {
        let overrides = [
            o("robots.follower.track.mode", "path"),
            o("robots.follower.track.mirror_filter", "gated"),
            o("experiment.duration_s", "90"),
        ];
        let s = scenario::parse(&text, "own", &overrides, Some(seed)).expect("valid");
        let path = simulate(&s, 1).expect("runs");
        let laps = |robot: &str| path.metric(robot, "laps").expect("laps");
        assert!(
            laps("follower") > laps("leader") - 0.25,
            "seed {seed}: follower {} laps, leader {}",
            laps("follower"),
            laps("leader")
        );
    }
}
