//! [`FrameParams`]: one video frame's worth of tracking output, in physical units.

use serde::{Deserialize, Serialize};

use crate::calibration::Epoch;
use crate::points::NUM_POINTS;
use crate::pose::Pose;

/// One frame of tracking output: what the sender encodes and the receiver decodes.
///
/// Positions are image pixels of the full interlaced frame (origin top-left, x right,
/// y down) at the odd field's instant. Eye pairs are `[right, left]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameParams {
    /// Frame counter of the sender, starting at 0. The wire carries its low 16 bits;
    /// [`crate::codec::decode`] extends them again against a reference.
    pub sequence: u64,
    /// Capture time on the sender's clock, microseconds since the sender started. The
    /// wire carries whole milliseconds modulo 2²⁰ (about 17 minutes).
    pub capture_time_us: u64,
    /// The calibration epoch the points are relative to.
    pub epoch: Epoch,
    /// Whether a face was found. When false, the fields below carry no information.
    pub face: bool,
    /// The tracker restarted (after a long loss) with this frame.
    pub reset: bool,
    /// The 22 feature points in pixels.
    pub points: [[f32; 2]; NUM_POINTS],
    /// Whether each point was measured (`true`) or inferred from the face model.
    pub valid: [bool; NUM_POINTS],
    /// Head orientation.
    pub pose: Pose,
    /// Mean of the four eye corners (points 6–9), pixels.
    pub translation: [f32; 2],
    /// Pixels per calibration unit: `scale × calibration.ipd` is the face size.
    pub scale: f32,
    /// Gaze of each eye relative to the head, `[yaw, pitch]` degrees, signs as the pose.
    pub gaze_deg: [[f32; 2]; 2],
    /// Eye opening relative to calibration: 1.0 open as calibrated, 0.0 shut.
    pub eye_open: [f32; 2],
}

impl FrameParams {
    /// A frame in which no face was found.
    pub fn no_face(sequence: u64, capture_time_us: u64, epoch: Epoch) -> FrameParams {
        FrameParams {
            sequence,
            capture_time_us,
            epoch,
            face: false,
            reset: false,
            points: [[0.0; 2]; NUM_POINTS],
            valid: [false; NUM_POINTS],
            pose: Pose::FRONTAL,
            translation: [0.0; 2],
            scale: 0.0,
            gaze_deg: [[0.0; 2]; 2],
            eye_open: [0.0; 2],
        }
    }

    /// Capture time in milliseconds.
    pub fn capture_time_ms(&self) -> f64 {
        self.capture_time_us as f64 / 1000.0
    }
}
