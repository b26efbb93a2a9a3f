//! `wallfollow report compare` (issue #5): the paper's follower (pursuit + farther
//! filter) against pursuit + gated, path + farther and path + gated on paper-fig5
//! over several seeds, and convoys of growing length (string gains against N), with
//! the targets of the issue checked; the designs on paper-fig5 and the arenas again
//! on the board reception model, same seeds (issue #16, items 4 and 6). Writes
//! docs/compare.md and its figures.

use crate::metrics::{self, ConvoyMetrics};
use crate::report::ReportError;
use crate::run::{RunResult, simulate};
use crate::scenario::{self, Override, Scenario};
use crate::stats::{max, mean, quartiles};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;
use wallfollow_fsio::write_atomic;
use wallfollow_plot::{self as plot, BarPlot, Series, XyPlot};

/// The four follower designs compared.
pub const DESIGNS: [(&str, &str, &str); 4] = [
    ("pursuit + farther (paper)", "pursuit", "farther"),
    ("pursuit + gated", "pursuit", "gated"),
    ("path + farther", "path", "farther"),
    ("path + gated", "path", "gated"),
];

/// Metrics in the table (labels, units and scales from
/// [`METRICS`](crate::metrics::METRICS)).
const ROWS: [&str; 8] = [
    "zigzag_rms_m",
    "turn_reversals_per_m",
    "mirror_lock_fraction",
    "concave_path_deviation_max_m",
    "path_deviation_rms_m",
    "spacing_error_rms_m",
    "target_lost_fraction",
    "contacts",
];

/// A column or row title: the metric's label and its unit in brackets.
fn titled(key: &str) -> String {
    let m = metrics::metric(key);
    if m.unit.is_empty() { m.label.to_owned() } else { format!("{} ({})", m.label, m.unit) }
}

/// The row under the follower's zigzag: the leader's own zigzag (`zigzag_rms_m` of
/// the wall follower, docs/model.md#metrics), mm.
const LEADER_ZIGZAG: &str = "leader's own zigzag, what a follower driving straight scores (mm)";

/// Variants of path + gated on paper-fig5 that remove one source of error after
/// another, to show what limits the design: label and extra overrides.
pub const LIMITS: [(&str, &[(&str, &str)]); 3] = [
    ("no range noise", &[("media.rab.range_noise_sigma", "0")]),
    (
        "no range noise, follower's motors equal",
        &[("media.rab.range_noise_sigma", "0"), ("robots.follower.motor_gain", "[1.0, 1.0]")],
    ),
    (
        "no range or bearing noise, follower's motors equal",
        &[
            ("media.rab.range_noise_sigma", "0"),
            ("media.rab.bearing_noise_deg", "0"),
            ("robots.follower.motor_gain", "[1.0, 1.0]"),
        ],
    ),
];

/// Arenas of our own (scenarios/arenas/, file stems), where the paper's follower and
/// path + gated run with the same seeds: the designs must not be tuned to paper-fig5.
pub const ARENAS: [&str; 5] = ["curved-room", "pillars", "thin-wall", "acute-45", "acute-37"];

/// The designs run on the arenas of our own: the paper's and path + gated.
const ARENA_DESIGNS: [usize; 2] = [0, 3];

/// On the board model, path + gated once more with the tracker's blend correction
/// (`tracker.blended = true`, issue #16 item 6): what adapting the tracker to one
/// blended reading per frame does.
pub const ADAPTED: (&str, &str) =
    ("path + gated, tracker correcting the blend", "robots.follower.track.tracker.blended");

/// The runs behind the comparison.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// Seeds.
    pub seeds: Vec<u64>,
    /// paper-fig5 per design (in [`DESIGNS`] order), per seed.
    pub fig5: Vec<Vec<RunResult>>,
    /// Convoy lengths and, per length, the runs per seed (path + gated).
    pub convoys: Vec<(usize, Vec<RunResult>)>,
    /// paper-fig5 with path + gated per variant (in [`LIMITS`] order), per seed.
    pub limits: Vec<Vec<RunResult>>,
    /// Per arena of [`ARENAS`], per design of `ARENA_DESIGNS` (the paper's, path +
    /// gated), the runs per seed.
    pub arenas: Vec<Vec<Vec<RunResult>>>,
    /// The same paper-fig5 runs per design with the board reception model
    /// (`media.rab.reception = "board"`, same seeds; empty if not run), then path +
    /// gated with the [`ADAPTED`] tracker.
    pub board_fig5: Vec<Vec<RunResult>>,
    /// The same arena runs with the board reception model, each arena's designs
    /// followed by path + gated with the [`ADAPTED`] tracker (empty if not run).
    pub board_arenas: Vec<Vec<Vec<RunResult>>>,
}

fn design_overrides(mode: &str, filter: &str) -> Vec<Override> {
    vec![
        Override { path: "robots.follower.track.mode".into(), value: mode.into() },
        Override { path: "robots.follower.track.mirror_filter".into(), value: filter.into() },
    ]
}

/// The first `n` robots of a convoy scenario (each robot targets the one before it).
fn truncated(s: &Scenario, n: usize) -> Scenario {
    let mut t = s.clone();
    t.robots.truncate(n);
    t.world.robots.truncate(n);
    t
}

/// Runs the comparison: paper-fig5 per design and convoy-10 truncated to each
/// length, the limits of path + gated and the arenas of our own, all on the ideal
/// reception model, and the designs on paper-fig5 and the arenas again on the board
/// model (the same seeds), as `report paper` does.
pub fn run_comparison(scenarios: &Path, seeds: &[u64], lengths: &[usize]) -> Result<Comparison, ReportError> {
    run_comparison_with(scenarios, seeds, lengths, true)
}

/// [`run_comparison`], with the board model's runs only if `board`.
pub fn run_comparison_with(
    scenarios: &Path,
    seeds: &[u64],
    lengths: &[usize],
    board: bool,
) -> Result<Comparison, ReportError> {
    let fig5 = scenarios.join("paper-fig5.toml");
    let convoy = scenarios.join("convoy-10.toml");
    let board_set = super::paper::board_overrides();
    let adapted = || {
        let mut o = design_overrides("path", "gated");
        o.extend_from_slice(&board_set);
        o.push(Override { path: ADAPTED.1.into(), value: "true".into() });
        o
    };
    let fig5_jobs = |extra: &[Override], more: Option<Vec<Override>>| -> Result<Vec<Scenario>, ReportError> {
        let mut jobs = Vec::new();
        let mut sets: Vec<Vec<Override>> = DESIGNS
            .iter()
            .map(|(_, mode, filter)| {
                let mut o = design_overrides(mode, filter);
                o.extend_from_slice(extra);
                o
            })
            .collect();
        sets.extend(more);
        for o in &sets {
            for &seed in seeds {
                jobs.push(scenario::load(&fig5, o, Some(seed))?);
            }
        }
        Ok(jobs)
    };
    let arena_jobs =
        |extra: &[Override], more: Option<Vec<Override>>| -> Result<Vec<Scenario>, ReportError> {
            let mut jobs = Vec::new();
            for arena in ARENAS {
                let path = scenarios.join("arenas").join(format!("{arena}.toml"));
                let mut sets: Vec<Vec<Override>> = ARENA_DESIGNS
                    .iter()
                    .map(|&d| {
                        let (_, mode, filter) = DESIGNS[d];
                        let mut o = design_overrides(mode, filter);
                        o.extend_from_slice(extra);
                        o
                    })
                    .collect();
                sets.extend(more.clone());
                for o in &sets {
                    for &seed in seeds {
                        jobs.push(scenario::load(&path, o, Some(seed))?);
                    }
                }
            }
            Ok(jobs)
        };
    let mut jobs = fig5_jobs(&[], None)?;
    for &n in lengths {
        for &seed in seeds {
            jobs.push(truncated(&scenario::load(&convoy, &[], Some(seed))?, n));
        }
    }
    for (_, extra) in LIMITS {
        let mut o = design_overrides("path", "gated");
        o.extend(extra.iter().map(|&(path, value)| Override { path: path.into(), value: value.into() }));
        for &seed in seeds {
            jobs.push(scenario::load(&fig5, &o, Some(seed))?);
        }
    }
    jobs.extend(arena_jobs(&[], None)?);
    if board {
        jobs.extend(fig5_jobs(&board_set, Some(adapted()))?);
        jobs.extend(arena_jobs(&board_set, Some(adapted()))?);
    }
    let results: Vec<RunResult> = jobs.par_iter().map(|s| simulate(s, 1)).collect::<Result<_, _>>()?;
    let k = seeds.len();
    let mut chunks = results.chunks(k.max(1)).map(<[RunResult]>::to_vec);
    let fig5 = (0..DESIGNS.len()).filter_map(|_| chunks.next()).collect();
    let convoys = lengths.iter().filter_map(|&n| chunks.next().map(|c| (n, c))).collect();
    let limits = (0..LIMITS.len()).filter_map(|_| chunks.next()).collect();
    let arenas_of =
        |chunks: &mut dyn Iterator<Item = Vec<RunResult>>, per_arena: usize| -> Vec<Vec<Vec<RunResult>>> {
            ARENAS.iter().map(|_| (0..per_arena).filter_map(|_| chunks.next()).collect()).collect()
        };
    let arenas = arenas_of(&mut chunks, ARENA_DESIGNS.len());
    let (board_fig5, board_arenas) = if board {
        let f: Vec<Vec<RunResult>> = (0..DESIGNS.len() + 1).filter_map(|_| chunks.next()).collect();
        (f, arenas_of(&mut chunks, ARENA_DESIGNS.len() + 1))
    } else {
        (Vec::new(), Vec::new())
    };
    Ok(Comparison { seeds: seeds.to_vec(), fig5, convoys, limits, arenas, board_fig5, board_arenas })
}

/// The table of the four designs on paper-fig5 (`fig5`: per design, per seed).
fn design_table(md: &mut String, fig5: &[Vec<RunResult>], labels: &[&str]) {
    let _ = write!(md, "| follower |");
    for label in labels {
        let _ = write!(md, " {label} |");
    }
    let _ = writeln!(md, "\n|---{}|", "|---".repeat(labels.len()));
    for key in ROWS {
        let scale = metrics::metric(key).scale;
        // contacts: the largest over seeds and both robots, the rest means
        let title = if key == "contacts" { format!("{} (largest)", titled(key)) } else { titled(key) };
        let _ = write!(md, "| {title} |");
        for runs in fig5 {
            let v = vals(runs, "follower", key);
            if key == "contacts" {
                let _ = write!(md, " {} |", max(&v).max(max(&vals(runs, "leader", key))));
            } else {
                let _ = write!(md, " {:.2} |", mean(&v) * scale);
            }
        }
        let _ = writeln!(md);
        if key == "zigzag_rms_m" {
            let _ = write!(md, "| {LEADER_ZIGZAG} |");
            for runs in fig5 {
                let _ = write!(md, " {:.2} |", mean(&vals(runs, "leader", key)) * scale);
            }
            let _ = writeln!(md);
        }
    }
}

/// The designs on paper-fig5 and the arenas again, on the board reception model
/// (the same seeds; the targets below are the ideal model's).
fn board_section(md: &mut String, c: &Comparison) {
    let _ = writeln!(
        md,
        "## The board model\n\nThe same runs with `media.rab.reception = \"board\"`: one blended reading \
         per decoded frame, collisions, the e-puck2's IR at 20 Hz \
         ([model.md](model.md#the-board-reception-model)); the same seeds, mean over seeds (contacts: \
         largest). A mirror no longer arrives as a separate copy for the gated tracker to reject: it \
         pulls the one reading of each frame toward the wall. The last column is path + gated with the \
         tracker correcting each reading by the blend it predicts (`tracker.blended = true`; \
         [model.md](model.md#the-board-model-measured)); the other gated columns use the tracker as on \
         the ideal model, which expects separate copies.\n"
    );
    let mut labels: Vec<&str> = DESIGNS.iter().map(|d| d.0).collect();
    labels.push(ADAPTED.0);
    design_table(md, &c.board_fig5, &labels);
    if let Some(pg) = c.board_fig5.get(3) {
        let _ = writeln!(
            md,
            "\npath + gated: zigzag {:.2} mm, its leader's own {:.2} mm.\n",
            mean(&vals(pg, "follower", "zigzag_rms_m")) * 1e3,
            mean(&vals(pg, "leader", "zigzag_rms_m")) * 1e3
        );
    }
    if !c.board_arenas.is_empty() {
        let _ = writeln!(md, "### Arenas of our own (board model)\n");
        let mut labels: Vec<&str> = ARENA_DESIGNS.iter().map(|&d| DESIGNS[d].0).collect();
        labels.push(ADAPTED.0);
        arena_table(md, &c.board_arenas, &labels);
        let _ = writeln!(md);
    }
}

/// The table of the arenas of our own (`arenas`: per arena, per design of
/// `ARENA_DESIGNS`, per seed).
fn arena_table(md: &mut String, arenas: &[Vec<Vec<RunResult>>], labels: &[&str]) {
    let _ = writeln!(
        md,
        "| arena | follower | contacts, follower | contacts, leader | laps, follower / leader | {} | {} |\n\
         |---|---|---|---|---|---|---|",
        titled("path_deviation_rms_m"),
        titled("target_lost_fraction")
    );
    for (arena, designs) in ARENAS.iter().zip(arenas) {
        for (label, runs) in labels.iter().zip(designs) {
            let laps_share = runs
                .iter()
                .map(|r| {
                    let l = r.metric("leader", "laps").unwrap_or(f64::NAN);
                    r.metric("follower", "laps").unwrap_or(f64::NAN) / l.max(1e-9)
                })
                .fold(f64::INFINITY, f64::min);
            let _ = writeln!(
                md,
                "| {arena} | {label} | {} | {} | {:.2} | {:.1} | {:.1} |",
                max(&vals(runs, "follower", "contacts")),
                max(&vals(runs, "leader", "contacts")),
                laps_share,
                mean(&vals(runs, "follower", "path_deviation_rms_m")) * 1e3,
                max(&vals(runs, "follower", "target_lost_fraction")) * 100.0
            );
        }
    }
}

fn vals(runs: &[RunResult], robot: &str, key: &str) -> Vec<f64> {
    runs.iter().map(|r| r.metric(robot, key).unwrap_or(f64::NAN)).collect()
}

/// A metric of every robot (that has it) in every run.
fn every_robot<'a>(runs: &'a [RunResult], key: &'a str) -> impl Iterator<Item = f64> + 'a {
    runs.iter().flat_map(|r| r.summary.robots.values()).filter_map(move |m| m.value(key))
}

/// The fewest laps any robot made in any of the runs.
fn smallest_laps(runs: &[RunResult]) -> f64 {
    every_robot(runs, "laps").fold(f64::INFINITY, f64::min)
}

/// The most contacts any robot had in any of the runs.
fn most_contacts(runs: &[RunResult]) -> f64 {
    every_robot(runs, "contacts").fold(0.0, f64::max)
}

/// A convoy string gain of a run (NaN without a convoy or when infinite).
fn convoy_value(r: &RunResult, gain: fn(&ConvoyMetrics) -> Option<f64>) -> f64 {
    r.summary.convoy.as_ref().and_then(gain).unwrap_or(f64::NAN)
}

/// Writes docs/compare.md and docs/figures/compare-*.svg; returns the target checks
/// as (description, met).
pub fn write_comparison(
    c: &Comparison,
    docs: &Path,
    command: &str,
) -> Result<Vec<(String, bool)>, ReportError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ReportError::Io { path, source }
    };
    let figs = docs.join("figures");
    std::fs::create_dir_all(&figs).map_err(io(&figs))?;
    let mut md = String::new();
    let seeds: Vec<String> = c.seeds.iter().map(u64::to_string).collect();
    let _ = writeln!(md, "# Beyond the paper: follower designs compared\n");
    let _ = writeln!(
        md,
        "Generated by `{command}`: do not edit by hand. paper-fig5 with default noise, seeds {}; \
         mean over seeds (contacts: largest). Metric definitions: [model.md](model.md#metrics).\n",
        seeds.join(", ")
    );
    let labels: Vec<&str> = DESIGNS.iter().map(|d| d.0).collect();
    design_table(&mut md, &c.fig5, &labels);
    let _ = writeln!(
        md,
        "\nThe follower's zigzag is measured against the leader's trail, which wiggles itself: the \
         leader's own zigzag (its signed wall distance error on its straights, band-limited the \
         same way) is what a follower driving a straight line scores. A follower that follows the \
         trail copies part of the leader's longer waves and can score less; it cannot copy \
         millimetre wiggles it does not see through range & bearing noise. path + gated: {:.2} mm, \
         its leader's own {:.2} mm.",
        mean(&vals(&c.fig5[3], "follower", "zigzag_rms_m")) * 1e3,
        mean(&vals(&c.fig5[3], "leader", "zigzag_rms_m")) * 1e3
    );
    // bar charts of three key metrics
    let colors =
        [plot::default_color(0), plot::default_color(2), plot::default_color(3), plot::default_color(1)];
    let labels: Vec<&str> = DESIGNS.iter().map(|d| d.0).collect();
    for (key, title, file) in [
        ("zigzag_rms_m", None, "compare-zigzag"),
        ("concave_path_deviation_max_m", Some("path deviation at concave corners"), "compare-concave"),
        ("mirror_lock_fraction", None, "compare-mirror"),
    ] {
        let def = metrics::metric(key);
        let (label, scale, unit) = (title.unwrap_or(def.label), def.scale, def.unit);
        let pts: Vec<Vec<(f64, f64, f64, f64)>> = c
            .fig5
            .iter()
            .enumerate()
            .map(|(i, runs)| {
                let v: Vec<f64> = vals(runs, "follower", key).iter().map(|x| x * scale).collect();
                let (lo, hi) = quartiles(&v);
                vec![(i as f64, mean(&v), lo, hi)]
            })
            .collect();
        let series: Vec<Series> = labels
            .iter()
            .zip(&pts)
            .zip(colors)
            .map(|((l, p), color)| Series { label: l, color, points: p })
            .collect();
        let y = format!("{label} ({unit})");
        let bp = BarPlot { title: label, y_label: &y, categories: &labels, series: &series };
        let svg = plot::bar_svg(&bp).map_err(|e| crate::run::RunError::Plot(e.to_string()))?;
        let out = figs.join(format!("{file}.svg"));
        write_atomic(&out, svg.as_bytes()).map_err(io(&out))?;
        let _ = writeln!(md, "\n![{label}](figures/{file}.svg)");
    }
    // convoys
    let _ = writeln!(
        md,
        "\n## Convoys (path + gated, convoy-10.toml truncated to N robots)\n\n| N | string gain, path deviation | string gain, spacing | contacts (largest) | laps (smallest, any robot) |\n|---|---|---|---|---|"
    );
    let mut gd = Vec::new();
    let mut gs = Vec::new();
    for (n, runs) in &c.convoys {
        let d: Vec<f64> = runs.iter().map(|r| convoy_value(r, |c| c.string_gain_path_deviation)).collect();
        let s: Vec<f64> = runs.iter().map(|r| convoy_value(r, |c| c.string_gain_spacing)).collect();
        let contacts = most_contacts(runs);
        let laps = smallest_laps(runs);
        let g =
            |v: f64| if v.is_finite() { format!("{v:.2}") } else { "- (no follower of a follower)".into() };
        let _ = writeln!(md, "| {n} | {} | {} | {contacts} | {laps:.2} |", g(mean(&d)), g(mean(&s)));
        let (dl, dh) = quartiles(&d);
        let (sl, sh) = quartiles(&s);
        gd.push((*n as f64, mean(&d), dl, dh));
        gs.push((*n as f64, mean(&s), sl, sh));
    }
    let series = [
        Series { label: "path deviation", color: plot::default_color(2), points: &gd },
        Series { label: "spacing", color: plot::default_color(3), points: &gs },
    ];
    let xp = XyPlot {
        title: "string gains",
        x_label: "robots in the convoy",
        y_label: "max gamma_i",
        series: &series,
    };
    let svg = plot::xy_svg(&xp).map_err(|e| crate::run::RunError::Plot(e.to_string()))?;
    let out = figs.join("compare-convoy.svg");
    write_atomic(&out, svg.as_bytes()).map_err(io(&out))?;
    let _ = writeln!(md, "\n![string gains](figures/compare-convoy.svg)\n");
    // what limits path + gated
    let _ = writeln!(
        md,
        "## What limits path + gated\n\npaper-fig5 with path + gated, the same seeds, removing one source of \
         error after another (mean over seeds).\n"
    );
    let _ = write!(
        md,
        "| variant | {} | {} | {} | {} | {LEADER_ZIGZAG} |\n|---|---|---|---|---|---|\n",
        titled("zigzag_rms_m"),
        titled("turn_reversals_per_m"),
        titled("concave_path_deviation_max_m"),
        titled("path_deviation_rms_m")
    );
    let mut variants: Vec<(&str, &[RunResult])> = vec![("as shipped (default noise)", c.fig5[3].as_slice())];
    variants.extend(LIMITS.iter().map(|l| l.0).zip(c.limits.iter().map(Vec::as_slice)));
    for (label, runs) in variants {
        let m = |key: &str| mean(&vals(runs, "follower", key)) * metrics::metric(key).scale;
        let _ = writeln!(
            md,
            "| {label} | {:.2} | {:.2} | {:.1} | {:.1} | {:.2} |",
            m("zigzag_rms_m"),
            m("turn_reversals_per_m"),
            m("concave_path_deviation_max_m"),
            m("path_deviation_rms_m"),
            mean(&vals(runs, "leader", "zigzag_rms_m")) * metrics::metric("zigzag_rms_m").scale
        );
    }
    let _ = writeln!(md);
    // arenas of our own
    let _ = writeln!(
        md,
        "## Arenas of our own\n\nscenarios/arenas/, the same seeds, the paper's follower against path + \
         gated (one leader, one follower; contacts: largest; laps: the follower's smallest share of its \
         leader's; target lost: largest; path deviation: mean).\n"
    );
    let arena_labels: Vec<&str> = ARENA_DESIGNS.iter().map(|&d| DESIGNS[d].0).collect();
    arena_table(&mut md, &c.arenas, &arena_labels);
    let _ = writeln!(md);
    if !c.board_fig5.is_empty() {
        board_section(&mut md, c);
    }
    // targets
    let paper_zig = mean(&vals(&c.fig5[0], "follower", "zigzag_rms_m"));
    let pg = &c.fig5[3];
    let zig = mean(&vals(pg, "follower", "zigzag_rms_m"));
    let mirror = mean(&vals(pg, "follower", "mirror_lock_fraction"));
    let conc = mean(&vals(pg, "follower", "concave_path_deviation_max_m"));
    let contacts = max(&vals(pg, "follower", "contacts")).max(max(&vals(pg, "leader", "contacts")));
    let mut checks = vec![
        (
            format!(
                "path + gated zigzag <= 1/5 of the paper's: {:.3} mm vs {:.3} mm / 5",
                zig * 1e3,
                paper_zig * 1e3
            ),
            zig <= paper_zig / 5.0,
        ),
        (format!("path + gated mirror lock <= 0.01: {mirror:.4}"), mirror <= 0.01),
        (format!("path + gated concave-corner deviation <= 10 mm: {:.1} mm", conc * 1e3), conc <= 0.01),
        (format!("path + gated contacts 0 for every robot and seed: largest {contacts}"), contacts == 0.0),
    ];
    if let Some((n, runs)) = c.convoys.iter().find(|(n, _)| *n == 10) {
        let d = runs.iter().map(|r| convoy_value(r, |c| c.string_gain_path_deviation)).fold(0.0, f64::max);
        let s = runs.iter().map(|r| convoy_value(r, |c| c.string_gain_spacing)).fold(0.0, f64::max);
        let contacts = most_contacts(runs);
        checks.push((
            format!("convoy-{n}: both string gains <= 1 (largest {d:.2}, {s:.2})"),
            d <= 1.0 && s <= 1.0,
        ));
        checks.push((format!("convoy-{n}: contacts 0 (largest {contacts})"), contacts == 0.0));
        let laps = smallest_laps(runs);
        checks.push((format!("convoy-{n}: every robot completes a lap (fewest {laps:.2})"), laps >= 1.0));
    }
    let _ = writeln!(md, "## Targets (issue #5)\n\n| target | met |\n|---|---|");
    for (t, ok) in &checks {
        let _ = writeln!(md, "| {t} | {} |", if *ok { "yes" } else { "**no**" });
    }
    let path = docs.join("compare.md");
    write_atomic(&path, md.as_bytes()).map_err(io(&path))?;
    Ok(checks)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The design table has one column per label, the board section's extra one
    /// included, and its separator row matches.
    #[test]
    fn design_tables_have_a_column_per_label() {
        for n in [4, 5] {
            let labels: Vec<&str> = DESIGNS.iter().map(|d| d.0).chain([ADAPTED.0]).take(n).collect();
            let mut md = String::new();
            design_table(&mut md, &vec![Vec::new(); n], &labels);
            let lines: Vec<&str> = md.lines().collect();
            assert_eq!(lines[0].matches('|').count(), n + 2, "{}", lines[0]);
            assert_eq!(lines[1], format!("|---{}|", "|---".repeat(n)));
            assert!(lines[2..].iter().all(|l| l.matches('|').count() == n + 2), "{md}");
        }
        let mut md = String::new();
        let labels = [DESIGNS[0].0, DESIGNS[3].0, ADAPTED.0];
        let runs = vec![vec![Vec::new(); 3]; ARENAS.len()];
        arena_table(&mut md, &runs, &labels);
        assert_eq!(md.lines().count(), 2 + 3 * ARENAS.len(), "{md}");
        assert!(md.contains(&format!("| acute-37 | {} |", ADAPTED.0)), "{md}");
    }
}
