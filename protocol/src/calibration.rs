//! The source subject's neutral front view: the paper's `v_o` with its depth pattern
//! `z_o` (section 3.1), and the weak-perspective projection that the codec predicts
//! points from.

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::points::{EYE_CORNERS, NUM_POINTS, PointId};
use crate::pose::{Pose, rotation};

/// A calibration epoch: each (re)calibration of the sender gets the next one, modulo 256.
///
/// Epochs are compared for equality only. Epoch 0 is never issued by a tracker; it
/// names [`Calibration::generic`], which every build of the protocol knows.
pub type Epoch = u8;

/// The neutral, frontal 3D layout of the 22 points of one subject.
///
/// Units are the calibration's own (millimetres for the simulator, pixels of the
/// calibration frame for the tracker); a frame's `scale` converts them to image pixels.
/// Axes are those of [`crate::pose`]: `x` right, `y` down, `z` away from the camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// The epoch this layout belongs to.
    pub epoch: Epoch,
    /// `v_o` of each feature point, `[x, y, z]`.
    pub points: [[f32; 3]; NUM_POINTS],
    /// The 3D distance between the two pupils (points 10 and 11), in the same units.
    pub ipd: f32,
}

impl Calibration {
    /// A calibration from a layout; the inter-pupil distance is measured from it.
    pub fn new(epoch: Epoch, points: [[f32; 3]; NUM_POINTS]) -> Calibration {
        let ipd = (Vec3::from(points[PointId::RightPupil.index()])
            - Vec3::from(points[PointId::LeftPupil.index()]))
        .length();
        Calibration { epoch, points, ipd }
    }

    /// A generic adult layout in millimetres (inter-pupil distance 63 mm), epoch 0.
    ///
    /// It stands in where no subject has been calibrated yet and serves as the generic
    /// depth pattern the paper falls back on.
    pub fn generic() -> Calibration {
        Calibration::new(0, GENERIC_MM)
    }

    /// The mean of the four eye corners of the neutral layout: the origin that a
    /// frame's translation refers to.
    pub fn corner_centroid(&self) -> Vec3 {
        EYE_CORNERS
            .iter()
            .map(|&p| Vec3::from(self.points[p.index()]))
            .sum::<Vec3>()
            / EYE_CORNERS.len() as f32
    }

    /// Check that the layout can be used: finite, inter-pupil distance positive and
    /// consistent with the points.
    pub fn validate(&self) -> Result<(), &'static str> {
        if !self.points.iter().flatten().all(|v| v.is_finite()) {
            return Err("a calibration point is not a finite number");
        }
        let measured = Calibration::new(self.epoch, self.points).ipd;
        if !(self.ipd.is_finite() && self.ipd > 0.0) {
            return Err("the inter-pupil distance is not a positive number");
        }
        if (measured - self.ipd).abs() > 1e-3 * self.ipd.max(1.0) {
            return Err("the inter-pupil distance disagrees with the pupil points");
        }
        Ok(())
    }

    /// Where the neutral face projects under a pose, translation and scale (weak
    /// perspective): `p_i = t + s · xy(R · (v_o,i − c_o))`, with `c_o` the eye-corner
    /// centroid, so that the projected eye corners average exactly to `translation`.
    ///
    /// This is the paper's equation 4 with `δv = 0`, and both the codec's prediction and
    /// the do-nothing baseline of the accuracy tests.
    pub fn project(&self, pose: Pose, translation: [f32; 2], scale: f32) -> [[f32; 2]; NUM_POINTS] {
        let r = rotation(pose);
        let c = self.corner_centroid();
        let t = Vec2::from(translation);
        std::array::from_fn(|i| {
            let v = r * (Vec3::from(self.points[i]) - c);
            (t + scale * v.truncate()).to_array()
        })
    }
}

/// The generic layout: x right, y down, z away from the camera, millimetres, origin
/// between the eyes. Anthropometric averages, rounded.
const GENERIC_MM: [[f32; 3]; NUM_POINTS] = [
    [-48.0, -22.0, 8.0],  // right_brow_outer
    [-33.0, -30.0, -2.0], // right_brow_middle
    [-14.0, -25.0, -6.0], // right_brow_inner
    [14.0, -25.0, -6.0],  // left_brow_inner
    [33.0, -30.0, -2.0],  // left_brow_middle
    [48.0, -22.0, 8.0],   // left_brow_outer
    [-45.0, 0.0, 6.0],    // right_eye_outer
    [-16.0, 0.0, 0.0],    // right_eye_inner
    [16.0, 0.0, 0.0],     // left_eye_inner
    [45.0, 0.0, 6.0],     // left_eye_outer
    [-31.5, 0.0, -4.0],   // right_pupil
    [31.5, 0.0, -4.0],    // left_pupil
    [-11.0, 45.0, -14.0], // right_nostril
    [11.0, 45.0, -14.0],  // left_nostril
    [-25.0, 70.0, -2.0],  // mouth_right_corner
    [-9.0, 63.0, -14.0],  // upper_lip_right
    [0.0, 64.0, -16.0],   // upper_lip_center
    [9.0, 63.0, -14.0],   // upper_lip_left
    [25.0, 70.0, -2.0],   // mouth_left_corner
    [10.0, 77.0, -12.0],  // lower_lip_left
    [0.0, 79.0, -13.0],   // lower_lip_center
    [-10.0, 77.0, -12.0], // lower_lip_right
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generic_layout_is_valid_and_63mm_apart() {
        let c = Calibration::generic();
        c.validate().unwrap();
        assert!((c.ipd - 63.0).abs() < 1e-4);
    }

    #[test]
    fn projected_eye_corners_average_to_translation() {
        let c = Calibration::generic();
        let pose = Pose {
            roll_deg: 12.0,
            pitch_deg: -20.0,
            yaw_deg: 33.0,
        };
        let p = c.project(pose, [320.0, 240.0], 1.7);
        let mean = EYE_CORNERS
            .iter()
            .map(|&k| Vec2::from(p[k.index()]))
            .sum::<Vec2>()
            / 4.0;
        assert!(mean.abs_diff_eq(Vec2::new(320.0, 240.0), 1e-3), "{mean}");
    }

    #[test]
    fn frontal_projection_scales_the_ipd() {
        let c = Calibration::generic();
        let p = c.project(Pose::FRONTAL, [0.0, 0.0], 2.0);
        let d = Vec2::from(p[10]).distance(Vec2::from(p[11]));
        assert!((d - 126.0).abs() < 1e-3);
    }
}
