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

/// The smallest inter-pupil distance [`Calibration::validate`] accepts, in calibration
/// units (millimetres or pixels: a real one is 50–70 mm or tens of pixels).
pub const MIN_IPD: f32 = 1e-3;

/// The largest inter-pupil distance [`Calibration::validate`] accepts.
pub const MAX_IPD: f32 = 1e6;

/// How far from the eye-corner centroid a calibration point may lie, in inter-pupil
/// distances. The chin of a real face is about 2 ipd below the eyes; 8 leaves room for
/// any layout and keeps projected points within 8 face sizes of the translation.
pub const MAX_REACH_IPD: f32 = 8.0;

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

    /// Check that the layout can be used: finite, inter-pupil distance within
    /// [`MIN_IPD`, `MAX_IPD`] and consistent with the points, and every point within
    /// [`MAX_REACH_IPD`] inter-pupil distances of the eye-corner centroid.
    ///
    /// The last two bound what [`Calibration::project`] can return: a frame's scale is
    /// its face size over the ipd, so a point `k` ipds from the centroid projects at
    /// most `k` face sizes from the translation. Without them a layout from a peer
    /// (a tiny ipd and one far point, found by the `packet` fuzz target) made every
    /// decoded point NaN.
    pub fn validate(&self) -> Result<(), &'static str> {
        if !self.points.iter().flatten().all(|v| v.is_finite()) {
            return Err("a calibration point is not a finite number");
        }
        let measured = Calibration::new(self.epoch, self.points).ipd;
        if !(self.ipd.is_finite() && self.ipd > 0.0) {
            return Err("the inter-pupil distance is not a positive number");
        }
        if !(MIN_IPD..=MAX_IPD).contains(&self.ipd) {
            return Err("the inter-pupil distance is outside [1e-3, 1e6] calibration units");
        }
        if (measured - self.ipd).abs() > 1e-3 * self.ipd.max(1.0) {
            return Err("the inter-pupil distance disagrees with the pupil points");
        }
        let c = self.corner_centroid();
        let reach = MAX_REACH_IPD * self.ipd;
        let too_far = |p: [f32; 3]| {
            let d = (Vec3::from(p) - c).length();
            d.is_nan() || d > reach
        };
        if self.points.iter().any(|&p| too_far(p)) {
            return Err("a calibration point lies more than 8 inter-pupil distances from the eyes");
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

    /// Regression (fuzz target `packet`): this layout passed validation, and every
    /// point of a face packet decoded against it was NaN.
    #[test]
    fn layouts_that_project_out_of_range_are_refused() {
        let mut points = GENERIC_MM;
        points[PointId::RightPupil.index()] = [-5e-3, 0.0, 0.0];
        points[PointId::LeftPupil.index()] = [5e-3, 0.0, 0.0];
        points[0] = [-3e38, 0.0, 0.0];
        let far = Calibration::new(0, points);
        assert!(far.ipd > 0.0 && far.ipd.is_finite());
        let pose = Pose::FRONTAL;
        let projected = far.project(pose, [320.0, 240.0], 64.0 / far.ipd);
        assert!(
            projected.iter().flatten().any(|v| !v.is_finite()),
            "the layout is hostile"
        );
        assert!(far.validate().is_err());

        let tiny = GENERIC_MM.map(|p| p.map(|v| v * 1e-5));
        assert!(
            Calibration::new(0, tiny).validate().is_err(),
            "ipd 6.3e-4 < MIN_IPD"
        );
        let mut huge = GENERIC_MM;
        huge[20] = [0.0, 8.1 * 63.0, 0.0];
        assert!(Calibration::new(0, huge).validate().is_err(), "chin 8.1 ipd away");
        huge[20] = [0.0, 7.9 * 63.0, 0.0];
        assert!(Calibration::new(0, huge).validate().is_ok(), "chin 7.9 ipd away");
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
