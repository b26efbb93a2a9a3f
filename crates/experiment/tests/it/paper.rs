//! paper-fig4 and paper-fig5 over several seeds: the figures issue #2 asks of the
//! leader, and the paper's findings (a)-(f) of sections 4.3-4.4.
//!
//! Each test states its pass criteria itself, from the runs' metrics, so weakening
//! a threshold in the report's code does not make it pass; it also checks that the
//! report ([`PaperStudy::findings`]) says the same.

use std::path::PathBuf;
use wallfollow_experiment::report::paper::{PaperStudy, Variant, run_paper_study};
use wallfollow_experiment::run::simulate;
use wallfollow_experiment::scenario;

const SEEDS: [u64; 5] = [1, 2, 3, 4, 5];

fn scenarios() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
}

fn study() -> &'static PaperStudy {
    use std::sync::OnceLock;
    static STUDY: OnceLock<PaperStudy> = OnceLock::new();
    STUDY.get_or_init(|| run_paper_study(&scenarios(), &SEEDS).expect("paper study runs"))
}

/// The report agrees that finding `id` holds.
fn finding(id: &str) {
    let f = study().findings().into_iter().find(|f| f.id == id).expect("finding exists");
    assert!(f.holds, "finding ({id}) {}: {}", f.claim, f.evidence);
}

/// The follower's `metric` per seed in variant `v`.
fn follower(v: Variant, metric: &str) -> Vec<f64> {
    let i = Variant::ALL.iter().position(|x| *x == v).expect("a variant");
    study().fig5[i].iter().map(|r| r.metric("follower", metric).expect(metric)).collect()
}

/// Mean over seeds of the follower's `metric` in variant `v`.
fn mean(v: Variant, metric: &str) -> f64 {
    let x = follower(v, metric);
    x.iter().sum::<f64>() / x.len() as f64
}

#[test]
fn fig4_leader_two_laps_no_contact_small_errors() {
    for r in &study().fig4 {
        let m = |k: &str| r.metric("leader", k).expect(k);
        assert_eq!(m("contacts"), 0.0);
        assert!(m("laps") >= 2.0, "laps {}", m("laps"));
        assert!(
            m("straight_wall_distance_error_rms_m") <= 0.005,
            "{}",
            m("straight_wall_distance_error_rms_m")
        );
        assert!(m("wall_distance_error_max_m") <= 0.025, "{}", m("wall_distance_error_max_m"));
    }
    finding("L");
}

#[test]
fn a_no_contacts_with_the_paper_controller() {
    let i = Variant::ALL.iter().position(|x| *x == Variant::Paper).unwrap();
    for r in &study().fig5[i] {
        for robot in ["leader", "follower"] {
            assert_eq!(r.metric(robot, "contacts"), Some(0.0), "{robot}");
        }
    }
    finding("a");
}

#[test]
fn b_without_filter_the_follower_locks_on_mirrors_and_zigzags() {
    use Variant::{NoFilter, NoReflections};
    // "sometimes tracks the real target, and sometimes moves towards walls": locked
    // on a mirror a good part of the time, and wavier than without reflections
    let lock = mean(NoFilter, "mirror_lock_fraction");
    assert!(lock > 0.05, "mirror lock {lock}");
    let (zn, zo) = (mean(NoFilter, "zigzag_rms_m"), mean(NoReflections, "zigzag_rms_m"));
    assert!(zn > zo, "zigzag {zn} m vs {zo} m without reflections");
    let (rn, ro) = (mean(NoFilter, "turn_reversals_per_m"), mean(NoReflections, "turn_reversals_per_m"));
    assert!(rn > ro, "turn reversals {rn}/m vs {ro}/m without reflections");
    finding("b");
}

#[test]
fn c_farther_filter_reduces_but_does_not_remove_the_zigzag() {
    use Variant::{NoFilter, NoReflections, Paper};
    for metric in ["zigzag_rms_m", "turn_reversals_per_m"] {
        let (p, n, o) = (mean(Paper, metric), mean(NoFilter, metric), mean(NoReflections, metric));
        assert!(p < n && p > o, "{metric}: paper {p}, no filter {n}, no reflections {o}");
    }
    let (mp, mn) = (mean(Paper, "mirror_lock_fraction"), mean(NoFilter, "mirror_lock_fraction"));
    assert!(mp < mn && mp > 0.0, "mirror lock {mp} vs {mn} without filter");
    finding("c");
}

#[test]
fn d_without_reflections_no_mirror_lock_and_less_zigzag() {
    use Variant::{NoReflections, Paper};
    for metric in ["zigzag_rms_m", "turn_reversals_per_m"] {
        let (o, p) = (mean(NoReflections, metric), mean(Paper, metric));
        assert!(o < p, "{metric}: {o} without reflections vs {p}");
    }
    finding("d");
    // exactly zero on every seed, not just on average
    for r in &study().fig5[Variant::ALL.iter().position(|v| *v == Variant::NoReflections).unwrap()] {
        assert_eq!(r.metric("follower", "mirror_lock_fraction"), Some(0.0));
    }
}

#[test]
fn e_follower_avoids_at_convex_corners() {
    let convex = mean(Variant::Paper, "convex_avoidance_fraction");
    let straight = mean(Variant::Paper, "straight_avoidance_fraction");
    assert!(
        convex > 0.0 && convex > straight,
        "avoiding {convex} at convex corners, {straight} on straights"
    );
    finding("e");
}

#[test]
fn f_follower_cuts_concave_corners() {
    let concave = mean(Variant::Paper, "concave_path_deviation_max_m");
    let straight = mean(Variant::Paper, "straight_path_deviation_max_m");
    assert!(concave > straight, "deviation {concave} m at concave corners vs {straight} m on straights");
    finding("f");
}

#[test]
fn same_seed_same_run_other_seed_other_run() {
    let path = scenarios().join("paper-fig5.toml");
    let short = [scenario::Override { path: "experiment.duration_s".into(), value: "10".into() }];
    let a = simulate(&scenario::load(&path, &short, Some(3)).unwrap(), 1).unwrap();
    let b = simulate(&scenario::load(&path, &short, Some(3)).unwrap(), 2).unwrap();
    let c = simulate(&scenario::load(&path, &short, Some(4)).unwrap(), 1).unwrap();
    assert_eq!(a.summary, b.summary);
    assert_eq!(a.paths, b.paths);
    assert_ne!(a.paths, c.paths);
}

/// The board reception model: the paper report measures the findings on it too,
/// beside the ideal model's, and the leader still follows the walls on it (its own
/// frames bounced off the walls: two laps of Fig. 4, no contact).
#[test]
fn the_report_measures_the_board_model_beside_the_ideal_one() {
    use wallfollow_experiment::report::paper::{
        board_overrides, run_paper_study_with, write_paper_report_with,
    };
    let board = run_paper_study_with(&scenarios(), &[1], &board_overrides()).expect("board study runs");
    for r in &board.fig4 {
        assert_eq!(r.metric("leader", "contacts"), Some(0.0));
        assert!(r.metric("leader", "laps").expect("laps") >= 2.0);
    }
    let ideal_zz = study().fig5[0][0].metric("follower", "zigzag_rms_m");
    assert_ne!(board.fig5[0][0].metric("follower", "zigzag_rms_m"), ideal_zz, "the board model was used");
    let dir = std::env::temp_dir().join(format!("wf-paper-board-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    write_paper_report_with(study(), Some(&board), &scenarios(), &dir, "test").expect("report written");
    let md = std::fs::read_to_string(dir.join("paper-report.md")).expect("report");
    assert!(md.contains("| measured, ideal model | holds | measured, board model | holds |"), "{md}");
    assert!(md.contains("## Fig. 5 (board model)"));
    for f in board.findings() {
        assert!(md.contains(&f.evidence), "finding {} of the board model is reported", f.id);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
