//! The e-RandB board reception model ([`RabReception::Board`](crate::spec::RabReception)):
//! what a real board makes of the copies of its neighbours' frames.
//!
//! Sources, argos3-epuck `erab_firmware/e-RandB_firmware_parametric/`
//! (demiurge-project/argos3-epuck, commit 66cb8d9):
//! - `IRReception.c`: the 12 receivers' angles (`SensorAngle`, [`RECEIVER_DEG`]);
//!   per frame, only the receivers that decoded it (Manchester and CRC checked per
//!   receiver, one decoding state for the whole board) with a non-zero peak count;
//!   bearing `atan2(sum p_i sin a_i, sum p_i cos a_i)` (0 when the x sum is 0);
//!   range from the two strongest decoded receivers,
//!   `(p1^4 / cos^2(b - a1) + p2^4 / cos^2(b - a2))^(1/4)`, a raw value, larger
//!   when closer; the peak detectors are armed after the header and read two idle
//!   samples after the frame.
//! - `PWMEmission.c` / `PWMEmission.h`: one Manchester half-bit per Timer1 period
//!   (`PR1 = 4000`, `Tcy` = 50 ns: 200 us), `2 (3 + data + 4)` half-bits a frame;
//!   no carrier sensing (`_CSMA_` is defined nowhere), so frames from different
//!   boards overlap freely.
//! - `I2CSlaveDrv.c`: a frame is sent per write of register 14, i.e. once per loop
//!   of the robot's controller; reading register 0 pops the queue.
//! - `queue.h`: the decoded messages wait in a queue of 10 (`QUEUESIZEFINAL`);
//!   `QueueInFinal` drops a new one when it is full.
//!
//! # The model, per receiver and control period
//! 1. Every copy of every sender's message (the ideal model's paths, drawn without
//!    noise) lights each receiver `i` with `I_c g(theta_c - a_i)`, `I_c` the copy's
//!    intensity (the paper's `1/L` law times reflectivity; for an own return off a
//!    wall at `d`, `rho_wall / 2d`), `theta_c` its arrival direction and
//!    `g(delta) = max(0, cos delta)^k` the receiver's lobe
//!    ([`BoardParams::lobe_exponent`]). All copies of one frame arrive together
//!    (light), so each receiver's peak is their sum.
//! 2. A receiver decodes a frame when its peak reaches the intensity of a direct
//!    copy on its axis at [`RabParams::range_m`] (the ideal model's range limit).
//! 3. Each board emits on its own schedule: period `T (1 + e_j)` (`e_j` the robot's
//!    clock error), a phase and a per-frame jitter, all from a counter-based hash of
//!    the world seed, so any receiver knows any sender's emission times without
//!    shared state. A frame lasts [`BoardParams::frame_s`].
//! 4. Collisions, as the firmware's single decoding state gives them: a frame that
//!    starts while an earlier frame from another sender is on the air is lost (the
//!    board is busy with the earlier one); a receiver that hears two overlapping
//!    frames from different senders decodes neither (their Manchester streams mix);
//!    a frame with no receiver left is lost. The peaks of the receivers that
//!    decoded also get the light of the overlapping frames.
//! 5. The bearing and raw range as the firmware computes them; the raw range is
//!    converted back to metres by the inverse of the intensity law (calibrated
//!    once: the raw range of a unit-intensity copy, averaged over bearings). An own
//!    frame (sender id = the robot's) is converted with the wall calibration of the
//!    ideal model's own returns, so a wall at `d` reads `d`.
//! 6. Noise per decoded frame (not per copy): loss with
//!    [`RabParams::loss_probability`], then the bearing noise and the range noise of
//!    the ideal model (the same budget, so the two models differ only by what the
//!    board does with the copies).
//! 7. The controller reads, in arrival order, what was decoded since its last period
//!    (at most [`BoardParams::queue_len`]).
//!
//! A frame's provenance (and true bearing and path, in the logs) is that of the copy
//! that brings the most light to the receivers that decoded it.
//!
//! The frames' geometry is that of the start of the step (poses then), although
//! the frames read were sent up to a period and a frame earlier.

// the receivers' parallel arrays (angles, peaks, masks) are indexed together
#![allow(clippy::needless_range_loop)]

use super::{Detection, RabMedium, RabScratch};
use crate::bodies::Bodies;
use crate::geometry::Pose;
use crate::math::{atan2, cos, exp, ln, sin_cos, wrap_angle};
use crate::spec::{BoardParams, RabParams};
use crate::walls::Walls;
use rand::{Rng, RngExt};
use wallfollow_control::{RabReading, RobotId};

/// The receivers' angles in the robot's frame, degrees, counter-clockwise from
/// forward (argos3-epuck `erab_firmware/.../IRReception.c`, `SensorAngle`).
pub const RECEIVER_DEG: [f64; 12] = [15., 50., 75., 105., 133., 159., -165., -135., -105., -77., -50., -15.];

/// Number of receivers.
const N_RX: usize = 12;
/// Most frame slots of one emitter looked at per decoding window: far more than a
/// window of a sensible control period holds (a frame lasts at least 6 ms), and a
/// bound on the work whatever the emission period and jitter.
const MAX_FRAMES_PER_WINDOW: i64 = 4096;

/// ADC counts of a unit intensity (1 / m): the raw value is about 2000 at 1 cm
/// (epuck.md), so 20 counts per 1/m.
pub const COUNTS_PER_INV_M: f64 = 20.0;

/// The peak detectors' ADC saturates at 12 bits.
pub const ADC_MAX: f64 = 4095.0;

/// Idle samples after a frame before its peaks are read (`IRReception.c`,
/// `noSignal < 2`).
const IDLE_SYMBOLS: f64 = 2.0;

/// The register-level view of one decoded frame (what a real board's I2C registers
/// give, before encoding): one per detection of the board model, same index.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardFrame {
    /// Each receiver's peak, ADC counts (ambient subtracted, clipped to 4095); 0 for
    /// a receiver that did not decode the frame (the firmware ignores those).
    pub peaks: [f64; N_RX],
    /// The raw range (registers 5-6) consistent with the reading's range through the
    /// model's calibration (noise included), counts.
    pub range_raw: f64,
    /// The strongest receiver's peak (registers 7-8), counts.
    pub max_peak: f64,
    /// The strongest receiver's index (register 9).
    pub max_sensor: u8,
    /// The bearing the board reports (registers 3-4), rad: the firmware's angle plus
    /// the bearing noise; equal to the reading's.
    pub bearing_rad: f64,
    /// When the board decoded it, s of simulated time.
    pub decoded_at_s: f64,
}

/// The board model's constants, computed once.
#[derive(Debug, Clone)]
pub(super) struct Board {
    p: BoardParams,
    cos_a: [f64; N_RX],
    sin_a: [f64; N_RX],
    rad: [f64; N_RX],
    /// Raw range of a copy of one count on its receivers' axes, averaged over
    /// bearings (the calibration's inverse intensity law).
    cal: f64,
    /// Decoding threshold, counts.
    thr: f64,
    seed: u64,
}

/// The firmware's reading of one frame from its peaks.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Firmware {
    angle: f64,
    range_raw: f64,
    max_peak: f64,
    max_sensor: usize,
}

/// One sender's light on the 12 receivers during this period.
#[derive(Debug, Clone, Copy)]
struct Signal {
    sender: RobotId,
    peaks: [f64; N_RX],
    /// The sender's copies: `copies[first..end]`.
    first: usize,
    end: usize,
}

/// One frame on the air near the receiver.
#[derive(Debug, Clone, Copy)]
struct Frame {
    start: f64,
    signal: usize,
}

#[derive(Default)]
struct Scratch {
    copies: Vec<Detection>,
    signals: Vec<Signal>,
    frames: Vec<Frame>,
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

/// The receiver's lobe `max(0, c)^k` for `c = cos(delta) > 0`.
#[inline]
fn lobe(k: f64, c: f64) -> f64 {
    if k == 0.5 {
        c.sqrt()
    } else if k == 1.0 {
        c
    } else if k == 2.0 {
        c * c
    } else {
        exp(k * ln(c))
    }
}

/// A noiseless copy's intensity, 1/m: `1 / d_eq` for another robot's message;
/// `rho_wall / 2d` for an own return that reads `d` (calibrated on walls).
#[inline]
fn intensity(me: usize, p: &RabParams, c: &Detection) -> f64 {
    if c.reading.sender as usize == me {
        p.wall_reflectivity / (2.0 * c.reading.range_m)
    } else {
        1.0 / c.reading.range_m
    }
}

impl Board {
    pub fn new(p: BoardParams, rab: &RabParams, seed: u64) -> Self {
        let mut cos_a = [0.0; N_RX];
        let mut sin_a = [0.0; N_RX];
        let mut rad = [0.0; N_RX];
        for i in 0..N_RX {
            rad[i] = RECEIVER_DEG[i].to_radians();
            (sin_a[i], cos_a[i]) = sin_cos(rad[i]);
        }
        let mut b = Board { p, cos_a, sin_a, rad, cal: 1.0, thr: COUNTS_PER_INV_M / rab.range_m, seed };
        let n = 3600;
        let mut sum = 0.0;
        for j in 0..n {
            let theta = (j as f64 + 0.5) * std::f64::consts::TAU / n as f64;
            let mut peaks = [0.0; N_RX];
            b.light(&mut peaks, theta, 1.0);
            sum += b.firmware(&peaks).map_or(0.0, |f| f.range_raw);
        }
        b.cal = sum / n as f64;
        b
    }

    /// Adds a copy of intensity `counts` arriving from `theta` (rad, robot frame).
    #[inline]
    fn light(&self, peaks: &mut [f64; N_RX], theta: f64, counts: f64) {
        let (s, c) = sin_cos(theta);
        for i in 0..N_RX {
            let cd = c * self.cos_a[i] + s * self.sin_a[i];
            if cd > 0.0 {
                peaks[i] += counts * lobe(self.p.lobe_exponent, cd);
            }
        }
    }

    /// The firmware's bearing and raw range over the decoded receivers' peaks (0 for
    /// the others), `IRReception.c` `DecodeData`; `None` if no peak is positive.
    fn firmware(&self, peaks: &[f64; N_RX]) -> Option<Firmware> {
        let (mut x, mut y) = (0.0, 0.0);
        let (mut p1, mut p2, mut s1, mut s2) = (0.0, 0.0, 0usize, 0usize);
        for i in 0..N_RX {
            let d = peaks[i];
            if d > 0.0 {
                x += d * self.cos_a[i];
                y += d * self.sin_a[i];
                if d > p1 {
                    (p2, s2, p1, s1) = (p1, s1, d, i);
                } else if d > p2 {
                    (p2, s2) = (d, i);
                }
            }
        }
        if p1 == 0.0 {
            return None;
        }
        let angle = if x != 0.0 { atan2(y, x) } else { 0.0 };
        // cos^2 floored: the firmware divides by it unguarded
        let c1 = cos(angle - self.rad[s1]).powi(2).max(1e-9);
        let c2 = cos(angle - self.rad[s2]).powi(2).max(1e-9);
        let v = p1.powi(4) / c1 + p2.powi(4) / c2;
        Some(Firmware { angle, range_raw: v.sqrt().sqrt(), max_peak: p1, max_sensor: s1 })
    }

    /// A uniform in [0, 1) from the hash of (seed, robot, k, salt).
    #[inline]
    fn unit(&self, robot: usize, k: i64, salt: u64) -> f64 {
        crate::hash::unit(self.seed, robot, k, salt)
    }

    /// Robot `robot`'s emission period, s (`dt` the control period).
    #[inline]
    fn period(&self, robot: usize, dt: f64) -> f64 {
        let base = if self.p.emit_period_s > 0.0 { self.p.emit_period_s } else { dt };
        base * (1.0 + self.p.emit_drift * (2.0 * self.unit(robot, 0, 1) - 1.0))
    }

    /// The start times of robot `robot`'s frames within `[lo, hi)`, s, pushed as
    /// frames of signal `signal`.
    fn frames_in(&self, robot: usize, signal: usize, lo: f64, hi: f64, dt: f64, out: &mut Vec<Frame>) {
        let t = self.period(robot, dt);
        let phase = t * self.unit(robot, 0, 2);
        let j = self.p.emit_jitter_s;
        let k0 = ((lo - phase - j) / t).floor() as i64;
        let k1 = ((hi - phase) / t).ceil() as i64;
        // bounded whatever the period, jitter and window (a period of 1e-300 s or a
        // jitter of 1e300 s would otherwise loop for ever); a board decodes one
        // frame of >= 6 ms at a time, so no sensible window holds this many
        let k1 = k1.min(k0.saturating_add(MAX_FRAMES_PER_WINDOW));
        for k in k0..=k1 {
            let start = phase + k as f64 * t + j * self.unit(robot, k, 3);
            if lo <= start && start < hi {
                out.push(Frame { start, signal });
            }
        }
    }
}

impl RabMedium {
    /// What robot `me`'s board delivers at time `time_s` (the start of the step,
    /// control period `dt_s`): one detection per frame decoded since the last
    /// period, in arrival order, appended to `out` (cleared first), and the same
    /// frames' register-level view to `frames` (same index). Only for the board
    /// model ([`Self::is_board`]); the ideal model's [`Self::receive_with`] is
    /// untouched by it.
    #[allow(clippy::too_many_arguments)]
    pub fn receive_board<R: Rng + ?Sized>(
        &self,
        me: usize,
        time_s: f64,
        dt_s: f64,
        poses: &[Pose],
        walls: &Walls,
        bodies: &Bodies,
        rng: &mut R,
        out: &mut Vec<Detection>,
        frames: &mut Vec<BoardFrame>,
        scratch: &mut RabScratch,
    ) {
        out.clear();
        frames.clear();
        let p = &self.params;
        let Some(board) = &self.board else { return };
        if !p.enabled {
            return;
        }
        SCRATCH.with_borrow_mut(|sc| {
            let Scratch { copies, signals, frames: air } = sc;
            copies.clear();
            signals.clear();
            air.clear();
            self.copies::<true, R>(me, poses, walls, bodies, false, rng, copies, scratch);
            board.signals(me, p, copies, signals);
            let dur = board.p.frame_s();
            let lag = dur + IDLE_SYMBOLS * board.p.symbol_s;
            // frames decoded in (time - dt, time]; those overlapping them
            let (lo, hi) = (time_s - dt_s - lag, time_s - lag);
            for (k, sg) in signals.iter().enumerate() {
                board.frames_in(sg.sender as usize, k, lo - dur, hi + dur, dt_s, air);
            }
            air.sort_by(|a, b| a.start.total_cmp(&b.start).then(a.signal.cmp(&b.signal)));
            let cap =
                if p.max_messages > 0 { board.p.queue_len.min(p.max_messages) } else { board.p.queue_len };
            for (ai, a) in air.iter().enumerate() {
                if !(lo < a.start && a.start <= hi) {
                    continue;
                }
                let Some((peaks, fw)) = board.decode(ai, air, signals, dur) else { continue };
                if p.loss_probability > 0.0 && rng.random::<f64>() < p.loss_probability {
                    continue;
                }
                if out.len() >= cap {
                    break; // queue full: the rest are dropped
                }
                let sg = &signals[a.signal];
                let c = &copies[sg.first + board.dominant(me, p, &copies[sg.first..sg.end], &peaks)];
                let zb = crate::normal::standard_normal(rng);
                let bearing = wrap_angle(fw.angle + zb * p.bearing_noise_rad);
                let d_eq = board.cal * COUNTS_PER_INV_M / fw.range_raw;
                let (range, raw) = if sg.sender as usize == me {
                    let est =
                        super::range::own_range(0.5 * d_eq * p.wall_reflectivity, p.own_range_sigma, rng);
                    (est, board.cal * COUNTS_PER_INV_M * p.wall_reflectivity / (2.0 * est))
                } else {
                    let est = super::range::noisy_range(p.range_noise, d_eq, rng);
                    (est, board.cal * COUNTS_PER_INV_M / est)
                };
                out.push(Detection {
                    reading: RabReading { bearing_rad: bearing, range_m: range, sender: sg.sender },
                    provenance: c.provenance,
                    true_bearing_rad: c.true_bearing_rad,
                    path_m: c.path_m,
                });
                frames.push(BoardFrame {
                    peaks,
                    range_raw: raw,
                    max_peak: fw.max_peak,
                    max_sensor: fw.max_sensor as u8,
                    bearing_rad: bearing,
                    decoded_at_s: a.start + lag,
                });
            }
        });
    }
}

impl Board {
    /// Groups the noiseless copies by sender (they come sender by sender) into each
    /// sender's light on the receivers; keeps only the senders some receiver can
    /// decode.
    fn signals(&self, me: usize, p: &RabParams, copies: &[Detection], out: &mut Vec<Signal>) {
        let mut i = 0;
        while i < copies.len() {
            let sender = copies[i].reading.sender;
            let mut sg = Signal { sender, peaks: [0.0; N_RX], first: i, end: i };
            while i < copies.len() && copies[i].reading.sender == sender {
                let c = &copies[i];
                self.light(&mut sg.peaks, c.true_bearing_rad, intensity(me, p, c) * COUNTS_PER_INV_M);
                i += 1;
            }
            sg.end = i;
            if sg.peaks.iter().any(|&v| v >= self.thr) {
                out.push(sg);
            }
        }
    }

    /// The index in `copies` (one sender's) of the copy that brings the most light to
    /// the receivers that decoded the frame (`peaks` > 0): the frame's provenance.
    fn dominant(&self, me: usize, p: &RabParams, copies: &[Detection], peaks: &[f64; N_RX]) -> usize {
        let mut best = (0usize, f64::NEG_INFINITY);
        for (k, c) in copies.iter().enumerate() {
            let mut light = [0.0; N_RX];
            self.light(&mut light, c.true_bearing_rad, intensity(me, p, c));
            let sum: f64 = (0..N_RX).filter(|&i| peaks[i] > 0.0).map(|i| light[i]).sum();
            if sum > best.1 {
                best = (k, sum);
            }
        }
        best.0
    }

    /// Decodes frame `air[ai]` against the frames overlapping it (module docs, 4):
    /// the decoded receivers' peaks (clipped) and the firmware's reading, or `None`
    /// if it is lost.
    fn decode(
        &self,
        ai: usize,
        air: &[Frame],
        signals: &[Signal],
        dur: f64,
    ) -> Option<([f64; N_RX], Firmware)> {
        let a = air[ai];
        let own = &signals[a.signal].peaks;
        // `air` is sorted by start: the frames overlapping `a` are its neighbours
        let busy = air[..ai].iter().rev().take_while(|b| a.start - b.start < dur);
        if busy.into_iter().any(|b| b.signal != a.signal && b.start < a.start) {
            return None; // the board was decoding b
        }
        let mut decoded = [true; N_RX];
        let mut peaks = *own;
        let same_start = air[..ai].iter().rev().take_while(|b| b.start == a.start);
        let later = air[ai + 1..].iter().take_while(|b| b.start - a.start < dur);
        for b in same_start.chain(later) {
            if b.signal == a.signal {
                continue;
            }
            let other = &signals[b.signal].peaks;
            for i in 0..N_RX {
                if other[i] >= self.thr {
                    decoded[i] = false;
                }
                peaks[i] += other[i];
            }
        }
        for i in 0..N_RX {
            peaks[i] = if decoded[i] && own[i] >= self.thr { peaks[i].min(ADC_MAX) } else { 0.0 };
        }
        self.firmware(&peaks).map(|fw| (peaks, fw))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Vec2;
    use crate::spec::{RabReception, RangeNoise, WallSpec};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn board() -> Board {
        Board::new(BoardParams::default(), &RabParams::default(), 7)
    }

    #[test]
    fn receivers_are_the_firmware_angles() {
        assert_eq!(RECEIVER_DEG, [15., 50., 75., 105., 133., 159., -165., -135., -105., -77., -50., -15.]);
        assert!((BoardParams::default().frame_s() - 9.2e-3).abs() < 1e-12);
    }

    #[test]
    fn one_copy_reads_its_bearing_and_distance() {
        let b = board();
        for deg in [-170.0, -90.0, -15.0, 0.0, 33.0, 90.0, 120.0] {
            let theta = f64::to_radians(deg);
            let mut peaks = [0.0; N_RX];
            b.light(&mut peaks, theta, COUNTS_PER_INV_M / 0.1);
            let fw = b.firmware(&peaks).unwrap();
            // the 12 receivers are irregular: a few degrees of bias at most
            assert!(
                wrap_angle(fw.angle - theta).abs() < 6f64.to_radians(),
                "{deg}: {}",
                fw.angle.to_degrees()
            );
            let d = b.cal * COUNTS_PER_INV_M / fw.range_raw;
            assert!((d - 0.1).abs() < 0.01, "{deg}: {d}");
        }
    }

    #[test]
    fn a_direct_and_a_mirror_copy_blend_into_one_bearing() {
        // modeling.md: leader 10 cm ahead, its mirror 45 deg toward the wall at 14.1 cm
        // (rho 0.7: equivalent 20.2 cm); the board reads one bearing between them
        let b = board();
        let mut peaks = [0.0; N_RX];
        b.light(&mut peaks, 0.0, COUNTS_PER_INV_M / 0.10);
        b.light(&mut peaks, -std::f64::consts::FRAC_PI_4, COUNTS_PER_INV_M * 0.7 / 0.02f64.sqrt());
        let fw = b.firmware(&peaks).unwrap();
        let deg = fw.angle.to_degrees();
        assert!(-30.0 < deg && deg < -5.0, "blended bearing {deg}");
        let d = b.cal * COUNTS_PER_INV_M / fw.range_raw;
        assert!(d < 0.10, "the mirror adds light: reads nearer, {d}");
    }

    fn quiet_board() -> RabParams {
        RabParams {
            bearing_noise_rad: 0.0,
            range_noise: RangeNoise::Inverse { sigma: 0.0 },
            own_range_sigma: 0.0,
            loss_probability: 0.0,
            reception: RabReception::Board(BoardParams {
                emit_drift: 0.0,
                emit_jitter_s: 0.0,
                ..Default::default()
            }),
            ..Default::default()
        }
    }

    fn world(poses: &[Pose]) -> (Walls, Bodies) {
        let walls = Walls::new(&[WallSpec {
            points: vec![Vec2::new(-2.0, 0.0), Vec2::new(2.0, 0.0)],
            closed: false,
        }]);
        let mut bodies = Bodies::new();
        bodies.rebuild(poses.iter().map(|p| p.position()), &vec![0.035; poses.len()]);
        (walls, bodies)
    }

    #[test]
    fn own_frame_off_a_wall_reads_its_distance() {
        let poses = [Pose::new(0.0, 0.085, 0.0)];
        let (walls, bodies) = world(&poses);
        let m = RabMedium::with_seed(quiet_board(), 3);
        let (mut out, mut fr) = (Vec::new(), Vec::new());
        let mut got = 0;
        for n in 0..20 {
            let t = n as f64 * 0.032;
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            m.receive_board(
                0,
                t,
                0.032,
                &poses,
                &walls,
                &bodies,
                &mut rng,
                &mut out,
                &mut fr,
                &mut RabScratch::default(),
            );
            assert!(out.len() <= 1 && fr.len() == out.len());
            for d in &out {
                got += 1;
                assert!((d.reading.range_m - 0.085).abs() < 0.01, "{d:?}");
                assert!((d.reading.bearing_rad + std::f64::consts::FRAC_PI_2).abs() < 0.05, "{d:?}");
            }
        }
        assert!(got >= 19, "one own frame per period: {got}");
    }

    #[test]
    fn overlapping_frames_collide() {
        // two senders with the same schedule reach a third robot at the same time:
        // receivers hearing both decode neither
        let b = Board::new(
            BoardParams { emit_drift: 0.0, emit_jitter_s: 0.0, ..Default::default() },
            &RabParams::default(),
            1,
        );
        let mut s1 = Signal { sender: 1, peaks: [0.0; N_RX], first: 0, end: 0 };
        let mut s2 = Signal { sender: 2, peaks: [0.0; N_RX], first: 0, end: 0 };
        b.light(&mut s1.peaks, 0.0, COUNTS_PER_INV_M / 0.1);
        b.light(&mut s2.peaks, 0.2, COUNTS_PER_INV_M / 0.1);
        let signals = [s1, s2];
        let air = [Frame { start: 0.0, signal: 0 }, Frame { start: 0.001, signal: 1 }];
        assert!(b.decode(0, &air, &signals, 9.2e-3).is_none(), "every receiver hears both");
        assert!(b.decode(1, &air, &signals, 9.2e-3).is_none(), "the board was busy");
        let apart = [Frame { start: 0.0, signal: 0 }, Frame { start: 0.01, signal: 1 }];
        assert!(b.decode(0, &apart, &signals, 9.2e-3).is_some());
        assert!(b.decode(1, &apart, &signals, 9.2e-3).is_some());
        // a weak sender behind: the front receivers still decode the first frame
        let mut s3 = Signal { sender: 3, peaks: [0.0; N_RX], first: 0, end: 0 };
        b.light(&mut s3.peaks, std::f64::consts::PI, COUNTS_PER_INV_M / 0.5);
        let signals = [s1, s3];
        assert!(b.decode(0, &air, &signals, 9.2e-3).is_some(), "captured on the receivers facing it");
    }

    #[test]
    fn the_dominant_copy_on_the_decoded_receivers_is_the_provenance() {
        use crate::rab::Provenance;
        use wallfollow_control::RabReading;
        let b = board();
        let p = RabParams::default();
        let copy = |bearing: f64, range: f64, provenance| Detection {
            reading: RabReading { bearing_rad: bearing, range_m: range, sender: 1 },
            provenance,
            true_bearing_rad: bearing,
            path_m: range,
        };
        let wall = crate::walls::SegmentId { wall: 0, segment: 0 };
        let copies = [copy(0.0, 0.10, Provenance::Direct), copy(-1.2, 0.20, Provenance::Wall(wall))];
        let mut all = [0.0; N_RX];
        for c in &copies {
            b.light(&mut all, c.true_bearing_rad, intensity(0, &p, c) * COUNTS_PER_INV_M);
        }
        assert_eq!(b.dominant(0, &p, &copies, &all), 0, "all receivers: the direct copy");
        // only the receivers at -77 and -105 deg decoded (the others collided)
        let mut some = [0.0; N_RX];
        some[8] = all[8];
        some[9] = all[9];
        assert_eq!(b.dominant(0, &p, &copies, &some), 1, "the wall-facing receivers: the mirror");
    }

    #[test]
    fn schedules_are_deterministic_and_periodic() {
        let b = board();
        let (mut a, mut c) = (Vec::new(), Vec::new());
        b.frames_in(5, 0, 0.0, 1.0, 0.032, &mut a);
        b.frames_in(5, 0, 0.0, 1.0, 0.032, &mut c);
        assert_eq!(a.len(), c.len());
        assert!((30..=33).contains(&a.len()), "{}", a.len());
        for w in a.windows(2) {
            let gap = w[1].start - w[0].start;
            assert!((0.030..0.035).contains(&gap), "{gap}");
        }
    }
}
