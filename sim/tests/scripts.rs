//! Every shipped script parses, renders, starts with a neutral frontal second, and the
//! set covers what the issue asks for.

use std::collections::BTreeMap;
use std::path::PathBuf;

use facecast_protocol::PointId;
use facecast_sim::script::{Channel, ConditionKind, NUM_CHANNELS, Script};
use facecast_sim::simulator::Simulator;

fn shipped() -> BTreeMap<String, Script> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scripts");
    let mut out = BTreeMap::new();
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let text = std::fs::read_to_string(&p).unwrap();
            let s = Script::parse(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            out.insert(p.file_stem().unwrap().to_string_lossy().into_owned(), s);
        }
    }
    out
}

/// Sample times of a script at its frames' odd-field instants.
fn times(s: &Script) -> impl Iterator<Item = f64> + '_ {
    (0..s.frame_count()).map(|n| (n as f64 + 0.5) / s.fps)
}

#[test]
fn every_script_starts_with_a_neutral_frontal_second_and_renders() {
    let scripts = shipped();
    assert!(scripts.len() >= 10, "{:?}", scripts.keys());
    assert_eq!(&scripts["default"], &Script::default_performance());
    for (name, s) in &scripts {
        for k in 0..=30 {
            let st = s.state_at(k as f64 / 30.0);
            for c in 0..NUM_CHANNELS {
                let neutral = if c == Channel::DistanceMm as usize {
                    600.0
                } else {
                    0.0
                };
                assert_eq!(st.channels[c], neutral, "{name}: channel {c} at {k}/30 s");
            }
            assert!(
                st.hand.is_none() && st.light == 1.0,
                "{name}: a condition in the first second"
            );
        }
        let mut sim = Simulator::new(s.clone()).unwrap();
        let last = s.frame_count() - 1;
        for n in [0, last / 2, last] {
            let f = sim.render(n);
            assert_eq!(f.frame.data.len(), 640 * 480, "{name}");
            let (lo, hi) = f
                .frame
                .data
                .iter()
                .fold((255u8, 0u8), |(lo, hi), &v| (lo.min(v), hi.max(v)));
            assert!(hi - lo > 30, "{name}: frame {n} is flat ({lo}..{hi})");
        }
        let first = sim.render(0).truth;
        assert!(
            first.face && first.valid.unwrap().iter().all(|&v| v),
            "{name}: frame 0 {:?}",
            first.valid
        );
    }
}

#[test]
fn the_scripts_cover_the_issue() {
    let s = shipped();
    let max_abs = |s: &Script, c: Channel| {
        times(s)
            .map(|t| s.state_at(t).get(c))
            .fold(0.0f32, |m, v| m.max(v.abs()))
    };
    let range = |s: &Script, c: Channel| {
        times(s)
            .map(|t| s.state_at(t).get(c))
            .fold((0.0f32, 0.0f32), |(lo, hi), v| (lo.min(v), hi.max(v)))
    };
    // Head motion through ±30° yaw and pitch and ±20° roll.
    let hm = &s["head_motion"];
    for (c, lim) in [
        (Channel::Yaw, 29.9),
        (Channel::Pitch, 29.9),
        (Channel::Roll, 19.9),
    ] {
        let (lo, hi) = range(hm, c);
        assert!(lo <= -lim && hi >= lim, "{c:?}: {lo}..{hi}");
    }
    // Expressions: every channel, blinks and a wink of each eye.
    let ex = &s["expressions"];
    for c in [
        Channel::Smile,
        Channel::JawOpen,
        Channel::BrowRaise,
        Channel::BrowFrown,
        Channel::Pucker,
        Channel::LipStretch,
    ] {
        assert!(max_abs(ex, c) >= 0.99, "{c:?}");
    }
    let wink = |right: bool| {
        times(ex).any(|t| {
            let st = ex.state_at(t);
            let (a, b) = (st.get(Channel::BlinkRight), st.get(Channel::BlinkLeft));
            if right {
                a > 0.9 && b == 0.0
            } else {
                b > 0.9 && a == 0.0
            }
        })
    };
    assert!(wink(true) && wink(false));
    // Gaze sweeps.
    let (lo, hi) = range(&s["gaze"], Channel::GazeYaw);
    assert!(lo <= -20.0 && hi >= 20.0);
    // Fast motion: yaw at 150°/s or more between consecutive fields.
    let fm = &s["fast_motion"];
    let speed = (1..600)
        .map(|k| {
            let (t0, t1) = ((k - 1) as f64 / 60.0, k as f64 / 60.0);
            (fm.state_at(t1).get(Channel::Yaw) - fm.state_at(t0).get(Channel::Yaw)).abs() * 60.0
        })
        .fold(0.0f32, f32::max);
    assert!(speed >= 150.0, "{speed}°/s");
    // Noise σ ≥ 3 and low light.
    let nl = &s["noise_low_light"];
    assert!(times(nl).any(|t| nl.state_at(t).noise_sigma >= 3.0));
    assert!(times(nl).any(|t| nl.state_at(t).light < 0.5));
    // An occlusion and glasses.
    assert!(
        s["occlusion"]
            .conditions
            .iter()
            .any(|c| matches!(c.kind, ConditionKind::Hand { .. }))
    );
    assert!(
        s["glasses"]
            .conditions
            .iter()
            .any(|c| matches!(c.kind, ConditionKind::Glasses { .. }))
    );
    // Several subjects.
    let subjects: std::collections::BTreeSet<String> = s
        .values()
        .map(|s| format!("{:?}{:?}", s.subject.preset, s.subject.seed))
        .collect();
    assert!(subjects.len() >= 5, "{subjects:?}");
}

/// Render a whole script's truth (every `step`-th frame).
fn truths(name: &str, step: u64) -> Vec<facecast_protocol::record::FrameRecord> {
    let s = shipped().remove(name).unwrap();
    let n = s.frame_count();
    let mut sim = Simulator::new(s).unwrap();
    (0..n)
        .step_by(step as usize)
        .map(|k| sim.render(k).truth)
        .collect()
}

#[test]
fn glare_covers_a_pupil_for_half_a_second() {
    let s = shipped().remove("glasses").unwrap();
    let n = s.frame_count();
    let mut sim = Simulator::new(s).unwrap();
    // Longest run of frames with an open eye whose pupil the truth marks hidden and
    // the bright field shows saturated glare over.
    let mut best = 0;
    let mut run = 0;
    for k in 0..n {
        let f = sim.render(k);
        let r = &f.truth;
        let hidden = r.face
            && (0..2).any(|e| {
                let id = [PointId::RightPupil, PointId::LeftPupil][e].index();
                let [x, y] = r.points.unwrap()[id];
                let even_row = (y / 2.0).round() as usize * 2;
                let glare = f.frame.data[even_row * 640 + x.round() as usize] >= 250;
                !r.valid.unwrap()[id] && r.eye_open.unwrap()[e] > 0.8 && glare
            });
        run = if hidden { run + 1 } else { 0 };
        best = best.max(run);
    }
    assert!(best >= 15, "glare hides a pupil for {best} frames");
}

#[test]
fn occlusion_hides_points_and_the_face_leaves_and_returns() {
    let occ = truths("occlusion", 3);
    assert!(
        occ.iter()
            .any(|r| r.face && r.valid.unwrap().iter().filter(|&&v| !v).count() >= 4),
        "the hand hides points"
    );
    let leave = truths("leave_frame", 3);
    let faces: Vec<bool> = leave.iter().map(|r| r.face).collect();
    let gone = faces.iter().position(|&f| !f).expect("the face leaves");
    assert!(faces[gone..].iter().any(|&f| f), "and comes back");
    assert!(faces[0]);
}
