//! The tracker on a real face (issue 4: "The tracker must also work on real facial
//! texture, not only on the simulator's").
//!
//! The scene is a photograph, not the simulator: NASA's public-domain portrait of
//! Eileen Collins (`tests/data/real_face/`, source, licence and the hand annotation in
//! its README). It is made into the active-IR interlaced frames an on-axis/off-axis IR
//! camera would give of that face: the photograph is the odd (off-axis, dark-pupil)
//! field's scene; the even (on-axis) field is the same scene with the bright pupil, a
//! disc of the pupil's size at the hand-annotated pupil centres (the retina's
//! retro-reflection, paper section 2.1). Each field is sampled at its own rows and its
//! own instant (the even field 1/60 s before the odd one) and gets its own read noise.
//! Over the sequence the photograph moves by known similarity transforms (shift,
//! rotation, scale), so the truth of every frame is the 22 hand-annotated points moved
//! by that frame's transform. Nothing here uses the simulator's face rendering, and the
//! scoring reads only the tracker's `FrameParams`.
//!
//! `real_face_tracks` asserts what holds; `real_face_report` (ignored: it writes into
//! `docs/`) prints the per-point table and draws `docs/images/real_face_track.png`:
//!
//! `cargo test --release -p facecast-sender --test real_face -- --ignored --nocapture`

use std::f32::consts::PI;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use facecast_protocol::points::{FEATURE_POINTS, PointKind};
use facecast_protocol::{FrameParams, GrayFrame, NUM_POINTS};
use facecast_sender::overlay::{RgbImage, overlay};
use facecast_session::relay::SplitMix64;
use facecast_track::features::layout_guess;
use facecast_track::fields::{Fields, Pyramid};
use facecast_track::gabor::Bank;
use facecast_track::jet;
use facecast_track::{ModelJets, Status, Tracker, TrackerConfig};
use glam::{Mat2, Vec2};

/// The 22 points of BRIEF.md annotated by hand on `collins_face.png` (pixel centres at
/// integer coordinates, about ±2 px; the README beside the image has the same table).
const ANNOTATION: [[f32; 2]; NUM_POINTS] = [
    [89.0, 91.5],   // 0 right_brow_outer
    [100.0, 88.5],  // 1 right_brow_middle
    [113.0, 92.5],  // 2 right_brow_inner
    [137.5, 92.0],  // 3 left_brow_inner
    [149.0, 90.5],  // 4 left_brow_middle
    [162.0, 94.5],  // 5 left_brow_outer
    [92.0, 100.0],  // 6 right_eye_outer
    [111.5, 101.0], // 7 right_eye_inner
    [135.0, 103.5], // 8 left_eye_inner
    [159.0, 103.5], // 9 left_eye_outer
    [103.5, 100.5], // 10 right_pupil
    [147.0, 103.0], // 11 left_pupil
    [116.0, 130.5], // 12 right_nostril
    [131.0, 131.5], // 13 left_nostril
    [103.3, 140.5], // 14 mouth_right_corner
    [114.0, 136.5], // 15 upper_lip_right
    [123.0, 136.0], // 16 upper_lip_center
    [132.0, 136.5], // 17 upper_lip_left
    [142.8, 141.0], // 18 mouth_left_corner
    [133.0, 154.5], // 19 lower_lip_left
    [123.0, 156.0], // 20 lower_lip_center
    [113.0, 154.5], // 21 lower_lip_right
];

/// Frame size of the simulated camera and of the tracker's tests.
const W: usize = 640;
const H: usize = 480;
/// Frames in the sequence (3 s at 30 fps).
const FRAMES: usize = 90;
const FPS: f32 = 30.0;
/// Inter-pupil distance in the frame before the motion, pixels (the shipped scripts'
/// 107–117 px).
const IPD_PX: f32 = 110.0;
/// Where the pupils' midpoint sits in the frame before the motion.
const CENTRE: Vec2 = Vec2::new(320.0, 220.0);
/// Pupil radius over the inter-pupil distance: 2.8 mm of 63 mm, as the face model's.
const PUPIL_OVER_IPD: f32 = 2.8 / 63.0;
/// Grey level of the bright pupil in the on-axis field (the simulator's 0.8 radiance
/// at gain 300 is 240).
const BRIGHT_PUPIL: f32 = 235.0;
/// Read noise per field, grey levels (the simulator's default).
const NOISE_STD: f32 = 1.5;
/// The frames held still at the start, in which the tracker calibrates.
const STILL: f32 = 10.0;

/// What the camera makes of the face: its size, the bright pupil's level and the noise.
#[derive(Clone, Copy, Debug)]
struct Scene {
    /// Inter-pupil distance before the motion, pixels.
    ipd: f32,
    /// Grey level of the bright pupil.
    bright: f32,
    /// Read noise per field, grey levels.
    noise: f32,
}

/// The scene the test asserts on.
const SCENE: Scene = Scene {
    ipd: IPD_PX,
    bright: BRIGHT_PUPIL,
    noise: NOISE_STD,
};

/// The scene: the grey photograph, as floats.
struct Photo {
    w: usize,
    h: usize,
    px: Vec<f32>,
}

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/real_face")
}

impl Photo {
    fn load() -> Photo {
        let path = data_dir().join("collins_face.png");
        let file = File::open(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut dec = png::Decoder::new(std::io::BufReader::new(file));
        dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
        let mut reader = dec.read_info().expect("collins_face.png is a PNG");
        let mut buf = vec![0; reader.output_buffer_size().expect("small image")];
        let info = reader.next_frame(&mut buf).expect("PNG decodes");
        assert_eq!(
            info.color_type,
            png::ColorType::Grayscale,
            "the committed crop is 8-bit grey"
        );
        let (w, h) = (info.width as usize, info.height as usize);
        Photo {
            w,
            h,
            px: buf[..w * h].iter().map(|&v| v as f32).collect(),
        }
    }

    /// Catmull-Rom bicubic sample at `p` (pixel centres at integers); `None` outside.
    fn sample(&self, p: Vec2) -> Option<f32> {
        let (x0, y0) = (p.x.floor(), p.y.floor());
        if x0 < 1.0 || y0 < 1.0 || x0 + 2.0 >= self.w as f32 || y0 + 2.0 >= self.h as f32 {
            return None;
        }
        let (fx, fy) = (p.x - x0, p.y - y0);
        let wts = |t: f32| {
            let t2 = t * t;
            let t3 = t2 * t;
            [
                0.5 * (-t3 + 2.0 * t2 - t),
                0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
                0.5 * (-3.0 * t3 + 4.0 * t2 + t),
                0.5 * (t3 - t2),
            ]
        };
        let (wx, wy) = (wts(fx), wts(fy));
        let (xi, yi) = (x0 as usize - 1, y0 as usize - 1);
        let mut acc = 0.0;
        for (j, wyj) in wy.iter().enumerate() {
            let row = &self.px[(yi + j) * self.w + xi..(yi + j) * self.w + xi + 4];
            acc += wyj * (wx[0] * row[0] + wx[1] * row[1] + wx[2] * row[2] + wx[3] * row[3]);
        }
        Some(acc)
    }
}

/// A similarity transform of the photograph into the frame: `frame = t + s·R(θ)·photo`.
#[derive(Clone, Copy, Debug)]
struct Sim2 {
    m: Mat2,
    t: Vec2,
}

impl Sim2 {
    fn apply(&self, p: Vec2) -> Vec2 {
        self.m * p + self.t
    }
    fn inverse(&self) -> Sim2 {
        let mi = self.m.inverse();
        Sim2 {
            m: mi,
            t: -(mi * self.t),
        }
    }
}

fn pupils_photo() -> [Vec2; 2] {
    [Vec2::from(ANNOTATION[10]), Vec2::from(ANNOTATION[11])]
}

/// The known motion at time `s` in frames (the odd field of frame `k` is at `s = k`):
/// still for [`STILL`] frames, then a smooth mix of shift (±24 px, ±10 px), roll
/// (±5°) and scale (±6 %) about the pupils' midpoint.
fn motion(scene: &Scene, s: f32) -> Sim2 {
    let [pr, pl] = pupils_photo();
    let mid = (pr + pl) / 2.0;
    let s0 = scene.ipd / pr.distance(pl);
    let u = ((s - STILL) / 15.0).clamp(0.0, 1.0);
    let ramp = u * u * (3.0 - 2.0 * u);
    let q = (s - STILL).max(0.0);
    let shift = Vec2::new(
        24.0 * (2.0 * PI * q / 80.0).sin(),
        10.0 * (2.0 * PI * q / 53.0).sin(),
    ) * ramp;
    let roll = 5f32.to_radians() * (2.0 * PI * q / 70.0).sin() * ramp;
    let scale = 1.0 + 0.06 * (2.0 * PI * q / 90.0).sin() * ramp;
    let m = Mat2::from_angle(roll) * (s0 * scale);
    Sim2 {
        m,
        t: CENTRE + shift - m * mid,
    }
}

/// Seeded Gaussian noise (the session's splitmix64 and Box–Muller), so the frames are
/// the same on every run.
struct Noise(SplitMix64);

impl Noise {
    fn uniform(&mut self) -> f32 {
        ((self.0.next_u64() >> 40) as f32 + 0.5) / (1u64 << 24) as f32
    }
    fn gauss(&mut self) -> f32 {
        let (a, b) = (self.uniform(), self.uniform());
        (-2.0 * a.ln()).sqrt() * (2.0 * PI * b).cos()
    }
}

/// The IR look of the photograph: a little darker than the print (skin at about 150–170
/// grey levels, as the simulator's), over a dark room (grey 16) where the crop ends.
fn ir_level(v: Option<f32>) -> f32 {
    match v {
        Some(v) => 10.0 + 0.8 * v,
        None => 16.0,
    }
}

/// Frame `k` of the sequence: odd rows the off-axis field at `s = k`, even rows the
/// on-axis field with bright pupils at `s = k − ½` (captured first).
fn render(scene: &Scene, photo: &Photo, k: usize, noise: &mut Noise) -> GrayFrame {
    let mut data = vec![0u8; W * H];
    for parity in 0..2 {
        let s = k as f32 - if parity == 0 { 0.5 } else { 0.0 };
        let tf = motion(scene, s);
        let inv = tf.inverse();
        let pupils = pupils_photo().map(|p| tf.apply(p));
        let radius = PUPIL_OVER_IPD * pupils[0].distance(pupils[1]);
        for y in (parity..H).step_by(2) {
            for x in 0..W {
                let p = Vec2::new(x as f32, y as f32);
                let mut v = ir_level(photo.sample(inv.apply(p)));
                if parity == 0 {
                    // The retro-reflection: a disc with its edge softened over a pixel.
                    for c in pupils {
                        let cover = (radius + 0.5 - p.distance(c)).clamp(0.0, 1.0);
                        v += (scene.bright - v).max(0.0) * cover;
                    }
                }
                v += scene.noise * noise.gauss();
                data[y * W + x] = v.round().clamp(0.0, 255.0) as u8;
            }
        }
    }
    let t_us = ((k as f64 + 0.5) / FPS as f64 * 1e6).round() as u64;
    GrayFrame::from_data(W, H, data, t_us).expect("W × H bytes")
}

/// The truth of frame `k`: the annotation moved by the odd field's transform.
fn truth(scene: &Scene, k: usize) -> [Vec2; NUM_POINTS] {
    let tf = motion(scene, k as f32);
    ANNOTATION.map(|p| tf.apply(Vec2::from(p)))
}

/// One run of the tracker over the sequence, with what the scoring needs.
struct Run {
    scene: Scene,
    frames: Vec<GrayFrame>,
    outs: Vec<(FrameParams, Status)>,
    calibrated_at: Option<usize>,
}

fn track_sequence(cfg: TrackerConfig, scene: Scene) -> Run {
    let photo = Photo::load();
    let mut noise = Noise(SplitMix64(0x5EED_FACE));
    let mut tracker = Tracker::new(cfg);
    let mut run = Run {
        scene,
        frames: Vec::new(),
        outs: Vec::new(),
        calibrated_at: None,
    };
    for k in 0..FRAMES {
        let frame = render(&scene, &photo, k, &mut noise);
        let out = tracker.track(&frame).expect("a well-formed frame");
        if out.calibration.is_some() && run.calibrated_at.is_none() {
            run.calibrated_at = Some(k);
        }
        run.outs.push((out.params, out.status));
        run.frames.push(frame);
    }
    run
}

/// Errors per point: tracker, and the do-nothing baseline (the first face frame's
/// points held still while the face moves), over the frames with a face.
struct Scores {
    first_face: Option<usize>,
    face_frames: usize,
    /// Error of the first face frame's points (the initial detection), per point.
    detection: [f32; NUM_POINTS],
    tracker: Vec<[f32; NUM_POINTS]>,
    /// Distance of the tracked points from the first detection moved by the true
    /// motion since: what tracking adds to the detection's error (drift, jitter).
    drift: Vec<[f32; NUM_POINTS]>,
    baseline: Vec<[f32; NUM_POINTS]>,
    /// Frames after the first face frame whose output had no face.
    dropped: usize,
    invalid: usize,
}

fn score(run: &Run) -> Scores {
    let first = run.outs.iter().position(|(p, _)| p.face);
    let mut s = Scores {
        first_face: first,
        face_frames: 0,
        detection: [f32::NAN; NUM_POINTS],
        tracker: Vec::new(),
        drift: Vec::new(),
        baseline: Vec::new(),
        dropped: 0,
        invalid: 0,
    };
    let Some(first) = first else { return s };
    let held = run.outs[first].0.points.map(Vec2::from);
    let from_first = motion(&run.scene, first as f32).inverse();
    for (k, (p, _)) in run.outs.iter().enumerate().skip(first) {
        if !p.face {
            s.dropped += 1;
            continue;
        }
        s.face_frames += 1;
        let t = truth(&run.scene, k);
        let e: [f32; NUM_POINTS] = std::array::from_fn(|i| Vec2::from(p.points[i]).distance(t[i]));
        let b: [f32; NUM_POINTS] = std::array::from_fn(|i| held[i].distance(t[i]));
        let tf = motion(&run.scene, k as f32);
        let d: [f32; NUM_POINTS] =
            std::array::from_fn(|i| Vec2::from(p.points[i]).distance(tf.apply(from_first.apply(held[i]))));
        if k == first {
            s.detection = e;
        }
        s.invalid += p.valid.iter().filter(|v| !**v).count();
        s.tracker.push(e);
        s.drift.push(d);
        s.baseline.push(b);
    }
    s
}

fn mean(v: impl Iterator<Item = f32>) -> f32 {
    let (mut sum, mut n) = (0.0, 0usize);
    for x in v {
        sum += x;
        n += 1;
    }
    if n == 0 { f32::NAN } else { sum / n as f32 }
}

fn percentile(mut v: Vec<f32>, q: f32) -> f32 {
    if v.is_empty() {
        return f32::NAN;
    }
    v.sort_by(f32::total_cmp);
    v[((v.len() - 1) as f32 * q).round() as usize]
}

/// Mean over frames of one point's error.
fn point_mean(rows: &[[f32; NUM_POINTS]], i: usize) -> f32 {
    mean(rows.iter().map(|r| r[i]))
}

/// Mean over frames and the points `keep` selects.
fn group_mean(rows: &[[f32; NUM_POINTS]], keep: impl Fn(usize) -> bool) -> f32 {
    mean(
        rows.iter()
            .flat_map(|r| r.iter().enumerate().filter(|(i, _)| keep(*i)).map(|(_, e)| *e)),
    )
}

fn is_fixed(i: usize) -> bool {
    FEATURE_POINTS[i].kind != PointKind::Contour
}

/// The frames in which the face moves (after the still start), where the baseline is
/// tested.
fn moving(rows: &[[f32; NUM_POINTS]], first: usize) -> &[[f32; NUM_POINTS]] {
    let skip = (STILL as usize + 15).saturating_sub(first).min(rows.len());
    &rows[skip..]
}

/// Where the tracker is on this face today (docs/tracker.md, "A real face"): the
/// initial detection misplaces the brows (on the hair fringe) and the smiling mouth, so
/// the mean over all points is far from the simulator's; these bounds catch a
/// regression, not a target met.
const CURRENT_ALL_MEAN_PX: f32 = 16.0;
/// Eye corners and nostrils at the initial detection, mean (measured 4.4 px).
const CURRENT_CORNERS_DETECTION_PX: f32 = 6.0;

#[test]
fn real_face_tracks() {
    let run = track_sequence(TrackerConfig::default(), SCENE);
    let s = score(&run);
    let first = s.first_face.expect("the tracker finds the real face");
    assert!(first <= 2, "the face is found at frame {first}, not at once");
    let calibrated = run
        .calibrated_at
        .expect("the tracker calibrates on the real face");
    assert!(calibrated <= 12, "calibrated at frame {calibrated}");
    assert_eq!(s.dropped, 0, "the face is never lost while it moves");
    assert!(
        matches!(run.outs.last().unwrap().1, Status::Tracking),
        "tracking at the end: {:?}",
        run.outs.last().unwrap().1
    );
    assert!(
        s.invalid * 20 <= s.face_frames * NUM_POINTS,
        "{} of {} points marked invalid",
        s.invalid,
        s.face_frames * NUM_POINTS
    );
    // The pupils come from the bright-pupil difference, as on the simulator.
    let pupils = group_mean(&s.tracker, |i| i == 10 || i == 11);
    assert!(pupils <= 1.0, "pupils mean {pupils:.2} px");
    // The eye corners and nostrils are detected near the truth.
    let corners = mean([6, 7, 8, 9, 12, 13].into_iter().map(|i| s.detection[i]));
    assert!(
        corners <= CURRENT_CORNERS_DETECTION_PX,
        "eye corners and nostrils detected {corners:.2} px off"
    );
    // Tracking holds what was detected while the face shifts, turns and scales: the
    // tracked points stay by the first detection moved by the true motion.
    let drift_fixed = group_mean(&s.drift, is_fixed);
    let drift_all = group_mean(&s.drift, |_| true);
    assert!(
        drift_fixed <= 1.5,
        "corners, pupils, nostrils drift {drift_fixed:.2} px"
    );
    assert!(drift_all <= 2.0, "all points drift {drift_all:.2} px");
    let all = group_mean(&s.tracker, |_| true);
    assert!(all <= CURRENT_ALL_MEAN_PX, "all points mean {all:.2} px");
    // A do-nothing tracker (the first detection held still) must lose.
    let mt = group_mean(moving(&s.tracker, first), |_| true);
    let mb = group_mean(moving(&s.baseline, first), |_| true);
    assert!(
        mt <= 0.75 * mb,
        "tracking {mt:.2} px must beat the held first detection {mb:.2} px while the face moves"
    );
    let md = group_mean(moving(&s.drift, first), |_| true);
    assert!(
        md * 5.0 <= mb,
        "drift {md:.2} px must be a fifth of the held baseline's {mb:.2} px while the face moves"
    );
}

/// Acquisition must not hang on the brows: with a short detection reach the brows stay
/// near the layout's guess instead of reaching the hair fringe the simulated brows' jets
/// prefer, and the face must still be found by its eye corners and nostrils (before
/// the acquisition test left the brows out, it was not found at all).
#[test]
fn real_face_is_found_without_the_brows_matching() {
    let run = track_sequence(
        TrackerConfig {
            detect_reach: 0.08,
            ..TrackerConfig::default()
        },
        SCENE,
    );
    let s = score(&run);
    assert_eq!(s.first_face, Some(0), "the face is found at once");
    assert!(run.calibrated_at.is_some(), "and calibrated");
    assert_eq!(s.dropped, 0, "and never lost");
    let brows = mean((0..6).map(|i| s.detection[i]));
    assert!(brows <= 15.0, "the brows stay off the fringe: {brows:.1} px");
}

#[test]
#[ignore = "prints the per-point table and writes docs/images/real_face_track.png: cargo test --release -p facecast-sender --test real_face -- --ignored --nocapture"]
fn real_face_report() {
    let run = track_sequence(TrackerConfig::default(), SCENE);
    let s = score(&run);
    let Some(first) = s.first_face else {
        println!("no face found in {FRAMES} frames");
        return;
    };
    println!(
        "face from frame {first}, calibrated at {:?}, {} face frames, {} dropped, {} of {} points invalid",
        run.calibrated_at,
        s.face_frames,
        s.dropped,
        s.invalid,
        s.face_frames * NUM_POINTS
    );
    let statuses: Vec<String> = run
        .outs
        .iter()
        .map(|(_, st)| format!("{st:?}"))
        .collect::<Vec<_>>()
        .chunk_by(|a, b| a == b)
        .map(|c| format!("{}×{}", c.len(), c[0]))
        .collect();
    println!("status: {}", statuses.join(", "));
    let mt = moving(&s.tracker, first);
    let mb = moving(&s.baseline, first);
    // The generic layout placed by the true pupils of the first frame: where the
    // detection starts from, and what it would give without the jets.
    let t0 = truth(&SCENE, first);
    let model = ModelJets::builtin().expect("the shipped bunch loads");
    let guess = layout_guess([t0[10], t0[11]], &model.mean_layout());
    let layout: [f32; NUM_POINTS] = std::array::from_fn(|i| guess[i].distance(t0[i]));
    // The same sequence tracked without the bunch: features start on the layout.
    let bare = score(&track_sequence(
        TrackerConfig {
            model: None,
            ..TrackerConfig::default()
        },
        SCENE,
    ));
    println!(
        "\n| # | point | layout px | detection px | tracking mean px | tracking max px | drift mean px | held baseline px | no-bunch tracking px |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for (i, fp) in FEATURE_POINTS.iter().enumerate() {
        let max = s.tracker.iter().map(|r| r[i]).fold(0.0, f32::max);
        println!(
            "| {i} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.2} | {:.1} | {:.1} |",
            fp.name,
            layout[i],
            s.detection[i],
            point_mean(&s.tracker, i),
            max,
            point_mean(&s.drift, i),
            point_mean(mb, i),
            point_mean(&bare.tracker, i),
        );
    }
    let row = |name: &str, keep: &dyn Fn(usize) -> bool| {
        let pick = |a: &[f32; NUM_POINTS]| mean((0..NUM_POINTS).filter(|&i| keep(i)).map(|i| a[i]));
        println!(
            "| | **{name}** | {:.1} | {:.1} | {:.1} | | {:.2} | {:.1} | {:.1} |",
            pick(&layout),
            pick(&s.detection),
            group_mean(&s.tracker, keep),
            group_mean(&s.drift, keep),
            group_mean(mb, keep),
            group_mean(&bare.tracker, keep),
        );
    };
    row("corners, pupils, nostrils", &is_fixed);
    row("contour points", &|i| !is_fixed(i));
    row("all", &|_| true);
    row("pupils", &|i| i == 10 || i == 11);
    row("eye corners", &|i| (6..=9).contains(&i));
    row("nostrils", &|i| i == 12 || i == 13);
    row("brows", &|i| i <= 5);
    row("mouth", &|i| i >= 14);
    println!(
        "\nall points p95 {:.2} px, drift p95 {:.2} px; while moving: tracking {:.2} px, held baseline {:.2} px",
        percentile(s.tracker.iter().flatten().copied().collect(), 0.95),
        percentile(s.drift.iter().flatten().copied().collect(), 0.95),
        group_mean(mt, |_| true),
        group_mean(mb, |_| true),
    );
    // Why the detection goes wrong: the bunch's best phase similarity where each point
    // really is (the best within 3 px of the truth, the annotation's uncertainty)
    // against the similarity at the point detected. A point whose truth scores lower
    // than the wrong spot is a model problem (jets that do not describe this face's
    // texture), not a search problem.
    let mut fields = Fields::default();
    fields.split(&run.frames[first]).expect("a frame");
    let mut pyr = Pyramid::default();
    pyr.build(&fields);
    let bank = Bank::for_ipd(t0[10].distance(t0[11]));
    let det = run.outs[first].0.points.map(Vec2::from);
    // The rigid points (the tracker's `RIGID`: brow ends, eye corners, nostrils), whose
    // mean similarity decided whether a pupil pair is a face, and the eye corners and
    // nostrils alone (`ACQUIRE`), which decide it now.
    const RIGID: [usize; 10] = [0, 2, 3, 5, 6, 7, 8, 9, 12, 13];
    const ACQUIRE: [usize; 6] = [6, 7, 8, 9, 12, 13];
    let mut rigid = [0.0f32; 3];
    let mut acquire = [0.0f32; 3];
    println!("\n| # | point | bunch similarity at truth | at detection | at layout guess |");
    println!("|---|---|---|---|---|");
    for (i, fp) in FEATURE_POINTS.iter().enumerate() {
        if i == 10 || i == 11 {
            continue;
        }
        let at = |p: Vec2| {
            let j = jet::compute(&pyr, &bank, p);
            model
                .faces
                .iter()
                .map(|f| f[i].phase_similarity(&j))
                .fold(f32::MIN, f32::max)
        };
        let best_near = |p: Vec2| {
            let mut best = f32::MIN;
            for dy in -6..=6 {
                for dx in -6..=6 {
                    let d = Vec2::new(dx as f32, dy as f32) * 0.5;
                    if d.length() <= 3.0 {
                        best = best.max(at(p + d));
                    }
                }
            }
            best
        };
        let row = [best_near(t0[i]), at(det[i]), best_near(guess[i])];
        if RIGID.contains(&i) {
            for (r, v) in rigid.iter_mut().zip(row) {
                *r += v / RIGID.len() as f32;
            }
        }
        if ACQUIRE.contains(&i) {
            for (r, v) in acquire.iter_mut().zip(row) {
                *r += v / ACQUIRE.len() as f32;
            }
        }
        println!(
            "| {i} | {} | {:.2} | {:.2} | {:.2} |",
            fp.name, row[0], row[1], row[2]
        );
    }
    println!(
        "| | **rigid points' mean** | {:.2} | {:.2} | {:.2} |",
        rigid[0], rigid[1], rigid[2]
    );
    println!(
        "| | **eye corners and nostrils' mean** (acquisition needs {:.2}) | {:.2} | {:.2} | {:.2} |",
        TrackerConfig::default().acquire_min_similarity,
        acquire[0],
        acquire[1],
        acquire[2]
    );

    // The detection's reach (how far from the layout's guess a point may move): too
    // short for the smiling mouth's corners, long enough to reach the hair fringe.
    for reach in [0.08, 0.15, 0.25] {
        let r = score(&track_sequence(
            TrackerConfig {
                detect_reach: reach,
                ..TrackerConfig::default()
            },
            SCENE,
        ));
        if r.first_face.is_none() {
            println!("detect_reach {reach:.2}: no face found");
            continue;
        }
        let pick =
            |keep: &dyn Fn(usize) -> bool| mean((0..NUM_POINTS).filter(|&i| keep(i)).map(|i| r.detection[i]));
        println!(
            "detect_reach {reach:.2}: detection brows {:.1} px, eyes and nostrils {:.1} px, mouth {:.1} px, all {:.1} px; tracking all {:.1} px",
            pick(&|i| i <= 5),
            pick(&|i| (6..=13).contains(&i)),
            pick(&|i| i >= 14),
            pick(&|_| true),
            group_mean(&r.tracker, |_| true),
        );
    }

    // Other cameras and distances: the face smaller and larger, a dimmer bright pupil
    // (a small pupil, an older eye), more noise.
    for scene in [
        Scene { ipd: 85.0, ..SCENE },
        Scene { ipd: 135.0, ..SCENE },
        Scene {
            bright: 150.0,
            ..SCENE
        },
        Scene { noise: 4.0, ..SCENE },
    ] {
        let run = track_sequence(TrackerConfig::default(), scene);
        let r = score(&run);
        match r.first_face {
            None => println!("{scene:?}: no face found"),
            Some(f) => println!(
                "{scene:?}: face from frame {f}, calibrated at {:?}, {} dropped; detection all {:.1} px, tracking all {:.1} px ({:.1} % of the IPD), drift {:.2} px",
                run.calibrated_at,
                r.dropped,
                mean(r.detection.iter().copied()),
                group_mean(&r.tracker, |_| true),
                100.0 * group_mean(&r.tracker, |_| true) / scene.ipd,
                group_mean(&r.drift, |_| true),
            ),
        }
    }

    // Per-frame mean, to see drift.
    let per_frame: Vec<String> = s
        .tracker
        .iter()
        .step_by(10)
        .map(|r| format!("{:.2}", mean(r.iter().copied())))
        .collect();
    println!("mean error every 10th face frame: {}", per_frame.join(" "));

    // The overlay: the frame where the motion is largest, tracked points in yellow
    // (hollow when inferred), the truth as small green crosses.
    let k = (STILL as usize + 20).min(FRAMES - 1);
    let (p, _) = &run.outs[k];
    let mut img: RgbImage = overlay(&run.frames[k], p);
    for t in truth(&SCENE, k) {
        for d in -2..=2 {
            img.put(t.x.round() as i32 + d, t.y.round() as i32, [0, 255, 0]);
            img.put(t.x.round() as i32, t.y.round() as i32 + d, [0, 255, 0]);
        }
    }
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/images/real_face_track.png");
    img.write_png(BufWriter::new(
        File::create(&path).expect("docs/images is writable"),
    ))
    .expect("PNG written");
    println!("wrote {} (frame {k})", path.display());
}
