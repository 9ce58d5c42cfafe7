//! Property tests with hostile bytes: whatever a peer puts in a datagram or on the
//! control stream, the decoders return a value in range or an error, never panic, and
//! never hold more than one message's worth of bytes. The cargo-fuzz targets of
//! `fuzz/` (`packet`, `control`, `packet_file`; `.ci/fuzz` runs each for a bounded
//! time) search the same surfaces far longer; these run in every `cargo test`.

use facecast_protocol::codec::{
    DecodeError, EYE_OPEN, Field, GAZE, LOG2_FACE, PITCH, ROLL, Reference, TRANSLATION, YAW, crc16,
};
use facecast_protocol::control::{Bye, Control, ControlDecoder, Hello, MAX_CONTROL_LEN, MAX_TEXT_LEN};
use facecast_protocol::{Calibration, FrameParams, NUM_POINTS, PACKET_LEN, Pose, decode, encode};
use proptest::prelude::*;

fn reseal(b: &mut [u8; PACKET_LEN]) {
    let crc = crc16(&b[..PACKET_LEN - 2]);
    b[PACKET_LEN - 2..].copy_from_slice(&crc.to_be_bytes());
}

fn within(v: f32, f: &Field) -> bool {
    v.is_finite() && v >= f.min - 1e-3 && v <= f.max() + 1e-3
}

/// A decoded frame is in range: every field inside its wire range, every number
/// finite, the sequence and time within half their wrap of the reference.
fn check_in_range(p: &FrameParams, calib: &Calibration, r: Reference) -> Result<(), TestCaseError> {
    // Within half a wrap of the reference, or a whole wrap next to zero: an extended
    // value is never negative (`codec::extend`).
    prop_assert!(p.sequence.abs_diff(r.sequence) < 1 << 16, "{p:?}");
    prop_assert!(
        (p.capture_time_us / 1000).abs_diff(r.capture_time_us / 1000) <= 1 << 20,
        "{p:?}"
    );
    if !p.face {
        prop_assert!(!p.reset);
        return Ok(());
    }
    prop_assert_eq!(p.epoch, calib.epoch);
    prop_assert!(within(p.pose.roll_deg, &ROLL), "{p:?}");
    prop_assert!(within(p.pose.pitch_deg, &PITCH), "{p:?}");
    prop_assert!(within(p.pose.yaw_deg, &YAW), "{p:?}");
    prop_assert!(p.translation.iter().all(|&t| within(t, &TRANSLATION)), "{p:?}");
    let face_px = p.scale * calib.ipd;
    prop_assert!(within(face_px.log2(), &LOG2_FACE), "{p:?}");
    prop_assert!(p.gaze_deg.iter().flatten().all(|&g| within(g, &GAZE)), "{p:?}");
    prop_assert!(p.eye_open.iter().all(|&e| within(e, &EYE_OPEN)), "{p:?}");
    prop_assert!(p.points.iter().flatten().all(|v| v.is_finite()), "{p:?}");
    Ok(())
}

/// A valid face packet from uniform draws: any pose, place, size, gaze and eye opening
/// of the working range, the neutral layout plus a small expression.
fn valid_frame(u: &[f32; 16], seq: u64, calib: &Calibration) -> FrameParams {
    let mut p = FrameParams::no_face(seq, seq * 33_333, calib.epoch);
    p.face = true;
    p.pose = Pose {
        roll_deg: 120.0 * u[0] - 60.0,
        pitch_deg: 90.0 * u[1] - 45.0,
        yaw_deg: 90.0 * u[2] - 45.0,
    };
    p.translation = [1280.0 * u[3], 720.0 * u[4]];
    p.scale = (40.0 + 210.0 * u[5]) / calib.ipd;
    p.gaze_deg = [[60.0 * u[6] - 30.0, 40.0 * u[7] - 20.0]; 2];
    p.eye_open = [1.2 * u[8], 1.2 * u[9]];
    p.valid = [true; NUM_POINTS];
    p.points = calib.project(p.pose, p.translation, p.scale);
    let face = p.scale * calib.ipd;
    for (k, pt) in p.points.iter_mut().enumerate() {
        pt[0] += 0.05 * face * (u[10 + k % 6] - 0.5);
        pt[1] += 0.05 * face * (u[15 - k % 6] - 0.5);
    }
    p
}

fn calibration(epoch: u8) -> Calibration {
    let mut c = Calibration::generic();
    c.epoch = epoch;
    c
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// Any 64 bytes, as they came or with a valid checksum (so decoding gets past it),
    /// against a calibration of the packet's own epoch and any reference.
    #[test]
    fn decode_never_panics_on_any_64_bytes(
        bytes in proptest::array::uniform32(any::<u8>()),
        more in proptest::array::uniform32(any::<u8>()),
        fix_crc in any::<bool>(),
        version_one in any::<bool>(),
        seq in any::<u64>(),
        time in any::<u64>(),
    ) {
        let mut b = [0u8; PACKET_LEN];
        b[..32].copy_from_slice(&bytes);
        b[32..].copy_from_slice(&more);
        if version_one {
            b[0] = (b[0] & 0x0F) | 0x10;
        }
        if fix_crc {
            reseal(&mut b);
        }
        let calib = calibration(b[1]);
        let reference = Reference { sequence: seq, capture_time_us: time };
        if let Ok(p) = decode(&b, &calib, reference) {
            check_in_range(&p, &calib, reference)?;
        }
        let _ = decode(&b, &Calibration::generic(), reference);
    }

    /// One change to a valid packet: CRC-16/CCITT catches every error within 16
    /// consecutive bits, so any one changed byte or bit is an error; with the checksum
    /// recomputed (a forger's packet) it is an error or a frame in range.
    #[test]
    fn any_single_mutation_is_an_error_or_in_range(
        u in proptest::array::uniform16(0.0f32..1.0),
        seq in 0u64..1_000_000,
        epoch in any::<u8>(),
        at in 0usize..PACKET_LEN,
        bit in 0u8..8,
        value in any::<u8>(),
        flip in any::<bool>(),
    ) {
        let calib = calibration(epoch);
        let sent = valid_frame(&u, seq, &calib);
        let good = encode(&sent, &calib);
        let reference = Reference { sequence: seq.saturating_sub(3), capture_time_us: seq * 33_333 };
        prop_assert!(decode(&good, &calib, reference).is_ok());
        let mut bad = good;
        if flip {
            bad[at] ^= 1 << bit;
        } else {
            bad[at] = value;
        }
        prop_assume!(bad != good);
        prop_assert!(decode(&bad, &calib, reference).is_err(), "byte {at} changed and still decoded");
        reseal(&mut bad);
        match decode(&bad, &calib, reference) {
            Ok(p) => check_in_range(&p, &calib, reference)?,
            Err(DecodeError::Checksum { .. }) => prop_assert!(false, "resealed, yet a checksum error"),
            Err(_) => {}
        }
    }
}

/// A control message of any kind with drawn fields, all valid.
fn message() -> impl Strategy<Value = Control> {
    let text = proptest::collection::vec(any::<char>(), 0..40).prop_map(|c| {
        let mut s: String = c.into_iter().collect();
        while s.len() > MAX_TEXT_LEN {
            s.pop();
        }
        s
    });
    prop_oneof![
        (any::<u32>(), any::<u64>()).prop_map(|(id, t_us)| Control::Ping { id, t_us }),
        (any::<u32>(), any::<u64>(), any::<u64>(), any::<u64>()).prop_map(|(id, a, b, c)| Control::Pong {
            id,
            origin_us: a,
            receive_us: b,
            transmit_us: c
        }),
        (text.clone(), any::<u64>())
            .prop_map(|(reason, frames_sent)| Control::Bye(Bye { reason, frames_sent })),
        (
            1.0f32..240.0,
            1u16..4000,
            1u16..4000,
            proptest::option::of(text.clone()),
            proptest::option::of(text)
        )
            .prop_map(|(fps, w, h, call_token, avatar)| Control::Hello(Hello {
                call_token,
                avatar,
                ..Hello::new(fps, w, h)
            })),
        any::<u8>().prop_map(|e| Control::Calibration(calibration(e))),
    ]
}

/// Feed `stream` cut at `cuts` as a QUIC stream may deliver it, taking every complete
/// message out after each piece, as the session's reader does; stops at the first
/// error. Checks the decoder's holding bound at every step.
fn feed_in_pieces(stream: &[u8], cuts: &[usize]) -> (Vec<Control>, bool) {
    let mut points: Vec<usize> = cuts.iter().map(|&c| c % (stream.len() + 1)).collect();
    points.push(0);
    points.push(stream.len());
    points.sort_unstable();
    let mut dec = ControlDecoder::new();
    let mut got = Vec::new();
    for w in points.windows(2) {
        let piece = &stream[w[0]..w[1]];
        if dec.feed(piece).is_err() {
            return (got, true);
        }
        assert!(
            dec.buffered() < 4 + MAX_CONTROL_LEN + piece.len(),
            "{} held",
            dec.buffered()
        );
        loop {
            match dec.next_message() {
                Ok(Some(m)) => got.push(m),
                Ok(None) => break,
                Err(_) => return (got, true),
            }
        }
        assert!(
            dec.buffered() < 4 + MAX_CONTROL_LEN,
            "{} held after draining",
            dec.buffered()
        );
    }
    (got, dec.finish().is_err())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    /// Any cutting of a stream of valid messages gives back the same messages.
    #[test]
    fn any_chunking_of_valid_messages_decodes_the_same(
        msgs in proptest::collection::vec(message(), 1..12),
        cuts in proptest::collection::vec(any::<usize>(), 0..40),
    ) {
        let stream: Vec<u8> = msgs.iter().flat_map(|m| m.to_frame().unwrap()).collect();
        let (got, failed) = feed_in_pieces(&stream, &cuts);
        prop_assert!(!failed);
        prop_assert_eq!(got, msgs);
    }

    /// Random bytes in random pieces, or valid messages followed by random bytes:
    /// no panic, the valid ones come out first, and the decoder never holds more than
    /// one message's limit beyond the piece it was just given.
    #[test]
    fn random_control_bytes_never_panic_or_pile_up(
        msgs in proptest::collection::vec(message(), 0..4),
        garbage in proptest::collection::vec(any::<u8>(), 0..9000),
        cuts in proptest::collection::vec(any::<usize>(), 0..40),
        big_prefix in proptest::option::of(0u32..=(2 * MAX_CONTROL_LEN as u32)),
    ) {
        let mut stream: Vec<u8> = msgs.iter().flat_map(|m| m.to_frame().unwrap()).collect();
        if let Some(len) = big_prefix {
            stream.extend_from_slice(&len.to_be_bytes());
        }
        stream.extend_from_slice(&garbage);
        let (got, _) = feed_in_pieces(&stream, &cuts);
        prop_assert!(got.len() >= msgs.len());
        prop_assert_eq!(&got[..msgs.len()], &msgs[..]);
    }
}
