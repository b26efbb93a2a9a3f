//! Braitenberg obstacle avoidance: the controller of the swarm benchmark
//! (../shared/guide/benchmark.md), shared with Enki's and ARGoS's runs of it.

use crate::{Controller, Decision, IR_COUNT, Mode, Readings, WheelCommand};

/// Parameters of the Braitenberg controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BraitenbergParams {
    /// Left wheel weights for ps0..ps7 (benchmark.md).
    pub weights_left: [f64; IR_COUNT],
    /// Right wheel weights for ps0..ps7 (benchmark.md).
    pub weights_right: [f64; IR_COUNT],
    /// Bias added to both wheels before clamping to [-1, 1] (benchmark.md: 0.5).
    pub bias: f64,
    /// Linear wheel speed for a command of 1, m/s (benchmark.md: 0.10).
    pub max_speed_m_s: f64,
    /// Wheel radius to turn m/s into rad/s, m (e-puck: 0.0205).
    pub wheel_radius_m: f64,
    /// Raw IR value read as p = 0: what the sensor reports with nothing in range
    /// (Webots table at 7 cm: 67.19).
    pub ir_floor: f64,
    /// Raw IR value read as p = 1 (Webots table at 1 cm: 1465.73).
    pub ir_full_scale: f64,
}

impl Default for BraitenbergParams {
    fn default() -> Self {
        BraitenbergParams {
            weights_left: [-1.2, -0.8, -0.4, 0.1, 0.1, 0.4, 0.6, 0.6],
            weights_right: [1.2, 0.8, 0.4, 0.1, 0.1, -0.4, -0.8, -1.0],
            bias: 0.5,
            max_speed_m_s: 0.10,
            wheel_radius_m: crate::epuck::WHEEL_RADIUS_M,
            ir_floor: crate::epuck::IR_RESPONSE[9].raw,
            ir_full_scale: crate::epuck::IR_RESPONSE[2].raw,
        }
    }
}

/// The benchmark's Braitenberg vehicle: `left = bias + sum WL_k p_k`, likewise right,
/// each clamped to [-1, 1] and scaled to `max_speed_m_s`;
/// `p_k = (raw_k - floor) / (full scale - floor)` clamped to [0, 1] (benchmark.md asks for
/// p in [0, 1]; this maps the sensor's range, 7 cm to 1 cm, onto it).
#[derive(Debug, Clone)]
pub struct Braitenberg {
    params: BraitenbergParams,
}

impl Braitenberg {
    /// A controller with the given parameters.
    pub fn new(params: BraitenbergParams) -> Self {
        Braitenberg { params }
    }
}

impl Controller for Braitenberg {
    fn step(&mut self, readings: &Readings<'_>) -> Decision {
        let p = &self.params;
        let (mut l, mut r) = (p.bias, p.bias);
        for k in 0..IR_COUNT {
            let x = ((f64::from(readings.ir_raw[k]) - p.ir_floor) / (p.ir_full_scale - p.ir_floor))
                .clamp(0.0, 1.0);
            l += p.weights_left[k] * x;
            r += p.weights_right[k] * x;
        }
        let k = p.max_speed_m_s / p.wheel_radius_m;
        Decision {
            wheels: WheelCommand { left_rad_s: l.clamp(-1.0, 1.0) * k, right_rad_s: r.clamp(-1.0, 1.0) * k },
            mode: Mode::Braitenberg,
            steered_to: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn free_space_drives_at_half_speed_and_front_right_obstacle_turns_left() {
        let mut b = Braitenberg::new(BraitenbergParams::default());
        let r = Readings { dt_s: 0.1, ir_raw: [0; 8], rab: &[], self_id: 0 };
        let w = b.step(&r).wheels;
        assert!((w.left_rad_s - 0.05 / 0.0205).abs() < 1e-12 && w.left_rad_s == w.right_rad_s);
        let mut ir = [0; 8];
        ir[0] = 3000;
        let w = b.step(&Readings { ir_raw: ir, ..r }).wheels;
        assert!(w.right_rad_s > w.left_rad_s);
    }
}
