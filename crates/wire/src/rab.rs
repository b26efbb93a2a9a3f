//! The range & bearing (e-RandB) board's I2C register file: register map, a
//! decoder of the ten registers of one message, the inverse encoder for a simulated
//! board, the raw range's calibration, and a [`RegisterFile`] state machine a
//! simulated robot serves I2C reads from.
//!
//! Reference: argos3-epuck (demiurge-project), `erab_firmware/
//! e-RandB_firmware_parametric/`:
//! - `I2CSlaveDrv.c`, `read_register`: register 0 returns
//!   `GetReceptionData(&finalData)`, i.e. pops the next queued message into the
//!   latch `finalData` and returns 1 (`TRUE`), or returns 0 and leaves the latch
//!   as it was when the queue is empty (`queue.c`, `QueueOutFinal` only writes its
//!   output on success). Registers 1-2 are the data (`finalData.data >> 8`, `& 0xFF`:
//!   big-endian), 3-4 the bearing, 5-6 the range, 7-8 the strongest receiver's peak,
//!   9 that receiver's index (`max_sensor1`); 10-11 the upper bytes of a 32-bit
//!   payload. `I2C1ADD = 0x20` (7-bit; 0x40 on the e-puck's sercom, see
//!   [`crate::sercom::RAB_I2C_ADDR`]).
//! - `I2CSlaveDrv.c`, `write_register`: 12 transmit power, 13 then 14 the data to
//!   send (14 sends `(aux << 8) + value`), 15 send again, 16 re-measure ambient
//!   light (`InitAllIrPeaks`), 17 compute on board, 18 UART on/off.
//! - `IRReception.c`: `finalDataReceived.bearing = (int) (angle * 10000)` with
//!   `angle = atan2(y, x)` over the receivers (an `int` is 16 bits on the board's
//!   dsPIC, so the register holds a **signed** i16 in 1e-4 rad; several readers
//!   decode it unsigned and turn negative bearings into theta + 6.5536 rad: this
//!   decoder does not); `range = sqrt(sqrt(p1^4 / cos^2(angle - a1) + p2^4 /
//!   cos^2(angle - a2)))` from the two strongest peaks, an unsigned raw intensity,
//!   higher when closer. Receiver angles `SensorAngle[] = {15, 50, 75, 105, 133,
//!   159, -165, -135, -105, -77, -50, -15}` degrees.
//! - `queue.h`: `QUEUESIZEFINAL 10` messages; `queue.c`, `QueueInFinal`: a message
//!   arriving at a full queue is dropped.
//!
//! The raw range's calibration is argos3-epuck's real-robot sensor's
//! (`src/plugins/robots/e-puck/real_robot/real_epuck_range_and_bearing_sensor.cpp`,
//! `CalculateCalibratedRange` and the constructor's defaults `m_fExpA =
//! 9.06422181283387`, `m_fExpB = -0.00565074879677167`, `m_expK = 0.0867438559`):
//! range = K * exp(A + B * raw), in **centimetres** (the simulated sensor
//! `epuck_range_and_bearing_default_sensor.cpp` converts its ranges "to cm" before
//! the same exponential, and `src/testing/calibrate_epuck.cpp` fits `K = 20 /
//! exp(A + B * mean_raw)` with the robots 20 cm apart). [`RangeCalibration`]
//! returns metres.

use libm::{exp, log, round};

/// Register 0: reading it pops the next message into the latch; 1 if there was one.
pub const REG_DATA_READY: u8 = 0;
/// Register 1: data, high byte.
pub const REG_DATA_HI: u8 = 1;
/// Register 2: data, low byte.
pub const REG_DATA_LO: u8 = 2;
/// Register 3: bearing (i16, 1e-4 rad), high byte.
pub const REG_BEARING_HI: u8 = 3;
/// Register 4: bearing, low byte.
pub const REG_BEARING_LO: u8 = 4;
/// Register 5: raw range, high byte.
pub const REG_RANGE_HI: u8 = 5;
/// Register 6: raw range, low byte.
pub const REG_RANGE_LO: u8 = 6;
/// Register 7: strongest receiver's peak, high byte.
pub const REG_PEAK_HI: u8 = 7;
/// Register 8: peak, low byte.
pub const REG_PEAK_LO: u8 = 8;
/// Register 9: index 0..11 of the strongest receiver.
pub const REG_RECEIVER: u8 = 9;
/// Register 10: 32-bit payload, byte 3 (always 0 here: 16-bit data).
pub const REG_DATA_B3: u8 = 10;
/// Register 11: 32-bit payload, byte 2 (always 0 here).
pub const REG_DATA_B2: u8 = 11;
/// Write register 12: transmit power, 0 = full range, 255 = least.
pub const REG_TX_POWER: u8 = 12;
/// Write register 13: data to send, high byte.
pub const REG_TX_DATA_HI: u8 = 13;
/// Write register 14: data to send, low byte; writing it sends.
pub const REG_TX_DATA_LO: u8 = 14;
/// Write register 15: send the last data again.
pub const REG_TX_SEND: u8 = 15;
/// Write register 16: store the ambient light conditions.
pub const REG_STORE_LIGHT: u8 = 16;
/// Write register 17: compute bearing and range on the board (1) or not.
pub const REG_CALC_ON_BOARD: u8 = 17;
/// The registers one message occupies: 0..=9.
pub const MESSAGE_REGS: usize = 10;
/// Messages the board queues (`queue.h` `QUEUESIZEFINAL`).
pub const QUEUE_LEN: usize = 10;

/// The receivers' directions, degrees CCW from forward (`IRReception.c`
/// `SensorAngle`).
pub const RECEIVER_ANGLES_DEG: [i16; 12] = [15, 50, 75, 105, 133, 159, -165, -135, -105, -77, -50, -15];

/// One received message as the board's registers hold it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RabMessage {
    /// The sender's 16-bit payload.
    pub data: u16,
    /// Bearing of the sender, 1e-4 rad, signed, CCW from forward.
    pub bearing: i16,
    /// Raw range (intensity; higher is closer).
    pub range: u16,
    /// Peak intensity at the strongest receiver.
    pub peak: u16,
    /// Index 0..11 of the strongest receiver.
    pub receiver: u8,
}

/// Bearing in rad -> the register's i16 in 1e-4 rad, as the firmware stores it:
/// normalised to [-pi, pi] (atan2's range) and truncated toward zero (`(int)
/// (angle * 10000)`). NaN gives 0.
pub fn bearing_to_raw(theta_rad: f64) -> i16 {
    use core::f64::consts::PI;
    if !theta_rad.is_finite() {
        return 0;
    }
    let mut t = libm::fmod(theta_rad, 2.0 * PI);
    if t > PI {
        t -= 2.0 * PI;
    } else if t < -PI {
        t += 2.0 * PI;
    }
    // |t| <= pi, so |t * 1e4| <= 31416: in range, truncation as the C cast.
    (t * 10_000.0) as i16
}

/// The register's bearing, rad.
pub fn bearing_from_raw(raw: i16) -> f64 {
    f64::from(raw) * 1e-4
}

/// The receiver whose direction is nearest `theta_rad` (ties to the lower index).
pub fn nearest_receiver(theta_rad: f64) -> u8 {
    let deg = f64::from(bearing_to_raw(theta_rad)) * 1e-4 * 180.0 / core::f64::consts::PI;
    let mut best = 0u8;
    let mut best_d = f64::INFINITY;
    for (i, &a) in RECEIVER_ANGLES_DEG.iter().enumerate() {
        let mut d = libm::fabs(deg - f64::from(a));
        if d > 180.0 {
            d = 360.0 - d;
        }
        if d < best_d {
            best_d = d;
            best = i as u8;
        }
    }
    best
}

impl RabMessage {
    /// Decodes registers 0..=9 as read after a pop; `None` if register 0 said
    /// the queue was empty (the other registers then hold the previous message).
    pub fn from_registers(regs: &[u8; MESSAGE_REGS]) -> Option<Self> {
        if regs[0] == 0 {
            return None;
        }
        let be = |i: usize| u16::from_be_bytes([regs[i], regs[i + 1]]);
        Some(Self { data: be(1), bearing: be(3) as i16, range: be(5), peak: be(7), receiver: regs[9] })
    }

    /// Registers 0..=9 for this message, register 0 = 1 (ready).
    pub fn to_registers(&self) -> [u8; MESSAGE_REGS] {
        let mut r = [0u8; MESSAGE_REGS];
        r[0] = 1;
        r[1..3].copy_from_slice(&self.data.to_be_bytes());
        r[3..5].copy_from_slice(&self.bearing.to_be_bytes());
        r[5..7].copy_from_slice(&self.range.to_be_bytes());
        r[7..9].copy_from_slice(&self.peak.to_be_bytes());
        r[9] = self.receiver;
        r
    }

    /// One register of this message (1..=11; register 0 is the queue's, others 0).
    pub fn register(&self, reg: u8) -> u8 {
        match reg {
            1..=9 => self.to_registers()[reg as usize],
            _ => 0,
        }
    }

    /// Bearing, rad.
    pub fn bearing_rad(&self) -> f64 {
        bearing_from_raw(self.bearing)
    }

    /// A simulated detection as the board would report it: `bearing_rad` and
    /// `range_m` quantised as the firmware does, the peak set to the raw range (the
    /// firmware's range is about the strongest peak for a sender between two
    /// receivers) and the receiver nearest the bearing.
    pub fn from_detection(data: u16, range_m: f64, bearing_rad: f64, cal: &RangeCalibration) -> Self {
        let range = cal.raw_from_range_m(range_m);
        Self {
            data,
            bearing: bearing_to_raw(bearing_rad),
            range,
            peak: range,
            receiver: nearest_receiver(bearing_rad),
        }
    }
}

/// The raw range's calibration, range_cm = K * exp(A + B * raw) (argos3-epuck
/// real-robot sensor, see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeCalibration {
    /// K, cm (the per-robot gain `calibrate_epuck` fits).
    pub k: f64,
    /// A (dimensionless).
    pub a: f64,
    /// B, per raw unit (negative: a stronger signal is nearer).
    pub b: f64,
}

impl Default for RangeCalibration {
    /// argos3-epuck's defaults.
    fn default() -> Self {
        Self { k: 0.0867438559, a: 9.06422181283387, b: -0.00565074879677167 }
    }
}

impl RangeCalibration {
    /// Range from a raw intensity, m.
    pub fn range_m(&self, raw: u16) -> f64 {
        self.k * exp(self.a + self.b * f64::from(raw)).max(0.0) / 100.0
    }

    /// The raw intensity the board reports at `range_m` (the inverse, rounded and
    /// clamped to 0..=65535: the nearest raw value whose range is nearest).
    /// A range of 0 or less saturates at 65535; NaN gives 0 (nothing heard).
    pub fn raw_from_range_m(&self, range_m: f64) -> u16 {
        if range_m.is_nan() {
            return 0;
        }
        if range_m <= 0.0 {
            return u16::MAX;
        }
        let raw = (log(range_m * 100.0 / self.k) - self.a) / self.b;
        if raw.is_nan() {
            return 0;
        }
        round(raw.clamp(0.0, f64::from(u16::MAX))) as u16
    }
}

/// The board's message queue and latch, as a simulated robot serves them: the
/// simulator [`push`](RegisterFile::push)es detections, the link
/// [`read`](RegisterFile::read)s registers. Alloc-free ring of `N` messages
/// ([`QUEUE_LEN`] = 10 by default, the firmware's).
#[derive(Debug, Clone)]
pub struct RegisterFile<const N: usize = QUEUE_LEN> {
    queue: [RabMessage; N],
    head: usize,
    len: usize,
    latch: RabMessage,
    aux: u8,
    /// Messages dropped because the queue was full.
    pub dropped: u64,
    /// Last value written to the transmit power register.
    pub tx_power: u8,
    /// The data last given to send (registers 13, 14), if any.
    pub tx_data: Option<u16>,
    /// Sends asked for (writes of register 14 or 15).
    pub transmissions: u64,
    /// Last value written to register 17.
    pub calc_on_board: u8,
}

impl<const N: usize> Default for RegisterFile<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> RegisterFile<N> {
    /// An empty queue, a zero latch.
    pub fn new() -> Self {
        Self {
            queue: [RabMessage::default(); N],
            head: 0,
            len: 0,
            latch: RabMessage::default(),
            aux: 0,
            dropped: 0,
            tx_power: 0,
            tx_data: None,
            transmissions: 0,
            calc_on_board: 0,
        }
    }

    /// Messages waiting.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no message waits.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Queues a received message; `false` (and counted in `dropped`) when the
    /// queue is full, as the firmware's `QueueInFinal`.
    pub fn push(&mut self, m: RabMessage) -> bool {
        if self.len >= N {
            self.dropped += 1;
            return false;
        }
        self.queue[(self.head + self.len) % N] = m;
        self.len += 1;
        true
    }

    /// Empties the queue (the latch keeps its message).
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// The latched message.
    pub fn latch(&self) -> RabMessage {
        self.latch
    }

    /// An I2C read of register `reg`: register 0 pops into the latch and returns
    /// 1, or 0 with the latch unchanged; 1..=11 read the latch; others read 0.
    pub fn read(&mut self, reg: u8) -> u8 {
        if reg == REG_DATA_READY {
            if self.len == 0 {
                return 0;
            }
            self.latch = self.queue[self.head];
            self.head = (self.head + 1) % N;
            self.len -= 1;
            return 1;
        }
        self.latch.register(reg)
    }

    /// An I2C write of `value` into register `reg`.
    pub fn write(&mut self, reg: u8, value: u8) {
        match reg {
            REG_TX_POWER => self.tx_power = value,
            REG_TX_DATA_HI => self.aux = value,
            REG_TX_DATA_LO => {
                self.tx_data = Some(u16::from_be_bytes([self.aux, value]));
                self.transmissions += 1;
            }
            REG_TX_SEND => self.transmissions += 1,
            REG_CALC_ON_BOARD => self.calc_on_board = value,
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_bearing_is_signed() {
        // -1.25 rad (sender on the right): (int)(-1.25 * 10000) = -12500 = 0xCF2C.
        let m = RabMessage {
            data: 0x1234,
            bearing: bearing_to_raw(-1.25),
            range: 0x0280,
            peak: 0x0301,
            receiver: 8,
        };
        assert_eq!(m.bearing, -12500);
        let regs = m.to_registers();
        assert_eq!(regs, [1, 0x12, 0x34, 0xCF, 0x2C, 0x02, 0x80, 0x03, 0x01, 8]);
        let back = RabMessage::from_registers(&regs).unwrap();
        assert_eq!(back, m);
        assert!((back.bearing_rad() + 1.25).abs() < 1e-12);
        // The unsigned misreading would give 0xCF2C * 1e-4 = 5.3036 rad.
        assert!(back.bearing_rad() < 0.0);
    }

    #[test]
    fn empty_pop_decodes_to_none() {
        let regs = [0u8, 1, 2, 3, 4, 5, 6, 7, 8, 9];
        assert_eq!(RabMessage::from_registers(&regs), None);
    }

    #[test]
    fn bearing_truncates_like_the_firmware_and_wraps() {
        assert_eq!(bearing_to_raw(0.12349), 1234);
        assert_eq!(bearing_to_raw(-0.12349), -1234);
        assert_eq!(bearing_to_raw(core::f64::consts::PI), 31415);
        assert_eq!(bearing_to_raw(-core::f64::consts::PI), -31415);
        assert_eq!(bearing_to_raw(2.0 * core::f64::consts::PI - 0.5), -5000);
        assert_eq!(bearing_to_raw(f64::NAN), 0);
    }

    #[test]
    fn nearest_receiver_from_the_firmware_table() {
        assert_eq!(nearest_receiver(0.0), 0); // 15 and -15 tie: lower index
        assert_eq!(nearest_receiver(-0.3), 11);
        assert_eq!(nearest_receiver(core::f64::consts::PI), 6); // -165
        assert_eq!(nearest_receiver(1.57), 2); // 75 vs 105: 90 ties, 89.95 -> 75
    }

    #[test]
    fn range_calibration_units_and_inverse() {
        let c = RangeCalibration::default();
        // K was fitted so that the mean raw value at 20 cm reads 20 cm.
        let raw20 = c.raw_from_range_m(0.20);
        assert!((c.range_m(raw20) - 0.20).abs() < 0.002, "{}", c.range_m(raw20));
        assert!(c.range_m(0) > 7.0); // raw 0: K e^A = 7.5 m, "nothing heard"
        // Monotone: stronger is nearer.
        assert!(c.range_m(1000) < c.range_m(500));
        for raw in (0..=4095u16).step_by(7) {
            assert_eq!(c.raw_from_range_m(c.range_m(raw)), raw);
        }
        assert_eq!(c.raw_from_range_m(0.0), u16::MAX);
        assert_eq!(c.raw_from_range_m(f64::NAN), 0);
        assert_eq!(c.raw_from_range_m(1e9), 0);
    }

    #[test]
    fn register_file_queue_latch_and_overflow() {
        let mut rf: RegisterFile<3> = RegisterFile::new();
        assert_eq!(rf.read(REG_DATA_READY), 0);
        let msg = |d: u16| RabMessage { data: d, bearing: -(d as i16), ..RabMessage::default() };
        for d in 1..=4 {
            rf.push(msg(d));
        }
        assert_eq!((rf.len(), rf.dropped), (3, 1));
        for d in 1..=3u16 {
            assert_eq!(rf.read(REG_DATA_READY), 1);
            let mut regs = [0u8; MESSAGE_REGS];
            regs[0] = 1;
            for r in 1..MESSAGE_REGS as u8 {
                regs[r as usize] = rf.read(r);
            }
            assert_eq!(RabMessage::from_registers(&regs), Some(msg(d)));
        }
        // Empty: 0, and the latch still holds the last message.
        assert_eq!(rf.read(REG_DATA_READY), 0);
        assert_eq!(rf.read(REG_DATA_LO), 3);
        rf.write(REG_TX_POWER, 7);
        rf.write(REG_TX_DATA_HI, 0xAB);
        rf.write(REG_TX_DATA_LO, 0xCD);
        assert_eq!((rf.tx_power, rf.tx_data, rf.transmissions), (7, Some(0xABCD), 1));
    }

    #[test]
    fn detection_encoding() {
        let c = RangeCalibration::default();
        let m = RabMessage::from_detection(5, 0.3, -2.0, &c);
        assert_eq!(m.bearing, -20000);
        assert!((c.range_m(m.range) - 0.3).abs() < 0.3 * 0.01);
        assert_eq!(m.receiver, 8); // -105 deg is nearest -114.6
    }
}
