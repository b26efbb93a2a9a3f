//! `wallfollow fake-epuck`: starts, says where it listens, stops on SIGTERM with
//! its outputs written; bad `--robot` arguments are input errors.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

use crate::common::{TempDir, shipped, stderr, wallfollow};

#[test]
fn fake_epuck_prints_where_it_listens_and_stops_on_sigterm() {
    let dir = TempDir::new("fake");
    let out = dir.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_wallfollow"))
        .arg("fake-epuck")
        .arg(shipped("paper-fig5.toml"))
        .args(["--robot", "leader=pty", "--robot", "follower=tcp://127.0.0.1:0", "--lockstep", "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let first = lines.next().unwrap().unwrap();
    let second = lines.next().unwrap().unwrap();
    let path =
        first.strip_prefix("leader listening on serial:///dev/pts/").unwrap_or_else(|| panic!("{first}"));
    assert!(path.parse::<u32>().is_ok(), "{first}");
    let port =
        second.strip_prefix("follower listening on tcp://127.0.0.1:").unwrap_or_else(|| panic!("{second}"));
    assert!(port.parse::<u16>().unwrap() > 0, "{second}");
    let killed = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    let rest: Vec<String> = lines.map_while(Result::ok).collect();
    assert!(status.success(), "{status:?} {rest:?}");
    for f in ["summary.json", "trajectory.csv", "detections.csv", "commands.csv", "sensors.csv"] {
        assert!(out.join(f).exists(), "{f} missing; stdout {rest:?}");
    }
    assert!(rest.last().unwrap().contains("0 steps"), "{rest:?}");
}

#[test]
fn bad_robot_arguments_are_input_errors() {
    let dir = TempDir::new("fake-bad");
    let out = dir.join("out");
    let fig5 = shipped("paper-fig5.toml");
    let cases: [(&[&str], &str); 7] = [
        (
            &["--robot", "nobody=pty"],
            "--robot nobody: the scenario has no robot \"nobody\" (robots: leader, follower)",
        ),
        (&["--robot", "leader"], "--robot leader: expected NAME=URL"),
        (&["--robot", "leader=udp://x"], "--robot leader: \"udp://x\": unknown scheme"),
        (&["--robot", "leader=pty", "--robot", "leader=pty"], "--robot leader: linked twice"),
        (&["--robot", "leader=pty", "--fault", "leader=melt@1"], "--fault leader: \"melt@1\": unknown fault"),
        (&["--robot", "leader=pty", "--fault", "stall@1"], "--fault stall@1: expected NAME=SPEC"),
        (
            &["--robot", "leader=pty", "--fault", "follower=stall@1"],
            "--fault follower: robot \"follower\" is not served (served: leader)",
        ),
    ];
    for (args, want) in cases {
        let mut a: Vec<&std::ffi::OsStr> = vec!["fake-epuck".as_ref(), fig5.as_os_str()];
        a.extend(args.iter().map(std::ffi::OsStr::new));
        a.extend(["--out".as_ref(), out.as_os_str()]);
        let o = wallfollow(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        let err = stderr(&o);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
}
