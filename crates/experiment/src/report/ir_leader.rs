//! `wallfollow report ir-leader` (issue #17): the wall follower on its IR sensors
//! (`sensing = "ir"`, no range & bearing board) against the paper's R&B leader, on
//! paper-fig4 and every arena of scenarios/arenas over several seeds. Writes
//! docs/ir-leader.md; every figure in it comes from the runs.
//!
//! Each arena is run as shipped (with its follower, if it has one) and with the
//! leader alone, each with three leaders: R&B at the scenario's set point (the
//! paper's 5 cm), R&B at the IR leader's set point, and IR. The second isolates
//! what the sensing changes from what the smaller set point changes.

use crate::metrics;
use crate::report::ReportError;
use crate::run::{RunResult, simulate};
use crate::scenario::{self, Override, Scenario};
use crate::stats::{max, mean, min};
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;
use wallfollow_fsio::write_atomic;

/// The IR leader's set point `R` in the comparison, m (the scenario default for
/// `sensing = "ir"`).
pub const IR_DISTANCE_M: &str = "0.03";

/// The leaders compared: column label, sensing, set point override (`None`: the
/// scenario's).
pub const LEADERS: [(&str, &str, Option<&str>); 3] = [
    ("R&B, scenario's R", "rab", None),
    ("R&B, R = 3 cm", "rab", Some(IR_DISTANCE_M)),
    ("IR, R = 3 cm", "ir", Some(IR_DISTANCE_M)),
];

/// The arenas: label and path under the scenarios directory (paper-fig4 and
/// scenarios/arenas, the arenas `report compare` runs).
pub fn arenas() -> Vec<(String, String)> {
    let mut v = vec![("paper-fig4".to_owned(), "paper-fig4.toml".to_owned())];
    v.extend(super::compare::ARENAS.iter().map(|a| ((*a).to_owned(), format!("arenas/{a}.toml"))));
    v
}

/// One arena's runs: its label, whether it has robots besides the leader, and per
/// configuration (0: as shipped, 1: leader alone; only 0 when the arena has the
/// leader only) per leader of [`LEADERS`] the runs per seed.
pub type ArenaRuns = (String, bool, Vec<Vec<Vec<RunResult>>>);

/// The runs behind the report.
#[derive(Debug, Clone)]
pub struct IrLeaderStudy {
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Per arena of [`arenas`], its runs.
    pub arenas: Vec<ArenaRuns>,
}

/// `s` with its robot `leader` only.
fn leader_alone(s: &Scenario) -> Scenario {
    let mut t = s.clone();
    let keep: Vec<bool> = t.robots.iter().map(|r| r.name == "leader").collect();
    let mut k = keep.iter();
    t.robots.retain(|_| *k.next().unwrap_or(&false));
    let mut k = keep.iter();
    t.world.robots.retain(|_| *k.next().unwrap_or(&false));
    t
}

fn leader_overrides(sensing: &str, distance: Option<&str>) -> Vec<Override> {
    let mut o =
        vec![Override { path: "robots.leader.wall_follow.sensing".into(), value: format!("{sensing:?}") }];
    if let Some(d) = distance {
        o.push(Override { path: "robots.leader.wall_follow.distance_m".into(), value: d.into() });
    }
    o
}

/// Runs every arena with every leader over `seeds`, in parallel.
pub fn run_ir_leader_study(scenarios: &Path, seeds: &[u64]) -> Result<IrLeaderStudy, ReportError> {
    let mut jobs = Vec::new();
    let mut shape = Vec::new();
    for (label, file) in arenas() {
        let path = scenarios.join(&file);
        let probe = scenario::load(&path, &[], None)?;
        let others = probe.robots.len() > 1;
        let configs = if others { 2 } else { 1 };
        for config in 0..configs {
            for (_, sensing, distance) in LEADERS {
                for &seed in seeds {
                    let s = scenario::load(&path, &leader_overrides(sensing, distance), Some(seed))?;
                    jobs.push(if config == 1 { leader_alone(&s) } else { s });
                }
            }
        }
        shape.push((label, others, configs));
    }
    let results: Vec<RunResult> = jobs.par_iter().map(|s| simulate(s, 1)).collect::<Result<_, _>>()?;
    let mut chunks = results.chunks(seeds.len().max(1)).map(<[RunResult]>::to_vec);
    let arenas = shape
        .into_iter()
        .map(|(label, others, configs)| {
            let c = (0..configs).map(|_| LEADERS.iter().filter_map(|_| chunks.next()).collect()).collect();
            (label, others, c)
        })
        .collect();
    Ok(IrLeaderStudy { seeds: seeds.to_vec(), arenas })
}

fn vals(runs: &[RunResult], robot: &str, key: &str) -> Vec<f64> {
    runs.iter().filter_map(|r| r.metric(robot, key)).collect()
}

/// The leader's figures over the seeds of one cell.
#[derive(Debug, Clone, Copy)]
pub struct Cell {
    /// Contacts of the leader, largest over seeds.
    pub contacts: f64,
    /// Contacts of the other robots, largest over seeds and robots.
    pub others_contacts: f64,
    /// Laps, mean.
    pub laps: f64,
    /// Wall distance error RMS, mean, m.
    pub rms_m: f64,
    /// Wall distance error on straights RMS, mean, m.
    pub straight_rms_m: f64,
    /// Wall distance error, largest, m.
    pub max_m: f64,
    /// Smallest clearance, m.
    pub min_clearance_m: f64,
}

impl Cell {
    /// The figures of `runs`.
    pub fn of(runs: &[RunResult]) -> Cell {
        let others = runs
            .iter()
            .flat_map(|r| r.summary.robots.iter().filter(|(n, _)| n.as_str() != "leader"))
            .filter_map(|(_, m)| m.value("contacts"))
            .fold(0.0, f64::max);
        Cell {
            contacts: max(&vals(runs, "leader", "contacts")),
            others_contacts: others,
            laps: mean(&vals(runs, "leader", "laps")),
            rms_m: mean(&vals(runs, "leader", "wall_distance_error_rms_m")),
            straight_rms_m: mean(&vals(runs, "leader", "straight_wall_distance_error_rms_m")),
            max_m: max(&vals(runs, "leader", "wall_distance_error_max_m")),
            min_clearance_m: min(&vals(runs, "leader", "min_clearance_m")),
        }
    }
}

/// What the generator says about the IR leader against the R&B leader at the same
/// set point, from the figures (no judgement that a figure does not support).
fn verdict(rab: &Cell, ir: &Cell) -> String {
    let mut worse = Vec::new();
    let mut better = Vec::new();
    if ir.contacts > rab.contacts {
        worse.push("more contacts");
    } else if ir.contacts < rab.contacts {
        better.push("fewer contacts");
    }
    if ir.laps < 0.9 * rab.laps {
        worse.push("fewer laps");
    }
    if ir.rms_m > 1.25 * rab.rms_m {
        worse.push("a larger wall distance error");
    } else if ir.rms_m < 0.8 * rab.rms_m {
        better.push("a smaller wall distance error");
    }
    match (worse.is_empty(), better.is_empty()) {
        (true, true) => "as the R&B leader".into(),
        (true, false) => format!("better: {}", better.join(", ")),
        (false, true) => format!("worse: {}", worse.join(", ")),
        (false, false) => format!("worse: {}; better: {}", worse.join(", "), better.join(", ")),
    }
}

/// What was seen, written by hand; it holds no figure (the tables do).
const OBSERVED: &str = "\
## What the runs show\n\n\
- **Straight walls and concave corners.** On its own, the IR leader holds its set point as \
well as the R&B leader at the same set point or better: two side sensors a few centimetres \
from the wall, each good to about a millimetre, fit the wall's line more precisely than the \
board's noisy range of a single return. At a concave corner the front sensors join the fit, \
the fitted line cuts across the corner and the leader turns early and smoothly.\n\
- **Convex corners, thin walls, pillars.** Round a wall's end or a pillar the wall leaves IR \
range, where the board still sees the vertex. The IR leader then holds its last command and \
searches on a circle of radius R + body round the point where it lost the wall (the IR \
default of `search_turn_rad_s`, derived from the geometry, not fitted; the R&B leader's \
default arc is wider than a wall's end needs). It finds the wall again, but swings wide \
round the thin wall's ends: with the leader alone, that is where it does worse than the \
R&B leader. Round the pillars, whose corners are less sharp, it does not.\n\
- **Robots are walls to IR.** The board tells the leader's own returns from other robots' \
signals; the IR sensors cannot. In the arenas shipped with a follower close behind, the IR \
leader steers away from the follower as from a wall, and in the acute corners the two get \
wedged: that is where the IR leader does worst, and the rows with the leader alone show it \
is the follower, not the corner.\n\
";

/// Writes docs/ir-leader.md.
pub fn write_ir_leader_report(s: &IrLeaderStudy, docs: &Path, command: &str) -> Result<(), ReportError> {
    let path = docs.join("ir-leader.md");
    std::fs::create_dir_all(docs).map_err(|source| ReportError::Io { path: docs.to_path_buf(), source })?;
    let mut md = String::new();
    let seeds: Vec<String> = s.seeds.iter().map(u64::to_string).collect();
    let _ = writeln!(md, "# A wall follower without the R&B board: IR against R&B\n");
    let _ = writeln!(
        md,
        "Generated by `{command}`: do not edit by hand. Seeds {}; each arena as shipped and with \
         its leader alone; the leader's `sensing` and `distance_m` set as the column says \
         (`[robots.wall_follow]`, docs/scenarios.md). Contacts: largest over seeds (the \
         leader's; other robots' in brackets); laps and RMS errors: mean; max error: largest; \
         clearance: smallest. Errors are the leader's distance from its set point R, rim to \
         wall (metric definitions: [model.md](model.md#metrics)).\n",
        seeds.join(", ")
    );
    let titled = |key: &str| {
        let m = metrics::metric(key);
        if m.unit.is_empty() { m.label.to_owned() } else { format!("{} ({})", m.label, m.unit) }
    };
    let _ = writeln!(
        md,
        "| arena | robots | leader | contacts | laps | {} | {} | {} | {} | IR against R&B at R = 3 cm |\n\
         |---|---|---|---|---|---|---|---|---|---|",
        titled("wall_distance_error_rms_m"),
        titled("straight_wall_distance_error_rms_m"),
        titled("wall_distance_error_max_m"),
        titled("min_clearance_m"),
    );
    let scale = |key: &str| metrics::metric(key).scale;
    for (label, others, configs) in &s.arenas {
        for (ci, leaders) in configs.iter().enumerate() {
            let robots = if ci == 1 || !others { "leader alone" } else { "as shipped" };
            let cells: Vec<Cell> = leaders.iter().map(|r| Cell::of(r)).collect();
            for (li, (c, (name, _, _))) in cells.iter().zip(LEADERS).enumerate() {
                let contacts = if *others && ci == 0 {
                    format!("{} ({})", c.contacts, c.others_contacts)
                } else {
                    c.contacts.to_string()
                };
                let v = if li == 2 && cells.len() == 3 { verdict(&cells[1], c) } else { String::new() };
                let _ = writeln!(
                    md,
                    "| {label} | {robots} | {name} | {contacts} | {:.2} | {:.1} | {:.1} | {:.1} | {:.1} | {v} |",
                    c.laps,
                    c.rms_m * scale("wall_distance_error_rms_m"),
                    c.straight_rms_m * scale("straight_wall_distance_error_rms_m"),
                    c.max_m * scale("wall_distance_error_max_m"),
                    c.min_clearance_m * scale("min_clearance_m"),
                );
            }
        }
    }
    // the headline: paper-fig4, leader alone, IR against both R&B leaders
    if let Some((_, _, configs)) = s.arenas.iter().find(|a| a.0 == "paper-fig4")
        && let [rab5, rab3, ir] = &configs[0][..]
    {
        let (rab5, rab3, ir) = (Cell::of(rab5), Cell::of(rab3), Cell::of(ir));
        let _ = writeln!(
            md,
            "\nOn paper-fig4 the IR leader has {} contact(s) at most, {:.2} laps and a wall distance \
             error of {:.1} mm RMS ({:.1} mm at most); the R&B leader at the paper's R = 5 cm \
             {} contact(s), {:.2} laps, {:.1} mm RMS ({:.1} mm at most), and at R = 3 cm {} \
             contact(s), {:.2} laps, {:.1} mm RMS ({:.1} mm at most).",
            ir.contacts,
            ir.laps,
            ir.rms_m * 1e3,
            ir.max_m * 1e3,
            rab5.contacts,
            rab5.laps,
            rab5.rms_m * 1e3,
            rab5.max_m * 1e3,
            rab3.contacts,
            rab3.laps,
            rab3.rms_m * 1e3,
            rab3.max_m * 1e3,
        );
    }
    // where IR does worse, from the verdicts
    let mut worse = Vec::new();
    for (label, others, configs) in &s.arenas {
        for (ci, leaders) in configs.iter().enumerate() {
            if let [_, rab3, ir] = &leaders[..] {
                let v = verdict(&Cell::of(rab3), &Cell::of(ir));
                if v.starts_with("worse") {
                    let robots = if ci == 1 || !others { "leader alone" } else { "as shipped" };
                    worse.push(format!("{label} ({robots}): {v}"));
                }
            }
        }
    }
    let _ = writeln!(
        md,
        "\nWhere the IR leader does worse than the R&B leader at the same set point: {}.\n",
        if worse.is_empty() { "nowhere".to_owned() } else { worse.join("; ") }
    );
    md.push_str(OBSERVED);
    let ir = wallfollow_control::IrWallParams::default();
    let usable = wallfollow_control::ir_wall::max_set_point_m(
        wallfollow_control::Side::Right,
        wallfollow_control::epuck::BODY_RADIUS_M,
        &ir,
    );
    let _ = writeln!(
        md,
        "- **Range.** The IR estimate reads a wall up to {:.3} m from a sensor and needs two side \
         sensors for a bearing: with `sensing = \"ir\"` R is at most {usable:.3} m (an e-puck, \
         a wall parallel to it), {IR_DISTANCE_M} m by default, where the board allows the \
         paper's R and more.",
        ir.max_range_m
    );
    write_atomic(&path, md.as_bytes()).map_err(|source| ReportError::Io { path: path.clone(), source })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(contacts: f64, laps: f64, rms_m: f64) -> Cell {
        Cell {
            contacts,
            others_contacts: 0.0,
            laps,
            rms_m,
            straight_rms_m: rms_m,
            max_m: 2.0 * rms_m,
            min_clearance_m: 0.01,
        }
    }

    #[test]
    fn the_verdict_says_only_what_the_figures_show() {
        let rab = cell(0.0, 2.0, 0.004);
        assert_eq!(verdict(&rab, &cell(0.0, 1.95, 0.0045)), "as the R&B leader");
        assert_eq!(verdict(&rab, &cell(0.0, 2.0, 0.002)), "better: a smaller wall distance error");
        assert_eq!(
            verdict(&rab, &cell(3.0, 1.0, 0.02)),
            "worse: more contacts, fewer laps, a larger wall distance error"
        );
        assert_eq!(
            verdict(&cell(2.0, 2.0, 0.004), &cell(0.0, 2.0, 0.006)),
            "worse: a larger wall distance error; better: fewer contacts"
        );
    }

    #[test]
    fn the_leader_alone_keeps_only_the_leader() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/arenas/thin-wall.toml");
        let s = scenario::load(&dir, &leader_overrides("ir", Some(IR_DISTANCE_M)), Some(1))
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(s.robots.len() > 1);
        let a = leader_alone(&s);
        assert_eq!(a.robots.len(), 1);
        assert_eq!(a.world.robots.len(), 1);
        assert_eq!(a.robots[0].name, "leader");
        assert_eq!(a.world.robots[0].name, "leader");
        assert!(!a.robots[0].controller.needs_rab());
    }
}
