//! Robot names round-trip through the CSV logs whatever they hold: a name with a
//! comma or a quote is quoted by the writer and read back whole by a CSV reader,
//! and every row has the header's width.

use crate::common::{TempDir, run_ok, shipped};
use std::collections::BTreeSet;
use std::path::Path;

const LEADER: &str = "a,b";
const FOLLOWER: &str = "say \"hi\", then go";

/// paper-fig5 for 3 s, with the leader and the follower renamed.
fn renamed_fig5() -> String {
    let text = std::fs::read_to_string(shipped("paper-fig5.toml")).unwrap();
    let toml_str = |s: &str| format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""));
    let out = text
        .replace("duration_s = 120.0", "duration_s = 3.0")
        .replace("name = \"leader\"", &format!("name = {}", toml_str(LEADER)))
        .replace("name = \"follower\"", &format!("name = {}", toml_str(FOLLOWER)))
        .replace("target = \"leader\"", &format!("target = {}", toml_str(LEADER)));
    assert_ne!(out, text);
    out
}

/// The header and the records of a CSV file, read with the `csv` crate (which fails
/// on a row wider or narrower than the header).
fn read_csv(path: &Path) -> (Vec<String>, Vec<csv::StringRecord>) {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header = r.headers().unwrap().iter().map(str::to_owned).collect();
    let rows =
        r.records().collect::<Result<Vec<_>, _>>().unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (header, rows)
}

fn column(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"))
}

#[test]
fn names_with_commas_and_quotes_round_trip_through_the_logs() {
    let tmp = TempDir::new("csv-names");
    let scenario = tmp.write("renamed.toml", &renamed_fig5());
    let out = tmp.join("out");
    run_ok(&scenario, &out, &["--no-plots"]);
    let names: BTreeSet<&str> = [LEADER, FOLLOWER].into();

    let (header, rows) = read_csv(&out.join("trajectory.csv"));
    assert_eq!(header.len(), 13, "{header:?}");
    let robot = column(&header, "robot");
    let sender = column(&header, "steered_sender");
    let seen: BTreeSet<&str> = rows.iter().map(|r| &r[robot]).collect();
    assert_eq!(seen, names);
    assert_eq!(rows.len() % 2, 0, "one row per robot per step");
    assert!(rows.iter().any(|r| &r[sender] == LEADER), "the follower steers on the leader by its name");
    assert!(rows.iter().all(|r| r.len() == header.len()));

    let (header, rows) = read_csv(&out.join("detections.csv"));
    assert_eq!(header.len(), 11, "{header:?}");
    let robot = column(&header, "robot");
    let sender = column(&header, "sender");
    assert!(!rows.is_empty(), "the follower hears the leader");
    let receivers: BTreeSet<&str> = rows.iter().map(|r| &r[robot]).collect();
    let senders: BTreeSet<&str> = rows.iter().map(|r| &r[sender]).collect();
    assert!(receivers.is_subset(&names) && receivers.contains(FOLLOWER), "{receivers:?}");
    assert!(senders.is_subset(&names) && senders.contains(LEADER), "{senders:?}");

    // the raw text quotes the names, so a naive split would have miscounted
    let raw = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert!(raw.contains("\"a,b\"") && raw.contains("\"say \"\"hi\"\", then go\""));
}
