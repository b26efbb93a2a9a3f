//! Driving a robot from outside the simulator: `Simulation::readings` is exactly
//! what the robot's controller was handed, and `Simulation::set_controller`
//! swaps a controller without touching the rest of the run.

use crate::common::{Fixed, boxed, rect, robot, world};
use std::sync::{Arc, Mutex};
use wallfollow_control::{Braitenberg, BraitenbergParams, Controller, Decision, Mode, RabReading, Readings};
use wallfollow_sim::{Pose, Simulation, Wire, WorldSpec};

/// What a controller was handed in one period.
#[derive(Debug, Clone, PartialEq)]
struct Seen {
    dt_s: f64,
    ir_raw: [u16; 8],
    rab: Vec<RabReading>,
    self_id: u32,
}

impl Seen {
    fn of(r: &Readings<'_>) -> Self {
        Seen { dt_s: r.dt_s, ir_raw: r.ir_raw, rab: r.rab.to_vec(), self_id: r.self_id }
    }
}

/// A Braitenberg vehicle that records the readings of its last period.
struct Recording {
    inner: Braitenberg,
    last: Arc<Mutex<Option<Seen>>>,
}

impl Controller for Recording {
    fn step(&mut self, r: &Readings<'_>) -> Decision {
        *self.last.lock().unwrap() = Some(Seen::of(r));
        self.inner.step(r)
    }
}

/// Two robots close to each other and to the walls of a box, noisy sensors, R&B on.
fn spec() -> WorldSpec {
    let walls = vec![rect(0.0, 0.0, 0.5, 0.4)];
    let robots = vec![robot("a", Pose::new(0.12, 0.2, 2.8)), robot("b", Pose::new(0.3, 0.2, 0.4))];
    world(walls, robots, 0.032, 11)
}

fn braitenberg() -> Braitenberg {
    Braitenberg::new(BraitenbergParams::default())
}

#[test]
fn readings_are_what_the_controller_was_handed_through_the_wire() {
    for wire in [Wire::Ideal, Wire::Epuck2] {
        let last = Arc::new(Mutex::new(None));
        let a = Recording { inner: braitenberg(), last: last.clone() };
        let mut sim = Simulation::new(&spec(), vec![boxed(a), boxed(braitenberg())]).unwrap();
        sim.set_wire(wire);
        let before = sim.readings(1);
        assert_eq!((before.ir_raw, before.rab.len(), before.self_id), ([0; 8], 0, 1));
        let (mut heard, mut quantised, mut near) = (0, 0, 0);
        for _ in 0..150 {
            sim.step();
            let seen = last.lock().unwrap().clone().unwrap();
            assert_eq!(Seen::of(&sim.readings(0)), seen, "{wire:?} at step {}", sim.steps());
            assert_eq!(seen.dt_s, 0.032);
            assert_eq!(seen.self_id, 0);
            let world: Vec<RabReading> = sim.detections(0).iter().map(|d| d.reading).collect();
            assert_eq!(world.len(), seen.rab.len());
            heard += seen.rab.len();
            quantised += usize::from(world != seen.rab);
            near += usize::from(seen.ir_raw.iter().any(|&v| v > 200));
        }
        assert!(heard > 100 && near > 0, "{wire:?}: {heard} readings, {near} periods near a wall");
        match wire {
            Wire::Ideal => assert_eq!(quantised, 0, "the ideal wire hands over the world's readings"),
            Wire::Epuck2 => assert!(quantised > 100, "the e-puck2 wire quantises: {quantised}"),
        }
    }
}

#[test]
fn set_controller_swaps_one_robot_and_leaves_the_run_as_it_was() {
    let run = |swap_at: Option<u64>| {
        let mut sim = Simulation::new(&spec(), vec![boxed(braitenberg()), boxed(braitenberg())]).unwrap();
        let mut poses = Vec::new();
        for step in 0..300 {
            if swap_at == Some(step) {
                let mut old = sim.set_controller(0, boxed(braitenberg()));
                // the old controller is handed back, working
                let r = sim.readings(0);
                assert_eq!(old.step(&r).mode, Mode::Braitenberg);
            }
            sim.step();
            poses.push(sim.states().iter().map(|s| s.pose).collect::<Vec<_>>());
        }
        poses
    };
    let plain = run(None);
    assert_eq!(plain, run(Some(120)), "the same controller again: bit-identical run");

    let mut sim = Simulation::new(&spec(), vec![boxed(braitenberg()), boxed(braitenberg())]).unwrap();
    sim.step_n(10);
    sim.set_controller(1, boxed(Fixed::new(0.0, 0.0)));
    let parked = sim.states()[1].pose;
    sim.step_n(50);
    assert_eq!(sim.states()[1].pose, parked, "the new controller drives from the next step");
    assert_eq!(sim.states()[1].decision.mode, Mode::Tracking);
    assert_eq!(sim.states()[0].decision.mode, Mode::Braitenberg, "the other robot keeps its own");
    assert_ne!(sim.states()[0].pose, plain[9][0]);
}
