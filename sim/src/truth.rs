//! Ground truth of a frame, at the odd field's instant, in the record format of
//! BRIEF.md plus the fields the receiver's scoring needs.
//!
//! - `points`: the feature vertices projected through the perspective camera;
//! - `valid`: visible — inside the frame, not behind anything nearer in the z-buffer
//!   (lids, nose, hand, glasses frame), not under a glare spot of either field; a pupil
//!   also needs its centre uncovered by the lids;
//! - `pose_deg`, `gaze_deg`: the performance's values;
//! - `translation_px`: the mean of the four eye corners' image points;
//! - `eye_open`: the fraction of the pupil's vertical diameter the lids leave
//!   uncovered, in the head's frontal view, over the same fraction of the neutral face;
//! - extra `points3d_front` (this frame's expression, neutral pose, mm, model frame),
//!   `neutral3d_front` (the neutral face) and `scale` (px per mm at the eye-corner
//!   centroid's depth).
//!
//! `face` is true while at least half of the 22 points are inside the frame.

use glam::{Vec2, Vec3};
use serde_json::json;

use facecast_protocol::points::EYE_CORNERS;
use facecast_protocol::record::FrameRecord;
use facecast_protocol::{NUM_POINTS, PointId};

use crate::camera::Camera;
use crate::head::{HeadModel, TriKind};
use crate::raster::FieldTarget;
use crate::script::{Channel, State};
use crate::simulator::{FieldGeometry, Spot};

/// Depth slack of the visibility test, mm: a point is hidden when something is this
/// much nearer than it at its pixel.
pub const VISIBILITY_SLACK_MM: f32 = 3.0;

/// Samples along the pupil's vertical diameter for the eye-open truth.
const OPEN_SAMPLES: usize = 41;

/// Per eye, the fraction of the pupil's vertical diameter not covered by the lids, in
/// the head's frontal view (orthographic along the model `z`), for positions `pos` of
/// the head's vertices (model frame).
pub fn eye_uncovered(head: &HeadModel, pos: &[Vec3]) -> [f32; 2] {
    [0, 1].map(|e| {
        let eye = &head.eyes[e];
        let Some(&pupil) = pos.get(eye.pupil_vertex as usize) else {
            return 0.0;
        };
        let gaze = (pupil - eye.centre).normalize_or(Vec3::NEG_Z);
        let up = (Vec3::NEG_Y - gaze * gaze.dot(Vec3::NEG_Y)).normalize_or(Vec3::NEG_Y);
        let centre = eye.centre + gaze * eye.radius;
        let samples: Vec<Vec3> = (0..OPEN_SAMPLES)
            .map(|k| {
                let tau = -1.0 + 2.0 * k as f32 / (OPEN_SAMPLES - 1) as f32;
                centre + up * (eye.pupil_radius * tau)
            })
            .collect();
        let (lo, hi) = samples
            .iter()
            .fold((Vec2::INFINITY, Vec2::NEG_INFINITY), |(lo, hi), s| {
                (lo.min(s.truncate()), hi.max(s.truncate()))
            });
        let mut covered = [false; OPEN_SAMPLES];
        for (t, kind) in head.triangles.iter().zip(&head.tri_kind) {
            if matches!(kind, TriKind::Eye(_)) {
                continue;
            }
            let [a, b, c] = t.map(|k| pos.get(k as usize).copied().unwrap_or(Vec3::NAN));
            let tmin = a.truncate().min(b.truncate()).min(c.truncate());
            let tmax = a.truncate().max(b.truncate()).max(c.truncate());
            if tmin.x > hi.x || tmin.y > hi.y || tmax.x < lo.x || tmax.y < lo.y {
                continue;
            }
            for (k, s) in samples.iter().enumerate() {
                if !covered[k]
                    && let Some(z) = depth_in(a, b, c, s.truncate())
                    && z < s.z - 0.2
                {
                    covered[k] = true;
                }
            }
        }
        covered.iter().filter(|&&c| !c).count() as f32 / OPEN_SAMPLES as f32
    })
}

/// The depth of triangle `abc` at `p` (orthographic along `z`), if `p` is inside.
fn depth_in(a: Vec3, b: Vec3, c: Vec3, p: Vec2) -> Option<f32> {
    let (a2, b2, c2) = (a.truncate(), b.truncate(), c.truncate());
    let area = (b2 - a2).perp_dot(c2 - a2);
    if area.abs() < 1e-9 {
        return None;
    }
    let wa = (c2 - b2).perp_dot(p - b2) / area;
    let wb = (a2 - c2).perp_dot(p - c2) / area;
    let wc = 1.0 - wa - wb;
    (wa >= 0.0 && wb >= 0.0 && wc >= 0.0).then_some(wa * a.z + wb * b.z + wc * c.z)
}

/// Whether camera point `p` at image point `s` is visible in the odd field `target`:
/// a surface no nearer than the point (less the slack) shows at its pixel — or, with
/// `cavity`, the dark interior of the head (a nostril: its centre lies at the bottom of
/// a cavity that a frontal camera sees into only partly, so the point counts as seen
/// where its cavity's dark inside is seen).
fn visible(target: &FieldTarget, cam: &Camera, head: &HeadModel, p: Vec3, s: Vec2, cavity: bool) -> bool {
    if !(s.x >= 0.0 && s.y >= 0.0 && s.x <= (cam.width - 1) as f32 && s.y <= (cam.height - 1) as f32) {
        return false;
    }
    // The field rows bracketing `s.y` and the nearest column: visible when any of them
    // shows a surface no nearer than the point.
    let parity = target.parity as f32;
    let r = (s.y - parity) / 2.0;
    [r.floor(), r.ceil()].iter().any(|&rr| {
        let y = 2.0 * rr + parity;
        target.nearest(s.x, y).is_some_and(|i| {
            let id = target.id[i] as usize;
            target.depth[i] >= p.z - VISIBILITY_SLACK_MM
                || (cavity && id < head.triangles.len() && head.tri_kind[id] == TriKind::Plain)
        })
    })
}

/// The record of frame `n` at time `t` (seconds), from the odd field's geometry.
#[allow(clippy::too_many_arguments)]
pub fn record(
    n: u64,
    t: f64,
    state: &State,
    head: &HeadModel,
    cam: &Camera,
    geom: &FieldGeometry,
    target: &FieldTarget,
    glare: &[Spot],
    neutral_open: [f32; 2],
) -> FrameRecord {
    let mut points = [[0.0f32; 2]; NUM_POINTS];
    let mut valid = [false; NUM_POINTS];
    let mut inside = 0;
    let uncovered = eye_uncovered(head, &geom.deformed);
    for (k, &v) in head.features.iter().enumerate() {
        let p = geom.cam[v as usize];
        let Some(s) = cam.project(p) else { continue };
        points[k] = [s.x, s.y];
        if s.x >= 0.0 && s.y >= 0.0 && s.x <= (cam.width - 1) as f32 && s.y <= (cam.height - 1) as f32 {
            inside += 1;
        }
        let under_glare = glare.iter().any(|g| g.at.distance(s) <= g.radius + 0.5);
        let cavity = k == PointId::RightNostril.index() || k == PointId::LeftNostril.index();
        valid[k] = visible(target, cam, head, p, s, cavity) && !under_glare;
    }
    // A pupil also needs its centre free of the lids (the z-buffer's slack would let a
    // thin lid through).
    for (e, id) in [PointId::RightPupil, PointId::LeftPupil].into_iter().enumerate() {
        let centre_free = pupil_centre_free(head, &geom.deformed, e);
        valid[id.index()] &= centre_free && uncovered[e] > 0.0;
    }
    let translation = EYE_CORNERS
        .iter()
        .map(|&c| Vec2::from(points[c.index()]))
        .sum::<Vec2>()
        / EYE_CORNERS.len() as f32;
    let corner_centroid_cam = EYE_CORNERS
        .iter()
        .map(|&c| geom.cam[head.features[c.index()] as usize])
        .sum::<Vec3>()
        / EYE_CORNERS.len() as f32;
    let scale = cam.scale_at(corner_centroid_cam.z);
    // The head's own measure (the face crate's lid lines) when it has one; the
    // renderer's sampling of the lids otherwise.
    let eye_open = head
        .eye_open
        .as_ref()
        .and_then(|f| f(&geom.deformed))
        .unwrap_or_else(|| {
            [0, 1].map(|e| {
                if neutral_open[e] > 0.0 {
                    uncovered[e] / neutral_open[e]
                } else {
                    0.0
                }
            })
        });
    let gaze = [state.get(Channel::GazeYaw), state.get(Channel::GazePitch)];
    let front: Vec<[f32; 3]> = head
        .features
        .iter()
        .map(|&v| geom.deformed[v as usize].to_array())
        .collect();
    let neutral: Vec<[f32; 3]> = head
        .features
        .iter()
        .map(|&v| head.neutral[v as usize].to_array())
        .collect();
    let face = inside * 2 >= NUM_POINTS && corner_centroid_cam.z > 0.0;
    let mut rec = FrameRecord {
        frame: n,
        t_ms: t * 1000.0,
        face,
        points: None,
        valid: None,
        pose_deg: None,
        translation_px: None,
        gaze_deg: None,
        eye_open: None,
        extra: Default::default(),
    };
    if face {
        rec.points = Some(points);
        rec.valid = Some(valid);
        rec.pose_deg = Some([
            state.get(Channel::Roll),
            state.get(Channel::Pitch),
            state.get(Channel::Yaw),
        ]);
        rec.translation_px = Some(translation.to_array());
        rec.gaze_deg = Some([gaze, gaze]);
        rec.eye_open = Some(eye_open);
    }
    rec.extra.insert("points3d_front".into(), json!(front));
    rec.extra.insert("neutral3d_front".into(), json!(neutral));
    rec.extra.insert("scale".into(), json!(scale));
    rec
}

/// Whether the pupil centre of eye `e` is free of the lids (frontal view).
fn pupil_centre_free(head: &HeadModel, pos: &[Vec3], e: usize) -> bool {
    let eye = &head.eyes[e];
    let Some(&c) = pos.get(eye.pupil_vertex as usize) else {
        return false;
    };
    !head.triangles.iter().zip(&head.tri_kind).any(|(t, kind)| {
        !matches!(kind, TriKind::Eye(_)) && {
            let [a, b, cc] = t.map(|k| pos.get(k as usize).copied().unwrap_or(Vec3::NAN));
            depth_in(a, b, cc, c.truncate()).is_some_and(|z| z < c.z - 0.2)
        }
    })
}
