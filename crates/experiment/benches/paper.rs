//! The paper scenario's simulation time: paper-fig5 (2 robots, reflections on, 120 s
//! simulated), from a built world to the last step, without logs or metrics; and
//! with metrics, as `wallfollow run --no-logs --no-plots` does.
//! Run: `cargo bench -p wallfollow-experiment --bench paper`.

use divan::Bencher;
use std::path::PathBuf;
use wallfollow_experiment::run::{build, simulate, step_count};
use wallfollow_experiment::scenario;

fn main() {
    divan::main();
}

fn fig5() -> scenario::Scenario {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper-fig5.toml");
    scenario::load(&p, &[], None).expect("paper-fig5 loads")
}

#[divan::bench(sample_count = 30)]
fn fig5_simulation_only(b: Bencher) {
    let s = fig5();
    let steps = step_count(&s);
    b.bench_local(|| {
        let mut sim = build(&s).expect("builds");
        for _ in 0..steps {
            sim.step();
        }
        sim.time_s()
    });
}

#[divan::bench(sample_count = 30)]
fn fig5_with_metrics(b: Bencher) {
    let s = fig5();
    b.bench_local(|| simulate(&s, 1).expect("runs").steps);
}
