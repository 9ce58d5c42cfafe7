//! The quantization budget of the 64-byte packet over the working range of issue 2:
//! faces of 40–250 px anywhere in frames up to 1280×720, yaw and pitch within ±45°,
//! roll within ±60°. Budget: points within 0.4 % of the face size, angles within
//! 0.25°, eye-open within 1/64.
//!
//! `cargo test --release -p facecast-protocol --test budget -- --nocapture` prints the
//! worst errors of a fixed-seed sweep; `docs/protocol.md` quotes them.

use facecast_protocol::codec::{RESIDUAL_BITS, RESIDUAL_STEP, Reference};
use facecast_protocol::{Calibration, FrameParams, NUM_POINTS, Pose, decode, encode};
use proptest::prelude::*;

/// A frame inside the working range: the neutral projection of `calib` plus, per
/// point, an expression offset of up to `fill` of that point's residual range.
fn frame(calib: &Calibration, u: &[f32; 64], fill: f32) -> FrameParams {
    let face_px = 40.0 + 210.0 * u[0];
    let scale = face_px / calib.ipd;
    let pose = Pose {
        roll_deg: 120.0 * u[1] - 60.0,
        pitch_deg: 90.0 * u[2] - 45.0,
        yaw_deg: 90.0 * u[3] - 45.0,
    };
    let translation = [1280.0 * u[4], 720.0 * u[5]];
    let mut p = FrameParams::no_face(u64::from(u[6].to_bits()), u64::from(u[7].to_bits()), calib.epoch);
    p.face = true;
    p.pose = pose;
    p.translation = translation;
    p.scale = scale;
    p.gaze_deg = [
        [80.0 * u[8] - 40.0, 80.0 * u[9] - 40.0],
        [80.0 * u[10] - 40.0, 80.0 * u[11] - 40.0],
    ];
    p.eye_open = [1.5 * u[12], 1.5 * u[13]];
    p.valid = [true; NUM_POINTS];
    let neutral = calib.project(pose, translation, scale);
    for i in 0..NUM_POINTS {
        let (bx, by) = RESIDUAL_BITS[i];
        for (axis, bits) in [(0, bx), (1, by)] {
            let range = (1 << (bits - 1)) as f32 * RESIDUAL_STEP;
            let offset = (2.0 * u[20 + 2 * i + axis] - 1.0) * fill * range;
            p.points[i][axis] = neutral[i][axis] + offset * face_px;
        }
    }
    p
}

#[derive(Default, Debug)]
struct Worst {
    point_rel: f32,
    translation_rel: f32,
    scale_rel: f32,
    angle_deg: f32,
    gaze_deg: f32,
    eye_open: f32,
    invalid: usize,
}

fn check(calib: &Calibration, p: &FrameParams, worst: &mut Worst) {
    let bytes = encode(p, calib);
    assert_eq!(bytes.len(), 64);
    let d = decode(&bytes, calib, Reference::of(p)).expect("own packet decodes");
    let face = p.scale * calib.ipd;
    for i in 0..NUM_POINTS {
        if !d.valid[i] {
            worst.invalid += 1;
            continue;
        }
        let e = (d.points[i][0] - p.points[i][0]).hypot(d.points[i][1] - p.points[i][1]);
        worst.point_rel = worst.point_rel.max(e / face);
    }
    let te = (d.translation[0] - p.translation[0]).hypot(d.translation[1] - p.translation[1]);
    worst.translation_rel = worst.translation_rel.max(te / face);
    worst.scale_rel = worst.scale_rel.max((d.scale / p.scale - 1.0).abs());
    for (a, b) in d.pose.to_array().into_iter().zip(p.pose.to_array()) {
        worst.angle_deg = worst.angle_deg.max((a - b).abs());
    }
    for (a, b) in d.gaze_deg.iter().flatten().zip(p.gaze_deg.iter().flatten()) {
        worst.gaze_deg = worst.gaze_deg.max((a - b).abs());
    }
    for (a, b) in d.eye_open.iter().zip(&p.eye_open) {
        worst.eye_open = worst.eye_open.max((a - b).abs());
    }
    assert_eq!(d.sequence, p.sequence);
    assert_eq!(d.capture_time_us, p.capture_time_us / 1000 * 1000);
}

fn assert_within_budget(w: &Worst) {
    assert!(
        w.point_rel <= 0.004,
        "point error {:.5} of face size",
        w.point_rel
    );
    assert!(
        w.translation_rel <= 0.004,
        "translation error {:.5} of face size",
        w.translation_rel
    );
    assert!(w.angle_deg <= 0.25, "angle error {}", w.angle_deg);
    assert!(w.gaze_deg <= 0.25, "gaze error {}", w.gaze_deg);
    assert!(w.eye_open <= 1.0 / 64.0, "eye-open error {}", w.eye_open);
    assert_eq!(w.invalid, 0, "points inside their ranges were marked invalid");
}

/// splitmix64, so the sweep is the same on every machine.
struct Rng(u64);
impl Rng {
    fn unit(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// A subject unlike the generic one: every coordinate moved by up to ±15 %.
fn subject(rng: &mut Rng, epoch: u8) -> Calibration {
    let g = Calibration::generic();
    let pts = g.points.map(|v| v.map(|c| c * (0.85 + 0.3 * rng.unit())));
    Calibration::new(epoch, pts)
}

#[test]
fn fixed_seed_sweep_stays_within_budget() {
    let mut rng = Rng(0xFACE_CA57);
    let mut worst = Worst::default();
    let n = 100_000;
    for k in 0..n {
        let calib = if k % 2 == 0 {
            Calibration::generic()
        } else {
            subject(&mut rng, 7)
        };
        let u: [f32; 64] = std::array::from_fn(|_| rng.unit());
        check(&calib, &frame(&calib, &u, 0.9), &mut worst);
    }
    eprintln!("worst over {n} frames: {worst:#?}");
    assert_within_budget(&worst);
}

proptest! {
    #[test]
    fn round_trip_within_budget(u in proptest::array::uniform32(0.0f32..1.0), v in proptest::array::uniform32(0.0f32..1.0)) {
        let mut all = [0.0f32; 64];
        all[..32].copy_from_slice(&u);
        all[32..].copy_from_slice(&v);
        let calib = Calibration::generic();
        let mut worst = Worst::default();
        check(&calib, &frame(&calib, &all, 0.9), &mut worst);
        assert_within_budget(&worst);
    }
}

#[test]
fn out_of_range_residual_saturates_and_marks_only_that_point() {
    let calib = Calibration::generic();
    let u = [0.5f32; 64];
    let mut p = frame(&calib, &u, 0.0);
    let face = p.scale * calib.ipd;
    p.points[20][1] += face; // the lower lip a whole face size down: past its ±66 %
    let d = decode(&encode(&p, &calib), &calib, Reference::of(&p)).unwrap();
    assert!(!d.valid[20]);
    assert!(d.valid.iter().enumerate().all(|(i, &v)| v || i == 20));
    assert!(
        d.points[20][1] > p.points[20][1] - face,
        "saturated toward the true side"
    );
    p.points[3][0] = f32::NAN;
    let d = decode(&encode(&p, &calib), &calib, Reference::of(&p)).unwrap();
    assert!(!d.valid[3] && d.points[3].iter().all(|c| c.is_finite()));
}
