//! The model-jet file is what `facecast-sender learn-jets` makes, from subjects no
//! shipped script uses.

use facecast_sender::learn::{TRAINING_SEEDS, learn_model_jets};
use facecast_track::ModelJets;

#[test]
fn the_shipped_model_jets_are_what_learn_jets_rebuilds() {
    let rebuilt = learn_model_jets(TRAINING_SEEDS).unwrap();
    let shipped = ModelJets::builtin().unwrap();
    assert_eq!(
        rebuilt.faces.len(),
        shipped.faces.len(),
        "track/data/model_jets.json is stale: run `facecast-sender learn-jets`"
    );
    let json = rebuilt.to_json();
    assert_eq!(
        ModelJets::from_json(&json).unwrap(),
        shipped,
        "track/data/model_jets.json is stale: run `facecast-sender learn-jets`"
    );
}

#[test]
fn no_shipped_script_uses_a_training_subject() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../sim/scripts");
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        let script = facecast_sim::script::Script::parse(&std::fs::read_to_string(&path).unwrap()).unwrap();
        if let Some(seed) = script.subject.seed
            && script.subject.preset.is_none()
        {
            assert!(
                !TRAINING_SEEDS.contains(&seed),
                "{} uses training subject {seed}",
                path.display()
            );
        }
    }
}

#[test]
fn the_trackers_eyeball_radius_is_the_training_subjects() {
    // `TrackerConfig::eyeball_radius_mm` (at the generic 63 mm inter-pupil distance) is
    // the training subjects' mean distance from the eyeball's centre to the pupil, over
    // their inter-pupil distance — learned like the depth pattern, from subjects no
    // shipped script uses.
    let mut ratios = Vec::new();
    for seed in TRAINING_SEEDS {
        let sim =
            facecast_sim::simulator::Simulator::new(facecast_sender::learn::training_script(seed).unwrap())
                .unwrap();
        let head = sim.head();
        let pupil = |e: usize| head.neutral[head.features[10 + e] as usize];
        let ipd = pupil(0).distance(pupil(1));
        for e in 0..2 {
            ratios.push(pupil(e).distance(head.eyes[e].centre) / ipd);
        }
    }
    let mean = ratios.iter().sum::<f32>() / ratios.len() as f32;
    let generic_ipd = facecast_protocol::Calibration::generic().ipd;
    let radius = facecast_track::TrackerConfig::default().eyeball_radius_mm;
    eprintln!(
        "training subjects: eyeball radius {:.4} ipd = {:.2} mm at {generic_ipd} mm (range {:.4}–{:.4}); the tracker's {radius}",
        mean,
        mean * generic_ipd,
        ratios.iter().copied().fold(f32::INFINITY, f32::min),
        ratios.iter().copied().fold(0.0, f32::max)
    );
    assert!(
        (radius - mean * generic_ipd).abs() < 0.1,
        "TrackerConfig::eyeball_radius_mm {radius} is not the training subjects' {:.2}",
        mean * generic_ipd
    );
}

#[test]
fn the_trackers_glint_lever_is_the_training_subjects() {
    // `TrackerConfig::glint_lever_mm` (at the generic 63 mm inter-pupil distance) is
    // the length that makes the training subjects' measured pupil-minus-glint vectors
    // read their true gaze. Each subject calibrates on a second of neutral frontal
    // face, then holds a series of head turns (to ±25° of yaw, ±18° of pitch) with the
    // eyes ahead or turned 10–15°. The pupils are the tracker's, the glints those
    // `facecast_track::glint::find` locates next to them; the gaze
    // (`gaze::estimate_with_glint`, less its reading at the neutral hold) is solved for
    // each candidate length under the subject's true head pose and layout, so that the
    // length is the images' and not the tracker's pose error (under the tracker's own
    // pose, which follows the eyes a little, it comes out 8.2 mm). Learned from images,
    // like the model jets, of subjects no shipped script uses. It is longer than the
    // simulated eye's geometry (docs/simulator.md, "Corneal glints": 7.2 mm) because the
    // bright pupil's centroid of a turned eye lies a little beyond its centre's image.
    use facecast_protocol::{Calibration, Pose};
    use facecast_track::pose::PoseFit;
    use facecast_track::{Tracker, TrackerConfig, fields::Fields, gaze, glint};
    use glam::Vec2;
    // Each hold (head yaw, pitch; gaze yaw, pitch) is reached by its time and held
    // 0.45 s; the neutral hold is 0.9–1.5 s.
    let holds: [[f32; 4]; 8] = [
        [25.0, 0.0, 0.0, 0.0],
        [-25.0, 0.0, 0.0, 0.0],
        [0.0, 18.0, 0.0, 0.0],
        [0.0, -18.0, 0.0, 0.0],
        [18.0, -12.0, -10.0, 5.0],
        [-15.0, 10.0, 12.0, -6.0],
        [0.0, 0.0, 15.0, 0.0],
        [0.0, 0.0, -10.0, -10.0],
    ];
    let levers: Vec<f32> = (0..=80).map(|i| 5.0 + 0.05 * i as f32).collect();
    let mut se = vec![0f64; levers.len()];
    let mut n = 0usize;
    let keys: Vec<String> = holds
        .iter()
        .map(|v| {
            format!(
                "yaw = {}\npitch = {}\ngaze_yaw = {}\ngaze_pitch = {}\n",
                v[0], v[1], v[2], v[3]
            )
        })
        .collect();
    for seed in TRAINING_SEEDS {
        let mut sim = holding(
            &format!("glint{seed}"),
            seed,
            "gaze_yaw = 0.0\ngaze_pitch = 0.0\n",
            &keys,
        );
        let fps = sim.fps() as f32;
        let cfg = TrackerConfig {
            glint_gaze: false,
            camera: Some(sim.camera().pinhole()),
            ..TrackerConfig::default()
        };
        let head = sim.head();
        let layout = Calibration::new(
            0,
            std::array::from_fn(|i| head.neutral[head.features[i] as usize].to_array()),
        );
        let per_ipd = layout.ipd / Calibration::generic().ipd;
        let mut tracker = Tracker::new(cfg);
        let mut fields = Fields::default();
        let mut zero = vec![[[0f32; 2]; 2]; levers.len()];
        let mut zero_n = [0usize; 2];
        let mut k = 0usize;
        while let Some(f) = sim.next_frame() {
            k += 1;
            let out = tracker.track(&f.frame).unwrap();
            let (held, neutral) = hold_phase(k as f32 / fps, holds.len());
            if !(held || neutral) || !out.params.face || tracker.calibration().is_none() {
                continue;
            }
            fields.split(&f.frame).unwrap();
            let (p, t) = (&out.params, &f.truth);
            // The true pose, its centre where the true eye corners are.
            let tp = t.points.unwrap();
            let mut fit = PoseFit {
                pose: Pose::from_array(t.pose_deg.unwrap()),
                scale: t.extra["scale"].as_f64().unwrap() as f32,
                center: Vec2::from(t.translation_px.unwrap()),
                rms: 0.0,
                camera: Some(sim.camera().pinhole()),
            };
            for _ in 0..5 {
                let proj = fit.project(&layout);
                fit.center += (6..10).map(|i| Vec2::from(tp[i]) - proj[i]).sum::<Vec2>() / 4.0;
            }
            let truth = t.gaze_deg.unwrap();
            for e in 0..2 {
                if !p.valid[10 + e] || !t.valid.unwrap()[10 + e] {
                    continue;
                }
                let pupil = Vec2::from(p.points[10 + e]);
                let expect = pupil
                    - gaze::glint_offset(e, p.gaze_deg[e], &fit, &layout, 15.2 * per_ipd, 7.5 * per_ipd);
                let Some(g) = glint::find(&fields, expect, 4.0) else {
                    continue;
                };
                for (i, &l) in levers.iter().enumerate() {
                    let read = gaze::estimate_with_glint(e, pupil, g.center, &fit, &layout, l * per_ipd);
                    if neutral {
                        zero[i][e][0] += read[0];
                        zero[i][e][1] += read[1];
                    } else if zero_n[e] > 0 {
                        let z = [zero[i][e][0] / zero_n[e] as f32, zero[i][e][1] / zero_n[e] as f32];
                        se[i] += ((read[0] - z[0] - truth[e][0]) as f64).powi(2)
                            + ((read[1] - z[1] - truth[e][1]) as f64).powi(2);
                    }
                }
                if neutral {
                    zero_n[e] += 1;
                } else if zero_n[e] > 0 {
                    n += 1;
                }
            }
        }
    }
    let best = (0..levers.len())
        .min_by(|&a, &b| se[a].total_cmp(&se[b]))
        .unwrap();
    let rms = |i: usize| (se[i] / n.max(1) as f64).sqrt();
    let lever = TrackerConfig::default().glint_lever_mm;
    let at_config = levers.iter().position(|&l| (l - lever).abs() < 0.026);
    eprintln!(
        "training subjects: glint lever {:.2} mm (gaze rms {:.2}° over {n} eye-frames; 6.0 mm {:.2}°, 8.5 mm {:.2}°); the tracker's {lever} ({:.2}°)",
        levers[best],
        rms(best),
        rms(20),
        rms(70),
        at_config.map_or(f64::NAN, rms)
    );
    assert!(n > 500, "only {n} eye-frames with a glint");
    assert!(
        (lever - levers[best]).abs() <= 0.15,
        "TrackerConfig::glint_lever_mm {lever} is not the training subjects' {:.2}",
        levers[best]
    );
}

/// The patch depths of `facecast_track::parallax` are what the training subjects give
/// under the tracker as it is (about 15 s; `-- patch_depth --nocapture` prints them): a
/// change to what the tracker reports on a turned or nodded head moves them, and the
/// table must then be relearned (the eye's width check moved them by 0.028 ipd unseen
/// while this test was ignored).
#[test]
fn patch_depth() {
    // `facecast_track::parallax::PATCH_DEPTH` is, per point, the depth in front of the
    // point (inter-pupil distances) whose parallax along the face's vertical, under the
    // tracker's own pose fit, best explains where its jets put it on a nodding head. Each
    // training subject calibrates on a second of neutral frontal face, then holds head
    // turns (to ±25° of yaw, ±20° of pitch, and between); a point's error at a hold less
    // its mean error at the neutral hold (the detection's bias, which no pose explains),
    // along the face's vertical, is regressed on `parallax::per_depth` under the
    // tracker's fit. The tracker runs with `patch_parallax` off, as it was before the
    // depths existed (its pose then fitted to the jets' places). The depths across the
    // face (the yaw's) are printed too, for the record: they are not used (see
    // `facecast_track::parallax`).
    use facecast_protocol::NUM_POINTS;
    use facecast_track::{Tracker, TrackerConfig, parallax};
    use glam::Vec2;
    let holds = DEPTH_HOLDS;
    let subjects = TRAINING_SEEDS.count();
    // Per subject, point, and axis (along the face's vertical, across it): Σ r·d, Σ d².
    let mut num = vec![[[0f64; 2]; NUM_POINTS]; subjects];
    let mut den = vec![[[0f64; 2]; NUM_POINTS]; subjects];
    let keys = depth_holds();
    for (s, seed) in TRAINING_SEEDS.enumerate() {
        let mut sim = holding(&format!("depth{seed}"), seed, "", &keys);
        let fps = sim.fps() as f32;
        let cfg = TrackerConfig {
            camera: Some(sim.camera().pinhole()),
            patch_parallax: false,
            ..TrackerConfig::default()
        };
        let mut tracker = Tracker::new(cfg);
        let mut bias = [Vec2::ZERO; NUM_POINTS];
        let mut bias_n = [0usize; NUM_POINTS];
        let mut k = 0usize;
        while let Some(f) = sim.next_frame() {
            k += 1;
            let out = tracker.track(&f.frame).unwrap();
            let (held, neutral) = hold_phase(k as f32 / fps, holds.len());
            let (Some(calib), Some(fit)) = (tracker.calibration(), tracker.last_fit()) else {
                continue;
            };
            if !(held || neutral) || !out.params.face {
                continue;
            }
            let (p, t) = (&out.params, &f.truth);
            let (tp, tv) = (t.points.unwrap(), t.valid.unwrap());
            let (up, d_up) = parallax::per_depth(&fit, calib);
            // Across the face: the same patch's parallax by the turn.
            let toward = glam::Vec3::NEG_Z * calib.ipd;
            let d = fit.scale * (facecast_protocol::pose::rotation(fit.pose) * toward - toward).truncate();
            let across = up.perp();
            let d_axis = [d_up, d.dot(across)];
            // A point put by something other than its jets (a brow's inner end by its band,
            // a turned head's far brow end, far nostril or near eye's inner corner at the
            // face model's place) takes no parallax correction: its depth is its jets' alone.
            let placed = tracker.placed();
            for i in (0..NUM_POINTS).filter(|&i| tv[i] && p.valid[i] && !(10..12).contains(&i) && !placed[i])
            {
                let r = Vec2::from(p.points[i]) - Vec2::from(tp[i]);
                if neutral {
                    bias[i] += r;
                    bias_n[i] += 1;
                } else if bias_n[i] > 0 {
                    let r = r - bias[i] / bias_n[i] as f32;
                    let r_axis = [r.dot(up), r.dot(across)];
                    for a in 0..2 {
                        num[s][i][a] += (r_axis[a] * d_axis[a]) as f64;
                        den[s][i][a] += (d_axis[a] * d_axis[a]) as f64;
                    }
                }
            }
        }
    }
    let mut worst = 0f32;
    for i in (0..NUM_POINTS).filter(|&i| !(10..12).contains(&i)) {
        let mut line = format!("{i:2}");
        for (a, axis) in ["along the face's vertical", "across (not used)"]
            .iter()
            .enumerate()
        {
            let n: f64 = num.iter().map(|v| v[i][a]).sum();
            let d: f64 = den.iter().map(|v| v[i][a]).sum();
            let learned = (n / d.max(1e-9)) as f32;
            let per: Vec<f64> = (0..subjects)
                .filter(|&s| den[s][i][a] > 0.0)
                .map(|s| num[s][i][a] / den[s][i][a])
                .collect();
            let mean = per.iter().sum::<f64>() / per.len().max(1) as f64;
            let sd = (per.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / per.len().max(1) as f64).sqrt();
            line += &format!("  {axis} {learned:>6.3} (subjects' sd {sd:.3})");
            if a == 0 {
                worst = worst.max((learned - parallax::PATCH_DEPTH[i]).abs());
            }
        }
        eprintln!("patch depth {line}");
    }
    assert!(
        worst <= 0.002,
        "parallax::PATCH_DEPTH is up to {worst:.3} ipd off the training subjects' (printed above)"
    );
}

/// The head turns `patch_depth` holds, `[yaw, pitch]` degrees.
const DEPTH_HOLDS: [[f32; 2]; 8] = [
    [25.0, 0.0],
    [-25.0, 0.0],
    [0.0, 20.0],
    [0.0, -20.0],
    [18.0, -12.0],
    [-15.0, 12.0],
    [12.0, 15.0],
    [-12.0, -15.0],
];

/// [`DEPTH_HOLDS`] as [`holding`]'s keys.
fn depth_holds() -> Vec<String> {
    DEPTH_HOLDS
        .iter()
        .map(|v| format!("yaw = {}\npitch = {}\n", v[0], v[1]))
        .collect()
}

/// When hold `h` of [`holding`]'s script is reached, seconds: after the neutral frontal
/// face the tracker calibrates on (to 1.5 s), a hold every 0.7 s.
fn hold_start(h: usize) -> f32 {
    1.75 + 0.7 * h as f32
}

/// A training subject (`seed`) whose head takes each of `holds` (a key's fields, such
/// as `yaw = 25\npitch = 0\n`) by [`hold_start`] and keeps it 0.45 s, after a neutral
/// frontal face (yaw and pitch 0, and `neutral`'s fields) to 1.5 s.
fn holding(name: &str, seed: u64, neutral: &str, holds: &[String]) -> facecast_sim::simulator::Simulator {
    let mut text = format!(
        "name = \"{name}\"\nduration_s = {:.2}\nseed = {seed}\n\n[subject]\nseed = {seed}\n\n[[key]]\nt = 1.5\nyaw = 0.0\npitch = 0.0\n{neutral}",
        hold_start(holds.len()) - 0.1
    );
    for (h, fields) in holds.iter().enumerate() {
        for at in [hold_start(h), hold_start(h) + 0.45] {
            text += &format!("[[key]]\nt = {at:.2}\n{fields}");
        }
    }
    facecast_sim::simulator::Simulator::new(facecast_sim::script::Script::parse(&text).unwrap()).unwrap()
}

/// Whether the frame at `time` of [`holding`]'s script is settled in one of its `holds`
/// holds (from 0.05 s after it is reached), and whether it is in the neutral face's
/// last 0.6 s (the detection's bias, which no pose explains).
fn hold_phase(time: f32, holds: usize) -> (bool, bool) {
    let held = (0..holds).any(|h| time > hold_start(h) + 0.05 && time < hold_start(h) + 0.45);
    (held, time > 0.9 && time < 1.5)
}

/// No training subject's mouth corner is reported valid while on something else: more
/// than 0.2 of the inter-pupil distance off its truth (a corner on the lip's middle or
/// the cheek, not one read short at the face's outline) for more than 5 frames running,
/// once the subject is calibrated on its neutral face; both as shipped and as
/// `patch_depth` runs the tracker (about 20 s). Such a corner's residuals went into
/// `patch_depth`'s regression as if they were parallax (the sixth subject's left mouth
/// corner, 30–50 px off through a −25° yaw hold its fit read at 22° of pitch, moved the
/// table by up to 0.09 ipd); `verify::shifted_mouth_corner` refuses it. A subject
/// calibrated later than its neutral face (its pupils unseen there) was calibrated on
/// whatever face it then showed, and has no neutral layout to be verified against: it is
/// left out, and printed.
#[test]
fn no_training_subject_keeps_a_lost_mouth_corner() {
    use facecast_track::{Tracker, TrackerConfig};
    use glam::Vec2;
    let mut worst: Vec<(bool, u64, usize, usize)> = Vec::new();
    // As shipped, and as `patch_depth` runs the tracker (its points' patches uncorrected).
    for (patch_parallax, seed) in [true, false]
        .into_iter()
        .flat_map(|p| TRAINING_SEEDS.map(move |s| (p, s)))
    {
        let mut sim = holding(&format!("mouth{seed}"), seed, "", &depth_holds());
        let fps = sim.fps() as f32;
        let mut tracker = Tracker::new(TrackerConfig {
            camera: Some(sim.camera().pinhole()),
            patch_parallax,
            ..TrackerConfig::default()
        });
        let (mut k, mut calibrated_at) = (0usize, None);
        let mut run = [0usize; 2];
        while let Some(f) = sim.next_frame() {
            k += 1;
            let out = tracker.track(&f.frame).unwrap();
            if out.calibration.is_some() {
                calibrated_at = Some(k as f32 / fps);
            }
            let (p, t) = (&out.params, &f.truth);
            let (Some(tp), Some(tv)) = (t.points, t.valid) else {
                continue;
            };
            let neutral = calibrated_at.is_some_and(|c| c < 1.5);
            let ipd = Vec2::from(tp[10]).distance(Vec2::from(tp[11]));
            for (c, &i) in [14usize, 18].iter().enumerate() {
                let off = Vec2::from(p.points[i]).distance(Vec2::from(tp[i]));
                if neutral && p.face && tv[i] && p.valid[i] && off > 0.2 * ipd {
                    run[c] += 1;
                    if run[c] > 5 {
                        worst.push((patch_parallax, seed, i, k));
                    }
                } else {
                    run[c] = 0;
                }
            }
        }
        if patch_parallax && !calibrated_at.is_some_and(|c| c < 1.5) {
            eprintln!(
                "training subject {seed}: calibrated at {calibrated_at:?} s, not on its neutral face; left out"
            );
        }
    }
    assert!(
        worst.is_empty(),
        "mouth corners valid and over 0.2 ipd off for more than 5 frames (patch parallax, seed, point, frame): {worst:?}"
    );
}
