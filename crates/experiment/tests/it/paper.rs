//! paper-fig4 and paper-fig5 over several seeds: the figures issue #2 asks of the
//! leader, and the paper's findings (a)-(f) of sections 4.3-4.4.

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

fn finding(id: &str) {
    let f = study().findings().into_iter().find(|f| f.id == id).expect("finding exists");
    assert!(f.holds, "finding ({id}) {}: {}", f.claim, f.evidence);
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
    finding("a");
}

#[test]
fn b_without_filter_the_follower_locks_on_mirrors_and_zigzags() {
    finding("b");
}

#[test]
fn c_farther_filter_reduces_but_does_not_remove_the_zigzag() {
    finding("c");
}

#[test]
fn d_without_reflections_no_mirror_lock_and_less_zigzag() {
    finding("d");
    // exactly zero on every seed, not just on average
    for r in &study().fig5[Variant::ALL.iter().position(|v| *v == Variant::NoReflections).unwrap()] {
        assert_eq!(r.metric("follower", "mirror_lock_fraction"), Some(0.0));
    }
}

#[test]
fn e_follower_avoids_at_convex_corners() {
    finding("e");
}

#[test]
fn f_follower_cuts_concave_corners() {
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
