//! [`Tracker`]: the whole of section 2 as one state machine with the rav1e-like shape of
//! the project's stages (STYLE.md, point 2): a frame with its capture time goes in,
//! [`FrameParams`] come out together with the tracker's [`Status`] as a value, and the
//! [`Calibration`] whenever a new epoch is issued. It never reads the clock.
//!
//! Configuration ([`TrackerConfig`]) is read-only; everything that evolves (filters,
//! jets, pose, calibration) is tracker state.
//!
//! # Loss and reset rule
//! - One pupil missing: a wink, or glare on glasses (recognised by a near-white dark
//!   field at the pupil). The pupil is inferred from the face model and marked invalid;
//!   a wink reads eye-open 0, glare keeps the last eye-open value.
//! - Both pupils missing while the rigid features still match their calibrated jets: a
//!   blink. The face stays, both eyes read 0, up to [`TrackerConfig::blink_max_s`].
//! - Both pupils missing longer, or the rigid features no longer matching, or fewer than
//!   half of the points inside the frame (the face leaving it), or the frame blank: the
//!   face is lost and `face: false` is reported, without invented positions.
//! - The face is re-acquired from the first frame that shows a pupil pair. Within
//!   [`TrackerConfig::reset_after_s`] of the loss the calibration is kept (features are
//!   re-detected with the subject's own calibrated jets); after a longer loss the
//!   tracker resets (`reset: true`) and calibrates again under a new epoch (paper,
//!   section 6: "automatically reset to the initial condition and start over").

use facecast_protocol::pose::rotation;
use facecast_protocol::{Calibration, Epoch, FrameParams, GrayFrame, NUM_POINTS};
use glam::{Mat2, Vec2, Vec3};

use crate::calibrate::{CalibConfig, Calibrated, Calibrator};
use crate::error::TrackError;
use crate::features::{self, ContourParams, FeatureConfig, FeatureTracks, ModelJets, Similarity};
use crate::fields::{Fields, Pyramid};
use crate::gabor::Bank;
use crate::gaze;
use crate::glint;
use crate::jet::Jet;
use crate::kalman::{Kalman, KalmanConfig};
use crate::pose::{self, PoseFilter, PoseFit};
use crate::pupil::{self, Pupil, PupilConfig};
use crate::surface::{self, PointBanks};
use crate::verify::{self, VerifyConfig};

/// Everything the tracker is told and never changes.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackerConfig {
    /// Pupil candidates and pairing.
    pub pupil: PupilConfig,
    /// The pupils' Kalman filters.
    pub pupil_kalman: KalmanConfig,
    /// The feature points' filters and jet matching.
    pub features: FeatureConfig,
    /// Confidence verification.
    pub verify: VerifyConfig,
    /// Automatic calibration.
    pub calib: CalibConfig,
    /// The model-jet bunch for the initial detection (by default the shipped one,
    /// [`ModelJets::builtin`]); without it the features start where the generic
    /// anthropometric layout puts them.
    pub model: Option<ModelJets>,
    /// How far the initial detection may move a point from the layout's guess, as a
    /// fraction of the inter-pupil distance.
    pub detect_reach: f32,
    /// A pupil pair becomes a face only when the rigid points found around it (eye
    /// corners and nostrils) match their jets at least this well on average: a
    /// pair of bright spots that are not a face's pupils (a pupil and a glint at the
    /// frame's edge, glare) has no face around it.
    pub acquire_min_similarity: f32,
    /// How many pupil pairs, best first, an acquisition tries as a face.
    pub acquire_pairs: usize,
    /// Per frame, the factor by which an inferred point's held deformation shrinks
    /// towards the neutral face.
    pub held_offset_decay: f32,
    /// Longest time both pupils may be missing as a blink before the face counts as
    /// lost, seconds.
    pub blink_max_s: f32,
    /// A loss longer than this resets the tracker and its calibration, seconds.
    pub reset_after_s: f32,
    /// Frames with an image but no bright-pupil candidate pair, from the start, before
    /// the camera is reported as not active-IR.
    pub no_ir_frames: u32,
    /// Radius of the eyeball (its centre of rotation to the pupil), millimetres of a
    /// 63 mm inter-pupil distance: the training subjects' mean, 0.242 IPD (checked by
    /// `sender/tests/learn.rs`). The anatomical 12 mm read every pixel of pose error
    /// as 27 % more degrees of gaze (`docs/tracker.md`, "Gaze under head rotation").
    pub eyeball_radius_mm: f32,
    /// Whether the corneal glints correct the gaze where the head is turned (see
    /// [`TrackerConfig::glint_ramp_deg`]); off, the gaze is the pupil within the
    /// fitted eye alone.
    pub glint_gaze: bool,
    /// The head turn (`√(yaw² + pitch²)` of the fit, degrees) over which the glint's
    /// correction of the gaze comes in, from none to all of it. Near the calibrated
    /// frontal pose the fitted eyeball sits where calibration put it, and the glint
    /// gaze, whose lever is half the eyeball's and which takes the head's orientation
    /// error whole, only adds noise (`gaze`, `glasses`, `occlusion` worse at full
    /// weight); the fit's centre slides off as the features do at ±30° (docs/tracker.md,
    /// "Gaze from the corneal glint").
    pub glint_ramp_deg: [f32; 2],
    /// Distance from the pupil to the cornea's centre of curvature (where the glint
    /// images), millimetres of a 63 mm inter-pupil distance: the lever of the
    /// pupil-minus-glint vector, learned from the training subjects' images
    /// (`sender/tests/learn.rs`, like the eyeball's radius).
    pub glint_lever_mm: f32,
    /// Time from the bright (even) field to the frame's instant (the odd field), s.
    pub field_lag_s: f32,
    /// The camera, when known: the calibration is then metric (see
    /// [`facecast_protocol::camera`]), for a receiver that inverts the pinhole.
    pub camera: Option<facecast_protocol::Pinhole>,
    /// Report each jet point, and fit the pose to it, less its patch's parallax under
    /// the fitted pitch ([`crate::parallax`]); off only to learn the patch depths and for
    /// the diagnostics' "before".
    pub patch_parallax: bool,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        TrackerConfig {
            pupil: PupilConfig::default(),
            pupil_kalman: KalmanConfig {
                accel_std: 4000.0,
                meas_std: 0.35,
            },
            features: FeatureConfig::default(),
            verify: VerifyConfig::default(),
            calib: CalibConfig::default(),
            model: ModelJets::builtin().ok(),
            detect_reach: 0.15,
            acquire_min_similarity: 0.6,
            held_offset_decay: 0.85,
            acquire_pairs: 3,
            blink_max_s: 0.6,
            reset_after_s: 3.0,
            no_ir_frames: 30,
            eyeball_radius_mm: 15.2,
            glint_gaze: true,
            glint_ramp_deg: [10.0, 25.0],
            glint_lever_mm: 7.75,
            field_lag_s: 1.0 / 60.0,
            camera: None,
            patch_parallax: true,
        }
    }
}

/// What the tracker is doing, reported with every frame.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum Status {
    /// No face yet: looking for a pupil pair.
    Searching,
    /// A face was found and the first frontal frames are being collected.
    Calibrating {
        /// Frames collected.
        frames: usize,
        /// Frames needed.
        needed: usize,
    },
    /// Tracking a calibrated face.
    Tracking,
    /// The face was lost this long ago.
    Lost {
        /// Seconds since the loss.
        seconds: f32,
    },
    /// The tracker restarted after a long loss with this frame and calibrates anew.
    Reset,
    /// No bright-pupil difference between the fields in any frame so far: this is not
    /// an active-IR camera (or no eyes were ever in view). See [`Status::advice`].
    NotActiveIr {
        /// Frames seen without a pupil pair.
        frames: u32,
    },
}

impl Status {
    /// What a user should do about this status, if anything.
    pub fn advice(&self) -> Option<&'static str> {
        match self {
            Status::NotActiveIr { .. } => Some(
                "no bright-pupil difference between the even and odd fields: this looks like an ordinary \
                 camera. The tracker needs an interlaced IR camera whose inner LED ring lights the even \
                 field and outer ring the odd field (paper, section 2.1); without one, use the simulated \
                 camera (--source sim).",
            ),
            Status::Lost { .. } => {
                Some("the face is out of view or covered; it is re-acquired when it returns")
            }
            _ => None,
        }
    }
}

/// The tracker's answer for one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackOutput {
    /// The frame's parameters (`face: false` when there is none).
    pub params: FrameParams,
    /// What the tracker is doing.
    pub status: Status,
    /// A new calibration, on the frame that issues its epoch.
    pub calibration: Option<Calibration>,
}

/// Rigid points (they move with the head, not with expression): the loss test asks
/// whether these still look like the calibrated face.
const RIGID: [usize; 10] = [0, 2, 3, 5, 6, 7, 8, 9, 12, 13];

/// The points whose match against the bunch makes a pupil pair a face: eye corners and
/// nostrils. Not the brow ends: the bunch is learned on simulated brows (broad dark
/// bands), and on a real face's thin brow it scores −0.21–0.23 at the truth while a hair
/// fringe above scores up to 0.8, so a test that counts the brows accepts a real face
/// only when they land on the wrong spot (`sender/tests/real_face.rs`,
/// docs/tracker.md "A real face").
const ACQUIRE: [usize; 6] = [6, 7, 8, 9, 12, 13];

/// The rigid points a blink leaves alone (brow ends, nostrils): closing lids change the
/// eye corners' patches, so whether the face is still there while both pupils are gone
/// is judged by these.
const UNSEEN_CORNER_WEIGHT: f32 = 0.1;
const STEADY: [usize; 6] = [0, 2, 3, 5, 12, 13];

/// Widest a tracked pupil's blob may be, in calibrated pupil radii, while it shows less
/// height than at calibration: wider, it is a moving lid's edge (see [`Tracker::step`];
/// tracked pupils on the shipped scripts measure at most 1.16 radii, a lid's edge 2.5–3.3).
const LID_EDGE_WIDTH: f32 = 1.5;

/// The points whose jets give the head's motion while neither pupil is seen: the brows'
/// inner ends and the nostrils, which a blink leaves alone and which are measured from
/// their own tracks (the brows' outer ends take their place along the brow from the
/// face model, and closing lids change the eye corners' patches).
const BLINK_RIGID: [usize; 4] = [2, 3, 12, 13];

/// The largest difference between the two eyes' gaze angles, degrees, at which a face's
/// first frame is taken as looking straight ahead ([`gaze::pupils_ahead`]).
const CONJUGATE_DEG: f32 = 5.0;

/// Weight of each point in the pose fit: eye corners and nostrils move only with the
/// head; brow ends and mouth corners less so; contour points and pupils not at all.
const POSE_WEIGHTS: [f32; NUM_POINTS] = [
    0.5, 0.1, 0.5, 0.5, 0.1, 0.5, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.3, 0.05, 0.05, 0.05, 0.3, 0.05,
    0.05, 0.05,
];

/// Whether at least `fraction` of the points lie inside a `w × h` frame. Acquisition
/// asks for more of the face than tracking keeps (hysteresis at the frame's edge).
fn inside_fraction(points: &[Vec2; NUM_POINTS], w: usize, h: usize, fraction: f32) -> bool {
    let inside = points
        .iter()
        .filter(|p| p.x >= 0.0 && p.y >= 0.0 && p.x < w as f32 && p.y < h as f32)
        .count();
    inside as f32 >= fraction * NUM_POINTS as f32
}

#[derive(Clone, Debug)]
struct Face {
    pupils: [Kalman; 2],
    features: FeatureTracks,
    filter: PoseFilter,
    fit: PoseFit,
    offsets: [Vec2; NUM_POINTS],
    /// Frames since each point's deformation was last measured (0: it was, last frame).
    held: [u32; NUM_POINTS],
    eye_open: [f32; 2],
    gaze: [[f32; 2]; 2],
    both_missing_since: Option<u64>,
    calibrator: Option<Calibrator>,
    /// Mean of each eye's two corners in the last frame, pixels.
    corner_mean: [Vec2; 2],
    /// The eye corners' velocity in the last frame, pixels per second.
    head_vel: Vec2,
    /// Running mean of the [`STEADY`] points' jet similarity while both pupils show.
    sim_norm: f32,
    /// Running mean of the pose fit's residual while both pupils show, pixels.
    rms_norm: f32,
    /// Per eye, the running mean of the glint gaze less the pupil-based one (less its
    /// calibrated zero), degrees `[yaw, pitch]`: what the fitted eyeball's place is off.
    glint_bias: [[f32; 2]; 2],
    /// Per eye, the sum and count of that difference over the calibration frames.
    glint_cal: [([f32; 2], u32); 2],
}

#[derive(Clone, Debug)]
enum State {
    Searching,
    Active(Box<Face>),
    Lost { since_us: u64 },
}

/// Head yaw, degrees, from which the far eye's unseen pupil is taken as hidden by the
/// turn rather than shut (see `Tracker::step`).
const FAR_EYE_YAW_DEG: f32 = 20.0;
/// Beyond this yaw the eyes' widths are not checked against the calibrated layout
/// (`verify`, `max_eye_width_change`): the far eye's width then hangs on its corners'
/// depth, which a frontal calibration does not measure (`head_motion`, to ±30°: its
/// gaze 2.54 → 2.85° rms with the check at every yaw).
const EYE_WIDTH_MAX_YAW_DEG: f32 = 25.0;

/// How far (frame pixels) the calibration must have moved a point from where its filter
/// tracks it for the filter and last jet to restart there: a smaller move is within the
/// jets' noise, and a restart would only throw the filter's velocity away.
const CALIBRATION_MOVE_PX: f32 = 0.5;

/// The weight of a frame's glint reading in the running glint bias (a time constant of
/// five frames: each reading is 0.2–0.3 px of pupil and glint error, 1–1.5°).
const GLINT_ALPHA: f32 = 0.2;

/// Per frame without a glint reading, the factor the glint bias shrinks by.
const GLINT_DECAY: f32 = 0.9;

/// A glint gaze further than this from the pupil-based one (degrees, after its
/// calibrated zero) is not a glint of this eye: glare, a lid's edge.
const GLINT_GATE_DEG: f32 = 10.0;

/// An eye-open reading above which a pupil's blob is taken to have glare joined to it:
/// the lids do not open a quarter wider than at the neutral calibration.
const OVERSIZE_OPEN: f32 = 1.25;

/// The active-IR face tracker.
#[derive(Clone, Debug)]
pub struct Tracker {
    cfg: TrackerConfig,
    fields: Fields,
    pyr: Pyramid,
    bank: Option<Bank>,
    /// The tracking frames' kernels, posed per point ([`crate::surface`]).
    banks: PointBanks,
    size: Option<(usize, usize)>,
    sequence: u64,
    last_time_us: Option<u64>,
    last_epoch: Epoch,
    calibrated: Option<Calibrated>,
    /// Before calibration: the generic layout nodded so that the acquisition frame is
    /// level in pitch ([`pose::nodded`]), the rule the calibration then applies.
    provisional: Option<Calibration>,
    reference: Option<[Jet; NUM_POINTS]>,
    state: State,
    frames_without_pupils: u32,
    ever_pupils: bool,
    /// The last frame's reported points put by something other than their jets (see
    /// [`Tracker::placed`]).
    placed: [bool; NUM_POINTS],
}

impl Tracker {
    /// A tracker with nothing seen yet.
    pub fn new(cfg: TrackerConfig) -> Tracker {
        Tracker {
            cfg,
            fields: Fields::default(),
            pyr: Pyramid::default(),
            bank: None,
            banks: PointBanks::default(),
            size: None,
            sequence: 0,
            last_time_us: None,
            last_epoch: 0,
            calibrated: None,
            provisional: None,
            reference: None,
            state: State::Searching,
            frames_without_pupils: 0,
            ever_pupils: false,
            placed: [false; NUM_POINTS],
        }
    }

    /// The current calibration, if the subject has been calibrated.
    pub fn calibration(&self) -> Option<&Calibration> {
        self.calibrated.as_ref().map(|c| &c.calibration)
    }

    /// Which of the last frame's reported points were put by something other than their
    /// jets: a nodded head's brow inner end across the brow by its band
    /// ([`features::brow_inner_ends_on_band`]), and on a turned head the far brow's outer
    /// end, the far nostril and the near eye's inner corner at the face model's place
    /// ([`features::far_point_to_model`]). Such a point takes no patch-parallax
    /// correction, so the patch depths are learned without it (the `learn` test).
    pub fn placed(&self) -> [bool; NUM_POINTS] {
        self.placed
    }

    /// The last frame's unfiltered pose fit (the one gaze is solved under) while a face
    /// is tracked; for diagnostics against the simulator's truth.
    pub fn last_fit(&self) -> Option<PoseFit> {
        match &self.state {
            State::Active(face) => Some(face.fit),
            _ => None,
        }
    }

    /// Track one frame. `frame.capture_time_us` is its (odd field's) instant.
    ///
    /// # Errors
    /// [`TrackError::FrameSize`] for a frame that has no two fields (odd height, too
    /// small, wrong buffer size) and [`TrackError::SizeChanged`] when the size changes
    /// mid-stream. Frames without a face are not errors.
    pub fn track(&mut self, frame: &GrayFrame) -> Result<TrackOutput, TrackError> {
        if let Some((w, h)) = self.size
            && (w, h) != (frame.width, frame.height)
        {
            return Err(TrackError::SizeChanged {
                was_w: w,
                was_h: h,
                width: frame.width,
                height: frame.height,
            });
        }
        self.fields.split(frame)?;
        self.size = Some((frame.width, frame.height));
        let t = frame.capture_time_us;
        let dt = match self.last_time_us {
            Some(l) if t > l => ((t - l) as f32 * 1e-6).min(0.5),
            _ => 1.0 / 30.0,
        };
        self.last_time_us = Some(t);
        let seq = self.sequence;
        self.sequence += 1;
        let (dark_mean, dark_std) = self.fields.dark_stats();
        // A frame with no picture (black, saturated, lens cap) has no face.
        let blank = dark_std < 1.5;
        let state = std::mem::replace(&mut self.state, State::Searching);
        let out = match state {
            State::Active(face) if !blank => self.step(*face, seq, t, dt, dark_mean),
            State::Active(_) => {
                self.state = State::Lost { since_us: t };
                self.no_face(seq, t, Status::Lost { seconds: 0.0 })
            }
            State::Searching => self.search(seq, t, None, blank),
            State::Lost { since_us } => self.search(seq, t, Some(since_us), blank),
        };
        Ok(out)
    }

    fn epoch(&self) -> Epoch {
        self.calibrated.as_ref().map_or(0, |c| c.calibration.epoch)
    }

    fn layout(&self) -> Calibration {
        match (&self.calibrated, &self.provisional) {
            (Some(c), _) => c.calibration.clone(),
            (None, Some(p)) => p.clone(),
            (None, None) => Calibration::generic(),
        }
    }

    fn no_face(&self, seq: u64, t: u64, status: Status) -> TrackOutput {
        TrackOutput {
            params: FrameParams::no_face(seq, t, self.epoch()),
            status,
            calibration: None,
        }
    }

    fn search(&mut self, seq: u64, t: u64, lost_since: Option<u64>, blank: bool) -> TrackOutput {
        let waiting = |me: &Tracker| match lost_since {
            Some(s) => Status::Lost {
                seconds: t.saturating_sub(s) as f32 * 1e-6,
            },
            None if !me.ever_pupils && me.frames_without_pupils >= me.cfg.no_ir_frames => {
                Status::NotActiveIr {
                    frames: me.frames_without_pupils,
                }
            }
            None => Status::Searching,
        };
        let keep_state = |me: &mut Tracker| {
            me.state = match lost_since {
                Some(s) => State::Lost { since_us: s },
                None => State::Searching,
            }
        };
        if blank {
            keep_state(self);
            return self.no_face(seq, t, waiting(self));
        }
        let cands = pupil::candidates(&self.fields, &self.cfg.pupil);
        if pupil::best_pair(&cands, &self.cfg.pupil, None).is_none() {
            if !self.ever_pupils {
                self.frames_without_pupils = self.frames_without_pupils.saturating_add(1);
            }
            keep_state(self);
            return self.no_face(seq, t, waiting(self));
        };
        self.ever_pupils = true;
        let reset = lost_since.is_some_and(|s| t.saturating_sub(s) as f32 * 1e-6 > self.cfg.reset_after_s)
            && self.calibrated.is_some();
        // After a long loss the face is looked for as a new one (the generic model), but
        // the old calibration is dropped only once a face is found: a frame of bright
        // spots without a face must not swallow the reset.
        let kept = if reset {
            Some((self.calibrated.take(), self.reference.take()))
        } else {
            None
        };
        // A new face is looked for with the generic layout, not the last face's.
        self.provisional = None;
        let mut found = None;
        for pair in pupil::ranked_pairs(&cands, &self.cfg.pupil, None)
            .into_iter()
            .take(self.cfg.acquire_pairs)
        {
            found = self.try_pair(pair);
            if found.is_some() {
                break;
            }
        }
        let Some((centers, points, contour, layout)) = found else {
            if let Some((c, r)) = kept {
                self.calibrated = c;
                self.reference = r;
            }
            keep_state(self);
            return self.no_face(seq, t, waiting(self));
        };
        let bank = self.bank.as_ref().expect("bank set by try_pair");
        let mut tracks = FeatureTracks::start(&self.pyr, bank, &points, contour, &self.cfg.features);
        tracks.corner_bunch = self
            .cfg
            .model
            .as_ref()
            .map(ModelJets::corner_bunch)
            .unwrap_or_default();
        // The tracks' jets are the frontal bank's: tracking starts from it (its other
        // points' banks are posed on the first frame).
        self.banks = PointBanks::uniform(bank.clone());
        if let Some(r) = &self.reference {
            tracks.reference = *r;
        }
        tracks.lip_line = self.calibrated.as_ref().map_or([None; 2], |c| c.lip_line);
        tracks.brow_band = self.calibrated.as_ref().map_or([None; 2], |c| c.brow_band);
        tracks.brow_ends_from_model = self.calibrated.is_some();
        let init = PoseFit::from_corners(&points, &layout).through(self.cfg.camera);
        let mut fit = pose::fit(&points, &POSE_WEIGHTS, &layout, init);
        if self.calibrated.is_none() {
            let nodded = pose::nodded(&layout, fit.pose.pitch_deg);
            let level = PoseFit {
                pose: facecast_protocol::Pose {
                    pitch_deg: 0.0,
                    ..fit.pose
                },
                ..fit
            };
            fit = pose::fit(&points, &POSE_WEIGHTS, &nodded, level);
            // The acquisition frame's pupils look straight ahead, as calibration will
            // assume of its frames a few frames on — when the two eyes agree on where
            // they look: a pupil split between the fields of a fast face disagrees, and
            // is left to the first calibration frame (a still one, below).
            let radius = self.cfg.eyeball_radius_mm * nodded.ipd / Calibration::generic().ipd;
            let g: [[f32; 2]; 2] =
                std::array::from_fn(|e| gaze::estimate(e, centers[e], &fit, &nodded, radius));
            let agree =
                (g[0][0] - g[1][0]).abs() < CONJUGATE_DEG && (g[0][1] - g[1][1]).abs() < CONJUGATE_DEG;
            self.provisional = Some(if agree {
                gaze::pupils_ahead(&nodded, &fit, centers)
            } else {
                nodded
            });
        }
        let layout = self.layout();
        let model = fit.project(&layout);
        let face = Face {
            pupils: std::array::from_fn(|e| Kalman::new(centers[e], self.cfg.pupil_kalman)),
            features: tracks,
            filter: PoseFilter::new(fit.pose),
            fit,
            offsets: std::array::from_fn(|i| points[i] - model[i]),
            held: [0; NUM_POINTS],
            eye_open: [1.0; 2],
            gaze: [[0.0; 2]; 2],
            glint_bias: [[0.0; 2]; 2],
            glint_cal: [([0.0; 2], 0); 2],
            both_missing_since: None,
            calibrator: self.calibrated.is_none().then(Calibrator::default),
            corner_mean: [(points[6] + points[7]) / 2.0, (points[8] + points[9]) / 2.0],
            head_vel: Vec2::ZERO,
            sim_norm: 0.9,
            rms_norm: fit.rms.max(0.5),
        };
        let status = if reset {
            Status::Reset
        } else if face.calibrator.is_some() {
            Status::Calibrating {
                frames: 0,
                needed: self.cfg.calib.frames,
            }
        } else {
            Status::Tracking
        };
        let params = FrameParams {
            sequence: seq,
            capture_time_us: t,
            epoch: self.epoch(),
            face: true,
            reset,
            points: points.map(|p| p.to_array()),
            valid: [true; NUM_POINTS],
            pose: fit.pose,
            translation: ((points[6] + points[7] + points[8] + points[9]) / 4.0).to_array(),
            scale: fit.scale,
            gaze_deg: [[0.0; 2]; 2],
            eye_open: [1.0; 2],
        };
        self.state = State::Active(Box::new(face));
        TrackOutput {
            params,
            status,
            calibration: None,
        }
    }

    /// One pupil pair tried as a face: its pupils refined, the features detected around
    /// them, and the whole kept only if enough of it is in view and its rigid points
    /// look like a face's. Returns the pupils, the 22 points, the contour parameters
    /// and the layout they were found with.
    fn try_pair(
        &mut self,
        pair: [pupil::Blob; 2],
    ) -> Option<([Vec2; 2], [Vec2; NUM_POINTS], ContourParams, Calibration)> {
        let ipd0 = pair[0].ellipse.center.distance(pair[1].ellipse.center);
        let pupils: [Option<Pupil>; 2] = std::array::from_fn(|e| {
            pupil::mean_shift(
                &self.fields,
                pair[e].ellipse.center,
                (0.1 * ipd0).max(6.0),
                self.cfg.pupil.min_contrast,
                Vec2::ZERO,
            )
        });
        // Mean shift refines a candidate; where it fails (a fast face's pupil split
        // between the fields), the candidate's own centre stands, and the face
        // around the pair decides.
        let centers = [0, 1].map(|e| pupils[e].map_or(pair[e].ellipse.center, |p| p.center));
        let ipd = centers[0].distance(centers[1]);
        self.pyr.build(&self.fields);
        // A face is acquired as the model jets were learned: frontal and level.
        if !self
            .bank
            .as_ref()
            .is_some_and(|b| b.suits_posed(ipd, Mat2::IDENTITY))
        {
            self.bank = Some(Bank::for_ipd(ipd));
        }
        let bank = self.bank.as_ref().expect("bank just set");
        let layout = self.layout();
        let guess = match (&self.calibrated, &self.cfg.model) {
            (None, Some(m)) => features::layout_guess(centers, &m.mean_layout()),
            _ => features::layout_guess(centers, &layout),
        };
        // A face is acquired when most of it is in view: three quarters of its points
        // inside the frame (it is kept while half are).
        if !inside_fraction(&guess, self.fields.width, 2 * self.fields.rows, 0.75) {
            return None;
        }
        let reach = self.cfg.detect_reach * ipd;
        let contour = match (&self.calibrated, &self.cfg.model) {
            (Some(c), _) => ContourParams::of(&std::array::from_fn(|i| {
                Vec2::new(c.calibration.points[i][0], c.calibration.points[i][1])
            })),
            (None, Some(m)) => m.contour,
            (None, None) => ContourParams::of(&guess),
        };
        let (mut points, det_sims) = match (&self.reference, &self.cfg.model) {
            (Some(r), _) => features::detect(
                &self.pyr,
                bank,
                &guess,
                &ModelJets {
                    norm_ipd: crate::gabor::NORM_IPD,
                    faces: vec![r.to_vec()],
                    contour,
                    depth: None,
                    layout: [[0.0; 2]; NUM_POINTS],
                    mouth_corners: Vec::new(),
                },
                reach,
            ),
            (None, Some(m)) => features::detect(&self.pyr, bank, &guess, m, reach),
            (None, None) => (guess, [1.0; NUM_POINTS]),
        };
        points[10] = centers[0];
        points[11] = centers[1];
        let rs = ACQUIRE.iter().map(|&i| det_sims[i]).sum::<f32>() / ACQUIRE.len() as f32;
        // A pair taken on a candidate's own centre must show a clearer face.
        let needed = if pupils.iter().all(|p| p.is_some()) {
            self.cfg.acquire_min_similarity
        } else {
            self.cfg.acquire_min_similarity.max(0.85)
        };
        if self.cfg.model.is_some() && rs < needed {
            return None;
        }
        Some((centers, points, contour, layout))
    }

    // The eyes are indexed in step with several per-eye arrays at once.
    #[allow(clippy::needless_range_loop)]
    /// The head's motion since last frame as the rotation and translation (the
    /// similarity at scale 1) that take the [`BLINK_RIGID`] points from their last
    /// places onto where their jets measure them now (from their own predictions, the
    /// face model left where it was). `None` when too few of them match their jets or
    /// the roll is implausible for a frame.
    fn head_from_rigid(&mut self, face: &Face, dt: f32, layout: &Calibration) -> Option<Similarity> {
        let before = face.features.positions();
        let mut tracks = face.features.clone();
        tracks.predict(dt, &Similarity::IDENTITY);
        let ipd_img = layout.ipd * face.fit.scale;
        let turned = self.cfg.features.surface_turns && self.calibrated.is_some();
        let turns = surface::turns(layout);
        self.banks.pose(ipd_img, rotation(face.fit.pose), &turns, turned);
        let neutral = face.fit.project(layout);
        let meas = tracks.measure(&self.pyr, &self.banks, &neutral, &self.cfg.features);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for &i in &BLINK_RIGID {
            if let Some(m) = meas[i].filter(|m| m.similarity >= self.cfg.verify.min_similarity) {
                a.push(before[i]);
                b.push(m.pos);
            }
        }
        if a.len() < 3 {
            return None;
        }
        let s = Similarity::fit(&a, &b)?;
        // Its scale is left at 1: these four points lie above and below one another, so
        // a nod, which foreshortens them vertically, reads as a change of size, which
        // would spread the model's brows' outer ends sideways (`head_motion`, a blink
        // during a nod: those ends 2–4 px further off); a head's distance barely changes
        // within a blink. No head rolls by 10° in one frame.
        (s.angle.abs() < 10f32.to_radians()).then_some(Similarity { scale: 1.0, ..s })
    }

    fn step(&mut self, mut face: Face, seq: u64, t: u64, dt: f32, light: f32) -> TrackOutput {
        self.placed = [false; NUM_POINTS];
        let layout = self.layout();
        let ipd_img = layout.ipd * face.fit.scale;
        // Pupils: Kalman prediction, mean shift on the difference image from there.
        let before = [face.pupils[0].pos, face.pupils[1].pos];
        let mut measured: [Option<Pupil>; 2] = [None, None];
        let mut glare = [false; 2];
        let mut at_edge = [false; 2];
        let mut candidates: Option<Vec<pupil::Blob>> = None;
        // Pupils handed over from glare to a candidate this frame: their jump is not
        // the head's motion.
        let mut handed = [false; 2];
        for e in 0..2 {
            face.pupils[e].predict(dt, Vec2::ZERO);
            let pred = face.pupils[e].pos;
            let margin = 0.2 * ipd_img;
            at_edge[e] = pred.x < margin
                || pred.y < margin
                || pred.x >= self.fields.width as f32 - margin
                || pred.y >= 2.0 * self.fields.rows as f32 - margin;
            // The pupil's brightness scales with the light (low light, exposure drift):
            // its threshold follows the frame's brightness relative to calibration.
            let min_peak = self.calibrated.as_ref().map_or(self.cfg.pupil.min_contrast, |c| {
                let dim = (light / c.light.max(1.0)).clamp(0.05, 1.0);
                (0.4 * c.pupil_peak[e] * dim).max(0.5 * self.cfg.pupil.min_contrast)
            });
            let radius = (0.12 * ipd_img).max(6.0);
            // The head's last velocity tells how far it moved between the fields.
            let comp = face.head_vel * self.cfg.field_lag_s;
            measured[e] = pupil::mean_shift_isolated(&self.fields, pred, radius, min_peak, comp)
                .filter(|p| p.center.distance(pred) < 0.3 * ipd_img);
            // A pupil is black in the dark field; the on-axis ring's reflection on a lens
            // is not (it lights the bright field alone). Mean shift follows such glare
            // while it covers the pupil and then drifts off with the lens (`glasses`:
            // both pupils 20–28 px off on the glare for 30 frames after it uncovered
            // them). A blob that is not clearly dark hands over to a pupil candidate
            // (a dark one) near the prediction, if there is one; a blob that is not dark
            // at all is glare, and the pupil counts as covered.
            if let Some(m) = measured[e]
                && !pupil::dark_enough(&self.fields, &m, self.cfg.pupil.clear_dark_tracking, comp)
            {
                let cands =
                    candidates.get_or_insert_with(|| pupil::candidates(&self.fields, &self.cfg.pupil));
                let near = cands
                    .iter()
                    .filter(|c| c.ellipse.center.distance(pred) < 0.3 * ipd_img)
                    .filter(|c| c.ellipse.center.distance(m.center) > c.ellipse.major.max(2.0))
                    .min_by(|a, b| {
                        a.ellipse
                            .center
                            .distance(pred)
                            .total_cmp(&b.ellipse.center.distance(pred))
                    });
                if let Some(c) = near
                    && let Some(p) =
                        pupil::mean_shift_isolated(&self.fields, c.ellipse.center, radius, min_peak, comp)
                {
                    measured[e] = Some(p);
                    handed[e] = true;
                }
            }
            if measured[e].is_some_and(|p| {
                !pupil::dark_enough(&self.fields, &p, self.cfg.pupil.min_dark_tracking, comp)
            }) {
                measured[e] = None;
                glare[e] = true;
            }
            // A moving lid's edge moves between the fields, and the difference image
            // shows it as a bright streak across the eye, brighter than the pupil it
            // half covers: mean shift then leaves the pupil for it (`default`, a blink
            // at −13° yaw: the right pupil 11 px off, a blob 3.3 pupil radii wide and
            // half a pupil tall, and every point predicted by the pupils' motion with
            // it). A pupil is never wider than its disc, and glare joined to it
            // (`glasses`, up to 2.2 radii wide) makes it taller than at calibration: a
            // blob wider than [`LID_EDGE_WIDTH`] calibrated radii that shows less height
            // than the calibrated pupil is the lid's edge, and the eye counts as shut;
            // so is one a field row tall (semi-minor axis under the detection's
            // `min_minor`), as a detection candidate would be: the streak's last sliver
            // (16 px off on the next frame there) or the lid's last cut of the pupil.
            if let (Some(m), Some(c)) = (measured[e], &self.calibrated) {
                let height = c.pupil_height[e] * face.fit.scale;
                // The visible height of a disc of radius R is πR/2 (`Pupil::height`).
                let r = height * 2.0 / std::f32::consts::PI;
                let edge = m.ellipse.minor < self.cfg.pupil.min_minor;
                if edge || (m.ellipse.major > LID_EDGE_WIDTH * r && m.height < height) {
                    measured[e] = None;
                }
            }
            if measured[e].is_none() && !glare[e] {
                glare[e] = pupil::glare_at(&self.fields, pred, radius);
            }
        }
        let moved: [Option<Pupil>; 2] = std::array::from_fn(|e| measured[e].filter(|_| !handed[e]));
        let head = match (moved[0], moved[1]) {
            (Some(r), Some(l)) => Similarity::between(before, [r.center, l.center]),
            (Some(p), None) | (None, Some(p)) => {
                let e = if moved[0].is_some() { 0 } else { 1 };
                let d = p.center - before[e];
                Similarity {
                    from: Vec2::ZERO,
                    to: d,
                    ..Similarity::IDENTITY
                }
            }
            (None, None) => Similarity::IDENTITY,
        };
        // With neither pupil seen (a blink) the pupils say nothing of the head's motion,
        // and with the identity the face model — which places the brows' outer ends
        // along the brow and starts the others' recovery — stays where the head was
        // last frame: the outer ends lag by the head's motion and pull the pose fit,
        // whose lag the next frame's model carries on (`default`, a blink during a
        // turn: the fit's yaw 3–10° off within four frames). The head's motion is then
        // read from the rigid points a blink leaves alone, measured by their jets from
        // where they were (a first measurement whose other points are dropped).
        self.pyr.build(&self.fields);
        let head = if moved.iter().all(|m| m.is_none()) {
            self.head_from_rigid(&face, dt, &layout).unwrap_or(head)
        } else {
            head
        };
        for e in 0..2 {
            if let Some(m) = measured[e] {
                face.pupils[e].update(m.center, 1.0);
            }
        }
        // Features: predicted with the head motion, measured by their jets.
        // The kernels follow the head's orientation (last frame's fit), so that a
        // turned or tilted face's jets stay comparable with its frontal calibration.
        // Once the subject is calibrated, each point's kernels also follow its own
        // surface's turn (the calibrated layout's depth), so that a brow's end or a mouth
        // corner, already turned outward at the frontal pose, foreshortens as its patch
        // does. Before, the references are the detected jets and the layout the generic
        // one: turned kernels then cost `leave_frame` a frame of 11° pitch while the face
        // came back into view (pitch rms 0.24 → 0.99° by weak perspective).
        let turned = self.cfg.features.surface_turns && self.calibrated.is_some();
        let turns = surface::turns(&layout);
        self.banks.pose(ipd_img, rotation(face.fit.pose), &turns, turned);
        let bank = &self.banks;
        face.features.predict(dt, &head);
        let neutral = face.fit.project(&layout).map(|p| head.apply(p));
        let mut neutral_jaw = neutral;
        if self.calibrated.is_some() {
            let last = face.features.positions();
            for (i, p) in jaw_lower_lip(&face.fit, &layout, &neutral, &last) {
                neutral_jaw[i] = head.apply(p);
            }
        }
        let meas = face
            .features
            .measure(&self.pyr, bank, &neutral_jaw, &self.cfg.features);
        let predicted = face.features.positions();
        let mut pts: [Vec2; NUM_POINTS] = std::array::from_fn(|i| meas[i].map_or(predicted[i], |m| m.pos));
        let mut sims: [f32; NUM_POINTS] = std::array::from_fn(|i| meas[i].map_or(1.0, |m| m.similarity));
        // The pupils were seen in the even field, 1/60 s before the frame's instant; the
        // eye corners, measured in the odd field, show how far the head moved since.
        let lag = self.cfg.field_lag_s;
        // Only the corners of an eye whose pupil is seen count: a shut or turned-away
        // eye's corner jets slide, and a slide read as head speed would move both
        // pupils by it.
        let eye_corners = [(pts[6] + pts[7]) / 2.0, (pts[8] + pts[9]) / 2.0];
        let (mut moved, mut n) = (Vec2::ZERO, 0.0);
        for e in 0..2 {
            if measured[e].is_some()
                && sims[6 + 2 * e] >= self.cfg.verify.min_similarity
                && sims[7 + 2 * e] >= self.cfg.verify.min_similarity
            {
                moved += eye_corners[e] - face.corner_mean[e];
                n += 1.0;
            }
        }
        let head_vel = if n > 0.0 {
            let v = moved / n / dt.max(1e-3);
            // No head moves a tenth of its inter-pupil distance between two fields.
            v.clamp_length_max(0.1 * ipd_img / lag.max(1e-3))
        } else {
            face.head_vel * 0.5
        };
        face.corner_mean = eye_corners;
        // A change of head speed moved the iris between the fields differently than the
        // last frame's speed said: measure the pupils again with the new compensation.
        if ((head_vel - face.head_vel) * lag).length() > 0.5 {
            for e in 0..2 {
                if let Some(m) = measured[e] {
                    let radius = (0.12 * ipd_img).max(6.0);
                    let again =
                        pupil::mean_shift_isolated(&self.fields, m.center, radius, 0.0, head_vel * lag);
                    if let Some(a) = again.filter(|a| a.peak >= 0.8 * m.peak) {
                        measured[e] = Some(a);
                        face.pupils[e].pos += a.center - m.center;
                    }
                }
            }
        }
        face.head_vel = head_vel;
        for e in 0..2 {
            pts[10 + e] = face.pupils[e].pos + head_vel * lag;
            sims[10 + e] = if measured[e].is_some() { 1.0 } else { 0.0 };
        }
        // A shut or covered eye changes its corners' patches beyond what a jet follows:
        // while its pupil is not seen, they do not weigh in the pose.
        let unseen_corner = |i: usize| match i {
            6 | 7 => measured[0].is_none(),
            8 | 9 => measured[1].is_none(),
            _ => false,
        };
        // The mid-lip points do not weigh in the frame's pose: a jaw opening moves the
        // lower lip by a fifth of the inter-pupil distance, and the lips pulled the pitch
        // with it, and with the pose the neutral model the mouth corners are looked for
        // from (default: lower lip and corners 3–10 px further off).
        let weights: [f32; NUM_POINTS] = std::array::from_fn(|i| {
            if features::contour_index(i).is_some_and(|k| k >= 2) {
                0.0
            } else if sims[i] >= self.cfg.verify.min_similarity {
                POSE_WEIGHTS[i]
                    * if unseen_corner(i) {
                        UNSEEN_CORNER_WEIGHT
                    } else {
                        1.0
                    }
            } else {
                0.0
            }
        });
        // The pose is fitted to the points where they are, not where their patches' jets
        // show them under the pitch (`parallax`; by last frame's fit): at ±24° of pitch the
        // eye corners read 2 px along the nod and carried the fit's centre, the model and
        // the eyeballs with them (`head_motion`: gaze 2.54 → 2.09° with the camera known,
        // pitch rms 2.34 → 1.95° by weak perspective).
        let mut fit_pts = pts;
        if self.cfg.patch_parallax {
            crate::parallax::correct(&mut fit_pts, &face.fit, &layout, &crate::parallax::PATCH_DEPTH);
        }
        let mut fit = pose::fit(&fit_pts, &weights, &layout, face.fit);
        if !(fit.scale.is_finite() && fit.scale > 0.0 && fit.pose.to_array().iter().all(|a| a.is_finite())) {
            fit = pose::fit(
                &pts,
                &weights,
                &layout,
                PoseFit::from_corners(&pts, &layout).through(self.cfg.camera),
            );
        }
        let model = fit.project(&layout);
        // The jump test compares with the last measured deformation; a point that was
        // inferred last frame has none (its offset is held, and may be wrong), so it is
        // judged by the other tests alone and can be picked up again where it really is.
        let jump_from: [Vec2; NUM_POINTS] = std::array::from_fn(|i| {
            if face.held[i] > 0 {
                pts[i] - model[i]
            } else {
                face.offsets[i]
            }
        });
        let check = |eye_widths: bool| {
            verify::verify(
                &pts,
                &sims,
                &model,
                &jump_from,
                layout.ipd * fit.scale,
                fit.pose.roll_deg,
                eye_widths,
                &self.cfg.verify,
            )
        };
        let width_checked = self.calibrated.is_some() && fit.pose.yaw_deg.abs() < EYE_WIDTH_MAX_YAW_DEG;
        let mut ok = check(width_checked);
        // An eye corner refused by its eye's width alone had slid there over a few
        // frames, each within the tolerance, and its held deformation is the last of
        // them (`default`: 4.4 px inside the corner): it is inferred where the model
        // puts it (an eye corner barely deforms).
        if width_checked {
            let plain = check(false);
            for c in 6..=9 {
                if plain[c] && !ok[c] {
                    face.offsets[c] = Vec2::ZERO;
                }
            }
        }
        // A mouth corner refused for shifting the mouth aside had gone onto something
        // else, and its held deformation is where it went: it is inferred where the other
        // corner's deformation, mirrored, puts it (the lips' expressions are symmetric).
        if let Some(c) = verify::shifted_mouth_corner(
            &pts,
            &model,
            layout.ipd * fit.scale,
            fit.pose.roll_deg,
            &self.cfg.verify,
        ) && !ok[c]
        {
            let other = if c == 14 { 18 } else { 14 };
            // In the upright face frame: across the mouth mirrored, down the face as is.
            let roll = fit.pose.roll_deg.to_radians();
            let up = Vec2::from_angle(-roll).rotate(face.offsets[other]);
            face.offsets[c] = Vec2::from_angle(roll).rotate(Vec2::new(-up.x, up.y));
        }
        // A shut or covered eye changes its corners' patches beyond what a jet follows:
        // while the pupil is not seen, the eye's corners come from the face model.
        for (e, corners) in [(0, [6, 7]), (1, [8, 9])] {
            if measured[e].is_none() {
                for c in corners {
                    ok[c] = false;
                }
            }
        }
        let inferred: [Vec2; NUM_POINTS] = std::array::from_fn(|i| model[i] + face.offsets[i]);
        face.features.update(&self.pyr, bank, &meas, &ok, &inferred);
        let tracked = face.features.positions();
        let mut points: [Vec2; NUM_POINTS] =
            std::array::from_fn(|i| if ok[i] { tracked[i] } else { inferred[i] });
        // Pupils: measured, or inferred from the eye model with the last gaze.
        let radius = self.cfg.eyeball_radius_mm * layout.ipd / Calibration::generic().ipd;
        let mut eye_open = face.eye_open;
        // The two eyes turn together (conjugate gaze): an eye whose pupil is not seen
        // (glare on a lens, a wink) while the other's is looks where the other does,
        // rather than where it last looked (the vergence left out: 3° per eye at 60 cm);
        // with neither seen, the gaze is held.
        let gazes: [Option<[f32; 2]>; 2] = std::array::from_fn(|e| {
            measured[e].map(|_| gaze::estimate(e, pts[10 + e], &fit, &layout, radius))
        });
        // The corneal glints (pupil centre / corneal reflection): the pupil-minus-glint
        // vector is the eye's direction seen from the camera without the fitted eyeball's
        // place, which slides with the features at ±30°. Each eye's glint gaze less its
        // pupil-based one, less that difference at calibration, is averaged over a few
        // frames (a glint reading carries 1–1.5° of pupil and glint error) and added to
        // the pupil-based gaze in proportion to the head's turn (`glint_ramp_deg`).
        let lever = self.cfg.glint_lever_mm * layout.ipd / Calibration::generic().ipd;
        let glint_diff: [Option<[f32; 2]>; 2] = std::array::from_fn(|e| {
            let g = gazes[e].filter(|_| self.cfg.glint_gaze && !handed[e])?;
            let expect = pts[10 + e] - gaze::glint_offset(e, g, &fit, &layout, radius, lever);
            let found = glint::find(&self.fields, expect, (0.03 * ipd_img).max(3.0))?;
            let gg = gaze::estimate_with_glint(e, pts[10 + e], found.center, &fit, &layout, lever);
            Some([gg[0] - g[0], gg[1] - g[1]])
        });
        let glint_zero = self.calibrated.as_ref().map(|c| c.glint_zero);
        let turn = fit.pose.yaw_deg.hypot(fit.pose.pitch_deg);
        let [lo, hi] = self.cfg.glint_ramp_deg;
        let weight = ((turn - lo) / (hi - lo).max(1e-3)).clamp(0.0, 1.0);
        for e in 0..2 {
            let reading = match (glint_diff[e], glint_zero.and_then(|z| z[e])) {
                (Some(d), Some(z)) => Some([d[0] - z[0], d[1] - z[1]]),
                _ => None,
            }
            .filter(|d| d[0].hypot(d[1]) <= GLINT_GATE_DEG);
            let b = &mut face.glint_bias[e];
            for k in 0..2 {
                match reading {
                    Some(d) => b[k] += GLINT_ALPHA * (d[k] - b[k]),
                    None => b[k] *= GLINT_DECAY,
                }
            }
        }
        let gazes: [Option<[f32; 2]>; 2] = std::array::from_fn(|e| {
            gazes[e].map(|g| {
                let b = face.glint_bias[e];
                [g[0] + weight * b[0], g[1] + weight * b[1]]
            })
        });
        for e in 0..2 {
            if let (None, Some(g)) = (gazes[e], gazes[1 - e]) {
                face.gaze[e] = g;
            }
        }
        // A blob far taller than the calibrated pupil has glare joined to it (see
        // `OVERSIZE_OPEN`), and its centroid is off the pupil: its eye's gaze is the
        // other's when that one's blob is a pupil's, else held.
        let oversize: [bool; 2] = std::array::from_fn(|e| match (&measured[e], &self.calibrated) {
            (Some(m), Some(c)) => {
                m.height
                    > OVERSIZE_OPEN
                        * c.pupil_height[e]
                        * fit.scale
                        * gaze::height_seen(gazes[e].unwrap_or(face.gaze[e]), &fit)
            }
            _ => false,
        });
        let gazes: [Option<[f32; 2]>; 2] = std::array::from_fn(|e| {
            if !oversize[e] {
                gazes[e]
            } else if !oversize[1 - e] && gazes[1 - e].is_some() {
                gazes[1 - e]
            } else {
                Some(face.gaze[e])
            }
        });
        for e in 0..2 {
            match measured[e] {
                Some(m) => {
                    points[10 + e] = pts[10 + e];
                    ok[10 + e] = true;
                    face.gaze[e] = gazes[e].expect("measured");
                    eye_open[e] = match &self.calibrated {
                        // A pupil turned up or down from the camera (the head's pitch,
                        // the gaze's) shows less height with the lids where they were.
                        Some(c) => (m.height
                            / (c.pupil_height[e] * fit.scale * gaze::height_seen(face.gaze[e], &fit))
                                .max(1e-3))
                        .clamp(0.0, 1.5),
                        None => 1.0,
                    };
                }
                None => {
                    points[10 + e] = gaze::project_pupil(e, face.gaze[e], &fit, &layout, radius);
                    ok[10 + e] = false;
                    face.pupils[e].reset_to(points[10 + e] - head_vel * lag);
                    if !glare[e] {
                        eye_open[e] = 0.0;
                    }
                }
            }
        }
        // A pupil's blob that shows far more height than at calibration has glare on a
        // lens joined to it (`glasses`: 1.3–1.5 for 100 frames while the truth reads
        // 1.0): its openness is the other eye's when that one reads true, else the last.
        for e in 0..2 {
            if oversize[e] {
                eye_open[e] = if measured[1 - e].is_some() && !oversize[1 - e] {
                    eye_open[1 - e]
                } else {
                    face.eye_open[e].min(OVERSIZE_OPEN)
                };
            }
        }
        // The far eye of a head turned well aside loses its pupil behind the nose and as
        // its retro-reflection dims (`head_motion`: from 29° yaw on), not to its lids:
        // while the near eye's pupil is seen, it is as open as that one (a wink of the
        // far eye goes unseen there).
        let far = if fit.pose.yaw_deg > 0.0 { 1 } else { 0 };
        if fit.pose.yaw_deg.abs() >= FAR_EYE_YAW_DEG && measured[far].is_none() && !glare[far] {
            if measured[1 - far].is_some() {
                eye_open[far] = eye_open[1 - far];
            }
        }
        for i in 0..NUM_POINTS {
            if ok[i] && features::is_jet_point(i) {
                face.offsets[i] = points[i] - model[i];
                face.held[i] = 0;
            } else {
                // A held deformation relaxes towards the neutral face, so that a point
                // inferred for long sits where the model puts it rather than where it
                // last was (which may be where it went wrong).
                face.offsets[i] *= self.cfg.held_offset_decay;
                face.held[i] = face.held[i].saturating_add(1);
            }
        }
        let pose = face.filter.step(dt, fit.pose);
        face.fit = fit;
        face.eye_open = eye_open;

        // Loss: both pupils gone (not under glare) too long, or the face no longer there.
        let rigid_sim = RIGID.iter().map(|&i| sims[i]).sum::<f32>() / RIGID.len() as f32;
        let (w, h) = (self.fields.width as f32, 2.0 * self.fields.rows as f32);
        let outside = points[10..12]
            .iter()
            .any(|p| p.x < 0.0 || p.y < 0.0 || p.x >= w || p.y >= h);
        let both_gone = measured.iter().all(|m| m.is_none()) && !glare.iter().all(|&g| g);
        if both_gone {
            face.both_missing_since.get_or_insert(t);
        } else {
            face.both_missing_since = None;
        }
        let blink_too_long = face
            .both_missing_since
            .is_some_and(|s| t.saturating_sub(s) as f32 * 1e-6 > self.cfg.blink_max_s);
        // The face is judged against how well it matched while both pupils showed: a
        // blink leaves brows, corners and nostrils as they were, a vanished face does not.
        let ipd_now = layout.ipd * fit.scale;
        let steady_sim = STEADY.iter().map(|&i| sims[i]).sum::<f32>() / STEADY.len() as f32;
        let face_gone = steady_sim < face.sim_norm - 0.08 || fit.rms > 2.0 * face.rms_norm + 0.02 * ipd_now;
        if !both_gone && measured.iter().all(|m| m.is_some()) {
            face.sim_norm += 0.1 * (steady_sim - face.sim_norm);
            face.rms_norm += 0.1 * (fit.rms - face.rms_norm);
        }
        // A pupil that vanished at the frame's edge left the frame with its face.
        let leaving = !inside_fraction(&points, self.fields.width, 2 * self.fields.rows, 0.5)
            || (0..2).any(|e| measured[e].is_none() && at_edge[e]);
        if (both_gone && (face_gone || outside)) || blink_too_long || rigid_sim < 0.4 || leaving {
            self.state = State::Lost { since_us: t };
            return self.no_face(seq, t, Status::Lost { seconds: 0.0 });
        }

        // Calibration from the first frontal frames.
        let mut issued = None;
        let mut status = Status::Tracking;
        let mut lips_from = points;
        if let Some(cal) = face.calibrator.as_mut() {
            // Yaw by the generic layout is reliable enough to refuse a turned face; its
            // pitch is not (faces differ in how far the nose sits below the eyes), so a
            // level, still face looking at the camera is taken as frontal in pitch.
            let frontal = [fit.pose.yaw_deg, 0.0];
            if measured.iter().all(|m| m.is_some()) && cal.accepts(&points, frontal, &self.cfg.calib) {
                // The brows' outer ends the calibrated layout keeps: moved halfway to
                // where the brow fades when the jets put them well off it (the jets
                // see a fading end poorly; see `features::brow_fade_end`).
                let ipd = points[10].distance(points[11]);
                for (side, &(o, inner)) in features::BROW_ENDS.iter().enumerate() {
                    let mid = if o == 0 { 1 } else { 4 };
                    if let Some(p) =
                        features::brow_fade_end(&self.pyr, points[inner], points[mid], points[o], ipd, side)
                    {
                        points[o] = p;
                    }
                }
                // The brows' middles: along the brow at the face's place between its ends
                // as they now stand (a jet cannot tell where along a brow it is, and the
                // detection put it between ends the fade has since moved), and across
                // onto the middle of the dark band (`features::brow_middle_on_band`).
                for (k, (mid, a, b)) in [(1, 0, 2), (4, 3, 5)].into_iter().enumerate() {
                    points[mid] = face.features.contour.start(k, &points, points[mid]).0;
                    if let Some(p) =
                        features::brow_middle_on_band(&self.pyr, points[mid], points[a], points[b], ipd)
                    {
                        points[mid] = p;
                    }
                }
                // The mouth corners, put across the mouth onto the dark line between the
                // lips when the jets put them well off it (`features::lip_line_corner`).
                // The lips' thickness stays measured from the jets' corners' line: on the
                // shipped subjects that is where a closed mouth's line runs at the lips'
                // middle (the line curves; measured from the slit's middle instead,
                // `default`'s contour points went 2.37 → 2.61 px in the survey).
                lips_from = points;
                for (c, other) in [(14, 18), (18, 14)] {
                    if let Some(p) = features::lip_line_corner(&self.pyr, points[c], points[other], ipd) {
                        points[c] = p;
                    }
                }
                let m = [measured[0].expect("both"), measured[1].expect("both")];
                cal.push(points, [m[0].height, m[1].height], [m[0].peak, m[1].peak]);
                // The points the calibration moved (the brows' ends and middles, the mouth
                // corners) are tracked on from where it put them, at every calibration
                // frame: with their filters and last jets left where the jets had them,
                // the next frame's match finds that place again, in a band or along a
                // line that looks alike for a few pixels, and the calibrated place is
                // lost; and a correction made halfway (the brow's fade) adds up over the
                // calibration's frames instead of starting again from the same place.
                for i in (0..NUM_POINTS).filter(|&i| features::is_jet_point(i)) {
                    if face.features.filters[i].pos.distance(points[i]) > CALIBRATION_MOVE_PX {
                        face.features.filters[i].reset_to(points[i]);
                        face.features.last[i] = crate::jet::compute(&self.pyr, self.banks.bank(i), points[i]);
                    }
                }
                // The glint gaze's reading while the eyes look straight ahead: its zero.
                for e in 0..2 {
                    if let Some(d) = glint_diff[e] {
                        let (sum, n) = &mut face.glint_cal[e];
                        *sum = [sum[0] + d[0], sum[1] + d[1]];
                        *n += 1;
                    }
                }
                // Until the calibration is issued, gaze is read against the first
                // calibration frame's pupils, taken as looking straight ahead.
                if cal.len() == 1
                    && let Some(p) = &self.provisional
                {
                    self.provisional = Some(gaze::pupils_ahead(p, &fit, [points[10], points[11]]));
                }
            } else {
                cal.clear();
                face.glint_cal = [([0.0; 2], 0); 2];
            }
            status = Status::Calibrating {
                frames: cal.len(),
                needed: self.cfg.calib.frames,
            };
            if cal.len() >= self.cfg.calib.frames {
                self.last_epoch = if self.last_epoch == 255 {
                    1
                } else {
                    self.last_epoch + 1
                };
                let depth = self.cfg.model.as_ref().and_then(|m| m.depth.as_ref());
                let c: Calibrated = cal
                    .finish(self.last_epoch, depth, self.cfg.camera.as_ref())
                    .expect("frames collected");
                // The subject's own jets at the calibrated frame become the references.
                for i in (0..NUM_POINTS).filter(|&i| features::is_jet_point(i)) {
                    face.features.reference[i] =
                        crate::jet::compute(&self.pyr, self.banks.bank(i), points[i]);
                }
                self.reference = Some(face.features.reference);
                // The line between the lips beside each corner, which a closed corner
                // keeps its offset from while tracked (`FeatureTracks::measure`).
                face.features.lip_line = [(14usize, 18usize), (18, 14)].map(|(c, o)| {
                    features::lip_line(&self.pyr, points[c], points[o], ipd_now).map(|l| features::LipLine {
                        offset: l.offset / ipd_now,
                        width: l.width / ipd_now,
                    })
                });
                face.features.measure_lips(&lips_from);
                face.features.brow_band = features::BROW_ENDS.map(|(o, inner)| {
                    features::brow_inner_band(&self.pyr, points[inner], points[o], ipd_now)
                });
                face.features.brow_ends_from_model = true;
                let new_layout = c.calibration.clone();
                let init = PoseFit::from_corners(&points, &new_layout).through(self.cfg.camera);
                face.fit = pose::fit(&points, &POSE_WEIGHTS, &new_layout, init);
                face.filter = PoseFilter::new(face.fit.pose);
                let model = face.fit.project(&new_layout);
                face.offsets = std::array::from_fn(|i| points[i] - model[i]);
                face.held = [0; NUM_POINTS];
                face.calibrator = None;
                issued = Some(new_layout);
                // An eye whose glint showed in fewer than half the calibration frames
                // gets no glint correction.
                let glint_zero = face.glint_cal.map(|(sum, n)| {
                    (2 * n as usize >= self.cfg.calib.frames).then(|| sum.map(|s| s / n as f32))
                });
                face.glint_bias = [[0.0; 2]; 2];
                self.calibrated = Some(Calibrated {
                    light,
                    glint_zero,
                    lip_line: face.features.lip_line,
                    brow_band: face.features.brow_band,
                    ..c
                });
                self.provisional = None;
                eye_open = [1.0; 2];
                status = Status::Tracking;
            }
        }
        // The next frame's kernels, posed as the head is now; the points' last jets are
        // taken again with them here, on this frame, so that the next frame-to-frame
        // match compares jets of one bank (a change of kernels between the two would
        // read as a small displacement, the same at every frame the bank changes).
        let ipd_next = issued.as_ref().map_or(layout.ipd, |c| c.ipd) * face.fit.scale;
        let turns_next = surface::turns(issued.as_ref().unwrap_or(&layout));
        let changed = self
            .banks
            .pose(ipd_next, rotation(face.fit.pose), &turns_next, turned);
        let retake: [bool; NUM_POINTS] = std::array::from_fn(|i| ok[i] && changed[i]);
        face.features.retake_last(&self.pyr, &self.banks, &retake);
        let final_fit = face.fit;
        let gaze_deg = face.gaze;
        // The brows' inner ends across the brow from their band beside them on a nodded
        // head, where their jets slide down the band's end (`features::brow_inner_ends_on_band`).
        // This and the parallax below change the reported points only; the tracks, the
        // verification and the next frame's match keep the jets' places.
        let calib = issued.as_ref().unwrap_or(&layout);
        let on_band = features::brow_inner_ends_on_band(
            &self.pyr,
            &mut points,
            face.features.brow_band,
            final_fit.pose.pitch_deg,
            calib.ipd * final_fit.scale,
        );
        let mut placed = [false; NUM_POINTS];
        for (side, &(_, inner)) in features::BROW_ENDS.iter().enumerate() {
            placed[inner] = on_band[side];
        }
        // On a turned head, the points the jets cannot read there at the face model's
        // place (`features::far_point_to_model`), once calibrated: the far brow's outer
        // end, in the shade at the face's outline, and the near eye's inner corner, where
        // the eye turned back to the camera puts the iris, with the camera known; the
        // far nostril, whose slit's outer end the nose's side hides, in both modes.
        if self.calibrated.is_some() {
            let model = final_fit.project(calib);
            let known = self.cfg.camera.is_some();
            let rules = [
                (known, features::FAR_BROW_END_YAW_DEG, features::BROW_OUTER),
                (true, features::FAR_NOSTRIL_YAW_DEG, features::NOSTRILS),
                (
                    known,
                    features::NEAR_EYE_INNER_YAW_DEG,
                    features::EYE_INNER_MIRRORED,
                ),
            ];
            for (_, beyond, pair) in rules.into_iter().filter(|r| r.0) {
                let moved =
                    features::far_point_to_model(&mut points, &model, final_fit.pose.yaw_deg, beyond, pair);
                for (&i, m) in pair.iter().zip(moved) {
                    placed[i] |= m;
                }
            }
        }
        self.placed = placed;
        if self.cfg.patch_parallax {
            // The points where they are, not where their patches' jets show them on a
            // nodding head (as the pose was fitted to them). A point placed otherwise is
            // where it is: no patch parallax (chin up, the learned depths moved the
            // band-placed brows' inner ends 3–5 px low, `head_motion`; a model place is
            // the fit's to the corrected points already).
            let mut depth = crate::parallax::PATCH_DEPTH;
            for (d, _) in depth.iter_mut().zip(placed).filter(|(_, p)| *p) {
                *d = 0.0;
            }
            crate::parallax::correct(&mut points, &final_fit, calib, &depth);
        }
        self.state = State::Active(Box::new(face));
        TrackOutput {
            params: FrameParams {
                sequence: seq,
                capture_time_us: t,
                epoch: self.epoch(),
                face: true,
                reset: false,
                points: points.map(|p| p.to_array()),
                valid: ok,
                pose: if issued.is_some() { final_fit.pose } else { pose },
                translation: ((points[6] + points[7] + points[8] + points[9]) / 4.0).to_array(),
                scale: final_fit.scale,
                gaze_deg,
                eye_open,
            },
            status,
            calibration: issued,
        }
    }
}

/// How far back (towards the layout's `+z`) the lower lip goes for each unit it drops
/// down the face as the jaw opens. The jaw turns about its joints, which lie behind the
/// lips and above them, so the lower lip moves along a circle about them, down and back,
/// by the joint's height over its depth behind the lips: 0.55 in the face model's jaw
/// (`face::rig`, at a 63 mm inter-pupil distance 80 mm behind the mouth and 45 mm above
/// it); in people the joints lie 75–90 mm behind the lips and 25–45 mm above them
/// (0.3–0.6). On `default` (survey, camera known, contour mean, swept before the open
/// lower lip was taken at its valley) 0 → 1.54 px, 0.3 → 1.52, 0.55 → 1.50, 0.8 → 1.50
/// (with `expressions` 0.99 → 1.02), 1.2 → 1.53.
pub const JAW_BACK_PER_DROP: f32 = 0.55;

/// The lower lip's places (points 19–21) under `fit` with the jaw opened as far as
/// `last` (the lips' last tracked places) shows against `neutral` (the calibrated layout
/// under the fit): the lower lip pushed back by [`JAW_BACK_PER_DROP`] times its drop,
/// and not moved down, so that only its place along the lips changes. A turned head
/// moves a point along the lips by its depth; at the calibrated (closed) depth a 0.4
/// opening's lower lip was put 5 px towards the far corner at 20° of yaw (`default`,
/// frames 200–215; 2 px the other way at −10°, frames 120–149), where its place along
/// the lips is the model's (the lips' edge shows none). A closed or closing mouth gives
/// nothing.
fn jaw_lower_lip(
    fit: &PoseFit,
    layout: &Calibration,
    neutral: &[Vec2; NUM_POINTS],
    last: &[Vec2; NUM_POINTS],
) -> Vec<(usize, Vec2)> {
    let eyes = (neutral[6] + neutral[7] + neutral[8] + neutral[9]) / 4.0;
    let mouth = (neutral[14] + neutral[18]) / 2.0;
    let down = (mouth - eyes).normalize_or_zero();
    let drop = ((last[20] - neutral[20]).dot(down) / fit.scale.max(1e-6)).max(0.0);
    if drop <= 0.0 {
        return Vec::new();
    }
    [19usize, 20, 21]
        .into_iter()
        .map(|i| {
            let x = Vec3::from(layout.points[i]) + Vec3::Z * JAW_BACK_PER_DROP * drop;
            (i, fit.project_point(layout, x))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use facecast_protocol::Pose;

    fn fit(yaw_deg: f32) -> PoseFit {
        PoseFit {
            pose: Pose::from_array([0.0, 0.0, yaw_deg]),
            scale: 2.0,
            center: Vec2::new(320.0, 240.0),
            rms: 0.0,
            camera: None,
        }
    }

    #[test]
    fn an_opened_jaw_moves_the_lower_lip_along_the_lips_only_on_a_turned_head() {
        let layout = Calibration::generic();
        let drop = 0.2 * layout.ipd;
        for yaw in [0.0f32, 20.0, -20.0] {
            let f = fit(yaw);
            let neutral = f.project(&layout);
            let down = ((neutral[14] + neutral[18]) / 2.0 - (neutral[6] + neutral[9]) / 2.0).normalize();
            let mut last = neutral;
            for i in 19..=21 {
                last[i] += drop * f.scale * down;
            }
            let moved = jaw_lower_lip(&f, &layout, &neutral, &last);
            assert_eq!(moved.len(), 3);
            // Back by 0.55 of the drop: along the image's x by that times the yaw's sine,
            // towards the near side (a point further back turns less towards the far
            // one); not down the face.
            let expect = JAW_BACK_PER_DROP * drop * f.scale * yaw.to_radians().sin();
            for (i, p) in moved {
                let d = p - neutral[i];
                assert!(
                    (d.x.abs() - expect.abs()).abs() < 0.02 * drop * f.scale,
                    "{yaw}: {i} {d}"
                );
                assert!(d.y.abs() < 1e-3 * drop * f.scale, "{yaw}: {i} {d}");
            }
            // A closed mouth (or one closing tighter) keeps its calibrated depth.
            let mut closed = neutral;
            closed[20] -= 0.05 * layout.ipd * f.scale * down;
            assert!(jaw_lower_lip(&f, &layout, &neutral, &closed).is_empty());
            assert!(jaw_lower_lip(&f, &layout, &neutral, &neutral).is_empty());
        }
    }
}
