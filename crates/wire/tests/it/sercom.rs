use proptest::collection::vec;
use proptest::prelude::*;
use wallfollow_wire::Actuators;
use wallfollow_wire::sercom::{Chain, ChainParser, Command, Event, ProximityMode, SyncScanner};

fn command() -> impl Strategy<Value = Command> {
    prop_oneof![
        (any::<i16>(), any::<i16>()).prop_map(|(left, right)| Command::SetSpeed { left, right }),
        Just(Command::GetSpeed),
        Just(Command::GetProximity),
        Just(Command::GetAmbient),
        (any::<i16>(), any::<i16>()).prop_map(|(left, right)| Command::SetSteps { left, right }),
        Just(Command::GetSteps),
        Just(Command::GetBattery),
        Just(Command::GetAllSensors),
        (any::<u8>(), any::<i16>(), any::<i16>(), any::<[u8; 12]>()).prop_map(|(f, l, r, rgb)| {
            Command::SetAllActuators(Actuators {
                flags: f,
                left_steps_s: l,
                right_steps_s: r,
                leds: f.rotate_left(3),
                rgb,
                sound: f ^ 0x5A,
            })
        }),
        any::<[u8; 12]>().prop_map(Command::SetRgb),
        Just(Command::GetButton),
        Just(Command::GetMicrophones),
        Just(Command::GetTof),
        Just(Command::GetSdState),
        any::<bool>().prop_map(Command::SetMagnetometer),
        prop_oneof![Just(ProximityMode::Off), Just(ProximityMode::Fast), Just(ProximityMode::Slow)]
            .prop_map(Command::SetProximityMode),
        any::<bool>().prop_map(Command::SetTof),
        (any::<u8>(), any::<u8>(), any::<u8>()).prop_map(|(addr, reg, value)| Command::I2cWrite {
            addr,
            reg,
            value
        }),
        (any::<u8>(), any::<u8>()).prop_map(|(addr, reg)| Command::I2cRead { addr, reg }),
    ]
}

fn parse_all(p: &mut ChainParser, parts: &[&[u8]]) -> Vec<Event> {
    let mut events = Vec::new();
    for part in parts {
        let mut input = *part;
        while let Some(e) = p.next_event(&mut input) {
            events.push(e);
        }
        assert!(input.is_empty());
    }
    events
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn chains_parse_back_to_their_commands(
        chains in vec(vec(command(), 1..8), 1..4),
        cut in any::<usize>(),
    ) {
        let mut stream = Vec::new();
        let mut want = Vec::new();
        for cmds in &chains {
            let chain = cmds.iter().fold(Chain::new(), |c, &x| c.with(x));
            stream.extend(chain.encode());
            want.extend(cmds.iter().map(|&c| Event::Command(c)));
            want.push(Event::End);
        }
        let cut = cut % (stream.len() + 1);
        let mut p = ChainParser::new();
        let got = parse_all(&mut p, &[&stream[..cut], &stream[cut..]]);
        prop_assert_eq!(got, want);
        prop_assert!(!p.mid_chain());
    }

    #[test]
    fn chain_replies_round_trip(cmds in vec(command(), 0..10), seed in any::<u8>()) {
        let chain = cmds.iter().fold(Chain::new(), |c, &x| c.with(x));
        let reply: Vec<u8> = (0..chain.reply_len())
            .map(|i| (i as u8).wrapping_mul(31).wrapping_add(seed))
            .collect();
        let mut again = Vec::new();
        for (_, r) in chain.decode_reply(&reply).unwrap() {
            r.encode_into(&mut again);
        }
        prop_assert_eq!(again, reply.clone());
        if !reply.is_empty() {
            prop_assert!(chain.decode_reply(&reply[1..]).is_err());
        }
    }

    #[test]
    fn parser_and_scanner_never_panic(bytes in vec(any::<u8>(), 0..400), cut in any::<usize>()) {
        let cut = cut % (bytes.len() + 1);
        let mut p = ChainParser::new();
        let a = parse_all(&mut p, &[&bytes]);
        let mut q = ChainParser::new();
        let b = parse_all(&mut q, &[&bytes[..cut], &bytes[cut..]]);
        prop_assert_eq!(a, b);
        let mut s = SyncScanner::new();
        let mut rest = &bytes[..];
        while let Some(i) = s.feed(rest) {
            prop_assert!(i >= 1 && i <= rest.len());
            rest = &rest[i..];
        }
    }
}
