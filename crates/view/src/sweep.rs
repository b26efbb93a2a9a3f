//! A sweep directory's index page: results.csv as a sortable, filterable table
//! whose rows open each kept run's replay.

use serde::Serialize;
use std::path::{Path, PathBuf};

use crate::ViewError;
use crate::replay::{fill, html_escape, script_safe};

const TEMPLATE: &str = include_str!("../web/index.html");
const CSS: &str = include_str!("../web/replay.css");
const TABLE_JS: &str = include_str!("../web/table.js");
const INDEX_JS: &str = include_str!("../web/index.js");

/// Whether `dir` is a sweep's output directory (it has results.csv).
pub fn is_sweep_dir(dir: &Path) -> bool {
    dir.join("results.csv").is_file()
}

/// What [`write_sweep_index`] wrote.
#[derive(Debug, Clone)]
pub struct SweepIndex {
    /// The index page.
    pub path: PathBuf,
    /// Rows of results.csv.
    pub rows: usize,
    /// Replays written (one per kept run).
    pub replays: usize,
}

#[derive(Serialize)]
struct Data<'a> {
    title: String,
    viewer_version: &'static str,
    params: Vec<String>,
    columns: &'a [String],
    rows: &'a [Vec<String>],
    links: &'a [Option<String>],
}

fn sweep_err(path: &Path, line: Option<u64>, message: impl Into<String>) -> ViewError {
    ViewError::Sweep { path: path.to_path_buf(), line, message: message.into() }
}

/// The index page of a sweep: `columns` and `rows` of results.csv, the grid
/// parameters `params`, per row the relative link to its replay (if any).
pub fn sweep_html(
    title: &str,
    params: Vec<String>,
    columns: &[String],
    rows: &[Vec<String>],
    links: &[Option<String>],
) -> String {
    let data = Data {
        title: title.to_owned(),
        viewer_version: env!("CARGO_PKG_VERSION"),
        params,
        columns,
        rows,
        links,
    };
    let json = serde_json::to_string(&data).expect("the table serialises").replace('<', "\\u003c");
    fill(
        TEMPLATE,
        &[
            ("{{TITLE}}", &html_escape(title)),
            ("/*{{CSS}}*/", CSS),
            ("/*{{TABLE_JS}}*/", &script_safe(TABLE_JS)),
            ("/*{{INDEX_JS}}*/", &script_safe(INDEX_JS)),
            ("{{DATA}}", &json),
        ],
    )
}

/// Writes a replay for every kept run of the sweep in `dir` (`runs/<id>/replay.html`)
/// and the index page `out` (default `dir/index.html`).
pub fn write_sweep_index(dir: &Path, out: Option<&Path>) -> Result<SweepIndex, ViewError> {
    let results = dir.join("results.csv");
    let runs_dir = dir.join("runs");
    if !runs_dir.is_dir() {
        return Err(sweep_err(&runs_dir, None, "missing: run the sweep with --keep-runs to replay its runs"));
    }
    let params = read_params(&dir.join("sweep.json"))?;
    let mut rd = csv::Reader::from_path(&results).map_err(|e| sweep_err(&results, None, e.to_string()))?;
    let columns: Vec<String> = rd
        .headers()
        .map_err(|e| sweep_err(&results, Some(1), e.to_string()))?
        .iter()
        .map(str::to_owned)
        .collect();
    let run_col = columns
        .iter()
        .position(|c| c == "run")
        .ok_or_else(|| sweep_err(&results, Some(1), "no column \"run\" in the header"))?;
    for p in &params {
        if !columns.contains(p) {
            return Err(sweep_err(&results, Some(1), format!("no column for the grid parameter \"{p}\"")));
        }
    }
    let mut rows = Vec::new();
    let mut links = Vec::new();
    let mut replays = 0;
    for rec in rd.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map(|p| p.line());
            let msg = match e.kind() {
                csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
                    format!("{len} fields where the header has {expected_len}")
                }
                _ => e.to_string(),
            };
            sweep_err(&results, line, msg)
        })?;
        let id = &rec[run_col];
        let line = rec.position().map(|p| p.line());
        if id.is_empty() || id.contains(['/', '\\']) || id.starts_with('.') {
            return Err(sweep_err(&results, line, format!("run \"{}\" is not a run id", id.escape_debug())));
        }
        let run = runs_dir.join(id);
        let link = if run.join("summary.json").is_file() {
            crate::write_replay(&run, None)?;
            replays += 1;
            Some(format!("runs/{id}/replay.html"))
        } else {
            None
        };
        rows.push(rec.iter().map(str::to_owned).collect());
        links.push(link);
    }
    let title = format!(
        "{} - wallfollow sweep",
        dir.file_name().map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into_owned())
    );
    let html = sweep_html(&title, params, &columns, &rows, &links);
    let path = out.map_or_else(|| dir.join("index.html"), Path::to_path_buf);
    wallfollow_fsio::write_atomic(&path, html.as_bytes())
        .map_err(|source| ViewError::Write { path: path.clone(), source })?;
    Ok(SweepIndex { path, rows: rows.len(), replays })
}

/// The grid parameters named in sweep.json (none without one).
fn read_params(path: &Path) -> Result<Vec<String>, ViewError> {
    if !path.is_file() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(path).map_err(|e| sweep_err(path, None, e.to_string()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| sweep_err(path, None, e.to_string()))?;
    match v.get("params") {
        None => Ok(Vec::new()),
        Some(serde_json::Value::Array(a)) => a
            .iter()
            .map(|p| {
                p.as_str()
                    .map(str::to_owned)
                    .ok_or_else(|| sweep_err(path, None, "params: not a list of names"))
            })
            .collect(),
        Some(_) => Err(sweep_err(path, None, "params: not a list of names")),
    }
}
