//! The 19-byte "set all actuators" payload, shared by both PC links: it follows the
//! `0xF7` command byte in advanced sercom v2 and is bytes 2..=20 of the WiFi
//! command packet (the ESP32 copies those bytes verbatim into a `0xF7` command for
//! the main processor).
//!
//! Layout (e-puck2_main-processor `src/epuck1x/Asercom2.c`, `run_asercom2`, case
//! `0x9` "Set all actuators", which reads 19 bytes into `rx_buff`):
//!
//! | byte | meaning |
//! |---|---|
//! | 0 | flags: bit0 calibrate proximity, bit1 on-board obstacle avoidance, bit2 the speeds are step targets (`e_set_steps_*`) rather than speeds |
//! | 1-2 | left speed, steps/s, i16 little-endian (`rx_buff[1] + (rx_buff[2] << 8)`) |
//! | 3-4 | right speed, steps/s, i16 little-endian |
//! | 5 | LEDs: bit0 LED1, bit1 LED3, bit2 LED5, bit3 LED7, bit4 body LED, bit5 front LED |
//! | 6-17 | RGB LEDs 2, 4, 6, 8: red, green, blue each (0..100) |
//! | 18 | sound: bit0 Mario, bit1 Underworld, bit2 Star Wars, bit3 4 kHz tone, bit4 10 kHz tone, bit5 stop |
//!
//! Cross-checked with the clients gctronic `epuck_driver_cpp` (branch
//! `e-puck2_wifi`, `src/epuck2_driver_cpp.cpp`, `command[3..=20]`) and
//! `unifr_api_epuck` (`epuck/epuck_wifi.py`, `__init_command`, `__set_speed_left`).

use crate::le_i16;

/// Length of the actuator payload, bytes.
pub const ACTUATORS_LEN: usize = 19;

/// Flag bit (byte 0): calibrate the proximity sensors.
pub const FLAG_CALIBRATE_PROX: u8 = 0x01;
/// Flag bit (byte 0): the firmware's own obstacle avoidance.
pub const FLAG_OBSTACLE_AVOIDANCE: u8 = 0x02;
/// Flag bit (byte 0): the two values are step-counter settings, not speeds.
pub const FLAG_SET_STEPS: u8 = 0x04;

/// Sound bit (byte 18): stop any sound.
pub const SOUND_STOP: u8 = 0x20;

/// Everything one "set all actuators" command sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Actuators {
    /// Byte 0: [`FLAG_CALIBRATE_PROX`] | [`FLAG_OBSTACLE_AVOIDANCE`] | [`FLAG_SET_STEPS`].
    pub flags: u8,
    /// Left wheel speed, steps/s (the firmware clamps at +-1100).
    pub left_steps_s: i16,
    /// Right wheel speed, steps/s.
    pub right_steps_s: i16,
    /// Byte 5: LED1/3/5/7 (bits 0-3), body (bit 4), front (bit 5).
    pub leds: u8,
    /// RGB LEDs 2, 4, 6, 8 as r, g, b (0..100 each).
    pub rgb: [u8; 12],
    /// Byte 18: sound bits.
    pub sound: u8,
}

impl Actuators {
    /// Wheels at the given speeds, steps/s, everything else off.
    pub fn speeds(left_steps_s: i16, right_steps_s: i16) -> Self {
        Self { left_steps_s, right_steps_s, ..Self::default() }
    }

    /// The 19 bytes on the wire.
    pub fn to_bytes(&self) -> [u8; ACTUATORS_LEN] {
        let mut b = [0u8; ACTUATORS_LEN];
        b[0] = self.flags;
        b[1..3].copy_from_slice(&self.left_steps_s.to_le_bytes());
        b[3..5].copy_from_slice(&self.right_steps_s.to_le_bytes());
        b[5] = self.leds;
        b[6..18].copy_from_slice(&self.rgb);
        b[18] = self.sound;
        b
    }

    /// Reads the 19 bytes (every byte pattern is a valid payload).
    pub fn from_bytes(b: &[u8; ACTUATORS_LEN]) -> Self {
        let mut rgb = [0u8; 12];
        rgb.copy_from_slice(&b[6..18]);
        Self {
            flags: b[0],
            left_steps_s: le_i16(b, 1),
            right_steps_s: le_i16(b, 3),
            leds: b[5],
            rgb,
            sound: b[18],
        }
    }

    /// Whether byte 0 asks for step targets instead of speeds.
    pub fn sets_steps(&self) -> bool {
        self.flags & FLAG_SET_STEPS != 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn golden_speeds() {
        // 800 steps/s is 0x0320: `20 03`; -800 is 0xFCE0: `E0 FC`.
        let b = Actuators::speeds(800, -800).to_bytes();
        assert_eq!(&b[1..5], &[0x20, 0x03, 0xE0, 0xFC]);
        assert_eq!(b.iter().filter(|&&x| x != 0).count(), 4);
    }

    #[test]
    fn every_field_round_trips() {
        let a = Actuators {
            flags: FLAG_CALIBRATE_PROX | FLAG_SET_STEPS,
            left_steps_s: -1100,
            right_steps_s: 1100,
            leds: 0x3F,
            rgb: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 100],
            sound: SOUND_STOP,
        };
        let b = a.to_bytes();
        assert_eq!(b, [0x05, 0xB4, 0xFB, 0x4C, 0x04, 0x3F, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 100, 0x20]);
        assert_eq!(Actuators::from_bytes(&b), a);
        assert!(a.sets_steps());
    }
}
