//! The wall follower on its IR sensors (`sensing = "ir"`, issue #17): on paper-fig4
//! (scenarios/ir-leader.toml) it follows the walls without contact, with bounds
//! taken from what the paper's R&B leader (scenarios/paper-fig4.toml) achieves on
//! the same seeds; on arenas of our own and the shipped ones (curved walls, acute
//! corners, thin free-standing walls, pillars), alone, it makes no contact and
//! keeps up with the R&B leader at the same set point.

use std::path::{Path, PathBuf};
use wallfollow_experiment::run::{RunResult, simulate};
use wallfollow_experiment::scenario::{self, Override, Scenario};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn o(path: &str, value: &str) -> Override {
    Override { path: path.into(), value: value.into() }
}

fn run(path: &Path, overrides: &[Override], seed: u64) -> RunResult {
    let s = scenario::load(path, overrides, Some(seed)).unwrap_or_else(|e| panic!("{e}"));
    simulate(&s, 1).expect("runs")
}

fn m(r: &RunResult, key: &str) -> f64 {
    r.metric("leader", key).unwrap_or_else(|| panic!("no {key}"))
}

#[test]
fn ir_leader_follows_paper_fig4_without_contact_as_closely_as_the_rab_leader() {
    let ir_path = root().join("scenarios/ir-leader.toml");
    let s = scenario::load(&ir_path, &[], None).expect("loads");
    assert!(!s.robots[0].controller.needs_rab(), "the IR leader must not need the board");
    let seeds = [1, 2, 3];
    let rab: Vec<RunResult> =
        seeds.iter().map(|&k| run(&root().join("scenarios/paper-fig4.toml"), &[], k)).collect();
    let ir: Vec<RunResult> = seeds.iter().map(|&k| run(&ir_path, &[], k)).collect();
    let rab_max = rab.iter().map(|r| m(r, "wall_distance_error_max_m")).fold(0.0, f64::max);
    for (r, i) in rab.iter().zip(&ir) {
        assert_eq!(m(r, "contacts"), 0.0, "the R&B leader is the reference");
        assert_eq!(m(i, "contacts"), 0.0);
        // as far round the room (within 10 %) in the same time
        assert!(m(i, "laps") >= 0.9 * m(r, "laps"), "laps {} vs {}", m(i, "laps"), m(r, "laps"));
        // as close to its set point as the R&B leader to its own
        assert!(
            m(i, "wall_distance_error_rms_m") <= m(r, "wall_distance_error_rms_m"),
            "rms {} vs {}",
            m(i, "wall_distance_error_rms_m"),
            m(r, "wall_distance_error_rms_m")
        );
        assert!(m(i, "wall_distance_error_max_m") <= rab_max, "max {}", m(i, "wall_distance_error_max_m"));
        // never nearer the wall than half its set point
        assert!(m(i, "min_clearance_m") >= 0.015, "clearance {}", m(i, "min_clearance_m"));
    }
}

/// `s` with its robot `leader` only.
fn alone(mut s: Scenario) -> Scenario {
    let keep: Vec<bool> = s.robots.iter().map(|r| r.name == "leader").collect();
    let mut k = keep.iter();
    s.robots.retain(|_| *k.next().unwrap_or(&false));
    let mut k = keep.iter();
    s.world.robots.retain(|_| *k.next().unwrap_or(&false));
    s
}

#[test]
fn ir_leader_alone_keeps_up_with_the_rab_leader_on_other_arenas() {
    let arenas = [
        "crates/experiment/tests/it/arenas/round-pillar.toml",
        "crates/experiment/tests/it/arenas/square-pillar.toml",
        "crates/experiment/tests/it/arenas/cross.toml",
        "crates/experiment/tests/it/arenas/t-fin.toml",
        "scenarios/arenas/curved-room.toml",
        "scenarios/arenas/pillars.toml",
        "scenarios/arenas/thin-wall.toml",
        "scenarios/arenas/acute-37.toml",
    ];
    for a in arenas {
        let path = root().join(a);
        let go = |sensing: &str| {
            let ov = [
                o("experiment.duration_s", "60"),
                o("robots.leader.wall_follow.sensing", &format!("{sensing:?}")),
                o("robots.leader.wall_follow.distance_m", "0.03"),
            ];
            let s = scenario::load(&path, &ov, Some(2)).unwrap_or_else(|e| panic!("{a}: {e}"));
            simulate(&alone(s), 1).expect("runs")
        };
        let (rab, ir) = (go("rab"), go("ir"));
        assert_eq!(m(&ir, "contacts"), 0.0, "{a}");
        assert!(
            m(&ir, "laps") >= 0.8 * m(&rab, "laps"),
            "{a}: laps {} vs {}",
            m(&ir, "laps"),
            m(&rab, "laps")
        );
        // never lost: within 5 cm of its set point all along
        assert!(
            m(&ir, "wall_distance_error_max_m") <= 0.05,
            "{a}: max {}",
            m(&ir, "wall_distance_error_max_m")
        );
    }
}
