//! The parallax of a point's patch under the head's pitch: where a jet finds a point
//! on a nodding head.
//!
//! A jet matches the patch around its point, and a face is not flat there: an eye
//! corner lies in its socket under the brow's ridge and above the cheek, a mouth corner
//! behind the lips round it, a brow on the ridge over the eye. The calibrated jets are
//! taken on a frontal face; when the head nods, the parts of a patch that stand in front
//! of its point move up or down the face by their depth times the sine of the pitch, and
//! the jet's best match follows them, not the point (`head_motion`, camera known, at
//! ±24° of pitch: the eye corners 2 px, the mouth corners 3–4 px and the brows 4 px off
//! along the face's vertical, each with the pitch's sign, the pupils not; the calibrated
//! jet looked for from the neutral model's place lands there too). A point's patch
//! thus shows it, up and down the face, as if it stood at another depth: its *patch
//! depth*. The point reported is the jets' less that depth's parallax under the fitted
//! pose, along the face's vertical; it is zero at the frontal pose the jets were
//! calibrated at.
//!
//! The depths ([`PATCH_DEPTH`]) are learned from the training subjects, whom no shipped
//! script uses, held at head turns to ±25° of yaw and ±20° of pitch (`cargo test
//! --release -p facecast-sender --test learn -- patch_depth --nocapture`
//! prints them and checks this table against them). Across the face (the yaw's
//! parallax) the same regression gives depths whose spread over the subjects exceeds
//! their mean (the mouth's 0.04–0.08 ipd, sd 0.08–0.12), and applied they made
//! `head_motion` worse (contour 1.44 → 1.84 px): there a turned face's far side, the
//! contour points' place along their edge and the outer brow ends' model place dominate,
//! not a patch's depth. Only the vertical is corrected.
use facecast_protocol::pose::rotation;
use facecast_protocol::{Calibration, NUM_POINTS};
use glam::{Vec2, Vec3};

use crate::pose::PoseFit;

/// Each point's patch depth in front of the point along the face's vertical,
/// inter-pupil distances (learned, see the module's description). Zero for the pupils,
/// which are measured from their own blob, not by jets. The brows' inner ends' are
/// their jets' alone: learned on the frames their band did not place them (a nodded
/// head's inner end the band places, [`crate::features::brow_inner_ends_on_band`], is
/// measured where it is and takes no parallax); their subjects' spread is among the
/// largest (sd 0.06 and 0.08). Relearned whenever what the tracker reports on the
/// training subjects changes (the `patch_depth` test fails beyond 0.002 ipd): the eye's
/// width check in [`crate::verify`] moved them by up to 0.028; refusing a mouth corner
/// that shifts the mouth aside ([`crate::verify::shifted_mouth_corner`]) by up to 0.091
/// (the inner brows 0.077 / 0.159 → 0.020 / 0.070, the left nostril 0.082 → 0.043): one
/// subject's face, lost through a −25° yaw hold its fit read at 22° of pitch, had
/// entered the regression as parallax. The brows' outer ends' leave out the frames where
/// the far one was reported at the face model's place
/// ([`crate::features::FAR_BROW_END_YAW_DEG`]), and the nostrils' the frames where the far
/// one was ([`crate::features::FAR_NOSTRIL_YAW_DEG`]; the nostrils 0.032 / 0.043 →
/// 0.021 / 0.035).
pub const PATCH_DEPTH: [f32; NUM_POINTS] = [
    0.088, // right brow outer
    0.010, // right brow middle
    0.020, // right brow inner
    0.070, // left brow inner
    0.015, // left brow middle
    0.076, // left brow outer
    0.049, // right eye outer
    0.081, // right eye inner
    0.072, // left eye inner
    0.045, // left eye outer
    0.000, // right pupil
    0.000, // left pupil
    0.021, // right nostril
    0.035, // left nostril
    0.062, // mouth right corner
    0.049, // upper lip right
    0.064, // upper lip centre
    0.053, // upper lip left
    0.080, // mouth left corner
    0.026, // lower lip left
    0.019, // lower lip centre
    0.019, // lower lip right
];

/// The fitted pitch's own error, degrees: only the pitch beyond it is corrected for.
/// An expression nods the fit by a few degrees (raised brows read +4° on `expressions`,
/// "The head's pitch" in docs/tracker.md), and weak perspective reads a nod 20 % too
/// large; corrected from 0°, that error moved every point of a frontal face (survey:
/// `expressions` fixed 0.77 → 0.79 px, `fast_motion` p95 by weak perspective 2.89 →
/// 3.02). From 5°, 8° or 12° on, `head_motion` gains alike and no other script loses.
pub const PITCH_TRUSTED_DEG: f32 = 8.0;

/// The face's vertical in the image under `fit` (unit), and the displacement along it,
/// in pixels, of a patch one inter-pupil distance in front of `calib`'s points (towards
/// the camera, the layout's `−z`) relative to the points themselves, less the same at
/// the frontal pose where the jets are calibrated. By the rotation alone: with the
/// camera known a patch's depth also magnifies it with the distance, but the calibrated
/// jets already saw that.
pub fn per_depth(fit: &PoseFit, calib: &Calibration) -> (Vec2, f32) {
    let r = rotation(fit.pose);
    let up = (r * Vec3::Y).truncate().normalize_or_zero();
    let toward = Vec3::NEG_Z * calib.ipd;
    let d = fit.scale * (r * toward - toward).truncate();
    (up, d.dot(up))
}

/// `points` (the jets' places) moved to where their points are: each less its patch
/// depth's parallax under `fit` along the face's vertical (see the module's
/// description), for the pitch beyond [`PITCH_TRUSTED_DEG`].
pub fn correct(
    points: &mut [Vec2; NUM_POINTS],
    fit: &PoseFit,
    calib: &Calibration,
    depth: &[f32; NUM_POINTS],
) {
    let (up, mut d) = per_depth(fit, calib);
    let pitch = fit.pose.pitch_deg.abs();
    d *= ((pitch - PITCH_TRUSTED_DEG).max(0.0) / pitch.max(1e-3)).min(1.0);
    for (p, z) in points.iter_mut().zip(depth) {
        *p -= z * d * up;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use facecast_protocol::Pose;

    fn fit(pose: Pose) -> PoseFit {
        PoseFit {
            pose,
            scale: 2.0,
            center: Vec2::new(320.0, 240.0),
            rms: 0.0,
            camera: None,
        }
    }

    #[test]
    fn the_parallax_is_zero_at_the_frontal_pose_and_follows_the_pitch_along_the_face() {
        let calib = Calibration::generic();
        let (_, d) = per_depth(&fit(Pose::default()), &calib);
        assert!(d.abs() < 1e-4);
        // A nod moves a patch in front of its point by ipd · sin(pitch) per ipd of depth,
        // along the face's vertical; the two signs of the pitch move it opposite ways.
        let down = per_depth(&fit(Pose::from_array([0.0, 20.0, 0.0])), &calib);
        let up = per_depth(&fit(Pose::from_array([0.0, -20.0, 0.0])), &calib);
        let expect = 2.0 * calib.ipd * 20f32.to_radians().sin();
        assert!((down.1.abs() - expect).abs() < 1e-3 * expect, "{down:?} {expect}");
        assert!((down.1 + up.1).abs() < 1e-3 * expect);
        // Under roll the face's vertical turns with the head; a pure turn (yaw) moves the
        // patch across the face, which is not corrected.
        let rolled = per_depth(&fit(Pose::from_array([30.0, 20.0, 0.0])), &calib);
        assert!(
            (rolled.0.angle_to(Vec2::Y).abs() - 30f32.to_radians()).abs() < 1e-3,
            "{rolled:?}"
        );
        assert!((rolled.1.abs() - expect).abs() < 1e-3 * expect);
        let turned = per_depth(&fit(Pose::from_array([0.0, 0.0, 25.0])), &calib);
        assert!(turned.1.abs() < 1e-3 * expect, "{turned:?}");
        let mut pts = [Vec2::ZERO; NUM_POINTS];
        let mut depth = [0.0; NUM_POINTS];
        depth[6] = 0.05;
        // Corrected for the pitch beyond the fit's own error only.
        correct(&mut pts, &fit(Pose::from_array([0.0, 20.0, 0.0])), &calib, &depth);
        let beyond = (20.0 - PITCH_TRUSTED_DEG) / 20.0;
        assert!(
            (pts[6].length() - 0.05 * expect * beyond).abs() < 1e-3,
            "{:?}",
            pts[6]
        );
        assert_eq!(pts[7], Vec2::ZERO);
        let mut pts = [Vec2::ZERO; NUM_POINTS];
        correct(
            &mut pts,
            &fit(Pose::from_array([0.0, 0.9 * PITCH_TRUSTED_DEG, 0.0])),
            &calib,
            &depth,
        );
        assert_eq!(pts[6], Vec2::ZERO);
    }
}
