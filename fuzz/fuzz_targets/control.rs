//! Arbitrary bytes, in arbitrary chunks, into the control-stream decoder.
//!
//! The input is `[seed u16 BE][rest]`: the seed drives a small xorshift generator that
//! cuts the stream into chunks of 0 to 63 bytes, as a QUIC stream may deliver it. With
//! the seed's top bit clear, `rest` is the stream. With it set, `rest` first describes
//! control messages of every kind with arbitrary fields (calibrations of arbitrary
//! points included); those that `to_frame` accepts are framed into the stream, followed
//! by the undescribed remainder as garbage, and they must come out of the decoder
//! first, in order, equal to themselves.
//!
//! The harness tracks the framing itself (4-byte big-endian length, then the body) and
//! checks that the decoder
//! - never panics, and refuses an over-long prefix (in `feed` when it starts the
//!   buffer, else in `next_message`) and nothing else as too long;
//! - consumes exactly one frame per message or error;
//! - returns only messages that re-encode with `to_frame` to the very bytes they came
//!   from and decode to themselves, also through a fresh decoder;
//! - reports a truncated stream from `finish` exactly when a frame is unfinished.
#![no_main]

use facecast_protocol::Calibration;
use facecast_protocol::control::{
    Bye, Control, ControlDecoder, ControlError, Hello, MAX_CONTROL_LEN, Refuse, RefuseReason, Welcome,
};
use libfuzzer_sys::arbitrary::{self, Unstructured};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() < 2 {
        return;
    }
    let seed = u16::from_be_bytes([data[0], data[1]]);
    let rest = &data[2..];
    if seed & 0x8000 == 0 {
        decode_stream(seed, rest);
        return;
    }
    let mut u = Unstructured::new(rest);
    let mut sent = Vec::new();
    let mut stream = Vec::new();
    while !u.is_empty() {
        let Ok(msg) = arbitrary_control(&mut u) else {
            break;
        };
        if let Ok(frame) = msg.to_frame() {
            stream.extend_from_slice(&frame);
            sent.push(msg);
        }
    }
    let garbage = u.take_rest();
    stream.extend_from_slice(garbage);
    let received = decode_stream(seed, &stream);
    assert!(
        received.len() >= sent.len(),
        "{} of {} messages came out",
        received.len(),
        sent.len()
    );
    assert_eq!(received[..sent.len()], sent[..]);
});

/// Feed `stream` in chunks and check the decoder against the harness's own framing;
/// returns the messages decoded, in order.
fn decode_stream(seed: u16, stream: &[u8]) -> Vec<Control> {
    let mut rng = u32::from(seed) | 0x1_0000;
    let mut dec = ControlDecoder::new();
    let mut received = Vec::new();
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
            return received;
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
                    received.push(msg);
                }
                Err(ControlError::TooLong { len }) => {
                    // The prefix of a frame that followed a consumed one in the same
                    // chunk: refused here, before anything is allocated for its body.
                    assert_eq!(prefix(pending), Some(len));
                    assert!(len > MAX_CONTROL_LEN, "{len} refused");
                    return received;
                }
                Err(_) => {
                    let len = complete.expect("an error from an incomplete frame");
                    consumed += 4 + len;
                }
            }
        }
    }
    assert_eq!(dec.finish().is_ok(), consumed == stream.len(), "finish disagrees");
    received
}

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

/// A float of any kind: raw bits (NaN payloads, infinities, subnormals), a special
/// value, or a plain one.
fn value(u: &mut Unstructured) -> arbitrary::Result<f32> {
    Ok(match u.int_in_range(0u8..=2)? {
        0 => f32::from_bits(u.arbitrary()?),
        1 => *u.choose(&[0.0, -0.0, f32::INFINITY, f32::NAN, f32::MAX, 240.0, 1e-40])?,
        _ => f32::from(u.arbitrary::<i16>()?) / 16.0,
    })
}

/// A string of up to a little over the text limit.
fn text(u: &mut Unstructured) -> arbitrary::Result<String> {
    let len = u.int_in_range(0..=300usize)?;
    Ok(String::from_utf8_lossy(u.bytes(len.min(u.len()))?).into_owned())
}

fn arbitrary_control(u: &mut Unstructured) -> arbitrary::Result<Control> {
    let maybe_text = |u: &mut Unstructured| -> arbitrary::Result<Option<String>> {
        Ok(if u.arbitrary()? { Some(text(u)?) } else { None })
    };
    Ok(match u.int_in_range(0u8..=6)? {
        0 => Control::Hello(Hello {
            version: u.arbitrary()?,
            fps: value(u)?,
            frame_width: u.arbitrary()?,
            frame_height: u.arbitrary()?,
            call_token: maybe_text(u)?,
            avatar: maybe_text(u)?,
            camera: if u.arbitrary()? {
                Some(facecast_protocol::Pinhole {
                    focal_px: value(u)?,
                    principal: [value(u)?, value(u)?],
                })
            } else {
                None
            },
        }),
        1 => Control::Welcome(Welcome {
            version: u.arbitrary()?,
            avatar: text(u)?,
        }),
        2 => Control::Refuse(Refuse {
            reason: match u.int_in_range(0u8..=3)? {
                0 => RefuseReason::VersionMismatch {
                    receiver: u.arbitrary()?,
                    sender: u.arbitrary()?,
                },
                1 => RefuseReason::BadToken,
                2 => RefuseReason::Busy,
                _ => RefuseReason::Invalid(text(u)?),
            },
        }),
        3 => {
            let mut points = [[0.0; 3]; facecast_protocol::NUM_POINTS];
            for v in points.iter_mut().flatten() {
                *v = value(u)?;
            }
            let mut c = Calibration::new(u.arbitrary()?, points);
            if u.ratio(1u8, 8)? {
                c.ipd = value(u)?;
            }
            Control::Calibration(c)
        }
        4 => Control::Bye(Bye {
            reason: text(u)?,
            frames_sent: u.arbitrary()?,
        }),
        5 => Control::Ping {
            id: u.arbitrary()?,
            t_us: u.arbitrary()?,
        },
        _ => Control::Pong {
            id: u.arbitrary()?,
            origin_us: u.arbitrary()?,
            receive_us: u.arbitrary()?,
            transmit_us: u.arbitrary()?,
        },
    })
}
