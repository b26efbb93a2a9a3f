//! `--help` of the tool and of each subcommand.

use crate::common::{assert_success, stdout, wallfollow};

#[track_caller]
fn help(args: &[&str], mentions: &[&str]) {
    let o = wallfollow(args);
    assert_success(&o, &format!("{args:?}"));
    let text = stdout(&o);
    for m in mentions {
        assert!(text.contains(m), "{args:?} does not mention {m:?}:\n{text}");
    }
}

#[test]
fn help_mentions_subcommands_and_flags() {
    help(&["--help"], &["run", "validate", "Exit codes"]);
    help(&["help"], &["run", "validate"]);
    let run_flags = ["SCENARIO", "--out", "--seed", "--set", "--threads", "--no-logs", "--no-plots"];
    help(&["run", "--help"], &run_flags);
    help(&["help", "run"], &run_flags);
    help(&["robot", "--help"], &["SCENARIO", "--connect", "--out", "--lockstep", "--reconnect-s", "200 ms"]);
    help(&["validate", "--help"], &["SCENARIO", "--set"]);
    help(&["help", "validate"], &["SCENARIO", "--set"]);
    help(&["--version"], &["wallfollow"]);
}
