//! Obstacle avoidance of the paper's Fig. 3 (section 3.2), shared by the followers:
//! when an IR sensor reads above the threshold, turn away from the stronger side.

use crate::IR_COUNT;
use crate::epuck::IR_ANGLES_RAD;
use crate::wall_follow::saturate;
use crate::{RabReading, RobotId, WheelCommand};

/// Parameters of the Fig. 3 avoidance. Defaults reproduce the paper's experiment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AvoidParams {
    /// Obstacle threshold on raw IR values (paper: 150, about 4.2 cm from a sensor).
    pub ir_threshold: u16,
    /// Forward wheel speed while avoiding, rad/s (default 0.5: mostly a turn on the spot).
    pub forward_rad_s: f64,
    /// Half the wheel speed difference while avoiding, rad/s (default 3.0).
    pub turn_rad_s: f64,
    /// Path follower's safety layer only (gated tracker): a robot other than the
    /// target received nearer than this, m (default 0.15) ...
    pub robot_beside_range_m: f64,
    /// ... within this of a side or diagonal sensor's bearing, rad (default 0.6), is
    /// what that sensor sees, and that sensor's reading is not an obstacle
    /// ([`without_robots_beside`]).
    pub robot_beside_bearing_rad: f64,
}

impl Default for AvoidParams {
    fn default() -> Self {
        AvoidParams {
            ir_threshold: 150,
            forward_rad_s: 0.5,
            turn_rad_s: 3.0,
            robot_beside_range_m: 0.15,
            robot_beside_bearing_rad: 0.6,
        }
    }
}

/// Which way Fig. 3 turns for a set of IR readings, if any sensor exceeds the threshold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Avoid {
    /// Obstacle on the right: turn left.
    TurnLeft,
    /// Obstacle on the left: turn right.
    TurnRight,
}

/// Fig. 3: the obstacle test. Right-side sensors are ps0-ps2, left-side ps5-ps7; the
/// rear pair ps3/ps4 does not block forward motion and is not used. When both sides
/// exceed the threshold, the side with the stronger reading wins.
pub fn obstacle(ir_raw: &[u16; IR_COUNT], threshold: u16) -> Option<Avoid> {
    let right = ir_raw[0].max(ir_raw[1]).max(ir_raw[2]);
    let left = ir_raw[5].max(ir_raw[6]).max(ir_raw[7]);
    if right > threshold && right >= left {
        Some(Avoid::TurnLeft)
    } else if left > threshold {
        Some(Avoid::TurnRight)
    } else {
        None
    }
}

/// Wheel speeds that turn the way `a` says at `turn_rad_s` (half the wheel speed
/// difference) while driving at `forward_rad_s`, within `max_wheel_rad_s`.
pub fn turn_away(a: Avoid, forward_rad_s: f64, turn_rad_s: f64, max_wheel_rad_s: f64) -> WheelCommand {
    let t = match a {
        Avoid::TurnLeft => turn_rad_s,
        Avoid::TurnRight => -turn_rad_s,
    };
    saturate(forward_rad_s - t, forward_rad_s + t, max_wheel_rad_s)
}

/// The IR readings with the side and diagonal sensors (ps1, ps2, ps5, ps6) that face
/// a robot other than `target` and `self_id`, received closer than
/// [`AvoidParams::robot_beside_range_m`] (15 cm) over range & bearing within
/// [`AvoidParams::robot_beside_bearing_rad`] of the sensor's bearing, set to 0 (the path follower's safety layer: such a robot beside
/// or behind, the next one in a convoy, is not in the way of a robot driving on;
/// counted as an obstacle, it kept a convoy robot turning on the spot, each turn
/// bringing it into another sensor).
pub fn without_robots_beside(
    ir_raw: &[u16; IR_COUNT],
    rab: &[RabReading],
    target: RobotId,
    self_id: RobotId,
    params: &AvoidParams,
) -> [u16; IR_COUNT] {
    let mut ir = *ir_raw;
    for k in [1, 2, 5, 6] {
        let faces_robot = rab.iter().any(|d| {
            d.sender != target
                && d.sender != self_id
                && d.range_m < params.robot_beside_range_m
                && crate::math::wrap_angle(d.bearing_rad - IR_ANGLES_RAD[k]).abs()
                    < params.robot_beside_bearing_rad
        });
        if faces_robot {
            ir[k] = 0;
        }
    }
    ir
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stronger_side_wins_and_the_threshold_is_not_an_obstacle() {
        let mut ir = [50u16; 8];
        ir[1] = 400;
        ir[6] = 300;
        assert_eq!(obstacle(&ir, 150), Some(Avoid::TurnLeft));
        ir[6] = 500;
        assert_eq!(obstacle(&ir, 150), Some(Avoid::TurnRight));
        assert_eq!(obstacle(&[150; 8], 150), None);
        // the rear pair does not count
        let mut rear = [0u16; 8];
        rear[3] = 4000;
        rear[4] = 4000;
        assert_eq!(obstacle(&rear, 150), None);
    }

    #[test]
    fn a_robot_beside_blinds_only_the_sensor_facing_it() {
        let ir = [400u16; 8];
        let beside = RabReading { bearing_rad: -1.5, range_m: 0.08, sender: 2 };
        let out = without_robots_beside(&ir, &[beside], 0, 1, &AvoidParams::default());
        assert_eq!(out, [400, 400, 0, 400, 400, 400, 400, 400]);
        // the target itself and far robots are obstacles as usual
        let target = RabReading { sender: 0, ..beside };
        let far = RabReading { range_m: 0.3, ..beside };
        assert_eq!(without_robots_beside(&ir, &[target, far], 0, 1, &AvoidParams::default()), ir);
    }
}
