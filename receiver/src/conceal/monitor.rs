//! The second line of concealment: the animation data itself, after MP → AP (paper,
//! section 6; issue 5, item 5).
//!
//! The check runs on the APs, not on the image points, so a fast head turn is not an
//! outlier once the pose is taken out. For each feature the change of its AP from the
//! value shown is compared with its recent variance; a change beyond
//! `max(k·σ, floor·dt)` is flagged low-confidence and the previous value is kept
//! (the paper: "the current data will be discarded, eventually data from the previous
//! frame is to be used instead"). Points the sender marked invalid are handled the
//! same way. A change beyond the threshold that the next frame confirms — it moves on
//! the same way by a similar amount, [`ConcealConfig::accept_after`] frames in a row —
//! is real (a jaw opening, a re-acquired point) and is accepted: it costs one frame
//! of delay, where a spike or a burst of random values never gets through.
//!
//! Whatever is accepted reaches the avatar through a rate limit
//! ([`ConcealConfig::max_speed_iod`]), which is what bounds the per-frame motion of
//! every vertex: after a gap the avatar eases to the new data instead of jumping. Lost
//! frames are held. After a long loss ([`ConcealConfig::reset_after`], default 1 s,
//! of no frame with a face) the avatar eases back to neutral and waits (the paper's
//! "automatically reset to the initial condition").
//!
//! What the check accepts goes through a dead zone ([`ConcealConfig::dead_zone_iod`])
//! before the rate limit: an AP shorter than the zone's width is zero, a longer one is
//! shortened by the non-negative garrote. A tracker's points carry a pixel or so of
//! error, which after MP → AP is an AP of about 1 % of the inter-pupil distance on
//! every point of a face that does not move, and a face at rest is the common case:
//! most of the 22 points are at neutral in most frames, and an expression moves a few
//! of them far. Thresholding (the estimate of a sparse signal in noise) holds the
//! resting points still; the garrote, unlike soft thresholding, takes little off the
//! points that move far. The width is 1.5 times the tracker's noise, measured by
//! `facecast eval` (`docs/eval.md`, "The dead zone"). Before the dead zone each
//! point's accepted APs pass a 1€ filter ([`ConcealConfig::smooth_min_cutoff_hz`]): a
//! low-pass whose cutoff rises with the point's speed, which smooths the frame-to-frame
//! jitter of a point at rest and follows a moving one with little lag.

use std::time::{Duration, Instant};

use facecast_protocol::{Calibration, FrameParams, NUM_POINTS};
use glam::{Vec2, Vec3};

use crate::animate::mp_to_ap::{Pinhole, frame_aps_with};

/// Thresholds of the concealment. Speeds are per second of capture time; a frame's
/// allowance is the speed times the time since the previous frame, that time clamped
/// to `[1/240 s, max_dt]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConcealConfig {
    /// Without a face for this long, ease to neutral (default 1 s).
    pub reset_after: Duration,
    /// How long the ease to neutral takes (default 0.3 s).
    pub reset_ease: Duration,
    /// Outlier threshold in standard deviations of the recent per-frame change.
    pub outlier_sigmas: f32,
    /// Changes below this speed are never outliers, in inter-pupil distances per
    /// second (default 1, 2 mm a frame at 30 fps for a 63 mm IPD; faster changes
    /// wait a frame for confirmation).
    pub outlier_floor_iod: f32,
    /// The fastest any AP is allowed to move on the avatar, IPD per second.
    pub max_speed_iod: f32,
    /// Head rotation changes below this speed are never outliers, degrees per second
    /// (faster ones wait a frame for confirmation).
    pub pose_floor_deg: f32,
    /// The fastest the head may turn on the avatar, degrees per second.
    pub max_pose_speed_deg: f32,
    /// Image motion below this speed is never an outlier, face sizes per second.
    pub translation_floor: f32,
    /// The fastest the face may move in the image, face sizes per second.
    pub max_translation_speed: f32,
    /// The fastest the eyes may open or close, eye-open ratio per second.
    pub max_eye_speed: f32,
    /// The fastest gaze may change, degrees per second (saccades reach ~500).
    pub max_gaze_speed_deg: f32,
    /// Weight of the newest accepted change in the running variance.
    pub variance_alpha: f32,
    /// Consecutive consistent outlying frames after which the new value is accepted.
    pub accept_after: u32,
    /// The longest frame interval the rate limits are given, seconds: after a gap
    /// the avatar eases over several frames rather than jumping.
    pub max_dt: f32,
    /// The sender's camera, when known (MP → AP then inverts the pinhole).
    pub camera: Option<Pinhole>,
    /// APs shorter than this many inter-pupil distances are zero, longer ones are
    /// shortened by the non-negative garrote (default 0.015, 0.9 mm of a 63 mm IPD:
    /// 1.5 times the tracker's noise; 0 turns the dead zone off).
    pub dead_zone_iod: f32,
    /// The dead zone's hysteresis, in widths (default 2; 0 turns it off): a point whose
    /// AP grows beyond this many widths is showing an expression, and its zone opens
    /// (over 0.1 s), so that the garrote stops shortening it; the zone closes again
    /// (as fast) once the AP is back within one width. A resting point's noise seldom
    /// reaches two widths, three times the tracker's noise; an expression passes it
    /// within a few frames.
    pub dead_zone_open: f32,
    /// The 1€ filter's cutoff for a still AP, hertz (default 1; 0 turns the filter
    /// off). See [`OneEuro`].
    pub smooth_min_cutoff_hz: f32,
    /// How fast the 1€ filter's cutoff rises with the AP's speed, hertz per
    /// inter-pupil distance per second (default 10: a jaw opening at 3 IPD/s is
    /// filtered at 31 Hz, almost not at all).
    pub smooth_beta: f32,
}

impl Default for ConcealConfig {
    fn default() -> Self {
        ConcealConfig {
            reset_after: Duration::from_secs(1),
            reset_ease: Duration::from_millis(300),
            outlier_sigmas: 4.0,
            outlier_floor_iod: 1.0,
            max_speed_iod: 6.0,
            pose_floor_deg: 120.0,
            max_pose_speed_deg: 400.0,
            translation_floor: 3.0,
            max_translation_speed: 8.0,
            max_eye_speed: 12.0,
            max_gaze_speed_deg: 600.0,
            variance_alpha: 0.1,
            accept_after: 2,
            max_dt: 1.0 / 15.0,
            camera: None,
            dead_zone_iod: 0.015,
            dead_zone_open: 2.0,
            smooth_min_cutoff_hz: 1.0,
            smooth_beta: 10.0,
        }
    }
}

/// The 1€ filter (Casiez, Roussel and Vogel, "1€ Filter: A Simple Speed-based Low-pass
/// Filter for Noisy Input in Interactive Systems", CHI 2012) on one AP: a first-order
/// low-pass whose cutoff rises with the AP's filtered speed, so that a resting point's
/// jitter is smoothed at `min_cutoff` while a moving one follows with little lag.
/// The tracker's points carry about a pixel of error frame to frame; what of it
/// passes the dead zone shimmers on the avatar without this.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct OneEuro {
    /// The filtered value and its filtered derivative, once started.
    state: Option<(Vec3, Vec3)>,
}

impl OneEuro {
    /// The cutoff of the derivative's own low-pass, hertz (the paper's 1 Hz).
    const DERIVATIVE_CUTOFF_HZ: f32 = 1.0;

    /// Filter `x` arriving `dt` seconds after the last value; `speed_unit` converts
    /// the derivative's length to the units `beta` is given in.
    fn step(&mut self, x: Vec3, dt: f32, min_cutoff: f32, beta: f32, speed_unit: f32) -> Vec3 {
        // The smoothing factor of a first-order low-pass at cutoff `fc` sampled at `dt`.
        let alpha = |fc: f32| 1.0 / (1.0 + 1.0 / (std::f32::consts::TAU * fc * dt));
        let (prev, dprev) = self.state.unwrap_or((x, Vec3::ZERO));
        let d = dprev + alpha(Self::DERIVATIVE_CUTOFF_HZ) * ((x - prev) / dt - dprev);
        let fc = min_cutoff + beta * d.length() / speed_unit;
        let out = prev + alpha(fc) * (x - prev);
        self.state = Some((out, d));
        out
    }
}

/// What the avatar shows: the concealed animation data of the current instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaceState {
    /// APs `δv'` in the source subject's calibration units, model frame.
    pub deltas: [Vec3; NUM_POINTS],
    /// `[roll, pitch, yaw]` degrees.
    pub pose_deg: [f32; 3],
    /// Image position of the eye-corner centroid, pixels.
    pub translation: Vec2,
    /// Pixels per calibration unit.
    pub scale: f32,
    /// Per eye `[yaw, pitch]` degrees relative to the head.
    pub gaze_deg: [[f32; 2]; 2],
    /// Per eye opening, 1 as calibrated.
    pub eye_open: [f32; 2],
}

impl FaceState {
    /// The neutral face: no deformation, frontal, eyes open and straight ahead, at
    /// the given place in the image.
    pub fn neutral(translation: Vec2, scale: f32) -> FaceState {
        FaceState {
            deltas: [Vec3::ZERO; NUM_POINTS],
            pose_deg: [0.0; 3],
            translation,
            scale,
            gaze_deg: [[0.0; 2]; 2],
            eye_open: [1.0; 2],
        }
    }

    fn lerp(&self, to: &FaceState, f: f32) -> FaceState {
        let l = |a: f32, b: f32| a + (b - a) * f;
        FaceState {
            deltas: std::array::from_fn(|i| self.deltas[i].lerp(to.deltas[i], f)),
            pose_deg: std::array::from_fn(|i| l(self.pose_deg[i], to.pose_deg[i])),
            translation: self.translation.lerp(to.translation, f),
            scale: l(self.scale, to.scale),
            gaze_deg: std::array::from_fn(|e| {
                std::array::from_fn(|k| l(self.gaze_deg[e][k], to.gaze_deg[e][k]))
            }),
            eye_open: std::array::from_fn(|e| l(self.eye_open[e], to.eye_open[e])),
        }
    }
}

/// Where the concealment stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// No face frame yet (or since a reset to neutral finished): the avatar waits.
    Waiting,
    /// The latest frame was used.
    Live,
    /// Frames are missing or faceless: the last state is held.
    Holding,
    /// The loss has lasted past [`ConcealConfig::reset_after`]: easing to neutral.
    Resetting,
}

/// Counters of the animation-data check.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MonitorStats {
    /// Face frames whose data was used.
    pub frames_used: u64,
    /// Frames without a face or whose header was unusable.
    pub frames_without_face: u64,
    /// Point values flagged as outliers and replaced by the previous value.
    pub outlier_points: u64,
    /// Point values the sender marked invalid, replaced by the previous value.
    pub invalid_points: u64,
    /// Frames whose head pose or translation was flagged and held.
    pub outlier_poses: u64,
    /// Eases to neutral after a long loss.
    pub resets_to_neutral: u64,
}

/// Per-channel outlier memory: running variance and the run of consistent outliers.
#[derive(Clone, Copy, Debug, Default)]
struct Channel {
    var: f32,
    run: u32,
    pending: Option<Vec3>,
}

impl Channel {
    /// Decide on a new value `new` of a channel shown at `shown`; `floor` is the
    /// change always accepted. Returns the accepted target, or `None` to hold.
    ///
    /// A larger change is held for a frame: if the next one confirms it (it moves the
    /// same way, by a similar amount, instead of coming back) it is real — a jaw that
    /// opens keeps opening — and is accepted; a spike or a burst of random values is
    /// not.
    fn check(&mut self, shown: Vec3, new: Vec3, floor: f32, cfg: &ConcealConfig) -> Option<Vec3> {
        let change = new.distance(shown);
        let threshold = (cfg.outlier_sigmas * self.var.sqrt()).max(floor);
        if change <= threshold {
            self.learn(change, cfg);
            self.run = 0;
            self.pending = None;
            return Some(new);
        }
        let confirms = self.pending.is_some_and(|p| {
            let (a, b) = (p - shown, new - shown);
            let (la, lb) = (a.length(), b.length());
            la > 0.0 && a.dot(b) > 0.9 * la * lb && (0.7 * la..=3.0 * la).contains(&lb)
        });
        self.run = if confirms { self.run + 1 } else { 1 };
        self.pending = Some(new);
        if self.run >= cfg.accept_after {
            self.run = 0;
            self.pending = None;
            // Real motion: the variance learns its level, so that the rest of the
            // movement passes without another frame's wait.
            self.learn(change, cfg);
            return Some(new);
        }
        None
    }

    fn learn(&mut self, change: f32, cfg: &ConcealConfig) {
        self.var = (1.0 - cfg.variance_alpha) * self.var + cfg.variance_alpha * change * change;
    }
}

/// The concealer: frames with their calibration in, the face state to show out.
/// Sans-IO: the caller passes every instant.
#[derive(Debug)]
pub struct Concealer {
    cfg: ConcealConfig,
    /// The state shown, as of the last frame or settle.
    shown: FaceState,
    /// The state when the ease to neutral began.
    ease_from: Option<FaceState>,
    status: Status,
    /// Arrival of the last frame with a usable face.
    last_face_at: Option<Instant>,
    /// Capture time of the last frame with a usable face, microseconds.
    last_capture_us: Option<u64>,
    points: [Channel; NUM_POINTS],
    pose: Channel,
    place: Channel,
    confident: [bool; NUM_POINTS],
    /// The 1€ filter of each point's accepted APs.
    smooth: [OneEuro; NUM_POINTS],
    /// How much of its dead zone each point has, 1 at rest, 0 while it shows an
    /// expression (see [`ConcealConfig::dead_zone_open`]).
    zone: [f32; NUM_POINTS],
    /// Whether any face frame has been used since construction.
    started: bool,
    stats: MonitorStats,
}

/// The non-negative garrote (Breiman 1995) on an AP's length: `d` scaled by
/// `1 − (t / |d|)²`, zero when it is not longer than `t`. Continuous like soft
/// thresholding, but what it takes off a long AP fades (`t² / |d|`): at `t` = 1.5 % of
/// the IPD a 5 % smile keeps 91 % of its length, where soft thresholding would
/// take the full 1.5 % off every moving point.
fn shrink(d: Vec3, t: f32) -> Vec3 {
    let len2 = d.length_squared();
    if len2 <= t * t {
        Vec3::ZERO
    } else {
        d * (1.0 - t * t / len2)
    }
}

/// How long a point's dead zone takes to open or close, seconds: over a few frames,
/// so that what is shown changes smoothly (the garrote's cut fades in or out instead of
/// appearing in one frame).
const ZONE_SWING_S: f32 = 0.1;

/// One frame of a point's dead-zone hysteresis: `zone` (the fraction of the width in
/// force) swings toward 0 once the AP is longer than `open` widths, back toward 1 once
/// it is shorter than one width, and stays between. `open` 0 keeps the zone closed.
fn zone_step(zone: f32, len: f32, width: f32, open: f32, dt: f32) -> f32 {
    let goal = if open <= 0.0 || len < width {
        1.0
    } else if len > open * width {
        0.0
    } else {
        // Between the two: keep going where it was going.
        zone.round()
    };
    let step = dt / ZONE_SWING_S;
    (zone + (goal - zone).clamp(-step, step)).clamp(0.0, 1.0)
}

fn clamp_step(from: Vec3, to: Vec3, max: f32) -> Vec3 {
    let d = to - from;
    let len = d.length();
    if len <= max { to } else { from + d * (max / len) }
}

/// One rate-limited step from `from` toward `to`; a non-finite `to` (a caller's
/// garbage, never the codec's) is held at `from`.
fn clamp_scalar(from: f32, to: f32, max: f32) -> f32 {
    if to.is_finite() {
        from + (to - from).clamp(-max, max)
    } else {
        from
    }
}

impl Concealer {
    /// A concealer that waits for its first frame.
    pub fn new(cfg: ConcealConfig) -> Concealer {
        Concealer {
            cfg,
            shown: FaceState::neutral(Vec2::ZERO, 1.0),
            ease_from: None,
            status: Status::Waiting,
            last_face_at: None,
            last_capture_us: None,
            points: Default::default(),
            pose: Channel::default(),
            place: Channel::default(),
            confident: [false; NUM_POINTS],
            smooth: [OneEuro::default(); NUM_POINTS],
            zone: [1.0; NUM_POINTS],
            started: false,
            stats: MonitorStats::default(),
        }
    }

    /// The configuration in use.
    pub fn config(&self) -> &ConcealConfig {
        &self.cfg
    }

    /// Forget the outlier statistics: a new calibration epoch, or the tracker
    /// restarted. The state shown is kept, so the avatar does not jump; the next frame
    /// is accepted as the new reference (through the rate limit).
    pub fn reset(&mut self) {
        self.points = Default::default();
        self.smooth = [OneEuro::default(); NUM_POINTS];
        self.zone = [1.0; NUM_POINTS];
        self.pose = Channel::default();
        self.place = Channel::default();
        self.last_capture_us = None;
    }

    /// A new calibration epoch whose units are `ratio` times the old ones' size (its
    /// inter-pupil distance over the old one's, in the same physical face): the state
    /// shown is carried over into the new units, and the statistics reset.
    pub fn new_epoch(&mut self, ratio: f32) {
        if ratio.is_finite() && ratio > 0.0 {
            for d in &mut self.shown.deltas {
                *d *= ratio;
            }
            self.shown.scale /= ratio;
            if let Some(from) = &mut self.ease_from {
                for d in &mut from.deltas {
                    *d *= ratio;
                }
                from.scale /= ratio;
            }
        }
        self.reset();
    }

    /// Counters so far.
    pub fn stats(&self) -> MonitorStats {
        self.stats
    }

    /// Where the concealment stands.
    pub fn status(&self) -> Status {
        self.status
    }

    /// Whether each point's shown value comes from the latest frame (`true`) or was
    /// held as low-confidence.
    pub fn confident(&self) -> [bool; NUM_POINTS] {
        self.confident
    }

    /// Take in one frame, delivered in order, that arrived at `now`, with the
    /// calibration of its epoch. Frames without a face count toward the long loss.
    pub fn push(&mut self, frame: &FrameParams, calib: &Calibration, now: Instant) {
        self.settle(now);
        if frame.reset {
            self.reset();
        }
        let Ok(aps) = frame_aps_with(frame, calib, self.cfg.camera) else {
            self.stats.frames_without_face += 1;
            self.confident = [false; NUM_POINTS];
            return;
        };
        let cfg = self.cfg;
        // A face ends any ease to neutral where it stands.
        self.ease_from = None;
        let first = !self.started;
        self.started = true;
        let dt = match self.last_capture_us {
            Some(prev) if frame.capture_time_us > prev => (frame.capture_time_us - prev) as f32 * 1e-6,
            _ => cfg.max_dt,
        }
        .clamp(1.0 / 240.0, cfg.max_dt);
        let ipd = calib.ipd;
        let face_px = frame.scale * ipd;
        if first {
            // Nothing to compare with: take the frame's place and pose as they are and
            // let the expression come in through the rate limit from neutral.
            self.shown = FaceState::neutral(Vec2::from(frame.translation), frame.scale);
            self.shown.pose_deg = frame.pose.to_array();
        }
        let mut next = self.shown;
        // The rigid part first: rotation and place in the image, each checked like the
        // points. The APs are computed under the frame's pose (H = Rᵀ), so a frame
        // whose pose is an outlier has untrustworthy APs too: all are held.
        let pose = Vec3::from(frame.pose.to_array());
        let shown_pose = Vec3::from(self.shown.pose_deg);
        let place = Vec3::new(frame.translation[0], frame.translation[1], 0.0) / face_px.max(1e-6);
        let shown_place = self.shown.translation.extend(0.0) / face_px.max(1e-6);
        let pose_ok = self.pose.check(shown_pose, pose, cfg.pose_floor_deg * dt, &cfg);
        let place_ok = self
            .place
            .check(shown_place, place, cfg.translation_floor * dt, &cfg);
        let rigid_ok = match (pose_ok, place_ok) {
            (Some(p), Some(_)) => {
                next.pose_deg = clamp_step(shown_pose, p, cfg.max_pose_speed_deg * dt).to_array();
                let step = cfg.max_translation_speed * face_px * dt;
                next.translation = clamp_step(
                    self.shown.translation.extend(0.0),
                    Vec3::new(frame.translation[0], frame.translation[1], 0.0),
                    step,
                )
                .truncate();
                let ratio = (cfg.max_translation_speed * dt).exp();
                next.scale = frame
                    .scale
                    .clamp(self.shown.scale / ratio, self.shown.scale * ratio);
                true
            }
            _ => {
                self.stats.outlier_poses += 1;
                false
            }
        };
        let floor = cfg.outlier_floor_iod * ipd * dt;
        let max_step = cfg.max_speed_iod * ipd * dt;
        for i in 0..NUM_POINTS {
            let shown = self.shown.deltas[i];
            self.confident[i] = false;
            if !rigid_ok {
                continue;
            }
            if !aps.valid[i] {
                self.stats.invalid_points += 1;
                continue;
            }
            match self.points[i].check(shown, aps.deltas[i], floor, &cfg) {
                Some(target) => {
                    // The 1€ filter and the dead zone shape what is shown; the
                    // outlier check above judges the data as it came.
                    let target = if cfg.smooth_min_cutoff_hz > 0.0 {
                        self.smooth[i].step(target, dt, cfg.smooth_min_cutoff_hz, cfg.smooth_beta, ipd)
                    } else {
                        target
                    };
                    let width = cfg.dead_zone_iod * ipd;
                    self.zone[i] = zone_step(self.zone[i], target.length(), width, cfg.dead_zone_open, dt);
                    let target = shrink(target, width * self.zone[i]);
                    next.deltas[i] = clamp_step(shown, target, max_step);
                    self.confident[i] = true;
                }
                None => self.stats.outlier_points += 1,
            }
        }
        for e in 0..2 {
            next.eye_open[e] =
                clamp_scalar(self.shown.eye_open[e], frame.eye_open[e], cfg.max_eye_speed * dt);
            for k in 0..2 {
                next.gaze_deg[e][k] = clamp_scalar(
                    self.shown.gaze_deg[e][k],
                    frame.gaze_deg[e][k],
                    cfg.max_gaze_speed_deg * dt,
                );
            }
        }
        self.shown = next;
        self.status = Status::Live;
        self.stats.frames_used += 1;
        self.last_face_at = Some(now);
        self.last_capture_us = Some(frame.capture_time_us);
    }

    /// The state to show at `now`: the latest, held, or easing to neutral after a
    /// long loss.
    pub fn state_at(&mut self, now: Instant) -> &FaceState {
        self.settle(now);
        &self.shown
    }

    /// Apply the passage of time: hold, then after the long-loss delay ease to
    /// neutral and wait.
    fn settle(&mut self, now: Instant) {
        let Some(last) = self.last_face_at else {
            return;
        };
        let idle = now.saturating_duration_since(last);
        if idle <= self.cfg.reset_after {
            if self.status == Status::Live && idle > Duration::from_secs_f32(self.cfg.max_dt) {
                self.status = Status::Holding;
            }
            return;
        }
        let from = *self.ease_from.get_or_insert_with(|| {
            self.stats.resets_to_neutral += 1;
            self.shown
        });
        let neutral = FaceState::neutral(from.translation, from.scale);
        let f = ((idle - self.cfg.reset_after).as_secs_f32() / self.cfg.reset_ease.as_secs_f32().max(1e-6))
            .clamp(0.0, 1.0);
        let smooth = f * f * (3.0 - 2.0 * f);
        self.shown = from.lerp(&neutral, smooth);
        self.confident = [false; NUM_POINTS];
        if f >= 1.0 {
            self.status = Status::Waiting;
            self.ease_from = None;
            self.last_face_at = None;
            self.reset();
        } else {
            self.status = Status::Resetting;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::animate::mp_to_ap::{ViewTransform, frame_aps};
    use facecast_protocol::{PointId, Pose};

    const FPS: f32 = 30.0;

    /// A frame of the generic subject with deformations `deltas` (calibration units)
    /// under `pose`, captured at frame `n` of a 30 fps stream.
    fn frame(n: u64, pose: Pose, deltas: &[Vec3; NUM_POINTS]) -> FrameParams {
        let calib = Calibration::generic();
        let mut p = FrameParams::no_face(n, (n as f64 * 1e6 / FPS as f64) as u64, 0);
        p.face = true;
        p.pose = pose;
        p.translation = [320.0, 240.0];
        p.scale = 110.0 / calib.ipd;
        let view = ViewTransform::new(pose, p.translation, p.scale, &calib);
        p.points = std::array::from_fn(|i| view.to_image(Vec3::from(calib.points[i]) + deltas[i]).to_array());
        p.valid = [true; NUM_POINTS];
        p.eye_open = [1.0; 2];
        p
    }

    /// The defaults without the dead zone and the 1€ filter, for tests of exact values carried through
    /// holds, eases and epochs (the dead zone has its own test).
    fn exact() -> ConcealConfig {
        ConcealConfig {
            dead_zone_iod: 0.0,
            smooth_min_cutoff_hz: 0.0,
            ..ConcealConfig::default()
        }
    }

    fn at(t0: Instant, p: &FrameParams) -> Instant {
        t0 + Duration::from_micros(p.capture_time_us)
    }

    /// A small deterministic generator (no dependency needed for a test's noise).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f32 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 40) as f32 / (1u64 << 24) as f32
        }
        fn signed(&mut self) -> f32 {
            2.0 * self.next() - 1.0
        }
    }

    fn max_point_step(a: &FaceState, b: &FaceState) -> f32 {
        (0..NUM_POINTS)
            .map(|i| a.deltas[i].distance(b.deltas[i]))
            .fold(0.0, f32::max)
    }

    fn max_pose_step(a: &FaceState, b: &FaceState) -> f32 {
        Vec3::from(a.pose_deg).distance(Vec3::from(b.pose_deg))
    }

    /// A slow, real expression and head motion: a smile coming and going, a nod.
    fn truth(n: u64) -> (Pose, [Vec3; NUM_POINTS]) {
        let t = n as f32 / FPS;
        let smile = 4.0 * (0.5 - 0.5 * (t * 2.0).cos());
        let mut d = [Vec3::ZERO; NUM_POINTS];
        d[PointId::MouthRightCorner.index()] = Vec3::new(-smile, -smile * 0.6, 0.0);
        d[PointId::MouthLeftCorner.index()] = Vec3::new(smile, -smile * 0.6, 0.0);
        let pose = Pose {
            roll_deg: 3.0 * t.sin(),
            pitch_deg: 8.0 * (t * 1.3).sin(),
            yaw_deg: 20.0 * (t * 0.7).sin(),
        };
        (pose, d)
    }

    #[test]
    fn wild_bursts_and_invalid_points_never_make_the_avatar_jump() {
        let calib = Calibration::generic();
        let cfg = ConcealConfig::default();
        let bound = cfg.max_speed_iod * calib.ipd / FPS * 1.001;
        let pose_bound = cfg.max_pose_speed_deg / FPS * 1.001;
        let mut c = Concealer::new(cfg);
        let t0 = Instant::now();
        let mut rng = Lcg(7);
        let mut prev: Option<FaceState> = None;
        let mut raw_jump = 0.0f32;
        let mut prev_raw: Option<[Vec3; NUM_POINTS]> = None;
        let mut worst_error_outside_bursts = 0.0f32;
        for n in 0..600u64 {
            let (pose, d) = truth(n);
            let mut p = frame(n, pose, &d);
            let clean = frame_aps(&p, &calib).unwrap().deltas;
            let in_burst = (n / 40) % 2 == 1 && n % 40 < 6;
            if in_burst {
                // 1–6 frames of wild values on a third of the points, a wild pose
                // now and then, and points flagged invalid with garbage in them.
                for i in 0..NUM_POINTS {
                    let r = rng.next();
                    if r < 0.33 {
                        p.points[i][0] += rng.signed() * 120.0;
                        p.points[i][1] += rng.signed() * 120.0;
                    } else if r < 0.5 {
                        p.points[i] = [rng.signed() * 900.0, rng.signed() * 900.0];
                        p.valid[i] = false;
                    }
                }
                if rng.next() < 0.5 {
                    p.pose.yaw_deg += rng.signed() * 60.0;
                    p.pose.roll_deg += rng.signed() * 40.0;
                }
            }
            let raw = frame_aps(&p, &calib).unwrap().deltas;
            if let Some(pr) = prev_raw {
                raw_jump = raw_jump.max(
                    (0..NUM_POINTS)
                        .map(|i| raw[i].distance(pr[i]))
                        .fold(0.0, f32::max),
                );
            }
            prev_raw = Some(raw);
            c.push(&p, &calib, at(t0, &p));
            let s = *c.state_at(at(t0, &p));
            if let Some(pr) = prev {
                assert!(
                    max_point_step(&pr, &s) <= bound,
                    "frame {n}: {} > {bound}",
                    max_point_step(&pr, &s)
                );
                assert!(
                    max_pose_step(&pr, &s) <= pose_bound,
                    "frame {n}: pose step {}",
                    max_pose_step(&pr, &s)
                );
            }
            if !in_burst && n > 60 && n % 40 > 8 {
                let err = (0..NUM_POINTS)
                    .map(|i| s.deltas[i].distance(clean[i]))
                    .fold(0.0, f32::max);
                worst_error_outside_bursts = worst_error_outside_bursts.max(err);
            }
            prev = Some(s);
        }
        // The input did jump: the bound above is the concealment's doing.
        assert!(raw_jump > 5.0 * bound, "raw jump {raw_jump}");
        // And away from the bursts the avatar is back on the clean data.
        assert!(
            worst_error_outside_bursts < 0.02 * calib.ipd,
            "{worst_error_outside_bursts}"
        );
        let st = c.stats();
        assert!(
            st.outlier_points > 0 && st.invalid_points > 0 && st.outlier_poses > 0,
            "{st:?}"
        );
    }

    #[test]
    fn lost_packets_are_held_then_eased() {
        let calib = Calibration::generic();
        let cfg = exact();
        let mut c = Concealer::new(cfg);
        let t0 = Instant::now();
        let mut prev: Option<FaceState> = None;
        let mut held_checked = false;
        for n in 0..200u64 {
            let (pose, mut d) = truth(n);
            // A jaw drop of 0.3 IPD during a 15-frame loss: the avatar sees it only
            // when the packets resume.
            if n >= 100 {
                d[PointId::LowerLipCenter.index()].y += 0.3 * calib.ipd;
            }
            let p = frame(n, pose, &d);
            if (90..105).contains(&n) {
                let s = *c.state_at(at(t0, &p));
                if let Some(pr) = prev {
                    assert_eq!(pr.deltas, s.deltas, "frame {n}: held");
                    held_checked = true;
                }
                continue;
            }
            c.push(&p, &calib, at(t0, &p));
            let s = *c.state_at(at(t0, &p));
            if let Some(pr) = prev {
                let bound = cfg.max_speed_iod * calib.ipd * cfg.max_dt * 1.001;
                assert!(max_point_step(&pr, &s) <= bound, "frame {n}");
            }
            prev = Some(s);
        }
        assert!(held_checked);
        let s = prev.unwrap();
        let (_, d) = truth(199);
        let err = s.deltas[PointId::LowerLipCenter.index()].y - d[PointId::LowerLipCenter.index()].y;
        assert!(
            (err - 0.3 * calib.ipd).abs() < 0.01 * calib.ipd,
            "the jaw arrived after the loss: {err}"
        );
    }

    #[test]
    fn a_real_jaw_opening_over_100ms_is_followed_within_two_frames() {
        let calib = Calibration::generic();
        let mut c = Concealer::new(ConcealConfig::default());
        let t0 = Instant::now();
        let amplitude = 0.4 * calib.ipd;
        let jaw = |n: u64| {
            // Opens over 100 ms (3 frames) from frame 30, smoothstep in time.
            let f = ((n as f32 - 30.0) / 3.0).clamp(0.0, 1.0);
            amplitude * f * f * (3.0 - 2.0 * f)
        };
        let mut lag_ok = true;
        let mut held = 0;
        for n in 0..60u64 {
            let mut d = [Vec3::ZERO; NUM_POINTS];
            for k in [
                PointId::LowerLipLeft,
                PointId::LowerLipCenter,
                PointId::LowerLipRight,
            ] {
                d[k.index()].y = jaw(n);
            }
            let p = frame(
                n,
                Pose {
                    yaw_deg: 10.0,
                    ..Pose::FRONTAL
                },
                &d,
            );
            c.push(&p, &calib, at(t0, &p));
            let s = c.state_at(at(t0, &p));
            let shown = s.deltas[PointId::LowerLipCenter.index()].y;
            // Within two frames: the shown value is at least where the truth was two
            // frames ago, give or take 2 % of the opening.
            let two_ago = jaw(n.saturating_sub(2));
            if shown < two_ago - 0.02 * amplitude {
                lag_ok = false;
            }
            if !c.confident()[PointId::LowerLipCenter.index()] {
                held += 1;
            }
        }
        assert!(lag_ok);
        assert!(held <= 1, "the opening waited {held} frames for confirmation");
        let s = c.state_at(t0 + Duration::from_millis(2000 - 1000));
        // The opening, far beyond two dead-zone widths, opened the zone: shown whole.
        assert!((s.deltas[PointId::LowerLipCenter.index()].y - amplitude).abs() < 0.01 * amplitude);
    }

    #[test]
    fn the_dead_zone_holds_a_resting_face_still_and_keeps_an_expression() {
        let calib = Calibration::generic();
        // The zone alone: the 1€ filter has its own test.
        let cfg = ConcealConfig {
            smooth_min_cutoff_hz: 0.0,
            ..ConcealConfig::default()
        };
        let width = cfg.dead_zone_iod * calib.ipd;
        let smile = 0.08 * calib.ipd;
        let corner = PointId::MouthLeftCorner.index();
        let t0 = Instant::now();
        let mut rng = Lcg(11);
        let (mut with, mut without) = (
            Concealer::new(cfg),
            Concealer::new(ConcealConfig {
                dead_zone_iod: 0.0,
                ..cfg
            }),
        );
        let (mut rest_with, mut rest_without) = (0.0f32, 0.0f32);
        for n in 0..120u64 {
            // A tracker's noise on every point, well inside the dead zone; from frame
            // 60 the left mouth corner smiles out by 8 % of the IPD.
            let mut d: [Vec3; NUM_POINTS] = std::array::from_fn(|_| {
                Vec3::new(rng.signed(), rng.signed(), 0.0) * (0.6 * width / std::f32::consts::SQRT_2)
            });
            if n >= 60 {
                d[corner].x += smile;
            }
            let p = frame(n, Pose::FRONTAL, &d);
            for (c, rest) in [(&mut with, &mut rest_with), (&mut without, &mut rest_without)] {
                c.push(&p, &calib, at(t0, &p));
                let s = c.state_at(at(t0, &p));
                if (20..60).contains(&n) {
                    *rest = rest.max((0..NUM_POINTS).map(|i| s.deltas[i].length()).fold(0.0, f32::max));
                }
            }
        }
        assert_eq!(rest_with, 0.0, "the resting face moved");
        assert!(
            rest_without > 0.3 * width,
            "the noise did not reach the avatar without the dead zone: {rest_without}"
        );
        let end = |c: &mut Concealer| c.state_at(t0 + Duration::from_secs(4)).deltas[corner].x;
        let (a, b) = (end(&mut with), end(&mut without));
        // The smile, beyond two widths, opened the corner's zone: it is shown whole.
        assert!(
            (b - a).abs() < 1e-4 * calib.ipd,
            "shortened by {} (smile {smile})",
            b - a
        );
    }

    #[test]
    fn without_hysteresis_the_garrote_shortens_a_held_expression() {
        let calib = Calibration::generic();
        let cfg = ConcealConfig {
            smooth_min_cutoff_hz: 0.0,
            dead_zone_open: 0.0,
            ..ConcealConfig::default()
        };
        let width = cfg.dead_zone_iod * calib.ipd;
        let smile = 0.08 * calib.ipd;
        let corner = PointId::MouthLeftCorner.index();
        let t0 = Instant::now();
        let (mut with, mut without) = (
            Concealer::new(cfg),
            Concealer::new(ConcealConfig {
                dead_zone_iod: 0.0,
                ..cfg
            }),
        );
        let mut d = [Vec3::ZERO; NUM_POINTS];
        for n in 0..60u64 {
            d[corner].x = if n >= 10 { smile } else { 0.0 };
            let p = frame(n, Pose::FRONTAL, &d);
            with.push(&p, &calib, at(t0, &p));
            without.push(&p, &calib, at(t0, &p));
        }
        // At the last frame (a second later the long-loss reset would begin).
        let last = t0 + Duration::from_micros(frame(59, Pose::FRONTAL, &d).capture_time_us);
        let end = |c: &mut Concealer| c.state_at(last).deltas[corner];
        let (a, b) = (end(&mut with), end(&mut without));
        // The garrote takes width² / |AP| off the AP's length (0.28 % of the IPD here).
        let taken = b.length() - a.length();
        let expect = width * width / b.length();
        assert!(
            (taken - expect).abs() < 0.05 * expect,
            "shortened by {taken}, garrote {expect}"
        );
    }

    #[test]
    fn the_dead_zone_opens_beyond_two_widths_and_closes_within_one() {
        let width = 1.0;
        let dt = 1.0 / 30.0;
        let mut zone = 1.0;
        // Noise up to two widths keeps it closed.
        for len in [0.5, 1.5, 1.9, 0.2, 1.99] {
            zone = zone_step(zone, len, width, 2.0, dt);
            assert_eq!(zone, 1.0);
        }
        // An expression beyond two widths opens it over 0.1 s (three frames at 30 fps),
        // and it stays open while the expression eases back down to one width...
        let mut opened = Vec::new();
        for len in [2.5, 3.0, 2.0, 1.5, 1.2] {
            zone = zone_step(zone, len, width, 2.0, dt);
            opened.push(zone);
        }
        assert!(opened[0] > 0.0 && opened[0] < 1.0, "{opened:?}");
        assert!(opened[2..].iter().all(|&z| z == 0.0), "{opened:?}");
        // ... and closes again over 0.1 s once it is within one width.
        zone = zone_step(zone, 0.5, width, 2.0, dt);
        assert!(zone > 0.0 && zone < 1.0);
        for _ in 0..3 {
            zone = zone_step(zone, 0.5, width, 2.0, dt);
        }
        assert_eq!(zone, 1.0);
        // Off: always closed.
        assert_eq!(zone_step(1.0, 5.0, width, 0.0, dt), 1.0);
    }

    #[test]
    fn the_one_euro_filter_steadies_a_jittering_point_and_follows_a_fast_one() {
        let calib = Calibration::generic();
        let off = ConcealConfig {
            dead_zone_iod: 0.0,
            smooth_min_cutoff_hz: 0.0,
            ..ConcealConfig::default()
        };
        let on = ConcealConfig {
            smooth_min_cutoff_hz: ConcealConfig::default().smooth_min_cutoff_hz,
            ..off
        };
        let brow = PointId::LeftBrowMiddle.index();
        let (rest, raise) = (0.03 * calib.ipd, 0.12 * calib.ipd);
        let t0 = Instant::now();
        let mut rng = Lcg(5);
        let (mut filtered, mut raw) = (Concealer::new(on), Concealer::new(off));
        let (mut jitter_on, mut jitter_off) = (0.0f32, 0.0f32);
        let mut last = [0.0f32; 2];
        let mut followed_at = None;
        for n in 0..100u64 {
            // A brow held 3 % raised with a tracker's jitter on it, then raised to 12 %
            // over 100 ms at frame 60.
            let mut d = [Vec3::ZERO; NUM_POINTS];
            let lift = rest + (raise - rest) * ((n as f32 - 60.0) / 3.0).clamp(0.0, 1.0);
            d[brow].y = -lift + rng.signed() * 0.01 * calib.ipd;
            let p = frame(n, Pose::FRONTAL, &d);
            for (k, c) in [&mut filtered, &mut raw].into_iter().enumerate() {
                c.push(&p, &calib, at(t0, &p));
                let y = c.state_at(at(t0, &p)).deltas[brow].y;
                if (30..60).contains(&n) {
                    let j = (y - last[k]).abs();
                    if k == 0 {
                        jitter_on += j;
                    } else {
                        jitter_off += j;
                    }
                }
                last[k] = y;
                if k == 0 && n >= 60 && followed_at.is_none() && -y > raise - 0.1 * (raise - rest) {
                    followed_at = Some(n);
                }
            }
        }
        assert!(
            jitter_on < 0.4 * jitter_off,
            "frame-to-frame motion at rest {jitter_on} with the filter, {jitter_off} without"
        );
        // The raise ends at frame 63; the filtered brow is within 10 % of it by frame 66.
        let at_frame = followed_at.expect("the filtered brow reaches the raise");
        assert!(at_frame <= 66, "the raise was followed at frame {at_frame}");
    }

    #[test]
    fn shrink_is_the_garrote() {
        assert_eq!(shrink(Vec3::new(0.3, 0.4, 0.0), 0.5), Vec3::ZERO);
        assert_eq!(shrink(Vec3::new(3.0, 4.0, 0.0), 0.0), Vec3::new(3.0, 4.0, 0.0));
        // |d| = 5, t = 1: scaled by 1 − 1/25.
        let s = shrink(Vec3::new(3.0, 4.0, 0.0), 1.0);
        assert!((s - Vec3::new(2.88, 3.84, 0.0)).length() < 1e-6);
        // Continuous at the threshold.
        assert!(shrink(Vec3::new(0.0, 1.001, 0.0), 1.0).length() < 0.003);
    }

    #[test]
    fn a_long_loss_eases_to_neutral_within_1_5_s() {
        let calib = Calibration::generic();
        let mut c = Concealer::new(exact());
        let t0 = Instant::now();
        let mut d = [Vec3::ZERO; NUM_POINTS];
        d[PointId::LowerLipCenter.index()].y = 15.0;
        d[PointId::MouthLeftCorner.index()].x = 5.0;
        let pose = Pose {
            roll_deg: 10.0,
            pitch_deg: -12.0,
            yaw_deg: 25.0,
        };
        let mut last = t0;
        for n in 0..30u64 {
            let mut p = frame(n, pose, &d);
            p.eye_open = [0.4, 0.6];
            p.gaze_deg = [[10.0, -5.0]; 2];
            last = at(t0, &p);
            c.push(&p, &calib, last);
        }
        // Faceless frames keep arriving: that is a loss of the face all the same.
        for n in 30..40u64 {
            let p = FrameParams::no_face(n, (n as f64 * 1e6 / 30.0) as u64, 0);
            c.push(&p, &calib, at(t0, &p));
        }
        let held = *c.state_at(last + Duration::from_millis(900));
        assert!(
            held.deltas[PointId::LowerLipCenter.index()].y > 14.0,
            "still held at 0.9 s"
        );
        assert_eq!(c.status(), Status::Holding);
        let s = *c.state_at(last + Duration::from_millis(1500));
        assert_eq!(c.status(), Status::Waiting);
        assert!(s.deltas.iter().all(|d| d.length() < 1e-4));
        assert!(s.pose_deg.iter().all(|a| a.abs() < 1e-4));
        assert_eq!(s.eye_open, [1.0; 2]);
        assert_eq!(s.gaze_deg, [[0.0; 2]; 2]);
        assert_eq!(c.stats().resets_to_neutral, 1);
        // The ease itself has no jump: sampled at 60 Hz it moves a little each time.
        let mut c2 = Concealer::new(exact());
        for n in 0..30u64 {
            let p = frame(n, pose, &d);
            c2.push(&p, &calib, at(t0, &p));
        }
        let mut prev = *c2.state_at(last);
        for k in 1..=120 {
            let s = *c2.state_at(last + Duration::from_secs_f32(k as f32 / 60.0));
            assert!(max_point_step(&prev, &s) < 0.05 * calib.ipd);
            prev = s;
        }
    }

    #[test]
    fn a_new_epoch_in_other_units_carries_the_face_over() {
        let mm = Calibration::generic();
        let mut px = Calibration::generic();
        px.epoch = 4;
        for p in &mut px.points {
            for v in p.iter_mut() {
                *v *= 1.75;
            }
        }
        px.ipd *= 1.75;
        let t0 = Instant::now();
        let mut c = Concealer::new(exact());
        let mut d = [Vec3::ZERO; NUM_POINTS];
        d[PointId::LowerLipCenter.index()].y = 10.0;
        for n in 0..20u64 {
            let p = frame(n, Pose::FRONTAL, &d);
            c.push(&p, &mm, at(t0, &p));
        }
        c.new_epoch(px.ipd / mm.ipd);
        let shown = c.state_at(t0 + Duration::from_millis(700)).deltas[PointId::LowerLipCenter.index()].y;
        assert!((shown - 17.5).abs() < 1e-3, "{shown}");
    }

    #[test]
    fn non_finite_eyes_from_a_caller_are_held() {
        let calib = Calibration::generic();
        let mut c = Concealer::new(ConcealConfig::default());
        let t0 = Instant::now();
        let mut p = frame(0, Pose::FRONTAL, &[Vec3::ZERO; NUM_POINTS]);
        p.eye_open = [0.5, 0.5];
        c.push(&p, &calib, at(t0, &p));
        let mut q = frame(1, Pose::FRONTAL, &[Vec3::ZERO; NUM_POINTS]);
        q.eye_open = [f32::NAN, f32::INFINITY];
        q.gaze_deg = [[f32::NAN, 1.0], [0.0, f32::NEG_INFINITY]];
        c.push(&q, &calib, at(t0, &q));
        let s = c.state_at(at(t0, &q));
        assert!(
            s.eye_open
                .iter()
                .chain(s.gaze_deg.iter().flatten())
                .all(|v| v.is_finite()),
            "{s:?}"
        );
    }
}
