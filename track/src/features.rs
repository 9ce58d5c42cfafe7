//! The 20 Gabor-tracked feature points (all but the pupils): the face located from the
//! pupils and anthropometric ratios, the initial detection by jet similarity against a
//! bunch of model jets (section 2.2), and per-frame tracking by a Kalman filter per
//! point, predicted from the head motion the pupils show, measured by coarse-to-fine
//! phase displacement (section 2.3).

use facecast_protocol::{Calibration, GrayFrame, NUM_POINTS, PointId};
use glam::Vec2;
use serde::{Deserialize, Serialize};

use crate::error::TrackError;
use crate::fields::{Fields, Pyramid};
use crate::gabor::{Bank, NORM_IPD};
use crate::jet::{self, Jet};
use crate::kalman::{Kalman, KalmanConfig};
use crate::surface::PointBanks;

/// Whether point `i` is tracked by its jet (every point except the two pupils, which the
/// bright-pupil tracker measures).
pub fn is_jet_point(i: usize) -> bool {
    i != PointId::RightPupil.index() && i != PointId::LeftPupil.index()
}

/// The contour points and the two end points whose line they lie along: brow middles
/// between their brow's ends, the mid-lip points between the mouth corners.
pub const CONTOUR: [(usize, usize, usize); 8] = [
    (1, 0, 2),
    (4, 3, 5),
    (15, 14, 18),
    (16, 14, 18),
    (17, 14, 18),
    (19, 14, 18),
    (20, 14, 18),
    (21, 14, 18),
];

/// Where each contour point sits along its end points' line (0 at the first, 1 at the
/// second), in [`CONTOUR`] order.
///
/// A jet on a nearly straight edge cannot tell where along the edge it is (the aperture
/// problem: the lips look alike from corner to centre), so the tracker takes that
/// coordinate from the face's geometry and measures only across the edge.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContourParams(pub [f32; 8]);

impl ContourParams {
    /// The parameters of a layout (image points or a calibration's front view).
    pub fn of(points: &[Vec2; NUM_POINTS]) -> ContourParams {
        ContourParams(CONTOUR.map(|(c, a, b)| {
            let ab = points[b] - points[a];
            (points[c] - points[a]).dot(ab) / ab.length_squared().max(1e-6)
        }))
    }

    /// The mean over several layouts.
    pub fn mean(all: &[ContourParams]) -> ContourParams {
        let n = all.len().max(1) as f32;
        ContourParams(std::array::from_fn(|k| {
            all.iter().map(|p| p.0[k]).sum::<f32>() / n
        }))
    }

    /// Where contour point `k` (index into [`CONTOUR`]) starts: at its parameter along
    /// the line of its end points in `points`, keeping `current`'s offset across it; and
    /// the unit normal of that line.
    pub fn start(&self, k: usize, points: &[Vec2; NUM_POINTS], current: Vec2) -> (Vec2, Vec2) {
        let (_, a, b) = CONTOUR[k];
        let ab = points[b] - points[a];
        let u = ab / ab.length().max(1e-6);
        let n = u.perp();
        let on = points[a] + self.0[k] * ab;
        (on + (current - on).dot(n) * n, n)
    }
}

/// The brows' outer ends and their inner ends: tracked across the brow only, their
/// place along it taken from the face model (see [`FeatureTracks::measure`]).
pub const BROW_ENDS: [(usize, usize); 2] = [(0, 2), (5, 3)];

/// How far beyond a brow's outer end its dark band fades ([`brow_fade_end`]), right and
/// left brow, inter-pupil distances: the mean over the training subjects
/// (`cargo test --release -p facecast-sender --test brow_fade -- --ignored --nocapture`:
/// 1.4 and 3.1 px at a 112 px inter-pupil distance, spread 0.009 ipd (1 px); the two sides
/// differ on every training subject).
pub const BROW_FADE_BEYOND: [f32; 2] = [0.012, 0.028];
/// The weight of the fade against the jet's own place along the brow: two estimates of
/// which neither is known to be the better: equal weights.
const BROW_FADE_WEIGHT: f32 = 0.5;
/// The least disagreement (inter-pupil distances) between the fade and the jet along the
/// brow for the fade to count: three times the fade's own spread on the training
/// subjects (about 1 px at a 112 px inter-pupil distance). Below, the jet stands — on
/// the shipped scripts but `head_motion` and `leave_frame` the two agree this well,
/// and the fade's own scatter would only add noise.
const BROW_FADE_GATE: f32 = 0.03;
/// Farthest along the brow (inter-pupil distances) the fade may move a brow's outer
/// end from where its jet put it: further, the band followed was not the brow's.
const BROW_FADE_REACH: f32 = 0.1;

/// A brow's outer end placed along the brow by where its dark band fades: the band is
/// followed from the brow's middle `mid` outward (along `inner` → `outer`) until its
/// contrast against the skin above and below falls to half ([`crate::mouth::slit_end`]),
/// less [`BROW_FADE_BEYOND`], averaged with `outer`'s own place along the brow
/// ([`BROW_FADE_WEIGHT`]) when they disagree by more than [`BROW_FADE_GATE`]; across
/// the brow `outer` stands. The bunch's jets place a
/// brow's fading end up to 4 px inward on some subjects (`head_motion`), and the
/// calibrated layout keeps what they said. `side` is 0 for the right brow, 1 the left;
/// `None` when the band does not fade within reach of `outer`.
pub fn brow_fade_end(
    pyr: &Pyramid,
    inner: Vec2,
    mid: Vec2,
    outer: Vec2,
    ipd: f32,
    side: usize,
) -> Option<Vec2> {
    let dir = (outer - inner).normalize_or_zero();
    let half = (outer - mid).dot(dir);
    if dir == Vec2::ZERO || half <= 0.0 || !ipd.is_finite() || ipd <= 0.0 {
        return None;
    }
    let end = crate::mouth::slit_end(
        &pyr.levels[0],
        mid,
        dir,
        (0.5 * half, 2.0 * half),
        1.0,
        0.08 * ipd,
        0.1 * ipd,
        5.0,
    )?;
    let along = (end - outer).dot(dir) - BROW_FADE_BEYOND.get(side)? * ipd;
    (along.abs() <= BROW_FADE_REACH * ipd && along.abs() >= BROW_FADE_GATE * ipd)
        .then(|| outer + BROW_FADE_WEIGHT * along * dir)
}

/// Beyond this fitted yaw (degrees) the far brow's outer end (point 5 at positive yaw,
/// 0 at negative) is reported where the face model puts it ([`far_point_to_model`]).
///
/// Why: once calibrated, a brow's outer end is placed along the brow by the face model
/// already ([`FeatureTracks::measure`]) and only across it by its jet. On a turned head
/// the far end lies where the temple turns away from the camera's light, in the shade at
/// the face's outline: at 15–30° of yaw its band is 0–10 % as dark against the skin
/// beside it as the near brow's (`head_motion`), and the jet, with nothing to read across,
/// lands on the shade's faint structure 4.6–4.9 px above the end, where the model's place
/// is 2–2.5 px off. With the camera known only: by weak perspective the fit's far side is
/// itself off (its yaw 20–30 % high), and the model's place there cost `default`'s p95
/// 3.78 → 3.82 px. From 7° on `default` lost 0.02 px of p95 (its far end still lit
/// enough at 7–10°); from 12° or 15° `head_motion` gained less (docs/tracker.md, "The
/// brows' outer ends on a turned head").
pub const FAR_BROW_END_YAW_DEG: f32 = 10.0;

/// The brows' outer ends, right and left.
pub const BROW_OUTER: [usize; 2] = [BROW_ENDS[0].0, BROW_ENDS[1].0];

/// The far one of a pair of points (`pair`: the right's, the left's) on a head turned by
/// `yaw_deg` beyond `beyond_deg`, put at the face model's place `model` for it (the
/// calibrated layout under the frame's fit): the left one at positive yaw (the left side
/// turns away), the right one at negative. Returns, right and left, whether the point
/// was so placed: such a point is the model's, not a patch's jets', and takes no
/// patch-parallax correction ([`crate::parallax`]). Only the reported point moves (as
/// the brows' inner ends' band): the tracks, the verification, the pose fit and the
/// next frame's match keep the jet's place. For a side the jets cannot read (see
/// [`FAR_BROW_END_YAW_DEG`], [`FAR_NOSTRIL_YAW_DEG`], [`NEAR_EYE_INNER_YAW_DEG`]).
pub fn far_point_to_model(
    points: &mut [Vec2; NUM_POINTS],
    model: &[Vec2; NUM_POINTS],
    yaw_deg: f32,
    beyond_deg: f32,
    pair: [usize; 2],
) -> [bool; 2] {
    let mut placed = [false; 2];
    if !(yaw_deg.abs() > beyond_deg) {
        return placed;
    }
    let side = usize::from(yaw_deg > 0.0);
    points[pair[side]] = model[pair[side]];
    placed[side] = true;
    placed
}

/// Beyond this fitted yaw (degrees) the far nostril (point 13 at positive yaw, 12 at
/// negative) is reported where the face model puts it ([`far_point_to_model`]), in both
/// camera modes.
///
/// Why: a nostril's jet is learned on the frontal face, where its dark slit ends in
/// bright cheek beside the nose's wing. On a turned head the far wing's side outline
/// comes into view against the cheek and runs down onto the slit, hiding its outer end:
/// the image then shows a dark line that bends into the slit, and the jet takes that
/// knee for the slit's end, 3–4 px before the true point along the slit (`default`, yaw
/// −10…−22°: the right nostril 3.9 px off on average, 4–5 px at −17…−22°, reported
/// valid; the near nostril 0.6 px). The model's place is 0.7–2.9 px off there, the
/// calibration's and the fit's own error (beyond 6°: 3.11 → 1.40 px on average). Taking
/// the far nostril out of the fit instead (its weight 0 or 0.3) cost `default` 0.13–0.17°
/// of yaw rms and 0.1 px of p95. The survey barely moves between 4° and 10° (6° and
/// below gained `default` 0.01 px more of the fixed mean than 8–10°, 4° two other
/// scripts 0.01 px more, within noise; from 13° on `default` and `glasses` gained less;
/// docs/tracker.md, "The far nostril behind the nose's side").
pub const FAR_NOSTRIL_YAW_DEG: f32 = 6.0;

/// The nostrils, right and left.
pub const NOSTRILS: [usize; 2] = [12, 13];

/// Beyond this fitted yaw (degrees) the near eye's inner corner (point 7 at positive yaw,
/// 8 at negative) is reported where the face model puts it ([`far_point_to_model`] with
/// [`EYE_INNER_MIRRORED`]), with the camera known only, as the far brow's outer end (by
/// weak perspective the fit's yaw is 20–30 % high).
///
/// Why: a face turned from the camera while its eyes keep looking at it turns its eyes
/// against the head, and on the near eye the iris moves into the inner corner: at 20–30°
/// of yaw the dark iris and the upper lid's dark band meet there and the sclera's bright
/// tip the calibrated jet was taken on is gone (`head_motion`, frames 64–84 and 360–389,
/// the `crops` test). The jet then lands on the lid's dark 2–3 px above the corner (2.4 px
/// mean beyond 15° of yaw), where the model's place is 0.5–2 px off. From 10°
/// `fast_motion` lost 0.01 px of fixed mean; from 20° `head_motion` gained 0.01 px less
/// (docs/tracker.md, "The near eye's inner corner under the iris").
pub const NEAR_EYE_INNER_YAW_DEG: f32 = 15.0;

/// The eyes' inner corners taken mirrored, the left eye's then the right's: the near
/// one of the inner corners is the far one of this pair ([`far_point_to_model`]).
pub const EYE_INNER_MIRRORED: [usize; 2] = [8, 7];

/// How far across the brow (inter-pupil distances, either side) its band's middle is
/// looked for: a band 5–11 mm thick with its ramps, from a start up to 4 px off
/// (`brow_band` test on the training subjects: the same middle from every start).
const BROW_BAND_REACH: f32 = 0.18;

/// The least depth of a brow band against the skin, grey levels.
const BROW_BAND_MIN_DEPTH: f32 = 5.0;

/// How far below the true brow middle the band's middle reads on the training subjects,
/// inter-pupil distances (`cargo test --release -p facecast-sender --test brow_band --
/// --ignored --nocapture`: +0.0031, sd 0.0028 over their 20 brows).
const BROW_BAND_BELOW: f32 = 0.0031;

/// How far (inter-pupil distances) the band's middle must be from where the jets put a
/// brow's middle for it to count: three times its spread on the training subjects
/// (0.0028, [`BROW_BAND_BELOW`]); nearer, the jets' own place is as good.
const BROW_BAND_GATE: f32 = 0.0084;

/// A brow's middle `mid` put across the brow (the normal of its ends' line `a` → `b`)
/// onto its dark band's middle ([`brow_band_centre`]) when the two are further apart
/// than [`BROW_BAND_GATE`]; along the brow it stays. `None` when the band does not show
/// or agrees with `mid`.
///
/// Why: a brow middle is a contour point whose place across the brow the bunch's jets
/// give as other faces' brows have it, and brows differ in thickness (5.5–11 mm): on the
/// shipped scripts the jets put it up to 3 px off at calibration, and the calibrated
/// layout and jets kept that for the whole script.
pub fn brow_middle_on_band(pyr: &Pyramid, mid: Vec2, a: Vec2, b: Vec2, ipd: f32) -> Option<Vec2> {
    let n = (b - a).normalize_or_zero().perp();
    if n == Vec2::ZERO || !ipd.is_finite() || ipd <= 0.0 {
        return None;
    }
    let t = brow_band_centre(&pyr.levels[0], mid, n, BROW_BAND_REACH * ipd, BROW_BAND_MIN_DEPTH)?
        - BROW_BAND_BELOW * ipd;
    (t.abs() > BROW_BAND_GATE * ipd).then(|| mid + t * n)
}

/// How far from a brow's inner end toward its outer end (inter-pupil distances) its
/// band's middle is read for [`brow_inner_band`]: inside the band, clear of the end.
const BROW_INNER_BESIDE: f32 = 0.05;

/// Farthest across the brow (inter-pupil distances) the band may move a brow's inner end
/// from its jets' place: further, the band read was not the brow's.
const BROW_INNER_REACH: f32 = 0.05;

/// The least pitch (degrees) at which a brow's inner end takes its band's reading: the
/// fitted pitch's own error ([`crate::parallax::PITCH_TRUSTED_DEG`]). Nearer frontal the
/// calibrated jet sees the patch it was taken from, and one band's reading per frame is
/// noisier than it (taken at every frame: `glasses` 1.05 → 1.15 px, `noise_low_light`
/// 0.61 → 0.81; from 5° on `head_motion` gains less, from 12° too; docs/tracker.md
/// "The brows' inner ends under a nod").
pub const BROW_INNER_NOD_DEG: f32 = crate::parallax::PITCH_TRUSTED_DEG;

/// How much thicker than at calibration (a fraction of it) a brow's band beside its
/// inner end may read for [`brow_inner_ends_on_band`] to take it: thicker, its lower edge
/// has merged with the eye socket's shadow below (a head nodded chin down: `head_motion`
/// at −20 to −30° of pitch, the band beside the right inner end read 15–27 px thick
/// against 9.8 at calibration, and its middle 4–8 px low). A nod only foreshortens the
/// band, so a true reading is never much thicker.
pub const BROW_INNER_THICKER: f32 = 0.3;

/// How far down the face (inter-pupil distances) [`brow_inner_ends_on_band`] may move a
/// brow's inner end; it takes lifts up to [`BROW_INNER_REACH`]. The jets slide *down* the
/// band's end whichever way the head nods, and what a band is misread on is the eye
/// socket's shadow below the brow (above it is the lit forehead): chin down, a band read
/// there at the brow's own thickness, which [`BROW_INNER_THICKER`] does not catch, lowered
/// `head_motion`'s right inner end 3–4 px more, to 12–14 px low (frames 219–235, a
/// drop of 0.03–0.05 ipd). Not 0: a band's noise drops an end that far, and refusing
/// those too moved the inner ends' learned patch depths (0.161 → 0.153 ipd) and cost
/// `head_motion`'s p95 by weak perspective 3.70 → 3.73 (docs/tracker.md, "Only a lift").
pub const BROW_INNER_DROP: f32 = 0.01;

/// A brow's dark band beside its inner end, inter-pupil distances ([`brow_inner_band`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BrowBand {
    /// The offset of the band's middle from the inner end, along the brow's normal
    /// pointing down the face.
    pub centre: f32,
    /// The band's thickness across the brow: the distance between its knees
    /// ([`brow_band_knees`]).
    pub thickness: f32,
}

/// Where a brow's band runs beside its inner end `inner`: the offset (along the brow's
/// normal pointing down the face) from `inner` of the band's middle
/// ([`brow_band_centre`]) [`BROW_INNER_BESIDE`] toward `outer`, and the band's thickness
/// there, both in inter-pupil distances (`ipd` is the face's, in frame pixels). `None`
/// where the band does not show there.
///
/// Why: the inner end is where the band stops at the nose's bridge, an edge running
/// across the brow; along that edge a jet cannot tell where it is (the aperture problem
/// the outer end has along the brow), and on a nodding head its match slides along it.
pub fn brow_inner_band(pyr: &Pyramid, inner: Vec2, outer: Vec2, ipd: f32) -> Option<BrowBand> {
    let u = (outer - inner).normalize_or_zero();
    if u == Vec2::ZERO || !ipd.is_finite() || ipd <= 0.0 {
        return None;
    }
    let v = u.perp();
    let n = if v.y >= 0.0 { v } else { -v };
    let (upper, lower) = brow_band_knees(
        &pyr.levels[0],
        inner + BROW_INNER_BESIDE * ipd * u,
        n,
        BROW_BAND_REACH * ipd,
        BROW_BAND_MIN_DEPTH,
    )?;
    Some(BrowBand {
        centre: 0.5 * (upper + lower) / ipd,
        thickness: (lower - upper) / ipd,
    })
}

/// The brows' inner ends `points[2]`, `points[3]` put across the brow so that each keeps
/// its calibrated offset `cal` ([`FeatureTracks::brow_band`]) from its band's middle
/// beside it ([`brow_inner_band`]), on a head nodded by `pitch_deg` beyond
/// [`BROW_INNER_NOD_DEG`]; along the brow they stay. A band that reads more than
/// [`BROW_INNER_THICKER`] thicker than calibrated is not taken, nor one that would move
/// the end down the face by more than [`BROW_INNER_DROP`]. `ipd` is the face's
/// inter-pupil distance in frame pixels. Returns, right and left brow, whether the end
/// was so placed: such a point is measured where it is, not by its patch's jets, and
/// takes no patch-parallax correction ([`crate::parallax`]).
///
/// Why: on a nodding head the jets' inner ends slide down the band's end, whichever way
/// the head nods (`head_motion` at ±24° of pitch: 3–9 px low, against 1–1.4 px at
/// rest), while the band beside them, a line along the brow, stays measurable across.
/// Only the reported points move (as [`crate::parallax`]'s correction, applied after
/// this): placed in the tracks or the pose fit too, the fitted pitch changed on the
/// training subjects, and with it every point's learned patch depth (the nostrils' and
/// mouth corners' by 0.02–0.04 ipd), costing `head_motion`'s pitch by weak perspective
/// 1.95 → 2.43°.
pub fn brow_inner_ends_on_band(
    pyr: &Pyramid,
    points: &mut [Vec2; NUM_POINTS],
    cal: [Option<BrowBand>; 2],
    pitch_deg: f32,
    ipd: f32,
) -> [bool; 2] {
    let mut placed = [false; 2];
    if pitch_deg.abs() <= BROW_INNER_NOD_DEG || !ipd.is_finite() || ipd <= 0.0 {
        return placed;
    }
    for (side, &(o, inner)) in BROW_ENDS.iter().enumerate() {
        let Some(c) = cal[side] else { continue };
        let Some(band) = brow_inner_band(pyr, points[inner], points[o], ipd) else {
            continue;
        };
        if band.thickness > (1.0 + BROW_INNER_THICKER) * c.thickness {
            continue;
        }
        let u = (points[o] - points[inner]).normalize_or_zero();
        let v = u.perp();
        let n = if v.y >= 0.0 { v } else { -v };
        let d = (band.centre - c.centre) * ipd;
        if d <= BROW_INNER_DROP * ipd && -d <= BROW_INNER_REACH * ipd {
            points[inner] += d * n;
            placed[side] = true;
        }
    }
    placed
}

/// Half the span of the second difference that finds a brow band's knees, frame pixels.
const BROW_KNEE_SPAN: f32 = 2.0;

/// Where the middle of a brow's dark band is across the brow near `p`, as an offset
/// along the unit normal `n` (frame pixels): the midpoint of the band's two knees, where
/// the dark field's profile across the brow (averaged over 9 px along it) turns from a
/// ramp into the band's flat bottom, each the largest upward bend (second difference
/// over [`BROW_KNEE_SPAN`]) on its side of the band within `range` frame pixels. `None`
/// when the band does not show: shallower than `min_depth` grey levels, or a knee at the
/// range's end.
///
/// Why the knees and not the band's half-depth edges: the brow's albedo is flat between
/// its top and bottom rows, and its landmark is on the middle row, but above it the
/// albedo blends into the forehead over a long ramp and below into the lid over a short
/// one, so half-depth edges sit 2–5 px high.
pub fn brow_band_centre(
    level: &crate::fields::Level,
    p: Vec2,
    n: Vec2,
    range: f32,
    min_depth: f32,
) -> Option<f32> {
    brow_band_knees(level, p, n, range, min_depth).map(|(upper, lower)| 0.5 * (upper + lower))
}

/// The two knees of a brow's dark band across the brow near `p` that
/// [`brow_band_centre`] takes the midpoint of: `(upper, lower)`, offsets along the unit
/// normal `n` (frame pixels), `upper < lower`.
pub fn brow_band_knees(
    level: &crate::fields::Level,
    p: Vec2,
    n: Vec2,
    range: f32,
    min_depth: f32,
) -> Option<(f32, f32)> {
    let u = n.perp();
    const STEP: f32 = 0.5;
    let steps = (range / STEP).ceil() as i32;
    let profile = |t: f32| {
        (-4..=4)
            .map(|a| crate::mouth::sample(level, p + t * n + a as f32 * u))
            .sum::<f32>()
            / 9.0
    };
    let ts: Vec<f32> = (-steps..=steps).map(|k| k as f32 * STEP).collect();
    let prof: Vec<f32> = ts.iter().map(|&t| profile(t)).collect();
    let (vmin, vmax) = prof
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    if vmax - vmin < min_depth {
        return None;
    }
    // Split the profile at the middle of its dark part (below half depth) that holds
    // the darkest point nearest `p`.
    let half = vmin + 0.5 * (vmax - vmin);
    let kmin = (0..prof.len())
        .filter(|&k| prof[k] <= vmin + 0.1 * (vmax - vmin))
        .min_by(|&a, &b| (a as i32 - steps).abs().cmp(&(b as i32 - steps).abs()))?;
    let top = (0..kmin).rev().find(|&k| prof[k] > half)?;
    let bottom = (kmin..prof.len()).find(|&k| prof[k] > half)?;
    let split = (top + bottom) / 2;
    let bend = |t: f32| profile(t + BROW_KNEE_SPAN) - 2.0 * profile(t) + profile(t - BROW_KNEE_SPAN);
    let g: Vec<f32> = ts.iter().map(|&t| bend(t)).collect();
    let knee = |lo: usize, hi: usize| -> Option<f32> {
        let (k, &b) = g[lo..=hi].iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
        let k = k + lo;
        if b <= 0.0 || k == 0 || k == g.len() - 1 {
            return None;
        }
        let (a, c) = (g[k - 1], g[k + 1]);
        let den = a - 2.0 * b + c;
        let frac = if den < 0.0 {
            (0.5 * (a - c) / den).clamp(-0.5, 0.5)
        } else {
            0.0
        };
        Some(ts[k] + frac * STEP)
    };
    Some((knee(top, split)?, knee(split, bottom)?))
}

/// Where the dark line between the lips runs across the mouth near a corner: its
/// offset (frame pixels, positive down the face) from `corner`, measured at
/// [`LIP_LINE_AT`] of the way from the corner towards `other` (the other corner), each
/// the darkest point of the dark field's profile across the line within
/// [`LIP_LINE_REACH`] (sub-pixel, by a parabola), averaged over 3 px along; the median
/// of those. `None` where fewer than four profiles show a line darker than the lips on
/// both sides by [`LIP_LINE_MIN_CONTRAST`] grey levels.
pub fn lip_line_offset(pyr: &Pyramid, corner: Vec2, other: Vec2, ipd: f32) -> Option<f32> {
    lip_line(pyr, corner, other, ipd).map(|l| l.offset)
}

/// The dark line between the lips near a corner ([`lip_line_offset`]): its offset and
/// its width.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LipLine {
    /// Offset across the mouth from the corner, frame pixels, positive down the face.
    pub offset: f32,
    /// Width at half its depth below the lips on either side, frame pixels (the median
    /// over the profiles).
    pub width: f32,
}

/// [`lip_line_offset`] with the line's width.
pub fn lip_line(pyr: &Pyramid, corner: Vec2, other: Vec2, ipd: f32) -> Option<LipLine> {
    let level = &pyr.levels[0];
    let u = (other - corner).normalize_or_zero();
    if u == Vec2::ZERO || !ipd.is_finite() || ipd <= 0.0 {
        return None;
    }
    let n = {
        let p = u.perp();
        if p.y >= 0.0 { p } else { -p }
    };
    const STEP: f32 = 0.25;
    let reach = LIP_LINE_REACH * ipd;
    let steps = (reach / STEP).ceil() as i32;
    // The line is 1–2 px wide: within this many samples either side it must rise.
    let side = (LIP_LINE_SIDE * ipd / STEP).ceil() as usize;
    let mut found: Vec<f32> = Vec::new();
    let mut widths: Vec<f32> = Vec::new();
    for &f in &LIP_LINE_AT {
        let base = corner + f * ipd * u;
        let prof: Vec<f32> = (-steps..=steps)
            .map(|k| {
                let q = base + k as f32 * STEP * n;
                (-1..=1)
                    .map(|a| crate::mouth::sample(level, q + a as f32 * 1.5 * u))
                    .sum::<f32>()
                    / 3.0
            })
            .collect();
        // The lower of the lips' levels either side of sample `k`: the brightest within
        // `side` samples above it and below it.
        let rim_at = |k: usize| {
            let above = prof[k.saturating_sub(side)..k]
                .iter()
                .copied()
                .fold(f32::MIN, f32::max);
            let below = prof[k + 1..(k + 1 + side).min(prof.len())]
                .iter()
                .copied()
                .fold(f32::MIN, f32::max);
            above.min(below)
        };
        // The local minimum nearest the corner that is a line (the lower lip's shading
        // beyond it can be darker still).
        let Some(kmin) = (1..prof.len() - 1)
            .filter(|&k| prof[k] <= prof[k - 1] && prof[k] <= prof[k + 1])
            .filter(|&k| rim_at(k) - prof[k] >= LIP_LINE_MIN_CONTRAST)
            .min_by_key(|&k| (k as i32 - steps).abs())
        else {
            continue;
        };
        let dark = prof[kmin];
        // Half-depth width: where the profile climbs half way from the line's bottom to
        // the lower of the lips' levels either side.
        let rim = rim_at(kmin);
        let half = dark + 0.5 * (rim - dark);
        let edge = |dir: i32| -> f32 {
            let mut k = kmin as i32;
            while k + dir >= 0 && ((k + dir) as usize) < prof.len() && prof[(k + dir) as usize] < half {
                k += dir;
            }
            let (a, b) = (
                prof[k as usize],
                prof.get((k + dir).max(0) as usize).copied().unwrap_or(half),
            );
            let frac = if b > a {
                ((half - a) / (b - a)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (k - kmin as i32) as f32 + dir as f32 * frac
        };
        widths.push((edge(1) - edge(-1)) * STEP);
        let (a, b, c) = (prof[kmin - 1], dark, prof[kmin + 1]);
        let den = a - 2.0 * b + c;
        let frac = if den > 1e-6 {
            (0.5 * (a - c) / den).clamp(-0.5, 0.5)
        } else {
            0.0
        };
        found.push(((kmin as i32 - steps) as f32 + frac) * STEP);
    }
    if found.len() < 4 {
        return None;
    }
    let median = |v: &mut Vec<f32>| {
        v.sort_by(f32::total_cmp);
        let m = v.len() / 2;
        if v.len() % 2 == 0 {
            0.5 * (v[m - 1] + v[m])
        } else {
            v[m]
        }
    };
    Some(LipLine {
        offset: median(&mut found),
        width: median(&mut widths),
    })
}

/// A mouth corner moved across the mouth onto the dark line between the lips
/// ([`lip_line_offset`]) when the jets put it off the line by more than
/// [`LIP_LINE_GATE`] (and less than [`LIP_LINE_REACH`]); along the mouth it stays. `None`
/// when it is on the line already or no line is seen.
///
/// Why: the bunch's jets put a corner where the training faces' corners fit, and on the
/// shipped `female` subject that is 2.3–2.8 px below the true corner (`expressions`,
/// `occlusion`; 1.8 px on `gaze`), which the calibration then keeps for good. On the
/// training subjects the line, followed to 0.03–0.08 ipd from the true corner, runs
/// through it: 0.3 px above it on average, spread 0.5 px (`cargo test --release -p
/// facecast-sender --test lip_line -- --ignored --nocapture`).
pub fn lip_line_corner(pyr: &Pyramid, corner: Vec2, other: Vec2, ipd: f32) -> Option<Vec2> {
    let d = lip_line_offset(pyr, corner, other, ipd)?;
    let u = (other - corner).normalize_or_zero();
    let n = {
        let p = u.perp();
        if p.y >= 0.0 { p } else { -p }
    };
    (d.abs() >= LIP_LINE_GATE * ipd && d.abs() < LIP_LINE_REACH * ipd).then(|| corner + d * n)
}

/// How much wider than at calibration the lip line may be for [`FeatureTracks::measure`]
/// to place a closed mouth's corners by it. At half depth a closed line is about 2.05 px
/// wide (the dark field's row pitch; 99 % of `expressions`' closed frames within 2.25,
/// ×1.1), a jaw opening 2.6–4 px from its first frames (×1.27 and more); the gate lies
/// between. (Single frames of `noise_low_light`'s σ = 4 noise read a closed line up to
/// 3.3 px wide; they are left to the jets.)
pub const LIP_LINE_WIDER: f32 = 1.2;

/// The weight of the lip line's measurement of a closed corner across the lips against
/// the jets' (see [`FeatureTracks::measure`]): the two, about equally good, averaged.
pub const LIP_LINE_WEIGHT: f32 = 0.5;

/// The least offset (inter-pupil distances) of a corner from the lip line for
/// [`lip_line_corner`] to move it: three times the line's spread about the true corners
/// on the training subjects (0.004 ipd). Nearer, the jets' corner stands.
pub const LIP_LINE_GATE: f32 = 0.013;

/// Where along the mouth (fractions of the inter-pupil distance inward from a corner)
/// [`lip_line_offset`] measures the line: past the dark dot at its end, before the lips'
/// middle, where the line curves.
pub const LIP_LINE_AT: [f32; 6] = [0.03, 0.04, 0.05, 0.06, 0.07, 0.08];
/// How far across the corners' line the dark line is looked for, inter-pupil distances.
const LIP_LINE_REACH: f32 = 0.05;
/// How far either side of the line (inter-pupil distances) the lips' tissue is looked
/// for: the line is 1–2 px wide at a 110 px inter-pupil distance.
const LIP_LINE_SIDE: f32 = 0.025;
/// How much darker than the lips on both sides the line must be, grey levels.
const LIP_LINE_MIN_CONTRAST: f32 = 4.0;

/// The index in [`CONTOUR`] of contour point `i`, if it is one.
pub fn contour_index(i: usize) -> Option<usize> {
    CONTOUR.iter().position(|&(c, _, _)| c == i)
}

/// A 2D similarity transform `p ↦ to + scale · R(angle) · (p − from)`: how the face moved
/// between two frames as its two pupils show it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Similarity {
    /// Origin in the source frame.
    pub from: Vec2,
    /// Where it goes.
    pub to: Vec2,
    /// Scale factor.
    pub scale: f32,
    /// Rotation, radians (clockwise on screen, y being down).
    pub angle: f32,
}

impl Similarity {
    /// The identity.
    pub const IDENTITY: Similarity = Similarity {
        from: Vec2::ZERO,
        to: Vec2::ZERO,
        scale: 1.0,
        angle: 0.0,
    };

    /// The transform taking segment `a0 → a1` onto `b0 → b1`.
    pub fn between(a: [Vec2; 2], b: [Vec2; 2]) -> Similarity {
        let (da, db) = (a[1] - a[0], b[1] - b[0]);
        let la = da.length().max(1e-3);
        Similarity {
            from: (a[0] + a[1]) / 2.0,
            to: (b[0] + b[1]) / 2.0,
            scale: db.length() / la,
            angle: db.y.atan2(db.x) - da.y.atan2(da.x),
        }
    }

    /// The least-squares similarity taking points `a` onto `b` (Procrustes, without
    /// reflection): centroids matched, then `scale·e^{i·angle} = Σ conj(a′)·b′ / Σ |a′|²`
    /// over the centred points. `None` for fewer than two points or points all at one
    /// place.
    pub fn fit(a: &[Vec2], b: &[Vec2]) -> Option<Similarity> {
        if a.len() != b.len() || a.len() < 2 {
            return None;
        }
        let n = a.len() as f32;
        let (ma, mb) = (a.iter().sum::<Vec2>() / n, b.iter().sum::<Vec2>() / n);
        let (mut re, mut im, mut norm) = (0.0f32, 0.0f32, 0.0f32);
        for (p, q) in a.iter().zip(b) {
            let (p, q) = (*p - ma, *q - mb);
            re += p.x * q.x + p.y * q.y;
            im += p.x * q.y - p.y * q.x;
            norm += p.length_squared();
        }
        (norm > 1e-6).then(|| Similarity {
            from: ma,
            to: mb,
            scale: re.hypot(im) / norm,
            angle: im.atan2(re),
        })
    }

    /// Apply to a point.
    pub fn apply(&self, p: Vec2) -> Vec2 {
        self.to + self.scale * Vec2::from_angle(self.angle).rotate(p - self.from)
    }
}

/// Where the 22 points should be for pupils at `pupils`: the layout's front view mapped
/// by the similarity that puts its pupils there (the "anthropometric ratios" are those of
/// the layout, the generic one before calibration).
pub fn layout_guess(pupils: [Vec2; 2], layout: &Calibration) -> [Vec2; NUM_POINTS] {
    let lp = |i: usize| Vec2::new(layout.points[i][0], layout.points[i][1]);
    let t = Similarity::between([lp(10), lp(11)], pupils);
    std::array::from_fn(|i| t.apply(lp(i)))
}

/// The bunch of model jets: for each of several training faces, the jets at its 22
/// points, on a face normalised to [`NORM_IPD`].
///
/// It is learned from simulated subjects that no test script uses and kept as a data
/// file (`track/data/model_jets.json`); the sender's `learn-jets` command rebuilds it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelJets {
    /// The normalised face size the jets were taken at.
    pub norm_ipd: f32,
    /// One entry per training face: its 22 jets (pupil entries are kept but unused).
    pub faces: Vec<Vec<Jet>>,
    /// The training faces' mean contour parameters.
    pub contour: ContourParams,
    /// The training faces' mean depth pattern: each point's depth (`z`, away from the
    /// camera) relative to the eye corners' mean, in inter-pupil distances. It stands
    /// in for the subject's unknown depth at calibration (a frontal view shows none).
    pub depth: Option<[f32; NUM_POINTS]>,
    /// The training faces' mean front view, in inter-pupil distances with the pupils at
    /// `(−½, 0)` and `(½, 0)`: the anthropometric ratios the face is located by.
    pub layout: [[f32; 2]; NUM_POINTS],
    /// The mouth corners' jets (right 14, left 18) of the training faces under closed-mouth
    /// expressions (a smile, a pucker, a lip stretch): the expression bunch a corner whose
    /// calibrated (neutral) jet no longer describes it is looked for with along the lips
    /// ([`FeatureTracks::measure`]). Empty in a file learned without them.
    #[serde(default)]
    pub mouth_corners: Vec<[Jet; 2]>,
}

/// One training face for [`ModelJets::learn`]: a frame, its 22 points, and optionally
/// their 3D neutral front view (`x` right, `y` down, `z` away from the camera) from
/// which the depth pattern is learned.
pub type TrainingFace<'a> = (
    &'a GrayFrame,
    [[f32; 2]; NUM_POINTS],
    Option<[[f32; 3]; NUM_POINTS]>,
);

impl ModelJets {
    /// Learn the bunch from frames with known points (the sender passes simulated
    /// frames and their truth; the tracker itself never sees truth while tracking).
    ///
    /// # Errors
    /// [`TrackError::FrameSize`] for a frame that cannot be split into fields.
    pub fn learn<'a>(samples: impl IntoIterator<Item = TrainingFace<'a>>) -> Result<ModelJets, TrackError> {
        let mut fields = Fields::default();
        let mut pyr = Pyramid::default();
        let mut faces = Vec::new();
        let mut params = Vec::new();
        let mut depths = Vec::new();
        let mut layouts: Vec<[Vec2; NUM_POINTS]> = Vec::new();
        for (frame, pts, front) in samples {
            if let Some(f) = front {
                let zc = (f[6][2] + f[7][2] + f[8][2] + f[9][2]) / 4.0;
                let ipd = glam::Vec3::from(f[10])
                    .distance(glam::Vec3::from(f[11]))
                    .max(1e-3);
                depths.push(f.map(|p| (p[2] - zc) / ipd));
            }
            fields.split(frame)?;
            pyr.build(&fields);
            let ipd = Vec2::from(pts[10]).distance(Vec2::from(pts[11]));
            let bank = Bank::for_ipd(ipd);
            faces.push(
                pts.iter()
                    .map(|&p| jet::compute(&pyr, &bank, Vec2::from(p)))
                    .collect(),
            );
            params.push(ContourParams::of(&pts.map(Vec2::from)));
            let canon = Similarity::between(
                [Vec2::from(pts[10]), Vec2::from(pts[11])],
                [Vec2::new(-0.5, 0.0), Vec2::new(0.5, 0.0)],
            );
            layouts.push(pts.map(|p| canon.apply(Vec2::from(p))));
        }
        Ok(ModelJets {
            norm_ipd: NORM_IPD,
            faces,
            contour: ContourParams::mean(&params),
            layout: std::array::from_fn(|i| {
                (layouts.iter().map(|l| l[i]).sum::<Vec2>() / layouts.len().max(1) as f32).to_array()
            }),
            depth: (!depths.is_empty()).then(|| {
                std::array::from_fn(|i| depths.iter().map(|d| d[i]).sum::<f32>() / depths.len() as f32)
            }),
            mouth_corners: Vec::new(),
        })
    }

    /// Learn the expression bunch of the mouth corners ([`ModelJets::mouth_corners`]) from
    /// training frames under expressions with their true points.
    ///
    /// # Errors
    /// [`TrackError::FrameSize`] for a frame that cannot be split into fields.
    pub fn learn_mouth_corners<'a>(
        &mut self,
        samples: impl IntoIterator<Item = (&'a GrayFrame, [[f32; 2]; NUM_POINTS])>,
    ) -> Result<(), TrackError> {
        let mut fields = Fields::default();
        let mut pyr = Pyramid::default();
        for (frame, pts) in samples {
            fields.split(frame)?;
            pyr.build(&fields);
            let bank = Bank::for_ipd(Vec2::from(pts[10]).distance(Vec2::from(pts[11])));
            self.mouth_corners
                .push([14, 18].map(|i| jet::compute(&pyr, &bank, Vec2::from(pts[i]))));
        }
        Ok(())
    }

    /// The learned front view as a layout for [`layout_guess`] (depth from the learned
    /// pattern, or zero).
    pub fn mean_layout(&self) -> Calibration {
        let z = self.depth.unwrap_or([0.0; NUM_POINTS]);
        Calibration::new(
            0,
            std::array::from_fn(|i| [self.layout[i][0], self.layout[i][1], z[i]]),
        )
    }

    /// The bunch shipped with the tracker (`track/data/model_jets.json`, learned from
    /// simulated training subjects by `facecast-sender learn-jets`).
    ///
    /// # Errors
    /// [`TrackError::ModelJets`] if the embedded file is not a valid bunch.
    pub fn builtin() -> Result<ModelJets, TrackError> {
        ModelJets::from_json(include_str!("../data/model_jets.json"))
    }

    /// Parse the JSON data file.
    ///
    /// # Errors
    /// [`TrackError::ModelJets`] when it is not a bunch of 22-point jets for this bank.
    pub fn from_json(text: &str) -> Result<ModelJets, TrackError> {
        let m: ModelJets = serde_json::from_str(text).map_err(|e| TrackError::ModelJets(e.to_string()))?;
        if (m.norm_ipd - NORM_IPD).abs() > 1e-3 {
            return Err(TrackError::ModelJets(format!(
                "learned at normalised IPD {} but this tracker uses {NORM_IPD}",
                m.norm_ipd
            )));
        }
        if m.faces.is_empty() || m.faces.iter().any(|f| f.len() != NUM_POINTS) {
            return Err(TrackError::ModelJets("every face needs 22 jets".into()));
        }
        Ok(m)
    }

    /// The mouth corners' bunch for [`FeatureTracks::corner_bunch`]: each training face's
    /// neutral corner jets and its expressive ones ([`ModelJets::mouth_corners`]).
    pub fn corner_bunch(&self) -> std::sync::Arc<[Vec<Jet>; 2]> {
        std::sync::Arc::new([0, 1].map(|side| {
            let i = [14, 18][side];
            self.faces
                .iter()
                .map(|f| f[i])
                .chain(self.mouth_corners.iter().map(|c| c[side]))
                .collect()
        }))
    }

    /// The JSON data file.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("jets serialise")
    }
}

/// Find each jet point near its guess by similarity against the bunch: from a few
/// starts around the guess, every model jet is located by phase displacement, and the
/// best-matching result wins (Wiskott's bunch graph search, one node at a time). Points
/// are limited to `reach` pixels from their guess. The mid-lip points then take their
/// place across the lip from its outline in this image ([`lip_edge`]), and an upper one
/// far off the lips' proportions goes onto them ([`upper_lip_by_proportion`]).
pub fn detect(
    pyr: &Pyramid,
    bank: &Bank,
    guess: &[Vec2; NUM_POINTS],
    model: &ModelJets,
    reach: f32,
) -> ([Vec2; NUM_POINTS], [f32; NUM_POINTS]) {
    let mut out = *guess;
    let mut sims = [1.0; NUM_POINTS];
    let step = reach / 2.0;
    // End points and fixed spots first, then the contour points between them.
    let order = (0..NUM_POINTS)
        .filter(|&i| is_jet_point(i) && contour_index(i).is_none())
        .chain(CONTOUR.iter().map(|&(c, _, _)| c));
    for i in order {
        let mut best = (f32::MIN, guess[i]);
        match contour_index(i) {
            None => {
                let mut found: Vec<(f32, Vec2)> = Vec::with_capacity(9 * model.faces.len());
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let start = guess[i] + step * Vec2::new(dx as f32, dy as f32);
                        for face in &model.faces {
                            let (p, s) = jet::locate_phase(pyr, bank, &face[i], start, None);
                            let score = s - prior(p.distance(guess[i]), reach);
                            if p.distance(guess[i]) <= reach {
                                found.push((score, p));
                                if score > best.0 {
                                    best = (score, p);
                                }
                            }
                        }
                    }
                }
                // The bunch's consensus: every match scoring nearly as well as the best,
                // averaged. One training face's idea of where a corner is differs from
                // another's by a pixel or two; their mean is nearer the truth.
                let near: Vec<Vec2> = found
                    .iter()
                    .filter(|(sc, _)| *sc >= best.0 - DETECT_CONSENSUS)
                    .map(|&(_, p)| p)
                    .collect();
                if !near.is_empty() {
                    best.1 = near.iter().sum::<Vec2>() / near.len() as f32;
                }
            }
            Some(k) => {
                let (on, n) = model.contour.start(k, &out, guess[i]);
                for off in [-1.0f32, 0.0, 1.0] {
                    let start = on + off * step * n;
                    for face in &model.faces {
                        let (p, s) = jet::locate_phase(pyr, bank, &face[i], start, Some(n));
                        let score = s - prior(p.distance(on), reach);
                        if p.distance(on) <= reach && score > best.0 {
                            best = (score, p);
                        }
                    }
                }
            }
        }
        if let (Some(k), true) = (contour_index(i), best.0 > f32::MIN)
            && LIP_POINTS.contains(&i)
        {
            let (_, n) = model.contour.start(k, &out, best.1);
            let range = LIP_EDGE_REACH * guess[10].distance(guess[11]);
            if let Some(p) = lip_edge(&pyr.levels[0], best.1, n, range) {
                best.1 = p;
            }
        }
        if best.0 > f32::MIN {
            out[i] = best.1;
            sims[i] = best.0 + prior(best.1.distance(guess[i]), reach);
        } else {
            sims[i] = 0.0;
        }
    }
    // The lips' proportions are taken from the corners' line where the dark line between
    // the lips runs (the jets' corners can sit 2–3 px off it), wherever the line is seen.
    let ipd = guess[10].distance(guess[11]);
    let ends = lip_line_ends(pyr, &out, ipd);
    for (k_up, k_low) in [(2usize, 7usize), (3, 6), (4, 5)] {
        if let Some(p) = upper_lip_by_proportion(&ends, &model.contour, &model.layout, k_up, k_low, ipd) {
            out[CONTOUR[k_up].0] = p;
        }
    }
    if let Some(p) = upper_lip_middle_by_sides(&ends, &model.contour, &model.layout, ipd) {
        out[16] = p;
    }
    (out, sims)
}

/// The upper lip's middle (point 16) placed across the mouth from its two sides (points
/// 15 and 17) when the detection put it far from them: the sides' mean offset from the
/// corners' line times the ratio of the middle's offset to the sides' mean in the bunch's
/// mean layout (`layout`, the training faces'). Only when the middle is off that by more
/// than [`LIP_MIDDLE_GATE`]; `None` otherwise, and for a bunch without a layout (the
/// subject's own jets at re-acquisition).
///
/// Why: the upper lip's outline dips at its middle (the philtrum meets the lip between
/// the two peaks of the bow), and [`lip_edge`] takes the knee of the profile where its
/// slope starts to ease, on the dark field's rows (2 px apart): on 9 of the 10 training
/// subjects the detected middle sits above the truth (by up to 0.034 ipd), where its sides
/// scatter either way, and on the shipped `default` subject it sits 2.6 px high (the
/// proportion's 2.3 px from it is under [`LIP_PROPORTION_GATE`]) while its sides are
/// within 0.5 px (`dump_errors` of `sender/tests/accuracy.rs`, the first frames). The
/// sides' mean halves their scatter; two sides that disagree (one found on the line
/// between the lips: the real face of `sender/tests/real_face.rs`) put nothing.
pub fn upper_lip_middle_by_sides(
    points: &[Vec2; NUM_POINTS],
    contour: &ContourParams,
    layout: &[[f32; 2]; NUM_POINTS],
    ipd: f32,
) -> Option<Vec2> {
    let lay: [Vec2; NUM_POINTS] = std::array::from_fn(|i| Vec2::from(layout[i]));
    let sides = |p: &[Vec2; NUM_POINTS]| (lip_offset(p, contour, 2).0 + lip_offset(p, contour, 4).0) / 2.0;
    let lay_sides = sides(&lay);
    let (lay_mid, _, _) = lip_offset(&lay, contour, 3);
    if !(lay_sides < -0.01 && lay_mid < -0.01) || !ipd.is_finite() || ipd <= 0.0 {
        return None;
    }
    let (mid, on, n) = lip_offset(points, contour, 3);
    let want = sides(points) * lay_mid / lay_sides;
    // Two sides that disagree (one on the line between the lips, say) put nothing.
    let spread = (lip_offset(points, contour, 2).0 - lip_offset(points, contour, 4).0).abs();
    if !(want < 0.0) || spread > LIP_MIDDLE_GATE * ipd {
        return None;
    }
    ((mid - want).abs() > LIP_MIDDLE_GATE * ipd).then(|| on + want * n)
}

/// How far (inter-pupil distances) the upper lip's middle may be from where its sides put
/// it before [`upper_lip_middle_by_sides`] moves it there, and how far apart the two
/// sides' offsets may be for it to trust them: more than twice the sides' worst error on
/// the training subjects when they are taken from the detection and agree that well
/// (0.0092 ipd, sd 0.006; seed 1010, whose sides were found 0.035 high and 3.4 px apart,
/// is refused: `cargo test --release -p facecast-sender --test lip_proportion --
/// --ignored --nocapture`, "by its sides"). Nearer, the two agree within their errors and
/// the detected middle stands.
pub const LIP_MIDDLE_GATE: f32 = 0.02;

/// Offset (along the unit normal `n`, positive down the face) of contour point `k` from
/// its foot on the mouth corners' line in `points`, with that normal.
fn lip_offset(points: &[Vec2; NUM_POINTS], contour: &ContourParams, k: usize) -> (f32, Vec2, Vec2) {
    let (c, a, b) = CONTOUR[k];
    let ab = points[b] - points[a];
    let n = (ab / ab.length().max(1e-6)).perp();
    let on = points[a] + contour.0[k] * ab;
    ((points[c] - on).dot(n), on, n)
}

/// `points` with both mouth corners moved across the mouth onto the dark line between the
/// lips wherever [`lip_line_offset`] sees it (within its reach), however near: the line
/// the lips' proportion ([`upper_lip_by_proportion`]) measures from. The corners
/// themselves are not moved here (that is [`lip_line_corner`]'s, gated, at calibration).
///
/// Why: on the training subjects the line runs through the true corners to 0.3 px (spread
/// 0.5 px, `sender/tests/lip_line.rs`), where the jets' corners stray 1–2 px across; the
/// proportion carries that error into the upper lip, 1.6-fold (the upper lip's offset
/// from the line is 0.6 of the lower lip's). On `fast_motion` the left corner was found
/// 1.9 px low and the line 0.6 px low, under [`LIP_LINE_GATE`] from the corner, so the
/// gated corner stayed and the upper lip's middle was put 2.3 px low for good.
pub fn lip_line_ends(pyr: &Pyramid, points: &[Vec2; NUM_POINTS], ipd: f32) -> [Vec2; NUM_POINTS] {
    let mut ends = *points;
    for (c, other) in [(14, 18), (18, 14)] {
        let u = (points[other] - points[c]).normalize_or_zero();
        let n = {
            let p = u.perp();
            if p.y >= 0.0 { p } else { -p }
        };
        if let Some(d) =
            lip_line_offset(pyr, points[c], points[other], ipd).filter(|d| d.abs() < LIP_LINE_REACH * ipd)
        {
            ends[c] = points[c] + d * n;
        }
    }
    ends
}

/// An upper mid-lip point (`k_up`, a [`CONTOUR`] index) placed across the mouth by the
/// lips' proportions when the bunch put it far from them: the lower lip across from it
/// (`k_low`), measured from the corners' line, divided by the ratio of the two lips'
/// thicknesses in the bunch's mean layout (`layout`, the training faces'). Only when
/// the lower lip's own thickness is one a face has ([`LIP_LOWER_RANGE`] of the mean
/// layout's) and the upper point is off the proportion by more than
/// [`LIP_PROPORTION_GATE`]; `None` otherwise (the bunch's point stands).
///
/// Why: on a subject whose lips are nearly as bright as the skin (the shipped
/// `fast_motion` subject: lip albedo 0.48 against skin 0.54) and thin, the upper lip's
/// outline barely shows, and the bunch match and [`lip_edge`] stay where the shading
/// under the nose flattens, 5.5–6.4 px above the outline, which the calibration keeps
/// for good (docs/tracker.md, "The upper lip by the lips' proportion"); the lower lip, against the chin's shading, is found within 1–2 px.
/// On the training subjects the true lower lip and corners put the true upper lip by the
/// mean layout's ratio to within 0.003 inter-pupil distances (sd; 0.3 px), where the
/// bunch's detection scatters 0.011 and strays up to 0.035 (`cargo test --release -p
/// facecast-sender --test lip_proportion -- --ignored --nocapture`).
pub fn upper_lip_by_proportion(
    points: &[Vec2; NUM_POINTS],
    contour: &ContourParams,
    layout: &[[f32; 2]; NUM_POINTS],
    k_up: usize,
    k_low: usize,
    ipd: f32,
) -> Option<Vec2> {
    let lay: [Vec2; NUM_POINTS] = std::array::from_fn(|i| Vec2::from(layout[i]));
    let (lay_up, _, _) = lip_offset(&lay, contour, k_up);
    let (lay_low, _, _) = lip_offset(&lay, contour, k_low);
    // A layout without lips (the subject's own jets at re-acquisition carry none).
    if !(lay_up < -0.01 && lay_low > 0.01) || !ipd.is_finite() || ipd <= 0.0 {
        return None;
    }
    let (up, on, n) = lip_offset(points, contour, k_up);
    let (low, _, _) = lip_offset(points, contour, k_low);
    let rel = low / ipd / lay_low;
    if !(LIP_LOWER_RANGE.0..=LIP_LOWER_RANGE.1).contains(&rel) {
        return None;
    }
    let want = low * lay_up / lay_low;
    ((up - want).abs() > LIP_PROPORTION_GATE * ipd).then(|| on + want * n)
}

/// The range of a lower lip's thickness (its offset from the corners' line) relative to
/// the bunch's mean layout's within which [`upper_lip_by_proportion`] trusts it: the
/// training subjects span 0.66–1.25 of the mean (the `lip_proportion` diagnostic); a
/// lower lip found outside (on the slit, or on the chin's shading) says nothing about
/// the upper one.
pub const LIP_LOWER_RANGE: (f32, f32) = (0.6, 1.4);

/// How far (inter-pupil distances) an upper mid-lip point may be from where the lips'
/// proportions put it before [`upper_lip_by_proportion`] moves it there: more than twice
/// the proportion's worst error on the training subjects when it is taken, as in
/// [`detect`], from the detected corners moved onto the lips' line
/// ([`lip_line_ends`]) and the detected lower lip (0.013; sd 0.007, where the bunch's own
/// upper lip scatters 0.011: `cargo test --release -p facecast-sender --test
/// lip_proportion -- --ignored --nocapture`). Nearer, the two agree within their errors
/// and the bunch's point stands. It was 0.05 while the proportion was taken from the
/// jets' corners, which carried their 1–2 px across into it: at 0.03 then `gaze`'s right
/// upper lip, right where the bunch put it, went 3.5 px down after its corners, found
/// 1.8 px low (contour 1.01 → 1.31 px in the survey); from the lips' line it stays.
pub const LIP_PROPORTION_GATE: f32 = 0.03;

/// The mid-lip points, whose place across the lip is taken from the lip's own edge
/// after the bunch match ([`lip_edge`]).
const LIP_POINTS: [usize; 6] = [15, 16, 17, 19, 20, 21];

/// How far across the lip (in inter-pupil distances) its edge is looked for from the
/// bunch's match.
const LIP_EDGE_REACH: f32 = 0.03;

/// The smallest bend of the profile across the lip (grey levels, second difference over
/// [`LIP_EDGE_SPAN`]) that counts as the lip's edge; below it the bunch's match stands.
const LIP_EDGE_MIN_BEND: f32 = 2.0;

/// Half the span of the second difference across the lip, frame pixels: the shading from
/// skin into lip is several pixels wide.
const LIP_EDGE_SPAN: f32 = 1.5;

/// Where the lip's edge is across it near `p`: where the dark field's profile along the
/// unit normal `n` bends most strongly upwards (its largest second difference) within
/// `range` frame pixels, to a fraction of a pixel. `None` without a clear one (a flat
/// profile, or the largest bend at the range's end).
///
/// Why: the bunch match is where other faces' lip patches fit best, and lips differ in
/// thickness, so on the shipped scripts the upper lip came out up to 2.6 px off (the
/// same in every frame afterwards, since the calibration keeps it). Across a lip the
/// skin's shading ramps down into the lip, which is flat, and back up past the lower
/// lip: the lip's outline is where a ramp meets the flat lip, a knee of the profile
/// that is the subject's own (measured with the dump_errors CSV of
/// `sender/tests/accuracy.rs` and profiles across the true points). The profile is
/// averaged over 9 px along the lip against noise.
fn lip_edge(level: &crate::fields::Level, p: Vec2, n: Vec2, range: f32) -> Option<Vec2> {
    let sample = |q: Vec2| crate::mouth::sample(level, q);
    let u = n.perp();
    let profile = |t: f32| -> f32 { (-4..=4).map(|a| sample(p + t * n + a as f32 * u)).sum::<f32>() / 9.0 };
    const STEP: f32 = 0.5;
    let steps = (range / STEP).ceil() as i32;
    let bend = |t: f32| profile(t + LIP_EDGE_SPAN) - 2.0 * profile(t) + profile(t - LIP_EDGE_SPAN);
    let g: Vec<f32> = (-steps..=steps).map(|k| bend(k as f32 * STEP)).collect();
    let (kbest, &gbest) = g.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    if gbest < LIP_EDGE_MIN_BEND || kbest == 0 || kbest == g.len() - 1 {
        return None;
    }
    // A parabola through the peak and its neighbours.
    let (a, b, c) = (g[kbest - 1], gbest, g[kbest + 1]);
    let den = a - 2.0 * b + c;
    let frac = if den < 0.0 {
        (0.5 * (a - c) / den).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    let t = ((kbest as i32 - steps) as f32 + frac) * STEP;
    Some(p + t * n)
}

/// How far (inter-pupil distances) along the lips from the measured corner a corner's
/// bunch search looks.
const CORNER_BUNCH_REACH: f32 = 0.1;

/// How far along the lips (`dir`, a unit vector, outward from `from`) the face is still
/// lit as a face, frame pixels, within `max_len`: the first place beyond half the way
/// where the dark field beside the lips' line ([`FACE_EDGE_SIDE`] above and below it, the
/// brighter of the two: the line itself and the slit's dots are dark) falls below
/// [`FACE_EDGE_FRACTION`] of its median over the inner half (the lips and the skin round
/// them). Under the on-axis light a surface's brightness goes with the cosine of its turn
/// from the camera, so past that place the cheek is turned steeply away towards the face's
/// outline, or the background has begun. `None` when no such place lies within reach.
pub fn face_edge_along(
    level: &crate::fields::Level,
    from: Vec2,
    dir: Vec2,
    max_len: f32,
    ipd: f32,
) -> Option<f32> {
    let n = dir.perp();
    let side = FACE_EDGE_SIDE * ipd;
    let steps = (max_len / 0.5).ceil().max(2.0) as usize;
    let v: Vec<f32> = (0..=steps)
        .map(|k| {
            let p = from + (0.5 * k as f32) * dir;
            crate::mouth::sample(level, p + side * n).max(crate::mouth::sample(level, p - side * n))
        })
        .collect();
    let half = (steps / 2).max(1);
    let mut inner: Vec<f32> = v[..half].to_vec();
    inner.sort_by(f32::total_cmp);
    let skin = inner[inner.len() / 2];
    if skin <= 0.0 {
        return None;
    }
    let off = (half..v.len()).find(|&k| v[k] < FACE_EDGE_FRACTION * skin)?;
    Some(0.5 * off as f32)
}

/// How far above and below the lips' line (inter-pupil distances) [`face_edge_along`]
/// reads the face: beside the line, on the lips and the skin round them.
const FACE_EDGE_SIDE: f32 = 0.04;

/// The fraction of the lips' skin level below which [`face_edge_along`] is off the lit
/// face. With the lips' skin turned 30° (cos 0.87), 0.4 is a surface turned about 70° from
/// the camera, well beyond a mouth corner's own turn (22.5° in the learned depth pattern,
/// `surface`) plus the head's. On `head_motion` any level from 0.3 to 0.45 gives about the
/// same (docs/tracker.md, "The far mouth corner at the face's outline"); at 0.5 it reaches
/// into the shading of a corner at 18–21° of yaw.
const FACE_EDGE_FRACTION: f32 = 0.4;

/// How many of the bunch's best-scoring jets a corner's search locates by phase. Of the
/// 80, 19 on average score within the consensus's window (counted over the survey with a
/// temporary print), and locating them was three quarters of the search's cost (`perf
/// record --call-graph dwarf` on `facecast bench`). With the best 8, and the sampled jets sharing their dot products
/// ([`jet::compute_many`]), `facecast bench` tracks a frame in 1.09 ms instead of 1.35;
/// `default`'s contour 1.73 → 1.76 px and its expression frames 2.21 → 2.28 px in the
/// survey with the camera known.
const CORNER_BUNCH_REFINED: usize = 8;

/// A mouth corner looked for along the lips (the unit vector `along`) from `at` with a
/// bunch of corner jets (the training faces' neutral and expressive ones): the image's
/// jets are taken at 1 px steps along the lips within [`CORNER_BUNCH_REACH`] (across, the
/// measurement stands), each bunch jet's best place among them is refined by a parabola
/// through its neighbours' scores (phase similarity less the detection's prior), the jets
/// scoring within twice [`DETECT_CONSENSUS`] of the best (at most [`CORNER_BUNCH_REFINED`]) are located by phase displacement
/// from there, along the lips only, and the places of those within [`DETECT_CONSENSUS`] of
/// the best are averaged, as in [`detect`]. (Locating every bunch jet from three starts
/// found the same places, `default`'s corners within 0.05 px, at about ten times the cost;
/// the sampled places alone were 0.2–0.6 px worse.)
/// Returns the consensus and the best score, or `None` for an empty bunch.
pub fn corner_by_bunch(
    pyr: &Pyramid,
    bank: &Bank,
    bunch: &[Jet],
    at: Vec2,
    along: Vec2,
    ipd: f32,
) -> Option<(Vec2, f32)> {
    let reach = CORNER_BUNCH_REACH * ipd;
    let n = reach.floor().max(1.0) as i32;
    let places: Vec<Vec2> = (-n..=n).map(|t| at + t as f32 * along).collect();
    let samples = jet::compute_many(pyr, bank, &places);
    let mut found: Vec<(f32, Vec2)> = Vec::with_capacity(bunch.len());
    for j in bunch {
        let score: Vec<f32> = samples
            .iter()
            .zip(-n..=n)
            .map(|(s, t)| j.phase_similarity(s) - prior(t.abs() as f32, reach))
            .collect();
        let (k, &best) = score
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .expect("samples along the lips");
        let frac = if k > 0 && k + 1 < score.len() {
            let (l, r) = (score[k - 1], score[k + 1]);
            let den = l - 2.0 * best + r;
            if den < -1e-6 {
                (0.5 * (l - r) / den).clamp(-0.5, 0.5)
            } else {
                0.0
            }
        } else {
            0.0
        };
        found.push((best, at + ((k as i32 - n) as f32 + frac) * along));
    }
    // The sampled phase similarity is coarse (its finest band turns over 4 px); the jets
    // near the best are located by phase displacement from their sampled place.
    // At most the best `CORNER_BUNCH_REFINED` of them: locating is most of the search's
    // cost, and the consensus comes from the best few.
    let coarse = found.iter().map(|f| f.0).fold(f32::MIN, f32::max);
    let mut order: Vec<usize> = (0..found.len())
        .filter(|&k| found[k].0 >= coarse - 2.0 * DETECT_CONSENSUS)
        .collect();
    order.sort_by(|&a, &b| found[b].0.total_cmp(&found[a].0));
    order.truncate(CORNER_BUNCH_REFINED);
    let found: Vec<(f32, Vec2)> = order
        .iter()
        .map(|&k| (&bunch[k], &found[k]))
        .filter_map(|(j, f)| {
            let (p, s) = jet::locate_phase(pyr, bank, j, f.1, Some(along));
            let d = p.distance(at);
            (d <= reach).then(|| (s - prior(d, reach), p))
        })
        .collect();
    let best = found.iter().map(|f| f.0).fold(f32::MIN, f32::max);
    let near: Vec<Vec2> = found
        .iter()
        .filter(|(sc, _)| *sc >= best - DETECT_CONSENSUS)
        .map(|&(_, p)| p)
        .collect();
    (!near.is_empty()).then(|| (near.iter().sum::<Vec2>() / near.len() as f32, best))
}

/// How far below the best match's score a match still joins the detection's consensus.
const DETECT_CONSENSUS: f32 = 0.03;

/// The detection's geometric prior: a match far from where the face's proportions put
/// the point must be that much more similar to win (the elastic term of a bunch graph).
fn prior(distance: f32, reach: f32) -> f32 {
    0.3 * (distance / reach.max(1e-3)).powi(2)
}

/// Noise models of the feature filters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeatureConfig {
    /// The points' own (non-rigid) motion model.
    pub kalman: KalmanConfig,
    /// Below this similarity to the calibrated jet, the frame-to-frame measurement
    /// stands alone.
    pub min_ref_similarity: f32,
    /// How far (in inter-pupil distances) the calibrated jet may move the frame-to-frame
    /// measurement; further means it matched something else (the head turned).
    pub anchor_reach: f32,
    /// Below this similarity to its calibrated jet, a point is also searched for from
    /// the neutral model's position.
    pub recover_below: f32,
    /// The same for the mouth points, which slide most: at 1.0 they are always looked
    /// for from the neutral model as well, and the better match to the calibrated jet
    /// (by [`FeatureConfig::mouth_recover_margin`]) wins, so that a mouth that slid along the
    /// lips comes back when the face does.
    pub mouth_recover_below: f32,
    /// The mouth points' own acceleration noise, px/s²: lower than the others', because
    /// along the lips a jet's measurement slides (the aperture problem) and a lively
    /// velocity would carry the slide on from frame to frame (1000 since the mouth is
    /// also looked for from the neutral model every frame, which catches a slide; 300
    /// before).
    pub mouth_accel_std: f32,
    /// How much more similar to its calibrated jet a point found from the neutral
    /// model's position must be than the tracked one to replace it.
    pub recover_margin: f32,
    /// The same for the mouth points, negative: the tracked one stands only when it
    /// matches the calibrated jet clearly better than the one found from the neutral
    /// model. A mouth point's frame-to-frame match slides along the lips (the aperture
    /// problem) and its filter reads the slide as velocity, which carries it on: at ±20°
    /// yaw on `default` a corner crept 2–3 px a frame towards the mouth's middle, up to
    /// 25 px, while the calibrated jet, looked for from the neutral model, matched near
    /// the true corner about as well as at the slid point (within 0.03), so with the
    /// margin of the other points the slide stood until the verification dropped it.
    /// Only for a point further than [`FeatureConfig::mouth_slide`] from its neutral
    /// place; nearer, [`FeatureConfig::recover_margin`] holds.
    pub mouth_recover_margin: f32,
    /// How far (inter-pupil distances) a mouth point may sit from where the neutral model
    /// puts it before a tie with the neutral model's match counts against it: about the
    /// model's own error there (the generic depth pattern's, ~5 px at ±27° yaw on
    /// `head_motion`), within which the neutral model is no better a guess. Also how much
    /// further from its neutral place than its frame-to-frame match a point's recovery
    /// (its calibrated jet located from the neutral place) may land and still count.
    pub mouth_slide: f32,
    /// Whether each point's posed kernels follow its own surface's turn
    /// ([`crate::surface`]) rather than the face's plane alone ([`Bank::posed`]).
    pub surface_turns: bool,
}

impl Default for FeatureConfig {
    fn default() -> Self {
        FeatureConfig {
            kalman: KalmanConfig {
                accel_std: 3000.0,
                meas_std: 0.5,
            },
            min_ref_similarity: 0.75,
            anchor_reach: 0.03,
            recover_below: 0.9,
            mouth_recover_below: 1.0,
            mouth_accel_std: 1000.0,
            recover_margin: 0.03,
            mouth_recover_margin: -0.02,
            mouth_slide: 0.05,
            surface_turns: true,
        }
    }
}

/// One measurement of a feature point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measured {
    /// Where the jet matched.
    pub pos: Vec2,
    /// Amplitude similarity of the jet there to its reference.
    pub similarity: f32,
}

/// The evolving state of the jet-tracked points.
#[derive(Clone, Debug)]
pub struct FeatureTracks {
    /// One filter per point (pupil entries unused).
    pub filters: [Kalman; NUM_POINTS],
    /// The calibrated (or first-detected) jet of each point: drift-free reference.
    pub reference: [Jet; NUM_POINTS],
    /// The jet at each point's estimate in the last frame.
    pub last: [Jet; NUM_POINTS],
    /// Where the contour points sit along their edges.
    pub contour: ContourParams,
    /// Whether the brows' outer ends take their place along the brow from the face
    /// model ([`BROW_ENDS`]): only once the model is the subject's own calibration.
    pub brow_ends_from_model: bool,
    /// Each brow's band beside its inner end ([`brow_inner_band`]: the end's offset
    /// across the brow from the band's middle, and the band's thickness), right and left
    /// brow: measured at calibration and kept while tracked (`None` before, or where the
    /// band did not show).
    pub brow_band: [Option<BrowBand>; 2],
    /// Each mid-lip point's thickness: its offset across the mouth from its lip's inner
    /// edge (the slit's, [`crate::mouth`]; on the neutral face, the corners' line), in
    /// inter-pupil distances, by [`CONTOUR`] index (`None` for the brows): measured on
    /// the subject when the tracks start and again at calibration.
    pub lips: [Option<f32>; 8],
    /// The mouth corners' bunch (right, left): the training faces' neutral and
    /// expressive corner jets ([`ModelJets::corner_bunch`]); empty, none is used.
    pub corner_bunch: std::sync::Arc<[Vec<Jet>; 2]>,
    /// The dark line between the lips beside each calibrated mouth corner (right, left;
    /// [`lip_line`] at the calibrated corners, offset and width in inter-pupil
    /// distances): a closed corner keeps that offset from the line while tracked (see
    /// [`FeatureTracks::measure`]). `None` before calibration, or where no line was
    /// seen then.
    pub lip_line: [Option<LipLine>; 2],
}

/// Where the slit is looked for across the mouth, and how wide the lips' tissue is, in
/// inter-pupil distances; how dark it must be, in grey levels.
const SLIT_REACH: f32 = 0.35;
const SLIT_TISSUE: f32 = 0.12;
const SLIT_MIN_CONTRAST: f32 = 10.0;
/// A slit this much darker than the lips (grey levels, and as a fraction of the lips'
/// brightness) is an open mouth, whose edges are sharp; below, a closed mouth's line
/// and the lips' shading blur into one shallow band whose edges wander, and the jets
/// measure the lips instead.
const SLIT_OPEN_CONTRAST: f32 = 30.0;
const SLIT_OPEN_RELATIVE: f32 = 0.66;
/// An open mouth's slit is at least this wide (inter-pupil distances; a closed mouth's
/// line, blurred by the field's row pitch, is half of it) and straddles the corners'
/// line within this much (a dark band wholly below it is the lower lip's shading).
const SLIT_OPEN_WIDTH: f32 = 0.08;
const SLIT_STRADDLE: f32 = 0.03;
/// Farthest a mid-lip point measured on the slit may be from where the neutral model
/// puts it (at the corners' measured line), inter-pupil distances: a 0.6 jaw opening
/// moves the lower lip by about 0.2. (No bound from its prediction: a lip that lagged
/// an opening must be able to catch up.)
const SLIT_REACH_NEUTRAL: f32 = 0.3;
/// How far from the slit the tissue beside it is looked for when following it to a
/// corner (and twice and three times that), inter-pupil distances.
const SLIT_CORNER_TISSUE: f32 = 0.05;
/// Over how much of the slit (inter-pupil distances) its contrast is remembered when
/// looking for where it falls to half at a corner.
const SLIT_CORNER_WINDOW: f32 = 0.08;
/// A slit's end is taken for a corner only this near (inter-pupil distances) the
/// corner's prediction and its jet's measurement: further, the slit ran into a fold or
/// stopped at a narrowing, and the jet's measurement stands.
const SLIT_CORNER_STEP: f32 = 0.1;
/// Farthest inside its jet's measurement (along the lips, inter-pupil distances) a
/// slit's end is taken for a corner. A mouth opens in its middle first: a slightly open
/// one's corners stay closed, and its opening ends inside them (`default`, frames
/// 190–215, a 0.1–0.4 jaw opening at 20° of yaw: the far corner put 6–9 px inward, and
/// the upper lip with it). What the slit corrects is a smile's corner, whose neutral jet
/// stays behind, inward; so the end may move a corner outward, and inward only by
/// about the jets' own noise.
const SLIT_CORNER_INWARD: f32 = 0.03;
/// How far beyond its calibrated thickness below the opening's edge (inter-pupil
/// distances) an open lower lip's outline is looked for as the shading's valley, and how
/// much darker than the lip and the chin either side (grey levels) the valley must be.
const SLIT_VALLEY_REACH: f32 = 0.05;
const SLIT_VALLEY_DEPTH: f32 = 4.0;
/// How far (inter-pupil distances) the valley may lie from the calibrated thickness's
/// place before it is taken: the dark field's rows are 2 px apart and the valley's
/// minimum falls on one, so nearer than about 1.7 px at a 110 px IPD the two agree
/// within the valley's own error (taken always, `expressions`' lower lip at its jaw
/// openings went 0.2–0.5 px further off: contour 0.99 → 1.00; at 0.01 the same, at
/// 0.015 and 0.02 back to 0.99 with `default`'s gain within 0.01).
const SLIT_VALLEY_GATE: f32 = 0.015;
/// Farthest a mouth point's jet measurement may be from its neutral place before it is
/// taken for lost (see [`FeatureTracks::measure`]), inter-pupil distances.
const MOUTH_REACH: f32 = 0.3;
/// The upper to lower lip distance (inter-pupil distances) within which the slit is
/// looked for between them: about 0.22 closed, 0.37 at a 0.6 jaw opening.
const SLIT_SPAN: (f32, f32) = (0.08, 0.5);

/// Whether a slit is an open mouth's (see [`SLIT_OPEN_CONTRAST`] and the following).
fn is_open(s: &crate::mouth::Slit, ipd: f32) -> bool {
    s.contrast >= SLIT_OPEN_CONTRAST.max(SLIT_OPEN_RELATIVE * s.tissue)
        && s.bottom - s.top >= SLIT_OPEN_WIDTH * ipd
        && s.top <= SLIT_STRADDLE * ipd
        && s.bottom >= -SLIT_STRADDLE * ipd
}

/// The lower-lip point across the mouth from each upper-lip point, by [`CONTOUR`] index
/// (15 ↔ 21, 16 ↔ 20, 17 ↔ 19), and the reverse.
fn lip_pair(k: usize) -> usize {
    match k {
        2 => 7,
        3 => 6,
        4 => 5,
        5 => 4,
        6 => 3,
        7 => 2,
        _ => k,
    }
}

/// The slit across mid-lip point `k` (a [`CONTOUR`] index ≥ 2), at its place along the
/// corners' line in `ends`, looked for between where `lips` puts the upper and lower
/// lip there; with the line's foot point and unit normal.
fn slit_at(
    pyr: &Pyramid,
    contour: &ContourParams,
    k: usize,
    ends: &[Vec2; NUM_POINTS],
    lips: &[Vec2; NUM_POINTS],
    ipd: f32,
) -> (Option<crate::mouth::Slit>, Vec2, Vec2) {
    let (c, a, b) = CONTOUR[k];
    let ab = ends[b] - ends[a];
    let u = ab / ab.length().max(1e-6);
    let n = u.perp();
    let on = ends[a] + contour.0[k] * ab;
    let here = (lips[c] - on).dot(n);
    let there = (lips[CONTOUR[lip_pair(k)].0] - on).dot(n);
    // Lips lost (crossed, or further apart than any jaw opening puts them) give no
    // window: the jets and the neutral model find them again first.
    let span = if k < 5 { there - here } else { here - there };
    if !(SLIT_SPAN.0 * ipd..=SLIT_SPAN.1 * ipd).contains(&span) {
        return (None, on, n);
    }
    let slit = crate::mouth::measure(
        &pyr.levels[0],
        on,
        n,
        u,
        // Between the lips, nearer the upper's outer contour (the upper lip is the
        // thinner): the chin's and the philtrum's shading, beyond them, can be darker
        // than a closed mouth's line.
        (here + 0.2 * (there - here), here + 0.7 * (there - here)),
        SLIT_REACH * ipd,
        SLIT_TISSUE * ipd,
        2.0,
        SLIT_MIN_CONTRAST,
    );
    (slit, on, n)
}

impl FeatureTracks {
    /// Start tracks at detected points, whose jets become the references.
    pub fn start(
        pyr: &Pyramid,
        bank: &Bank,
        points: &[Vec2; NUM_POINTS],
        contour: ContourParams,
        cfg: &FeatureConfig,
    ) -> FeatureTracks {
        let reference = std::array::from_fn(|i| jet::compute(pyr, bank, points[i]));
        FeatureTracks {
            filters: std::array::from_fn(|i| {
                let k = if i >= 14 {
                    KalmanConfig {
                        accel_std: cfg.mouth_accel_std,
                        ..cfg.kalman
                    }
                } else {
                    cfg.kalman
                };
                Kalman::new(points[i], k)
            }),
            reference,
            last: reference,
            contour,
            brow_ends_from_model: false,
            brow_band: [None; 2],
            lips: [None; 8],
            corner_bunch: Default::default(),
            lip_line: [None; 2],
        }
        .with_lips(points)
    }

    /// [`FeatureTracks::measure_lips`] on tracks being built.
    pub fn with_lips(mut self, points: &[Vec2; NUM_POINTS]) -> FeatureTracks {
        self.measure_lips(points);
        self
    }

    /// Measure the mid-lip points' thickness at `points` (the detected or calibrated
    /// neutral face, [`FeatureTracks::lips`]): a closed mouth's inner lip edges are its
    /// line, which runs through the corners.
    pub fn measure_lips(&mut self, points: &[Vec2; NUM_POINTS]) {
        let ipd = points[10].distance(points[11]).max(1.0);
        for k in 2..CONTOUR.len() {
            let (c, a, b) = CONTOUR[k];
            let ab = points[b] - points[a];
            let n = (ab / ab.length().max(1e-6)).perp();
            let on = points[a] + self.contour.0[k] * ab;
            self.lips[k] = Some((points[c] - on).dot(n) / ipd);
        }
    }

    /// Equation 2 for every point: its own (non-rigid) velocity plus the head motion
    /// `head`, the 2D similarity the pupils show.
    pub fn predict(&mut self, dt: f32, head: &Similarity) {
        let control: [Vec2; NUM_POINTS] =
            std::array::from_fn(|i| head.apply(self.filters[i].pos) - self.filters[i].pos);
        self.predict_with(dt, &control);
    }

    /// Equation 2 with a known displacement per point (the rigid head motion the pose
    /// predicts, which moves the nose more than the eyes when the head turns).
    pub fn predict_with(&mut self, dt: f32, control: &[Vec2; NUM_POINTS]) {
        for (f, c) in self.filters.iter_mut().zip(control) {
            f.predict(dt, *c);
        }
    }

    /// Measure every jet point from its prediction: against the calibrated jet, or the
    /// previous frame's where the calibrated one no longer fits (an expression changed
    /// the patch); contour points only across their edge, from where the measured end
    /// points and their contour parameters put them. Returns the measurements without
    /// folding them in.
    pub fn measure(
        &self,
        pyr: &Pyramid,
        banks: &PointBanks,
        neutral: &[Vec2; NUM_POINTS],
        cfg: &FeatureConfig,
    ) -> [Option<Measured>; NUM_POINTS] {
        let mut out: [Option<Measured>; NUM_POINTS] = [None; NUM_POINTS];
        // Frame to frame first (the last jet looks most like this frame's patch, whatever
        // the pose or expression), then anchored to the calibrated jet where that agrees
        // nearby, so that frame-to-frame drift does not accumulate. A point that matches
        // its calibrated jet poorly is also looked for from where the neutral face model
        // puts it, which recovers a point that slid off its feature.
        let anchor = cfg.anchor_reach * banks.scale() * crate::gabor::NORM_IPD;
        let one_jet = |i: usize, start: Vec2, normal: Option<Vec2>, fallback: Vec2| {
            let bank = banks.bank(i);
            let (q, _) = jet::locate_across(pyr, bank, &self.last[i], start, normal);
            let (p, s) = jet::locate_across(pyr, bank, &self.reference[i], q, normal);
            if s >= cfg.min_ref_similarity && p.distance(q) <= anchor {
                return Measured {
                    pos: p,
                    similarity: s,
                };
            }
            let s_ref = self.reference[i].similarity(&jet::compute(pyr, bank, q));
            // Within the neutral model's own error of its place (the depth pattern's, at a
            // turned head) a mouth point is trusted as any other; beyond it, a point the
            // calibrated jet matches no better than near its neutral place has slid.
            let slid = q.distance(fallback) > cfg.mouth_slide * crate::gabor::NORM_IPD * bank.scale;
            let (recover_below, margin) = if i >= 14 {
                (
                    cfg.mouth_recover_below,
                    if slid {
                        cfg.mouth_recover_margin
                    } else {
                        cfg.recover_margin
                    },
                )
            } else {
                (cfg.recover_below, cfg.recover_margin)
            };
            if s_ref < recover_below {
                let (r, sr) = jet::locate_across(pyr, bank, &self.reference[i], fallback, normal);
                // A recovery brings a point back towards its neutral place: one that lands
                // further from it than the point already was, beyond the neutral model's
                // own error (`mouth_slide`), matched another structure. At −19° yaw the
                // far mouth corner's calibrated jet matches best 16 px outward from its
                // frame-to-frame place, which was right (`head_motion`: the corner then
                // stayed 20–30 px off for 27 frames).
                let nearer = r.distance(fallback)
                    <= q.distance(fallback) + cfg.mouth_slide * crate::gabor::NORM_IPD * bank.scale;
                if sr > s_ref + margin && sr >= cfg.min_ref_similarity && nearer {
                    return Measured {
                        pos: r,
                        similarity: sr,
                    };
                }
            }
            Measured {
                pos: q,
                similarity: s_ref,
            }
        };
        // A mouth point further from its neutral place than any expression moves it
        // has slid onto another feature (the chin's shading, a lip of the wrong side),
        // where it can match its jet well enough never to be recovered by similarity:
        // it is looked for from the neutral model's position instead.
        let reach = MOUTH_REACH * banks.scale() * crate::gabor::NORM_IPD;
        let one = |i: usize, start: Vec2, normal: Option<Vec2>, fallback: Vec2| {
            let m = one_jet(i, start, normal, fallback);
            if i >= 14 && m.pos.distance(fallback) > reach {
                let (pos, similarity) =
                    jet::locate_across(pyr, banks.bank(i), &self.reference[i], fallback, normal);
                return Measured { pos, similarity };
            }
            m
        };
        for i in (0..NUM_POINTS).filter(|&i| is_jet_point(i) && contour_index(i).is_none()) {
            let brow_end = BROW_ENDS
                .iter()
                .find(|&&(o, _)| o == i)
                .filter(|_| self.brow_ends_from_model);
            out[i] = Some(match brow_end {
                // A brow's outer end fades along the brow: its jet slides along it as a
                // lip's does (the aperture problem), so the face model under the current
                // pose says where along the brow it is, and the jet only across.
                Some(&(_, inner)) => {
                    let u = (neutral[i] - neutral[inner]).normalize_or_zero();
                    let n = u.perp();
                    let start = neutral[i] + (self.filters[i].pos - neutral[i]).dot(n) * n;
                    one(i, start, Some(n), neutral[i])
                }
                None => one(i, self.filters[i].pos, None, neutral[i]),
            });
        }
        let predicted = self.positions();
        let ipd = banks.scale() * crate::gabor::NORM_IPD;
        // Where along their end points' line the contour points sit, under the current
        // pose: the lips' middle stands out of the corners' depth (and a brow's middle
        // out of its ends'), so a turned head moves it towards the far end in the image
        // (about 8 px at 20° yaw on `default`). The calibrated model under the pose says
        // by how much; before calibration the frontal parameters stand.
        let contour = if self.brow_ends_from_model {
            ContourParams::of(neutral)
        } else {
            self.contour
        };
        // An open mouth's corners are where its opening ends: a smile moves a corner's
        // patch along the lips, where its neutral jet stays behind (8–10 px on
        // `default`). A closed mouth's line ends in a corner dot and a fainter crease
        // beyond, between which its end wanders, so the jets measure it then.
        let centre_open = self.lips[3].is_some()
            && slit_at(pyr, &contour, 3, &predicted, &predicted, ipd)
                .0
                .is_some_and(|s| is_open(&s, ipd));
        if centre_open {
            let (r, l) = (predicted[14], predicted[18]);
            let u = (l - r).normalize_or_zero();
            let centre = (predicted[16] + predicted[20]) / 2.0;
            for (i, dir) in [(14usize, -u), (18, u)] {
                let half = (predicted[i] - centre).dot(dir).max(0.1 * ipd);
                let end = crate::mouth::slit_end(
                    &pyr.levels[0],
                    centre,
                    dir,
                    (0.6 * half, 1.5 * half),
                    1.0,
                    SLIT_CORNER_TISSUE * ipd,
                    SLIT_CORNER_WINDOW * ipd,
                    SLIT_MIN_CONTRAST,
                )
                .filter(|&p| {
                    p.distance(predicted[i]) <= SLIT_CORNER_STEP * ipd
                        && p.distance(neutral[i]) <= MOUTH_REACH * ipd
                        && out[i].is_some_and(|m| m.pos.distance(p) <= SLIT_CORNER_STEP * ipd)
                        && out[i].is_some_and(|m| (p - m.pos).dot(dir) >= -SLIT_CORNER_INWARD * ipd)
                });
                if let (Some(p), Some(m)) = (end, out[i].as_mut()) {
                    m.pos = p;
                }
            }
        } else {
            // A closed mouth's corner is placed along the lips by the corners' bunch: the
            // calibrated (neutral) jet does not describe a smiling, puckered or stretched
            // corner (its best match along the lips lies ~4 px from the truth on
            // `default`), and its frame-to-frame match slides along them. Across the
            // lips the jets' measurement stands. (Gated on a poor match to the calibrated
            // jet instead — below 0.9, 0.95, 0.97 — `default`'s corners kept 1–3 px more.)
            let u = (predicted[18] - predicted[14]).normalize_or_zero();
            for i in [14usize, 18] {
                let bunch = &self.corner_bunch[usize::from(i == 18)];
                if let Some(m) = out[i].as_mut()
                    && let Some((p, _)) = corner_by_bunch(pyr, banks.bank(i), bunch, m.pos, u, ipd)
                {
                    m.pos = p;
                }
            }
            // A mouth corner lies on the lit face. At 23–30° of yaw the far corner is a few
            // pixels from where the cheek, turned away from the light, darkens into the
            // outline and the background; its jets and the corners' bunch, whose envelopes
            // then straddle that fall of brightness, match best further out, and each
            // frame starts from the last (`head_motion`: 8–32 px outward for ~25 frames on
            // each side). Along the lips, a corner is kept inside the place where the face
            // is lit less than [`FACE_EDGE_FRACTION`] of the lips' skin
            // ([`face_edge_along`]).
            let mid = (predicted[14] + predicted[18]) / 2.0;
            for (i, dir) in [(14usize, -u), (18, u)] {
                if let Some(m) = out[i].as_mut() {
                    let along = (m.pos - mid).dot(dir);
                    if let Some(edge) =
                        face_edge_along(&pyr.levels[0], mid, dir, along + CORNER_BUNCH_REACH * ipd, ipd)
                        && along > edge
                    {
                        m.pos -= (along - edge) * dir;
                    }
                }
            }
            // Across the lips, the dark line between them is a second measurement of a
            // closed corner: the corner keeps its calibrated offset from the line, and the
            // two measurements are averaged ([`LIP_LINE_WEIGHT`]). The neutral jets see
            // the corner's neighbourhood, which an expression moves less than the corner
            // itself (a smile lifts the corner most), so under a smile they stay low; the
            // line, measured beside the corner, follows it more closely. A line wider than
            // at calibration ([`LIP_LINE_WIDER`]) is a mouth opening, whose dark middle
            // drops with the jaw faster than the corners: the jets alone measure then.
            let at: [Option<Vec2>; 2] = [out[14].map(|m| m.pos), out[18].map(|m| m.pos)];
            for (side, i) in [14usize, 18].into_iter().enumerate() {
                if let (Some(cal), Some(c), Some(o)) = (self.lip_line[side], at[side], at[1 - side])
                    && let Some(l) = lip_line(pyr, c, o, ipd)
                {
                    if l.width <= LIP_LINE_WIDER * cal.width * ipd {
                        let v = (o - c).normalize_or_zero().perp();
                        let n = if v.y >= 0.0 { v } else { -v };
                        if let Some(m) = out[i].as_mut() {
                            m.pos += LIP_LINE_WEIGHT * (l.offset - cal.offset * ipd) * n;
                        }
                    }
                }
            }
        }
        let ends: [Vec2; NUM_POINTS] = std::array::from_fn(|i| out[i].map_or(self.filters[i].pos, |m| m.pos));
        for (k, &(c, _, _)) in CONTOUR.iter().enumerate() {
            let (start, n) = contour.start(k, &ends, self.filters[c].pos);
            let (fallback, _) = contour.start(k, &ends, neutral[c]);
            let mut m = one(c, start, Some(n), fallback);
            // A mid-lip point sits its calibrated lip thickness from the slit's edge.
            if let Some(thick) = self.lips[k] {
                let (slit, on, n) = slit_at(pyr, &contour, k, &ends, &predicted, ipd);
                if let Some(s) = slit.filter(|s| is_open(s, ipd)) {
                    let upper = k < 5;
                    let edge = if upper { s.top } else { s.bottom };
                    let mut off = edge + thick * ipd;
                    // An open lower lip's outline is the shading's valley below it
                    // ([`crate::mouth::valley`]), looked for from the lip's middle (half
                    // its calibrated thickness below the edge) to a little beyond the
                    // calibrated thickness: an opening jaw turns the lip about joints
                    // behind it, which drops its inner edge (in front) more than its
                    // outline, so the lip below an opening is thinner than calibrated
                    // (`default` frame 255: 13 px against 15). Where none shows, or it
                    // agrees with the thickness within [`SLIT_VALLEY_GATE`], the
                    // thickness stands.
                    if !upper
                        && let Some(v) = crate::mouth::valley(
                            &pyr.levels[0],
                            on,
                            n,
                            n.perp(),
                            (edge + 0.5 * thick * ipd, off + SLIT_VALLEY_REACH * ipd),
                            2.0,
                            SLIT_VALLEY_DEPTH,
                        )
                        && (v - off).abs() > SLIT_VALLEY_GATE * ipd
                    {
                        off = v;
                    }
                    let p = on + off * n;
                    // Further from the neutral face than any expression moves it, the
                    // slit's edge is another dark structure (a fold, a nostril).
                    if p.distance(fallback) <= SLIT_REACH_NEUTRAL * ipd {
                        m.pos = p;
                    }
                }
            }
            out[c] = Some(m);
        }
        out
    }

    /// Equation 3: fold accepted measurements in; points without one keep their
    /// prediction, or take `inferred` (the face model's make-up) when given.
    pub fn update(
        &mut self,
        pyr: &Pyramid,
        banks: &PointBanks,
        measured: &[Option<Measured>; NUM_POINTS],
        accepted: &[bool; NUM_POINTS],
        inferred: &[Vec2; NUM_POINTS],
    ) {
        for i in (0..NUM_POINTS).filter(|&i| is_jet_point(i)) {
            match measured[i] {
                Some(m) if accepted[i] => self.filters[i].update(m.pos, 1.0),
                _ => self.filters[i].reset_to(inferred[i]),
            }
            // An inferred point's patch is not the feature (it is covered or changed):
            // it is matched against its calibrated jet again next frame.
            self.last[i] = if accepted[i] {
                jet::compute(pyr, banks.bank(i), self.filters[i].pos)
            } else {
                self.reference[i]
            };
        }
    }

    /// Take the last jets of the points `accepted` this frame again with other banks,
    /// at their current estimates (the others' last jet is their calibrated one).
    pub fn retake_last(&mut self, pyr: &Pyramid, banks: &PointBanks, accepted: &[bool; NUM_POINTS]) {
        for i in (0..NUM_POINTS).filter(|&i| is_jet_point(i) && accepted[i]) {
            self.last[i] = jet::compute(pyr, banks.bank(i), self.filters[i].pos);
        }
    }

    /// Current estimates.
    pub fn positions(&self) -> [Vec2; NUM_POINTS] {
        std::array::from_fn(|i| self.filters[i].pos)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pattern::{Pattern, render};

    #[test]
    fn the_far_point_goes_to_the_model_beyond_the_yaw_and_the_near_one_stays() {
        let jets: [Vec2; NUM_POINTS] = std::array::from_fn(|i| Vec2::new(10.0 * i as f32, 50.0));
        let model: [Vec2; NUM_POINTS] = std::array::from_fn(|i| Vec2::new(10.0 * i as f32 + 3.0, 45.0));
        for (beyond, pair) in [
            (FAR_BROW_END_YAW_DEG, BROW_OUTER),
            (FAR_NOSTRIL_YAW_DEG, NOSTRILS),
            (NEAR_EYE_INNER_YAW_DEG, EYE_INNER_MIRRORED),
        ] {
            // Positive yaw turns the left side away: only the pair's second point moves
            // (the left brow's end, the left nostril; the right eye's inner corner, then
            // the near one); negative yaw, its first.
            for (yaw, side) in [(1.5 * beyond, 1), (-1.5 * beyond, 0)] {
                let mut p = jets;
                let mut expect = [false; 2];
                expect[side] = true;
                assert_eq!(far_point_to_model(&mut p, &model, yaw, beyond, pair), expect);
                assert_eq!(p[pair[side]], model[pair[side]]);
                assert!(
                    (0..NUM_POINTS)
                        .filter(|&i| i != pair[side])
                        .all(|i| p[i] == jets[i])
                );
            }
            // Within the threshold, and for a yaw that is not a number, nothing moves.
            for yaw in [0.9 * beyond, -0.9 * beyond, f32::NAN] {
                let mut p = jets;
                assert_eq!(far_point_to_model(&mut p, &model, yaw, beyond, pair), [false; 2]);
                assert_eq!(p, jets);
            }
        }
    }

    #[test]
    fn the_lit_face_along_the_lips_ends_where_the_shading_falls_below_the_fraction() {
        // Skin at 150 out to x = 60, then falling by 5 a pixel (a cheek turned away from
        // the light) to a background of 40: 0.4 × 150 = 60 is crossed at x = 78.
        let (w, h) = (200usize, 100usize);
        let grey = |x: f32| {
            if x <= 60.0 {
                150.0
            } else {
                (150.0 - 5.0 * (x - 60.0)).max(40.0)
            }
        };
        let level = crate::fields::Level {
            width: w,
            height: h,
            step: 1.0,
            origin_x: 0.0,
            origin_y: 0.0,
            data: (0..w * h).map(|k| grey((k % w) as f32)).collect(),
        };
        let from = Vec2::new(20.0, 50.0);
        let edge = face_edge_along(&level, from, Vec2::X, 80.0, 100.0).expect("the face ends");
        assert!((edge - 58.0).abs() <= 0.5, "edge {edge}");
        // Within reach of a face lit all the way there is no end.
        assert_eq!(face_edge_along(&level, from, Vec2::X, 50.0, 100.0), None);
        // Along the other way the face goes on.
        assert_eq!(
            face_edge_along(&level, Vec2::new(60.0, 50.0), -Vec2::X, 50.0, 100.0),
            None
        );
    }

    /// The dark-field pyramid of a `w × h` frame whose grey level at `(x, y)` is
    /// `grey(x, y)` in both fields.
    fn pyramid_of(w: usize, h: usize, grey: impl Fn(usize, usize) -> u8) -> Pyramid {
        let frame = GrayFrame {
            width: w,
            height: h,
            data: (0..w * h).map(|k| grey(k % w, k / w)).collect(),
            capture_time_us: 0,
        };
        let mut fields = Fields::default();
        fields.split(&frame).unwrap();
        let mut pyr = Pyramid::default();
        pyr.build(&fields);
        pyr
    }

    /// A smooth corner-like texture on a face's plane, seen through `shape` about
    /// `(160, 120)` and moved by `shift`: grey at frame pixel `x` is the texture at
    /// `shape⁻¹·(x − c − shift)`.
    fn posed_texture(shape: glam::Mat2, shift: Vec2) -> Pyramid {
        let c = Vec2::new(160.0, 120.0) + shift;
        let back = shape.inverse();
        pyramid_of(320, 240, |x, y| {
            let q = back * (Vec2::new(x as f32, y as f32) - c);
            let wedge = if q.x > -2.0 && q.y.abs() < 0.4 * (q.x + 2.0) {
                -45.0
            } else {
                0.0
            };
            let blob = 40.0 * (-((q.x + 9.0).powi(2) + (q.y - 6.0).powi(2)) / 20.0).exp();
            let ripple = 25.0 * (0.23 * q.x + 0.4).sin() * (0.19 * q.y).cos();
            (140.0 + wedge + blob + ripple).clamp(0.0, 255.0) as u8
        })
    }

    #[test]
    fn a_posed_bank_finds_a_turned_and_tilted_patch_by_its_frontal_jet() {
        use facecast_protocol::Pose;
        let frontal = posed_texture(glam::Mat2::IDENTITY, Vec2::ZERO);
        let c = Vec2::new(160.0, 120.0);
        let flat = Bank::for_ipd(110.0);
        let reference = jet::compute(&frontal, &flat, c);
        // 30° of yaw and 20° of roll: the patch 13 % narrower and turned by 20°.
        let r = facecast_protocol::pose::rotation(Pose {
            roll_deg: 20.0,
            pitch_deg: 0.0,
            yaw_deg: 30.0,
        });
        let shape = crate::surface::shape(r, 0);
        let shift = Vec2::new(2.6, -1.7);
        let turned = posed_texture(shape, shift);
        let posed = Bank::posed(110.0, shape);
        let (found, s_posed) = jet::locate(&turned, &posed, &reference, c);
        let s_flat = reference.similarity(&jet::compute(&turned, &flat, c + shift));
        let (lost, _) = jet::locate(&turned, &flat, &reference, c);
        assert!(
            found.distance(c + shift) < 0.5,
            "found {found}, truth {}",
            c + shift
        );
        assert!(s_posed > 0.97, "posed similarity {s_posed}");
        assert!(
            s_flat < s_posed - 0.1,
            "the frontal bank sees a different patch: {s_flat} vs {s_posed}"
        );
        // Without the pose the same search lands about 2 px off.
        assert!(lost.distance(c + shift) > 1.0, "the frontal bank found {lost}");
        assert!(posed.suits_posed(110.0, shape) && !flat.suits_posed(110.0, shape));
    }

    #[test]
    fn a_point_bank_finds_a_patch_on_a_turned_surface_by_its_frontal_jet() {
        use crate::surface::{self, TURN_STEP_DEG};
        use facecast_protocol::Pose;
        // A patch on a surface turned 30° outward (a brow's middle): at the frontal
        // pose, where its jet is calibrated, it already shows foreshortened.
        let turn = 4;
        let local = facecast_protocol::pose::rotation(Pose {
            yaw_deg: turn as f32 * TURN_STEP_DEG,
            ..Pose::FRONTAL
        });
        let block = |m: glam::Mat3| glam::Mat2::from_cols(m.x_axis.truncate(), m.y_axis.truncate());
        let c = Vec2::new(160.0, 120.0);
        let frontal = posed_texture(block(local), Vec2::ZERO);
        let reference = jet::compute(&frontal, &Bank::for_ipd(110.0), c);
        let shift = Vec2::new(1.8, -1.3);
        // The far side (its surface turns further away: 0.66 of its calibrated width, where
        // the face's plane says 0.91) and the near side (1.15, a stretch).
        for yaw in [25.0, -25.0] {
            let r = facecast_protocol::pose::rotation(Pose {
                yaw_deg: yaw,
                pitch_deg: -8.0,
                roll_deg: 6.0,
            });
            let image = posed_texture(block(r * local), shift);
            let mut banks = PointBanks::default();
            banks.pose(110.0, r, &[turn; NUM_POINTS], true);
            let own = banks.bank(0);
            assert_eq!(own.shape, Bank::posed(110.0, surface::shape(r, turn)).shape);
            let plane = Bank::posed(110.0, surface::shape(r, 0));
            let (found, s_own) = jet::locate(&image, own, &reference, c);
            let (lost, s_plane) = jet::locate(&image, &plane, &reference, c);
            assert!(
                found.distance(c + shift) < 0.5,
                "yaw {yaw}: found {found}, truth {}",
                c + shift
            );
            assert!(s_own > 0.97, "yaw {yaw}: similarity {s_own}");
            // The face's plane alone sees a patch of another width: it matches worse (0.956
            // and 0.973 against 0.987 and 0.994), and on the far side lands 0.9 px off.
            assert!(
                s_plane < s_own - 0.015,
                "yaw {yaw}: the plane's bank {s_plane} vs {s_own}"
            );
            let (e_own, e_plane) = (found.distance(c + shift), lost.distance(c + shift));
            if yaw > 0.0 {
                assert!(
                    e_plane > 0.6 && e_plane > 2.0 * e_own,
                    "yaw {yaw}: the plane's bank {e_plane} px off, its own {e_own}"
                );
            }
        }
    }

    /// A dark band (a brow) on grey skin from x = 100 to 200 at y 96–104 (frame pixels).
    fn brow_band() -> Pyramid {
        pyramid_of(320, 240, |x, y| {
            if (100..200).contains(&x) && (96..104).contains(&y) {
                60
            } else {
                160
            }
        })
    }

    /// Lips (grey 130) on skin (160) with a dark line (60) between them at frame rows
    /// 200–201, from x = 100 to 220: a closed mouth.
    fn closed_mouth() -> Pyramid {
        mouth_rows(200..202)
    }

    #[test]
    fn a_mouth_corner_placed_off_the_lip_line_moves_onto_it_and_one_on_it_stays() {
        let pyr = closed_mouth();
        let ipd = 110.0;
        let (right, left) = (Vec2::new(100.0, 201.0), Vec2::new(220.0, 201.0));
        // The line's middle, as the dark (odd) field and its 2-px pyramid level see it.
        let line = lip_line_offset(&pyr, right, left, ipd).expect("a line in reach");
        assert!(line.abs() <= 1.0, "the line runs through the corner: {line}");
        // A corner put 3 px below the line (0.027 ipd: past the gate) goes onto it,
        // across the mouth only.
        let low = right + Vec2::new(0.0, 3.0);
        let p = lip_line_corner(&pyr, low, left, ipd).expect("moved");
        assert!((p.y - (201.0 + line)).abs() < 0.3, "{p}");
        assert!((p.x - low.x).abs() < 0.1, "along the mouth it stays: {p}");
        // The same on the left.
        let p = lip_line_corner(&pyr, left - Vec2::new(0.0, 3.0), right, ipd).expect("moved");
        assert!((p.y - (201.0 + line)).abs() < 0.3, "{p}");
        // On the line (within the gate): no correction.
        assert_eq!(
            lip_line_corner(&pyr, right + Vec2::new(0.0, 0.5), left, ipd),
            None
        );
        // No line at all (bare skin): no correction.
        assert_eq!(
            lip_line_corner(&pyr, Vec2::new(40.0, 60.0), Vec2::new(160.0, 60.0), ipd),
            None
        );
    }

    /// A mouth whose dark line or opening covers rows `rows` between lips on rows
    /// 190–211, from x 100 to 220.
    fn mouth_rows(rows: std::ops::Range<usize>) -> Pyramid {
        pyramid_of(320, 300, move |x, y| {
            if (100..220).contains(&x) && rows.contains(&y) {
                60
            } else if (100..220).contains(&x) && (190..212).contains(&y) {
                130
            } else {
                160
            }
        })
    }

    #[test]
    fn the_lip_line_gives_its_offset_and_width_and_an_opening_reads_wider() {
        let ipd = 110.0;
        let (right, left) = (Vec2::new(100.0, 201.0), Vec2::new(220.0, 201.0));
        let closed = lip_line(&mouth_rows(200..202), right, left, ipd).expect("a line");
        assert!(closed.offset.abs() <= 1.0, "{closed:?}");
        // The dark field sees the 2-px line on one of its rows: about that pitch wide.
        assert!((1.0..3.0).contains(&closed.width), "{closed:?}");
        // The same line 2 px higher (a smile lifting the mouth's line beside the
        // corner): the offset follows, the width stays.
        let raised = lip_line(&mouth_rows(198..200), right, left, ipd).expect("a line");
        assert!(
            (raised.offset - (closed.offset - 2.0)).abs() < 0.5,
            "{raised:?} vs {closed:?}"
        );
        assert!(
            (raised.width - closed.width).abs() < 0.5,
            "{raised:?} vs {closed:?}"
        );
        // A mouth starting to open reads wider than the gate lets a closed line be, so a
        // closed corner is not placed by it (`FeatureTracks::measure`); a wider opening
        // is no line at all.
        let opening = lip_line(&mouth_rows(199..204), right, left, ipd).expect("a dark band");
        assert!(
            opening.width > LIP_LINE_WIDER * closed.width,
            "{opening:?} vs {closed:?}"
        );
        assert_eq!(lip_line(&mouth_rows(196..208), right, left, ipd), None);
        // Bare skin: no line.
        assert_eq!(
            lip_line(
                &mouth_rows(0..0),
                Vec2::new(40.0, 60.0),
                Vec2::new(160.0, 60.0),
                ipd
            ),
            None
        );
    }

    #[test]
    fn the_proportions_line_is_the_lip_line_however_near_the_corners_are() {
        let pyr = closed_mouth();
        let ipd = 110.0;
        let line =
            201.0 + lip_line_offset(&pyr, Vec2::new(100.0, 201.0), Vec2::new(220.0, 201.0), ipd).unwrap();
        // Corners 1.2 px below and 0.8 px above the line: within `LIP_LINE_GATE` (1.43 px
        // here), so the calibration leaves them, but the proportion's line is the lips'.
        let mut points = [Vec2::new(160.0, 100.0); NUM_POINTS];
        points[14] = Vec2::new(100.0, 202.2);
        points[18] = Vec2::new(220.0, 200.2);
        assert_eq!(lip_line_corner(&pyr, points[14], points[18], ipd), None);
        let ends = lip_line_ends(&pyr, &points, ipd);
        for c in [14, 18] {
            assert!(
                (ends[c].y - line).abs() < 0.3,
                "{c}: {} vs the line's {line}",
                ends[c]
            );
            assert!((ends[c].x - points[c].x).abs() < 0.1, "along the mouth it stays");
        }
        assert_eq!(ends[16], points[16], "nothing else moves");
        // No line (bare skin): the corners stand.
        let mut bare = points;
        bare[14] = Vec2::new(40.0, 60.0);
        bare[18] = Vec2::new(160.0, 60.0);
        assert_eq!(lip_line_ends(&pyr, &bare, ipd), bare);
    }

    /// A closed mouth whose dark line runs from `x0` to `x1` on rows 200–201 between
    /// lips as long, with a crease `crease` px beyond each end into the skin (a
    /// smile's: the corner is the crease's end).
    fn drawn_mouth(x0: usize, x1: usize, crease: usize) -> Pyramid {
        pyramid_of(320, 300, move |x, y| {
            let lips = (x0..x1).contains(&x);
            if lips && (200..202).contains(&y) {
                60
            } else if (x0 - crease..x1 + crease).contains(&x) && (200..202).contains(&y) {
                80
            } else if lips && (190..212).contains(&y) {
                130
            } else {
                160
            }
        })
    }

    #[test]
    fn a_smiling_corner_is_found_by_the_bunch_where_its_neutral_jet_stays_at_the_line() {
        let ipd = 110.0;
        let bank = Bank::for_ipd(ipd);
        let along = Vec2::X;
        // The subject's neutral corner: the line's end at x = 100.
        let neutral = jet::compute(&drawn_mouth(100, 220, 0), &bank, Vec2::new(100.0, 201.0));
        // Another face (a training subject, a narrower mouth), neutral and smiling.
        let bunch = [
            jet::compute(&drawn_mouth(110, 210, 0), &bank, Vec2::new(110.0, 201.0)),
            jet::compute(&drawn_mouth(110, 210, 8), &bank, Vec2::new(102.0, 201.0)),
        ];
        // The subject smiles: the corner is the crease's end, 8 px beyond the line's.
        let smile = drawn_mouth(100, 220, 8);
        let truth = Vec2::new(92.0, 201.0);
        let at = Vec2::new(100.0, 201.0);
        let (p, _) = jet::locate_across(&smile, &bank, &neutral, at, Some(along));
        assert!(
            p.distance(truth) > 4.0,
            "the neutral jet stays at the line's end: {p}"
        );
        let (p, _) = corner_by_bunch(&smile, &bank, &bunch, at, along, ipd).expect("a match in reach");
        assert!(p.distance(truth) < 2.0, "the bunch finds the crease's end: {p}");
        assert!((p.y - 201.0).abs() < 1e-3, "across the lips it stays: {p}");
        // Unsmiling, the bunch keeps the line's end.
        let (p, _) = corner_by_bunch(&drawn_mouth(100, 220, 0), &bank, &bunch, at, along, ipd).unwrap();
        assert!(p.distance(at) < 2.0, "{p}");
        assert_eq!(corner_by_bunch(&smile, &bank, &[], at, along, ipd), None);
    }

    /// A brow band as the face model shades one: flat (grey 60) over frame rows 96–106,
    /// blending into the skin (160) over 16 rows above and 4 below.
    fn shaded_brow() -> Pyramid {
        pyramid_of(320, 240, |x, y| {
            let y = y as f32;
            let g = if !(60..260).contains(&x) {
                160.0
            } else if y < 80.0 || y > 110.0 {
                160.0
            } else if y < 96.0 {
                160.0 - 100.0 * (y - 80.0) / 16.0
            } else if y <= 106.0 {
                60.0
            } else {
                60.0 + 100.0 * (y - 106.0) / 4.0
            };
            g as u8
        })
    }

    #[test]
    fn a_brow_middle_goes_onto_its_band_middle_between_the_knees() {
        let pyr = shaded_brow();
        let ipd = 110.0;
        let n = Vec2::Y;
        // Half-depth edges are at rows 88 and 108, their midpoint 98; the band's flat
        // part, where the brow's own albedo is, has its middle at 101.
        for start in [97.0f32, 101.0, 105.0] {
            let t = brow_band_centre(&pyr.levels[0], Vec2::new(160.0, start), n, 0.18 * ipd, 5.0)
                .expect("a band in reach");
            assert!(
                (start + t - 101.0).abs() < 1.0,
                "from {start}: the band's middle at {}",
                start + t
            );
        }
        // A middle the jets put 3 px high moves onto the band; one on it stays.
        let (a, b) = (Vec2::new(80.0, 101.0), Vec2::new(240.0, 101.0));
        let moved = brow_middle_on_band(&pyr, Vec2::new(160.0, 98.0), a, b, ipd).expect("moved");
        assert!((moved.x - 160.0).abs() < 1e-3, "along the brow it stays: {moved}");
        assert!((moved.y - 101.0 + BROW_BAND_BELOW * ipd).abs() < 1.0, "{moved}");
        assert_eq!(
            brow_middle_on_band(&pyr, Vec2::new(160.0, 100.9), a, b, ipd),
            None
        );
        // No band, no move.
        let flat = pyramid_of(320, 240, |_, _| 150);
        assert_eq!(
            brow_band_centre(&flat.levels[0], Vec2::new(160.0, 100.0), n, 20.0, 5.0),
            None
        );
    }

    #[test]
    fn a_nodded_brows_inner_end_keeps_its_calibrated_offset_from_the_band() {
        let pyr = shaded_brow();
        let ipd = 110.0;
        // The right brow's band runs from x 60 (its inner end) to 260, its middle at row
        // 101; calibrated on the band's middle, its inner end's offset is about zero.
        let mut points = [Vec2::new(160.0, 150.0); NUM_POINTS];
        points[0] = Vec2::new(250.0, 101.0);
        points[2] = Vec2::new(62.0, 101.0);
        let cal = brow_inner_band(&pyr, points[2], points[0], ipd).expect("a band beside the end");
        assert!(
            cal.centre.abs() * ipd < 1.0,
            "calibrated offset {}",
            cal.centre * ipd
        );
        // The knees at rows 96 and 106.
        assert!(
            (cal.thickness * ipd - 10.0).abs() < 1.0,
            "thickness {}",
            cal.thickness * ipd
        );
        // Its jets slid 3 px down the band's end: on a nodded head it goes back across,
        // along the brow it stays; nearly frontal, or uncalibrated, it is left alone.
        points[2] = Vec2::new(62.0, 104.0);
        let mut nodded = points;
        let placed = brow_inner_ends_on_band(&pyr, &mut nodded, [Some(cal), None], 20.0, ipd);
        assert_eq!(placed, [true, false]);
        assert!((nodded[2].y - 101.0).abs() < 1.0, "{}", nodded[2]);
        let along = (points[0] - points[2]).normalize();
        assert!((nodded[2] - points[2]).dot(along).abs() < 1e-3, "{}", nodded[2]);
        assert_eq!(nodded[3], points[3]);
        // A band that would move the end 3 px (0.027 ipd) down the face is not taken: the
        // jets slide down, and what a band is misread on is the socket's shadow below.
        let mut high = points;
        high[2] = Vec2::new(62.0, 98.0);
        let before = high;
        assert_eq!(
            brow_inner_ends_on_band(&pyr, &mut high, [Some(cal), None], 20.0, ipd),
            [false; 2]
        );
        assert_eq!(high, before);
        for (cal, pitch) in [([Some(cal), None], 5.0), ([None, None], 20.0)] {
            let mut p = points;
            assert_eq!(brow_inner_ends_on_band(&pyr, &mut p, cal, pitch, ipd), [false; 2]);
            assert_eq!(p, points);
        }
        // Chin down, the band's lower edge merged with the eye socket's shadow below it
        // (dark down to row 120): the band reads 24 px thick, its middle 7 px low, and
        // is not taken; the jets' place stands.
        let shadowed = pyramid_of(320, 240, |x, y| {
            let y = y as f32;
            let g = if !(60..260).contains(&x) || !(80.0..=124.0).contains(&y) {
                160.0
            } else if y < 96.0 {
                160.0 - 100.0 * (y - 80.0) / 16.0
            } else if y <= 120.0 {
                60.0
            } else {
                60.0 + 100.0 * (y - 120.0) / 4.0
            };
            g as u8
        });
        let read = brow_inner_band(&shadowed, points[2], points[0], ipd).expect("a band");
        assert!(
            read.thickness > (1.0 + BROW_INNER_THICKER) * cal.thickness,
            "{read:?}"
        );
        let mut p = points;
        assert_eq!(
            brow_inner_ends_on_band(&shadowed, &mut p, [Some(cal), None], -20.0, ipd),
            [false; 2]
        );
        assert_eq!(p, points);
    }

    #[test]
    fn a_brow_end_placed_inward_moves_halfway_to_the_fade_and_an_agreeing_one_stays() {
        let pyr = brow_band();
        let ipd = 110.0;
        let (inner, mid) = (Vec2::new(104.0, 100.0), Vec2::new(150.0, 100.0));
        // The jet 10 px inward of the band's end (0.09 ipd): past the gate, within reach.
        let outer = Vec2::new(190.0, 100.0);
        let p = brow_fade_end(&pyr, inner, mid, outer, ipd, 0).expect("the band fades in reach");
        let fade = outer.x + 2.0 * (p.x - outer.x) + BROW_FADE_BEYOND[0] * ipd;
        assert!(
            (fade - 200.0).abs() <= 3.0,
            "fade at x {fade}, the band ends at 200"
        );
        assert!((p.y - 100.0).abs() < 1e-3, "across the brow the jet stands: {p}");
        // A jet already where the fade says: no correction.
        let at = Vec2::new(fade - BROW_FADE_BEYOND[0] * ipd, 100.0);
        assert_eq!(brow_fade_end(&pyr, inner, mid, at, ipd, 0), None);
        // No band at all (the end given on bare skin, far from any): no correction.
        let bare = Vec2::new(40.0, 200.0);
        assert_eq!(
            brow_fade_end(
                &pyr,
                bare - Vec2::new(60.0, 0.0),
                bare - Vec2::new(30.0, 0.0),
                bare,
                ipd,
                0
            ),
            None
        );
    }

    fn pyramid(p: &Pattern, seed: u64) -> Pyramid {
        let mut fields = Fields::default();
        fields.split(&render(p, seed)).unwrap();
        let mut pyr = Pyramid::default();
        pyr.build(&fields);
        pyr
    }

    #[test]
    fn the_builtin_bunch_loads() {
        let m = ModelJets::builtin().unwrap();
        assert!(m.faces.len() >= 4);
        assert!(m.depth.is_some());
        // Its mean layout has the pupils where the canonical frame puts them.
        assert!((m.layout[10][0] + 0.5).abs() < 1e-3 && (m.layout[11][0] - 0.5).abs() < 1e-3);
    }

    #[test]
    fn similarity_maps_the_segment() {
        let a = [Vec2::new(0.0, 0.0), Vec2::new(10.0, 0.0)];
        let b = [Vec2::new(5.0, 5.0), Vec2::new(5.0, 25.0)];
        let t = Similarity::between(a, b);
        assert!(t.apply(a[0]).distance(b[0]) < 1e-4);
        assert!(t.apply(a[1]).distance(b[1]) < 1e-4);
        assert!((t.scale - 2.0).abs() < 1e-5);
    }

    #[test]
    fn similarity_fit_recovers_a_known_motion_and_averages_noise() {
        // Four points (a brow's inner ends and nostrils, roughly) moved by a known
        // rotation, scale and shift come back exactly; with one point pushed 2 px, the
        // fit spreads it rather than following it.
        let a = [
            Vec2::new(300.0, 200.0),
            Vec2::new(340.0, 200.0),
            Vec2::new(310.0, 260.0),
            Vec2::new(332.0, 261.0),
        ];
        let truth = Similarity {
            from: Vec2::new(320.0, 230.0),
            to: Vec2::new(327.0, 226.0),
            scale: 1.03,
            angle: 4f32.to_radians(),
        };
        let b = a.map(|p| truth.apply(p));
        let t = Similarity::fit(&a, &b).expect("four points");
        for (p, q) in a.iter().zip(&b) {
            assert!(t.apply(*p).distance(*q) < 1e-3, "{} vs {q}", t.apply(*p));
        }
        assert!((t.scale - 1.03).abs() < 1e-4 && (t.angle - truth.angle).abs() < 1e-4);
        let mut off = b;
        off[0].x += 2.0;
        let t = Similarity::fit(&a, &off).unwrap();
        assert!(
            t.apply(a[0]).distance(off[0]) > 0.5,
            "one point does not carry the fit"
        );
        for k in 1..4 {
            assert!(t.apply(a[k]).distance(b[k]) < 1.0);
        }
        assert!(Similarity::fit(&a[..1], &b[..1]).is_none());
        assert!(Similarity::fit(&[a[0]; 3], &b[..3]).is_none());
    }

    #[test]
    fn the_generic_layout_guess_puts_the_pupils_where_asked() {
        let g = layout_guess(
            [Vec2::new(280.0, 200.0), Vec2::new(390.0, 210.0)],
            &Calibration::generic(),
        );
        assert!(g[10].distance(Vec2::new(280.0, 200.0)) < 1e-3);
        assert!(g[11].distance(Vec2::new(390.0, 210.0)) < 1e-3);
        assert!(g[20].y > g[12].y && g[12].y > g[7].y && g[1].y < g[10].y);
    }

    #[test]
    fn the_bunch_finds_the_features_of_another_face() {
        // Learn from two drawn faces, detect on a third of another size and position
        // whose points are off the generic layout.
        let faces = [
            Pattern::frontal(300.0, 220.0, 100.0),
            Pattern::frontal(340.0, 230.0, 116.0),
        ];
        let frames: Vec<_> = faces
            .iter()
            .enumerate()
            .map(|(k, f)| render(f, k as u64))
            .collect();
        let model = ModelJets::learn(
            frames
                .iter()
                .zip(&faces)
                .map(|(fr, f)| (fr, f.points.map(|p| p.to_array()), None)),
        )
        .unwrap();
        let model = ModelJets::from_json(&model.to_json()).unwrap();
        let mut target = Pattern::frontal(320.0, 210.0, 108.0);
        target.points[14].x -= 5.0;
        target.points[18].x += 5.0;
        target.points[1].y -= 4.0;
        target.points[4].y -= 4.0;
        let pyr = pyramid(&target, 9);
        let bank = Bank::for_ipd(108.0);
        let guess = layout_guess(target.pupils, &Calibration::generic());
        let (found, sims) = detect(&pyr, &bank, &guess, &model, 0.15 * 108.0);
        for i in [0usize, 2, 3, 5, 6, 7, 8, 9, 12, 13, 14, 18] {
            assert!(
                found[i].distance(target.points[i]) < 1.0,
                "point {i}: {} vs {}",
                found[i],
                target.points[i]
            );
            assert!(sims[i] > 0.8);
        }
    }

    #[test]
    fn a_mouth_corner_that_slid_along_the_lips_comes_back() {
        // The right corner's track slid 0.12 IPD towards the mouth's middle, its filter
        // carrying the slide as velocity and its last jet taken there (what a slide
        // along a closed mouth leaves): the neutral model's match takes it back. (On the
        // drawn pattern the slid point's patch differs enough for the old margin too;
        // the tie that kept a slide on the simulated face is `glasses`' accuracy bound.)
        let a = Pattern::frontal(320.0, 220.0, 110.0);
        let cfg = FeatureConfig::default();
        let bank = Bank::for_ipd(110.0);
        let banks = PointBanks::uniform(bank.clone());
        let pyr = pyramid(&a, 0);
        let mut tracks = FeatureTracks::start(&pyr, &bank, &a.points, ContourParams::of(&a.points), &cfg);
        let inward = (a.points[18] - a.points[14]).normalize();
        let slid = a.points[14] + 0.12 * 110.0 * inward;
        tracks.filters[14].pos = slid;
        tracks.filters[14].vel = 60.0 * inward;
        tracks.last[14] = jet::compute(&pyr, &bank, slid);
        for k in 1..4 {
            let pyr = pyramid(&a, k);
            tracks.predict(1.0 / 30.0, &Similarity::IDENTITY);
            let m = tracks.measure(&pyr, &banks, &a.points, &cfg);
            let inferred = tracks.positions();
            tracks.update(&pyr, &banks, &m, &[true; NUM_POINTS], &inferred);
        }
        let p = tracks.positions()[14];
        assert!(p.distance(a.points[14]) < 1.5, "{p} vs {}", a.points[14]);
    }

    #[test]
    fn tracks_follow_a_moving_face() {
        let a = Pattern::frontal(320.0, 220.0, 110.0);
        let cfg = FeatureConfig::default();
        let bank = Bank::for_ipd(110.0);
        let banks = PointBanks::uniform(bank.clone());
        let mut tracks = FeatureTracks::start(
            &pyramid(&a, 0),
            &bank,
            &a.points,
            ContourParams::of(&a.points),
            &cfg,
        );
        let mut face = a.clone();
        for k in 1..8 {
            let prev = face.pupils;
            face = face.shifted(Vec2::new(3.0, -1.5));
            let pyr = pyramid(&face, k);
            tracks.predict(1.0 / 30.0, &Similarity::between(prev, face.pupils));
            let neutral = tracks.positions();
            let m = tracks.measure(&pyr, &banks, &neutral, &cfg);
            let inferred = tracks.positions();
            tracks.update(&pyr, &banks, &m, &[true; NUM_POINTS], &inferred);
        }
        let pos = tracks.positions();
        for i in [0usize, 6, 7, 8, 9, 12, 13, 14, 18] {
            assert!(
                pos[i].distance(face.points[i]) < 0.7,
                "point {i}: {} vs {}",
                pos[i],
                face.points[i]
            );
        }
    }
}

#[cfg(test)]
mod contour_tests {
    use super::*;

    #[test]
    fn the_lip_edge_is_the_knee_where_the_shading_meets_the_lip() {
        // Skin shading down into a flat lip whose outline is at frame y = 200.3: a ramp
        // of 8 grey levels per frame pixel above it, flat below.
        let edge = 200.3f32;
        let mut level = crate::fields::Level {
            width: 100,
            height: 200,
            step: 2.0,
            origin_x: 0.5,
            origin_y: 1.0,
            data: vec![0.0; 100 * 200],
        };
        for j in 0..level.height {
            let y = level.origin_y + level.step * j as f32;
            for i in 0..level.width {
                level.data[j * level.width + i] = 120.0 + 8.0 * (edge - y).max(0.0);
            }
        }
        for start in [197.8f32, 200.0, 202.5] {
            let p = lip_edge(&level, Vec2::new(100.0, start), Vec2::Y, 3.5).expect("an edge");
            // The level has a pixel every 2 frame pixels and its bilinear profile bends
            // at its pixels, so a sharp knee is found to within one of them.
            assert!((p.y - edge).abs() < 0.8, "from {start}: {p}");
            assert!((p.x - 100.0).abs() < 1e-4, "moves across only");
        }
        // A flat patch has none.
        level.data.iter_mut().for_each(|v| *v = 120.0);
        assert!(lip_edge(&level, Vec2::new(100.0, 200.0), Vec2::Y, 3.5).is_none());
    }

    #[test]
    fn an_upper_lip_far_off_the_lips_proportion_goes_onto_it_and_a_near_one_stays() {
        // A face drawn to the bunch's own mean layout, 110 px between the pupils: its
        // lips have the training faces' proportion.
        let m = ModelJets::builtin().unwrap();
        let ipd = 110.0;
        let face: [Vec2; NUM_POINTS] =
            std::array::from_fn(|i| Vec2::new(320.0, 240.0) + ipd * Vec2::from(m.layout[i]));
        let (up, low) = (3, 6); // points 16 and 20, the lips' middles
        assert_eq!(
            upper_lip_by_proportion(&face, &m.contour, &m.layout, up, low, ipd),
            None
        );
        // The upper lip found on the shading under the nose, 8 px above its outline (what
        // the bunch did on `fast_motion`'s faint, thin lips): it goes back, across the
        // mouth only.
        let mut high = face;
        high[16].y -= 8.0;
        let p = upper_lip_by_proportion(&high, &m.contour, &m.layout, up, low, ipd).expect("moved");
        assert!(p.distance(face[16]) < 0.01, "{p} vs {}", face[16]);
        // 3 px off (within the gate, about what the corners' own error does): it stays.
        let mut near = face;
        near[16].y -= 3.0;
        assert_eq!(
            upper_lip_by_proportion(&near, &m.contour, &m.layout, up, low, ipd),
            None
        );
        // A lower lip found on the line between the lips says nothing: it stays.
        let mut no_lower = high;
        no_lower[20].y = (face[14].y + face[18].y) / 2.0 + 2.0;
        assert_eq!(
            upper_lip_by_proportion(&no_lower, &m.contour, &m.layout, up, low, ipd),
            None
        );
        // A bunch of the subject's own jets (re-acquisition) has no layout: it stays.
        let none = [[0.0; 2]; NUM_POINTS];
        assert_eq!(
            upper_lip_by_proportion(&high, &m.contour, &none, up, low, ipd),
            None
        );
    }

    #[test]
    fn an_upper_lip_middle_far_off_its_sides_goes_between_them_and_a_near_one_stays() {
        // A face drawn to the bunch's own mean layout: its upper lip's middle sits where
        // its sides put it.
        let m = ModelJets::builtin().unwrap();
        let ipd = 110.0;
        let face: [Vec2; NUM_POINTS] =
            std::array::from_fn(|i| Vec2::new(320.0, 240.0) + ipd * Vec2::from(m.layout[i]));
        assert_eq!(upper_lip_middle_by_sides(&face, &m.contour, &m.layout, ipd), None);
        // The middle found 3 px above its outline (what `lip_edge` did on the `default`
        // subject's bow): it goes back, across the mouth only.
        let mut high = face;
        high[16].y -= 3.0;
        let p = upper_lip_middle_by_sides(&high, &m.contour, &m.layout, ipd).expect("moved");
        assert!(p.distance(face[16]) < 0.01, "{p} vs {}", face[16]);
        // 1.5 px off (within the gate): it stays.
        let mut near = face;
        near[16].y -= 1.5;
        assert_eq!(upper_lip_middle_by_sides(&near, &m.contour, &m.layout, ipd), None);
        // Both sides found 3 px high with it: the middle agrees with them and stays.
        let mut all = high;
        all[15].y -= 3.0;
        all[17].y -= 3.0;
        assert_eq!(upper_lip_middle_by_sides(&all, &m.contour, &m.layout, ipd), None);
        // A bunch without a layout: it stays.
        let none = [[0.0; 2]; NUM_POINTS];
        assert_eq!(upper_lip_middle_by_sides(&high, &m.contour, &none, ipd), None);
    }

    #[test]
    fn contour_parameters_round_trip_through_the_start() {
        let g = Calibration::generic();
        let pts: [Vec2; NUM_POINTS] = std::array::from_fn(|i| Vec2::new(g.points[i][0], g.points[i][1]));
        let c = ContourParams::of(&pts);
        assert!(
            (c.0[3] - 0.5).abs() < 1e-5,
            "the upper lip centre is midway: {:?}",
            c
        );
        for (k, &(i, _, _)) in CONTOUR.iter().enumerate() {
            let (on, n) = c.start(k, &pts, pts[i]);
            assert!(on.distance(pts[i]) < 1e-3);
            assert!((n.length() - 1.0).abs() < 1e-5);
        }
    }
}

#[cfg(test)]
mod model_file_tests {
    use super::*;

    #[test]
    fn a_bad_model_file_is_a_clear_error() {
        assert!(matches!(
            ModelJets::from_json("not json"),
            Err(TrackError::ModelJets(_))
        ));
        let mut m = ModelJets::builtin().unwrap();
        m.norm_ipd = 10.0;
        assert!(
            ModelJets::from_json(&m.to_json()).is_err(),
            "another normalised size"
        );
        let mut m = ModelJets::builtin().unwrap();
        m.faces[0].pop();
        assert!(
            ModelJets::from_json(&m.to_json()).is_err(),
            "a face without 22 jets"
        );
    }
}
