//! A run that produces a non-finite pose fails with `RunError::NonFinite` naming
//! the robot and the step, and writes nothing (issue #12, case 3). Scenario
//! validation makes this unreachable from a file, so the world is changed after
//! loading, as a program using the library could.

use std::fs;
use std::path::Path;
use std::sync::atomic::AtomicBool;
use wallfollow_experiment::run::{RunError, RunOptions, run_to_dir_until, simulate};
use wallfollow_experiment::scenario::{self, Scenario};

fn fig5_with_huge_wheels() -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-fig5.toml");
    let mut s = scenario::load(&path, &[], None).expect("paper-fig5 loads");
    s.duration_s = 1.0;
    // what `--set robots.leader.body.wheel_radius_m=1e308` did before validation
    // refused it: NaN poses for every leader row, exit 0
    s.world.robots[0].body.wheel_radius_m = 1e308;
    s
}

#[test]
fn a_non_finite_pose_fails_the_run_naming_robot_and_step() {
    let s = fig5_with_huge_wheels();
    match simulate(&s, 1) {
        Err(RunError::NonFinite { robot, what, step, steps }) => {
            assert_eq!((robot.as_str(), what.as_str(), step, steps), ("leader", "pose", 1, 31));
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
    let e = simulate(&s, 1).expect_err("fails");
    let msg = e.to_string();
    assert!(!msg.contains('\n'), "{msg}");
    assert!(
        msg.starts_with("robot \"leader\": pose is not finite at step 1 of 31: no output written"),
        "{msg}"
    );
}

#[test]
fn a_non_finite_run_leaves_the_output_folder_as_it_was() {
    let dir = std::env::temp_dir().join(format!("wallfollow-nonfinite-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).unwrap();
    fs::write(dir.join("summary.json"), "earlier run\n").unwrap();
    fs::write(dir.join("trajectory.csv"), "earlier log\n").unwrap();
    let s = fig5_with_huge_wheels();
    for logs in [true, false] {
        let opts = RunOptions { threads: 2, logs, plots: true, ..Default::default() };
        let e = run_to_dir_until(&s, &dir, opts, &AtomicBool::new(false)).expect_err("a NaN run fails");
        assert!(matches!(e, RunError::NonFinite { step: 1, .. }), "{e}");
        let mut names: Vec<String> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["summary.json", "trajectory.csv"], "no temporary or partial file is left");
        assert_eq!(fs::read_to_string(dir.join("summary.json")).unwrap(), "earlier run\n");
        assert_eq!(fs::read_to_string(dir.join("trajectory.csv")).unwrap(), "earlier log\n");
    }
    let _ = fs::remove_dir_all(&dir);
}

/// The estimate of the logs' size is close to what a run writes, a little above
/// (docs/scenarios.md, "Size of the outputs").
#[test]
fn the_output_estimate_is_close_to_the_logs_written() {
    use wallfollow_experiment::run::{estimate_output, run_to_dir};
    let dir = std::env::temp_dir().join(format!("wallfollow-estimate-{}", std::process::id()));
    for name in ["paper-fig4.toml", "paper-fig5.toml", "convoy-10.toml"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios").join(name);
        let mut s = scenario::load(&path, &[], None).expect("loads");
        s.duration_s = 20.0;
        let e = estimate_output(&s);
        let _ = fs::remove_dir_all(&dir);
        run_to_dir(&s, &dir, RunOptions { plots: false, ..Default::default() }).expect("runs");
        let size = |f: &str| fs::metadata(dir.join(f)).unwrap().len() as f64;
        let traj = e.trajectory_bytes as f64 / size("trajectory.csv");
        let det = e.detections_bytes as f64 / size("detections.csv");
        let ir = e.ir_bytes as f64 / size("ir.csv");
        assert!((1.0..1.4).contains(&traj), "{name}: trajectory estimate / actual = {traj}");
        assert!((0.7..2.5).contains(&det), "{name}: detections estimate / actual = {det}");
        assert!((1.0..1.6).contains(&ir), "{name}: ir estimate / actual = {ir}");
    }
    let _ = fs::remove_dir_all(&dir);
}

/// Issue #12, item 10: a run to a directory without plots keeps no path (the plot
/// paths were the memory that grew with the run); with plots it keeps one.
#[test]
fn a_run_without_plots_records_no_path() {
    use wallfollow_experiment::run::run_to_dir;
    let dir = std::env::temp_dir().join(format!("wallfollow-nopaths-{}", std::process::id()));
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-fig5.toml");
    let mut s = scenario::load(&path, &[], None).expect("loads");
    s.duration_s = 5.0;
    let _ = fs::remove_dir_all(&dir);
    let bare = run_to_dir(&s, &dir, RunOptions { logs: false, plots: false, ..Default::default() }).unwrap();
    assert!(bare.paths.iter().all(|p| p.len() == 1), "only the start point");
    let full = simulate(&s, 1).unwrap();
    assert!(full.paths.iter().all(|p| p.len() > 100), "a path for the plots");
    assert_eq!(bare.summary, full.summary, "the metrics do not depend on it");
    let _ = fs::remove_dir_all(&dir);
}
