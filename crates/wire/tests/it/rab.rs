use proptest::collection::vec;
use proptest::prelude::*;
use wallfollow_wire::rab::{MESSAGE_REGS, bearing_from_raw, bearing_to_raw};
use wallfollow_wire::{RabMessage, RangeCalibration, RegisterFile};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    #[test]
    fn registers_round_trip(regs in any::<[u8; MESSAGE_REGS]>()) {
        match RabMessage::from_registers(&regs) {
            None => prop_assert_eq!(regs[0], 0),
            Some(m) => {
                let mut want = regs;
                want[0] = 1;
                prop_assert_eq!(m.to_registers(), want);
            }
        }
    }

    #[test]
    fn bearing_quantisation_is_within_1e_4(theta in -3.0f64..3.0) {
        let raw = bearing_to_raw(theta);
        prop_assert!((bearing_from_raw(raw) - theta).abs() < 1e-4);
        if theta < -1.001e-4 {
            prop_assert!(raw < 0);
        }
        if theta >= 0.0 {
            prop_assert!(raw >= 0);
        }
    }

    #[test]
    fn any_float_is_safe(x in any::<f64>()) {
        let c = RangeCalibration::default();
        let _ = bearing_to_raw(x);
        let _ = c.raw_from_range_m(x);
        let m = RabMessage::from_detection(0, x, x, &c);
        prop_assert!(m.receiver < 12);
    }

    #[test]
    fn register_file_is_a_fifo_with_a_latch(ops in vec(any::<(bool, u8, u16)>(), 0..200)) {
        let mut rf: RegisterFile = RegisterFile::new();
        let mut model: std::collections::VecDeque<RabMessage> = Default::default();
        let mut latch = RabMessage::default();
        for (push, reg, v) in ops {
            if push {
                let m = RabMessage { data: v, bearing: v as i16, range: !v, peak: v / 3, receiver: (v % 12) as u8 };
                let ok = rf.push(m);
                prop_assert_eq!(ok, model.len() < 10);
                if ok { model.push_back(m); }
            } else {
                let reg = reg % 24;
                let got = rf.read(reg);
                if reg == 0 {
                    match model.pop_front() {
                        Some(m) => { latch = m; prop_assert_eq!(got, 1); }
                        None => prop_assert_eq!(got, 0),
                    }
                } else {
                    prop_assert_eq!(got, latch.register(reg));
                }
            }
            prop_assert_eq!(rf.len(), model.len());
        }
    }
}
