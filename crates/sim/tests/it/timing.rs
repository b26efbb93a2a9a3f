//! The robot loop's timing: IR readings held between updates at the sampling
//! period (`IrParams::sample_period_s`), and the wheel command applied
//! `latency_s` after it is decided (`RobotSpec::latency_s`).

use crate::common::*;
use wallfollow_control::{Controller, Decision, Mode, Readings, WheelCommand};
use wallfollow_sim::{Pose, Simulation, WorldSpec};

/// Drives straight at a wall: its IR readings rise as it closes in.
fn approach(ir_period_s: f64, dt_s: f64) -> (WorldSpec, Simulation) {
    let mut w = world(vec![rect(0.0, 0.0, 1.0, 0.4)], vec![robot("r", Pose::new(0.6, 0.2, 0.0))], dt_s, 3);
    w.ir.sample_period_s = ir_period_s;
    let sim = Simulation::new(&w, vec![boxed(Fixed::new(3.0, 3.0))]).unwrap();
    (w, sim)
}

#[test]
fn ir_readings_update_at_the_sampling_period_and_hold_in_between() {
    let dt = 0.032;
    let (_, mut sim) = approach(0.05, dt);
    let mut last = None;
    let mut updates = 0;
    let steps = 625; // 20 s
    for _ in 0..steps {
        sim.step();
        let ir = sim.states()[0].ir_raw;
        if last != Some(ir) {
            updates += 1;
        }
        last = Some(ir);
    }
    // 20 Hz over 20 s (the noise changes every update), never more than one a step
    assert!((395..=401).contains(&updates), "{updates} updates in 20 s");
    // every control period without a sampling period: every step draws new noise
    let (_, mut every) = approach(0.0, dt);
    let mut changes = 0;
    let mut last = None;
    for _ in 0..steps {
        every.step();
        let ir = every.states()[0].ir_raw;
        changes += usize::from(last != Some(ir));
        last = Some(ir);
    }
    assert!(changes > 600, "{changes}");
}

#[test]
fn a_sampling_period_below_the_control_period_reads_every_step_as_before() {
    let dt = 0.032;
    let (_, mut a) = approach(0.0, dt);
    let (_, mut b) = approach(0.01, dt);
    for _ in 0..200 {
        a.step();
        b.step();
        assert_eq!(a.states()[0], b.states()[0]);
    }
}

/// Turns after `at` steps: a command that changes once.
struct TurnAt {
    at: u64,
    n: u64,
}

impl Controller for TurnAt {
    fn step(&mut self, _: &Readings<'_>) -> Decision {
        self.n += 1;
        let wheels = if self.n > self.at {
            WheelCommand { left_rad_s: 1.0, right_rad_s: 3.0 }
        } else {
            WheelCommand { left_rad_s: 3.0, right_rad_s: 3.0 }
        };
        Decision { wheels, mode: Mode::Tracking, steered_to: None }
    }
}

fn turning(latency_s: f64) -> Vec<Pose> {
    let mut r = robot("r", Pose::new(0.5, 0.5, 0.3));
    r.latency_s = latency_s;
    let w = quiet_world(vec![rect(0.0, 0.0, 1.0, 1.0)], vec![r], 0.032, 1);
    let mut sim = Simulation::new(&w, vec![boxed(TurnAt { at: 10, n: 0 })]).unwrap();
    (0..60)
        .map(|_| {
            sim.step();
            sim.states()[0].pose
        })
        .collect()
}

#[test]
fn latency_delays_every_command_by_whole_steps() {
    let now = turning(0.0);
    // 0.1 s at 32 ms is 3.125 steps: 3
    for (latency, k) in [(0.1, 3), (0.064, 2), (0.05, 2), (0.016, 1)] {
        let late = turning(latency);
        // standing still until the first command arrives
        for p in &late[..k] {
            assert_eq!(*p, Pose::new(0.5, 0.5, 0.3), "latency {latency}");
        }
        // then the same moves, k steps later
        for (i, p) in late[k..].iter().enumerate() {
            assert_eq!(*p, now[i], "latency {latency} s, step {}", i + k);
        }
    }
    assert_eq!(turning(0.0159), turning(0.0), "under half a step rounds to none");
}

#[test]
fn latency_beyond_the_cap_or_not_finite_is_refused() {
    for bad in [f64::NAN, -0.1, 0.032 * 1001.0] {
        let mut r = robot("r", Pose::new(0.5, 0.5, 0.0));
        r.latency_s = bad;
        let w = quiet_world(vec![rect(0.0, 0.0, 1.0, 1.0)], vec![r], 0.032, 1);
        assert!(Simulation::new(&w, vec![boxed(Fixed::new(1.0, 1.0))]).is_err(), "{bad}");
    }
    let mut w =
        quiet_world(vec![rect(0.0, 0.0, 1.0, 1.0)], vec![robot("r", Pose::new(0.5, 0.5, 0.0))], 0.032, 1);
    w.ir.sample_period_s = f64::INFINITY;
    assert!(Simulation::new(&w, vec![boxed(Fixed::new(1.0, 1.0))]).is_err());
}
