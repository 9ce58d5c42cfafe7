//! Helpers shared by the session tests: synthetic frames, the quantization-budget
//! check, and an acceptor that handshakes each caller on its own task.
#![allow(dead_code)]

use std::net::SocketAddr;

use facecast_protocol::codec::Reference;
use facecast_protocol::{Calibration, FrameParams, NUM_POINTS, Pose};
use facecast_session::{Acceptor, AdmissionPolicy, Identity, Pending, Result};
use tokio::task::JoinHandle;

/// A frame inside the codec's working range that changes with `i`: a head turning and
/// nodding, moving across a 640x480 frame, with small per-point offsets from the
/// neutral projection (an expression).
pub fn synthetic_frame(i: u64, calib: &Calibration) -> FrameParams {
    let t = i as f32 / 30.0;
    let pose = Pose::from_array([
        10.0 * (0.7 * t).sin(),
        15.0 * (0.9 * t).cos(),
        30.0 * (0.5 * t).sin(),
    ]);
    let translation = [320.0 + 80.0 * (0.3 * t).sin(), 240.0 + 40.0 * (0.4 * t).cos()];
    let scale = 1.6 + 0.4 * (0.2 * t).sin();
    let face = scale * calib.ipd;
    let mut points = calib.project(pose, translation, scale);
    for (k, p) in points.iter_mut().enumerate() {
        let phase = k as f32 * 0.37 + t;
        p[0] += 0.03 * face * phase.sin();
        p[1] += 0.03 * face * (1.3 * phase).cos();
    }
    FrameParams {
        sequence: i,
        capture_time_us: i * 33_333,
        epoch: calib.epoch,
        face: true,
        reset: false,
        points,
        valid: [true; NUM_POINTS],
        pose,
        translation,
        scale,
        gaze_deg: [[5.0 * t.sin(), -3.0 * t.cos()], [5.0 * t.sin(), -3.0 * t.cos()]],
        eye_open: [0.5 + 0.5 * t.cos().abs(), 0.9],
    }
}

/// Decode `packet` and check it against `sent` within the quantization budget of
/// issue 2: points within 0.4 % of the face size (`scale * ipd`), angles within 0.25°.
pub fn decode_and_check(
    packet: &[u8],
    sent: &FrameParams,
    calib: &Calibration,
    reference: Reference,
) -> FrameParams {
    let got =
        facecast_protocol::decode(packet, calib, reference).expect("a packet this test encoded decodes");
    assert_eq!(got.sequence, sent.sequence);
    assert_eq!(got.epoch, sent.epoch);
    assert!(got.face);
    let face = sent.scale * calib.ipd;
    for k in 0..NUM_POINTS {
        let dx = got.points[k][0] - sent.points[k][0];
        let dy = got.points[k][1] - sent.points[k][1];
        let err = dx.hypot(dy);
        assert!(
            err <= 0.004 * face,
            "frame {} point {k}: error {err} px of face {face}",
            sent.sequence
        );
        assert!(got.valid[k], "frame {} point {k} marked invalid", sent.sequence);
    }
    for (a, b) in got.pose.to_array().iter().zip(sent.pose.to_array()) {
        assert!((a - b).abs() <= 0.25, "frame {}: angle {a} vs {b}", sent.sequence);
    }
    got
}

/// An acceptor on 127.0.0.1 with a fresh identity.
pub fn acceptor(policy: AdmissionPolicy) -> (Acceptor, Identity, SocketAddr) {
    let id = Identity::generate().unwrap();
    let acc = Acceptor::bind("127.0.0.1:0".parse().unwrap(), &id, policy).unwrap();
    let addr = acc.local_addr().unwrap();
    (acc, id, addr)
}

/// Accept one caller and run its handshake on a task.
pub fn accept_one(acc: &std::sync::Arc<Acceptor>) -> JoinHandle<Result<Pending>> {
    let acc = acc.clone();
    tokio::spawn(async move { acc.accept().await.expect("acceptor open").handshake().await })
}
