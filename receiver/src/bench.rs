//! A plain timing of one animated frame, for `facecast bench`'s `animate_frame_s`.
//!
//! The criterion bench (`cargo bench -p facecast-receiver`) is the careful
//! measurement; this is the quick one a user runs on their machine. It reads the
//! clock, which no stage does: it is a tool, not a stage.

use std::time::Instant;

use facecast_protocol::{Calibration, PointId};
use glam::{Vec2, Vec3};

use crate::avatar::{Animator, AvatarError};
use crate::builtin::builtin;
use crate::conceal::FaceState;

/// Seconds per animated frame of the built-in "male" avatar (2985 vertices: adaptation,
/// lids, eyeballs, the inference table, the head pose) on the calling thread, the mean
/// over `frames` frames of a changing expression, after two warm-up frames.
///
/// # Errors
/// [`AvatarError`] if the built-in avatar cannot be built (it always can).
pub fn animate_frame_s(frames: u64) -> Result<f64, AvatarError> {
    let avatar = builtin("male")?;
    let source = Calibration::new(1, avatar.feature_neutral().map(|v| v.to_array()));
    let mut anim = Animator::new(avatar, &source);
    let state = |k: u64| {
        let phase = (k % 30) as f32 / 30.0;
        let mut s = FaceState::neutral(Vec2::new(320.0, 240.0), 1.75);
        s.deltas[PointId::LowerLipCenter.index()] = Vec3::new(0.0, 12.0 * phase, 1.0);
        s.deltas[PointId::MouthLeftCorner.index()] = Vec3::new(3.0 * phase, -2.0, 0.0);
        s.pose_deg = [4.0, -8.0, 30.0 * phase - 15.0];
        s.eye_open = [1.0 - phase, 1.0];
        s.gaze_deg = [[10.0 * phase, -4.0]; 2];
        s
    };
    for k in 0..2 {
        std::hint::black_box(anim.animate(&state(k)).posed[0]);
    }
    let frames = frames.max(1);
    let states: Vec<FaceState> = (0..frames).map(state).collect();
    let start = Instant::now();
    for s in &states {
        std::hint::black_box(anim.animate(s).posed[0]);
    }
    Ok(start.elapsed().as_secs_f64() / frames as f64)
}

#[cfg(test)]
mod tests {
    #[test]
    fn timing_is_a_positive_number() {
        let s = super::animate_frame_s(3).unwrap();
        assert!(s.is_finite() && s > 0.0);
    }
}
