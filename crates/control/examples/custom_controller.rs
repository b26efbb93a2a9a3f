//! A controller of your own, outside this crate: it turns toward the nearest robot it
//! receives over range & bearing and drives up to 15 cm from it, and logs its own mode
//! names (`homing`, `waiting`) through `Mode::Custom` without touching the `Mode`
//! enum. The example closes the loop with the crate's own kinematics and checks the
//! robot arrives; CI runs it (`cargo run -p wallfollow-control --example custom_controller`).

use wallfollow_control::kinematics::{Pose, body_speeds, integrate};
use wallfollow_control::{Controller, Decision, Mode, RabReading, Readings, WheelCommand, epuck};

/// Turns toward the nearest robot received and holds `stop_m` from it.
struct Homing {
    /// Turn gain, wheel rad/s per rad of bearing.
    turn_gain: f64,
    /// Forward gain, wheel rad/s per m of distance error.
    forward_gain: f64,
    /// Distance to hold, m.
    stop_m: f64,
}

impl Controller for Homing {
    fn step(&mut self, r: &Readings<'_>) -> Decision {
        let nearest = r
            .rab
            .iter()
            .enumerate()
            .filter(|(_, d)| d.sender != r.self_id)
            .min_by(|a, b| a.1.range_m.total_cmp(&b.1.range_m));
        let Some((i, d)) = nearest else {
            return Decision {
                wheels: WheelCommand::default(),
                mode: Mode::Custom("waiting"),
                steered_to: None,
            };
        };
        let turn = self.turn_gain * d.bearing_rad;
        let forward = (self.forward_gain * (d.range_m - self.stop_m)).clamp(0.0, 3.0);
        let max = epuck::MAX_WHEEL_RAD_S;
        let wheels = WheelCommand {
            left_rad_s: (forward - turn).clamp(-max, max),
            right_rad_s: (forward + turn).clamp(-max, max),
        };
        Decision { wheels, mode: Mode::Custom("homing"), steered_to: Some(i) }
    }
}

fn main() {
    let mut c = Homing { turn_gain: 4.0, forward_gain: 40.0, stop_m: 0.15 };
    let mut me = Pose::default();
    // a robot (id 7) standing 0.5 m away, behind on the left
    let other = (-0.3, 0.4);
    let dt = 0.032; // s, Webots' default e-puck control step
    let mut modes = Vec::new();
    for k in 0..400 {
        let (bearing_rad, range_m) = me.polar_of(other);
        // the first 10 periods nothing is received
        let rab = [RabReading { bearing_rad, range_m, sender: 7 }];
        let rab: &[RabReading] = if k < 10 { &[] } else { &rab };
        let d = c.step(&Readings { dt_s: dt, ir_raw: [0; 8], rab, self_id: 1 });
        if modes.last() != Some(&d.mode.as_str()) {
            modes.push(d.mode.as_str());
        }
        let s = body_speeds(epuck::WHEEL_RADIUS_M, epuck::AXLE_M, d.wheels.left_rad_s, d.wheels.right_rad_s);
        me = integrate(me, s, dt);
    }
    let (bearing, range) = me.polar_of(other);
    println!("modes logged: {modes:?}; final range {range:.3} m, bearing {:.1} deg", bearing.to_degrees());
    assert_eq!(modes, ["waiting", "homing"]);
    assert!((range - 0.15).abs() < 0.01 && bearing.abs() < 0.05, "did not arrive: {range} m, {bearing} rad");
}
