//! Sim and link agree exactly (issue #17, docs/robots.md "Sim and link agree"):
//! `wallfollow fake-epuck --lockstep` serving a scenario's robots, driven by
//! `wallfollow robot --lockstep` over the real protocols, writes a ground truth
//! (trajectory.csv, summary.json, detections.csv) byte-identical to `wallfollow
//! run` of the same scenario and seed with `media.wire=epuck2`, which quantises
//! as the wire does; and different from plain `run`'s, by that quantisation.

use std::ffi::OsStr;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::{TempDir, assert_success, run_ok, shipped, wallfollow};

/// The files compared.
const GROUND_TRUTH: [&str; 3] = ["trajectory.csv", "summary.json", "detections.csv"];

/// Waits for `child` at most `limit`; kills it if it is still running then.
fn wait_or_kill(child: &mut Child, limit: Duration, what: &str) -> std::process::ExitStatus {
    let until = Instant::now() + limit;
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            return st;
        }
        if Instant::now() > until {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what} did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The first line where two files differ, for the failure message.
fn first_difference(a: &Path, b: &Path) -> String {
    let (a, b) = (std::fs::read_to_string(a).unwrap(), std::fs::read_to_string(b).unwrap());
    let mut n = 0;
    for (x, y) in a.lines().zip(b.lines()) {
        n += 1;
        if x != y {
            return format!("line {n}:\n  run:  {x}\n  link: {y}");
        }
    }
    format!("{} against {} lines", a.lines().count(), b.lines().count())
}

/// Runs `scenario` for `duration_s` over the links (every robot of `robots`
/// served at `url`, `pty` or a TCP address) and with `run`; returns the scratch
/// directory holding `sim/`, `fake/`, `robot/` and `ideal/` (plain `run`).
fn over_links_and_run(scenario: &str, duration_s: &str, robots: &[&str], url: &str) -> TempDir {
    let dir = TempDir::new(&format!("sim-link-{scenario}"));
    let s = shipped(scenario);
    let set = format!("experiment.duration_s={duration_s}");
    run_ok(&s, &dir.join("sim"), &["--set", &set, "--set", "media.wire=epuck2"]);
    run_ok(&s, &dir.join("ideal"), &["--set", &set]);
    let mut fake = Command::new(env!("CARGO_BIN_EXE_wallfollow"));
    fake.arg("fake-epuck").arg(&s).args(["--set", &set, "--lockstep", "--out"]).arg(dir.join("fake"));
    for r in robots {
        fake.args(["--robot", &format!("{r}={url}")]);
    }
    let mut fake = fake.stdout(Stdio::piped()).stderr(Stdio::null()).spawn().unwrap();
    let mut lines = BufReader::new(fake.stdout.take().unwrap()).lines();
    let mut connect: Vec<String> = Vec::new();
    for _ in robots {
        let line = lines.next().expect("the fake said where it listens").unwrap();
        let (name, at) = line.split_once(" listening on ").unwrap_or_else(|| panic!("{line}"));
        connect.extend(["--connect".to_owned(), format!("{name}={at}")]);
    }
    let robot_out = dir.join("robot");
    let mut args: Vec<&OsStr> = vec!["robot".as_ref(), s.as_os_str(), "--set".as_ref()];
    args.extend([OsStr::new(&set), OsStr::new("--lockstep"), OsStr::new("--out"), robot_out.as_os_str()]);
    args.extend(connect.iter().map(OsStr::new));
    let o = wallfollow(&args);
    assert_success(&o, "wallfollow robot --lockstep");
    let st = wait_or_kill(&mut fake, Duration::from_secs(60), "fake-epuck");
    assert!(st.success(), "fake-epuck: {st:?}");
    // every period went through: a fault would stop a robot and break the identity
    let link = std::fs::read_to_string(dir.join("robot/link.csv")).unwrap();
    assert!(link.lines().skip(1).all(|l| l.ends_with(",ok")), "link faults:\n{link}");
    dir
}

/// The ground truth of the links equals `run --set media.wire=epuck2`'s, byte for
/// byte, and differs from plain `run`'s.
fn assert_agree(dir: &TempDir) {
    for f in GROUND_TRUTH {
        let (sim, fake) = (dir.join("sim").join(f), dir.join("fake").join(f));
        assert!(
            std::fs::read(&sim).unwrap() == std::fs::read(&fake).unwrap(),
            "{f}: the link path differs from run with wire = \"epuck2\" at {}",
            first_difference(&sim, &fake)
        );
    }
    let traj = |d: &str| std::fs::read(dir.join(d).join("trajectory.csv")).unwrap();
    assert_ne!(traj("ideal"), traj("fake"), "the wire's quantisation shows (or the test could not fail)");
}

#[test]
fn sim_and_link_agree_on_paper_fig5_over_ptys() {
    let dir = over_links_and_run("paper-fig5.toml", "6", &["leader", "follower"], "pty");
    assert_agree(&dir);
    // what was compared holds what only the driver's controllers know: their
    // modes and the R&B detections they steered on (through the status LEDs)
    let traj = std::fs::read_to_string(dir.join("fake/trajectory.csv")).unwrap();
    for want in [",leader,", ",wall_follow,", ",tracking,", ",leader,wall", ",leader,direct"] {
        assert!(traj.contains(want), "no {want:?} in the ground truth");
    }
    assert!(!traj.contains(",link,"), "a linked robot's mode was not known");
    assert_eq!(traj.lines().count(), 1 + 2 * 188, "6 s of 0.032 s periods, two robots");
}

#[test]
fn sim_and_link_agree_on_the_ir_leader_over_tcp() {
    let dir = over_links_and_run("ir-leader.toml", "5", &["leader"], "tcp://127.0.0.1:0");
    assert_agree(&dir);
    let traj = std::fs::read_to_string(dir.join("fake/trajectory.csv")).unwrap();
    assert!(traj.contains(",wall_follow,") && !traj.contains(",link,"));
}
