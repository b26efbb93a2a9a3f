//! What the driver shows on a robot's four RGB LEDs (2, 4, 6, 8; `0xF6` over
//! sercom, bytes 6..18 of every WiFi command): the controller's mode and whether
//! (and on which of the period's R&B messages) it steered. A person or a camera
//! watching the arena sees what each robot is doing; the simulated robot
//! (`wallfollow fake-epuck`) reads the same bytes back, so its ground truth
//! (trajectory.csv's `mode` and `steered_*` columns, and the summary's metrics
//! that depend on them) holds what the controller behind the link decided, from
//! nothing but what a real robot receives.
//!
//! | LEDs | show | values (r, g, b, each 0..100 as the firmware takes them) |
//! |---|---|---|
//! | 2 and 8 (front) | the mode | `wall_follow` green (0, 100, 0), `wall_lost` yellow (100, 100, 0), `tracking` blue (0, 0, 100), `avoiding` red (100, 0, 0), `target_lost` magenta (100, 0, 100), `braitenberg` cyan (0, 100, 100), any other mode white (100, 100, 100) |
//! | 4 and 6 (back) | the R&B message steered on | dark: none; white at 10 (k + 1) for the period's k-th message, k < 10 (the board's queue) |
//!
//! A mode outside the table (a [`Mode::Custom`] one) shows white, which names no
//! mode: the fake logs such a robot as it logs one that shows nothing.

use wallfollow_control::Mode;

/// The modes with a colour, and their colours (r, g, b).
const COLOURS: [(Mode, [u8; 3]); 6] = [
    (Mode::WallFollow, [0, 100, 0]),
    (Mode::WallLost, [100, 100, 0]),
    (Mode::Tracking, [0, 0, 100]),
    (Mode::Avoiding, [100, 0, 0]),
    (Mode::TargetLost, [100, 0, 100]),
    (Mode::Braitenberg, [0, 100, 100]),
];

/// The colour of a mode without one of its own.
const OTHER: [u8; 3] = [100, 100, 100];

/// The most messages a steered index can name (the board's queue,
/// [`wallfollow_wire::rab::QUEUE_LEN`]).
const MAX_STEERED: usize = wallfollow_wire::rab::QUEUE_LEN;

/// A status as the LEDs show it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Status {
    /// The controller's mode, `None` for one without a colour.
    pub mode: Option<Mode>,
    /// The index, in the period's R&B messages as the board delivered them, of
    /// the one the controller steered on.
    pub steered: Option<usize>,
}

/// The twelve RGB bytes (LED 2, 4, 6, 8, each r, g, b) that show `mode` and
/// `steered` (an index beyond the board's queue shows as none).
pub fn encode(mode: Mode, steered: Option<usize>) -> [u8; 12] {
    let front = COLOURS.iter().find(|(m, _)| *m == mode).map_or(OTHER, |(_, c)| *c);
    let back = match steered {
        Some(k) if k < MAX_STEERED => [10 * (k as u8 + 1); 3],
        _ => [0; 3],
    };
    let mut rgb = [0u8; 12];
    rgb[0..3].copy_from_slice(&front);
    rgb[3..6].copy_from_slice(&back);
    rgb[6..9].copy_from_slice(&back);
    rgb[9..12].copy_from_slice(&front);
    rgb
}

/// What twelve RGB bytes show, `None` if they are not a status [`encode`] writes
/// (the LEDs dark, or set by something else).
pub fn decode(rgb: &[u8; 12]) -> Option<Status> {
    let (front, back) = (&rgb[0..3], &rgb[3..6]);
    if front != &rgb[9..12] || back != &rgb[6..9] {
        return None;
    }
    let mode = if front == OTHER { None } else { Some(COLOURS.iter().find(|(_, c)| c == front)?.0) };
    let steered = match back {
        [0, 0, 0] => None,
        &[v, g, b] if v == g && v == b && v % 10 == 0 && usize::from(v / 10) <= MAX_STEERED => {
            Some(usize::from(v / 10) - 1)
        }
        _ => return None,
    };
    Some(Status { mode, steered })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_status_round_trips_and_other_bytes_show_none() {
        for (m, _) in COLOURS {
            for steered in [None, Some(0), Some(4), Some(9)] {
                let rgb = encode(m, steered);
                assert_eq!(decode(&rgb), Some(Status { mode: Some(m), steered }), "{m:?} {steered:?}");
                assert!(rgb.iter().all(|&v| v <= 100), "the firmware's range");
            }
        }
        // golden bytes: tracking on the period's third message
        assert_eq!(encode(Mode::Tracking, Some(2)), [0, 0, 100, 30, 30, 30, 30, 30, 30, 0, 0, 100]);
        let custom = encode(Mode::Custom("homing"), Some(1));
        assert_eq!(decode(&custom), Some(Status { mode: None, steered: Some(1) }));
        assert_eq!(decode(&encode(Mode::Avoiding, Some(10))).unwrap().steered, None);
        assert_eq!(decode(&[0; 12]), None, "dark LEDs show no status");
        let mut odd = encode(Mode::WallFollow, None);
        odd[10] = 99;
        assert_eq!(decode(&odd), None);
        let mut odd = encode(Mode::WallFollow, Some(3));
        odd[4] = 41;
        assert_eq!(decode(&odd), None);
    }
}
