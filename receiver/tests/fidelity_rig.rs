//! MP → AP fidelity on the face model's own expressions seen under head rotation
//! through the weak-perspective camera of the protocol: the geometry alone, before
//! the simulator's perspective camera and rendering (see `fidelity_sim.rs` for that).

use facecast_face::{Expression, Head};
use facecast_protocol::record::FrameRecord;
use facecast_protocol::{Calibration, FrameParams, NUM_POINTS, Pose};
use facecast_receiver::animate::ViewTransform;
use facecast_receiver::eval::{EvalConfig, ap_error};
use glam::Vec3;

fn expressions() -> Vec<(&'static str, Expression)> {
    vec![
        ("neutral", Expression::NEUTRAL),
        (
            "jaw",
            Expression {
                jaw_open: 0.7,
                ..Expression::NEUTRAL
            },
        ),
        (
            "smile",
            Expression {
                smile: 1.0,
                ..Expression::NEUTRAL
            },
        ),
        (
            "stretch",
            Expression {
                lip_stretch: 1.0,
                ..Expression::NEUTRAL
            },
        ),
        (
            "pucker",
            Expression {
                pucker: 1.0,
                ..Expression::NEUTRAL
            },
        ),
        (
            "brows",
            Expression {
                brow_raise: 1.0,
                ..Expression::NEUTRAL
            },
        ),
        (
            "frown",
            Expression {
                brow_frown: 1.0,
                ..Expression::NEUTRAL
            },
        ),
    ]
}

/// Frames of every expression under a grid of poses within ±30° yaw and pitch, ±20°
/// roll, projected exactly (weak perspective, no noise).
fn run(head: &Head) -> (Vec<FrameParams>, Calibration, Vec<FrameRecord>) {
    let calib = Calibration::new(1, head.feature_layout());
    let neutral = head.feature_positions(head.positions());
    let mut frames = Vec::new();
    let mut truth = Vec::new();
    let mut n = 0u64;
    for (_, e) in expressions() {
        let front = head.feature_positions(&head.deformed(&e));
        for yaw in [-30.0, -15.0, 0.0, 15.0, 30.0] {
            for pitch in [-30.0, -10.0, 0.0, 10.0, 30.0] {
                for roll in [-20.0, 0.0, 20.0] {
                    let pose = Pose {
                        roll_deg: roll,
                        pitch_deg: pitch,
                        yaw_deg: yaw,
                    };
                    let view = ViewTransform::new(pose, [320.0, 240.0], 1.8, &calib);
                    let mut p = FrameParams::no_face(n, n * 33_333, 1);
                    p.face = true;
                    p.pose = pose;
                    p.translation = [320.0, 240.0];
                    p.scale = 1.8;
                    p.points = front.map(|v| view.to_image(v).to_array());
                    p.valid = [true; NUM_POINTS];
                    let mut rec = FrameRecord::from_params(n, &p);
                    rec.extra.insert(
                        "points3d_front".into(),
                        serde_json::json!(front.map(|v| v.to_array())),
                    );
                    rec.extra.insert(
                        "neutral3d_front".into(),
                        serde_json::json!(neutral.map(|v: Vec3| v.to_array())),
                    );
                    frames.push(p);
                    truth.push(rec);
                    n += 1;
                }
            }
        }
    }
    (frames, calib, truth)
}

#[test]
fn rig_expressions_under_rotation_meet_the_goal_and_beat_neutral_threefold() {
    for head in [Head::male(), Head::female()] {
        let (frames, calib, truth) = run(&head);
        let r = ap_error(&frames, &calib, &truth, &EvalConfig::default()).unwrap();
        println!(
            "ap_error_iod_mean {:.4} (baseline {:.4}); expressive {} frames: {:.4} vs baseline {:.4}",
            r.ap_error_iod_mean,
            r.baseline_iod_mean,
            r.expressive_frames,
            r.expressive_iod_mean,
            r.expressive_baseline_iod_mean
        );
        for (region, e) in &r.per_region {
            println!(
                "  {region}: {e:.4} (baseline {:.4})",
                r.baseline_per_region[region]
            );
        }
        assert!(r.ap_error_iod_mean <= 0.03, "{r:?}");
        assert!(r.expressive_frames > 0);
        assert!(
            r.expressive_iod_mean * 3.0 <= r.expressive_baseline_iod_mean,
            "{r:?}"
        );
    }
}
