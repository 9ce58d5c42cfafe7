//! Confidence verification (section 2.3): qualitative checks of the spatial relations
//! (eye corners either side of the pupil, brows above the eyes, nostrils between eyes
//! and mouth, left before right …) and quantitative ones against the calibrated face
//! (how far each point is from where the face model under the current pose puts it,
//! and how much that deformation changed since the last frame). Points that fail are
//! marked for inference from the model.

use facecast_protocol::NUM_POINTS;
use glam::Vec2;

/// Limits of the checks, as fractions of the inter-pupil distance in the image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VerifyConfig {
    /// Largest distance from the model's neutral position per region: brows, eyes,
    /// nose, mouth.
    pub max_from_neutral: [f32; 4],
    /// Largest change of a point's deformation between two frames.
    pub max_jump: f32,
    /// Lowest jet similarity to the reference.
    pub min_similarity: f32,
    /// Largest relative difference between an eye's width (outer to inner corner) and
    /// the calibrated one under the current pose: the corners sit on the skull and a
    /// gaze or a lid does not move them, so an eye that narrows or widens by more has
    /// a corner on something else (`default`: the far eye's outer corner jet on the lit
    /// sclera's tip, 5–8 px inside the corner, the eye 0.86–0.92 of its width). Checked
    /// once the subject is calibrated, within the tracker's `EYE_WIDTH_MAX_YAW_DEG`.
    pub max_eye_width_change: f32,
    /// Largest sideways shift of the mouth (its corners' mean deformation along the
    /// eye line) from the model's: the lips' expressions move the corners mirror-wise
    /// (a smile or a stretch widens the mouth, a pucker narrows it), and a mouth shifted
    /// aside by more has a corner on something else.
    pub max_mouth_shift: f32,
}

impl Default for VerifyConfig {
    fn default() -> Self {
        VerifyConfig {
            max_from_neutral: [0.2, 0.1, 0.1, 0.6],
            max_jump: 0.12,
            min_similarity: 0.55,
            max_eye_width_change: 0.08,
            max_mouth_shift: 0.1,
        }
    }
}

fn region(i: usize) -> usize {
    match i {
        0..=5 => 0,
        6..=11 => 1,
        12 | 13 => 2,
        _ => 3,
    }
}

/// Which points pass. `model` is the calibrated neutral face projected with the current
/// pose, `last_offset` each point's deformation (`point − model`) in the last frame,
/// `roll_deg` the head's roll (the relations are checked in the upright face frame).
/// `eye_widths` says whether the eyes' widths are checked against `model`'s: only where
/// it is the subject's own layout (the generic layout's eyes are not the subject's) and
/// the head is turned little enough for a frontal calibration to give the far eye's
/// width (the tracker's `EYE_WIDTH_MAX_YAW_DEG`).
#[allow(clippy::too_many_arguments)]
pub fn verify(
    points: &[Vec2; NUM_POINTS],
    similarity: &[f32; NUM_POINTS],
    model: &[Vec2; NUM_POINTS],
    last_offset: &[Vec2; NUM_POINTS],
    ipd_px: f32,
    roll_deg: f32,
    eye_widths: bool,
    cfg: &VerifyConfig,
) -> [bool; NUM_POINTS] {
    let ipd = ipd_px.max(1.0);
    let mut ok = [true; NUM_POINTS];
    let dev: [f32; NUM_POINTS] = std::array::from_fn(|i| points[i].distance(model[i]) / ipd);
    for i in 0..NUM_POINTS {
        let jump = (points[i] - model[i] - last_offset[i]).length() / ipd;
        if dev[i] > cfg.max_from_neutral[region(i)]
            || jump > cfg.max_jump
            || similarity[i] < cfg.min_similarity
        {
            ok[i] = false;
        }
    }
    // Each eye's width against the model's (which the pose foreshortens). A corner
    // that already failed is measured from where the model puts it; of two corners
    // that both passed, the one further from its model is wrong.
    for (outer, inner) in [(6, 7), (9, 8)].into_iter().filter(|_| eye_widths) {
        let at = |i: usize| if ok[i] { points[i] } else { model[i] };
        let expect = model[outer].distance(model[inner]);
        let width = at(outer).distance(at(inner));
        if expect > 0.0 && (width / expect - 1.0).abs() > cfg.max_eye_width_change {
            match (ok[outer], ok[inner]) {
                (true, true) => blame_far(outer, inner, &dev, &mut ok),
                (true, false) => ok[outer] = false,
                (false, true) => ok[inner] = false,
                (false, false) => {}
            }
        }
    }
    // Upright face frame: u along the eye line, v down the face.
    let rot = Vec2::from_angle(-roll_deg.to_radians());
    let q: [Vec2; NUM_POINTS] = std::array::from_fn(|i| rot.rotate(points[i]));
    if let Some(c) = shifted_mouth_corner(points, model, ipd, roll_deg, cfg)
        && ok[14]
        && ok[18]
    {
        ok[c] = false;
    }
    let blame = |a: usize, b: usize, ok: &mut [bool; NUM_POINTS]| blame_far(a, b, &dev, ok);
    let left_of = [
        (6, 10),
        (10, 7),
        (8, 11),
        (11, 9),
        (0, 1),
        (1, 2),
        (2, 3),
        (3, 4),
        (4, 5),
        (12, 13),
        (14, 16),
        (16, 18),
        (14, 20),
        (20, 18),
        (7, 8),
    ];
    for (a, b) in left_of {
        if q[a].x >= q[b].x {
            blame(a, b, &mut ok);
        }
    }
    let above = [
        (1, 10),
        (4, 11),
        (0, 6),
        (5, 9),
        (7, 12),
        (8, 13),
        (12, 14),
        (13, 18),
        (12, 16),
        (13, 16),
        (16, 20),
    ];
    for (a, b) in above {
        if q[a].y >= q[b].y {
            blame(a, b, &mut ok);
        }
    }
    ok
}

/// The mouth corner (14 or 18) that shifts the mouth aside from `model` by more than
/// [`VerifyConfig::max_mouth_shift`], if one does: the corners' mean deformation along
/// the eye line (in the upright face frame of `roll_deg`) is the mouth's sideways shift,
/// which the lips' symmetric expressions leave near zero, and of the two the corner
/// deformed further in that direction is off. The model under the pose takes the turned
/// head's foreshortening out, so the rule holds at any yaw the model does.
pub fn shifted_mouth_corner(
    points: &[Vec2; NUM_POINTS],
    model: &[Vec2; NUM_POINTS],
    ipd_px: f32,
    roll_deg: f32,
    cfg: &VerifyConfig,
) -> Option<usize> {
    let rot = Vec2::from_angle(-roll_deg.to_radians());
    let side = |i: usize| rot.rotate(points[i] - model[i]).x / ipd_px.max(1.0);
    let shift = (side(14) + side(18)) / 2.0;
    if shift.abs() <= cfg.max_mouth_shift {
        return None;
    }
    Some(if side(14) * shift.signum() >= side(18) * shift.signum() {
        14
    } else {
        18
    })
}

/// A relation between `a` and `b` fails: the point further from its model is wrong.
fn blame_far(a: usize, b: usize, dev: &[f32; NUM_POINTS], ok: &mut [bool; NUM_POINTS]) {
    if dev[a] >= dev[b] {
        ok[a] = false
    } else {
        ok[b] = false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use facecast_protocol::{Calibration, Pose};

    fn face() -> [Vec2; NUM_POINTS] {
        Calibration::generic()
            .project(Pose::FRONTAL, [320.0, 240.0], 1.7)
            .map(Vec2::from)
    }

    #[test]
    fn the_neutral_face_passes_and_a_swapped_corner_fails() {
        let m = face();
        let z = [Vec2::ZERO; NUM_POINTS];
        let ipd = m[10].distance(m[11]);
        let cfg = VerifyConfig::default();
        assert!(
            verify(&m, &[0.9; NUM_POINTS], &m, &z, ipd, 0.0, true, &cfg)
                .iter()
                .all(|&v| v)
        );
        let mut p = m;
        p[7] = m[10] - Vec2::new(3.0, 0.0); // inner corner jumped past the pupil
        let ok = verify(&p, &[0.9; NUM_POINTS], &m, &z, ipd, 0.0, true, &cfg);
        assert!(!ok[7] && ok[10] && ok[6]);
        let mut p = m;
        p[20].y = m[12].y - 2.0; // lower lip above the nostrils
        let ok = verify(&p, &[0.9; NUM_POINTS], &m, &z, ipd, 0.0, true, &cfg);
        assert!(!ok[20] && ok[12]);
        let mut s = [0.9; NUM_POINTS];
        s[3] = 0.2;
        assert!(!verify(&m, &s, &m, &z, ipd, 0.0, true, &cfg)[3]);
    }

    #[test]
    fn an_open_jaw_is_allowed_but_a_sudden_jump_is_not() {
        let m = face();
        let ipd = m[10].distance(m[11]);
        let cfg = VerifyConfig::default();
        let mut p = m;
        p[20].y += 0.4 * ipd;
        let mut last = [Vec2::ZERO; NUM_POINTS];
        last[20] = Vec2::new(0.0, 0.35 * ipd);
        assert!(verify(&p, &[0.9; NUM_POINTS], &m, &last, ipd, 0.0, true, &cfg)[20]);
        assert!(
            !verify(
                &p,
                &[0.9; NUM_POINTS],
                &m,
                &[Vec2::ZERO; NUM_POINTS],
                ipd,
                0.0,
                true,
                &cfg
            )[20]
        );
    }

    #[test]
    fn an_eye_corner_that_narrows_the_eye_fails_once_calibrated() {
        let m = face();
        let z = [Vec2::ZERO; NUM_POINTS];
        let ipd = m[10].distance(m[11]);
        let cfg = VerifyConfig::default();
        let width = m[9].distance(m[8]);
        // The outer corner 15 % of the eye's width inward: within the eyes' region and
        // the jump limit, but the eye is narrower than the calibrated one.
        let mut p = m;
        p[9].x -= 0.15 * width;
        let ok = verify(&p, &[0.9; NUM_POINTS], &m, &z, ipd, 0.0, true, &cfg);
        assert!(!ok[9] && ok[8] && ok[11]);
        // The generic layout's eyes are not the subject's: not checked before calibration.
        assert!(verify(&p, &[0.9; NUM_POINTS], &m, &z, ipd, 0.0, false, &cfg)[9]);
        // With the inner corner already failed (similarity), the outer one is measured
        // from where the model puts the inner one.
        let mut s = [0.9; NUM_POINTS];
        s[8] = 0.2;
        let mut p = m;
        p[8].x -= 0.3 * width;
        let ok = verify(&p, &s, &m, &z, ipd, 0.0, true, &cfg);
        assert!(!ok[8] && ok[9]);
        // Within the tolerance both corners pass.
        let mut p = m;
        p[9].x -= 0.05 * width;
        assert!(verify(&p, &[0.9; NUM_POINTS], &m, &z, ipd, 0.0, true, &cfg)[9]);
    }

    #[test]
    fn a_smile_passes_but_a_corner_on_the_lips_middle_fails() {
        let m = face();
        let ipd = m[10].distance(m[11]);
        let cfg = VerifyConfig::default();
        let sims = [0.9; NUM_POINTS];
        // A wide smile: both corners 0.15 ipd outward and up (the mouth region allows it).
        let mut p = m;
        p[14] += Vec2::new(-0.15, -0.05) * ipd;
        p[18] += Vec2::new(0.15, -0.05) * ipd;
        let last: [Vec2; NUM_POINTS] = std::array::from_fn(|i| p[i] - m[i]);
        assert_eq!(shifted_mouth_corner(&p, &m, ipd, 0.0, &cfg), None);
        assert!(verify(&p, &sims, &m, &last, ipd, 0.0, true, &cfg)[14]);
        // The right corner 0.3 ipd inward, onto the lips' middle, reached over frames (its
        // last deformation as now): the mouth is shifted aside by 0.15 ipd, and that
        // corner is blamed, not the other.
        let mut p = m;
        p[14].x += 0.3 * ipd;
        let last: [Vec2; NUM_POINTS] = std::array::from_fn(|i| p[i] - m[i]);
        assert_eq!(shifted_mouth_corner(&p, &m, ipd, 0.0, &cfg), Some(14));
        let ok = verify(&p, &sims, &m, &last, ipd, 0.0, true, &cfg);
        assert!(!ok[14] && ok[18]);
        // The same face rolled by 20°: the shift is measured along the eye line.
        let rot = Vec2::from_angle(20f32.to_radians());
        let c = m[10];
        let (rp, rm) = (p.map(|q| c + rot.rotate(q - c)), m.map(|q| c + rot.rotate(q - c)));
        assert_eq!(shifted_mouth_corner(&rp, &rm, ipd, 20.0, &cfg), Some(14));
        // The whole face moved aside is not a shifted mouth (the model moves with it).
        let mut p = m;
        p[18].x -= 0.3 * ipd;
        assert_eq!(shifted_mouth_corner(&p, &m, ipd, 0.0, &cfg), Some(18));
        let moved = m.map(|q| q + Vec2::new(0.4 * ipd, 0.0));
        assert_eq!(shifted_mouth_corner(&moved, &moved, ipd, 0.0, &cfg), None);
    }
}
