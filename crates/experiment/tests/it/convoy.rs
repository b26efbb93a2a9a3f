//! convoy-10 as shipped (issue #5): ten robots along the paper's arena, each
//! following the one ahead with path + gated. No robot touches anything, every
//! robot goes round at least once, and the convoy's string gains are reported;
//! also with seeds 3 and 5, where a robot once turned on the spot for ever next to
//! the one behind it and jammed the convoy.

use std::path::PathBuf;
use wallfollow_experiment::run::simulate;
use wallfollow_experiment::scenario;

#[test]
fn convoy_of_ten_no_contact_every_robot_laps() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/convoy-10.toml");
    for seed in [None, Some(3), Some(5)] {
        let s = scenario::load(&path, &[], seed).expect("convoy-10 loads");
        let r = simulate(&s, 1).expect("runs");
        let robots = &r.summary.robots;
        assert_eq!(robots.len(), 10);
        for (name, m) in robots {
            assert_eq!(m.contacts, 0, "seed {seed:?}: {name} touched something");
            let laps = m.laps.expect("laps");
            assert!(laps >= 1.5, "seed {seed:?}: {name} made {laps:.2} laps");
        }
    }
    let s = scenario::load(&path, &[], None).expect("convoy-10 loads");
    let r = simulate(&s, 1).expect("runs");
    let convoy = r.summary.convoy.as_ref().expect("a convoy of ten has string gains");
    for (key, g) in [
        ("string_gain_path_deviation", convoy.string_gain_path_deviation),
        ("string_gain_spacing", convoy.string_gain_spacing),
    ] {
        assert!(g.is_some_and(|g| g.is_finite() && g > 0.0), "{key} = {g:?}");
    }
}
