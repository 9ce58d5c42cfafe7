//! Fidelity of the animation parameters against 3D ground truth (issue 5, "Measured
//! and asserted"): what `facecast eval` reports as `ap_error_iod_mean`.
//!
//! The truth records of the simulated camera carry, besides the record fields, the
//! subject's neutral front-view feature points `neutral3d_front` (the paper's `v_o`),
//! this frame's expression in the front view `points3d_front` (`v_o + δv`) and `scale`
//! (pixels per millimetre at the eye-corner centroid). The receiver's APs `δv'` of a
//! frame are compared with the truth `δv` **in the front view**, that is on the `x`, `y`
//! of the model frame (the plane the avatar's expression is seen in; depth is what a
//! single camera cannot observe and the paper approximates), relative to the
//! inter-pupil distance. The do-nothing baseline is a neutral avatar, `δv' = 0`.

use std::collections::BTreeMap;

use facecast_protocol::codec::Reference;
use facecast_protocol::points::{FEATURE_POINTS, Region};
use facecast_protocol::record::FrameRecord;
use facecast_protocol::{Calibration, Epoch, FrameParams, NUM_POINTS, decode, encode};
use glam::Vec3;

use crate::animate::mp_to_ap::{Pinhole, frame_aps_with};
use crate::conceal::{ConcealConfig, Concealer};

/// Why a truth file cannot be scored against.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// A truth record lacks a field the scoring needs, or it has the wrong shape.
    #[error("truth frame {frame}: field `{field}` is missing or not 22 [x, y, z] triples / a number")]
    MissingTruth {
        /// The record's frame index.
        frame: u64,
        /// The field.
        field: &'static str,
    },
    /// No truth record had a face.
    #[error("the truth has no frame with a face")]
    NoFace,
}

/// What is scored.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EvalConfig {
    /// Frames whose yaw or pitch is beyond this many degrees are left out of the
    /// means (the paper's tracker tolerates ±30°).
    pub max_rotation_deg: f32,
    /// A frame is expressive when some point moves more than this fraction of the
    /// inter-pupil distance from neutral (3D).
    pub expressive_iod: f32,
    /// The sender's camera, when known: MP → AP then inverts the pinhole (see
    /// [`Pinhole`]) and the calibration must be metric.
    pub camera: Option<Pinhole>,
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig {
            max_rotation_deg: 30.0,
            expressive_iod: 0.05,
            camera: None,
        }
    }
}

/// The front-view AP error of a run; serializes with the report keys of BRIEF.md
/// (`ap_error_iod_mean`) for `facecast eval --report`.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct ApErrorReport {
    /// Frames scored (face in both, within the rotation limit).
    pub frames: usize,
    /// Point scores summed over them (valid in the truth and in the frame).
    pub points: usize,
    /// Mean error over all scored points, in inter-pupil distances: `ap_error_iod_mean`.
    pub ap_error_iod_mean: f64,
    /// The same for the neutral-avatar baseline.
    pub baseline_iod_mean: f64,
    /// Mean error per region of the protocol's feature table (`right_brow`, …, `mouth`).
    pub per_region: BTreeMap<String, f64>,
    /// The baseline per region.
    pub baseline_per_region: BTreeMap<String, f64>,
    /// Expressive frames among the scored.
    pub expressive_frames: usize,
    /// Mean error over the expressive frames.
    pub expressive_iod_mean: f64,
    /// The baseline over the expressive frames.
    pub expressive_baseline_iod_mean: f64,
    /// Point scores on the expressive frames.
    pub expressive_points: usize,
    /// Mean error per region over the expressive frames' point scores: where the
    /// error that issue 5's threefold figure is judged on comes from.
    pub expressive_per_region: BTreeMap<String, f64>,
    /// The baseline per region over the expressive frames.
    pub expressive_baseline_per_region: BTreeMap<String, f64>,
    /// Point scores on the expressive frames of the points the expression moves: more
    /// than [`EvalConfig::expressive_iod`] from neutral, the rule issue 4 scores the
    /// tracker's baseline by. The points that stay put are left out here, so that the
    /// neutral avatar's free score on them does not hide whether the avatar shows the
    /// expression; [`ApErrorReport::expressive_iod_mean`] keeps every point.
    pub moved_points: usize,
    /// Mean error over those point scores.
    pub moved_iod_mean: f64,
    /// The neutral avatar's mean over them (each more than `expressive_iod`).
    pub moved_baseline_iod_mean: f64,
}

/// The snake_case name of a feature region, as reports spell it.
pub fn region_name(region: Region) -> &'static str {
    match region {
        Region::RightBrow => "right_brow",
        Region::LeftBrow => "left_brow",
        Region::RightEye => "right_eye",
        Region::LeftEye => "left_eye",
        Region::Nose => "nose",
        Region::Mouth => "mouth",
    }
}

fn points3d(rec: &FrameRecord, field: &'static str) -> Result<[Vec3; NUM_POINTS], EvalError> {
    let missing = || EvalError::MissingTruth {
        frame: rec.frame,
        field,
    };
    let v: Vec<[f32; 3]> = rec
        .extra
        .get(field)
        .and_then(|v| serde_json::from_value(v.clone()).ok())
        .ok_or_else(missing)?;
    let arr: [[f32; 3]; NUM_POINTS] = v.try_into().map_err(|_| missing())?;
    Ok(arr.map(Vec3::from))
}

/// The subject's calibration from a truth record's `neutral3d_front`, millimetres: the
/// 3D truth itself (what a perfect 3D calibration would give; under a perspective
/// camera it disagrees with the image by the perspective, see
/// [`calibration_from_frontal_truth`]).
///
/// # Errors
/// [`EvalError::MissingTruth`] when the field is absent or malformed.
pub fn calibration_from_truth(rec: &FrameRecord, epoch: Epoch) -> Result<Calibration, EvalError> {
    Ok(Calibration::new(
        epoch,
        points3d(rec, "neutral3d_front")?.map(|v| v.to_array()),
    ))
}

/// The calibration a sender would make from a frontal, neutral truth frame: the
/// front view `x`, `y` of each point measured in the image (`(p − t) / scale`, so the
/// camera's perspective at calibration is part of the layout, as it is for a real
/// tracker's calibration), the depth pattern `z` from `neutral3d_front`.
///
/// Returns `None` when the record has no face or is not frontal within 2°.
///
/// # Errors
/// [`EvalError::MissingTruth`] when the record lacks its points, `scale` or 3D
/// neutral.
pub fn calibration_from_frontal_truth(
    rec: &FrameRecord,
    epoch: Epoch,
) -> Result<Option<Calibration>, EvalError> {
    let (Some(points), Some(pose), Some(t)) = (rec.points, rec.pose_deg, rec.translation_px) else {
        return Ok(None);
    };
    if !rec.face || pose.iter().any(|a| a.abs() > 2.0) {
        return Ok(None);
    }
    let scale = rec
        .extra
        .get("scale")
        .and_then(|v| v.as_f64())
        .ok_or(EvalError::MissingTruth {
            frame: rec.frame,
            field: "scale",
        })? as f32;
    let neutral = points3d(rec, "neutral3d_front")?;
    let front = points3d(rec, "points3d_front")?;
    if front.iter().zip(&neutral).any(|(a, b)| a.distance(*b) > 0.5) || scale.is_nan() || scale <= 0.0 {
        return Ok(None);
    }
    let layout = std::array::from_fn(|i| {
        [
            (points[i][0] - t[0]) / scale,
            (points[i][1] - t[1]) / scale,
            neutral[i].z,
        ]
    });
    Ok(Some(Calibration::new(epoch, layout)))
}

/// The frame parameters the simulator's true 2D points give, against `calib` (made by
/// [`calibration_from_truth`]): what a perfect tracker would send, before the codec.
///
/// # Errors
/// [`EvalError::MissingTruth`] when a face record lacks its points, pose or `scale`.
pub fn params_from_truth(truth: &[FrameRecord], calib: &Calibration) -> Result<Vec<FrameParams>, EvalError> {
    truth
        .iter()
        .map(|rec| {
            let scale = if rec.face {
                rec.extra
                    .get("scale")
                    .and_then(|v| v.as_f64())
                    .ok_or(EvalError::MissingTruth {
                        frame: rec.frame,
                        field: "scale",
                    })? as f32
            } else {
                0.0
            };
            rec.to_params(calib.epoch, scale)
                .map_err(|e| EvalError::MissingTruth {
                    frame: rec.frame,
                    field: match e {
                        facecast_protocol::record::RecordError::MissingField { field, .. } => field,
                        _ => "points",
                    },
                })
        })
        .collect()
}

/// The AP error a perfect tracker would give: the truth's own 2D points sent through
/// the 64-byte codec and scored against its 3D points.
///
/// With `cfg.camera` unset the receiver inverts weak perspective (the paper) and the
/// sender's calibration is the one measured on the first frontal, neutral frame's image
/// ([`calibration_from_frontal_truth`], the 3D layout when there is none); with the
/// camera known it inverts the pinhole with the metric layout
/// ([`calibration_from_truth`]).
///
/// # Errors
/// [`EvalError::NoFace`] when no record has a face, [`EvalError::MissingTruth`] when a
/// record lacks a field the scoring needs.
pub fn ap_error_true_points(truth: &[FrameRecord], cfg: &EvalConfig) -> Result<ApErrorReport, EvalError> {
    let (frames, calib) = true_points_frames(truth, cfg)?;
    ap_error(&frames, &calib, truth, cfg)
}

/// [`ap_error_true_points`] on what the receiver shows ([`ap_error_shown`]).
///
/// # Errors
/// As [`ap_error_true_points`].
pub fn ap_error_true_points_shown(
    truth: &[FrameRecord],
    cfg: &EvalConfig,
    conceal: ConcealConfig,
) -> Result<ApErrorReport, EvalError> {
    let (frames, calib) = true_points_frames(truth, cfg)?;
    ap_error_shown(&frames, &calib, truth, cfg, conceal)
}

/// The decoded packets and calibration of a perfect sender of `truth`: the true 2D
/// points through the 64-byte codec, under [`true_points_calibration`].
///
/// # Errors
/// As [`ap_error_true_points`].
pub fn true_points_frames(
    truth: &[FrameRecord],
    cfg: &EvalConfig,
) -> Result<(Vec<FrameParams>, Calibration), EvalError> {
    let calib = true_points_calibration(truth, cfg)?;
    let mut reference = Reference::default();
    let frames: Vec<FrameParams> = params_from_truth(truth, &calib)?
        .iter()
        .filter_map(|p| {
            // The codec refuses nothing it encoded itself; a frame it could not carry
            // would be lost on the wire too.
            let q = decode(&encode(p, &calib), &calib, reference).ok()?;
            reference = Reference::of(&q);
            Some(q)
        })
        .collect();
    Ok((frames, calib))
}

/// The calibration (epoch 1) a perfect sender of `truth` would use, as
/// [`ap_error_true_points`] chooses it: with `cfg.camera` the metric 3D layout, else
/// the first frontal, neutral frame's image layout (the 3D layout when there is none).
///
/// # Errors
/// [`EvalError::NoFace`] when no record has a face, [`EvalError::MissingTruth`] when a
/// record lacks a field the choice needs.
pub fn true_points_calibration(truth: &[FrameRecord], cfg: &EvalConfig) -> Result<Calibration, EvalError> {
    let first = truth.iter().find(|r| r.face).ok_or(EvalError::NoFace)?;
    const EPOCH: Epoch = 1;
    Ok(match cfg.camera {
        Some(_) => calibration_from_truth(first, EPOCH)?,
        None => {
            let mut frontal = None;
            for r in truth {
                if let Some(c) = calibration_from_frontal_truth(r, EPOCH)? {
                    frontal = Some(c);
                    break;
                }
            }
            match frontal {
                Some(c) => c,
                None => calibration_from_truth(first, EPOCH)?,
            }
        }
    })
}

/// The front-view AP error of `frames` (decoded or tracked, relative to `calib`, in
/// any units) against the 3D `truth`, matched by sequence number = truth frame index.
///
/// APs are converted to millimetres by the ratio of the truth's inter-pupil distance
/// to the calibration's, so a tracker's calibration in pixels is scored fairly.
///
/// # Errors
/// [`EvalError::MissingTruth`] when a truth record lacks its 3D points,
/// [`EvalError::NoFace`] when none has a face.
pub fn ap_error(
    frames: &[FrameParams],
    calib: &Calibration,
    truth: &[FrameRecord],
    cfg: &EvalConfig,
) -> Result<ApErrorReport, EvalError> {
    let by_frame: BTreeMap<u64, &FrameRecord> = truth.iter().map(|r| (r.frame, r)).collect();
    let mut any_face = false;
    let mut scored = Vec::with_capacity(frames.len());
    for p in frames {
        let Some(rec) = by_frame.get(&p.sequence) else {
            continue;
        };
        any_face |= rec.face;
        let Ok(aps) = frame_aps_with(p, calib, cfg.camera) else {
            continue;
        };
        scored.push(ShownAps {
            sequence: p.sequence,
            deltas: aps.deltas,
            valid: aps.valid,
            calib_ipd: calib.ipd,
        });
    }
    if !any_face {
        return Err(EvalError::NoFace);
    }
    ap_error_of_aps(&scored, truth, cfg)
}

/// The animation parameters of one frame to score: what a receiver derived (or, under
/// loss, what its concealment showed in that frame's place).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShownAps {
    /// The frame (the truth record's index).
    pub sequence: u64,
    /// APs `δv'` in calibration units.
    pub deltas: [Vec3; NUM_POINTS],
    /// Points that carry information; the others are not scored.
    pub valid: [bool; NUM_POINTS],
    /// The calibration's inter-pupil distance in the same units, which converts the
    /// APs to the truth's millimetres.
    pub calib_ipd: f32,
}

/// The APs a receiver shows for `frames` of one calibration epoch, in sequence order
/// and without loss: each frame through the receiver's concealment ([`Concealer`]:
/// the dead zone, the outlier check, the rate limits) as the live receiver runs it,
/// frames arriving at their capture times. One [`ShownAps`] per frame with a face,
/// every point scored (a held point is what the avatar shows).
pub fn shown_aps(frames: &[FrameParams], calib: &Calibration, conceal: ConcealConfig) -> Vec<ShownAps> {
    let mut concealer = Concealer::new(conceal);
    // An origin only: every instant the concealer is given is this plus the frame's
    // capture time, so the result does not depend on the clock.
    let t0 = std::time::Instant::now();
    let first_us = frames.first().map_or(0, |p| p.capture_time_us);
    let mut shown = Vec::with_capacity(frames.len());
    for p in frames {
        let at = t0 + std::time::Duration::from_micros(p.capture_time_us.saturating_sub(first_us));
        concealer.push(p, calib, at);
        if p.face {
            shown.push(ShownAps {
                sequence: p.sequence,
                deltas: concealer.state_at(at).deltas,
                valid: [true; NUM_POINTS],
                calib_ipd: calib.ipd,
            });
        }
    }
    shown
}

/// [`ap_error`] on what the receiver shows ([`shown_aps`]) rather than on each frame's
/// own APs: the figure `facecast eval` reports.
///
/// # Errors
/// As [`ap_error`].
pub fn ap_error_shown(
    frames: &[FrameParams],
    calib: &Calibration,
    truth: &[FrameRecord],
    cfg: &EvalConfig,
    conceal: ConcealConfig,
) -> Result<ApErrorReport, EvalError> {
    if !frames.iter().any(|p| p.face) {
        return Err(EvalError::NoFace);
    }
    let conceal = ConcealConfig {
        camera: cfg.camera,
        ..conceal
    };
    ap_error_of_aps(&shown_aps(frames, calib, conceal), truth, cfg)
}

/// [`ap_error`] on APs given directly: the same scoring, points, baseline, regions and
/// rotation limit. `facecast demo` scores what the receiver showed with it, lost frames
/// included.
///
/// # Errors
/// [`EvalError::MissingTruth`] when a truth record lacks its 3D points,
/// [`EvalError::NoFace`] when no scored frame's truth has a face.
pub fn ap_error_of_aps(
    frames: &[ShownAps],
    truth: &[FrameRecord],
    cfg: &EvalConfig,
) -> Result<ApErrorReport, EvalError> {
    let by_frame: BTreeMap<u64, &FrameRecord> = truth.iter().map(|r| (r.frame, r)).collect();
    let mut sum = 0.0f64;
    let mut base = 0.0f64;
    let mut regions: BTreeMap<&'static str, (f64, f64, usize)> = BTreeMap::new();
    let mut ex_regions: BTreeMap<&'static str, (f64, f64, usize)> = BTreeMap::new();
    let (mut ex_sum, mut ex_base, mut ex_n) = (0.0f64, 0.0f64, 0usize);
    let (mut mv_sum, mut mv_base) = (0.0f64, 0.0f64);
    let mut report = ApErrorReport::default();
    let mut any_face = false;
    for aps in frames {
        let Some(rec) = by_frame.get(&aps.sequence) else {
            continue;
        };
        if !rec.face {
            continue;
        }
        any_face = true;
        let Some(pose) = rec.pose_deg else { continue };
        if pose[1].abs() > cfg.max_rotation_deg || pose[2].abs() > cfg.max_rotation_deg {
            continue;
        }
        let front = points3d(rec, "points3d_front")?;
        let neutral = points3d(rec, "neutral3d_front")?;
        let ipd = (neutral[10] - neutral[11]).length() as f64;
        if ipd.is_nan() || ipd <= 0.0 {
            continue;
        }
        let to_mm = ipd as f32 / aps.calib_ipd;
        let visible = rec.valid.unwrap_or([true; NUM_POINTS]);
        let truth_d: [Vec3; NUM_POINTS] = std::array::from_fn(|i| front[i] - neutral[i]);
        let moves = |d: &Vec3| d.length() as f64 > cfg.expressive_iod as f64 * ipd;
        let expressive = truth_d.iter().any(moves);
        let (mut f_sum, mut f_base, mut f_n) = (0.0f64, 0.0f64, 0usize);
        for i in 0..NUM_POINTS {
            if !(visible[i] && aps.valid[i]) {
                continue;
            }
            let err = ((aps.deltas[i] * to_mm - truth_d[i]).truncate().length() as f64) / ipd;
            let b = (truth_d[i].truncate().length() as f64) / ipd;
            f_sum += err;
            f_base += b;
            f_n += 1;
            let name = region_name(FEATURE_POINTS[i].region);
            let add = |m: &mut BTreeMap<&'static str, (f64, f64, usize)>| {
                let r = m.entry(name).or_default();
                r.0 += err;
                r.1 += b;
                r.2 += 1;
            };
            add(&mut regions);
            if expressive {
                add(&mut ex_regions);
            }
            if moves(&truth_d[i]) {
                mv_sum += err;
                mv_base += b;
                report.moved_points += 1;
            }
        }
        if f_n == 0 {
            continue;
        }
        report.frames += 1;
        report.points += f_n;
        sum += f_sum;
        base += f_base;
        if expressive {
            ex_sum += f_sum / f_n as f64;
            ex_base += f_base / f_n as f64;
            ex_n += 1;
            report.expressive_points += f_n;
        }
    }
    if !any_face {
        return Err(EvalError::NoFace);
    }
    let n = report.points.max(1) as f64;
    report.ap_error_iod_mean = sum / n;
    report.baseline_iod_mean = base / n;
    for (name, (e, b, k)) in regions {
        report.per_region.insert(name.into(), e / k.max(1) as f64);
        report
            .baseline_per_region
            .insert(name.into(), b / k.max(1) as f64);
    }
    for (name, (e, b, k)) in ex_regions {
        report
            .expressive_per_region
            .insert(name.into(), e / k.max(1) as f64);
        report
            .expressive_baseline_per_region
            .insert(name.into(), b / k.max(1) as f64);
    }
    report.expressive_frames = ex_n;
    report.expressive_iod_mean = ex_sum / ex_n.max(1) as f64;
    report.expressive_baseline_iod_mean = ex_base / ex_n.max(1) as f64;
    let nm = report.moved_points.max(1) as f64;
    report.moved_iod_mean = mv_sum / nm;
    report.moved_baseline_iod_mean = mv_base / nm;
    Ok(report)
}

/// One frame's front-view error of the APs shown, summed over its scored points.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShownError {
    /// Sum over the points of the error, inter-pupil distances.
    pub sum_iod: f64,
    /// Sum over the points of the neutral avatar's error.
    pub baseline_sum_iod: f64,
    /// Points scored: every point the truth shows.
    pub points: usize,
}

/// The front-view error of the APs `deltas` the receiver shows for a frame (live,
/// held or easing, in the units of `calib`) against that frame's truth, as
/// [`ap_error`] scores a decoded frame, but over every point the truth shows: a
/// concealed frame has no validity of its own. `None` when the truth has no face or
/// the head is turned past `cfg.max_rotation_deg`.
///
/// # Errors
/// [`EvalError::MissingTruth`] when a face record lacks its 3D points.
pub fn shown_error(
    deltas: &[Vec3; NUM_POINTS],
    calib: &Calibration,
    rec: &FrameRecord,
    cfg: &EvalConfig,
) -> Result<Option<ShownError>, EvalError> {
    if !rec.face {
        return Ok(None);
    }
    let Some(pose) = rec.pose_deg else {
        return Ok(None);
    };
    if pose[1].abs() > cfg.max_rotation_deg || pose[2].abs() > cfg.max_rotation_deg {
        return Ok(None);
    }
    let front = points3d(rec, "points3d_front")?;
    let neutral = points3d(rec, "neutral3d_front")?;
    let ipd = (neutral[10] - neutral[11]).length() as f64;
    if ipd.is_nan() || ipd <= 0.0 || calib.ipd <= 0.0 {
        return Ok(None);
    }
    let to_mm = ipd as f32 / calib.ipd;
    let visible = rec.valid.unwrap_or([true; NUM_POINTS]);
    let mut out = ShownError::default();
    for i in (0..NUM_POINTS).filter(|&i| visible[i]) {
        let truth_d = front[i] - neutral[i];
        out.sum_iod += ((deltas[i] * to_mm - truth_d).truncate().length() as f64) / ipd;
        out.baseline_sum_iod += (truth_d.truncate().length() as f64) / ipd;
        out.points += 1;
    }
    Ok((out.points > 0).then_some(out))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::animate::mp_to_ap::ViewTransform;
    use facecast_protocol::{PointId, Pose};

    /// Truth records of the generic subject under weak perspective, with a jaw drop.
    fn truth(pose: Pose, jaw: f32) -> FrameRecord {
        let calib = Calibration::generic();
        let mut d = [Vec3::ZERO; NUM_POINTS];
        d[PointId::LowerLipCenter.index()] = Vec3::new(0.0, jaw, 0.0);
        let front: [Vec3; NUM_POINTS] = std::array::from_fn(|i| Vec3::from(calib.points[i]) + d[i]);
        let view = ViewTransform::new(pose, [320.0, 240.0], 1.8, &calib);
        let mut p = FrameParams::no_face(0, 0, 0);
        p.face = true;
        p.pose = pose;
        p.translation = [320.0, 240.0];
        p.scale = 1.8;
        p.points = front.map(|v| view.to_image(v).to_array());
        p.valid = [true; NUM_POINTS];
        let mut rec = FrameRecord::from_params(0, &p);
        rec.extra.insert(
            "points3d_front".into(),
            serde_json::json!(front.map(|v| v.to_array())),
        );
        rec.extra
            .insert("neutral3d_front".into(), serde_json::json!(calib.points));
        rec
    }

    #[test]
    fn exact_points_score_zero_and_the_baseline_scores_the_motion() {
        let rec = truth(Pose::FRONTAL, 6.3);
        let calib = calibration_from_truth(&rec, 1).unwrap();
        let frames = params_from_truth(std::slice::from_ref(&rec), &calib).unwrap();
        let r = ap_error(&frames, &calib, &[rec], &EvalConfig::default()).unwrap();
        assert_eq!(r.frames, 1);
        assert!(r.ap_error_iod_mean < 1e-5, "{r:?}");
        assert!((r.baseline_iod_mean - 0.1 / 22.0).abs() < 1e-5, "{r:?}");
        assert_eq!(r.expressive_frames, 1);
        assert!(r.per_region["mouth"] < 1e-5 && r.baseline_per_region["mouth"] > 0.01);
        assert_eq!(r.moved_points, 1, "only the lower lip moves");
        assert!((r.moved_baseline_iod_mean - 0.1).abs() < 1e-5, "{r:?}");
    }

    #[test]
    fn the_moved_points_score_leaves_out_the_points_that_stay() {
        // A tracker that gets the jaw right but puts a resting eye corner 2 mm off:
        // every point's mean counts the corner, the moved points' does not.
        let rec = truth(Pose::FRONTAL, 6.3);
        let calib = calibration_from_truth(&rec, 1).unwrap();
        let mut frames = params_from_truth(std::slice::from_ref(&rec), &calib).unwrap();
        let corner = PointId::RightEyeOuter.index();
        frames[0].points[corner][0] += 2.0 * 1.8;
        let r = ap_error(&frames, &calib, &[rec], &EvalConfig::default()).unwrap();
        assert!(r.expressive_iod_mean > 0.02 / 22.0, "{r:?}");
        assert!(r.moved_iod_mean < 1e-4, "{r:?}");
        // And a jaw the tracker missed counts in full.
        let rec = truth(Pose::FRONTAL, 6.3);
        let still = truth(Pose::FRONTAL, 0.0);
        let frames = params_from_truth(std::slice::from_ref(&still), &calib).unwrap();
        let r = ap_error(&frames, &calib, &[rec], &EvalConfig::default()).unwrap();
        assert!(
            (r.moved_iod_mean - r.moved_baseline_iod_mean).abs() < 1e-4,
            "{r:?}"
        );
    }

    #[test]
    fn a_turned_head_scores_the_depth_approximation_and_large_turns_are_left_out() {
        let rec = truth(
            Pose {
                yaw_deg: 25.0,
                ..Pose::FRONTAL
            },
            6.3,
        );
        let calib = calibration_from_truth(&rec, 1).unwrap();
        let frames = params_from_truth(std::slice::from_ref(&rec), &calib).unwrap();
        let r = ap_error(
            &frames,
            &calib,
            std::slice::from_ref(&rec),
            &EvalConfig::default(),
        )
        .unwrap();
        // The lip itself is read within a tenth of its motion. The mean over the 22
        // points is not zero: this lip moves alone and in the face plane, where the
        // expression model expects a jaw (the corners along, the lip back), so the
        // still points get a little of the jaw's depth, which the turn shows.
        assert!(r.moved_iod_mean < r.moved_baseline_iod_mean / 10.0, "{r:?}");
        assert!(r.ap_error_iod_mean < r.baseline_iod_mean / 2.0, "{r:?}");
        let far = truth(
            Pose {
                yaw_deg: 40.0,
                ..Pose::FRONTAL
            },
            6.3,
        );
        let frames = params_from_truth(std::slice::from_ref(&far), &calib).unwrap();
        let r = ap_error(&frames, &calib, &[far], &EvalConfig::default()).unwrap();
        assert_eq!(r.frames, 0);
    }

    #[test]
    fn truth_without_3d_points_is_an_error() {
        let mut rec = truth(Pose::FRONTAL, 0.0);
        rec.extra.remove("points3d_front");
        let calib = calibration_from_truth(&rec, 1).unwrap();
        let frames = params_from_truth(std::slice::from_ref(&rec), &calib).unwrap();
        let r = ap_error(&frames, &calib, &[rec], &EvalConfig::default());
        assert!(matches!(
            r,
            Err(EvalError::MissingTruth {
                field: "points3d_front",
                ..
            })
        ));
    }
}
