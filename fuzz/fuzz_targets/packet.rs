//! Arbitrary bytes into the 64-byte frame packet decoder.
//!
//! Every input is tried twice:
//! 1. as it is, into `peek` and `decode` against `Calibration::generic()` and a zero
//!    reference: any length, any bits, never a panic;
//! 2. split as `[control byte][reference: sequence u64 BE, capture time µs u64 BE][packet]`.
//!    Control bit 0 rewrites the packet's CRC so that the fuzzer reaches the field
//!    checks behind the checksum; bit 1 gives the generic calibration the packet's
//!    epoch so that face packets of any epoch decode. When decode succeeds, the frame is
//!    encoded again and decoded again: the codec must be idempotent on its own output,
//!    every field within half a quantization step, every discrete field equal.
#![no_main]

use facecast_protocol::codec::{
    self, EYE_OPEN, GAZE, LOG2_FACE, PACKET_LEN, PITCH, RESIDUAL_STEP, ROLL, Reference, TRANSLATION, YAW,
};
use facecast_protocol::{Calibration, FrameParams, NUM_POINTS};
use libfuzzer_sys::fuzz_target;

/// Bytes before the packet in the structured reading.
const PRELUDE: usize = 1 + 8 + 8;

fuzz_target!(|data: &[u8]| {
    let generic = Calibration::generic();
    let _ = codec::peek(data);
    let _ = codec::decode(data, &generic, Reference::default());

    if data.len() < PRELUDE {
        return;
    }
    let control = data[0];
    let reference = Reference {
        sequence: u64::from_be_bytes(data[1..9].try_into().unwrap()),
        capture_time_us: u64::from_be_bytes(data[9..17].try_into().unwrap()),
    };
    let mut packet = data[PRELUDE..].to_vec();
    if control & 1 == 1 && packet.len() == PACKET_LEN {
        let crc = codec::crc16(&packet[..PACKET_LEN - 2]);
        packet[PACKET_LEN - 2..].copy_from_slice(&crc.to_be_bytes());
    }
    let mut calib = generic;
    if control & 2 == 2 && packet.len() > 1 {
        calib.epoch = packet[1];
    }
    let header = codec::peek(&packet);
    let Ok(first) = codec::decode(&packet, &calib, reference) else {
        return;
    };
    let header = header.expect("decode succeeded, so peek must");
    assert_eq!(first.face, header.face);
    assert_eq!(first.sequence & 0xFFFF, header.sequence as u64);
    assert_eq!((first.capture_time_us / 1000) & 0xF_FFFF, header.time_ms as u64);

    let again = codec::encode(&first, &calib);
    let second = codec::decode(&again, &calib, reference)
        .unwrap_or_else(|e| panic!("the codec's own output does not decode: {e}\n{first:?}"));
    check_same(&first, &second);
});

/// `b` is `a` within half a quantization step of every field.
fn check_same(a: &FrameParams, b: &FrameParams) {
    let ctx = || format!("\nfirst:  {a:?}\nsecond: {b:?}");
    assert_eq!(a.sequence, b.sequence, "sequence{}", ctx());
    assert_eq!(a.capture_time_us, b.capture_time_us, "capture time{}", ctx());
    assert_eq!(a.epoch, b.epoch, "epoch{}", ctx());
    assert_eq!(a.face, b.face, "face{}", ctx());
    assert_eq!(a.reset, b.reset, "reset{}", ctx());
    if !a.face {
        assert_eq!(a, b, "no-face frame{}", ctx());
        return;
    }
    assert_eq!(a.valid, b.valid, "validity{}", ctx());
    let near = |x: f32, y: f32, step: f32, what: &str| {
        assert!((x - y).abs() <= step / 2.0, "{what}: {x} vs {y}{}", ctx());
    };
    near(a.pose.roll_deg, b.pose.roll_deg, ROLL.step, "roll");
    near(a.pose.pitch_deg, b.pose.pitch_deg, PITCH.step, "pitch");
    near(a.pose.yaw_deg, b.pose.yaw_deg, YAW.step, "yaw");
    for k in 0..2 {
        near(
            a.translation[k],
            b.translation[k],
            TRANSLATION.step,
            "translation",
        );
        near(a.eye_open[k], b.eye_open[k], EYE_OPEN.step, "eye open");
        for j in 0..2 {
            near(a.gaze_deg[k][j], b.gaze_deg[k][j], GAZE.step, "gaze");
        }
    }
    // The scale is coded as log2 of the face size; the calibration is the same on
    // both sides, so log2 of the scale differs by the same amount.
    near(a.scale.log2(), b.scale.log2(), LOG2_FACE.step, "log2 scale");
    let ipd = Calibration::generic().ipd;
    let unit = a.scale * ipd * RESIDUAL_STEP;
    for i in 0..NUM_POINTS {
        for k in 0..2 {
            near(a.points[i][k], b.points[i][k], unit, "point");
        }
    }
}
