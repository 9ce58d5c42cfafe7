//! Animation data adaptation (paper, section 3.2): the source subject's APs scaled
//! region by region to the avatar's proportions, in the front view.
//!
//! "The individual scaling process is conducted in the individual feature regions,
//! such as eye, nose, mouth, etc. The size of these individual region can be used for
//! normalizing the adjusted APs." Each region's size is measured on the 22 points of
//! both faces, horizontally and vertically:
//!
//! | region | horizontal size | vertical size |
//! |---|---|---|
//! | each brow | outer to inner end | eye-corner line to brow middle |
//! | each eye | outer to inner corner | the same (the points give no eye height) |
//! | nose | nostril to nostril | eye-corner line to nostrils |
//! | mouth | corner to corner | nostrils to lower lip centre |
//!
//! and an AP is multiplied by the avatar's size over the source's. Depth, for which the
//! points give no regional measure, scales with the inter-pupil distance, as does any
//! region whose size is degenerate. The result is in the avatar's units.

use facecast_protocol::points::{FEATURE_POINTS, Region};
use facecast_protocol::{Calibration, NUM_POINTS, PointId};
use glam::Vec3;

/// Ratios outside `[1/LIMIT, LIMIT]` times the global ratio are clamped: no avatar
/// should exaggerate one region fourfold relative to the face.
const LIMIT: f32 = 4.0;

/// Per-feature scale factors from the source subject to the avatar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Adaptation {
    /// The factor of each feature's AP, per axis.
    pub scales: [Vec3; NUM_POINTS],
}

fn p(points: &[Vec3; NUM_POINTS], id: PointId) -> Vec3 {
    points[id.index()]
}

/// The (horizontal, vertical) size of each region of a 22-point layout.
fn region_sizes(points: &[Vec3; NUM_POINTS], region: Region) -> (f32, f32) {
    use PointId::*;
    let eye_line_y = (p(points, RightEyeOuter).y
        + p(points, RightEyeInner).y
        + p(points, LeftEyeInner).y
        + p(points, LeftEyeOuter).y)
        / 4.0;
    let nostril_y = (p(points, RightNostril).y + p(points, LeftNostril).y) / 2.0;
    match region {
        Region::RightBrow => (
            p(points, RightBrowOuter).distance(p(points, RightBrowInner)),
            eye_line_y - p(points, RightBrowMiddle).y,
        ),
        Region::LeftBrow => (
            p(points, LeftBrowOuter).distance(p(points, LeftBrowInner)),
            eye_line_y - p(points, LeftBrowMiddle).y,
        ),
        Region::RightEye => {
            let w = p(points, RightEyeOuter).distance(p(points, RightEyeInner));
            (w, w)
        }
        Region::LeftEye => {
            let w = p(points, LeftEyeOuter).distance(p(points, LeftEyeInner));
            (w, w)
        }
        Region::Nose => (
            p(points, RightNostril).distance(p(points, LeftNostril)),
            nostril_y - eye_line_y,
        ),
        Region::Mouth => (
            p(points, MouthRightCorner).distance(p(points, MouthLeftCorner)),
            p(points, LowerLipCenter).y - nostril_y,
        ),
    }
}

impl Adaptation {
    /// The adaptation from a calibrated source subject to an avatar whose 22 feature
    /// vertices sit at `avatar` (its neutral front view).
    pub fn new(source: &Calibration, avatar: &[Vec3; NUM_POINTS]) -> Adaptation {
        let src: [Vec3; NUM_POINTS] = std::array::from_fn(|i| Vec3::from(source.points[i]));
        let ipd = |pts: &[Vec3; NUM_POINTS]| p(pts, PointId::RightPupil).distance(p(pts, PointId::LeftPupil));
        let global = {
            let (a, s) = (ipd(avatar), ipd(&src));
            if a > 0.0 && s > 0.0 && (a / s).is_finite() {
                a / s
            } else {
                1.0
            }
        };
        let ratio = |a: f32, s: f32| {
            let r = a / s;
            if a > 0.0 && s > 0.0 && r.is_finite() {
                r.clamp(global / LIMIT, global * LIMIT)
            } else {
                global
            }
        };
        let scales = std::array::from_fn(|i| {
            let region = FEATURE_POINTS[i].region;
            let (aw, ah) = region_sizes(avatar, region);
            let (sw, sh) = region_sizes(&src, region);
            Vec3::new(ratio(aw, sw), ratio(ah, sh), global)
        });
        Adaptation { scales }
    }

    /// The avatar's APs from the source's.
    pub fn apply(&self, deltas: &[Vec3; NUM_POINTS]) -> [Vec3; NUM_POINTS] {
        std::array::from_fn(|i| deltas[i] * self.scales[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn generic() -> [Vec3; NUM_POINTS] {
        std::array::from_fn(|i| Vec3::from(Calibration::generic().points[i]))
    }

    #[test]
    fn the_same_subject_is_not_changed() {
        let a = Adaptation::new(&Calibration::generic(), &generic());
        for s in a.scales {
            assert!(s.abs_diff_eq(Vec3::ONE, 1e-6), "{s}");
        }
    }

    #[test]
    fn a_larger_avatar_gets_larger_aps_and_a_wider_mouth_only_wider_mouth_motion() {
        let big = generic().map(|v| v * 1.5);
        let a = Adaptation::new(&Calibration::generic(), &big);
        for s in a.scales {
            assert!(s.abs_diff_eq(Vec3::splat(1.5), 1e-5), "{s}");
        }
        let mut wide = generic();
        wide[PointId::MouthRightCorner.index()].x -= 5.0;
        wide[PointId::MouthLeftCorner.index()].x += 5.0;
        let a = Adaptation::new(&Calibration::generic(), &wide);
        let mouth = a.scales[PointId::LowerLipCenter.index()];
        assert!(
            (mouth.x - 60.0 / 50.0).abs() < 1e-5 && (mouth.y - 1.0).abs() < 1e-5,
            "{mouth}"
        );
        assert!(a.scales[PointId::LeftBrowMiddle.index()].abs_diff_eq(Vec3::ONE, 1e-6));
        let d = a.apply(&[Vec3::new(1.0, 2.0, 3.0); NUM_POINTS]);
        assert!((d[PointId::MouthLeftCorner.index()].x - 1.2).abs() < 1e-5);
    }

    #[test]
    fn degenerate_layouts_fall_back_to_the_global_ratio() {
        let mut flat = generic();
        flat[PointId::LeftNostril.index()] = flat[PointId::RightNostril.index()];
        let a = Adaptation::new(&Calibration::generic(), &flat);
        assert!(a.scales.iter().all(|s| s.is_finite()));
        assert_eq!(a.scales[PointId::LeftNostril.index()].x, 1.0);
    }
}
