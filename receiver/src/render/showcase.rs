//! The expressions the pictures in `docs/images/` and the golden render tests show,
//! as face states the animation turns into vertices. They come from the face model's
//! own rig: the feature vertices' front-view motion is what a perfect tracker of that
//! subject would send (the APs), so the pictures go through the real animation path.

use facecast_face::{Expression, Head};
use facecast_protocol::{Calibration, NUM_POINTS};
use glam::{Vec2, Vec3};

use crate::conceal::FaceState;

/// A named look.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Look {
    /// Relaxed, frontal, eyes open.
    Neutral,
    /// A full smile.
    Smile,
    /// The jaw open about 20 mm.
    MouthOpen,
    /// Both eyes shut.
    EyesShut,
    /// The head turned 30° toward image right (yaw +30°), eyes following a little.
    Turned30,
}

impl Look {
    /// Every look, in picture order.
    pub const ALL: [Look; 5] = [
        Look::Neutral,
        Look::Smile,
        Look::MouthOpen,
        Look::EyesShut,
        Look::Turned30,
    ];

    /// File-name stem.
    pub fn name(self) -> &'static str {
        match self {
            Look::Neutral => "neutral",
            Look::Smile => "smile",
            Look::MouthOpen => "mouth_open",
            Look::EyesShut => "eyes_shut",
            Look::Turned30 => "turned_30",
        }
    }

    fn expression(self) -> Expression {
        match self {
            Look::Neutral | Look::Turned30 => Expression::NEUTRAL,
            Look::Smile => Expression {
                smile: 1.0,
                ..Expression::NEUTRAL
            },
            Look::MouthOpen => Expression {
                jaw_open: 0.8,
                ..Expression::NEUTRAL
            },
            Look::EyesShut => Expression {
                blink: [1.0; 2],
                ..Expression::NEUTRAL
            },
        }
    }
}

/// The calibration of a head as its own source subject (epoch 1, millimetres).
pub fn source(head: &Head) -> Calibration {
    Calibration::new(1, head.feature_layout())
}

/// The face state of `look` for an avatar animated from its own head as the source.
pub fn state(head: &Head, look: Look) -> FaceState {
    let e = look.expression();
    let moved = head.deformed(&e);
    let now = head.feature_positions(&moved);
    let neutral = head.feature_positions(head.positions());
    let mut s = FaceState::neutral(Vec2::new(320.0, 240.0), 1.7);
    let deltas: [Vec3; NUM_POINTS] = std::array::from_fn(|i| now[i] - neutral[i]);
    s.deltas = deltas;
    s.eye_open = head.eye_open(&moved).unwrap_or([1.0; 2]);
    if look == Look::Turned30 {
        s.pose_deg = [0.0, 0.0, 30.0];
        s.gaze_deg = [[-10.0, 0.0]; 2];
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn looks_differ_where_they_should() {
        let head = Head::female();
        let n = state(&head, Look::Neutral);
        assert!(n.deltas.iter().all(|d| d.length() < 1e-4));
        assert!(state(&head, Look::EyesShut).eye_open.iter().all(|&o| o < 0.2));
        let jaw = state(&head, Look::MouthOpen);
        let lower = facecast_protocol::PointId::LowerLipCenter.index();
        assert!(jaw.deltas[lower].y > 5.0, "{}", jaw.deltas[lower]);
        assert_eq!(state(&head, Look::Turned30).pose_deg[2], 30.0);
    }
}
