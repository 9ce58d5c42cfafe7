//! Arbitrary bytes, in arbitrary chunks, into the control-stream decoder.
//!
//! The input is `[seed u16 BE][stream]`: the seed drives a small xorshift generator
//! that cuts the stream into chunks of 0 to 63 bytes, as a QUIC stream may deliver it.
//! The harness tracks the framing itself (4-byte big-endian length, then the body) and
//! checks that the decoder
//! - never panics, and refuses an over-long prefix (in `feed` when it starts the
//!   buffer, else in `next_message`) and nothing else as too long;
//! - consumes exactly one frame per message or error;
//! - returns only messages that re-encode with `to_frame` to the very bytes they came
//!   from and decode to themselves, also through a fresh decoder;
//! - reports a truncated stream from `finish` exactly when a frame is unfinished.
#![no_main]

use facecast_protocol::control::{Control, ControlDecoder, ControlError, MAX_CONTROL_LEN};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() < 2 {
        return;
    }
    let mut rng = u32::from(u16::from_be_bytes([data[0], data[1]])) | 0x1_0000;
    let stream = &data[2..];
    let mut dec = ControlDecoder::new();
    let mut fed = 0;
    let mut consumed = 0;
    while fed < stream.len() {
        rng ^= rng << 13;
        rng ^= rng >> 17;
        rng ^= rng << 5;
        let end = (fed + (rng % 64) as usize).min(stream.len());
        let fed_result = dec.feed(&stream[fed..end]);
        fed = end;
        if let Err(e) = fed_result {
            let len = prefix(&stream[consumed..]).expect("TooLong needs a complete prefix");
            assert!(len > MAX_CONTROL_LEN, "{len} refused");
            assert_eq!(e, ControlError::TooLong { len });
            return;
        }
        loop {
            let pending = &stream[consumed..fed];
            let complete = prefix(pending).filter(|&len| pending.len() >= 4 + len);
            match dec.next_message() {
                Ok(None) => {
                    assert!(complete.is_none(), "a complete frame was not returned");
                    break;
                }
                Ok(Some(msg)) => {
                    let len = complete.expect("a message from an incomplete frame");
                    let body = &pending[4..4 + len];
                    check_round_trip(&msg, &pending[..4 + len], body);
                    consumed += 4 + len;
                }
                Err(ControlError::TooLong { len }) => {
                    // The prefix of a frame that followed a consumed one in the same
                    // chunk: refused here, before anything is allocated for its body.
                    assert_eq!(prefix(pending), Some(len));
                    assert!(len > MAX_CONTROL_LEN, "{len} refused");
                    return;
                }
                Err(_) => {
                    let len = complete.expect("an error from an incomplete frame");
                    consumed += 4 + len;
                }
            }
        }
    }
    assert_eq!(dec.finish().is_ok(), consumed == stream.len(), "finish disagrees");
});

/// The length a frame at the start of `bytes` announces, if its prefix is complete.
fn prefix(bytes: &[u8]) -> Option<usize> {
    Some(u32::from_be_bytes(bytes.get(..4)?.try_into().ok()?) as usize)
}

fn check_round_trip(msg: &Control, frame: &[u8], body: &[u8]) {
    let again = msg
        .to_frame()
        .unwrap_or_else(|e| panic!("a decoded message does not encode: {e}\n{msg:?}"));
    assert_eq!(again, frame, "re-encoding changed the bytes of {msg:?}");
    assert_eq!(Control::from_body(body).as_ref(), Ok(msg));
    let mut fresh = ControlDecoder::new();
    fresh.feed(&again).expect("own frame accepted");
    assert_eq!(
        fresh.next_message().expect("own frame decodes").as_ref(),
        Some(msg)
    );
    assert_eq!(fresh.next_message(), Ok(None));
    fresh.finish().expect("nothing pending");
}
