//! `wallfollow export RUN_DIR --mcap FILE`: a run exported twice gives the same
//! bytes; every bad input exits 2 with one line naming the file (and the line),
//! and leaves nothing at FILE.

use crate::common::{TempDir, read, run_ok, shipped, stderr, stdout, wallfollow};
use std::fs;
use std::path::Path;

/// A short paper-fig5 run in `dir/run`.
fn fig5_run(dir: &TempDir) -> std::path::PathBuf {
    let run = dir.join("run");
    run_ok(&shipped("paper-fig5.toml"), &run, &["--set", "experiment.duration_s=1", "--no-plots"]);
    run
}

fn export(run: &Path, file: &Path) -> std::process::Output {
    wallfollow(["export".as_ref(), run.as_os_str(), "--mcap".as_ref(), file.as_os_str()])
}

/// Exit 2, one line on stderr that contains every one of `needles`, and no file
/// (nor temporary file) at `file`.
#[track_caller]
fn assert_refused(o: &std::process::Output, file: &Path, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in: {err}");
    }
    assert!(!file.exists(), "{} was written", file.display());
    if let Some(dir) = file.parent().filter(|d| d.is_dir()) {
        let tmp: Vec<_> = fs::read_dir(dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp-"))
            .collect();
        assert!(tmp.is_empty(), "temporary files left: {tmp:?}");
    }
}

#[test]
fn an_export_is_an_mcap_file_and_the_same_twice() {
    let d = TempDir::new("export-ok");
    let run = fig5_run(&d);
    let a = d.join("a.mcap");
    let o = export(&run, &a);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("messages on 13 channels"), "{}", stdout(&o));
    let bytes = read(&a);
    assert_eq!(&bytes[..8], b"\x89MCAP0\r\n", "the MCAP magic");
    assert_eq!(&bytes[bytes.len() - 8..], b"\x89MCAP0\r\n");
    let b = d.join("b.mcap");
    assert!(export(&run, &b).status.success());
    assert_eq!(bytes, read(&b), "the same run gives the same bytes");
}

#[test]
fn a_missing_run_directory_is_refused() {
    let d = TempDir::new("export-missing");
    let file = d.join("x.mcap");
    assert_refused(&export(&d.join("nope"), &file), &file, &["nope", "no such directory"]);
}

#[test]
fn a_directory_that_holds_no_run_is_refused() {
    let d = TempDir::new("export-notrun");
    fs::create_dir(d.join("empty")).unwrap();
    let file = d.join("x.mcap");
    assert_refused(&export(&d.join("empty"), &file), &file, &["empty", "not a run directory"]);
}

#[test]
fn a_malformed_csv_is_refused_naming_file_and_line() {
    let d = TempDir::new("export-csv");
    let run = fig5_run(&d);
    let traj = run.join("trajectory.csv");
    let text = fs::read_to_string(&traj).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[3] = lines[3].replacen(",leader,", ",leader,not-a-number-", 1);
    fs::write(&traj, lines.join("\n") + "\n").unwrap();
    let file = d.join("x.mcap");
    assert_refused(&export(&run, &file), &file, &["trajectory.csv:4:", "column x"]);

    fs::write(&traj, text).unwrap();
    let det = run.join("detections.csv");
    let mut t = fs::read_to_string(&det).unwrap();
    t.push_str("5.0,leader,0,follower,x,0.1,direct,,0,0,0\n");
    let n = t.lines().count();
    fs::write(&det, t).unwrap();
    assert_refused(&export(&run, &file), &file, &[&format!("detections.csv:{n}:"), "bearing_rad"]);
}

#[test]
fn an_unwritable_file_is_refused_and_an_old_file_kept() {
    let d = TempDir::new("export-out");
    let run = fig5_run(&d);
    // a missing directory
    let file = d.join("no/such/dir/x.mcap");
    assert_refused(&export(&run, &file), &file, &["no/such/dir/x.mcap"]);
    // a directory in the way: written to a temporary file, the rename fails, the
    // directory and what it holds stay
    let taken = d.join("taken.mcap");
    fs::create_dir(&taken).unwrap();
    fs::write(taken.join("keep"), b"keep").unwrap();
    let o = export(&run, &taken);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(stderr(&o).lines().count(), 1);
    assert!(stderr(&o).contains("taken.mcap"), "{}", stderr(&o));
    assert_eq!(read(&taken.join("keep")), b"keep");
    // an old file at FILE is replaced only by a whole new one
    let old = d.join("old.mcap");
    fs::write(&old, b"old").unwrap();
    let o = export(&d.join("nope"), &old);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(read(&old), b"old");
}
