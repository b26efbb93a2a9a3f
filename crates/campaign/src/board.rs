//! `wallfollow report board`: the board reception model measured (docs/model.md,
//! "The board model, measured"). Runs the grid of a sweep spec (by default
//! sweeps/board-lobe-period.toml: receiver lobe exponent × emission period ×
//! reflections, paper Fig. 5, its seeds), in parallel, and writes
//! docs/board-model.md; every figure in it comes from the runs.
//!
//! The spec is read by [`Spec`], as `wallfollow sweep` reads it, so the report and
//! the sweep run the same scenarios (same overrides, same seeds).

use crate::{Spec, SweepError};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;
use wallfollow_experiment::metrics;
use wallfollow_experiment::run::{RunResult, simulate};
use wallfollow_experiment::stats::{max, mean};
use wallfollow_fsio::write_atomic;

/// Grid parameter: the receivers' lobe exponent `k` (docs/model.md).
pub const LOBE: &str = "media.rab.board_lobe_exponent";
/// Grid parameter: the emission period, s (0: the control period).
pub const PERIOD: &str = "media.rab.board_emit_period_s";
/// Grid parameter: reflections on or off.
pub const REFLECTIONS: &str = "media.rab.reflections";

/// The runs behind the report.
#[derive(Debug, Clone)]
pub struct BoardStudy {
    /// The spec's seeds.
    pub seeds: Vec<u64>,
    /// One row per (lobe, period), in the spec's order: their labels, and the runs
    /// per seed with reflections (`[0]`) and without (`[1]`).
    pub rows: Vec<(String, String, [Vec<RunResult>; 2])>,
}

fn param_index(spec: &Spec, path: &str) -> Result<usize, SweepError> {
    spec.params.iter().position(|p| p.path == path).ok_or_else(|| SweepError::Spec {
        origin: spec.path.display().to_string(),
        line: None,
        key: format!("grid.{path:?}"),
        message: "`report board` needs this grid parameter".into(),
    })
}

/// The index of the level of `path` whose TOML value is `value`.
fn level_index(spec: &Spec, param: usize, value: &str) -> Result<usize, SweepError> {
    let p = &spec.params[param];
    p.levels.iter().position(|l| l.toml == value).ok_or_else(|| SweepError::Spec {
        origin: spec.path.display().to_string(),
        line: Some(p.line),
        key: format!("grid.{:?}", p.path),
        message: format!("`report board` needs the value {value}"),
    })
}

/// Runs every run of `spec` (its grid must have exactly the parameters [`LOBE`],
/// [`PERIOD`] and [`REFLECTIONS`], the latter with `true` and `false`), in parallel.
///
/// # Errors
/// [`SweepError::Spec`] for a grid of other parameters, [`SweepError::Scenario`]
/// for a scenario that cannot be built, [`SweepError::Other`] for a failed run.
pub fn run_board_study(spec: &Spec) -> Result<BoardStudy, SweepError> {
    let (lobe, period, refl) =
        (param_index(spec, LOBE)?, param_index(spec, PERIOD)?, param_index(spec, REFLECTIONS)?);
    if spec.params.len() != 3 {
        return Err(SweepError::Spec {
            origin: spec.path.display().to_string(),
            line: None,
            key: "grid".into(),
            message: format!("`report board` needs exactly the parameters {LOBE}, {PERIOD}, {REFLECTIONS}"),
        });
    }
    let on = [level_index(spec, refl, "true")?, level_index(spec, refl, "false")?];
    let n = spec.seeds.len();
    let results: Vec<RunResult> = (0..spec.runs())
        .into_par_iter()
        .map(|i| {
            let plan = spec.plan(i);
            let s = spec.scenario(plan.point, plan.seed).map_err(|e| SweepError::Scenario {
                origin: spec.path.display().to_string(),
                line: None,
                key: format!("point {}", plan.point),
                error: Box::new(e),
            })?;
            simulate(&s, 1).map_err(|e| SweepError::Other(format!("run {}: {e}", plan.id)))
        })
        .collect::<Result<_, _>>()?;
    let runs_of = |point: usize| results[point * n..(point + 1) * n].to_vec();
    let mut rows = Vec::new();
    for point in 0..spec.points() {
        let levels = spec.levels(point);
        if levels[refl] != on[0] {
            continue;
        }
        // the point with the same lobe and period and no reflections
        let other = (0..spec.points())
            .find(|&q| {
                let l = spec.levels(q);
                l[lobe] == levels[lobe] && l[period] == levels[period] && l[refl] == on[1]
            })
            .unwrap_or(point);
        rows.push((
            spec.params[lobe].levels[levels[lobe]].label.clone(),
            spec.params[period].levels[levels[period]].label.clone(),
            [runs_of(point), runs_of(other)],
        ));
    }
    Ok(BoardStudy { seeds: spec.seeds.clone(), rows })
}

fn vals(runs: &[RunResult], robot: &str, key: &str) -> Vec<f64> {
    runs.iter().filter_map(|r| r.metric(robot, key)).collect()
}

/// The largest `contacts` of any robot in any of `runs`.
fn most_contacts(runs: &[RunResult]) -> f64 {
    runs.iter()
        .flat_map(|r| r.summary.robots.values())
        .filter_map(|m| m.value("contacts"))
        .fold(0.0, f64::max)
}

/// The markdown of docs/board-model.md.
pub fn board_report_markdown(s: &BoardStudy, spec_name: &str, command: &str) -> String {
    let seeds: Vec<String> = s.seeds.iter().map(u64::to_string).collect();
    let scale = |key: &str| metrics::metric(key).scale;
    let unit = |key: &str| metrics::metric(key).unit;
    let mut md = String::new();
    let _ = writeln!(md, "# The board reception model, measured\n");
    let _ = writeln!(
        md,
        "Generated by `{command}`: do not edit by hand. The grid of `{spec_name}` (the runs of \
         `wallfollow sweep {spec_name}`), seeds {}: paper Fig. 5 with the paper's farther filter \
         and `reception = \"board\"`; the receivers' lobe exponent k, the emission period and \
         reflections varied (docs/model.md, \"The board model, measured\"). Zigzag, turn \
         reversals, target lost and the leader's straight wall error: mean over seeds; contacts: \
         largest over seeds, both reflection settings and both robots (metric definitions: \
         [model.md](model.md#metrics)).\n",
        seeds.join(", ")
    );
    let _ = writeln!(
        md,
        "| lobe k | period (s, 0 = control period) | follower zigzag ({}), reflections / none | \
         follower turn reversals ({}), reflections / none | follower target lost ({}), reflections | \
         leader straight wall error RMS ({}), reflections | contacts, largest (both robots) |\n\
         |---|---|---|---|---|---|---|",
        unit("zigzag_rms_m"),
        unit("turn_reversals_per_m"),
        unit("target_lost_fraction"),
        unit("straight_wall_distance_error_rms_m"),
    );
    for (lobe, period, [on, off]) in &s.rows {
        let m = |runs: &[RunResult], robot: &str, key: &str| mean(&vals(runs, robot, key)) * scale(key);
        let _ = writeln!(
            md,
            "| {lobe} | {period} | {:.1} / {:.1} | {:.1} / {:.1} | {:.0} | {:.1} | {} |",
            m(on, "follower", "zigzag_rms_m"),
            m(off, "follower", "zigzag_rms_m"),
            m(on, "follower", "turn_reversals_per_m"),
            m(off, "follower", "turn_reversals_per_m"),
            m(on, "follower", "target_lost_fraction"),
            m(on, "leader", "straight_wall_distance_error_rms_m"),
            max(&[most_contacts(on), most_contacts(off)]),
        );
    }
    md
}

/// Writes `docs`/board-model.md.
///
/// # Errors
/// [`SweepError::Io`] if the file cannot be written.
pub fn write_board_report(
    s: &BoardStudy,
    docs: &Path,
    spec_name: &str,
    command: &str,
) -> Result<(), SweepError> {
    std::fs::create_dir_all(docs).map_err(crate::io_err(docs))?;
    let path = docs.join("board-model.md");
    write_atomic(&path, board_report_markdown(s, spec_name, command).as_bytes()).map_err(crate::io_err(&path))
}

#[cfg(test)]
mod tests {
    use super::*;
    use wallfollow_experiment::scenario::Override;

    fn spec_file() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../sweeps/board-lobe-period.toml")
    }

    #[test]
    fn the_report_has_one_row_per_lobe_and_period_on_a_short_run() {
        let mut spec = Spec::load(&spec_file()).unwrap_or_else(|e| panic!("{e}"));
        // the shipped grid, shortened: one seed, 3 s
        spec.seeds = vec![1];
        spec.set.push((Override { path: "experiment.duration_s".into(), value: "3.0".into() }, 0));
        let study = run_board_study(&spec).unwrap_or_else(|e| panic!("{e}"));
        let md = board_report_markdown(&study, "sweeps/board-lobe-period.toml", "cmd");
        let rows: Vec<&str> = md.lines().filter(|l| l.starts_with("| ")).collect();
        assert_eq!(rows.len(), 1 + 9, "{md}");
        assert!(rows[0].starts_with("| lobe k | period"), "{md}");
        let mut keys = Vec::new();
        for row in &rows[1..] {
            let cells: Vec<&str> = row.trim_matches('|').split('|').map(str::trim).collect();
            assert_eq!(cells.len(), 7, "{row}");
            assert!(cells[2].contains(" / ") && cells[3].contains(" / "), "{row}");
            for c in &cells[2..] {
                for v in c.split(" / ") {
                    assert!(v.parse::<f64>().is_ok_and(f64::is_finite), "{row}: {v}");
                }
            }
            keys.push((cells[0].to_owned(), cells[1].to_owned()));
        }
        let want: Vec<(String, String)> = ["0.5", "1.0", "2.0"]
            .iter()
            .flat_map(|k| ["0.0", "0.064", "0.1"].iter().map(|p| ((*k).to_owned(), (*p).to_owned())))
            .collect();
        assert_eq!(keys, want);
        // deterministic
        let again = run_board_study(&spec).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(md, board_report_markdown(&again, "sweeps/board-lobe-period.toml", "cmd"));
    }

    #[test]
    fn a_grid_without_the_board_parameters_is_refused() {
        let dir = std::env::temp_dir().join(format!("wf-board-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("s.toml");
        let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-fig5.toml");
        std::fs::write(
            &p,
            format!("base = {:?}\nseeds = [1]\n[grid]\n\"media.rab.reflections\" = [true, false]\n", base),
        )
        .unwrap();
        let spec = Spec::load(&p).unwrap_or_else(|e| panic!("{e}"));
        let e = run_board_study(&spec).unwrap_err();
        assert!(e.is_input() && e.to_string().contains(LOBE), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
