//! Every decoder of wallfollow-wire on the same bytes: the WiFi reply stream and
//! command decoder, the sercom chain parser, a chain's reply decoder, the sync
//! scanner, the sensor packet, the R&B registers and register file. The first
//! byte sets the chunk size the streams are fed in, so chunk boundaries fall
//! everywhere; invariants that must hold for any input are asserted.
#![no_main]

use libfuzzer_sys::fuzz_target;
use wallfollow_wire::rab::MESSAGE_REGS;
use wallfollow_wire::sercom::{Chain, ChainParser, Command, SyncScanner};
use wallfollow_wire::wifi::{CommandDecoder, Reply, ReplyDecoder};
use wallfollow_wire::{RabMessage, RegisterFile, SensorPacket};

fuzz_target!(|data: &[u8]| {
    let Some((&first, body)) = data.split_first() else {
        return;
    };
    let chunk = usize::from(first % 64) + 1;

    // WiFi replies, fed in chunks and whole: the same counts either way.
    let mut a = ReplyDecoder::new();
    let mut b = ReplyDecoder::new();
    for part in body.chunks(chunk) {
        for r in a.feed(part) {
            if let Reply::ImageChunk { offset, data } = r {
                assert!(offset + data.len() <= wallfollow_wire::wifi::IMAGE_LEN);
            }
        }
    }
    b.feed(body).for_each(drop);
    assert_eq!(a.stats(), b.stats());
    a.reset();

    // WiFi commands (the robot's side).
    let mut d = CommandDecoder::new();
    for part in body.chunks(chunk) {
        let mut input = part;
        while let Some(c) = d.next_command(&mut input) {
            assert_eq!(c.to_bytes()[0], 0x80);
        }
    }

    // Sercom chains (the robot's side).
    let mut p = ChainParser::new();
    for part in body.chunks(chunk) {
        let mut input = part;
        while p.next_event(&mut input).is_some() {}
        assert!(input.is_empty());
    }

    // A chain built from the bytes, and its reply decoded from the same bytes.
    let mut chain = Chain::new();
    let mut input = body;
    let mut parser = ChainParser::new();
    while let Some(e) = parser.next_event(&mut input) {
        if let wallfollow_wire::sercom::Event::Command(c) = e {
            chain.push(c);
        }
        if chain.commands().len() >= 16 {
            break;
        }
    }
    let n = chain.reply_len().min(body.len());
    if let Ok(replies) = chain.decode_reply(&body[..n]) {
        for (c, r) in replies {
            let mut out = Vec::new();
            r.encode_into(&mut out);
            assert_eq!(out.len(), c.reply_len());
        }
    }
    let _ = Command::from_parts(first, body.get(..usize::from(first % 20)).unwrap_or(&[]));

    // Sync scanner.
    let mut s = SyncScanner::new();
    let mut rest = body;
    while let Some(i) = s.feed(rest) {
        assert!(i >= 1 && i <= rest.len());
        rest = &rest[i..];
    }

    // Sensor packets of every length.
    if let Ok(p) = SensorPacket::decode(body) {
        assert_eq!(&p.encode_wifi()[..body.len()], body);
    }

    // R&B registers and the register file.
    let mut rf: RegisterFile = RegisterFile::new();
    for w in body.chunks(MESSAGE_REGS) {
        if let Ok(regs) = <[u8; MESSAGE_REGS]>::try_from(w) {
            if let Some(m) = RabMessage::from_registers(&regs) {
                let mut want = regs;
                want[0] = 1;
                assert_eq!(m.to_registers(), want);
                rf.push(m);
            }
        }
        for &r in w {
            if r & 1 == 0 {
                let _ = rf.read(r >> 1);
            } else {
                rf.write(r >> 1, first);
            }
        }
        assert!(rf.len() <= 10);
    }
});
