//! Same inputs give byte-identical outputs, whatever the thread count.

use crate::common::{TempDir, read, run_ok, shipped};
use std::path::Path;

const COMPARED: [&str; 4] = ["summary.json", "trajectory.csv", "detections.csv", "trajectory.svg"];

#[track_caller]
fn assert_same(a: &Path, b: &Path, what: &str) {
    for f in COMPARED {
        assert!(
            read(&a.join(f)) == read(&b.join(f)),
            "{what}: {f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

#[test]
fn fig5_is_deterministic_across_runs_and_threads() {
    let tmp = TempDir::new("det");
    let fig5 = shipped("paper-fig5.toml");
    let short = ["--set", "experiment.duration_s=5"];
    let run = |dir: &str, extra: &[&str]| {
        let out = tmp.join(dir);
        let args: Vec<&str> = short.iter().chain(extra).copied().collect();
        run_ok(&fig5, &out, &args);
        out
    };
    let first = run("first", &["--seed", "11"]);
    let second = run("second", &["--seed", "11"]);
    assert_same(&first, &second, "same seed, two runs");

    let one = run("threads1", &["--seed", "11", "--threads", "1"]);
    let two = run("threads2", &["--seed", "11", "--threads", "2"]);
    assert_same(&one, &two, "--threads 1 vs --threads 2");
    assert_same(&first, &one, "default threads vs --threads 1");

    let other = run("other-seed", &["--seed", "12", "--no-plots"]);
    assert!(
        read(&first.join("trajectory.csv")) != read(&other.join("trajectory.csv")),
        "another seed gives the same trajectory.csv"
    );
}
