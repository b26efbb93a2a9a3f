//! The leader's wall-following controller, paper eq. (4)-(7) (section 2).
//!
//! The robot senses the wall as its own range & bearing signal returned by the
//! walls (section 4.2): every detection whose sender is the robot itself is a wall
//! return with bearing `phi` and range `r`. The controller steers on the nearest
//! return (near a concave corner that is the wall ahead once it is nearer than the
//! side wall; round a convex corner it is the vertex), driving `phi -> Phi` and
//! `r -> R`.
//!
//! # Signs (docs/model.md derives them)
//! Wall on the right: `Phi = -pi/2`, the inner wheel (toward the wall) is the right
//! one. Eq. (4) maps outer/inner to left/right from `sin Phi`. Eq. (5)-(7) as printed
//! give `omega_O - omega_I = 2 (omega_phi + omega_r)`, and a positive difference turns
//! the robot toward the wall. The distance term `k_pr (r - R)` then turns toward the
//! wall when too far: stabilising on both sides. The angle error `phi - Phi`, however,
//! is positive when the robot is angled *toward* a wall on its right but negative when
//! angled toward a wall on its left; as printed the angle term is stabilising on the
//! left and destabilising on the right (the paper's experiment). We therefore use
//! `omega_phi = sin(Phi) (k_p_phi e_phi + k_d_phi de_phi/dt)`, which equals the printed
//! law for `Phi = +pi/2` and flips its sign for `Phi = -pi/2`; both sides are tested.
//!
//! # Sensing
//! [`WallSensing::Rab`] (the paper's, the default) takes `phi` and `r` from the
//! nearest of the robot's own R&B returns; [`WallSensing::Ir`] from the IR sensors on
//! the wall's side ([`crate::ir_wall`]), for a robot without the board. Both feed the
//! same law, eq. (4)-(7); with no wall sensed (no return, or no side sensor in IR
//! range) both keep the last command for `lost_hold_s`, then arc toward the wall
//! side. The IR estimate reaches about 7 cm from the sensors, the board 0.8 m: an
//! IR leader loses its wall round convex corners where the R&B leader still sees
//! the vertex, and searches.
//!
//! # Set point
//! `R` ([`WallFollowParams::distance_m`]) is the clearance from the robot's *rim* to
//! the wall. The board measures from the robot's centre, so the controller regulates
//! `r -> R + body_radius`. docs/model.md gives the reasons (IR threshold 150 and the
//! follower sharing the leader's path).

use crate::ir_wall::{self, IrWallParams};
use crate::math::wrap_angle;
use crate::{Controller, Decision, Mode, Readings, WheelCommand};
use core::f64::consts::FRAC_PI_2;

/// Which side of the robot the wall is kept on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Wall on the left, `Phi = +pi/2`.
    Left,
    /// Wall on the right, `Phi = -pi/2` (the paper's experiment, Fig. 4).
    Right,
}

impl Side {
    /// The target bearing of the wall, `Phi`, rad (paper section 2).
    pub fn phi_target(self) -> f64 {
        match self {
            Side::Left => FRAC_PI_2,
            Side::Right => -FRAC_PI_2,
        }
    }

    /// The other side.
    pub fn mirrored(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
}

/// Where the wall's bearing and distance for eq. (4)-(7) come from.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum WallSensing {
    /// The robot's own range & bearing signal returned by the walls (paper section 4.2).
    #[default]
    Rab,
    /// The IR proximity sensors on the wall's side ([`crate::ir_wall`]): no R&B board needed.
    Ir(IrWallParams),
}

impl WallSensing {
    /// Whether the controller reads range & bearing messages (a link that cannot
    /// deliver them, such as the e-puck2's WiFi, cannot run it).
    pub fn needs_rab(&self) -> bool {
        matches!(self, WallSensing::Rab)
    }
}

/// Parameters of the wall follower. Defaults work on the paper's arena (R = 5 cm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallFollowParams {
    /// Side the wall is kept on.
    pub side: Side,
    /// Set point `R`: clearance from the robot's rim to the wall, m (paper: 0.05).
    pub distance_m: f64,
    /// Body radius used to turn `R` into a centre distance, m (e-puck: 0.035).
    pub body_radius_m: f64,
    /// Forward wheel speed `omega_k` of eq. (5), rad/s (3.9 rad/s = 0.08 m/s on 20.5 mm wheels).
    pub forward_rad_s: f64,
    /// `k_p_phi` of eq. (6), wheel rad/s per rad of angle error (default 12).
    pub kp_phi: f64,
    /// Derivative gain of eq. (6) (the paper's `k_i_phi`), wheel rad/s per rad/s (default 0.1).
    pub kd_phi: f64,
    /// `k_pr` of eq. (7), wheel rad/s per m of distance error (default 200).
    pub kp_r: f64,
    /// Derivative gain of eq. (7) (the paper's `k_ir`), wheel rad/s per m/s (default 5).
    pub kd_r: f64,
    /// Wheel speed limit, rad/s; commands are scaled (curvature kept) to stay inside
    /// (e-puck1: 1000 steps/s = 6.28 rad/s).
    pub max_wheel_rad_s: f64,
    /// A change of the selected return larger than this (rad of bearing) is a switch
    /// of surface (e.g. at a concave corner), not motion: the derivative is skipped.
    pub switch_bearing_rad: f64,
    /// Same as `switch_bearing_rad` for range, m.
    pub switch_range_m: f64,
    /// Turn rate toward the wall side while no wall return is received, as a wheel
    /// speed difference, rad/s (default 1.0): the robot arcs until it finds a wall.
    pub search_turn_rad_s: f64,
    /// How long the last command is kept when no wall return arrives (a lost
    /// packet), before searching, s (default 0.3).
    pub lost_hold_s: f64,
    /// Where `phi` and `r` come from (default [`WallSensing::Rab`], the paper's).
    pub sensing: WallSensing,
}

impl Default for WallFollowParams {
    fn default() -> Self {
        WallFollowParams {
            side: Side::Right,
            distance_m: 0.05,
            body_radius_m: crate::epuck::BODY_RADIUS_M,
            forward_rad_s: 3.9,
            kp_phi: 12.0,
            kd_phi: 0.1,
            kp_r: 200.0,
            kd_r: 5.0,
            max_wheel_rad_s: crate::epuck::MAX_WHEEL_RAD_S,
            switch_bearing_rad: 0.5,
            switch_range_m: 0.02,
            search_turn_rad_s: 1.0,
            lost_hold_s: 0.3,
            sensing: WallSensing::Rab,
        }
    }
}

/// Scales a wheel pair so neither exceeds `limit`, keeping their ratio (the curvature).
pub fn saturate(left: f64, right: f64, limit: f64) -> WheelCommand {
    let m = left.abs().max(right.abs());
    if m > limit && m > 0.0 {
        let k = limit / m;
        WheelCommand { left_rad_s: left * k, right_rad_s: right * k }
    } else {
        WheelCommand { left_rad_s: left, right_rad_s: right }
    }
}

/// Eq. (4): left/right wheel speeds from outer/inner wheel speeds and `Phi`.
pub fn outer_inner_to_left_right(phi_target: f64, omega_o: f64, omega_i: f64) -> (f64, f64) {
    let s = crate::math::sin(phi_target);
    let left = 0.5 * (1.0 - s) * omega_o + 0.5 * (1.0 + s) * omega_i;
    let right = 0.5 * (1.0 + s) * omega_o + 0.5 * (1.0 - s) * omega_i;
    (left, right)
}

/// The wall follower of eq. (4)-(7), with its derivative state.
#[derive(Debug, Clone)]
pub struct WallFollow {
    params: WallFollowParams,
    last: Option<(f64, f64)>,
    last_command: Option<WheelCommand>,
    missing_s: f64,
}

impl WallFollow {
    /// A controller with the given parameters.
    pub fn new(params: WallFollowParams) -> Self {
        WallFollow { params, last: None, last_command: None, missing_s: 0.0 }
    }

    /// The parameters.
    pub fn params(&self) -> &WallFollowParams {
        &self.params
    }

    /// Index of the wall return steered on: the nearest of the robot's own returns.
    pub fn select_return(readings: &Readings<'_>) -> Option<usize> {
        let mut best: Option<(usize, f64)> = None;
        for (i, d) in readings.rab.iter().enumerate() {
            if d.sender == readings.self_id && best.is_none_or(|(_, r)| d.range_m < r) {
                best = Some((i, d.range_m));
            }
        }
        best.map(|(i, _)| i)
    }

    /// The wall sensed this period as (bearing `phi` rad, range `r` m from the
    /// centre, index of the R&B return steered on), per [`WallFollowParams::sensing`];
    /// `None` when no wall is sensed.
    pub fn sense_wall(&self, readings: &Readings<'_>) -> Option<(f64, f64, Option<usize>)> {
        match self.params.sensing {
            WallSensing::Rab => Self::select_return(readings).map(|i| {
                let d = readings.rab[i];
                (d.bearing_rad, d.range_m, Some(i))
            }),
            WallSensing::Ir(p) => ir_wall::estimate(&readings.ir_raw, self.params.side, &p)
                .map(|e| (e.bearing_rad, e.range_m, None)),
        }
    }

    /// Eq. (5)-(7) for a wall at bearing `phi` (rad) and range `r` (m, from the centre):
    /// returns (omega_O, omega_I), rad/s. `dt_s` and the previous errors give the D terms.
    fn outer_inner(&mut self, phi: f64, r: f64, dt_s: f64) -> (f64, f64) {
        let p = &self.params;
        let phi_t = p.side.phi_target();
        let e_phi = wrap_angle(phi - phi_t);
        let e_r = r - (p.distance_m + p.body_radius_m);
        // the last sample may be older than one period after a lost-return hold
        let elapsed = dt_s + self.missing_s;
        let (de_phi, de_r) = match self.last {
            Some((lp, lr))
                if elapsed > 0.0
                    && wrap_angle(e_phi - lp).abs() < p.switch_bearing_rad
                    && (e_r - lr).abs() < p.switch_range_m =>
            {
                (wrap_angle(e_phi - lp) / elapsed, (e_r - lr) / elapsed)
            }
            _ => (0.0, 0.0),
        };
        self.last = Some((e_phi, e_r));
        // eq. (6), sign made stabilising on both sides (module docs)
        let s = crate::math::sin(phi_t);
        let omega_phi = s * (p.kp_phi * e_phi + p.kd_phi * de_phi);
        // eq. (7)
        let omega_r = p.kp_r * e_r + p.kd_r * de_r;
        // eq. (5), with omega'_phi = -omega_phi and omega'_r = -omega_r
        let omega_o = p.forward_rad_s + omega_phi + omega_r;
        let omega_i = p.forward_rad_s - omega_phi - omega_r;
        (omega_o, omega_i)
    }
}

impl Controller for WallFollow {
    fn step(&mut self, readings: &Readings<'_>) -> Decision {
        let p = self.params;
        let phi_t = p.side.phi_target();
        match self.sense_wall(readings) {
            Some((phi, range, steered_to)) => {
                let (o, inner) = self.outer_inner(phi, range, readings.dt_s);
                let (l, r) = outer_inner_to_left_right(phi_t, o, inner);
                let wheels = saturate(l, r, p.max_wheel_rad_s);
                self.last_command = Some(wheels);
                self.missing_s = 0.0;
                Decision { wheels, mode: Mode::WallFollow, steered_to }
            }
            None => {
                self.missing_s += readings.dt_s;
                if let Some(wheels) = self.last_command
                    && self.missing_s <= p.lost_hold_s
                {
                    return Decision { wheels, mode: Mode::WallLost, steered_to: None };
                }
                self.last = None;
                self.last_command = None;
                // Arc toward the wall side until a wall is found.
                let o = p.forward_rad_s + 0.5 * p.search_turn_rad_s;
                let inner = p.forward_rad_s - 0.5 * p.search_turn_rad_s;
                let (l, r) = outer_inner_to_left_right(phi_t, o, inner);
                Decision { wheels: saturate(l, r, p.max_wheel_rad_s), mode: Mode::WallLost, steered_to: None }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RabReading;

    fn decide(side: Side, bearing: f64, range: f64) -> WheelCommand {
        let mut c = WallFollow::new(WallFollowParams { side, ..Default::default() });
        let rab = [RabReading { bearing_rad: bearing, range_m: range, sender: 3 }];
        let r = Readings { dt_s: 0.032, ir_raw: [0; 8], rab: &rab, self_id: 3 };
        c.step(&r).wheels
    }

    /// Turn rate sign: positive = counter-clockwise (turning left).
    fn turn(w: WheelCommand) -> f64 {
        w.right_rad_s - w.left_rad_s
    }

    #[test]
    fn eq4_maps_inner_wheel_to_wall_side() {
        // Phi = +pi/2: wall on the left, omega_L = omega_I.
        assert_eq!(outer_inner_to_left_right(FRAC_PI_2, 1.0, 2.0), (2.0, 1.0));
        // Phi = -pi/2: wall on the right, omega_R = omega_I.
        assert_eq!(outer_inner_to_left_right(-FRAC_PI_2, 1.0, 2.0), (1.0, 2.0));
    }

    #[test]
    fn at_set_point_drives_straight() {
        for side in [Side::Left, Side::Right] {
            let w = decide(side, side.phi_target(), 0.085);
            assert!(turn(w).abs() < 1e-12 && w.left_rad_s > 0.0);
        }
    }

    #[test]
    fn too_far_turns_toward_wall_on_both_sides() {
        assert!(turn(decide(Side::Right, -FRAC_PI_2, 0.10)) < 0.0);
        assert!(turn(decide(Side::Left, FRAC_PI_2, 0.10)) > 0.0);
    }

    #[test]
    fn too_near_turns_away_on_both_sides() {
        assert!(turn(decide(Side::Right, -FRAC_PI_2, 0.06)) > 0.0);
        assert!(turn(decide(Side::Left, FRAC_PI_2, 0.06)) < 0.0);
    }

    #[test]
    fn angled_toward_wall_turns_away_on_both_sides() {
        // Heading rotated 0.2 rad toward a right wall: the wall appears at -pi/2 + 0.2.
        assert!(turn(decide(Side::Right, -FRAC_PI_2 + 0.2, 0.085)) > 0.0);
        // Toward a left wall: it appears at pi/2 - 0.2.
        assert!(turn(decide(Side::Left, FRAC_PI_2 - 0.2, 0.085)) < 0.0);
    }

    #[test]
    fn wall_ahead_turns_away_from_side() {
        // Concave corner: the nearest return is straight ahead.
        assert!(turn(decide(Side::Right, 0.0, 0.08)) > 0.0);
        assert!(turn(decide(Side::Left, 0.0, 0.08)) < 0.0);
    }

    #[test]
    fn saturation_keeps_curvature() {
        let w = saturate(12.0, -6.0, 6.0);
        assert_eq!(w, WheelCommand { left_rad_s: 6.0, right_rad_s: -3.0 });
    }

    #[test]
    fn ignores_other_senders_and_picks_nearest_own_return() {
        let rab = [
            RabReading { bearing_rad: 0.0, range_m: 0.02, sender: 9 },
            RabReading { bearing_rad: -1.0, range_m: 0.2, sender: 3 },
            RabReading { bearing_rad: -1.5, range_m: 0.09, sender: 3 },
        ];
        let r = Readings { dt_s: 0.032, ir_raw: [0; 8], rab: &rab, self_id: 3 };
        assert_eq!(WallFollow::select_return(&r), Some(2));
    }

    #[test]
    fn no_return_searches_toward_the_wall_side() {
        let mut c = WallFollow::new(WallFollowParams::default());
        let r = Readings { dt_s: 0.032, ir_raw: [0; 8], rab: &[], self_id: 3 };
        let d = c.step(&r);
        assert_eq!(d.mode, Mode::WallLost);
        assert!(turn(d.wheels) < 0.0);
    }

    /// Raw IR values of a straight wall on the right at `clearance` m from the rim,
    /// parallel to the robot (the table at the distance along each sensor's ray
    /// nearest the wall's normal).
    fn ir_right_wall(clearance: f64) -> [u16; 8] {
        use crate::epuck::{IR_ANGLES_RAD, IR_POSITIONS_M, IR_RAY_OFFSETS_RAD};
        core::array::from_fn(|k| {
            let h = crate::epuck::BODY_RADIUS_M + clearance + IR_POSITIONS_M[k][1];
            let c = IR_RAY_OFFSETS_RAD
                .iter()
                .map(|o| crate::math::cos(IR_ANGLES_RAD[k] + o + FRAC_PI_2))
                .fold(f64::NEG_INFINITY, f64::max);
            let d = if c > 0.0 && h / c <= 0.07 { h / c } else { 1.0 };
            (ir_wall::raw_at(d) + 0.5) as u16
        })
    }

    #[test]
    fn ir_sensing_feeds_the_same_law_and_ignores_the_board() {
        let ir = WallFollowParams {
            distance_m: 0.03,
            sensing: WallSensing::Ir(IrWallParams::default()),
            ..Default::default()
        };
        assert!(!ir.sensing.needs_rab() && WallFollowParams::default().sensing.needs_rab());
        // an R&B return that would say "far": ignored with IR sensing
        let rab = [RabReading { bearing_rad: -FRAC_PI_2, range_m: 0.5, sender: 3 }];
        let step = |clearance: f64| {
            let mut c = WallFollow::new(ir);
            let r = Readings { dt_s: 0.032, ir_raw: ir_right_wall(clearance), rab: &rab, self_id: 3 };
            c.step(&r)
        };
        let at = step(0.03);
        assert_eq!((at.mode, at.steered_to), (Mode::WallFollow, None));
        assert!(turn(at.wheels).abs() < 0.5, "{at:?}");
        assert!(turn(step(0.04).wheels) < -0.5, "too far: turns toward the wall");
        assert!(turn(step(0.02).wheels) > 0.5, "too near: turns away");
        // out of IR range: lost, searching toward the wall side, as with no return
        let mut c = WallFollow::new(ir);
        let d = c.step(&Readings { dt_s: 0.032, ir_raw: [67; 8], rab: &rab, self_id: 3 });
        assert_eq!(d.mode, Mode::WallLost);
        assert!(turn(d.wheels) < 0.0);
    }
}
