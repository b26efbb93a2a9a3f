//! `simulate_logged`: the logs of a run in memory are byte for byte the files
//! `run_to_dir` writes (world.json is `world_json`'s), and its result is the
//! same run's.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use wallfollow_experiment::run::{RunError, RunOptions, run_to_dir, simulate, simulate_logged, world_json};
use wallfollow_experiment::scenario::{self, Override};
use wallfollow_runlog::Source;

#[test]
fn logs_in_memory_are_the_files_of_run_to_dir() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-fig5.toml");
    let o = [Override { path: "experiment.duration_s".into(), value: "20".into() }];
    let s = scenario::load(&path, &o, Some(3)).unwrap();
    let dir = std::env::temp_dir().join(format!("wallfollow-logged-{}", std::process::id()));
    let on_disk = run_to_dir(&s, &dir, RunOptions { plots: false, ..Default::default() }).unwrap();
    let (result, logs) = simulate_logged(&s, 1, u64::MAX, &AtomicBool::new(false)).unwrap();
    let traj = std::fs::read(dir.join("trajectory.csv")).unwrap();
    let det = std::fs::read(dir.join("detections.csv")).unwrap();
    let ir = std::fs::read(dir.join("ir.csv")).unwrap();
    let world = std::fs::read_to_string(dir.join("world.json")).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(traj.len() > 100_000 && det.len() > 100_000, "{} {}", traj.len(), det.len());
    assert!(logs.trajectory_csv == traj, "trajectory.csv differs");
    assert!(logs.detections_csv == det, "detections.csv differs");
    assert!(logs.ir_csv == ir && ir.len() > 10_000, "ir.csv differs");
    assert_eq!(world_json(&s, Source::Simulation), world);
    assert_eq!(result.summary, on_disk.summary);
    assert_eq!(result.summary, simulate(&s, 1).unwrap().summary);
    assert!(result.paths.iter().all(|p| p.len() > 100), "paths are recorded");

    let e = simulate_logged(&s, 1, 1000, &AtomicBool::new(false)).unwrap_err();
    assert!(matches!(e, RunError::TooLarge { limit: 1000, .. }), "{e}");
    let e = simulate_logged(&s, 1, u64::MAX, &AtomicBool::new(true)).unwrap_err();
    assert!(matches!(e, RunError::Interrupted { step: 0, .. }), "{e}");
}
