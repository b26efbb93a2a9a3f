//! The sensor packet: the 103-byte reply to advanced sercom's `0xF8` ("get all
//! sensors") and the 104-byte WiFi sensor packet (after its `0x02` header) that
//! carries the same 103 bytes plus one.
//!
//! Layout, all little-endian (e-puck2_main-processor `src/epuck1x/Asercom2.c`,
//! `run_asercom2`, case `0x8` "Get all sensors", in the order it fills `buffer`):
//!
//! | offset | field |
//! |---|---|
//! | 0-5 | accelerometer x, y, z, i16 raw |
//! | 6-17 | `e_read_acc_spheric()`: acceleration, orientation, inclination, f32 each (in that order) |
//! | 18-23 | gyro x, y, z, i16 raw |
//! | 24-35 | magnetometer x, y, z, f32 |
//! | 36 | temperature, i8 (`signed char getTemperature()`, `acc_gyro/e_lsm330.h`) |
//! | 37-52 | proximity ps0..ps7, u16 calibrated (`e_get_calibrated_prox`) |
//! | 53-68 | ambient light ps0..ps7, u16 |
//! | 69-70 | time-of-flight distance, u16 mm (`VL53L0X_get_dist_mm`) |
//! | 71-78 | microphone volumes 0..3, u16 |
//! | 79-82 | motor steps left, right, i16 (wrapping counters) |
//! | 83-84 | battery, u16 raw ADC (`getBatteryValueRaw`) |
//! | 85 | micro-SD state (1 ok) |
//! | 86-88 | TV remote: check, address, data |
//! | 89 | selector position 0..15 |
//! | 90-95 | ground sensors' proximity 0..2, u16 |
//! | 96-101 | ground sensors' ambient 0..2, u16 |
//! | 102 | sercom: spare byte, always 0 ("Additional empty byte for future use"); WiFi: the ESP32's button state |
//! | 103 | WiFi only: spare |
//!
//! The clients read the same offsets: gctronic `epuck_driver_cpp` (branch
//! `e-puck2_wifi`, `src/epuck2_driver_cpp.cpp`, `updateSensorsData`: `sensor[37]`..
//! proximity, `sensor[69]`/`[70]` ToF, `sensor[79]`.. steps, `sensor[102]` button)
//! and `unifr_api_epuck` (`epuck/epuck_wifi.py`: `SENSORS_PACKET_SIZE = 104`,
//! `get_prox` at 37 + 2i, `get_motors_steps` at 79 and 81, `get_tof` at 69,
//! `get_battery_level` at 83).

use crate::{le_i16, le_u16};

/// Length of the `0xF8` reply over advanced sercom, bytes.
pub const SERCOM_SENSORS_LEN: usize = 103;
/// Length of the WiFi sensor packet after its header byte, bytes.
pub const WIFI_SENSORS_LEN: usize = 104;

/// Offset of the proximity values in the packet.
pub const PROX_OFFSET: usize = 37;
/// Offset of the motor step counters in the packet.
pub const STEPS_OFFSET: usize = 79;

/// Every field of a sensor packet, as the firmware sends it (no unit conversion).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorPacket {
    /// Accelerometer x, y, z, raw.
    pub acc: [i16; 3],
    /// Acceleration magnitude from `e_read_acc_spheric`.
    pub acceleration: f32,
    /// Orientation from `e_read_acc_spheric`, degrees.
    pub orientation: f32,
    /// Inclination from `e_read_acc_spheric`, degrees.
    pub inclination: f32,
    /// Gyro x, y, z, raw.
    pub gyro: [i16; 3],
    /// Magnetic field x, y, z.
    pub magnetometer: [f32; 3],
    /// Temperature, deg C.
    pub temperature: i8,
    /// Calibrated IR proximity ps0..ps7 (higher is closer; the paper's raw values).
    pub prox: [u16; 8],
    /// Ambient light ps0..ps7.
    pub ambient: [u16; 8],
    /// Time-of-flight distance, mm.
    pub tof_mm: u16,
    /// Microphone volumes 0..3.
    pub mic: [u16; 4],
    /// Motor step counters left, right (wrap at 16 bits).
    pub steps: [i16; 2],
    /// Battery, raw ADC value.
    pub battery_raw: u16,
    /// Micro-SD state: 1 ok, 0 not.
    pub sd_state: u8,
    /// TV remote: check, address, data.
    pub tv_remote: [u8; 3],
    /// Selector position, 0..15.
    pub selector: u8,
    /// Ground sensors' proximity 0..2.
    pub ground_prox: [u16; 3],
    /// Ground sensors' ambient light 0..2.
    pub ground_ambient: [u16; 3],
    /// Byte 102: the button on WiFi, a spare 0 over sercom.
    pub button: u8,
    /// Byte 103 (WiFi only; 0 when decoded from a sercom reply).
    pub spare: u8,
}

fn le_f32(b: &[u8], i: usize) -> f32 {
    f32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}

/// A sensor packet of the wrong length.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("sensor packet of {got} bytes, expected 103 (sercom) or 104 (WiFi)")]
pub struct LengthError {
    /// Bytes given.
    pub got: usize,
}

impl SensorPacket {
    /// Decodes 103 bytes (sercom `0xF8` reply) or 104 (WiFi packet without its
    /// header). Any other length is an error; every byte pattern of the right
    /// length decodes (floats bit for bit, NaN included).
    pub fn decode(b: &[u8]) -> Result<Self, LengthError> {
        if b.len() != SERCOM_SENSORS_LEN && b.len() != WIFI_SENSORS_LEN {
            return Err(LengthError { got: b.len() });
        }
        let i16s = |o: usize| [le_i16(b, o), le_i16(b, o + 2), le_i16(b, o + 4)];
        let mut prox = [0u16; 8];
        let mut ambient = [0u16; 8];
        for k in 0..8 {
            prox[k] = le_u16(b, PROX_OFFSET + 2 * k);
            ambient[k] = le_u16(b, 53 + 2 * k);
        }
        let mut mic = [0u16; 4];
        for (k, m) in mic.iter_mut().enumerate() {
            *m = le_u16(b, 71 + 2 * k);
        }
        let u16s = |o: usize| [le_u16(b, o), le_u16(b, o + 2), le_u16(b, o + 4)];
        Ok(Self {
            acc: i16s(0),
            acceleration: le_f32(b, 6),
            orientation: le_f32(b, 10),
            inclination: le_f32(b, 14),
            gyro: i16s(18),
            magnetometer: [le_f32(b, 24), le_f32(b, 28), le_f32(b, 32)],
            temperature: b[36] as i8,
            prox,
            ambient,
            tof_mm: le_u16(b, 69),
            mic,
            steps: [le_i16(b, STEPS_OFFSET), le_i16(b, STEPS_OFFSET + 2)],
            battery_raw: le_u16(b, 83),
            sd_state: b[85],
            tv_remote: [b[86], b[87], b[88]],
            selector: b[89],
            ground_prox: u16s(90),
            ground_ambient: u16s(96),
            button: b[102],
            spare: if b.len() == WIFI_SENSORS_LEN { b[103] } else { 0 },
        })
    }

    /// The 104 bytes of the WiFi packet (without its `0x02` header).
    pub fn encode_wifi(&self) -> [u8; WIFI_SENSORS_LEN] {
        let mut b = [0u8; WIFI_SENSORS_LEN];
        let mut put = |o: usize, bytes: &[u8]| b[o..o + bytes.len()].copy_from_slice(bytes);
        for k in 0..3 {
            put(2 * k, &self.acc[k].to_le_bytes());
            put(18 + 2 * k, &self.gyro[k].to_le_bytes());
            put(24 + 4 * k, &self.magnetometer[k].to_le_bytes());
            put(90 + 2 * k, &self.ground_prox[k].to_le_bytes());
            put(96 + 2 * k, &self.ground_ambient[k].to_le_bytes());
        }
        put(6, &self.acceleration.to_le_bytes());
        put(10, &self.orientation.to_le_bytes());
        put(14, &self.inclination.to_le_bytes());
        put(36, &self.temperature.to_le_bytes());
        for k in 0..8 {
            put(PROX_OFFSET + 2 * k, &self.prox[k].to_le_bytes());
            put(53 + 2 * k, &self.ambient[k].to_le_bytes());
        }
        put(69, &self.tof_mm.to_le_bytes());
        for k in 0..4 {
            put(71 + 2 * k, &self.mic[k].to_le_bytes());
        }
        put(STEPS_OFFSET, &self.steps[0].to_le_bytes());
        put(STEPS_OFFSET + 2, &self.steps[1].to_le_bytes());
        put(83, &self.battery_raw.to_le_bytes());
        put(85, &[self.sd_state]);
        put(86, &self.tv_remote);
        put(89, &[self.selector]);
        put(102, &[self.button]);
        put(103, &[self.spare]);
        b
    }

    /// The 103 bytes of the sercom `0xF8` reply (the WiFi packet minus byte 103).
    pub fn encode_sercom(&self) -> [u8; SERCOM_SENSORS_LEN] {
        let mut b = [0u8; SERCOM_SENSORS_LEN];
        b.copy_from_slice(&self.encode_wifi()[..SERCOM_SENSORS_LEN]);
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A packet written byte by byte from the firmware's layout, not by the encoder.
    fn hand_built() -> [u8; 104] {
        let mut b = [0u8; 104];
        b[0..6].copy_from_slice(&[0x01, 0x00, 0xFF, 0xFF, 0x00, 0x80]); // acc 1, -1, -32768
        b[6..10].copy_from_slice(&[0x00, 0x00, 0x80, 0x3F]); // acceleration 1.0f
        b[10..14].copy_from_slice(&[0x00, 0x00, 0x00, 0xC0]); // orientation -2.0f
        b[14..18].copy_from_slice(&[0x00, 0x00, 0x20, 0x41]); // inclination 10.0f
        b[18..24].copy_from_slice(&[0x02, 0x00, 0xFE, 0xFF, 0x00, 0x01]); // gyro 2, -2, 256
        b[24..28].copy_from_slice(&[0x00, 0x00, 0x00, 0x3F]); // mag x 0.5f
        b[36] = 0xE7; // -25 deg C
        // prox ps0 = 150 (0x0096), ps7 = 4095 (0x0FFF)
        b[37] = 0x96;
        b[51] = 0xFF;
        b[52] = 0x0F;
        b[53] = 0x10; // ambient ps0 = 0x0210
        b[54] = 0x02;
        b[69] = 0xF4; // ToF 500 mm
        b[70] = 0x01;
        b[71] = 7; // mic0 = 7
        b[79..83].copy_from_slice(&[0x20, 0x03, 0xE0, 0xFC]); // steps 800, -800
        b[83] = 0x00; // battery 0x0E00 = 3584
        b[84] = 0x0E;
        b[85] = 1;
        b[86..89].copy_from_slice(&[1, 0x1E, 0x0C]);
        b[89] = 15;
        b[90] = 0x2C; // ground prox0 = 300
        b[91] = 0x01;
        b[100] = 0x01; // ground ambient2 = 0x0101
        b[101] = 0x01;
        b[102] = 1; // button
        b[103] = 0xAA;
        b
    }

    #[test]
    fn decodes_a_hand_built_packet_field_by_field() {
        let p = SensorPacket::decode(&hand_built()).unwrap();
        assert_eq!(p.acc, [1, -1, -32768]);
        assert_eq!(p.acceleration, 1.0);
        assert_eq!(p.orientation, -2.0);
        assert_eq!(p.inclination, 10.0);
        assert_eq!(p.gyro, [2, -2, 256]);
        assert_eq!(p.magnetometer, [0.5, 0.0, 0.0]);
        assert_eq!(p.temperature, -25);
        assert_eq!(p.prox, [150, 0, 0, 0, 0, 0, 0, 4095]);
        assert_eq!(p.ambient[0], 0x210);
        assert_eq!(p.tof_mm, 500);
        assert_eq!(p.mic, [7, 0, 0, 0]);
        assert_eq!(p.steps, [800, -800]);
        assert_eq!(p.battery_raw, 3584);
        assert_eq!(p.sd_state, 1);
        assert_eq!(p.tv_remote, [1, 0x1E, 0x0C]);
        assert_eq!(p.selector, 15);
        assert_eq!(p.ground_prox, [300, 0, 0]);
        assert_eq!(p.ground_ambient, [0, 0, 0x101]);
        assert_eq!(p.button, 1);
        assert_eq!(p.spare, 0xAA);
        assert_eq!(p.encode_wifi(), hand_built());
    }

    #[test]
    fn sercom_reply_is_the_first_103_bytes() {
        let wifi = hand_built();
        let p = SensorPacket::decode(&wifi[..103]).unwrap();
        assert_eq!(p.spare, 0);
        assert_eq!(p.steps, [800, -800]);
        assert_eq!(p.encode_sercom()[..], wifi[..103]);
    }

    #[test]
    fn wrong_lengths_are_errors() {
        for n in [0, 1, 102, 105, 200] {
            assert_eq!(SensorPacket::decode(&[0u8; 200][..n]), Err(LengthError { got: n }));
        }
    }
}
