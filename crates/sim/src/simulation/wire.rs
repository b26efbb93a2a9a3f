//! The wire between the world and the controllers: [`Wire::Ideal`] hands the
//! world's readings over and applies the commands as they are; [`Wire::Epuck2`]
//! passes both through what an e-puck2's link does to them
//! (`wallfollow_wire::quantise`), so `run` sees exactly what a controller driving
//! the fake robot over a link sees (issue #17, "Sim and link agree exactly").

use wallfollow_control::{RabReading, WheelCommand};
use wallfollow_wire::quantise;
use wallfollow_wire::{RangeCalibration, units::WheelUnits};

/// What lies between the world's sensors and motors and the controllers
/// (`[media] wire` in a scenario).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Wire {
    /// Controllers read the world's values at full precision and their wheel
    /// commands are applied as given.
    #[default]
    Ideal,
    /// As over an e-puck2's link: R&B bearings in 1e-4 rad (signed, truncated),
    /// ranges through the board's raw intensity and argos3-epuck's calibration,
    /// senders in 16 bits, at most the board's 10 queued messages, IR as the u16s
    /// the firmware sends, wheel speeds in whole steps/s clamped to +-1100.
    Epuck2,
}

/// The e-puck2 wire's conversions (the defaults the fake robot and the driver use).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Epuck2Wire {
    units: WheelUnits,
    cal: RangeCalibration,
}

impl Epuck2Wire {
    /// The wire of `wire`, `None` for the ideal one (so it costs nothing).
    pub fn of(wire: Wire) -> Option<Self> {
        match wire {
            Wire::Ideal => None,
            Wire::Epuck2 => Some(Self { units: WheelUnits::default(), cal: RangeCalibration::default() }),
        }
    }

    /// One period's readings as the controller behind the link gets them: the IR
    /// values through the sensor packet, the R&B readings through the board's
    /// queue and registers.
    pub fn readings(&self, ir_raw: &mut [u16; 8], rab: &mut Vec<RabReading>) {
        *ir_raw = quantise::ir_raw(*ir_raw);
        rab.truncate(quantise::rab_delivered(rab.len()));
        for r in rab.iter_mut() {
            let (sender, range_m, bearing_rad) =
                quantise::rab_reading(r.sender, r.range_m, r.bearing_rad, &self.cal);
            *r = RabReading { bearing_rad, range_m, sender };
        }
    }

    /// A wheel command as the robot applies it: whole steps/s, clamped.
    pub fn wheels(&self, w: WheelCommand) -> WheelCommand {
        WheelCommand {
            left_rad_s: quantise::wheel_rad_s(w.left_rad_s, &self.units),
            right_rad_s: quantise::wheel_rad_s(w.right_rad_s, &self.units),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ideal_costs_nothing_and_epuck2_quantises() {
        assert_eq!(Epuck2Wire::of(Wire::Ideal), None);
        let w = Epuck2Wire::of(Wire::Epuck2).unwrap();
        let mut ir = [0, 150, 4095, 0, 0, 0, 0, 7];
        let r = |s| RabReading { bearing_rad: -0.123456, range_m: 0.1234, sender: s };
        let mut rab: Vec<RabReading> = (0..12).map(r).collect();
        w.readings(&mut ir, &mut rab);
        assert_eq!(ir, [0, 150, 4095, 0, 0, 0, 0, 7]);
        assert_eq!(rab.len(), 10);
        assert_eq!(rab[3].sender, 3);
        assert_eq!(rab[0].bearing_rad, -1234.0 * 1e-4);
        assert!((rab[0].range_m - 0.1234).abs() < 0.1234 * 0.003 && rab[0].range_m != 0.1234);
        let c = w.wheels(WheelCommand { left_rad_s: 100.0, right_rad_s: -1.0 });
        let per = 1000.0 / (2.0 * std::f64::consts::PI);
        assert!((c.left_rad_s * per - 1100.0).abs() < 1e-9);
        assert!((c.right_rad_s * per + 159.0).abs() < 1e-9);
    }
}
