//! The e-puck's facts, written once: body, drive and IR proximity sensors. Controllers
//! take their defaults from here and so does the simulator (`wallfollow_sim::spec`).
//!
//! Sources are named per item; the numbers were collected in
//! `../shared/guide/epuck.md`. Where sources disagree the chosen one is named and the
//! quantity stays a parameter of whoever uses it.
//!
//! Robot frame: x forward, y left, m; angles CCW from forward, rad.

use crate::IR_COUNT;

/// Body radius, m. ARGoS `epuck_entity.cpp`: 0.035 (Enki `EPuck.cpp`: 0.037;
/// e-puck.org: 70-74 mm diameter).
pub const BODY_RADIUS_M: f64 = 0.035;

/// Wheel radius `R_w` of eq. (3), m: 41 mm wheels (e-puck.org mechanics page, ARGoS).
pub const WHEEL_RADIUS_M: f64 = 0.0205;

/// Axle length `l` of eq. (2) (wheel separation), m. ARGoS and the GCtronic ROS
/// driver: 0.053 (Webots' `E-puck.proto` places the wheels 0.026 m either side:
/// 0.052; Enki: 0.051).
pub const AXLE_M: f64 = 0.053;

/// Wheel steps per revolution: a 20-step motor behind a 50:1 gear (e-puck.org).
pub const STEPS_PER_REV: f64 = 1000.0;

/// Wheel speed limit, rad/s: the e-puck1's 1000 steps/s, one revolution a second
/// (e-puck.org; Webots' `E-puck.proto` version 1: `maxVelocity 6.28`). The e-puck2
/// firmware clamps at 1100 steps/s (`src/motors.h`).
pub const MAX_WHEEL_RAD_S: f64 = 2.0 * core::f64::consts::PI;

/// Mounting directions of the IR proximity sensors ps0..ps7, rad CCW from forward
/// (ps0 front-right, numbered clockwise seen from above).
///
/// Source: Webots' `projects/robots/gctronic/e-puck/protos/E-puck.proto`, the
/// `rotation` (axis-angle) of each `E-puckDistanceSensor`; a Webots distance sensor
/// looks along its own x axis, and that axis turned by those rotations points at
/// -17.235, -45.882, -90.000, -151.489, 151.215, 90.000, 45.791 and 17.143 degrees.
/// Rounded to 0.1 degree as epuck.md lists them: -17.2, -45.9, -90, -151.5, 151.2,
/// 90, 45.8, 17.1. The proto is not left-right symmetric (ps6 45.8 against ps1's
/// -45.9, ps7 17.1 against ps0's -17.2); neither are these.
pub const IR_ANGLES_RAD: [f64; IR_COUNT] = [
    (-17.2f64).to_radians(),
    (-45.9f64).to_radians(),
    (-90.0f64).to_radians(),
    (-151.5f64).to_radians(),
    151.2f64.to_radians(),
    90.0f64.to_radians(),
    45.8f64.to_radians(),
    17.1f64.to_radians(),
];

/// Positions of the IR proximity sensors ps0..ps7 in the robot frame, `[x, y]` m
/// (Webots' `E-puck.proto`, the `translation` of each `E-puckDistanceSensor`).
pub const IR_POSITIONS_M: [[f64; 2]; IR_COUNT] = [
    [0.030, -0.010],
    [0.022, -0.025],
    [0.0, -0.031],
    [-0.030, -0.015],
    [-0.030, 0.015],
    [0.0, 0.031],
    [0.022, 0.025],
    [0.030, 0.010],
];

/// Angular offsets of the rays that model one IR sensor's beam, rad from its
/// mounting direction: a sensor reads the nearest obstacle any of these rays hits
/// (Enki's three rays over +-15 degrees, epuck.md). The simulator's default IR model
/// and the IR wall estimate ([`crate::ir_wall`]) both use these.
pub const IR_RAY_OFFSETS_RAD: [f64; 3] = [(-15f64).to_radians(), 0.0, 15f64.to_radians()];

/// Time between two updates of the IR proximity readings when the e-puck2 works
/// with the range & bearing extension, s: its firmware's `SLOW_UPDATE` mode,
/// "Proximity sensors updated at 20 Hz" and "only used when working with the range
/// and bearing extension" (e-puck2 main-processor firmware, `src/sensors/proximity.h`;
/// `proximity.c`: a 160 Hz PWM, one pair of sensors per cycle, ambient then
/// reflected, 8 cycles per update, all 8 values published together). The default
/// `FAST_UPDATE` is 100 Hz (800 Hz PWM). Advanced sercom's 0xF0 command switches
/// between them (`Asercom2.c`).
pub const IR_SLOW_UPDATE_PERIOD_S: f64 = 8.0 / 160.0;

/// The `FAST_UPDATE` period of the same firmware, s (800 Hz PWM, 8 cycles: 100 Hz).
pub const IR_FAST_UPDATE_PERIOD_S: f64 = 8.0 / 800.0;

/// One point of an IR sensor's response curve (Webots `E-puckDistanceSensor.proto`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IrResponsePoint {
    /// Distance from the sensor to a white wall, m.
    pub distance_m: f64,
    /// Raw value the sensor reports (0..4095, higher is closer).
    pub raw: f64,
    /// Noise: Gaussian standard deviation as a fraction of `raw`.
    pub sigma_fraction: f64,
}

const fn point(distance_m: f64, raw: f64, sigma_fraction: f64) -> IrResponsePoint {
    IrResponsePoint { distance_m, raw, sigma_fraction }
}

/// The IR response curve, increasing distances (Webots `E-puckDistanceSensor.proto`
/// lookup table, interpolated linearly between points).
pub const IR_RESPONSE: [IrResponsePoint; 10] = [
    point(0.0, 4095.0, 0.002),
    point(0.005, 2133.33, 0.003),
    point(0.01, 1465.73, 0.007),
    point(0.015, 601.46, 0.0406),
    point(0.02, 383.84, 0.01472),
    point(0.03, 234.93, 0.0241),
    point(0.04, 158.03, 0.0287),
    point(0.05, 120.0, 0.04225),
    point(0.06, 104.09, 0.03065),
    point(0.07, 67.19, 0.04897),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sensors_point_outward_from_where_they_sit() {
        // each sensor looks within 25 degrees of the direction from the centre to it
        for (a, p) in IR_ANGLES_RAD.iter().zip(IR_POSITIONS_M) {
            let at = libm::atan2(p[1], p[0]);
            assert!(crate::math::wrap_angle(a - at).abs() < 25f64.to_radians(), "{a} vs {at}");
        }
        assert_eq!(IR_ANGLES_RAD[6], 45.8f64.to_radians());
        assert_eq!(IR_ANGLES_RAD[7], 17.1f64.to_radians());
    }

    #[test]
    fn response_falls_with_distance() {
        for w in IR_RESPONSE.windows(2) {
            assert!(w[0].distance_m < w[1].distance_m && w[0].raw > w[1].raw);
        }
    }
}
