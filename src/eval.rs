//! `facecast eval`: the whole pipeline against the simulator's ground truth (issue 4,
//! item 8; the reporting part of issue 5; brief, "Machine-readable reports").
//!
//! Per script: the simulated camera renders each frame with its truth record, the
//! tracker (default configuration) tracks it, the result is encoded into the 64-byte
//! packet against the tracker's calibration of its epoch and decoded again, as the
//! receiver sees it. Then:
//! - the **points** of the decoded packets are scored against the truth here, from the
//!   truth records alone (none of the tracker's code): every point the truth marks
//!   visible, whatever the packet's `valid` says, on frames where both have a face;
//! - the **do-nothing baseline** is the tracker's calibrated neutral layout moved by the
//!   TRUE pose, translation and scale ([`Calibration::project`], the paper's equation 4
//!   with `δv = 0`), on frames whose expression moves some point more than 5 % of the
//!   inter-pupil distance from neutral (3D truth);
//! - pose, eye-open, gaze, false faces and re-acquisition from the truth records;
//! - the **AP error** (issue 5) by `facecast_receiver::eval::ap_error` on the decoded
//!   frames and by `ap_error_true_points` on the simulator's true 2D points, each with
//!   its neutral-avatar baseline.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Context;
use facecast_protocol::codec::Reference;
use facecast_protocol::points::{FEATURE_POINTS, PointKind};
use facecast_protocol::record::FrameRecord;
use facecast_protocol::{
    Calibration, Epoch, FrameParams, NUM_POINTS, Pinhole, PointId, Pose, decode, encode,
};
use facecast_receiver::conceal::ConcealConfig;
use facecast_receiver::eval::{
    ApErrorReport, EvalConfig, EvalError, ap_error, ap_error_shown, ap_error_true_points,
    ap_error_true_points_shown,
};
use facecast_sim::script::Script;
use facecast_sim::simulator::Simulator;
use facecast_track::{TrackOutput, Tracker, TrackerConfig};
use serde::Serialize;

/// The shipped scripts (`sim/scripts/*.toml`), compiled in so that an installed binary
/// evaluates without the source tree: `(name, TOML text)`.
pub const SHIPPED_SCRIPTS: [(&str, &str); 10] = [
    ("default", include_str!("../sim/scripts/default.toml")),
    ("expressions", include_str!("../sim/scripts/expressions.toml")),
    ("fast_motion", include_str!("../sim/scripts/fast_motion.toml")),
    ("gaze", include_str!("../sim/scripts/gaze.toml")),
    ("glasses", include_str!("../sim/scripts/glasses.toml")),
    ("head_motion", include_str!("../sim/scripts/head_motion.toml")),
    ("leave_frame", include_str!("../sim/scripts/leave_frame.toml")),
    ("neutral", include_str!("../sim/scripts/neutral.toml")),
    (
        "noise_low_light",
        include_str!("../sim/scripts/noise_low_light.toml"),
    ),
    ("occlusion", include_str!("../sim/scripts/occlusion.toml")),
];

/// Frames whose true roll, pitch or yaw is beyond this are left out of the pose RMS
/// (the paper's tracker works within ±30°).
pub const POSE_LIMIT_DEG: f32 = 30.0;

/// A frame is expressive when some point moves more than this fraction of the
/// inter-pupil distance from neutral (issue 4, "Accuracy and speed").
pub const EXPRESSIVE_IPD: f32 = 0.05;

/// Gaze is scored only on an eye the truth shows at least this open (a closed eye has
/// no gaze to measure).
pub const GAZE_MIN_OPEN: f32 = 0.5;

/// An eye counts as closed in the truth below this opening.
pub const CLOSED_TRUTH: f32 = 0.3;

/// A closure is detected when a packet reads the eye below this opening during it.
pub const CLOSED_READ: f32 = 0.5;

/// Count per-eye closures of the truth and those no packet saw: `(closures, missed)`.
fn closures(truth: &[FrameRecord], decoded: &[FrameParams]) -> (u64, u64) {
    let (mut n, mut missed) = (0, 0);
    for e in 0..2 {
        // Within a closure: whether a packet has read it.
        let mut open_run: Option<bool> = None;
        for (t, p) in truth.iter().zip(decoded) {
            let closed = t.face && t.eye_open.is_some_and(|o| o[e] < CLOSED_TRUTH);
            if closed {
                let seen = p.face && p.eye_open[e] < CLOSED_READ;
                open_run = Some(open_run.unwrap_or(false) || seen);
            } else if let Some(seen) = open_run.take() {
                n += 1;
                missed += u64::from(!seen);
            }
        }
        if let Some(seen) = open_run {
            n += 1;
            missed += u64::from(!seen);
        }
    }
    (n, missed)
}

/// A script to evaluate, by name.
#[derive(Clone, Debug)]
pub struct NamedScript {
    /// The script's file stem (or its shipped name).
    pub name: String,
    /// The performance.
    pub script: Script,
}

/// Every shipped script, parsed.
///
/// # Errors
/// Only if a shipped script does not parse (the test suite would have caught it).
pub fn shipped() -> anyhow::Result<Vec<NamedScript>> {
    SHIPPED_SCRIPTS
        .iter()
        .map(|(name, text)| {
            let script = Script::parse(text).with_context(|| format!("the shipped script `{name}`"))?;
            Ok(NamedScript {
                name: (*name).to_string(),
                script,
            })
        })
        .collect()
}

/// Read and parse the scripts at `paths`.
///
/// # Errors
/// A path that cannot be read or a file that is not a script, with the path and what
/// to do.
pub fn load(paths: &[PathBuf]) -> anyhow::Result<Vec<NamedScript>> {
    paths
        .iter()
        .map(|p| {
            let text = std::fs::read_to_string(p).with_context(|| {
                format!(
                    "reading the script {} (give the path of a performance TOML such as \
                     sim/scripts/expressions.toml, or no --script for every shipped one)",
                    p.display()
                )
            })?;
            // The script error's message already carries its cause; as a context chain
            // it would print twice.
            let script = Script::parse(&text).map_err(|e| {
                anyhow::anyhow!(
                    "{} is not a performance script (see sim/scripts/*.toml and docs/simulator.md): {e}",
                    p.display()
                )
            })?;
            Ok(NamedScript {
                name: stem(p),
                script,
            })
        })
        .collect()
}

fn stem(p: &Path) -> String {
    p.file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("script")
        .to_string()
}

/// The AP error of one source of 2D points, with its neutral-avatar baseline, pooled
/// over epochs or scripts: the receiver's report of one run, whose keys it keeps.
pub type ApSummary = ApErrorReport;

/// Pool reports (epochs, scripts), each weighted by its scored points (the per
/// region means by the report's points too, as the receiver's report does not
/// count per region), its expressive figures by expressive frames, its
/// expressive per-region means by expressive points and its moved points' means
/// by moved points.
fn pool<'a>(reports: impl IntoIterator<Item = &'a ApErrorReport>) -> ApSummary {
    let mut s = ApSummary::default();
    let mut region = RegionSums::new();
    let mut ex_region = RegionSums::new();
    for r in reports {
        if r.points == 0 {
            continue;
        }
        let w = r.points as f64;
        s.frames += r.frames;
        s.points += r.points;
        s.ap_error_iod_mean += r.ap_error_iod_mean * w;
        s.baseline_iod_mean += r.baseline_iod_mean * w;
        let we = r.expressive_frames as f64;
        s.expressive_frames += r.expressive_frames;
        s.expressive_iod_mean += r.expressive_iod_mean * we;
        s.expressive_baseline_iod_mean += r.expressive_baseline_iod_mean * we;
        add_regions(&mut region, &r.per_region, &r.baseline_per_region, w);
        s.expressive_points += r.expressive_points;
        add_regions(
            &mut ex_region,
            &r.expressive_per_region,
            &r.expressive_baseline_per_region,
            r.expressive_points as f64,
        );
        let wm = r.moved_points as f64;
        s.moved_points += r.moved_points;
        s.moved_iod_mean += r.moved_iod_mean * wm;
        s.moved_baseline_iod_mean += r.moved_baseline_iod_mean * wm;
    }
    let n = s.points.max(1) as f64;
    s.ap_error_iod_mean /= n;
    s.baseline_iod_mean /= n;
    let ne = s.expressive_frames.max(1) as f64;
    s.expressive_iod_mean /= ne;
    s.expressive_baseline_iod_mean /= ne;
    let nm = s.moved_points.max(1) as f64;
    s.moved_iod_mean /= nm;
    s.moved_baseline_iod_mean /= nm;
    (s.per_region, s.baseline_per_region) = region_means(region);
    (s.expressive_per_region, s.expressive_baseline_per_region) = region_means(ex_region);
    s
}

/// Per-region sums of (error, baseline, weight).
type RegionSums = BTreeMap<String, (f64, f64, f64)>;

/// Add one report's per-region means, weighted by `w`.
fn add_regions(
    acc: &mut RegionSums,
    means: &BTreeMap<String, f64>,
    baseline: &BTreeMap<String, f64>,
    w: f64,
) {
    for (name, e) in means {
        let b = baseline.get(name).copied().unwrap_or(0.0);
        let a = acc.entry(name.clone()).or_default();
        a.0 += e * w;
        a.1 += b * w;
        a.2 += w;
    }
}

/// The pooled means (error, baseline) of the regions with any weight.
fn region_means(acc: RegionSums) -> (BTreeMap<String, f64>, BTreeMap<String, f64>) {
    acc.into_iter()
        .filter(|(_, (_, _, w))| *w > 0.0)
        .map(|(name, (e, b, w))| ((name.clone(), e / w), (name, b / w)))
        .unzip()
}

/// The figures of one script.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ScriptReport {
    /// The script.
    pub script: String,
    /// Frames run.
    pub frames: u64,
    /// Frames where the truth has a face.
    pub truth_face_frames: u64,
    /// Of those, frames where the decoded packet has one too (the points are scored
    /// on these).
    pub scored_frames: u64,
    /// Point scores (truth-visible points on scored frames).
    pub points: u64,
    /// Mean point error, pixels: `point_error_px_mean`.
    pub point_error_px_mean: f64,
    /// The same for the tracker's output before the codec (the difference is what the
    /// 64-byte packet's quantization costs), over the same frames.
    pub tracker_point_error_px_mean: f64,
    /// Mean over eye corners, mouth corners, brow ends, pupils and nostrils, pixels.
    pub fixed_px_mean: f64,
    /// Mean over contour points (brow middles, mid-lip points), pixels.
    pub contour_px_mean: f64,
    /// 95th percentile over all scored points, pixels.
    pub p95_px: f64,
    /// Fraction of the scored points the packet marks invalid.
    pub invalid_fraction: f64,
    /// Expressive frames with a calibrated packet (the baseline needs the calibration).
    pub expressive_frames: u64,
    /// Mean point error on them, pixels.
    pub expressive_px_mean: f64,
    /// The do-nothing baseline's mean on them, pixels.
    pub baseline_px_mean: f64,
    /// `baseline_px_mean / expressive_px_mean`: how many times the tracker beats the
    /// baseline (the issue asks for ≥ 3).
    pub baseline_ratio: Option<f64>,
    /// Pose RMS error `[roll, pitch, yaw]`, degrees, on scored frames within ±30°.
    pub pose_rms_deg: [f64; 3],
    /// Eye-open mean absolute error over both eyes of scored frames.
    pub eye_open_mae: f64,
    /// Gaze RMS error over both angles of the open eyes of scored frames, degrees.
    pub gaze_rms_deg: f64,
    /// Frames where the packet reports a face and the truth has none.
    pub false_faces: u64,
    /// Times the face came back into view (truth face after a frame without).
    pub returns: u64,
    /// The longest re-acquisition after a return, frames (`None` without returns).
    pub reacquire_frames_max: Option<u64>,
    /// Returns the tracker did not re-acquire before the face left again or the end.
    pub returns_missed: u64,
    /// Frames from the first truth face to the first packet with a face.
    pub first_acquisition_frames: Option<u64>,
    /// Calibration epochs the tracker issued.
    pub epochs: usize,
    /// Eye closures in the truth: per eye, a run of face frames whose true eye-open
    /// is below [`CLOSED_TRUTH`] (a blink closes both, a wink one).
    pub closures: u64,
    /// Closures during which no packet read that eye below [`CLOSED_READ`].
    pub closures_missed: u64,
    /// AP error of what the receiver shows with the tracked, decoded points (through
    /// its concealment: dead zone, outlier check, rate limits).
    pub ap_tracked: ApSummary,
    /// AP error with the simulator's true 2D points through the codec, as shown.
    pub ap_true_points: ApSummary,
    /// `ap_tracked` on each frame's own APs, before the concealment.
    pub ap_tracked_raw: ApSummary,
    /// `ap_true_points` before the concealment.
    pub ap_true_points_raw: ApSummary,
    /// `ap_tracked.ap_error_iod_mean`, the brief's key.
    pub ap_error_iod_mean: f64,
}

/// The report of a whole evaluation, with the brief's keys at the top level.
#[derive(Clone, Debug, Default, Serialize)]
pub struct EvalReport {
    /// Mean point error over every point score of every script, pixels.
    pub point_error_px_mean: f64,
    /// Mean AP error of the tracked points over every script, inter-pupil distances.
    pub ap_error_iod_mean: f64,
    /// The same with the simulator's true 2D points.
    pub ap_error_true_points_iod_mean: f64,
    /// The neutral avatar's, on the tracked frames.
    pub ap_baseline_iod_mean: f64,
    /// On expressive frames (a point more than 5 % of the inter-pupil distance from
    /// neutral) over every script: the AP error with the tracked points, the true
    /// points, and the neutral avatar (on the true points' frames), inter-pupil
    /// distances. Issue 5 asks both to beat the neutral avatar threefold.
    pub ap_expressive: ApExpressive,
    /// The same figures on each frame's own APs, before the receiver's concealment
    /// (no dead zone, outlier check or rate limit).
    pub ap_before_concealment: ApBeforeConcealment,
    /// The avatar named on the command line.
    pub avatar: String,
    /// Per region over every script: `tracked`, `true_points`, `baseline`, and the
    /// same over the expressive frames only: `tracked_expressive`,
    /// `true_points_expressive`, `baseline_expressive`.
    pub per_region: BTreeMap<String, BTreeMap<String, f64>>,
    /// Per script.
    pub scripts: Vec<ScriptReport>,
}

/// The AP error on expressive frames, pooled over scripts (by expressive frames).
#[derive(Clone, Debug, Default, Serialize)]
pub struct ApExpressive {
    /// With the tracked points.
    pub tracked_iod_mean: f64,
    /// The neutral avatar on the tracked frames.
    pub tracked_baseline_iod_mean: f64,
    /// With the simulator's true 2D points.
    pub true_points_iod_mean: f64,
    /// The neutral avatar on the true points' frames.
    pub true_points_baseline_iod_mean: f64,
    /// On the same frames, only the points the expression moves (more than 5 % of
    /// the inter-pupil distance from neutral, as issue 4 scores the tracker against
    /// its baseline): with the tracked points.
    pub tracked_moved_iod_mean: f64,
    /// The neutral avatar on those.
    pub tracked_moved_baseline_iod_mean: f64,
    /// The moved points with the simulator's true 2D points.
    pub true_points_moved_iod_mean: f64,
    /// The neutral avatar on those.
    pub true_points_moved_baseline_iod_mean: f64,
}

/// [`EvalReport`]'s AP figures on each frame's own APs, before the concealment.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ApBeforeConcealment {
    /// Mean AP error with the tracked points, inter-pupil distances.
    pub ap_error_iod_mean: f64,
    /// The same with the true 2D points.
    pub ap_error_true_points_iod_mean: f64,
    /// On expressive frames.
    pub ap_expressive: ApExpressive,
}

fn expressive_of(tracked: &ApSummary, truep: &ApSummary) -> ApExpressive {
    ApExpressive {
        tracked_iod_mean: tracked.expressive_iod_mean,
        tracked_baseline_iod_mean: tracked.expressive_baseline_iod_mean,
        true_points_iod_mean: truep.expressive_iod_mean,
        true_points_baseline_iod_mean: truep.expressive_baseline_iod_mean,
        tracked_moved_iod_mean: tracked.moved_iod_mean,
        tracked_moved_baseline_iod_mean: tracked.moved_baseline_iod_mean,
        true_points_moved_iod_mean: truep.moved_iod_mean,
        true_points_moved_baseline_iod_mean: truep.moved_baseline_iod_mean,
    }
}

/// Running sums of point scores.
#[derive(Default)]
struct PointSums {
    all: Vec<f64>,
    fixed: (f64, u64),
    contour: (f64, u64),
    invalid: u64,
    ex_frames: u64,
    ex_err: f64,
    ex_base: f64,
    ex_n: u64,
    pose_sq: [f64; 3],
    pose_n: u64,
    eye_abs: f64,
    eye_n: u64,
    gaze_sq: f64,
    gaze_n: u64,
}

fn v3(rec: &FrameRecord, field: &str) -> Option<[[f32; 3]; NUM_POINTS]> {
    serde_json::from_value(rec.extra.get(field)?.clone()).ok()
}

fn dist2(a: [f32; 2], b: [f32; 2]) -> f64 {
    (((a[0] - b[0]) as f64).powi(2) + ((a[1] - b[1]) as f64).powi(2)).sqrt()
}

fn dist3(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

impl PointSums {
    /// Score the decoded frame `p` against `truth`; `calib` is the calibration of
    /// `p`'s epoch when the tracker has issued it.
    fn score(
        &mut self,
        p: &FrameParams,
        truth: &FrameRecord,
        calib: Option<&Calibration>,
    ) -> anyhow::Result<()> {
        let frame = truth.frame;
        let need = |f: &str| anyhow::anyhow!("truth frame {frame} has a face but no `{f}`");
        let tp = truth.points.ok_or_else(|| need("points"))?;
        let visible = truth.valid.unwrap_or([true; NUM_POINTS]);
        let mut errs = [0.0f64; NUM_POINTS];
        for i in 0..NUM_POINTS {
            if !visible[i] {
                continue;
            }
            let e = dist2(p.points[i], tp[i]);
            errs[i] = e;
            self.all.push(e);
            let bucket = match FEATURE_POINTS[i].kind {
                PointKind::Contour => &mut self.contour,
                PointKind::Corner | PointKind::Pupil | PointKind::Nostril => &mut self.fixed,
            };
            bucket.0 += e;
            bucket.1 += 1;
            if !p.valid[i] {
                self.invalid += 1;
            }
        }
        // The do-nothing baseline on expressive frames.
        if let (Some(calib), Some(front), Some(neutral), Some(pose), Some(t), Some(scale)) = (
            calib,
            v3(truth, "points3d_front"),
            v3(truth, "neutral3d_front"),
            truth.pose_deg,
            truth.translation_px,
            truth.extra.get("scale").and_then(|s| s.as_f64()),
        ) {
            let ipd_mm = dist3(
                neutral[PointId::RightPupil.index()],
                neutral[PointId::LeftPupil.index()],
            );
            let expressive = front
                .iter()
                .zip(&neutral)
                .any(|(a, b)| dist3(*a, *b) > EXPRESSIVE_IPD * ipd_mm);
            if expressive && ipd_mm > 0.0 && calib.ipd > 0.0 {
                // Pixels per calibration unit: px/mm times mm per unit.
                let s = scale as f32 * ipd_mm / calib.ipd;
                let base = calib.project(Pose::from_array(pose), t, s);
                self.ex_frames += 1;
                for i in (0..NUM_POINTS).filter(|&i| visible[i]) {
                    self.ex_err += errs[i];
                    self.ex_base += dist2(base[i], tp[i]);
                    self.ex_n += 1;
                }
            }
        }
        if let Some(pose) = truth.pose_deg
            && pose.iter().all(|a| a.abs() <= POSE_LIMIT_DEG)
        {
            let got = p.pose.to_array();
            for k in 0..3 {
                self.pose_sq[k] += ((got[k] - pose[k]) as f64).powi(2);
            }
            self.pose_n += 1;
        }
        if let Some(open) = truth.eye_open {
            for e in 0..2 {
                self.eye_abs += (p.eye_open[e] - open[e]).abs() as f64;
                self.eye_n += 1;
                let pupil = [PointId::RightPupil, PointId::LeftPupil][e].index();
                if let Some(g) = truth.gaze_deg
                    && open[e] >= GAZE_MIN_OPEN
                    && visible[pupil]
                {
                    for (got, want) in p.gaze_deg[e].iter().zip(&g[e]) {
                        self.gaze_sq += ((got - want) as f64).powi(2);
                        self.gaze_n += 1;
                    }
                }
            }
        }
        Ok(())
    }
}

fn mean(sum: f64, n: u64) -> f64 {
    if n == 0 { 0.0 } else { sum / n as f64 }
}

/// The `q` quantile (0–1) of `v`, nearest rank; 0 for an empty list.
fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let k = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    v[k]
}

/// Run the pipeline over `script` for at most `max_frames` frames and score it;
/// `progress` is called with the frame count after each frame.
///
/// # Errors
/// When the script's subject cannot be built, a frame cannot be tracked, or a truth
/// record lacks what the scoring needs.
pub fn evaluate(
    named: &NamedScript,
    max_frames: Option<u64>,
    progress: impl FnMut(u64),
) -> anyhow::Result<ScriptReport> {
    evaluate_with(named, max_frames, Setup::default(), progress)
}

/// How the pipeline under evaluation is set up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setup {
    /// The camera model both ends use.
    pub geometry: Geometry,
    /// The receiver's dead zone ([`ConcealConfig::dead_zone_iod`]).
    pub dead_zone_iod: f32,
    /// The dead zone's hysteresis ([`ConcealConfig::dead_zone_open`]).
    pub dead_zone_open: f32,
    /// The receiver's 1€ filter ([`ConcealConfig::smooth_min_cutoff_hz`]).
    pub smooth_min_cutoff_hz: f32,
}

impl Default for Setup {
    fn default() -> Self {
        Setup {
            geometry: Geometry::default(),
            dead_zone_iod: ConcealConfig::default().dead_zone_iod,
            dead_zone_open: ConcealConfig::default().dead_zone_open,
            smooth_min_cutoff_hz: ConcealConfig::default().smooth_min_cutoff_hz,
        }
    }
}

/// Which camera model the sender and the receiver share.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Geometry {
    /// The sender announces the simulated camera; the tracker calibrates through it and
    /// the receiver inverts the pinhole (what `facecast-sender send` does).
    #[default]
    Pinhole,
    /// The paper's weak perspective at both ends (a sender that does not know its
    /// camera).
    WeakPerspective,
}

/// [`evaluate`] with the camera model and the receiver's dead zone chosen.
///
/// # Errors
/// As [`evaluate`].
pub fn evaluate_with(
    named: &NamedScript,
    max_frames: Option<u64>,
    setup: Setup,
    mut progress: impl FnMut(u64),
) -> anyhow::Result<ScriptReport> {
    let geometry = setup.geometry;
    let mut sim = Simulator::new(named.script.clone())
        .with_context(|| format!("simulating the script `{}`", named.name))?;
    let frames = max_frames.map_or(sim.frame_count(), |n| n.min(sim.frame_count()));
    // The tracker calibrates through the camera, which the sender announces, as
    // `facecast-sender send` does with the simulated camera.
    let camera = (geometry == Geometry::Pinhole).then_some(sim.camera().pinhole());
    let mut tracker = Tracker::new(TrackerConfig {
        camera,
        ..TrackerConfig::default()
    });
    let mut scorer = Scorer::new(&named.name)
        .with_camera(camera)
        .with_dead_zone(setup.dead_zone_iod, setup.dead_zone_open)
        .with_smoothing(setup.smooth_min_cutoff_hz);
    for n in 0..frames {
        let sf = sim.render(n);
        let out = tracker
            .track(&sf.frame)
            .with_context(|| format!("tracking frame {n} of `{}`", named.name))?;
        scorer.push(&out, sf.truth)?;
        progress(n + 1);
    }
    scorer.finish()
}

/// Scores tracked frames against the simulator's truth one at a time, so that both
/// `facecast eval` (which drives the simulator and the tracker itself) and `facecast
/// demo` (which sees them through the sender daemon's tap) score the same way. Each
/// frame is scored as the receiver sees it: encoded against its epoch's calibration
/// (the generic layout before the first) and decoded again.
pub struct Scorer {
    calibs: BTreeMap<Epoch, Calibration>,
    generic: Calibration,
    reference: Reference,
    truth: Vec<FrameRecord>,
    decoded: Vec<FrameParams>,
    sums: PointSums,
    rep: ScriptReport,
    // Re-acquisition: the frame the face last came back at, while not yet re-acquired.
    pending_return: Option<u64>,
    reacquire: Vec<u64>,
    prev_truth_face: Option<bool>,
    raw_sum: f64,
    raw_n: u64,
    camera: Option<Pinhole>,
    conceal: ConcealConfig,
}

impl Scorer {
    /// A scorer for the script (or run) called `name`.
    pub fn new(name: &str) -> Scorer {
        Scorer {
            calibs: BTreeMap::new(),
            generic: Calibration::generic(),
            reference: Reference::default(),
            truth: Vec::new(),
            decoded: Vec::new(),
            sums: PointSums::default(),
            rep: ScriptReport {
                script: name.to_string(),
                ..ScriptReport::default()
            },
            pending_return: None,
            reacquire: Vec::new(),
            prev_truth_face: None,
            raw_sum: 0.0,
            raw_n: 0,
            camera: None,
            conceal: ConcealConfig::default(),
        }
    }

    /// Score with the receiver's dead zone at `iod` inter-pupil distances (0: off) and
    /// its hysteresis opening at `open` widths (0: off).
    pub fn with_dead_zone(mut self, iod: f32, open: f32) -> Scorer {
        self.conceal.dead_zone_iod = iod;
        self.conceal.dead_zone_open = open;
        self
    }

    /// Score with the receiver's 1€ filter at a resting cutoff of `hz` (0: off).
    pub fn with_smoothing(mut self, hz: f32) -> Scorer {
        self.conceal.smooth_min_cutoff_hz = hz;
        self
    }

    /// Score as a receiver that knows the sender's `camera` (its Hello said), which
    /// inverts the pinhole; the tracker must then have calibrated through the same
    /// camera ([`TrackerConfig::camera`]).
    pub fn with_camera(mut self, camera: Option<Pinhole>) -> Scorer {
        self.camera = camera;
        self
    }

    /// Score the next frame: what the tracker made of it and the truth of the same
    /// instant.
    ///
    /// # Errors
    /// When the packet does not decode or a truth record lacks what the scoring needs.
    pub fn push(&mut self, out: &TrackOutput, t: FrameRecord) -> anyhow::Result<()> {
        let n = self.rep.frames;
        let Scorer {
            calibs,
            generic,
            reference,
            truth,
            decoded,
            sums,
            rep,
            pending_return,
            reacquire,
            prev_truth_face,
            raw_sum,
            raw_n,
            camera: _,
            conceal: _,
        } = self;
        let named_name = rep.script.clone();
        if let Some(c) = &out.calibration {
            calibs.insert(c.epoch, c.clone());
        }
        let calib = calibs.get(&out.params.epoch);
        let packet = encode(&out.params, calib.unwrap_or(generic));
        let p = decode(&packet, calib.unwrap_or(generic), *reference)
            .with_context(|| format!("decoding the packet of frame {n} of `{}`", named_name))?;
        *reference = Reference::of(&p);
        if t.face {
            rep.truth_face_frames += 1;
            if p.face {
                rep.scored_frames += 1;
                sums.score(&p, &t, calib)?;
                if out.params.face
                    && let Some(tp) = t.points
                {
                    let vis = t.valid.unwrap_or([true; NUM_POINTS]);
                    for i in (0..NUM_POINTS).filter(|&i| vis[i]) {
                        *raw_sum += dist2(out.params.points[i], tp[i]);
                        *raw_n += 1;
                    }
                }
                if rep.first_acquisition_frames.is_none() {
                    let first = truth
                        .iter()
                        .position(|r: &FrameRecord| r.face)
                        .unwrap_or(n as usize);
                    rep.first_acquisition_frames = Some(n - first as u64);
                }
            }
            if *prev_truth_face == Some(false) {
                rep.returns += 1;
                if pending_return.is_some() {
                    rep.returns_missed += 1;
                }
                *pending_return = Some(n);
            }
            if p.face
                && let Some(k) = pending_return.take()
            {
                reacquire.push(n - k);
            }
        } else {
            if p.face {
                rep.false_faces += 1;
            }
            if pending_return.take().is_some() {
                rep.returns_missed += 1;
            }
        }
        *prev_truth_face = Some(t.face);
        truth.push(t);
        decoded.push(p);
        rep.frames += 1;
        Ok(())
    }

    /// The report of every frame pushed.
    ///
    /// # Errors
    /// When the AP error cannot be computed from the truth records.
    pub fn finish(self) -> anyhow::Result<ScriptReport> {
        let Scorer {
            calibs,
            truth,
            decoded,
            mut sums,
            mut rep,
            pending_return,
            reacquire,
            raw_sum,
            raw_n,
            camera,
            ..
        } = self;
        let named_name = rep.script.clone();
        if pending_return.is_some() {
            rep.returns_missed += 1;
        }
        rep.reacquire_frames_max = reacquire.iter().copied().max();
        rep.epochs = calibs.len();
        (rep.closures, rep.closures_missed) = closures(&truth, &decoded);

        rep.points = sums.all.len() as u64;
        rep.point_error_px_mean = mean(sums.all.iter().sum(), rep.points);
        rep.tracker_point_error_px_mean = mean(raw_sum, raw_n);
        rep.fixed_px_mean = mean(sums.fixed.0, sums.fixed.1);
        rep.contour_px_mean = mean(sums.contour.0, sums.contour.1);
        rep.p95_px = quantile(&mut sums.all, 0.95);
        rep.invalid_fraction = mean(sums.invalid as f64, rep.points);
        rep.expressive_frames = sums.ex_frames;
        rep.expressive_px_mean = mean(sums.ex_err, sums.ex_n);
        rep.baseline_px_mean = mean(sums.ex_base, sums.ex_n);
        rep.baseline_ratio = (sums.ex_n > 0 && rep.expressive_px_mean > 0.0)
            .then(|| rep.baseline_px_mean / rep.expressive_px_mean);
        rep.pose_rms_deg = sums.pose_sq.map(|s| mean(s, sums.pose_n).sqrt());
        rep.eye_open_mae = mean(sums.eye_abs, sums.eye_n);
        rep.gaze_rms_deg = mean(sums.gaze_sq, sums.gaze_n).sqrt();

        // AP error: each epoch's frames against its calibration.
        let cfg = EvalConfig {
            camera,
            ..EvalConfig::default()
        };
        let conceal = self.conceal;
        let (mut tracked, mut tracked_raw) = (Vec::new(), Vec::new());
        for (epoch, calib) in &calibs {
            let of_epoch: Vec<FrameParams> = decoded.iter().filter(|p| p.epoch == *epoch).cloned().collect();
            let faces: Vec<FrameParams> = of_epoch.iter().filter(|p| p.face).cloned().collect();
            for (out, r) in [
                (
                    &mut tracked,
                    ap_error_shown(&of_epoch, calib, &truth, &cfg, conceal),
                ),
                (&mut tracked_raw, ap_error(&faces, calib, &truth, &cfg)),
            ] {
                match r {
                    Ok(r) => out.push(r),
                    Err(EvalError::NoFace) => {}
                    Err(e) => return Err(e).with_context(|| format!("AP error of `{}`", named_name)),
                }
            }
        }
        rep.ap_tracked = pool(&tracked);
        rep.ap_tracked_raw = pool(&tracked_raw);
        rep.ap_error_iod_mean = rep.ap_tracked.ap_error_iod_mean;
        let true_points = |r: Result<ApErrorReport, EvalError>| match r {
            Ok(r) => Ok(pool([&r])),
            Err(EvalError::NoFace) => Ok(ApSummary::default()),
            Err(e) => Err(e).with_context(|| format!("AP error of `{}`'s true points", named_name)),
        };
        rep.ap_true_points = true_points(ap_error_true_points_shown(&truth, &cfg, conceal))?;
        rep.ap_true_points_raw = true_points(ap_error_true_points(&truth, &cfg))?;
        Ok(rep)
    }
}

/// The whole report from the per-script ones: point means pooled over every point
/// score, AP means over every AP point score.
pub fn summarize(scripts: Vec<ScriptReport>, avatar: &str) -> EvalReport {
    let points: u64 = scripts.iter().map(|s| s.points).sum();
    let point_sum: f64 = scripts
        .iter()
        .map(|s| s.point_error_px_mean * s.points as f64)
        .sum();
    let tracked = pool(scripts.iter().map(|s| &s.ap_tracked));
    let truep = pool(scripts.iter().map(|s| &s.ap_true_points));
    let tracked_raw = pool(scripts.iter().map(|s| &s.ap_tracked_raw));
    let truep_raw = pool(scripts.iter().map(|s| &s.ap_true_points_raw));
    let mut per_region: BTreeMap<String, BTreeMap<String, f64>> = BTreeMap::new();
    for (name, e) in &tracked.per_region {
        let r = per_region.entry(name.clone()).or_default();
        r.insert("tracked".into(), *e);
        r.insert(
            "baseline".into(),
            tracked.baseline_per_region.get(name).copied().unwrap_or(0.0),
        );
    }
    for (name, e) in &truep.per_region {
        per_region
            .entry(name.clone())
            .or_default()
            .insert("true_points".into(), *e);
    }
    for (name, e) in &tracked.expressive_per_region {
        let r = per_region.entry(name.clone()).or_default();
        r.insert("tracked_expressive".into(), *e);
        r.insert(
            "baseline_expressive".into(),
            tracked
                .expressive_baseline_per_region
                .get(name)
                .copied()
                .unwrap_or(0.0),
        );
    }
    for (name, e) in &truep.expressive_per_region {
        per_region
            .entry(name.clone())
            .or_default()
            .insert("true_points_expressive".into(), *e);
    }
    EvalReport {
        point_error_px_mean: mean(point_sum, points),
        ap_error_iod_mean: tracked.ap_error_iod_mean,
        ap_error_true_points_iod_mean: truep.ap_error_iod_mean,
        ap_baseline_iod_mean: tracked.baseline_iod_mean,
        ap_expressive: expressive_of(&tracked, &truep),
        ap_before_concealment: ApBeforeConcealment {
            ap_error_iod_mean: tracked_raw.ap_error_iod_mean,
            ap_error_true_points_iod_mean: truep_raw.ap_error_iod_mean,
            ap_expressive: expressive_of(&tracked_raw, &truep_raw),
        },
        avatar: avatar.to_string(),
        per_region,
        scripts,
    }
}

/// Three fractions as "a / b / c" percentages, or "–" when there is nothing to score.
fn percents(any: bool, v: [f64; 3]) -> String {
    if any {
        format!("{:.2} / {:.2} / {:.2}", v[0] * 100.0, v[1] * 100.0, v[2] * 100.0)
    } else {
        "–".into()
    }
}

impl std::fmt::Display for EvalReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "| script | frames | all px (before codec) | fixed px | contour px | p95 px | invalid | expr: tracker / baseline px | \
             pose rms r/p/y ° | eye-open MAE | gaze rms ° | closures missed | false faces | re-acq max | AP tracked / true / baseline %iod | AP expr: tracked / true / baseline %iod | AP expr, moved points: tracked / true / baseline %iod |"
        )?;
        writeln!(
            f,
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
        )?;
        for s in &self.scripts {
            let expr = if s.expressive_frames > 0 {
                format!("{:.2} / {:.2}", s.expressive_px_mean, s.baseline_px_mean)
            } else {
                "–".into()
            };
            let reacq = s.reacquire_frames_max.map_or("–".into(), |k| k.to_string());
            writeln!(
                f,
                "| {} | {} | {:.2} ({:.2}) | {:.2} | {:.2} | {:.2} | {:.1} % | {} | {:.2}/{:.2}/{:.2} | {:.3} | {:.2} | {} of {} | {} | {}{} | {:.2} / {:.2} / {:.2} | {} | {} |",
                s.script,
                s.frames,
                s.point_error_px_mean,
                s.tracker_point_error_px_mean,
                s.fixed_px_mean,
                s.contour_px_mean,
                s.p95_px,
                s.invalid_fraction * 100.0,
                expr,
                s.pose_rms_deg[0],
                s.pose_rms_deg[1],
                s.pose_rms_deg[2],
                s.eye_open_mae,
                s.gaze_rms_deg,
                s.closures_missed,
                s.closures,
                s.false_faces,
                reacq,
                if s.returns_missed > 0 {
                    format!(" ({} missed)", s.returns_missed)
                } else {
                    String::new()
                },
                s.ap_tracked.ap_error_iod_mean * 100.0,
                s.ap_true_points.ap_error_iod_mean * 100.0,
                s.ap_tracked.baseline_iod_mean * 100.0,
                percents(
                    s.ap_tracked.expressive_frames > 0,
                    [
                        s.ap_tracked.expressive_iod_mean,
                        s.ap_true_points.expressive_iod_mean,
                        s.ap_tracked.expressive_baseline_iod_mean
                    ]
                ),
                percents(
                    s.ap_tracked.moved_points > 0,
                    [
                        s.ap_tracked.moved_iod_mean,
                        s.ap_true_points.moved_iod_mean,
                        s.ap_tracked.moved_baseline_iod_mean
                    ]
                ),
            )?;
        }
        writeln!(f)?;
        writeln!(
            f,
            "| region | AP tracked %iod | AP true points %iod | neutral avatar %iod | expressive frames: tracked / true points / neutral avatar %iod |"
        )?;
        writeln!(f, "|---|---|---|---|---|")?;
        for (name, r) in &self.per_region {
            let g = |k: &str| r.get(k).map_or("–".into(), |v| format!("{:.2}", v * 100.0));
            writeln!(
                f,
                "| {name} | {} | {} | {} | {} / {} / {} |",
                g("tracked"),
                g("true_points"),
                g("baseline"),
                g("tracked_expressive"),
                g("true_points_expressive"),
                g("baseline_expressive")
            )?;
        }
        writeln!(f)?;
        writeln!(
            f,
            "point_error_px_mean {:.3}  ap_error_iod_mean {:.4}  (true points {:.4}, neutral avatar {:.4})",
            self.point_error_px_mean,
            self.ap_error_iod_mean,
            self.ap_error_true_points_iod_mean,
            self.ap_baseline_iod_mean
        )?;
        let e = &self.ap_expressive;
        let ratio = |b: f64, a: f64| if a > 0.0 { b / a } else { f64::NAN };
        writeln!(
            f,
            "expressive frames: AP tracked {:.4} (neutral avatar {:.4}, {:.2}x), true points {:.4} (neutral avatar {:.4}, {:.2}x)",
            e.tracked_iod_mean,
            e.tracked_baseline_iod_mean,
            ratio(e.tracked_baseline_iod_mean, e.tracked_iod_mean),
            e.true_points_iod_mean,
            e.true_points_baseline_iod_mean,
            ratio(e.true_points_baseline_iod_mean, e.true_points_iod_mean)
        )?;
        writeln!(
            f,
            "  on the points the expression moves (> 5 % of the ipd): AP tracked {:.4} (neutral avatar {:.4}, {:.2}x), true points {:.4} (neutral avatar {:.4}, {:.2}x)",
            e.tracked_moved_iod_mean,
            e.tracked_moved_baseline_iod_mean,
            ratio(e.tracked_moved_baseline_iod_mean, e.tracked_moved_iod_mean),
            e.true_points_moved_iod_mean,
            e.true_points_moved_baseline_iod_mean,
            ratio(
                e.true_points_moved_baseline_iod_mean,
                e.true_points_moved_iod_mean
            )
        )?;
        let b = &self.ap_before_concealment;
        let be = &b.ap_expressive;
        writeln!(
            f,
            "before the receiver's concealment: ap_error_iod_mean {:.4} (true points {:.4}); expressive: tracked {:.4} ({:.2}x), true points {:.4} ({:.2}x)",
            b.ap_error_iod_mean,
            b.ap_error_true_points_iod_mean,
            be.tracked_iod_mean,
            ratio(be.tracked_baseline_iod_mean, be.tracked_iod_mean),
            be.true_points_iod_mean,
            ratio(be.true_points_baseline_iod_mean, be.true_points_iod_mean)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A truth record of the generic subject, frontal, with the lower lip dropped
    /// `jaw` mm, and the frame a perfect tracker would send for it.
    fn frame(jaw: f32) -> (FrameRecord, FrameParams, Calibration) {
        let calib = Calibration::generic();
        let (t, s) = ([320.0, 240.0], 2.0);
        let lip = PointId::LowerLipCenter.index();
        let mut points = calib.project(Pose::FRONTAL, t, s);
        points[lip][1] += jaw * s;
        let mut front = calib.points;
        front[lip][1] += jaw;
        let mut p = FrameParams::no_face(0, 0, calib.epoch);
        p.face = true;
        p.points = points;
        p.valid = [true; NUM_POINTS];
        p.translation = t;
        p.scale = s;
        p.eye_open = [1.0; 2];
        let mut rec = FrameRecord::from_params(0, &p);
        rec.extra.insert("scale".into(), serde_json::json!(s));
        rec.extra
            .insert("points3d_front".into(), serde_json::json!(front));
        rec.extra
            .insert("neutral3d_front".into(), serde_json::json!(calib.points));
        (rec, p, calib)
    }

    #[test]
    fn exact_points_score_zero_and_the_baseline_misses_the_expression() {
        let (rec, p, calib) = frame(8.0);
        let mut sums = PointSums::default();
        sums.score(&p, &rec, Some(&calib)).unwrap();
        assert_eq!(sums.all.len(), NUM_POINTS);
        assert!(sums.all.iter().all(|&e| e < 1e-4), "{:?}", sums.all);
        assert_eq!(sums.ex_frames, 1);
        // The baseline misses the lip by the drop, 8 mm at 2 px/mm, on one point of 22.
        assert!((sums.ex_base - 16.0).abs() < 1e-3, "{}", sums.ex_base);
        assert_eq!(sums.fixed.1 + sums.contour.1, NUM_POINTS as u64);
        assert!(sums.contour.1 > 0 && sums.fixed.1 > sums.contour.1);
    }

    #[test]
    fn a_small_expression_is_not_expressive_and_invisible_points_are_not_scored() {
        let (mut rec, mut p, calib) = frame(1.0);
        let hidden = PointId::LeftPupil.index();
        rec.valid.as_mut().unwrap()[hidden] = false;
        p.points[hidden] = [0.0, 0.0];
        p.valid[PointId::RightPupil.index()] = false;
        let mut sums = PointSums::default();
        sums.score(&p, &rec, Some(&calib)).unwrap();
        assert_eq!(sums.ex_frames, 0);
        assert_eq!(sums.all.len(), NUM_POINTS - 1);
        assert!(sums.all.iter().all(|&e| e < 1e-4));
        // A point the packet marks invalid is still scored, and counted as invalid.
        assert_eq!(sums.invalid, 1);
    }

    #[test]
    fn closures_are_counted_per_eye_and_missed_when_no_packet_reads_them() {
        let (rec, p, _) = frame(0.0);
        let open = [[1.0, 1.0], [0.1, 0.1], [0.0, 0.1], [1.0, 1.0], [1.0, 0.0]];
        let read = [[1.0, 1.0], [0.9, 0.2], [0.2, 0.9], [1.0, 1.0], [1.0, 0.9]];
        let truth: Vec<FrameRecord> = open
            .iter()
            .map(|&o| FrameRecord {
                eye_open: Some(o),
                ..rec.clone()
            })
            .collect();
        let decoded: Vec<FrameParams> = read
            .iter()
            .map(|&o| FrameParams {
                eye_open: o,
                ..p.clone()
            })
            .collect();
        // A blink (frames 1–2, both eyes read closed at some point) and a wink of the
        // left eye at the end that the packet reads 0.9: three closures, one missed.
        assert_eq!(closures(&truth, &decoded), (3, 1));
    }

    #[test]
    fn quantile_is_the_nearest_rank() {
        let mut v: Vec<f64> = (1..=100).rev().map(f64::from).collect();
        assert_eq!(quantile(&mut v, 0.95), 95.0);
        assert_eq!(quantile(&mut v, 0.0), 1.0);
        assert_eq!(quantile(&mut [], 0.5), 0.0);
    }

    #[test]
    fn shipped_scripts_all_parse() {
        let s = shipped().unwrap();
        assert_eq!(s.len(), SHIPPED_SCRIPTS.len());
        assert!(s.iter().all(|n| n.script.frame_count() > 0));
    }
}
