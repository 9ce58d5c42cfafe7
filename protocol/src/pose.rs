//! The one pose convention of the whole system.
//!
//! Every part that turns roll, pitch and yaw into a rotation calls [`rotation`]; no
//! other code builds a head rotation from angles. Keeping one function is what makes
//! the sender's angles, the codec's prediction and the receiver's `H = Rᵀ` (paper,
//! equations 9–12) agree.
//!
//! # Frames
//! The model frame is the camera frame of a frontal face: `x` toward image right, `y`
//! toward image down, `z` away from the camera (into the scene), so a frontal face's
//! nose tip has the smallest `z`. It is right-handed. Image points are the `x`, `y` of a
//! rotated model point, scaled and translated (weak perspective), see
//! [`crate::calibration::Calibration::project`].
//!
//! # Signs (as seen in the image, brief "Conventions")
//! - yaw > 0: the face turns toward image right (the nose tip moves to larger `x`);
//! - pitch > 0: the chin lifts (the nose tip moves up, to smaller `y`);
//! - roll > 0: the head tilts clockwise on screen (the subject's left eye, at image
//!   right, moves down).

use glam::{Mat3, Vec3};
use serde::{Deserialize, Serialize};

/// Head orientation in degrees, with the signs of the module documentation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Tilt in the image plane, clockwise positive.
    pub roll_deg: f32,
    /// Nod, chin up positive.
    pub pitch_deg: f32,
    /// Turn, toward image right positive.
    pub yaw_deg: f32,
}

impl Pose {
    /// The frontal pose.
    pub const FRONTAL: Pose = Pose {
        roll_deg: 0.0,
        pitch_deg: 0.0,
        yaw_deg: 0.0,
    };

    /// A pose from `[roll, pitch, yaw]` degrees, the order of the frame records.
    pub const fn from_array(a: [f32; 3]) -> Pose {
        Pose {
            roll_deg: a[0],
            pitch_deg: a[1],
            yaw_deg: a[2],
        }
    }

    /// `[roll, pitch, yaw]` in degrees, the order of the frame records.
    pub const fn to_array(self) -> [f32; 3] {
        [self.roll_deg, self.pitch_deg, self.yaw_deg]
    }

    /// The rotation of this pose; see [`rotation`].
    pub fn rotation(self) -> Mat3 {
        rotation(self)
    }
}

/// The rotation `R` that turns the frontal model into the pose, `v_camera = R · v_model`.
///
/// `R = R_roll · R_pitch · R_yaw`: the head turns about its vertical axis first, then
/// nods about the turned ear-to-ear axis, then the whole head tilts in the image plane.
/// In the paper's terms (equation 6) the rows of `R` are `u`, `v`, `w`; its inverse is
/// the transpose, which is the paper's `H` (equation 9).
pub fn rotation(pose: Pose) -> Mat3 {
    let roll = pose.roll_deg.to_radians();
    let pitch = pose.pitch_deg.to_radians();
    let yaw = pose.yaw_deg.to_radians();
    // With y down and z away from the camera, a positive angle about +y moves the nose
    // tip (0, 0, -1) toward -x, and one about +x moves it toward +y (down); the signs
    // below turn those into the brief's image-space conventions.
    let r_yaw = Mat3::from_rotation_y(-yaw);
    let r_pitch = Mat3::from_rotation_x(-pitch);
    let r_roll = Mat3::from_rotation_z(roll);
    r_roll * r_pitch * r_yaw
}

/// Recover the pose from a rotation built by [`rotation`] (within numerical error).
///
/// Valid for pitch in (−90°, 90°); at ±90° yaw and roll are not separable.
pub fn pose_from_rotation(r: Mat3) -> Pose {
    // R = Rz(c) Rx(b) Ry(a) with a = -yaw, b = -pitch, c = roll. Its third row is
    // (-cos b sin a, sin b, cos b cos a) and its second column
    // (-sin c cos b, cos c cos b, sin b).
    let row2 = Vec3::new(r.x_axis.z, r.y_axis.z, r.z_axis.z);
    let b = row2.y.clamp(-1.0, 1.0).asin();
    let a = (-row2.x).atan2(row2.z);
    let c = (-r.y_axis.x).atan2(r.y_axis.y);
    Pose {
        roll_deg: c.to_degrees(),
        pitch_deg: -b.to_degrees(),
        yaw_deg: -a.to_degrees(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NOSE: Vec3 = Vec3::new(0.0, 0.0, -1.0);

    #[test]
    fn identity_at_frontal() {
        assert!(rotation(Pose::FRONTAL).abs_diff_eq(Mat3::IDENTITY, 1e-7));
    }

    #[test]
    fn signs_match_the_brief() {
        let yaw = rotation(Pose {
            yaw_deg: 20.0,
            ..Pose::FRONTAL
        }) * NOSE;
        assert!(yaw.x > 0.3, "yaw > 0 moves the nose to image right: {yaw}");
        let pitch = rotation(Pose {
            pitch_deg: 20.0,
            ..Pose::FRONTAL
        }) * NOSE;
        assert!(pitch.y < -0.3, "pitch > 0 moves the nose up: {pitch}");
        let left_eye = Vec3::new(1.0, 0.0, 0.0);
        let roll = rotation(Pose {
            roll_deg: 20.0,
            ..Pose::FRONTAL
        }) * left_eye;
        assert!(roll.y > 0.3, "roll > 0 moves the image-right eye down: {roll}");
    }

    #[test]
    fn pose_round_trips_through_rotation() {
        for &(r, p, y) in &[
            (0.0, 0.0, 0.0),
            (10.0, -20.0, 30.0),
            (-60.0, 45.0, -45.0),
            (5.0, 80.0, 1.0),
        ] {
            let pose = Pose {
                roll_deg: r,
                pitch_deg: p,
                yaw_deg: y,
            };
            let back = pose_from_rotation(rotation(pose));
            for (a, b) in pose.to_array().into_iter().zip(back.to_array()) {
                assert!((a - b).abs() < 1e-3, "{pose:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn rotation_is_orthonormal() {
        let r = rotation(Pose {
            roll_deg: 17.0,
            pitch_deg: -33.0,
            yaw_deg: 41.0,
        });
        assert!((r * r.transpose()).abs_diff_eq(Mat3::IDENTITY, 1e-6));
        assert!((r.determinant() - 1.0).abs() < 1e-6);
    }
}
