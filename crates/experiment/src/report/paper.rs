//! The paper's findings, measured: runs the shipped paper scenarios over several
//! seeds, checks each finding of sections 4.2-4.4, and writes the findings table and
//! the figures into the docs (`wallfollow report paper`), so the docs never hold a
//! hand-typed number.

use super::ReportError;
use crate::metrics;
use crate::run::{RunResult, simulate, write_trajectory_plots};
use crate::scenario::{self, Override, Scenario};
use crate::stats::{max, mean, min};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// One configuration of the two-robot experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// The paper's controller: reflections on, farther-target filter (section 4.4).
    Paper,
    /// Reflections on, no filter.
    NoFilter,
    /// No reflections between robots (farther filter kept; it has nothing to drop).
    NoReflections,
}

impl Variant {
    /// All variants, in report order.
    pub const ALL: [Variant; 3] = [Variant::Paper, Variant::NoFilter, Variant::NoReflections];

    /// Column label.
    pub fn label(self) -> &'static str {
        match self {
            Variant::Paper => "reflections, farther filter (paper)",
            Variant::NoFilter => "reflections, no filter",
            Variant::NoReflections => "no reflections",
        }
    }

    /// The overrides applied to paper-fig5.toml.
    pub fn overrides(self) -> Vec<Override> {
        let o = |path: &str, value: &str| Override { path: path.into(), value: value.into() };
        match self {
            Variant::Paper => vec![],
            Variant::NoFilter => vec![o("robots.follower.track.mirror_filter", "none")],
            Variant::NoReflections => vec![o("media.rab.reflections", "false")],
        }
    }
}

/// The runs behind the report.
#[derive(Debug, Clone)]
pub struct PaperStudy {
    /// Seeds used.
    pub seeds: Vec<u64>,
    /// paper-fig4 per seed.
    pub fig4: Vec<RunResult>,
    /// paper-fig5 per variant (in [`Variant::ALL`] order), per seed.
    pub fig5: Vec<Vec<RunResult>>,
}

/// Runs paper-fig4 and the paper-fig5 variants from `scenarios` over `seeds`, in
/// parallel (each run is independent and deterministic).
pub fn run_paper_study(scenarios: &Path, seeds: &[u64]) -> Result<PaperStudy, ReportError> {
    run_paper_study_with(scenarios, seeds, &[])
}

/// The overrides that select the board reception model (docs/model.md, "The board
/// reception model").
pub fn board_overrides() -> Vec<Override> {
    vec![Override { path: "media.rab.reception".into(), value: "board".into() }]
}

/// [`run_paper_study`] with `extra` overrides applied to every run after the
/// variant's own (e.g. [`board_overrides`]).
pub fn run_paper_study_with(
    scenarios: &Path,
    seeds: &[u64],
    extra: &[Override],
) -> Result<PaperStudy, ReportError> {
    let fig4_path = scenarios.join("paper-fig4.toml");
    let fig5_path = scenarios.join("paper-fig5.toml");
    let mut jobs: Vec<Scenario> = Vec::new();
    for &seed in seeds {
        jobs.push(scenario::load(&fig4_path, extra, Some(seed))?);
    }
    for v in Variant::ALL {
        let mut set = v.overrides();
        set.extend_from_slice(extra);
        for &seed in seeds {
            jobs.push(scenario::load(&fig5_path, &set, Some(seed))?);
        }
    }
    let mut results: Vec<RunResult> =
        jobs.par_iter().map(|s| simulate(s, 1)).collect::<Result<Vec<_>, _>>()?;
    let n = seeds.len();
    let fig5 = results.split_off(n).chunks(n).map(<[RunResult]>::to_vec).collect();
    Ok(PaperStudy { seeds: seeds.to_vec(), fig4: results, fig5 })
}

/// Values of one metric over seeds.
fn values(runs: &[RunResult], robot: &str, metric: &str) -> Vec<f64> {
    runs.iter().map(|r| r.metric(robot, metric).unwrap_or(f64::NAN)).collect()
}

/// One finding of the paper, checked.
#[derive(Debug, Clone)]
pub struct Finding {
    /// Short id (a-f as in the issue, L for the leader).
    pub id: &'static str,
    /// What the paper says.
    pub claim: &'static str,
    /// Whether the measurement agrees.
    pub holds: bool,
    /// The numbers behind it.
    pub evidence: String,
}

impl PaperStudy {
    fn v(&self, v: Variant) -> &[RunResult] {
        let i = Variant::ALL.iter().position(|x| *x == v).unwrap_or(0);
        &self.fig5[i]
    }

    /// Mean of a follower metric over seeds for a variant.
    pub fn follower_mean(&self, v: Variant, metric: &str) -> f64 {
        mean(&values(self.v(v), "follower", metric))
    }

    /// Checks the findings.
    pub fn findings(&self) -> Vec<Finding> {
        let mut out = Vec::new();
        let f4 = |m: &str| values(&self.fig4, "leader", m);
        let (laps, srms, emax, c4) = (
            f4("laps"),
            f4("straight_wall_distance_error_rms_m"),
            f4("wall_distance_error_max_m"),
            f4("contacts"),
        );
        out.push(Finding {
            id: "L",
            claim: "Fig. 4: the leader follows the walls well at straight walls and at convex and concave corners \
                    (target: >= 2 laps, no contact, straight RMS <= 5 mm, max <= 25 mm)",
            holds: min(&laps) >= 2.0 && max(&c4) == 0.0 && max(&srms) <= 0.005 && max(&emax) <= 0.025,
            evidence: format!(
                "laps min {:.2}; contacts max {}; straight RMS max {:.1} mm; max error max {:.1} mm",
                min(&laps),
                max(&c4),
                max(&srms) * 1e3,
                max(&emax) * 1e3
            ),
        });
        let paper = self.v(Variant::Paper);
        let contacts =
            max(&values(paper, "leader", "contacts")).max(max(&values(paper, "follower", "contacts")));
        out.push(Finding {
            id: "a",
            claim: "No contacts for leader or follower over the whole run (paper controller)",
            holds: contacts == 0.0,
            evidence: format!("largest contact count over seeds and robots: {contacts}"),
        });
        let zz = |v| self.follower_mean(v, "zigzag_rms_m");
        let rev = |v| self.follower_mean(v, "turn_reversals_per_m");
        let ml = |v| self.follower_mean(v, "mirror_lock_fraction");
        let (zp, zn, zo) = (zz(Variant::Paper), zz(Variant::NoFilter), zz(Variant::NoReflections));
        let (rp, rn, ro) = (rev(Variant::Paper), rev(Variant::NoFilter), rev(Variant::NoReflections));
        let (mp, mn) = (ml(Variant::Paper), ml(Variant::NoFilter));
        out.push(Finding {
            id: "b",
            claim: "With reflections and no filter the follower locks onto mirror targets part of the time and \
                    zigzags on straight walls",
            holds: mn > 0.05 && zn > zo && rn > ro,
            evidence: format!(
                "mirror lock {:.1}%; zigzag {:.2} mm vs {:.2} mm without reflections; turn reversals {:.1}/m vs {:.1}/m",
                mn * 100.0,
                zn * 1e3,
                zo * 1e3,
                rn,
                ro
            ),
        });
        out.push(Finding {
            id: "c",
            claim: "The farther-target filter reduces the zigzag but does not remove it",
            holds: zp < zn && zp > zo && rp < rn && rp > ro && mp < mn && mp > 0.0,
            evidence: format!(
                "zigzag {:.2} mm (no filter {:.2}, no reflections {:.2}); reversals {:.1}/m ({:.1}, {:.1}); \
                 mirror lock {:.1}% (no filter {:.1}%)",
                zp * 1e3,
                zn * 1e3,
                zo * 1e3,
                rp,
                rn,
                ro,
                mp * 100.0,
                mn * 100.0
            ),
        });
        let mo = max(&values(self.v(Variant::NoReflections), "follower", "mirror_lock_fraction"));
        out.push(Finding {
            id: "d",
            claim: "Without reflections the zigzag drops further and mirror lock is exactly 0",
            holds: mo == 0.0 && zo < zp && ro < rp,
            evidence: format!("mirror lock max {mo}; zigzag {:.2} mm; reversals {:.1}/m", zo * 1e3, ro),
        });
        let (ac, as_) = (
            self.follower_mean(Variant::Paper, "convex_avoidance_fraction"),
            self.follower_mean(Variant::Paper, "straight_avoidance_fraction"),
        );
        out.push(Finding {
            id: "e",
            claim: "The follower uses obstacle avoidance at convex corners",
            holds: ac > 0.0 && ac > as_,
            evidence: format!(
                "avoiding {:.1}% of the time near convex corners vs {:.1}% on straight walls",
                ac * 100.0,
                as_ * 100.0
            ),
        });
        let (dc, ds) = (
            self.follower_mean(Variant::Paper, "concave_path_deviation_max_m"),
            self.follower_mean(Variant::Paper, "straight_path_deviation_max_m"),
        );
        out.push(Finding {
            id: "f",
            claim: "At concave corners the follower cuts inside the leader's path",
            holds: dc > ds,
            evidence: format!(
                "largest deviation from the leader's path {:.1} mm near concave corners vs {:.1} mm on straights",
                dc * 1e3,
                ds * 1e3
            ),
        });
        out
    }
}

/// Metrics shown in the report's follower table (labels, units and scales from
/// [`METRICS`](crate::metrics::METRICS)).
const FOLLOWER_ROWS: [&str; 12] = [
    "contacts",
    "zigzag_rms_m",
    "turn_reversals_per_m",
    "mirror_lock_fraction",
    "avoidance_fraction",
    "convex_avoidance_fraction",
    "spacing_error_rms_m",
    "path_deviation_rms_m",
    "straight_path_deviation_max_m",
    "concave_path_deviation_max_m",
    "convex_path_deviation_max_m",
    "min_clearance_m",
];

/// A row's label: the metric's label and unit, with how the seeds are reduced when
/// it is not a mean (`qualifier`, e.g. ", all") .
fn row_label(key: &str, qualifier: &str) -> String {
    let m = metrics::metric(key);
    let reduced = match key {
        "contacts" => ", largest",
        "min_clearance_m" => ", smallest",
        _ => "",
    };
    format!("{}{qualifier}{reduced}{}", m.label, unit_suffix(m.unit))
}

fn cell(v: &[f64], key: &str, scale: f64) -> String {
    match key {
        "contacts" => format!("{}", max(v)),
        "min_clearance_m" => format!("{:.1}", min(v) * scale),
        _ => {
            let m = mean(v) * scale;
            let sd = (v.iter().map(|x| (x * scale - m).powi(2)).sum::<f64>() / v.len().max(1) as f64).sqrt();
            format!("{m:.2} ± {sd:.2}")
        }
    }
}

/// Writes `docs/paper-report.md` and the figures `docs/figures/paper-fig4.{svg,png}`,
/// `docs/figures/paper-fig5.{svg,png}` (first seed) under `docs`.
pub fn write_paper_report(
    study: &PaperStudy,
    scenarios: &Path,
    docs: &Path,
    command: &str,
) -> Result<Vec<Finding>, ReportError> {
    write_paper_report_with(study, None, scenarios, docs, command)
}

/// [`write_paper_report`], with the same findings measured on the board reception
/// model (`board`, same seeds) beside the ideal model's, and the board model's
/// tables. The findings returned are the ideal model's.
pub fn write_paper_report_with(
    study: &PaperStudy,
    board: Option<&PaperStudy>,
    scenarios: &Path,
    docs: &Path,
    command: &str,
) -> Result<Vec<Finding>, ReportError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ReportError::Io { path, source }
    };
    let figs = docs.join("figures");
    std::fs::create_dir_all(&figs).map_err(io(&figs))?;
    let seed = study.seeds.first().copied().unwrap_or(7);
    for (name, result) in [("paper-fig4", &study.fig4[0]), ("paper-fig5", &study.v(Variant::Paper)[0])] {
        let s = scenario::load(&scenarios.join(format!("{name}.toml")), &[], Some(seed))?;
        write_trajectory_plots(
            &s,
            result,
            &figs.join(format!("{name}.svg")),
            &figs.join(format!("{name}.png")),
        )?;
    }
    let findings = study.findings();
    let mut md = String::new();
    let seeds: Vec<String> = study.seeds.iter().map(u64::to_string).collect();
    let _ = writeln!(md, "# The paper's findings, measured\n");
    let _ = writeln!(
        md,
        "Generated by `{command}`: do not edit by hand. Seeds {}; each figure is the mean ± standard \
         deviation over seeds unless marked. Metric definitions: [model.md](model.md#metrics).\n",
        seeds.join(", ")
    );
    let yes = |h: bool| if h { "yes" } else { "**no**" };
    match board.map(PaperStudy::findings) {
        None => {
            let _ = writeln!(
                md,
                "## Findings\n\n| | paper (sections 4.2-4.4) | measured | holds |\n|---|---|---|---|"
            );
            for f in &findings {
                let _ = writeln!(md, "| {} | {} | {} | {} |", f.id, f.claim, f.evidence, yes(f.holds));
            }
        }
        Some(bf) => {
            let _ = writeln!(
                md,
                "## Findings\n\nMeasured with the ideal reception model (every copy a separate detection, the \
                 default) and with the board model (`media.rab.reception = \"board\"`: one blended reading per \
                 decoded frame, collisions; [model.md](model.md#the-board-reception-model)), same seeds.\n\n\
                 | | paper (sections 4.2-4.4) | measured, ideal model | holds | measured, board model | holds |\n\
                 |---|---|---|---|---|---|"
            );
            for (f, b) in findings.iter().zip(&bf) {
                let _ = writeln!(
                    md,
                    "| {} | {} | {} | {} | {} | {} |",
                    f.id,
                    f.claim,
                    f.evidence,
                    yes(f.holds),
                    b.evidence,
                    yes(b.holds)
                );
            }
        }
    }
    let _ =
        writeln!(md, "\n## Fig. 4: one robot following the walls\n\n![paper-fig4](figures/paper-fig4.png)\n");
    // The ideal model's table has no zigzag row (the follower's table reports it).
    leader_table(&mut md, study, LEADER_ROWS.into_iter().filter(|&(key, _)| key != "zigzag_rms_m"));
    let _ = writeln!(
        md,
        "\n## Fig. 5: leader and follower\n\n![paper-fig5](figures/paper-fig5.png)\n\nLeader red, follower green \
         (reflections on, farther filter, seed {seed}).\n"
    );
    fig5_table(&mut md, study, FOLLOWER_ROWS.iter().copied(), &[STRAIGHT_ROW]);
    if let Some(b) = board {
        write_tables(&mut md, b, " (board model)");
    }
    let path = docs.join("paper-report.md");
    wallfollow_fsio::write_atomic(&path, md.as_bytes()).map_err(io(&path))?;
    Ok(findings)
}

/// The Fig. 4 leader table's rows: (metric key, label qualifier).
const LEADER_ROWS: [(&str, &str); 7] = [
    ("laps", " in 120 s"),
    ("contacts", ""),
    ("straight_wall_distance_error_rms_m", ""),
    ("wall_distance_error_rms_m", ", all"),
    ("wall_distance_error_max_m", ", all"),
    ("zigzag_rms_m", ""),
    ("min_clearance_m", ""),
];

/// The Fig. 5 table's leader row both models report: (metric key, label).
const STRAIGHT_ROW: (&str, &str) =
    ("straight_wall_distance_error_rms_m", "leader: straight wall distance error RMS (mm)");

/// The leader's and the follower's tables of `study`, headed with `which`.
fn write_tables(md: &mut String, study: &PaperStudy, which: &str) {
    let _ = writeln!(md, "\n## Fig. 4{which}\n");
    leader_table(md, study, LEADER_ROWS);
    let _ = write!(md, "\n## Fig. 5{which}\n\n");
    fig5_table(
        md,
        study,
        FOLLOWER_ROWS.iter().copied().chain(["target_lost_fraction"]),
        &[STRAIGHT_ROW, ("contacts", "leader: contacts, largest")],
    );
}

/// The Fig. 4 table: the leader's `rows` (metric key, label qualifier), mean ± sd.
fn leader_table<'a>(md: &mut String, study: &PaperStudy, rows: impl IntoIterator<Item = (&'a str, &'a str)>) {
    let _ = writeln!(md, "| leader | mean ± sd |\n|---|---|");
    for (key, qualifier) in rows {
        let v = values(&study.fig4, "leader", key);
        let scale = metrics::metric(key).scale;
        let _ = writeln!(md, "| {} | {} |", row_label(key, qualifier), cell(&v, key, scale));
    }
}

/// The Fig. 5 table, one column per variant: the follower's metrics `follower`,
/// then the leader's `leader` rows (metric key, label).
fn fig5_table<'a>(
    md: &mut String,
    study: &PaperStudy,
    follower: impl Iterator<Item = &'a str>,
    leader: &[(&str, &str)],
) {
    let _ = write!(md, "| follower |");
    for v in Variant::ALL {
        let _ = write!(md, " {} |", v.label());
    }
    let _ = writeln!(md, "\n|---|---|---|---|");
    for key in follower {
        let scale = metrics::metric(key).scale;
        let _ = write!(md, "| {} |", row_label(key, ""));
        for v in Variant::ALL {
            let _ = write!(md, " {} |", cell(&values(study.v(v), "follower", key), key, scale));
        }
        let _ = writeln!(md);
    }
    for &(key, label) in leader {
        let _ = write!(md, "| {label} |");
        for v in Variant::ALL {
            let vals = values(study.v(v), "leader", key);
            let _ = write!(
                md,
                " {} |",
                if key == "contacts" { cell(&vals, key, 1.0) } else { cell(&vals, "x", 1e3) }
            );
        }
        let _ = writeln!(md);
    }
}

fn unit_suffix(unit: &str) -> String {
    if unit.is_empty() { String::new() } else { format!(" ({unit})") }
}
