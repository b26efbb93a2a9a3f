//! Determinism: the same world and seed give bit-identical states whatever the
//! number of threads; another seed gives another run.

use crate::common::*;
use std::f64::consts::PI;
use wallfollow_control::{Braitenberg, BraitenbergParams, WallFollow, WallFollowParams};
use wallfollow_sim::{BoardParams, Pose, Provenance, RabReception, RobotSpec, Simulation, WorldSpec};

/// SplitMix64 (benchmark.md: headings from SplitMix64 seeded with 42).
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The benchmark's layout (benchmark.md): a square grid with 0.25 m spacing in a
/// walled square, headings from SplitMix64(42).
fn benchmark_world(n: usize, seed: u64) -> WorldSpec {
    let k = (n as f64).sqrt().ceil() as usize;
    let side = 0.25 * k as f64 + 0.25;
    let mut s = 42u64;
    let robots: Vec<RobotSpec> = (0..n)
        .map(|i| {
            let heading = (splitmix64(&mut s) >> 11) as f64 * 2f64.powi(-53) * 2.0 * PI;
            let (x, y) = (((i % k) + 1) as f64 * 0.25, ((i / k) + 1) as f64 * 0.25);
            robot(&format!("e{i}"), Pose::new(x, y, heading))
        })
        .collect();
    // default (noisy) IR and R&B, with reflections, own returns and losses
    world(vec![rect(0.0, 0.0, side, side)], robots, 0.1, seed)
}

#[test]
fn the_layout_matches_the_benchmark() {
    let w = benchmark_world(10, 0);
    assert_eq!(w.robots[0].pose, Pose::new(0.25, 0.25, 4.659389550619531));
    assert_eq!(w.robots[1].pose, Pose::new(0.5, 0.25, 1.0047466309895796));
    assert_eq!(w.walls[0].points[2], v(1.25, 1.25));
}

/// Everything observable after a step, as bits.
fn fingerprint(sim: &Simulation) -> Vec<u64> {
    let mut out = Vec::new();
    for (i, s) in sim.states().iter().enumerate() {
        let f = [
            s.pose.x,
            s.pose.y,
            s.pose.theta,
            s.wheels.left_rad_s,
            s.wheels.right_rad_s,
            s.decision.wheels.left_rad_s,
            s.decision.wheels.right_rad_s,
            s.clearance_m,
        ];
        out.extend(f.iter().map(|x| x.to_bits()));
        out.extend(s.ir_raw.iter().map(|&r| u64::from(r)));
        out.extend([s.touching as u64, s.contacts, s.decision.steered_to.map_or(u64::MAX, |k| k as u64)]);
        for d in sim.detections(i) {
            out.extend(
                [d.reading.bearing_rad, d.reading.range_m, d.true_bearing_rad, d.path_m].map(f64::to_bits),
            );
            out.push(u64::from(d.reading.sender));
            out.push(match d.provenance {
                Provenance::Direct => 1 << 40,
                Provenance::Wall(id) => (2 << 40) | (u64::from(id.wall) << 16) | u64::from(id.segment),
                Provenance::Corner(id) => (3 << 40) | (u64::from(id.wall) << 16) | u64::from(id.segment),
                Provenance::Body(j) => (4 << 40) | u64::from(j),
            });
        }
        for f in sim.board_frames(i) {
            out.extend(f.peaks.map(f64::to_bits));
            out.extend([f.range_raw, f.max_peak, f.bearing_rad, f.decoded_at_s].map(f64::to_bits));
            out.push(u64::from(f.max_sensor));
        }
    }
    out
}

/// Runs `steps` steps on `threads` threads; the fingerprint after every step, and
/// the simulation at the end.
fn run_sim(spec: &WorldSpec, threads: usize, steps: usize) -> (Vec<Vec<u64>>, Simulation) {
    let mut sim = Simulation::new(spec, braitenbergs(spec)).unwrap();
    sim.set_threads(threads);
    let fps = (0..steps)
        .map(|_| {
            sim.step();
            fingerprint(&sim)
        })
        .collect();
    (fps, sim)
}

fn run(spec: &WorldSpec, threads: usize, steps: usize) -> Vec<Vec<u64>> {
    run_sim(spec, threads, steps).0
}

fn first_difference(a: &[Vec<u64>], b: &[Vec<u64>]) -> Option<usize> {
    a.iter().zip(b).position(|(x, y)| x != y)
}

#[test]
fn two_hundred_braitenberg_robots_are_bit_identical_on_1_2_and_3_threads() {
    let spec = benchmark_world(200, 11);
    let steps = 60;
    let (one, sim) = run_sim(&spec, 1, steps);
    // something happens: robots see walls and each other, R&B delivers messages
    let last = one.last().unwrap();
    assert!(last.len() > 200 * 20, "R&B detections are part of the fingerprint: {}", last.len());
    let contacts: u64 = sim.states().iter().map(|s| s.contacts).sum();
    let near = sim.states().iter().filter(|s| s.ir_raw.iter().any(|&r| r > 300)).count();
    eprintln!("200 robots, {steps} steps: {contacts} contacts, {near} robots seeing an obstacle");
    assert!(near > 0);
    for threads in [2, 3] {
        let other = run(&spec, threads, steps);
        assert_eq!(first_difference(&one, &other), None, "1 thread vs {threads}: first step that differs");
    }
}

#[test]
fn same_seed_same_run_other_seed_other_run() {
    let spec = benchmark_world(30, 5);
    let a = run(&spec, 1, 60);
    let b = run(&spec, 1, 60);
    assert_eq!(first_difference(&a, &b), None);
    let other = WorldSpec { seed: 6, ..spec.clone() };
    let c = run(&other, 1, 60);
    assert_ne!(a[0], c[0], "another seed draws other sensor noise from the first step");
    let (pa, pc): (Vec<Pose>, Vec<Pose>) = {
        let mut sa = Simulation::new(&spec, braitenbergs(&spec)).unwrap();
        let mut sc = Simulation::new(&other, braitenbergs(&other)).unwrap();
        for _ in 0..60 {
            sa.step();
            sc.step();
        }
        (sa.states().iter().map(|s| s.pose).collect(), sc.states().iter().map(|s| s.pose).collect())
    };
    assert_ne!(pa, pc, "another seed moves the robots differently");
}

fn braitenbergs(spec: &WorldSpec) -> Vec<wallfollow_sim::BoxedController> {
    spec.robots.iter().map(|_| boxed(Braitenberg::new(BraitenbergParams::default()))).collect()
}

/// Wall followers use R&B (own returns, shuffled deliveries, losses): also identical
/// across thread counts, and the stepping does not depend on how the simulation was
/// split into calls.
#[test]
fn wall_followers_with_rab_are_bit_identical_across_threads() {
    let base = benchmark_world(100, 9);
    let make = || -> Vec<wallfollow_sim::BoxedController> {
        base.robots.iter().map(|_| boxed(WallFollow::new(WallFollowParams::default()))).collect()
    };
    let mut runs = Vec::new();
    for threads in [1, 2, 3] {
        let mut sim = Simulation::new(&base, make()).unwrap();
        sim.set_threads(threads);
        let mut fp = Vec::new();
        for _ in 0..30 {
            sim.step();
            fp.push(fingerprint(&sim));
        }
        runs.push(fp);
    }
    assert_eq!(first_difference(&runs[0], &runs[1]), None, "1 vs 2 threads");
    assert_eq!(first_difference(&runs[0], &runs[2]), None, "1 vs 3 threads");
}

#[test]
fn step_n_is_n_steps_on_any_thread_count() {
    let spec = benchmark_world(120, 3);
    let (one, _) = run_sim(&spec, 1, 40);
    for threads in [1, 2] {
        let mut sim = Simulation::new(&spec, braitenbergs(&spec)).unwrap();
        sim.set_threads(threads);
        sim.step_n(25);
        sim.step_n(0);
        sim.step_n(15);
        assert_eq!(sim.steps(), 40);
        assert_eq!(fingerprint(&sim), one[39], "step_n on {threads} threads");
    }
}

/// Runs of steps of any length give the states single steps give after each run,
/// on any thread count: a step leaves the clearances and contacts near re-planned
/// robots to the next step's sensing phase, and a run of steps ends by redoing
/// them itself (a crowded world, so that moves conflict in most steps).
#[test]
fn runs_of_steps_redo_the_last_clearances_on_any_thread_count() {
    let mut spec = benchmark_world(150, 5);
    // robots 0.12 m apart instead of 0.25: moves conflict
    for r in &mut spec.robots {
        r.pose.x = 0.13 + (r.pose.x - 0.25) * 0.48;
        r.pose.y = 0.13 + (r.pose.y - 0.25) * 0.48;
    }
    let (one, end) = run_sim(&spec, 1, 150);
    let runs = [1, 2, 3, 5, 8, 13, 21, 34, 63];
    let touched = end.states().iter().filter(|s| s.contacts > 0).count();
    assert!(touched > 20, "robots that touched something: {touched}");
    for threads in [1, 2, 3] {
        let mut sim = Simulation::new(&spec, braitenbergs(&spec)).unwrap();
        sim.set_threads(threads);
        let mut done = 0;
        for k in runs {
            sim.step_n(k);
            done += k as usize;
            assert_eq!(fingerprint(&sim), one[done - 1], "after {done} steps, in runs, on {threads} threads");
        }
    }
}

/// A crowd with many conflicting moves per step (some re-planned ahead, in
/// parallel, on more than one thread) runs the same on 1, 2 and 3 threads.
#[test]
fn a_crowd_with_many_conflicts_is_bit_identical_across_threads() {
    let mut spec = benchmark_world(900, 6);
    spec.rab.enabled = false;
    for r in &mut spec.robots {
        r.pose.x = 0.13 + (r.pose.x - 0.25) * 0.48;
        r.pose.y = 0.13 + (r.pose.y - 0.25) * 0.48;
    }
    let one = run(&spec, 1, 40);
    assert_eq!(first_difference(&one, &run(&spec, 2, 40)), None, "1 vs 2 threads");
    assert_eq!(first_difference(&one, &run(&spec, 3, 40)), None, "1 vs 3 threads");
}

/// The board reception model (frames, collisions, queue) is as deterministic: the
/// same on 1, 2 and 3 threads, for Braitenberg robots and for wall followers.
#[test]
fn the_board_model_is_bit_identical_across_threads() {
    let mut spec = benchmark_world(150, 4);
    spec.rab.reception = RabReception::Board(BoardParams::default());
    let (one, sim) = run_sim(&spec, 1, 40);
    let frames: usize = (0..spec.robots.len()).map(|i| sim.board_frames(i).len()).sum();
    assert!(frames > 0, "boards decode frames");
    assert_eq!(frames, (0..spec.robots.len()).map(|i| sim.detections(i).len()).sum::<usize>());
    for threads in [2, 3] {
        assert_eq!(first_difference(&one, &run(&spec, threads, 40)), None, "1 thread vs {threads}");
    }
    let ideal = run(&benchmark_world(150, 4), 1, 40);
    assert_ne!(ideal[5], one[5], "the board model reads otherwise than the ideal one");
    let make = || -> Vec<wallfollow_sim::BoxedController> {
        spec.robots.iter().map(|_| boxed(WallFollow::new(WallFollowParams::default()))).collect()
    };
    let mut runs = Vec::new();
    for threads in [1, 2] {
        let mut sim = Simulation::new(&spec, make()).unwrap();
        sim.set_threads(threads);
        runs.push(
            (0..30)
                .map(|_| {
                    sim.step();
                    fingerprint(&sim)
                })
                .collect::<Vec<_>>(),
        );
    }
    assert_eq!(first_difference(&runs[0], &runs[1]), None, "wall followers, 1 vs 2 threads");
}

/// The robot loop's timing (IR held between updates at its sampling period, wheel
/// commands applied late) keeps runs bit-identical across threads, with the board
/// model and with the ideal one.
#[test]
fn ir_sampling_and_latency_are_bit_identical_across_threads() {
    for board in [false, true] {
        let mut spec = benchmark_world(150, 5);
        if board {
            spec.rab.reception = RabReception::Board(BoardParams::default());
        }
        // updates every 2.5 steps of 0.1 s; latencies of 0, 1 and 2 steps
        spec.ir.sample_period_s = 0.25;
        for (i, r) in spec.robots.iter_mut().enumerate() {
            r.latency_s = 0.1 * (i % 3) as f64;
        }
        let one = run(&spec, 1, 40);
        for threads in [2, 3] {
            assert_eq!(
                first_difference(&one, &run(&spec, threads, 40)),
                None,
                "board {board}, 1 thread vs {threads}"
            );
        }
        let mut plain = benchmark_world(150, 5);
        plain.rab.reception = spec.rab.reception;
        assert_ne!(run(&plain, 1, 40)[10], one[10], "the timing changes the run (board {board})");
    }
}
