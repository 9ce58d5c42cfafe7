//! The tracker's state machine end to end on drawn test patterns (not the simulator:
//! this crate never depends on it; accuracy on simulated faces is tested in the
//! sender). Each test drives a `Tracker` frame by frame with capture times.

use facecast_protocol::{GrayFrame, NUM_POINTS};
use facecast_track::pattern::{Pattern, render};
use facecast_track::{ModelJets, Status, TrackError, TrackOutput, Tracker, TrackerConfig};
use glam::Vec2;

const FRAME_US: u64 = 33_333;

/// A bunch learned from two drawn faces other than the ones tracked.
fn model() -> ModelJets {
    let faces = [
        Pattern::frontal(300.0, 220.0, 100.0),
        Pattern::frontal(340.0, 230.0, 118.0),
    ];
    let frames: Vec<_> = faces
        .iter()
        .enumerate()
        .map(|(k, f)| render(f, 100 + k as u64))
        .collect();
    ModelJets::learn(
        frames
            .iter()
            .zip(&faces)
            .map(|(fr, f)| (fr, f.points.map(|p| p.to_array()), None)),
    )
    .unwrap()
}

/// A subject whose layout is not the generic one.
fn subject() -> Pattern {
    let mut p = Pattern::frontal(320.0, 210.0, 108.0);
    p.points[14].x -= 4.0;
    p.points[18].x += 4.0;
    p.points[1].y -= 3.0;
    p.points[4].y -= 3.0;
    p.points[12].y += 3.0;
    p.points[13].y += 3.0;
    p
}

fn run(tracker: &mut Tracker, p: &Pattern, k: u64) -> TrackOutput {
    let mut f = render(p, k);
    f.capture_time_us = k * FRAME_US;
    tracker.track(&f).unwrap()
}

fn tracker() -> Tracker {
    Tracker::new(TrackerConfig {
        model: Some(model()),
        ..TrackerConfig::default()
    })
}

fn mean_err(out: &TrackOutput, p: &Pattern, which: &[usize]) -> f32 {
    which
        .iter()
        .map(|&i| Vec2::from(out.params.points[i]).distance(p.points[i]))
        .sum::<f32>()
        / which.len() as f32
}

const FIXED: [usize; 12] = [0, 2, 3, 5, 6, 7, 8, 9, 12, 13, 14, 18];

#[test]
fn calibrates_automatically_then_tracks_a_moving_face() {
    let mut t = tracker();
    let mut p = subject();
    let first = run(&mut t, &p, 0);
    assert!(first.params.face);
    assert!(
        matches!(first.status, Status::Calibrating { .. }),
        "{:?}",
        first.status
    );
    let mut calib = None;
    let mut k = 1;
    while calib.is_none() && k < 20 {
        let out = run(&mut t, &p, k);
        calib = out.calibration.clone();
        if calib.is_some() {
            assert_eq!(out.params.epoch, 1);
            assert_eq!(out.status, Status::Tracking);
        }
        k += 1;
    }
    let calib = calib.expect("a calibration within 20 frames");
    calib.validate().unwrap();
    assert!((calib.ipd - 108.0).abs() < 1.5, "{}", calib.ipd);
    // Move the face 3 px right and 1 px down per frame.
    let mut errs = Vec::new();
    p.even_lag = Vec2::new(1.5, 0.5);
    for _ in 0..15 {
        p = p.shifted(Vec2::new(3.0, 1.0));
        let out = run(&mut t, &p, k);
        k += 1;
        assert!(out.params.face);
        assert_eq!(out.status, Status::Tracking);
        errs.push(mean_err(&out, &p, &FIXED));
        let pupil_err = Vec2::from(out.params.points[10]).distance(p.pupils[0]);
        assert!(pupil_err < 1.0, "pupil {pupil_err}");
        assert!(
            out.params.pose.roll_deg.abs() < 2.0 && out.params.pose.yaw_deg.abs() < 3.0,
            "{:?}",
            out.params.pose
        );
        assert!(
            (out.params.eye_open[0] - 1.0).abs() < 0.15,
            "{:?}",
            out.params.eye_open
        );
        let tr = Vec2::from(out.params.translation);
        let want = (p.points[6] + p.points[7] + p.points[8] + p.points[9]) / 4.0;
        assert!(tr.distance(want) < 1.0);
    }
    let mean = errs.iter().sum::<f32>() / errs.len() as f32;
    assert!(mean < 1.0, "mean error of fixed points {mean}: {errs:?}");
}

fn calibrated() -> (Tracker, Pattern, u64) {
    let mut t = tracker();
    let p = subject();
    for k in 0..10 {
        if run(&mut t, &p, k).calibration.is_some() {
            return (t, p, k + 1);
        }
    }
    panic!("no calibration");
}

#[test]
fn a_blink_and_a_wink_are_not_a_loss() {
    let (mut t, mut p, mut k) = calibrated();
    p.eye_open = [0.0, 0.0];
    for _ in 0..5 {
        let out = run(&mut t, &p, k);
        k += 1;
        assert!(out.params.face, "a blink keeps the face");
        assert_eq!(out.params.eye_open, [0.0, 0.0]);
        assert!(
            !out.params.valid[10] && !out.params.valid[11],
            "shut pupils are inferred"
        );
        assert!(mean_err(&out, &p, &FIXED) < 1.5);
    }
    p.eye_open = [1.0, 1.0];
    let out = run(&mut t, &p, k);
    k += 1;
    assert!(
        out.params.eye_open.iter().all(|&e| (e - 1.0).abs() < 0.15),
        "{:?}",
        out.params.eye_open
    );
    p.eye_open = [1.0, 0.5];
    let out = run(&mut t, &p, k);
    k += 1;
    assert!(
        (out.params.eye_open[1] - 0.5).abs() < 0.12,
        "{:?}",
        out.params.eye_open
    );
    p.eye_open = [1.0, 0.0];
    let out = run(&mut t, &p, k);
    assert!(out.params.face && out.params.eye_open[1] == 0.0 && out.params.eye_open[0] > 0.8);
    assert!(out.params.valid[10] && !out.params.valid[11]);
}

#[test]
fn glare_on_a_pupil_keeps_the_eye_open() {
    let (mut t, mut p, mut k) = calibrated();
    p.glare = Some((p.pupils[0], 10.0));
    for _ in 0..10 {
        let out = run(&mut t, &p, k);
        k += 1;
        assert!(out.params.face);
        assert!(!out.params.valid[10], "a covered pupil is inferred");
        assert!(
            out.params.eye_open[0] > 0.8,
            "glare is not a wink: {:?}",
            out.params.eye_open
        );
        assert!(Vec2::from(out.params.points[10]).distance(p.pupils[0]) < 3.0);
    }
}

#[test]
fn a_face_that_leaves_is_reported_gone_then_reacquired_or_reset() {
    let (mut t, mut p, mut k) = calibrated();
    p.face = false;
    for _ in 0..10 {
        let out = run(&mut t, &p, k);
        k += 1;
        assert!(!out.params.face, "no face where there is none");
    }
    p.face = true;
    let out = run(&mut t, &p, k);
    k += 1;
    assert!(out.params.face, "re-acquired on the first frame back");
    assert_eq!(out.params.epoch, 1, "a short loss keeps the calibration");
    assert!(!out.params.reset);
    assert!(
        mean_err(&out, &p, &FIXED) < 1.0,
        "re-detected with the subject's jets"
    );
    // A long loss: 4 s away.
    p.face = false;
    for _ in 0..120 {
        assert!(!run(&mut t, &p, k).params.face);
        k += 1;
    }
    p.face = true;
    let out = run(&mut t, &p, k);
    k += 1;
    assert!(out.params.face && out.params.reset);
    assert_eq!(out.status, Status::Reset);
    let mut epoch = None;
    for _ in 0..10 {
        let out = run(&mut t, &p, k);
        k += 1;
        if let Some(c) = out.calibration {
            epoch = Some(c.epoch);
        }
    }
    assert_eq!(epoch, Some(2), "recalibrated under a new epoch");
}

#[test]
fn an_ordinary_camera_is_reported_with_advice() {
    let mut t = tracker();
    let mut p = subject();
    p.pupil_gain = 0.0;
    let mut last = Status::Searching;
    for k in 0..40 {
        let out = run(&mut t, &p, k);
        assert!(!out.params.face);
        last = out.status;
    }
    assert!(matches!(last, Status::NotActiveIr { .. }), "{last:?}");
    assert!(last.advice().unwrap().contains("IR"));
}

#[test]
fn bad_frames_are_errors_or_no_face_never_panics() {
    let mut t = tracker();
    assert!(matches!(
        t.track(&GrayFrame::new(640, 479)),
        Err(TrackError::FrameSize { .. })
    ));
    let mut short = GrayFrame::new(640, 480);
    short.data.truncate(1000);
    assert!(t.track(&short).is_err());
    assert!(!t.track(&GrayFrame::new(640, 480)).unwrap().params.face, "black");
    let white = GrayFrame::from_data(640, 480, vec![255; 640 * 480], 1).unwrap();
    assert!(!t.track(&white).unwrap().params.face, "saturated");
    assert!(matches!(
        t.track(&GrayFrame::new(320, 240)),
        Err(TrackError::SizeChanged { .. })
    ));
    // Noise only.
    let mut x = 12345u32;
    let noise: Vec<u8> = (0..640 * 480)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (x >> 24) as u8
        })
        .collect();
    let out = t
        .track(&GrayFrame::from_data(640, 480, noise, 2).unwrap())
        .unwrap();
    assert!(!out.params.face, "noise is no face");
    let _ = NUM_POINTS;
}
