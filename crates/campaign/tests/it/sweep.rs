//! Sweeps of paper-fig4 (2 s runs, a 2 × 2 grid × 2 seeds): results.csv is the same
//! for any number of jobs and any shard split, and a sweep resumes without losing
//! or duplicating runs.

use std::fs;
use std::path::{Path, PathBuf};
use wallfollow_campaign::{self as sweep, Quiet, Shard, Spec, SweepOptions};

struct Tmp(PathBuf);

impl Tmp {
    fn new(tag: &str) -> Tmp {
        let p = std::env::temp_dir().join(format!("wallfollow-it-sweep-{}-{tag}", std::process::id()));
        let _ = fs::remove_dir_all(&p);
        fs::create_dir_all(&p).unwrap();
        Tmp(p)
    }
    fn join(&self, p: &str) -> PathBuf {
        self.0.join(p)
    }
}

impl Drop for Tmp {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

fn spec(tmp: &Tmp) -> Spec {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-fig4.toml");
    let text = format!(
        r#"base = {:?}
seeds = [3, 1]
[grid]
"experiment.duration_s" = [2.0]
"robots.leader.wall_follow.distance_m" = [0.05, 0.06]
"media.rab.bearing_noise_deg" = [1.0, 3.0]
"#,
        base.display().to_string()
    );
    let p = tmp.join("fig4-sweep.toml");
    fs::write(&p, text).unwrap();
    Spec::load(&p).unwrap()
}

fn run(spec: &Spec, out: &Path, jobs: usize, shard: Shard) -> sweep::SweepReport {
    let opts = SweepOptions { jobs, shard, ..SweepOptions::default() };
    sweep::run_sweep(spec, out, &opts, &Quiet).unwrap()
}

fn read(p: &Path) -> String {
    fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn same_results_for_any_jobs_and_shards() {
    let tmp = Tmp::new("jobs");
    let s = spec(&tmp);
    assert_eq!(s.runs(), 8);
    let one = run(&s, &tmp.join("jobs1"), 1, Shard::ALL);
    assert_eq!((one.runs, one.ran, one.failed), (8, 8, 0));
    run(&s, &tmp.join("jobs2"), 2, Shard::ALL);
    let csv = read(&tmp.join("jobs1/results.csv"));
    assert_eq!(csv, read(&tmp.join("jobs2/results.csv")), "--jobs 1 vs --jobs 2");

    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 9);
    assert!(
        lines[0].starts_with(
            "run,experiment.duration_s,robots.leader.wall_follow.distance_m,media.rab.bearing_noise_deg,seed,leader.contacts,leader.laps,"
        ),
        "{}",
        lines[0]
    );
    assert!(lines[0].ends_with(",status,error"));
    assert!(!lines[0].contains("controller"), "strings are not metrics");
    // row-major grid, seeds in the spec's order
    assert!(lines[1].starts_with("0000,2.0,0.05,1.0,3,") && lines[1].ends_with(",ok,"), "{}", lines[1]);
    assert!(lines[2].starts_with("0001,2.0,0.05,1.0,1,") && lines[2].ends_with(",ok,"), "{}", lines[2]);
    assert!(lines[3].starts_with("0002,2.0,0.05,3.0,3,") && lines[3].ends_with(",ok,"), "{}", lines[3]);
    assert!(lines[8].starts_with("0007,2.0,0.06,3.0,1,") && lines[8].ends_with(",ok,"), "{}", lines[8]);

    // two shards (and three), merged: byte-identical
    for n in [2, 3] {
        let dirs: Vec<PathBuf> = (0..n).map(|k| tmp.join(&format!("s{n}-shard-{k}"))).collect();
        for (k, d) in dirs.iter().enumerate() {
            let r = run(&s, d, 1, Shard { k, n });
            assert_eq!(r.runs, (8 + n - 1 - k) / n);
        }
        let merged = tmp.join(&format!("merged{n}"));
        let m = sweep::merge(&dirs, &merged).unwrap();
        assert_eq!((m.runs, m.failed), (8, 0));
        assert_eq!(csv, read(&merged.join("results.csv")), "{n} shards merged");
        // the merged directory is a complete sweep: running it again runs nothing
        let again = run(&s, &merged, 2, Shard::ALL);
        assert_eq!((again.ran, again.skipped), (0, 8));
        assert_eq!(csv, read(&merged.join("results.csv")));
    }

    // merge refuses a missing shard and a duplicated one
    let e = sweep::merge(&[tmp.join("s2-shard-0")], &tmp.join("m-missing")).unwrap_err();
    assert!(e.is_input() && e.to_string().contains("4 of 8 runs missing"), "{e}");
    assert!(!tmp.join("m-missing/results.csv").exists(), "nothing written on error");
    let e = sweep::merge(
        &[tmp.join("s2-shard-0"), tmp.join("s2-shard-1"), tmp.join("jobs1")],
        &tmp.join("m-dup"),
    )
    .unwrap_err();
    assert!(e.is_input() && e.to_string().contains("present in two inputs"), "{e}");
}

#[test]
fn resumes_after_losing_rows_of_the_journal() {
    let tmp = Tmp::new("resume");
    let s = spec(&tmp);
    let out = tmp.join("out");
    run(&s, &out, 2, Shard::ALL);
    let csv = read(&out.join("results.csv"));
    let journal = read(&out.join("journal.jsonl"));
    let lines: Vec<&str> = journal.lines().collect();
    assert_eq!(lines.len(), 8);

    // keep 3 whole lines and half of the fourth, as a crash would leave it
    let mut cut: String = lines[..3].iter().map(|l| format!("{l}\n")).collect();
    cut.push_str(&lines[3][..lines[3].len() / 2]);
    fs::write(out.join("journal.jsonl"), cut).unwrap();
    fs::write(out.join("results.csv"), "stale\n").unwrap();
    let r = run(&s, &out, 2, Shard::ALL);
    assert_eq!((r.skipped, r.ran, r.failed), (3, 5, 0));
    assert_eq!(csv, read(&out.join("results.csv")), "resumed results equal an uninterrupted sweep");
    let journal = read(&out.join("journal.jsonl"));
    assert_eq!(journal.lines().count(), 8, "no duplicates, torn line gone");
    assert!(journal.lines().all(|l| l.starts_with('{') && l.ends_with('}')));

    // nothing left to do
    let r = run(&s, &out, 1, Shard::ALL);
    assert_eq!((r.skipped, r.ran), (8, 0));
    assert_eq!(csv, read(&out.join("results.csv")));
    let timing = read(&out.join("timing.csv"));
    assert_eq!(timing.lines().count(), 9);
    assert!(timing.starts_with("run,status,host,setup_s,sim_s\n"));
}
