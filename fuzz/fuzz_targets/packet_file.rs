//! Arbitrary bytes as a packet file (packets back to back) into `codec::packets`.
//!
//! The iterator must cut the file into whole 64-byte packets in order and end with one
//! `WrongLength` error carrying the length of an incomplete tail, if there is one; each
//! whole packet is then peeked and decoded against the generic calibration, chaining
//! the reference from frame to frame as a receiver does.
#![no_main]

use facecast_protocol::Calibration;
use facecast_protocol::codec::{self, DecodeError, PACKET_LEN, Reference};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let calib = Calibration::generic();
    let mut reference = Reference::default();
    let mut count = 0;
    for (i, item) in codec::packets(data).enumerate() {
        count += 1;
        let start = i * PACKET_LEN;
        match item {
            Ok(packet) => {
                assert_eq!(packet, &data[start..start + PACKET_LEN]);
                let _ = codec::peek(packet);
                if let Ok(frame) = codec::decode(packet, &calib, reference) {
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
});
