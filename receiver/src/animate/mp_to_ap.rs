//! MP → AP: the tracked 2D points of a frame taken back to the front view (paper,
//! section 3.1, equations 9–18).
//!
//! The codec's forward model ([`Calibration::project`]) places a point at
//! `p = t + s · xy(R · (v_f − c_o))`, `v_f = v_o + δv` (equation 4 with weak
//! perspective: `t` the image of the eye-corner centroid `c_o`, `s` pixels per
//! calibration unit). Inverting it needs the depth `z_p` that the image lost; the paper
//! approximates it by the neutral point's rotated depth `z'_p = w · v_o` (equations
//! 15–16, with `T_z = 0`), which gives `v'_f = H · (x, y, z'_p)` (equation 17) and the
//! animation parameter `δv' = v'_f − v_o` (equation 18). `H = Rᵀ` comes from the
//! packet's full pose through [`facecast_protocol::pose::rotation`]; the paper's
//! equation 12 builds `H` from a face normal and a constant up vector, which cannot
//! express roll, so it is not used.
//!
//! Equation 17 has a useful reading: `δv' = Rᵀ · (Δq, 0)` with `Δq` the point's image
//! offset from the neutral projection (in calibration units), which is the smallest 3D
//! motion consistent with what the camera saw. Measured against the face model's rig
//! under ±30° (`tests/fidelity_rig.rs`) it beats the alternative assumption of motion
//! in the face plane (`δz = 0`, a 2×2 solve): jaw and pucker move in depth.
//!
//! Beyond the paper, [`frame_aps_with`] does not leave that depth at zero: the
//! expression the points show together (a jaw opening also drops the corners, a pucker
//! draws them in) is fitted to the face model's expression channels, which say how far
//! each point moves along the camera's axis ([`crate::animate::depth`]), and each point
//! is taken back along its pixel's ray to its neutral depth plus that. Its image
//! position is still exactly the measured one.
//!
//! Translation and scale are the packet's: the tracker judges translation from the
//! displacement of the eye-corner centre and scale from the inter-pupil distance, as
//! the paper's section 3.1 ends by suggesting.

use facecast_protocol::{Calibration, FrameParams, NUM_POINTS, Pose, rotation};

use crate::animate::depth::ExpressionDepth;
use glam::{Mat3, Vec2, Vec3};

/// Why a frame gives no animation parameters.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ApError {
    /// The frame has no face.
    #[error("frame {sequence} has no face; there are no animation parameters to derive")]
    NoFace {
        /// The frame's sequence number.
        sequence: u64,
    },
    /// Pose, translation or scale is not a finite number, or the scale is not positive.
    #[error("frame {sequence} has a non-finite pose, translation or scale (or a scale ≤ 0)")]
    BadHeader {
        /// The frame's sequence number.
        sequence: u64,
    },
    /// The frame belongs to another calibration epoch.
    #[error("frame of calibration epoch {frame} given with the calibration of epoch {calibration}")]
    EpochMismatch {
        /// The frame's epoch.
        frame: u8,
        /// The calibration's epoch.
        calibration: u8,
    },
}

/// The sender's camera as a pinhole, when the receiver knows it (the sender's Hello
/// says). See [`facecast_protocol::camera`] for why and what it changes.
pub use facecast_protocol::camera::Pinhole;

/// The rigid part of one frame: the paper's `T · R` with weak-perspective scale, and
/// its inverse `H · T⁻¹` (equations 5, 6, 9–11).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewTransform {
    /// `R`, model frame to camera frame.
    pub r: Mat3,
    /// Image position of the eye-corner centroid `c_o`, pixels.
    pub t: Vec2,
    /// Pixels per calibration unit.
    pub s: f32,
    /// The eye-corner centroid `c_o` of the calibration, the centre of rotation.
    pub c: Vec3,
    /// The camera, if known: then projection is by pinhole rather than weak perspective.
    pub camera: Option<Pinhole>,
}

impl ViewTransform {
    /// The transform of a pose, translation and scale about the calibration's eye-corner
    /// centroid.
    pub fn new(pose: Pose, translation: [f32; 2], scale: f32, calib: &Calibration) -> ViewTransform {
        ViewTransform {
            r: rotation(pose),
            t: Vec2::from(translation),
            s: scale,
            c: calib.corner_centroid(),
            camera: None,
        }
    }

    /// The same transform seen through a pinhole camera (see [`Pinhole`]).
    pub fn with_camera(self, camera: Option<Pinhole>) -> ViewTransform {
        let camera = camera.filter(|c| c.validate().is_ok());
        ViewTransform { camera, ..self }
    }

    /// The centroid's camera-frame position under the pinhole, and the focal length.
    fn pinhole(&self) -> Option<(Vec3, Vec2, f32)> {
        self.camera.map(|cam| {
            (
                cam.centre(self.t, self.s),
                Vec2::from(cam.principal),
                cam.focal_px,
            )
        })
    }

    /// `H = R⁻¹ = Rᵀ` (equation 10).
    pub fn h(&self) -> Mat3 {
        self.r.transpose()
    }

    /// Where a model-frame point lands in the image (equation 4, weak perspective; or
    /// through the sender's pinhole).
    pub fn to_image(&self, v: Vec3) -> Vec2 {
        let d = self.r * (v - self.c);
        match self.camera {
            Some(cam) => cam.project(self.t, self.s, d),
            None => self.t + self.s * d.truncate(),
        }
    }

    /// The front-view position of an image point whose neutral model position is
    /// `v_o`: equation 17, with the depth approximated from `v_o` (equations 15–16,
    /// `T_z = 0`).
    pub fn to_front_view(&self, p: Vec2, v_o: Vec3) -> Vec3 {
        self.to_front_view_at(p, v_o, 0.0)
    }

    /// As [`Self::to_front_view`], with the point `dz` further from the camera than its
    /// neutral depth (the expression's own depth, [`crate::animate::depth`]).
    pub fn to_front_view_at(&self, p: Vec2, v_o: Vec3, dz: f32) -> Vec3 {
        let w_r = self.r.row(2).dot(v_o - self.c) + dz;
        let q = match self.pinhole() {
            // Back along the pixel's ray to the point's approximate depth.
            Some((c, pp, f)) => (p - pp) * (c.z + w_r) / f - c.truncate(),
            None => (p - self.t) / self.s,
        };
        self.h() * Vec3::new(q.x, q.y, w_r) + self.c
    }
}

/// The animation parameters of one frame, in the source subject's calibration units
/// and the model frame of [`facecast_protocol::pose`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameAps {
    /// `δv'` of each feature point (equation 18).
    pub deltas: [Vec3; NUM_POINTS],
    /// Whether each point was measured and finite; the others carry no information.
    pub valid: [bool; NUM_POINTS],
    /// The frame's rigid transform.
    pub view: ViewTransform,
}

/// Derive the animation parameters of a frame (equations 9–18).
///
/// # Errors
/// [`ApError::NoFace`] for a frame without a face, [`ApError::BadHeader`] for a
/// non-finite pose, translation or scale, [`ApError::EpochMismatch`] when the
/// calibration is of another epoch.
pub fn frame_aps(params: &FrameParams, calib: &Calibration) -> Result<FrameAps, ApError> {
    frame_aps_with(params, calib, None)
}

/// [`frame_aps`] through the sender's camera when it is known (see [`Pinhole`]).
///
/// # Errors
/// As [`frame_aps`].
pub fn frame_aps_with(
    params: &FrameParams,
    calib: &Calibration,
    camera: Option<Pinhole>,
) -> Result<FrameAps, ApError> {
    if params.epoch != calib.epoch {
        return Err(ApError::EpochMismatch {
            frame: params.epoch,
            calibration: calib.epoch,
        });
    }
    if !params.face {
        return Err(ApError::NoFace {
            sequence: params.sequence,
        });
    }
    let header_ok = params
        .pose
        .to_array()
        .iter()
        .chain(&params.translation)
        .all(|v| v.is_finite())
        && params.scale.is_finite()
        && params.scale > 0.0;
    if !header_ok {
        return Err(ApError::BadHeader {
            sequence: params.sequence,
        });
    }
    let view = ViewTransform::new(params.pose, params.translation, params.scale, calib).with_camera(camera);
    let mut deltas = [Vec3::ZERO; NUM_POINTS];
    let mut valid = [false; NUM_POINTS];
    for i in 0..NUM_POINTS {
        let p = Vec2::from(params.points[i]);
        if !p.is_finite() {
            continue;
        }
        let v_o = Vec3::from(calib.points[i]);
        deltas[i] = view.to_front_view(p, v_o) - v_o;
        valid[i] = params.valid[i];
    }
    // The depth the image lost, from the expression the points show together
    // (`depth`): each point is taken back along its pixel's ray to its neutral depth
    // plus that, instead of to the neutral depth alone.
    let motion: [Vec3; NUM_POINTS] = std::array::from_fn(|i| view.r * deltas[i]);
    let measured: [bool; NUM_POINTS] = std::array::from_fn(|i| Vec2::from(params.points[i]).is_finite());
    // The sender's invalid points are its model's guesses: they take no part in the fit.
    let fit: [bool; NUM_POINTS] = std::array::from_fn(|i| measured[i] && valid[i]);
    let dz = ExpressionDepth::generic().depths(&motion, &fit, view.r, calib.ipd);
    for i in (0..NUM_POINTS).filter(|&i| measured[i]) {
        let v_o = Vec3::from(calib.points[i]);
        deltas[i] = view.to_front_view_at(Vec2::from(params.points[i]), v_o, dz[i]) - v_o;
    }
    Ok(FrameAps { deltas, valid, view })
}

#[cfg(test)]
mod tests {
    use super::*;
    use facecast_protocol::codec::{RESIDUAL_STEP, Reference};
    use facecast_protocol::{decode, encode};

    fn frame(calib: &Calibration, pose: Pose, t: [f32; 2], s: f32) -> FrameParams {
        let mut p = FrameParams::no_face(7, 233_000, calib.epoch);
        p.face = true;
        p.pose = pose;
        p.translation = t;
        p.scale = s;
        p.points = calib.project(pose, t, s);
        p.valid = [true; NUM_POINTS];
        p.eye_open = [1.0; 2];
        p
    }

    #[test]
    fn identity_pose_gives_the_identity_transform() {
        let calib = Calibration::generic();
        let c = calib.corner_centroid();
        let view = ViewTransform::new(Pose::FRONTAL, [c.x, c.y], 1.0, &calib);
        assert!(view.h().abs_diff_eq(Mat3::IDENTITY, 1e-7));
        for (i, v) in calib.points.iter().enumerate() {
            let v = Vec3::from(*v);
            let moved = v + Vec3::new(1.5, -2.0, 0.0);
            let back = view.to_front_view(moved.truncate(), v);
            assert!(back.abs_diff_eq(moved, 1e-4), "point {i}: {back} vs {moved}");
        }
    }

    #[test]
    fn pure_translation_gives_zero_aps() {
        let calib = Calibration::generic();
        for (t, s) in [
            ([100.0, 50.0], 1.0),
            ([412.5, 300.25], 1.8),
            ([-20.0, 600.0], 0.6),
        ] {
            let p = frame(&calib, Pose::FRONTAL, t, s);
            let aps = frame_aps(&p, &calib).unwrap();
            for d in aps.deltas {
                assert!(d.length() < 1e-3, "{t:?} {s}: {d}");
            }
        }
    }

    #[test]
    fn a_known_rotation_is_undone_within_quantization() {
        let calib = Calibration::generic();
        let scale = 110.0 / calib.ipd;
        // Half a residual step per axis, in calibration units, plus the header's
        // quantization (0.0625° of pose over ~100 mm, 1/16 px of translation).
        let bound = calib.ipd * RESIDUAL_STEP * 0.5 * 2f32.sqrt() + 0.15;
        for pose in [
            Pose {
                roll_deg: 10.0,
                pitch_deg: -15.0,
                yaw_deg: 25.0,
            },
            Pose {
                roll_deg: -18.0,
                pitch_deg: 22.0,
                yaw_deg: -30.0,
            },
            Pose {
                roll_deg: 3.0,
                pitch_deg: 29.0,
                yaw_deg: 11.0,
            },
        ] {
            let p = frame(&calib, pose, [321.3, 240.7], scale);
            let decoded = decode(&encode(&p, &calib), &calib, Reference::default()).unwrap();
            let aps = frame_aps(&decoded, &calib).unwrap();
            for (i, d) in aps.deltas.iter().enumerate() {
                assert!(
                    d.length() < bound,
                    "{pose:?} point {i}: |δv'| = {} ≥ {bound}",
                    d.length()
                );
            }
            // Without the inverse rotation the same points give large APs: the test
            // measures the rotation being undone.
            let frontal = ViewTransform::new(Pose::FRONTAL, decoded.translation, decoded.scale, &calib);
            let worst = (0..NUM_POINTS)
                .map(|i| {
                    let v = Vec3::from(calib.points[i]);
                    (frontal.to_front_view(Vec2::from(decoded.points[i]), v) - v).length()
                })
                .fold(0.0, f32::max);
            assert!(worst > 10.0 * bound, "{pose:?}: {worst}");
        }
    }

    #[test]
    fn an_expression_is_recovered_frontally_and_under_roll() {
        let calib = Calibration::generic();
        let mut p = frame(&calib, Pose::FRONTAL, [300.0, 200.0], 2.0);
        // Jaw drops 8 mm at the lower lip centre: 16 px at scale 2.
        p.points[20][1] += 16.0;
        let aps = frame_aps(&p, &calib).unwrap();
        let lip = aps.deltas[20];
        assert!(lip.truncate().abs_diff_eq(Vec2::new(0.0, 8.0), 1e-3), "{lip}");
        // The depth the image cannot show is the jaw's: the lip also moves back.
        assert!(lip.z > 1.0 && lip.z < 8.0, "{lip}");
        assert!(aps.deltas[16].truncate().length() < 1e-3);
        // The same deformation seen under a roll of 30° is the same AP: roll keeps
        // the image plane, so equation 17 is exact for it.
        let pose = Pose {
            roll_deg: 30.0,
            ..Pose::FRONTAL
        };
        let view = ViewTransform::new(pose, [300.0, 200.0], 2.0, &calib);
        let mut q = frame(&calib, pose, [300.0, 200.0], 2.0);
        let v = Vec3::from(calib.points[20]) + Vec3::new(0.0, 8.0, 0.0);
        q.points[20] = view.to_image(v).to_array();
        let aps = frame_aps(&q, &calib).unwrap();
        assert!(
            aps.deltas[20].abs_diff_eq(lip, 1e-3),
            "{} vs {lip}",
            aps.deltas[20]
        );
    }

    #[test]
    fn a_pinhole_view_is_undone_exactly_where_weak_perspective_is_not() {
        let calib = Calibration::generic();
        let cam = Pinhole {
            focal_px: 1050.0,
            principal: [319.5, 239.5],
        };
        let pose = Pose {
            roll_deg: 8.0,
            pitch_deg: -20.0,
            yaw_deg: 28.0,
        };
        let view = ViewTransform::new(pose, [360.0, 220.0], 1.75, &calib).with_camera(Some(cam));
        let mut p = frame(&calib, pose, [360.0, 220.0], 1.75);
        p.points = std::array::from_fn(|i| view.to_image(Vec3::from(calib.points[i])).to_array());
        let c = view.to_image(calib.corner_centroid());
        assert!(
            c.abs_diff_eq(Vec2::new(360.0, 220.0), 1e-3),
            "the centroid lands on t: {c}"
        );
        let exact = frame_aps_with(&p, &calib, Some(cam)).unwrap();
        let weak = frame_aps(&p, &calib).unwrap();
        let worst = |a: &FrameAps| a.deltas.iter().map(|d| d.length()).fold(0.0, f32::max);
        assert!(worst(&exact) < 1e-3, "{}", worst(&exact));
        assert!(
            worst(&weak) > 1.0,
            "weak perspective misreads the pinhole by {} mm",
            worst(&weak)
        );
    }

    #[test]
    fn bad_frames_are_errors_not_panics() {
        let calib = Calibration::generic();
        let no_face = FrameParams::no_face(1, 0, 0);
        assert!(matches!(frame_aps(&no_face, &calib), Err(ApError::NoFace { .. })));
        let mut p = frame(&calib, Pose::FRONTAL, [0.0, 0.0], 1.0);
        p.scale = f32::NAN;
        assert!(matches!(frame_aps(&p, &calib), Err(ApError::BadHeader { .. })));
        p.scale = 1.0;
        p.points[3] = [f32::INFINITY, 0.0];
        let aps = frame_aps(&p, &calib).unwrap();
        assert!(!aps.valid[3] && aps.valid[4]);
        p.epoch = 9;
        assert!(matches!(
            frame_aps(&p, &calib),
            Err(ApError::EpochMismatch { .. })
        ));
    }
}
