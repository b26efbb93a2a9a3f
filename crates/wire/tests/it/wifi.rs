use proptest::collection::vec;
use proptest::prelude::*;
use wallfollow_wire::SensorPacket;
use wallfollow_wire::wifi::{Command, CommandDecoder, IMAGE_LEN, Reply, ReplyDecoder};

/// A decoded reply, owned, so runs with different chunkings can be compared.
#[derive(Debug, PartialEq)]
enum Owned {
    Sensors(Vec<u8>),
    Empty,
    Image(usize, Vec<u8>),
    ImageEnd,
}

fn run(chunks: &[&[u8]]) -> (Vec<Owned>, ReplyDecoder) {
    let mut d = ReplyDecoder::new();
    let mut out: Vec<Owned> = Vec::new();
    for c in chunks {
        for r in d.feed(c) {
            match r {
                Reply::Sensors(p) => out.push(Owned::Sensors(p.encode_wifi().to_vec())),
                Reply::Empty => out.push(Owned::Empty),
                // Merge consecutive image pieces so chunking does not show.
                Reply::ImageChunk { offset, data } => match out.last_mut() {
                    Some(Owned::Image(o, v)) if *o + v.len() == offset => v.extend_from_slice(data),
                    _ => out.push(Owned::Image(offset, data.to_vec())),
                },
                Reply::ImageEnd => out.push(Owned::ImageEnd),
            }
        }
    }
    (out, d)
}

fn split<'a>(bytes: &'a [u8], cuts: &[usize]) -> Vec<&'a [u8]> {
    let mut cuts: Vec<usize> = cuts.iter().map(|c| c % (bytes.len() + 1)).collect();
    cuts.sort_unstable();
    let mut parts = Vec::new();
    let mut at = 0;
    for c in cuts {
        parts.push(&bytes[at..c]);
        at = c;
    }
    parts.push(&bytes[at..]);
    parts
}

#[derive(Debug, Clone)]
enum Packet {
    Empty,
    Sensors(Vec<u8>),
    Image(u8),
}

fn packet() -> impl Strategy<Value = Packet> {
    prop_oneof![
        Just(Packet::Empty),
        vec(any::<u8>(), 104).prop_map(Packet::Sensors),
        any::<u8>().prop_map(Packet::Image),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn reply_decoder_never_panics_and_ignores_chunking(
        bytes in vec(any::<u8>(), 0..600),
        cuts in vec(any::<usize>(), 0..20),
    ) {
        let (whole, d1) = run(&[&bytes]);
        let (parts, d2) = run(&split(&bytes, &cuts));
        prop_assert_eq!(whole, parts);
        prop_assert_eq!(d1.stats(), d2.stats());
    }

    #[test]
    fn encoded_streams_decode_to_what_was_sent(
        packets in vec(packet(), 0..6),
        cuts in vec(any::<usize>(), 0..30),
    ) {
        let mut stream = Vec::new();
        let mut want = Vec::new();
        for p in &packets {
            match p {
                Packet::Empty => {
                    stream.push(3);
                    want.push(Owned::Empty);
                }
                Packet::Sensors(b) => {
                    stream.push(2);
                    stream.extend_from_slice(b);
                    want.push(Owned::Sensors(b.clone()));
                }
                Packet::Image(fill) => {
                    stream.push(1);
                    stream.extend(std::iter::repeat_n(*fill, IMAGE_LEN));
                    want.push(Owned::Image(0, vec![*fill; IMAGE_LEN]));
                    want.push(Owned::ImageEnd);
                }
            }
        }
        let (got, d) = run(&split(&stream, &cuts));
        prop_assert_eq!(got, want);
        prop_assert_eq!(d.stats().malformed, 0);
        prop_assert!(!d.mid_packet());
    }

    #[test]
    fn sensor_packet_bytes_round_trip(b in vec(any::<u8>(), 104)) {
        let p = SensorPacket::decode(&b).unwrap();
        prop_assert_eq!(&p.encode_wifi()[..], &b[..]);
        let q = SensorPacket::decode(&b[..103]).unwrap();
        prop_assert_eq!(&q.encode_sercom()[..], &b[..103]);
    }

    #[test]
    fn command_round_trip_and_robot_side_decoder(
        cmds in vec(vec(any::<u8>(), 20), 0..5),
        junk in vec(any::<u8>(), 0..30),
        cuts in vec(any::<usize>(), 0..10),
    ) {
        // Garbage first (without 0x80, which would start a packet), then commands.
        let mut stream: Vec<u8> = junk.into_iter().filter(|&b| b != 0x80).collect();
        let mut want = Vec::new();
        for c in &cmds {
            let mut b = [0u8; 21];
            b[0] = 0x80;
            b[1..].copy_from_slice(c);
            let cmd = Command::from_bytes(&b).unwrap();
            prop_assert_eq!(cmd.to_bytes(), b);
            stream.extend_from_slice(&b);
            want.push(cmd);
        }
        let mut d = CommandDecoder::new();
        let mut got = Vec::new();
        for part in split(&stream, &cuts) {
            let mut input = part;
            while let Some(c) = d.next_command(&mut input) {
                got.push(c);
            }
        }
        prop_assert_eq!(got, want);
    }

    #[test]
    fn command_decoder_never_panics(bytes in vec(any::<u8>(), 0..300)) {
        let mut d = CommandDecoder::new();
        let mut input = &bytes[..];
        let mut n = 0u64;
        while d.next_command(&mut input).is_some() {
            n += 1;
        }
        prop_assert!(input.is_empty());
        prop_assert_eq!(n, d.commands);
    }
}
