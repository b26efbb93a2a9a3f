//! `[media] wire = "epuck2"` (issue #17): paper-fig5 with every reading and wheel
//! command passed through the e-puck2 wire's quantisation still shows the paper's
//! behaviour, runs the same on any thread count, and differs from the ideal wire
//! only by that quantisation (small changes of the metrics, not none).

use std::path::PathBuf;
use wallfollow_experiment::run::{RunResult, simulate};
use wallfollow_experiment::scenario::{self, Override, Scenario};
use wallfollow_sim::Wire;

fn fig5(wire: &str, duration_s: &str, seed: u64) -> Scenario {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-fig5.toml");
    let o = [
        Override { path: "media.wire".into(), value: format!("{wire:?}") },
        Override { path: "experiment.duration_s".into(), value: duration_s.into() },
    ];
    scenario::load(&path, &o, Some(seed)).expect("paper-fig5 loads")
}

#[test]
fn fig5_over_the_epuck2_wire_keeps_the_papers_behaviour() {
    for seed in [1, 2, 3] {
        let s = fig5("epuck2", "120", seed);
        assert_eq!(s.wire, Wire::Epuck2);
        let r = simulate(&s, 1).expect("runs");
        let m = |robot: &str, k: &str| r.metric(robot, k).expect(k);
        // finding (a): no contact with the paper's controllers
        for robot in ["leader", "follower"] {
            assert_eq!(m(robot, "contacts"), 0.0, "seed {seed}: {robot} contacts");
        }
        // the leader follows the walls within Fig. 4's bounds (tests/it/paper.rs)
        assert!(m("leader", "laps") >= 2.0, "seed {seed}");
        assert!(m("leader", "wall_distance_error_max_m") <= 0.025, "seed {seed}");
        // the follower tracks it: hardly ever lost, laps as many as the leader
        assert!(m("follower", "target_lost_fraction") < 0.02, "seed {seed}");
        assert!(m("follower", "spacing_error_rms_m") < 0.06, "seed {seed}");
        assert!((m("follower", "laps") - m("leader", "laps")).abs() < 0.1, "seed {seed}");
    }
}

#[test]
fn epuck2_wire_is_deterministic_across_thread_counts_and_not_ideal() {
    let s = fig5("epuck2", "20", 4);
    let runs: Vec<RunResult> = [1, 2, 3].iter().map(|&t| simulate(&s, t).expect("runs")).collect();
    for r in &runs[1..] {
        assert_eq!(r.summary, runs[0].summary);
        assert_eq!(r.paths, runs[0].paths);
        assert_eq!(r.final_poses, runs[0].final_poses);
    }
    let ideal = simulate(&fig5("ideal", "20", 4), 1).expect("runs");
    assert_ne!(ideal.final_poses, runs[0].final_poses, "the wire changes the run");
    // ... by little: the same path to within a few millimetres after 20 s
    for (a, b) in ideal.final_poses.iter().zip(&runs[0].final_poses) {
        let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        assert!(d < 0.05, "{a:?} vs {b:?}");
    }
}

#[test]
fn the_default_wire_is_ideal() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-fig5.toml");
    let s = scenario::load(&path, &[], None).expect("loads");
    assert_eq!(s.wire, Wire::Ideal);
    assert_eq!(fig5("ideal", "120", 7).wire, Wire::Ideal);
}
