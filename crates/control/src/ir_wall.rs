//! The wall's bearing and distance from the IR proximity sensors, for a leader
//! without a range & bearing board (issue #17; the paper senses walls with the
//! board, section 4.2).
//!
//! The wall follower's PD law, eq. (4)-(7), needs the wall's bearing `phi` and its
//! range `r` from the robot's centre: the bearing and length of the perpendicular
//! from the centre to the wall, which is what the board's nearest wall return gives.
//! [`estimate`] computes the same two numbers from the raw IR values:
//!
//! 1. **Per-sensor distance.** Each raw value is turned back into the distance
//!    from the sensor to the wall by inverting the response table
//!    [`crate::epuck::IR_RESPONSE`] (the table the simulator's IR model reads through:
//!    one source of truth), piecewise linearly as the table is interpolated
//!    ([`distance_from_raw`]). A reading is used only if the distance is at most
//!    [`IrWallParams::max_range_m`] (default 0.065 m, raw 85.6: the table's last
//!    point, 0.07 m, reads 67.19, the same as nothing at all, and the noise there is
//!    3.3 raw, so 0.065 m is 5 sigma above "nothing").
//! 2. **Beam model.** A sensor reads the nearest obstacle over its beam, modelled
//!    as the rays [`crate::epuck::IR_RAY_OFFSETS_RAD`] around its mounting direction
//!    [`crate::epuck::IR_ANGLES_RAD`] (the simulator's model). A straight wall whose
//!    normal has bearing `beta` and lies at distance `rho` from the centre is read
//!    by sensor `k` (at `p_k`, ray directions `u_kj`) at
//!    `d_k = (rho - p_k . n) / max_j (u_kj . n)`, `n = (cos beta, sin beta)`.
//!    Given the readings, each sensor therefore says `rho_k(beta) = d_k c_k(beta) +
//!    p_k . n(beta)`, with `c_k = max_j u_kj . n`.
//! 3. **Line fit.** The wall's bearing is the `beta` at which the sensors agree
//!    best, the least-squares minimum of `sum_k (rho_k(beta) - mean rho)^2`, found
//!    on a 2-degree grid and refined by golden-section search; `rho` is then the mean.
//!    Two sensors determine the line exactly, three or more are fitted. One sensor
//!    alone gives a wall facing it (`beta` = its mounting direction).
//!
//! The sensors considered are those on the wall's side, front to rear, after the
//! front sensor of the other side ([`side_sensors`]: ps7, ps0, ps1, ps2, ps3 for a
//! wall on the right; ps0, ps7, ps6, ps5, ps4 on the left). Each run of neighbouring
//! sensors that all read a wall is fitted as one line, and the nearest line is the
//! estimate, as the R&B leader steers on its nearest return ([`crate::WallFollow`]).
//! At a concave corner the front sensors join the run and the fitted line is a
//! chord across the corner, nearer than either wall and turned toward the front:
//! the law turns away early and smoothly. (Splitting such a run into the two walls
//! and steering on the nearer was tried: it turns later and brushed closer in the
//! corners of paper-fig4.)
//!
//! # What it cannot tell
//! The IR sensors read robots as well as walls (a body reads about twice as far
//! away as a white wall, `IrParams::body_reflection` in the simulator): a robot
//! close behind or beside the leader is a wall to this estimate, where the R&B
//! leader keeps only its own returns. docs/ir-leader.md measures what that costs
//! with a follower close behind.
//!
//! # No wall in range
//! With no side sensor in range the estimate is invalid (`None`) and the wall
//! follower behaves exactly as when the R&B leader receives no return (it keeps its
//! last command for `lost_hold_s`, then arcs toward the wall side; with IR sensing
//! the scenario's default arc is a circle of radius `R + body` round the point
//! where the wall was lost, docs/scenarios.md).
//!
//! # Range
//! The IR estimate reaches much less far than the board (0.8 m): a sensor reads at
//! most [`IrWallParams::max_range_m`] from itself. To fit a line (to have a bearing),
//! the two side sensors nearest the wall's normal (ps1 and ps2 on the right) must
//! both read a wall parallel to the robot; [`max_set_point_m`] is the largest rim
//! clearance `R` at which they do (0.047 m with the defaults). Closer set points
//! leave room for the robot to be angled away from the wall; the scenario default
//! for IR sensing is 0.03 m.

use crate::IR_COUNT;
use crate::epuck::{IR_ANGLES_RAD, IR_POSITIONS_M, IR_RAY_OFFSETS_RAD, IR_RESPONSE};
use crate::math::{sin_cos, wrap_angle};
use crate::wall_follow::Side;

/// Parameters of the IR wall estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IrWallParams {
    /// Farthest distance from a sensor to the wall at which its reading is used, m
    /// (default 0.065; at most the table's last distance, 0.07).
    pub max_range_m: f64,
}

impl Default for IrWallParams {
    fn default() -> Self {
        IrWallParams { max_range_m: 0.065 }
    }
}

impl IrWallParams {
    /// The smallest raw value that is used: the response at [`Self::max_range_m`].
    pub fn min_raw(&self) -> f64 {
        raw_at(self.max_range_m)
    }
}

/// The wall as the IR sensors see it: the foot of the perpendicular from the
/// robot's centre to the fitted wall line, in the robot frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IrWallEstimate {
    /// Bearing of the wall's nearest point (its normal), rad, CCW from forward, in
    /// (-pi, pi]: the `phi` of eq. (6).
    pub bearing_rad: f64,
    /// Distance from the robot's centre to the wall line, m: the `r` of eq. (7).
    pub range_m: f64,
    /// Bit `k` set when sensor ps`k` took part in the fit.
    pub sensors: u8,
}

/// Mean raw response of a sensor at `distance_m` from a white wall: the table
/// [`IR_RESPONSE`] interpolated linearly and clamped at both ends, as the simulator
/// reads it (noise aside).
pub fn raw_at(distance_m: f64) -> f64 {
    let t = &IR_RESPONSE;
    if distance_m.is_nan() || distance_m >= t[t.len() - 1].distance_m {
        return t[t.len() - 1].raw;
    }
    if distance_m <= t[0].distance_m {
        return t[0].raw;
    }
    let k = t.partition_point(|p| p.distance_m <= distance_m);
    let (a, b) = (t[k - 1], t[k]);
    let u = (distance_m - a.distance_m) / (b.distance_m - a.distance_m);
    a.raw + u * (b.raw - a.raw)
}

/// Distance from a sensor to a white wall, m, that reads `raw` on average: the
/// inverse of [`raw_at`] over the table's range, 0 at or above the table's first
/// value (4095) and the table's last distance (0.07 m) at or below its last value.
/// The table is strictly decreasing, so the inverse is unique.
pub fn distance_from_raw(raw: f64) -> f64 {
    let t = &IR_RESPONSE;
    let last = t[t.len() - 1];
    if raw.is_nan() || raw <= last.raw {
        return last.distance_m;
    }
    if raw >= t[0].raw {
        return t[0].distance_m;
    }
    // first point whose raw value is below `raw`: the segment ends there
    let k = t.partition_point(|p| p.raw >= raw);
    let (a, b) = (t[k - 1], t[k]);
    let u = (a.raw - raw) / (a.raw - b.raw);
    a.distance_m + u * (b.distance_m - a.distance_m)
}

/// The sensors that may see a wall kept on `side`, in order from the front sensor
/// of the other side, round the front, to the rear sensor of this side: neighbours
/// in this list look in neighbouring directions.
pub fn side_sensors(side: Side) -> [usize; 5] {
    match side {
        Side::Right => [7, 0, 1, 2, 3],
        Side::Left => [0, 7, 6, 5, 4],
    }
}

/// The fan of ray directions of sensor `k`, robot frame (unit vectors `[x, y]`).
fn rays(k: usize) -> [[f64; 2]; 3] {
    IR_RAY_OFFSETS_RAD.map(|o| {
        let (s, c) = sin_cos(IR_ANGLES_RAD[k] + o);
        [c, s]
    })
}

/// One sensor's reading as used by the fit.
#[derive(Debug, Clone, Copy)]
struct Hit {
    /// Sensor index.
    k: usize,
    /// Distance from the sensor, m.
    d: f64,
}

/// `rho_k(beta)` of the module docs for one sensor, given the wall normal
/// `n = (cos beta, sin beta)`; `None` when no ray of the sensor faces the wall.
fn rho_of(h: Hit, n: [f64; 2]) -> Option<f64> {
    let c = rays(h.k).iter().map(|u| u[0] * n[0] + u[1] * n[1]).fold(f64::NEG_INFINITY, f64::max);
    // a ray within 10 degrees of grazing the wall would not return a reading
    if c < 0.17 {
        return None;
    }
    let p = IR_POSITIONS_M[h.k];
    Some(h.d * c + p[0] * n[0] + p[1] * n[1])
}

/// The sensors' disagreement at bearing `beta`, m^2, and their mean `rho`, m.
fn spread(hits: &[Hit], beta: f64) -> (f64, f64) {
    let (s, c) = sin_cos(beta);
    let n = [c, s];
    let mut rho = [0.0; IR_COUNT];
    for (i, h) in hits.iter().enumerate() {
        match rho_of(*h, n) {
            Some(r) => rho[i] = r,
            None => return (f64::INFINITY, f64::NAN),
        }
    }
    let rho = &rho[..hits.len()];
    let mean = rho.iter().sum::<f64>() / hits.len() as f64;
    (rho.iter().map(|r| (r - mean) * (r - mean)).sum(), mean)
}

/// The line through a run of neighbouring hits: `(beta, rho)`; `None` for no hits.
fn fit(hits: &[Hit]) -> Option<(f64, f64)> {
    if hits.is_empty() {
        return None;
    }
    if let [h] = hits {
        // one sensor: a wall facing it
        let beta = IR_ANGLES_RAD[h.k];
        let (s, c) = sin_cos(beta);
        return rho_of(*h, [c, s]).map(|rho| (beta, rho));
    }
    let lo_dir = hits.iter().map(|h| IR_ANGLES_RAD[h.k]).fold(f64::INFINITY, f64::min);
    let hi_dir = hits.iter().map(|h| IR_ANGLES_RAD[h.k]).fold(f64::NEG_INFINITY, f64::max);
    // The runs never wrap through the rear (ps3 and ps4 are never in one run), but
    // ps7 (17.1 deg) and ps0 (-17.2 deg) are: their angles are already continuous.
    const STEP: f64 = 2.0 * (core::f64::consts::PI / 180.0);
    let lo = lo_dir - 75f64.to_radians();
    let hi = hi_dir + 75f64.to_radians();
    let n = ((hi - lo) / STEP) as usize + 1;
    let mut best = (f64::INFINITY, lo);
    for i in 0..=n {
        let beta = lo + i as f64 * STEP;
        let (j, _) = spread(hits, beta);
        if j < best.0 {
            best = (j, beta);
        }
    }
    if !best.0.is_finite() {
        return None;
    }
    // golden-section refinement over the grid cells either side of the best point
    let (mut a, mut b) = (best.1 - STEP, best.1 + STEP);
    const G: f64 = 0.618_033_988_749_895;
    let mut x1 = b - G * (b - a);
    let mut x2 = a + G * (b - a);
    let (mut f1, mut f2) = (spread(hits, x1).0, spread(hits, x2).0);
    for _ in 0..30 {
        if f1 <= f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - G * (b - a);
            f1 = spread(hits, x1).0;
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + G * (b - a);
            f2 = spread(hits, x2).0;
        }
    }
    let mid = 0.5 * (a + b);
    let (j, rho) = spread(hits, mid);
    let (beta, rho) = if j <= best.0 { (mid, rho) } else { (best.1, spread(hits, best.1).1) };
    rho.is_finite().then_some((wrap_angle(beta), rho))
}

/// The wall on `side` from this period's raw IR values `ir_raw` (ps0..ps7): the
/// nearest of the lines fitted through the side sensors that read a wall within
/// range (module docs), or `None` when no side sensor does.
pub fn estimate(ir_raw: &[u16; IR_COUNT], side: Side, params: &IrWallParams) -> Option<IrWallEstimate> {
    let min_raw = params.min_raw();
    let order = side_sensors(side);
    let mut best: Option<IrWallEstimate> = None;
    let mut run = [Hit { k: 0, d: 0.0 }; 5];
    let mut len = 0;
    // one pass over the sensors plus a sentinel that closes the last run
    for i in 0..=order.len() {
        let hit = order.get(i).and_then(|&k| {
            let raw = f64::from(ir_raw[k]);
            (raw >= min_raw).then(|| Hit { k, d: distance_from_raw(raw) })
        });
        if let Some(h) = hit {
            run[len] = h;
            len += 1;
            continue;
        }
        let hits = &run[..len];
        if let Some((bearing_rad, range_m)) = fit(hits)
            && best.is_none_or(|b| range_m < b.range_m)
        {
            let sensors = hits.iter().fold(0u8, |m, h| m | (1 << h.k));
            best = Some(IrWallEstimate { bearing_rad, range_m, sensors });
        }
        len = 0;
    }
    best
}

/// The largest set point `R` (rim clearance, m) at which the IR estimate has a
/// bearing when the robot runs parallel to a straight wall on `side`: both side
/// sensors nearest the wall's normal (ps1 and ps2 on the right, ps6 and ps5 on the
/// left) read it within [`IrWallParams::max_range_m`]. `body_radius_m` is the
/// robot's (the sensors sit at the e-puck's positions).
pub fn max_set_point_m(side: Side, body_radius_m: f64, params: &IrWallParams) -> f64 {
    let (s, c) = sin_cos(side.phi_target());
    let n = [c, s];
    let pair = match side {
        Side::Right => [1, 2],
        Side::Left => [6, 5],
    };
    pair.iter()
        .filter_map(|&k| {
            // rho_of is linear in d: the centre distance at which the reading is max_range_m
            rho_of(Hit { k, d: params.max_range_m }, n)
        })
        .fold(f64::INFINITY, f64::min)
        - body_radius_m
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::epuck::BODY_RADIUS_M;
    use crate::math::cos;
    use core::f64::consts::{FRAC_PI_2, PI};
    use proptest::prelude::*;
    use std::format;

    /// What each sensor reads (noiseless, rounded as the robot reports it) of a
    /// straight infinite wall whose normal has bearing `beta` at distance `rho`
    /// from the centre: the nearest hit over each sensor's rays, as the simulator
    /// casts them (written here independently of the estimate).
    fn read_wall(beta: f64, rho: f64) -> [u16; IR_COUNT] {
        let n = [cos(beta), crate::math::sin(beta)];
        core::array::from_fn(|k| {
            let p = IR_POSITIONS_M[k];
            let h = rho - (p[0] * n[0] + p[1] * n[1]);
            let mut best = f64::INFINITY;
            for o in IR_RAY_OFFSETS_RAD {
                let a = IR_ANGLES_RAD[k] + o;
                let c = cos(a - beta);
                if h > 0.0 && c > 1e-9 {
                    best = best.min(h / c);
                }
            }
            let d = if best <= 0.07 { best } else { 1.0 };
            (raw_at(d).clamp(0.0, 4095.0) + 0.5) as u16
        })
    }

    #[test]
    fn the_inverse_undoes_the_table() {
        for p in IR_RESPONSE {
            assert!((distance_from_raw(p.raw) - p.distance_m).abs() < 1e-12, "{p:?}");
            assert!((raw_at(p.distance_m) - p.raw).abs() < 1e-12);
        }
        for i in 0..=700 {
            let d = i as f64 * 1e-4;
            assert!((distance_from_raw(raw_at(d)) - d).abs() < 1e-9, "{d}");
        }
        assert_eq!(distance_from_raw(10.0), 0.07);
        assert_eq!(distance_from_raw(5000.0), 0.0);
        assert_eq!(raw_at(1.0), 67.19);
        // 0.065 m: half-way between 104.09 and 67.19
        assert!((IrWallParams::default().min_raw() - 85.64).abs() < 1e-9);
    }

    #[test]
    fn a_parallel_wall_at_the_ir_set_point_is_estimated_within_a_millimetre() {
        for (side, phi) in [(Side::Right, -FRAC_PI_2), (Side::Left, FRAC_PI_2)] {
            let rho = BODY_RADIUS_M + 0.03;
            let e = estimate(&read_wall(phi, rho), side, &IrWallParams::default()).expect("in range");
            assert!((e.range_m - rho).abs() < 1e-3, "{side:?} {e:?}");
            assert!(wrap_angle(e.bearing_rad - phi).abs() < 3f64.to_radians(), "{side:?} {e:?}");
            let pair = if side == Side::Right { 0b0110 } else { 0b0110_0000 };
            assert_eq!(e.sensors & pair, pair, "{e:?}");
        }
    }

    #[test]
    fn out_of_range_or_on_the_other_side_is_invalid() {
        let p = IrWallParams::default();
        assert_eq!(estimate(&[67; 8], Side::Right, &p), None);
        // a wall 8 cm from the rim reads nothing
        assert_eq!(estimate(&read_wall(-FRAC_PI_2, BODY_RADIUS_M + 0.08), Side::Right, &p), None);
        // a wall on the left is not a right wall
        assert_eq!(estimate(&read_wall(FRAC_PI_2, BODY_RADIUS_M + 0.02), Side::Right, &p), None);
        // the noise floor (67.19 +- 3.3) is not a wall
        assert_eq!(estimate(&[80; 8], Side::Left, &p), None);
    }

    #[test]
    fn a_wall_ahead_at_a_concave_corner_is_nearer_than_the_side_wall() {
        // side wall at 3 cm from the rim on the right, the wall ahead 2.5 cm from the rim
        let side = read_wall(-FRAC_PI_2, BODY_RADIUS_M + 0.03);
        let ahead = read_wall(0.0, BODY_RADIUS_M + 0.025);
        let both: [u16; 8] = core::array::from_fn(|k| side[k].max(ahead[k]));
        let e = estimate(&both, Side::Right, &IrWallParams::default()).expect("in range");
        // nearer than the side wall and turned toward the front by more than 30
        // degrees: the law turns away from both walls
        assert!(e.bearing_rad > -FRAC_PI_2 + 0.5 && e.range_m < BODY_RADIUS_M + 0.03, "{e:?}");
        assert!(e.sensors & 0b1000_0001 != 0, "the front sensors take part: {e:?}");
    }

    #[test]
    fn the_usable_set_point_is_what_the_side_sensors_reach() {
        let p = IrWallParams::default();
        for side in [Side::Left, Side::Right] {
            let r = max_set_point_m(side, BODY_RADIUS_M, &p);
            assert!(r > 0.04 && r < 0.05, "{r}");
            let phi = side.phi_target();
            assert!(
                estimate(&read_wall(phi, BODY_RADIUS_M + r - 1e-3), side, &p)
                    .is_some_and(|e| e.sensors.count_ones() >= 2)
            );
            // just beyond, only the sensor facing the wall still reads it: no line
            let e = estimate(&read_wall(phi, BODY_RADIUS_M + r + 2e-3), side, &p);
            assert!(e.is_some_and(|e| e.sensors.count_ones() == 1), "{e:?}");
        }
    }

    proptest! {
        /// A straight wall within IR range, at any angle the follower meets it at
        /// on its side, is estimated within 2 mm and 4 degrees (noiseless readings,
        /// rounded to integers as the robot reports them).
        #[test]
        fn estimate_matches_a_synthetic_wall(
            right in any::<bool>(),
            tilt_deg in -30.0f64..30.0,
            clearance in 0.005f64..0.04,
        ) {
            let side = if right { Side::Right } else { Side::Left };
            let beta = side.phi_target() + tilt_deg.to_radians();
            let rho = BODY_RADIUS_M + clearance;
            let raw = read_wall(beta, rho);
            let e = estimate(&raw, side, &IrWallParams::default());
            let e = e.ok_or_else(|| TestCaseError::fail(format!("{raw:?}: no estimate")))?;
            // a lone sensor gives only its own direction; two or more fit the line
            if e.sensors.count_ones() >= 2 {
                prop_assert!((e.range_m - rho).abs() < 2e-3, "{e:?} vs rho {rho}");
                prop_assert!(wrap_angle(e.bearing_rad - beta).abs() < 4f64.to_radians(), "{e:?} vs {beta}");
            } else {
                prop_assert!((e.range_m - rho).abs() < 0.01, "{e:?} vs rho {rho}");
            }
        }

        /// Beyond the IR range on every side sensor, the estimate is invalid.
        #[test]
        fn beyond_range_is_invalid(right in any::<bool>(), tilt_deg in -60.0f64..60.0, far in 0.075f64..0.5) {
            let side = if right { Side::Right } else { Side::Left };
            let beta = side.phi_target() + tilt_deg.to_radians();
            // every sensor's mount is within 0.032 m of the centre
            let raw = read_wall(beta, 0.032 + far);
            prop_assert_eq!(estimate(&raw, side, &IrWallParams::default()), None);
        }

        /// Any raw values give either nothing or a finite estimate.
        #[test]
        fn any_readings_give_a_finite_estimate_or_none(raw in proptest::array::uniform8(0u16..=4095)) {
            for side in [Side::Left, Side::Right] {
                if let Some(e) = estimate(&raw, side, &IrWallParams::default()) {
                    prop_assert!(e.range_m.is_finite() && e.bearing_rad.abs() <= PI, "{e:?}");
                }
            }
        }
    }
}
