//! Arbitrary bytes into the 64-byte frame packet decoder.
//!
//! Every input is tried twice:
//! 1. as it is, into `peek` and `decode` against `Calibration::generic()` and a zero
//!    reference: any length, any bits, never a panic;
//! 2. split as `[control byte][reference: sequence u64 BE, capture time µs u64 BE][packet]`.
//!    Control bit 0 rewrites the packet's CRC so that the fuzzer reaches the field
//!    checks behind the checksum; bit 1 gives the generic calibration the packet's
//!    epoch so that face packets of any epoch decode. Control bit 2 instead reads the
//!    packet bytes as the fields of a `FrameParams` (any floats: NaN, infinities, huge,
//!    tiny, or plain values) and encodes it first: `encode` must not panic and its
//!    output must decode. Control bit 3 reads the bytes after the 64th of the packet as
//!    a calibration layout, as a peer could send one: any that passes
//!    `Calibration::validate` replaces the generic one. When decode succeeds, the frame is encoded again and decoded
//!    again: the codec must be idempotent on its own output, every field within half a
//!    quantization step, every discrete field equal.
#![no_main]

use facecast_protocol::codec::{
    self, EYE_OPEN, GAZE, LOG2_FACE, PACKET_LEN, PITCH, RESIDUAL_STEP, ROLL, Reference, TRANSLATION, YAW,
};
use facecast_protocol::{Calibration, FrameParams, NUM_POINTS, Pose};
use libfuzzer_sys::arbitrary::{self, Unstructured};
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
    let mut calib = generic;
    if control & 8 == 8 && packet.len() > PACKET_LEN {
        let rest = packet.split_off(PACKET_LEN);
        let Ok(c) = arbitrary_calibration(&mut Unstructured::new(&rest)) else {
            return;
        };
        calib = c;
    }
    if control & 1 == 1 && packet.len() == PACKET_LEN {
        let crc = codec::crc16(&packet[..PACKET_LEN - 2]);
        packet[PACKET_LEN - 2..].copy_from_slice(&crc.to_be_bytes());
    }
    if control & 4 == 4 {
        let Ok(params) = arbitrary_frame(&mut Unstructured::new(&packet)) else {
            return;
        };
        calib.epoch = params.epoch;
        packet = codec::encode(&params, &calib).to_vec();
        let decoded = codec::decode(&packet, &calib, reference)
            .unwrap_or_else(|e| panic!("encode's output does not decode: {e}\n{params:?}"));
        assert!(params.face || !decoded.face, "a face from nothing");
        assert_eq!(decoded.sequence & 0xFFFF, params.sequence & 0xFFFF);
        assert_eq!(
            (decoded.capture_time_us / 1000) & 0xF_FFFF,
            (params.capture_time_us / 1000) & 0xF_FFFF
        );
    } else if control & 2 == 2 && packet.len() > 1 {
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
    check_same(&first, &second, &calib);
});

/// `b` is `a` within half a quantization step of every field.
fn check_same(a: &FrameParams, b: &FrameParams, calib: &Calibration) {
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
    let unit = a.scale * calib.ipd * RESIDUAL_STEP;
    for i in 0..NUM_POINTS {
        for k in 0..2 {
            near(a.points[i][k], b.points[i][k], unit, "point");
        }
    }
}

/// A float of any kind: raw bits (NaN payloads, infinities, subnormals), a special
/// value, or a plain one in the ranges frames use.
fn value(u: &mut Unstructured) -> arbitrary::Result<f32> {
    Ok(match u.int_in_range(0u8..=3)? {
        0 => f32::from_bits(u.arbitrary()?),
        1 => *u.choose(&[
            0.0,
            -0.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            f32::MAX,
            f32::MIN,
            1e-40,
        ])?,
        2 => f32::from(u.arbitrary::<i16>()?) / 16.0,
        _ => f32::from(u.arbitrary::<i8>()?) / 32.0,
    })
}

fn arbitrary_frame(u: &mut Unstructured) -> arbitrary::Result<FrameParams> {
    let mut p = FrameParams::no_face(u.arbitrary()?, u.arbitrary()?, u.arbitrary()?);
    p.face = u.arbitrary()?;
    p.reset = u.arbitrary()?;
    p.pose = Pose {
        roll_deg: value(u)?,
        pitch_deg: value(u)?,
        yaw_deg: value(u)?,
    };
    p.translation = [value(u)?, value(u)?];
    p.scale = value(u)?;
    for eye in 0..2 {
        p.gaze_deg[eye] = [value(u)?, value(u)?];
        p.eye_open[eye] = value(u)?;
    }
    p.valid = u.arbitrary()?;
    for point in &mut p.points {
        *point = [value(u)?, value(u)?];
    }
    Ok(p)
}

/// A layout a peer could send: any values that pass `Calibration::validate`.
fn arbitrary_calibration(u: &mut Unstructured) -> arbitrary::Result<Calibration> {
    let mut points = [[0.0; 3]; NUM_POINTS];
    for v in points.iter_mut().flatten() {
        *v = value(u)?;
    }
    let c = Calibration::new(u.arbitrary()?, points);
    c.validate().map_err(|_| arbitrary::Error::IncorrectFormat)?;
    Ok(c)
}
