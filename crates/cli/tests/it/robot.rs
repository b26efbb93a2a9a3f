//! `wallfollow robot`: what it refuses before any link is opened (exit 2, one
//! line naming the robot or the argument, nothing written) and a link it cannot
//! open (exit 1).

use crate::common::{TempDir, shipped, stderr, wallfollow};

/// Runs `robot scenarios/paper-fig5.toml --out DIR ARGS...` and returns (exit
/// code, stderr, whether DIR was created).
fn robot(tag: &str, args: &[&str]) -> (Option<i32>, String, bool) {
    let tmp = TempDir::new(tag);
    let out = tmp.join("out");
    let fig5 = shipped("paper-fig5.toml");
    let mut all =
        vec!["robot".to_owned(), fig5.display().to_string(), "--out".into(), out.display().to_string()];
    all.extend(args.iter().map(|a| (*a).to_owned()));
    let o = wallfollow(&all);
    (o.status.code(), stderr(&o), out.exists())
}

#[test]
fn input_errors_exit_2_with_one_line_naming_the_robot_and_write_nothing() {
    let cases: [(&str, &[&str], &[&str]); 6] = [
        (
            "missing",
            &["--connect", "leader=serial:///dev/null"],
            &["robot follower", "no link", "--connect follower=URL"],
        ),
        ("not-name-url", &["--connect", "leader"], &["--connect \"leader\"", "NAME=URL"]),
        (
            "unknown",
            &["--connect", "leader=serial:///dev/a", "--connect", "folower=serial:///dev/b"],
            &["folower", "robots are: leader, follower"],
        ),
        (
            "twice",
            &["--connect", "leader=serial:///dev/a", "--connect", "leader=serial:///dev/b"],
            &["--connect leader", "twice"],
        ),
        (
            "rab-over-wifi",
            &["--connect", "leader=tcp://127.0.0.1:9", "--connect", "follower=serial:///dev/b"],
            &["robot leader", "range & bearing", "WiFi", "serial:///dev/rfcomm0"],
        ),
        (
            "bad-url",
            &["--connect", "leader=udp://x", "--connect", "follower=serial:///dev/b"],
            &["leader", "udp://x"],
        ),
    ];
    for (tag, args, mentions) in cases {
        let (code, err, wrote) = robot(tag, args);
        assert_eq!(code, Some(2), "{tag}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{tag}: one line: {err}");
        for m in mentions {
            assert!(err.contains(m), "{tag}: {err:?} should mention {m:?}");
        }
        assert!(!wrote, "{tag}: nothing written");
    }
}

#[test]
fn a_link_that_cannot_be_opened_exits_1_naming_robot_and_link() {
    let (code, err, _) = robot(
        "no-device",
        &[
            "--connect",
            "leader=serial:///dev/wallfollow-no-such-tty",
            "--connect",
            "follower=serial:///dev/null-x",
        ],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("robot leader") && err.contains("/dev/wallfollow-no-such-tty"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
}
