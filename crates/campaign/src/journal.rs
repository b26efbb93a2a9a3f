//! What a sweep writes: the journal of finished runs (the source of truth, one line
//! per run, appended with one write and one `fsync`), the manifest, and results.csv
//! and timing.csv rebuilt from the journal and replaced atomically.
//!
//! A crash (kill -9 included) can tear at most the journal's last line: it is
//! ignored on reading and cut off before appending again, so the run it described
//! is simply run again. results.csv is only ever replaced by a rename, so it always
//! holds whole rows.

use std::collections::{BTreeMap, BTreeSet};
use std::fs::{self, File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use super::{SweepError, io_err};

/// File names inside a sweep's output directory.
pub const MANIFEST: &str = "sweep.json";
/// The journal.
pub const JOURNAL: &str = "journal.jsonl";
/// The results table.
pub const RESULTS: &str = "results.csv";
/// Time spent per run.
pub const TIMING: &str = "timing.csv";

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// It ran to the end; its metrics are recorded.
    Ok,
    /// Its scenario was invalid at this grid point, the simulator refused it or it
    /// panicked; the error is recorded.
    Failed,
}

impl Status {
    /// `ok` or `failed`, as in results.csv.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Failed => "failed",
        }
    }
}

/// One finished run: a line of the journal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Run id (zero-padded index).
    pub run: String,
    /// Run index.
    pub index: usize,
    /// Seed.
    pub seed: u64,
    /// Labels of the grid values, one per parameter.
    pub params: Vec<String>,
    /// How it ended.
    pub status: Status,
    /// The error of a failed run, one line.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Metrics by group (robot name, `convoy`): objects of numbers, booleans and
    /// nested objects.
    #[serde(default)]
    pub metrics: Map<String, Value>,
    /// Host that ran it (timing.csv only).
    #[serde(default)]
    pub host: String,
    /// Seconds spent building the scenario (timing.csv only).
    #[serde(default)]
    pub setup_s: f64,
    /// Seconds spent simulating (timing.csv only).
    #[serde(default)]
    pub sim_s: f64,
}

/// A sweep output directory's `sweep.json`: which sweep (and shard) it holds, and
/// what results.csv's columns are made of.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Manifest {
    /// Format version, 1.
    pub format: u32,
    /// [`super::Spec::fingerprint`] of the sweep.
    pub fingerprint: String,
    /// The spec file, as given when the directory was made.
    pub spec: String,
    /// The base scenario file.
    pub base: String,
    /// Runs in the whole sweep.
    pub runs: usize,
    /// The slice of the sweep this directory holds, `K/N` (`0/1`: all of it).
    pub shard: String,
    /// Grid parameters (column names).
    pub params: Vec<String>,
    /// Robots of the base scenario, in order (the order of metric columns).
    pub robots: Vec<String>,
}

impl Manifest {
    /// Reads `dir/sweep.json`; `Ok(None)` if there is none.
    ///
    /// # Errors
    /// [`SweepError::Io`] if it cannot be read, [`SweepError::OutDir`] if it is not a
    /// manifest.
    pub fn read(dir: &Path) -> Result<Option<Manifest>, SweepError> {
        let path = dir.join(MANIFEST);
        let text = match fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(io_err(&path)(e)),
        };
        serde_json::from_str(&text).map(Some).map_err(|e| SweepError::OutDir {
            dir: dir.to_path_buf(),
            message: format!("{MANIFEST} is not a sweep manifest: {e}"),
        })
    }

    /// Writes `dir/sweep.json` atomically.
    ///
    /// # Errors
    /// [`SweepError::Io`].
    pub fn write(&self, dir: &Path) -> Result<(), SweepError> {
        let mut text = serde_json::to_string_pretty(self).map_err(|e| SweepError::Other(e.to_string()))?;
        text.push('\n');
        write_atomic(&dir.join(MANIFEST), text.as_bytes())
    }
}

/// The journal, open for appending.
#[derive(Debug)]
pub struct Journal {
    file: File,
    path: PathBuf,
}

/// Splits journal bytes into records: a last line without its newline (torn by a
/// crash) is ignored; returns the records, the length of the whole lines, and how
/// many whole lines could not be read.
pub fn parse_journal(bytes: &[u8]) -> (Vec<Record>, usize, usize) {
    let whole = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    let mut records = Vec::new();
    let mut bad = 0;
    for line in bytes[..whole].split(|&b| b == b'\n') {
        if line.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        match serde_json::from_slice::<Record>(line) {
            Ok(r) => records.push(r),
            Err(_) => bad += 1,
        }
    }
    (records, whole, bad)
}

/// Reads a journal without changing it (a missing file is empty).
///
/// # Errors
/// [`SweepError::Io`].
pub fn read_journal(path: &Path) -> Result<(Vec<Record>, usize), SweepError> {
    match fs::read(path) {
        Ok(bytes) => {
            let (records, _, bad) = parse_journal(&bytes);
            Ok((records, bad))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok((Vec::new(), 0)),
        Err(e) => Err(io_err(path)(e)),
    }
}

impl Journal {
    /// Opens (or creates) the journal at `path` for appending, cutting off a torn
    /// last line. Returns it with the records it holds and the number of unreadable
    /// lines (skipped: their runs are run again).
    ///
    /// # Errors
    /// [`SweepError::Io`].
    pub fn open(path: &Path) -> Result<(Journal, Vec<Record>, usize), SweepError> {
        let mut file =
            OpenOptions::new().read(true).append(true).create(true).open(path).map_err(io_err(path))?;
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes).map_err(io_err(path))?;
        let (records, whole, bad) = parse_journal(&bytes);
        if whole < bytes.len() {
            file.set_len(whole as u64).map_err(io_err(path))?;
            file.sync_all().map_err(io_err(path))?;
        }
        Ok((Journal { file, path: path.to_path_buf() }, records, bad))
    }

    /// Appends a record as one line with a single write, then `fsync`s it.
    ///
    /// # Errors
    /// [`SweepError::Io`].
    pub fn append(&mut self, record: &Record) -> Result<(), SweepError> {
        self.append_all(std::slice::from_ref(record))
    }

    /// Appends records, one line each, with a single write, then `fsync`s them: a
    /// crash in between leaves whole lines and at most one torn last line.
    ///
    /// # Errors
    /// [`SweepError::Io`].
    pub fn append_all(&mut self, records: &[Record]) -> Result<(), SweepError> {
        let mut lines = Vec::with_capacity(records.len() * 1024);
        for r in records {
            serde_json::to_writer(&mut lines, r).map_err(|e| SweepError::Other(e.to_string()))?;
            lines.push(b'\n');
        }
        self.file.write_all(&lines).map_err(io_err(&self.path))?;
        self.file.sync_data().map_err(io_err(&self.path))
    }
}

/// Writes `bytes` to `path` atomically ([`wallfollow_fsio::write_atomic`]): readers
/// see the old file or the new one, never a part.
///
/// # Errors
/// [`SweepError::Io`].
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
    wallfollow_fsio::write_atomic(path, bytes).map_err(io_err(path))
}

/// The flattened metric cells of a record: `group.metric` (nested objects joined
/// with dots) to the cell text.
fn cells(record: &Record) -> BTreeMap<(String, String), String> {
    fn walk(prefix: &str, v: &Value, group: &str, out: &mut BTreeMap<(String, String), String>) {
        match v {
            Value::Object(m) => {
                for (k, v) in m {
                    let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                    walk(&key, v, group, out);
                }
            }
            Value::Number(n) => {
                out.insert((group.to_owned(), prefix.to_owned()), n.to_string());
            }
            Value::Bool(b) => {
                out.insert((group.to_owned(), prefix.to_owned()), b.to_string());
            }
            Value::Null => {
                out.insert((group.to_owned(), prefix.to_owned()), String::new());
            }
            Value::String(_) | Value::Array(_) => {}
        }
    }
    let mut out = BTreeMap::new();
    for (group, v) in &record.metrics {
        walk("", v, group, &mut out);
    }
    out
}

/// Keeps what results.csv shows of a run's metrics: summary.json's `robots` objects
/// and `convoy`, with numbers, booleans and nulls only (strings such as the
/// controller kind are dropped).
pub fn metrics_of(summary: &Value) -> Map<String, Value> {
    fn keep(v: &Value) -> Option<Value> {
        match v {
            Value::Object(m) => {
                let kept: Map<String, Value> =
                    m.iter().filter_map(|(k, v)| keep(v).map(|v| (k.clone(), v))).collect();
                (!kept.is_empty()).then_some(Value::Object(kept))
            }
            Value::Number(_) | Value::Bool(_) | Value::Null => Some(v.clone()),
            Value::String(_) | Value::Array(_) => None,
        }
    }
    let mut out = Map::new();
    if let Some(Value::Object(robots)) = summary.get("robots") {
        for (name, m) in robots {
            if let Some(v) = keep(m) {
                out.insert(name.clone(), v);
            }
        }
    }
    if let Some(v) = summary.get("convoy").and_then(keep) {
        out.insert("convoy".to_owned(), v);
    }
    out
}

/// The metric columns of `records`: their union, robots in `robots` order first,
/// then other groups by name; metrics sorted within a group.
pub fn metric_columns<'a>(records: impl IntoIterator<Item = &'a Record>, robots: &[String]) -> Vec<String> {
    metric_keys(records, robots).into_iter().map(|(g, m)| format!("{g}.{m}")).collect()
}

/// [`metric_columns`] as (group, metric) pairs.
fn metric_keys<'a>(
    records: impl IntoIterator<Item = &'a Record>,
    robots: &[String],
) -> Vec<(String, String)> {
    let rank = |g: &str| robots.iter().position(|r| r == g).unwrap_or(robots.len());
    let mut set = BTreeSet::new();
    for r in records {
        for (group, metric) in cells(r).into_keys() {
            set.insert((rank(&group), group, metric));
        }
    }
    set.into_iter().map(|(_, g, m)| (g, m)).collect()
}

fn csv_writer() -> csv::Writer<Vec<u8>> {
    csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(Vec::new())
}

fn csv_bytes(w: csv::Writer<Vec<u8>>) -> Result<Vec<u8>, SweepError> {
    w.into_inner().map_err(|e| SweepError::Other(format!("csv: {e}")))
}

/// results.csv's bytes for `records` (sorted here by index): `run`, the parameters,
/// `seed`, `status`, the metrics ([`metric_columns`]) and `error`.
///
/// # Errors
/// Only if the CSV writer fails (it writes to memory).
pub fn results_csv(records: &[&Record], params: &[String], robots: &[String]) -> Result<Vec<u8>, SweepError> {
    let mut sorted: Vec<&Record> = records.to_vec();
    sorted.sort_by_key(|r| r.index);
    let keys = metric_keys(sorted.iter().copied(), robots);
    let metrics: Vec<String> = keys.iter().map(|(g, m)| format!("{g}.{m}")).collect();
    let csv_err = |e: csv::Error| SweepError::Other(format!("csv: {e}"));
    let mut w = csv_writer();
    let mut header: Vec<&str> = vec!["run"];
    header.extend(params.iter().map(String::as_str));
    header.push("seed");
    header.extend(metrics.iter().map(String::as_str));
    header.extend(["status", "error"]);
    w.write_record(&header).map_err(csv_err)?;
    for r in sorted {
        let cells = cells(r);
        let mut row: Vec<String> = Vec::with_capacity(header.len());
        row.push(r.run.clone());
        for i in 0..params.len() {
            row.push(r.params.get(i).cloned().unwrap_or_default());
        }
        row.push(r.seed.to_string());
        for key in &keys {
            row.push(cells.get(key).cloned().unwrap_or_default());
        }
        row.push(r.status.as_str().to_owned());
        row.push(r.error.clone().unwrap_or_default());
        w.write_record(&row).map_err(csv_err)?;
    }
    csv_bytes(w)
}

/// timing.csv's bytes: `run,status,host,setup_s,sim_s` per run, sorted by index.
///
/// # Errors
/// Only if the CSV writer fails.
pub fn timing_csv(records: &[&Record]) -> Result<Vec<u8>, SweepError> {
    let mut sorted: Vec<&Record> = records.to_vec();
    sorted.sort_by_key(|r| r.index);
    let csv_err = |e: csv::Error| SweepError::Other(format!("csv: {e}"));
    let mut w = csv_writer();
    w.write_record(["run", "status", "host", "setup_s", "sim_s"]).map_err(csv_err)?;
    for r in sorted {
        w.write_record([
            r.run.as_str(),
            r.status.as_str(),
            r.host.as_str(),
            &format!("{:.6}", r.setup_s),
            &format!("{:.6}", r.sim_s),
        ])
        .map_err(csv_err)?;
    }
    csv_bytes(w)
}

/// Rewrites `dir/results.csv` and `dir/timing.csv` atomically from `records`.
///
/// # Errors
/// [`SweepError::Io`].
pub fn write_tables(
    dir: &Path,
    records: &[&Record],
    params: &[String],
    robots: &[String],
) -> Result<(), SweepError> {
    write_atomic(&dir.join(RESULTS), &results_csv(records, params, robots)?)?;
    write_atomic(&dir.join(TIMING), &timing_csv(records)?)
}

/// The name of this machine, for timing.csv.
pub fn host_name() -> String {
    for p in ["/proc/sys/kernel/hostname", "/etc/hostname"] {
        if let Ok(s) = fs::read_to_string(p) {
            let s = s.trim();
            if !s.is_empty() {
                return s.to_owned();
            }
        }
    }
    std::env::var("HOSTNAME").unwrap_or_else(|_| "unknown".to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn record(index: usize, status: Status, metrics: Value) -> Record {
        Record {
            run: format!("{index:04}"),
            index,
            seed: 10 + index as u64,
            params: vec!["none".into(), "a,b".into()],
            status,
            error: (status == Status::Failed).then(|| "boom, \"quoted\"".to_owned()),
            metrics: metrics.as_object().cloned().unwrap_or_default(),
            host: "h".into(),
            setup_s: 0.001,
            sim_s: 0.02,
        }
    }

    fn tmp(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("wallfollow-journal-{}-{tag}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn torn_last_line_is_ignored_and_cut_off() {
        let d = tmp("torn");
        let path = d.join(JOURNAL);
        let (mut j, recs, bad) = Journal::open(&path).unwrap();
        assert!(recs.is_empty() && bad == 0);
        let a = record(0, Status::Ok, json!({"leader": {"laps": 2.5}}));
        let b = record(1, Status::Failed, json!({}));
        j.append(&a).unwrap();
        j.append(&b).unwrap();
        drop(j);
        // a crash in the middle of the third line
        let mut bytes = fs::read(&path).unwrap();
        let full = bytes.len();
        bytes.extend_from_slice(br#"{"run":"0002","index":2,"se"#);
        fs::write(&path, &bytes).unwrap();
        assert_eq!(read_journal(&path).unwrap().0, [a.clone(), b.clone()]);
        let (mut j, recs, bad) = Journal::open(&path).unwrap();
        assert_eq!((recs, bad), (vec![a.clone(), b.clone()], 0));
        assert_eq!(fs::metadata(&path).unwrap().len() as usize, full, "torn line cut off");
        let c = record(2, Status::Ok, json!({"leader": {"laps": 1}}));
        j.append(&c).unwrap();
        assert_eq!(read_journal(&path).unwrap().0, [a, b, c]);
        // a garbled whole line is skipped and counted
        let mut bytes = fs::read(&path).unwrap();
        bytes.extend_from_slice(b"not json\n");
        fs::write(&path, &bytes).unwrap();
        assert_eq!(read_journal(&path).unwrap().1, 1);
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn csv_columns_in_fixed_order() {
        let robots = vec!["leader".to_owned(), "follower".to_owned()];
        let params = vec!["robots.follower.track.mirror_filter".to_owned(), "x".to_owned()];
        let r1 = record(
            1,
            Status::Ok,
            json!({"follower": {"zigzag": 0.5, "a": 1}, "convoy": {"gap": {"max": 0.1}}, "leader": {"laps": 2.0, "ok": true}}),
        );
        let r0 = record(0, Status::Failed, json!({}));
        let r2 = record(2, Status::Ok, json!({"leader": {"b_only_here": null}}));
        let csv = String::from_utf8(results_csv(&[&r1, &r2, &r0], &params, &robots).unwrap()).unwrap();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(
            lines[0],
            "run,robots.follower.track.mirror_filter,x,seed,leader.b_only_here,leader.laps,leader.ok,follower.a,follower.zigzag,convoy.gap.max,status,error"
        );
        assert_eq!(lines[1], "0000,none,\"a,b\",10,,,,,,,failed,\"boom, \"\"quoted\"\"\"");
        assert_eq!(lines[2], "0001,none,\"a,b\",11,,2.0,true,1,0.5,0.1,ok,");
        assert_eq!(lines[3], "0002,none,\"a,b\",12,,,,,,,ok,");
        assert_eq!(lines.len(), 4);
        assert!(csv.ends_with('\n') && !csv.contains('\r'));
        let timing = String::from_utf8(timing_csv(&[&r1, &r0]).unwrap()).unwrap();
        assert_eq!(timing.lines().next().unwrap(), "run,status,host,setup_s,sim_s");
        assert!(timing.lines().nth(1).unwrap().starts_with("0000,failed,h,"));
    }

    #[test]
    fn metrics_keep_numbers_only() {
        let s = json!({"robots": {"leader": {"laps": 2, "controller": "wall_follow", "n": {"x": 1.5}}, "f": {"c": "track"}}, "convoy": {"gap": 0.1}, "seed": 3});
        let m = metrics_of(&s);
        assert_eq!(Value::Object(m), json!({"leader": {"laps": 2, "n": {"x": 1.5}}, "convoy": {"gap": 0.1}}));
    }
}
