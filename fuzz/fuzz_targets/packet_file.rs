//! Arbitrary bytes as a packet file (packets back to back) into `codec::packets`.
//!
//! The iterator must cut the file into whole 64-byte packets in order and end with one
//! `WrongLength` error carrying the length of an incomplete tail, if there is one; each
//! whole packet is then peeked and decoded against the generic calibration, chaining
//! the reference from frame to frame as a receiver does. The file is read twice: as it
//! is, and with every packet's CRC rewritten so that decoding gets past the checksum.
#![no_main]

use facecast_protocol::Calibration;
use facecast_protocol::codec::{self, DecodeError, PACKET_LEN, Reference};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    read_file(data);
    let mut fixed = data.to_vec();
    for packet in fixed.chunks_exact_mut(PACKET_LEN) {
        let crc = codec::crc16(&packet[..PACKET_LEN - 2]);
        packet[PACKET_LEN - 2..].copy_from_slice(&crc.to_be_bytes());
    }
    read_file(&fixed);
});

fn read_file(data: &[u8]) {
    let calib = Calibration::generic();
    let mut reference = Reference::default();
    let mut count = 0;
    for (i, item) in codec::packets(data).enumerate() {
        count += 1;
        let start = i * PACKET_LEN;
        match item {
            Ok(packet) => {
                assert_eq!(packet, &data[start..start + PACKET_LEN]);
                let header = codec::peek(packet);
                if let Ok(frame) = codec::decode(packet, &calib, reference) {
                    assert!(header.is_ok(), "decode succeeded where peek failed");
                    reference = Reference::of(&frame);
                }
            }
            Err(e) => {
                let tail = data.len() - start;
                assert!(tail > 0 && tail < PACKET_LEN, "error for a whole packet");
                assert_eq!(e, DecodeError::WrongLength { len: tail });
            }
        }
    }
    assert_eq!(count, data.len().div_ceil(PACKET_LEN));
}
