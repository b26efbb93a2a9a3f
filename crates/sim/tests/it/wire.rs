//! `Wire::Epuck2`: what a controller reads and what its wheels do are exactly the
//! e-puck2 wire's round trips (`wallfollow_wire::quantise`), and nothing changes
//! with `Wire::Ideal`.

use crate::common::{boxed, quiet_world, rect, robot};
use std::sync::{Arc, Mutex};
use wallfollow_control::{Controller, Decision, Mode, RabReading, Readings, WheelCommand};
use wallfollow_sim::{Pose, Simulation, Wire};
use wallfollow_wire::RangeCalibration;

/// Drives at an off-grid speed and records every R&B reading it is given.
struct Recorder {
    seen: Arc<Mutex<Vec<RabReading>>>,
    wheels: WheelCommand,
}

impl Controller for Recorder {
    fn step(&mut self, r: &Readings<'_>) -> Decision {
        let mut seen = self.seen.lock().unwrap();
        seen.extend_from_slice(r.rab);
        seen.push(RabReading { bearing_rad: f64::NAN, range_m: r.rab.len() as f64, sender: u32::MAX });
        Decision { wheels: self.wheels, mode: Mode::Tracking, steered_to: None }
    }
}

/// Runs 60 steps of two robots in a box, both recording; returns what robot 0
/// read (a NaN-bearing marker ends each period, its range the period's count) and
/// its applied wheel speeds.
fn run(wire: Wire) -> (Vec<RabReading>, Vec<WheelCommand>) {
    let walls = vec![rect(0.0, 0.0, 0.6, 0.4)];
    let robots = vec![robot("a", Pose::new(0.2, 0.2, 0.3)), robot("b", Pose::new(0.4, 0.15, -2.0))];
    let spec = quiet_world(walls, robots, 0.032, 5);
    let seen = Arc::new(Mutex::new(Vec::new()));
    let a =
        Recorder { seen: seen.clone(), wheels: WheelCommand { left_rad_s: 1.23456, right_rad_s: -0.98765 } };
    let b = Recorder { seen: Arc::default(), wheels: WheelCommand { left_rad_s: 0.5, right_rad_s: 0.7 } };
    let mut sim = Simulation::new(&spec, vec![boxed(a), boxed(b)]).unwrap();
    sim.set_wire(wire);
    assert_eq!(sim.wire(), wire);
    let mut wheels = Vec::new();
    for _ in 0..60 {
        sim.step();
        wheels.push(sim.states()[0].wheels);
    }
    let seen = seen.lock().unwrap().clone();
    (seen, wheels)
}

#[test]
fn epuck2_readings_are_the_wire_round_trip() {
    let cal = RangeCalibration::default();
    let (seen, wheels) = run(Wire::Epuck2);
    let real: Vec<&RabReading> = seen.iter().filter(|r| !r.bearing_rad.is_nan()).collect();
    assert!(real.len() > 60, "the robots hear each other and their own returns: {}", real.len());
    for r in &real {
        // a bearing is an i16 count of 1e-4 rad, exactly as the driver decodes it
        let raw = (r.bearing_rad * 1e4).round();
        assert!(raw.abs() <= 31416.0);
        assert_eq!(r.bearing_rad, wallfollow_wire::rab::bearing_from_raw(raw as i16), "{}", r.bearing_rad);
        // a range is the calibration of a whole raw intensity
        let raw = cal.raw_from_range_m(r.range_m);
        assert_eq!(r.range_m, cal.range_m(raw), "{}", r.range_m);
        assert!(r.sender <= 1);
    }
    assert!(real.iter().any(|r| r.bearing_rad < 0.0), "negative bearings stay negative");
    // at most the board's queue of 10 a period (the markers carry the counts)
    assert!(seen.iter().filter(|r| r.bearing_rad.is_nan()).all(|m| m.range_m <= 10.0));
    for w in &wheels {
        // 1.23456 rad/s = 196.49 steps/s -> 196; -0.98765 -> -157 (perfect motors)
        let per = 1000.0 / (2.0 * std::f64::consts::PI);
        assert_eq!(w.left_rad_s, 196.0 / per);
        assert_eq!(w.right_rad_s, -157.0 / per);
    }
}

#[test]
fn ideal_hands_over_the_world_values_and_epuck2_only_quantises_them() {
    let (ideal, iw) = run(Wire::Ideal);
    let (quant, qw) = run(Wire::Epuck2);
    assert_eq!(iw[0], WheelCommand { left_rad_s: 1.23456, right_rad_s: -0.98765 });
    assert_ne!(iw[0], qw[0]);
    // the first period's readings are of the same world: each differs by less than
    // the wire's resolution
    let first =
        |s: &[RabReading]| s.iter().take_while(|r| !r.bearing_rad.is_nan()).copied().collect::<Vec<_>>();
    let (a, b) = (first(&ideal), first(&quant));
    assert!(!a.is_empty());
    assert_eq!(b.len(), a.len().min(10));
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.sender, y.sender);
        assert!((x.bearing_rad - y.bearing_rad).abs() < 1e-4, "{} vs {}", x.bearing_rad, y.bearing_rad);
        assert!((x.range_m - y.range_m).abs() <= x.range_m * 0.003, "{} vs {}", x.range_m, y.range_m);
    }
    assert!(a.iter().zip(&b).any(|(x, y)| x != y), "the wire changed something");
}

#[test]
fn a_robot_can_have_a_wire_of_its_own() {
    let walls = vec![rect(0.0, 0.0, 0.6, 0.4)];
    let robots = vec![robot("a", Pose::new(0.2, 0.2, 0.3)), robot("b", Pose::new(0.4, 0.15, -2.0))];
    let spec = quiet_world(walls, robots, 0.032, 5);
    let wheels = WheelCommand { left_rad_s: 1.23456, right_rad_s: -0.98765 };
    let rec = || boxed(Recorder { seen: Arc::default(), wheels });
    let mut sim = Simulation::new(&spec, vec![rec(), rec()]).unwrap();
    sim.set_wire(Wire::Epuck2);
    sim.set_robot_wire(1, Wire::Ideal);
    assert_eq!((sim.wire(), sim.robot_wire(0), sim.robot_wire(1)), (Wire::Epuck2, Wire::Epuck2, Wire::Ideal));
    sim.step();
    // robot 0's command went through the wire (whole steps/s), robot 1's did not
    let per = 1000.0 / (2.0 * std::f64::consts::PI);
    assert_eq!(sim.states()[0].wheels.left_rad_s, 196.0 / per);
    assert_eq!(sim.states()[1].wheels, wheels);
}
