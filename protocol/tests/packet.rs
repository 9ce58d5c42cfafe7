//! Golden bytes, malformed packets and wrap-around of the 64-byte frame packet.

use facecast_protocol::codec::{DecodeError, PACKET_VERSION, Reference, crc16, peek};
use facecast_protocol::{Calibration, FrameParams, NUM_POINTS, PACKET_LEN, Pose, decode, encode};

/// The frame of the golden vector in `docs/protocol.md`: the generic face at 110 px,
/// turned a little, mouth slightly open, right eye half shut.
fn golden_frame() -> (Calibration, FrameParams) {
    let calib = Calibration::generic();
    let mut p = FrameParams::no_face(1234, 41_666_667, 0);
    p.face = true;
    p.pose = Pose {
        roll_deg: 5.0,
        pitch_deg: -10.0,
        yaw_deg: 15.0,
    };
    p.translation = [320.0, 200.0];
    p.scale = 110.0 / calib.ipd;
    p.points = calib.project(p.pose, p.translation, p.scale);
    p.points[20][1] += 12.0;
    p.points[16][1] -= 2.0;
    p.valid = [true; NUM_POINTS];
    p.gaze_deg = [[3.0, -2.0], [3.0, -2.0]];
    p.eye_open = [0.5, 1.0];
    (calib, p)
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn reseal(mut b: [u8; PACKET_LEN]) -> [u8; PACKET_LEN] {
    let crc = crc16(&b[..62]);
    b[62..].copy_from_slice(&crc.to_be_bytes());
    b
}

const GOLDEN_FACE: &str = "180004d20a2c25f0c84b0a002081162b130ac4c2081fffff80000000000000000000000000000000000000000000000000003e80000000000015000000001355";
const GOLDEN_NO_FACE: &str = "1003fffffffff000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000ed10";

#[test]
fn golden_vectors() {
    let (calib, p) = golden_frame();
    let face = encode(&p, &calib);
    let none = encode(&FrameParams::no_face(65_535, 1_048_575_999, 3), &calib);
    eprintln!("face:    {}\nno face: {}", hex(&face), hex(&none));
    assert_eq!(hex(&face), GOLDEN_FACE);
    assert_eq!(hex(&none), GOLDEN_NO_FACE);
    let d = decode(&face, &calib, Reference::default()).unwrap();
    assert_eq!(d.sequence, 1234);
    assert_eq!(d.capture_time_us, 41_666_000);
    assert_eq!(d.pose, p.pose);
    assert_eq!(d.eye_open, p.eye_open);
}

#[test]
fn every_wrong_length_is_an_error() {
    let (calib, p) = golden_frame();
    let good = encode(&p, &calib);
    for len in (0..=200).filter(|&l| l != PACKET_LEN) {
        let mut b = good.to_vec();
        b.resize(len, 0);
        assert_eq!(
            decode(&b, &calib, Reference::default()),
            Err(DecodeError::WrongLength { len })
        );
    }
}

#[test]
fn every_other_version_is_refused() {
    let (calib, p) = golden_frame();
    for v in (0..16u8).filter(|&v| v != PACKET_VERSION) {
        let mut b = encode(&p, &calib);
        b[0] = (b[0] & 0x0F) | (v << 4);
        let b = reseal(b);
        assert_eq!(peek(&b), Err(DecodeError::UnsupportedVersion { version: v }));
    }
}

#[test]
fn every_single_bit_flip_is_detected() {
    let (calib, p) = golden_frame();
    let good = encode(&p, &calib);
    for bit in 0..PACKET_LEN * 8 {
        let mut b = good;
        b[bit / 8] ^= 0x80 >> (bit % 8);
        assert!(decode(&b, &calib, Reference::default()).is_err(), "bit {bit}");
    }
}

/// Set `bits` bits at bit offset `pos` to ones and reseal the checksum.
fn with_ones(b: [u8; PACKET_LEN], pos: usize, bits: usize) -> [u8; PACKET_LEN] {
    let mut b = b;
    for k in pos..pos + bits {
        b[k / 8] |= 0x80 >> (k % 8);
    }
    reseal(b)
}

#[test]
fn out_of_range_fields_are_errors() {
    let (calib, p) = golden_frame();
    let good = encode(&p, &calib);
    // (offset, width, field) for every field whose top codes are invalid.
    let fields = [
        (52, 11, "roll"),
        (63, 10, "pitch"),
        (73, 10, "yaw"),
        (83, 14, "translation"),
        (97, 14, "translation"),
        (111, 10, "face size"),
        (121, 9, "gaze"),
        (148, 9, "gaze"),
        (157, 7, "eye open"),
        (164, 7, "eye open"),
    ];
    for (pos, bits, name) in fields {
        let b = with_ones(good, pos, bits);
        match decode(&b, &calib, Reference::default()) {
            Err(DecodeError::OutOfRange { field, .. }) => assert_eq!(field, name),
            other => panic!("{name}: {other:?}"),
        }
    }
    assert_eq!(
        decode(&with_ones(good, 6, 1), &calib, Reference::default()),
        Err(DecodeError::ReservedBits)
    );
    assert_eq!(
        decode(&with_ones(good, 480, 1), &calib, Reference::default()),
        Err(DecodeError::ReservedBits)
    );
    let none = encode(&FrameParams::no_face(1, 1, 0), &calib);
    assert_eq!(
        decode(&with_ones(none, 300, 1), &calib, Reference::default()),
        Err(DecodeError::NoFaceWithBody)
    );
    assert_eq!(
        decode(&with_ones(none, 5, 1), &calib, Reference::default()),
        Err(DecodeError::NoFaceWithBody)
    );
    let other_epoch = Calibration {
        epoch: 9,
        ..calib.clone()
    };
    assert_eq!(
        decode(&good, &other_epoch, Reference::default()),
        Err(DecodeError::EpochMismatch {
            packet: 0,
            calibration: 9
        })
    );
}

#[test]
fn sequence_and_time_survive_wrap_around() {
    let calib = Calibration::generic();
    let (_, mut p) = golden_frame();
    let mut reference = Reference::default();
    // 200 000 frames at 30 fps crosses the 16-bit sequence three times and the 2^20 ms
    // clock six times.
    for n in 0..200_000u64 {
        p.sequence = n;
        p.capture_time_us = n * 33_333 + 17;
        if n % 997 != 0 && n < 199_000 {
            continue;
        }
        let d = decode(&encode(&p, &calib), &calib, reference).unwrap();
        assert_eq!(d.sequence, n);
        assert_eq!(d.capture_time_us, p.capture_time_us / 1000 * 1000);
        reference = Reference::of(&d);
    }
}

#[test]
fn non_finite_header_is_sent_as_no_face() {
    let (calib, mut p) = golden_frame();
    p.scale = f32::NAN;
    let d = decode(&encode(&p, &calib), &calib, Reference::default()).unwrap();
    assert!(!d.face);
    p.scale = 1.0;
    p.pose.yaw_deg = f32::INFINITY;
    assert!(
        !decode(&encode(&p, &calib), &calib, Reference::default())
            .unwrap()
            .face
    );
}
