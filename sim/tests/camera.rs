//! The simulated camera against the "done when": truth where the vertices
//! render, pose signs in the image, the bright-minus-dark difference, determinism.

use facecast_protocol::{GrayFrame, NUM_POINTS, PointId};
use facecast_sim::raster::NO_TRIANGLE;
use facecast_sim::script::Script;
use facecast_sim::simulator::Simulator;
use glam::Vec2;

fn script(body: &str) -> Script {
    Script::parse(&format!(
        "duration_s = 2.0\nseed = 5\n[subject]\npreset = \"female\"\n{body}"
    ))
    .unwrap()
}

fn posed(keys: &str) -> Simulator {
    Simulator::new(script(&format!("[[key]]\nt = 0.0\n{keys}"))).unwrap()
}

/// Bright minus dark at every row: each field linearly interpolated to the rows of the
/// other (a field holds every other row, so comparing row 2r with row 2r+1 directly
/// would show every horizontal edge).
fn difference(f: &GrayFrame) -> Vec<f32> {
    let (w, h) = (f.width, f.height);
    let at = |x: usize, y: isize| f.data[(y.clamp(0, h as isize - 1) as usize) * w + x] as f32;
    // The field of parity p at row y: itself on its rows, the mean of its neighbours on
    // the others' (clamped to the field's own rows at the frame edges).
    let field = |x: usize, y: usize, p: usize| {
        if y % 2 == p {
            at(x, y as isize)
        } else {
            let (up, dn) = (y as isize - 1, y as isize + 1);
            let up = if up < 0 { dn } else { up };
            let dn = if dn >= h as isize { up } else { dn };
            0.5 * (at(x, up) + at(x, dn))
        }
    };
    let mut d = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            d[y * w + x] = field(x, y, 0) - field(x, y, 1);
        }
    }
    d
}

/// Centroid of the difference above `thr` within `radius` of `around`.
fn blob_centroid(d: &[f32], w: usize, around: Vec2, radius: f32, thr: f32) -> Option<Vec2> {
    let (mut s, mut sx, mut sy) = (0.0, 0.0, 0.0);
    let h = d.len() / w;
    for y in 0..h {
        for x in 0..w {
            let p = Vec2::new(x as f32, y as f32);
            if p.distance(around) > radius {
                continue;
            }
            let v = d[y * w + x] - thr;
            if v > 0.0 {
                s += v;
                sx += v * p.x;
                sy += v * p.y;
            }
        }
    }
    (s > 0.0).then(|| Vec2::new(sx / s, sy / s))
}

fn pupils(rec: &facecast_protocol::record::FrameRecord) -> [Vec2; 2] {
    let p = rec.points.unwrap();
    [
        Vec2::from(p[PointId::RightPupil.index()]),
        Vec2::from(p[PointId::LeftPupil.index()]),
    ]
}

#[test]
fn default_face_size_is_as_stated() {
    let mut sim = posed("yaw = 0.0");
    let rec = sim.render(0).truth;
    let [r, l] = pupils(&rec);
    let ipd = r.distance(l);
    assert!((100.0..=120.0).contains(&ipd), "inter-pupil distance {ipd} px");
    assert!(
        rec.face && rec.valid.unwrap().iter().all(|&v| v),
        "{:?}",
        rec.valid
    );
}

/// Every visible feature point's pixel shows a triangle of that feature vertex (the
/// truth projection and the rasterizer agree to a pixel), and the pupils' bright blobs
/// are centred on the truth points to a fraction of a pixel.
#[test]
fn truth_points_are_where_their_vertices_render() {
    for keys in [
        "yaw = 0.0",
        "yaw = 20.0\npitch = -10.0\nroll = 8.0\nx_mm = 30.0",
        "yaw = -25.0\npitch = 15.0",
    ] {
        let mut sim = posed(keys);
        let out = sim.render(10);
        let rec = &out.truth;
        let head = sim.head();
        let field = sim.last_field();
        let points = rec.points.unwrap();
        let valid = rec.valid.unwrap();
        let mut checked = 0;
        for k in 0..NUM_POINTS {
            if !valid[k] {
                continue;
            }
            let v = head.features[k];
            let p = Vec2::from(points[k]);
            // The field rows bracketing the point and the columns either side.
            let mut hit = false;
            for dy in [-1.0f32, 0.0, 1.0] {
                for dx in [-0.5f32, 0.0, 0.5] {
                    if let Some(i) = field.nearest(p.x + dx, p.y + dy) {
                        let id = field.id[i];
                        if id != NO_TRIANGLE
                            && (id as usize) < head.triangles.len()
                            && head.triangles[id as usize].contains(&v)
                        {
                            hit = true;
                        }
                    }
                }
            }
            assert!(hit, "{keys}: point {k} at {p} does not render its vertex");
            checked += 1;
        }
        assert!(checked >= 18, "{keys}: only {checked} visible points");
        // Sub-pixel: the bright pupils' centroids.
        let d = difference(&out.frame);
        for (e, truth) in pupils(rec).into_iter().enumerate() {
            let c = blob_centroid(&d, out.frame.width, truth, 9.0, 60.0).unwrap();
            let err = c.distance(truth);
            assert!(
                err < 0.5,
                "{keys}: pupil {e} blob at {c}, truth {truth}: {err} px"
            );
        }
    }
}

/// Nose tip of the head: the neutral vertex nearest the camera.
fn nose_tip(sim: &Simulator) -> u32 {
    let h = sim.head();
    (0..h.neutral.len())
        .filter(|&i| {
            !h.eyes
                .iter()
                .any(|e| (h.neutral[i] - e.centre).length() < e.radius * 1.1)
        })
        .min_by(|&a, &b| h.neutral[a].z.total_cmp(&h.neutral[b].z))
        .unwrap() as u32
}

/// Centroid of the pixels showing triangles of vertex `v` in the last field.
fn rendered_at(sim: &Simulator, v: u32) -> Vec2 {
    let f = sim.last_field();
    let (mut n, mut s) = (0.0, Vec2::ZERO);
    for r in 0..f.rows {
        for x in 0..f.width {
            let id = f.id[r * f.width + x];
            if (id as usize) < sim.head().triangles.len() && sim.head().triangles[id as usize].contains(&v) {
                n += 1.0;
                s += Vec2::new(x as f32, f.frame_row(r) as f32);
            }
        }
    }
    assert!(n > 0.0, "vertex {v} not visible");
    s / n
}

#[test]
fn pose_signs_match_the_brief_in_the_image() {
    let mut base = posed("yaw = 0.0");
    base.render(0);
    let tip = nose_tip(&base);
    let at0 = rendered_at(&base, tip);

    let mut yaw = posed("yaw = 20.0");
    yaw.render(0);
    assert!(
        rendered_at(&yaw, tip).x > at0.x + 5.0,
        "yaw > 0 moves the nose tip to image right"
    );

    let mut pitch = posed("pitch = 20.0");
    pitch.render(0);
    assert!(
        rendered_at(&pitch, tip).y < at0.y - 5.0,
        "pitch > 0 moves the nose tip up"
    );

    // Roll: the eye line, from the bright pupils of the image.
    let mut roll = posed("roll = 15.0");
    let out = roll.render(0);
    let d = difference(&out.frame);
    let truth = pupils(&out.truth);
    let r = blob_centroid(&d, out.frame.width, truth[0], 9.0, 60.0).unwrap();
    let l = blob_centroid(&d, out.frame.width, truth[1], 9.0, 60.0).unwrap();
    // The subject's left eye is at image right; clockwise tilt moves it down.
    assert!(l.x > r.x);
    let angle = (l.y - r.y).atan2(l.x - r.x).to_degrees();
    assert!((angle - 15.0).abs() < 3.0, "eye line at {angle}°, roll 15°");
}

/// On a neutral face the bright-minus-dark difference has exactly two strong blobs,
/// at the pupils, and nothing else comes close.
#[test]
fn difference_peaks_at_the_pupils_only() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/neutral.toml")).unwrap();
    let mut sim = Simulator::new(Script::parse(&text).unwrap()).unwrap();
    let out = sim.render(20);
    let d = difference(&out.frame);
    let w = out.frame.width;
    let truth = pupils(&out.truth);
    let max = d.iter().cloned().fold(f32::MIN, f32::max);
    assert!(max > 120.0, "bright pupils stand out: {max}");
    let scale = out.truth.extra["scale"].as_f64().unwrap() as f32;
    let pupil_px = 3.3 * scale + 3.0;
    let mut worst_elsewhere = f32::MIN;
    let mut worst_at = Vec2::ZERO;
    for (i, &v) in d.iter().enumerate() {
        let p = Vec2::new((i % w) as f32, (i / w) as f32);
        if truth.iter().all(|t| t.distance(p) > pupil_px) && v > worst_elsewhere {
            worst_elsewhere = v;
            worst_at = p;
        }
    }
    // Sharp horizontal edges (lid margins, the lip line) alias between the fields, as
    // on a real interlaced camera, and reach about a third of the pupils' contrast.
    assert!(
        worst_elsewhere < 0.4 * max,
        "away from the pupils the difference reaches {worst_elsewhere} of {max} at {worst_at}"
    );
    for t in truth {
        let near = d
            .iter()
            .enumerate()
            .filter(|(i, _)| Vec2::new((i % w) as f32, (i / w) as f32).distance(t) <= pupil_px)
            .map(|(_, &v)| v)
            .fold(f32::MIN, f32::max);
        assert!(near > 0.7 * max, "pupil at {t}: {near} of {max}");
    }
}

/// A shut eye shows no bright pupil: the lids hide the retro-reflection.
#[test]
fn shut_eyes_have_no_bright_pupil() {
    let mut sim = posed("blink_right = 1.0\nblink_left = 1.0");
    let out = sim.render(0);
    let d = difference(&out.frame);
    let w = out.frame.width;
    for t in pupils(&out.truth) {
        let near = d
            .iter()
            .enumerate()
            .filter(|(i, _)| Vec2::new((i % w) as f32, (i / w) as f32).distance(t) <= 12.0)
            .map(|(_, &v)| v)
            .fold(f32::MIN, f32::max);
        // An open eye's pupil differs by about 200; the closed lid's lashes, a dark
        // horizontal band, alias between the fields by a fraction of that.
        assert!(near < 70.0, "shut eye at {t} still differs by {near}");
    }
    let rec = &out.truth;
    assert!(
        rec.eye_open.unwrap().iter().all(|&e| e < 0.1),
        "{:?}",
        rec.eye_open
    );
    let valid = rec.valid.unwrap();
    assert!(!valid[PointId::RightPupil.index()] && !valid[PointId::LeftPupil.index()]);
    let mut open = posed("yaw = 0.0");
    let rec = open.render(0).truth;
    assert!(
        rec.eye_open.unwrap().iter().all(|&e| (e - 1.0).abs() < 0.02),
        "{:?}",
        rec.eye_open
    );
}

#[test]
fn same_seed_same_bytes() {
    let text = facecast_sim::script::DEFAULT_SCRIPT;
    let render = |seed: u64| {
        let mut s = Script::parse(text).unwrap();
        s.seed = seed;
        let mut sim = Simulator::new(s).unwrap();
        (0..4).map(|n| sim.render(n * 40).frame.data).collect::<Vec<_>>()
    };
    let a = render(9);
    assert_eq!(a, render(9));
    assert_ne!(a, render(10));
    // Frames do not depend on the order they are rendered in.
    let mut s = Script::parse(text).unwrap();
    s.seed = 9;
    let mut sim = Simulator::new(s).unwrap();
    assert_eq!(sim.render(120).frame.data, a[3]);
}

/// The odd field is exposed 1/60 s after the even one: under fast motion the two
/// fields of one frame show the head in different places (combing).
#[test]
fn fields_are_exposed_at_their_own_instants() {
    let fast = script("[[key]]\nt = 0.0\nyaw = -30.0\n[[key]]\nt = 0.4\nyaw = 30.0");
    let mut sim = Simulator::new(fast).unwrap();
    let f = sim.render(6).frame;
    assert_eq!(f.capture_time_us, 216_667);
    // Compare each even row with the odd row below it inside the face: far more
    // different than on a still face.
    let comb = |f: &GrayFrame| {
        let w = f.width;
        (100..190)
            .map(|r| {
                (200..440)
                    .map(|x| (f.data[2 * r * w + x] as f32 - f.data[(2 * r + 1) * w + x] as f32).abs())
                    .sum::<f32>()
            })
            .sum::<f32>()
    };
    let still = posed("yaw = 0.0").render(6).frame;
    assert!(comb(&f) > 2.0 * comb(&still), "{} vs {}", comb(&f), comb(&still));
}

/// The sensor noise a script asks for is what the frames show: the difference of two
/// frames of a still scene over a patch of wall is √2 σ.
#[test]
fn sensor_noise_has_the_scripted_sigma() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scripts/noise_low_light.toml"
    ))
    .unwrap();
    let mut sim = Simulator::new(Script::parse(&text).unwrap()).unwrap();
    let sigma = |sim: &mut Simulator, a: u64, b: u64| {
        let (fa, fb) = (sim.render(a).frame, sim.render(b).frame);
        let d: Vec<f32> = (20..80)
            .flat_map(|y| (560..620).map(move |x| y * 640 + x))
            .map(|i| fa.data[i] as f32 - fb.data[i] as f32)
            .collect();
        let mean = d.iter().sum::<f32>() / d.len() as f32;
        (d.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / d.len() as f32).sqrt() / 2f32.sqrt()
    };
    // σ = 4 at full light (t < 3 s); under a third of the light the gain raises it.
    let bright = sigma(&mut sim, 10, 11);
    assert!((bright - 4.0).abs() < 0.4, "{bright}");
    let dim = sigma(&mut sim, 150, 151);
    assert!(dim > 1.5 * bright, "{dim} vs {bright}");
}

/// The simulator can move to the thread that runs a source.
#[test]
fn simulator_is_send() {
    fn send<T: Send>(_: &T) {}
    send(&posed("yaw = 0.0"));
}

/// Gaze has the pose's signs in the image: yaw > 0 moves the bright pupils toward
/// image right, pitch > 0 up; the eye corners stay.
#[test]
fn gaze_signs_match_the_brief_in_the_image() {
    let blobs = |keys: &str| {
        let out = posed(keys).render(0);
        let d = difference(&out.frame);
        let truth = pupils(&out.truth);
        let corners = out.truth.points.unwrap()[PointId::RightEyeOuter.index()];
        (
            truth.map(|t| blob_centroid(&d, out.frame.width, t, 9.0, 40.0).unwrap()),
            corners,
        )
    };
    let (front, c0) = blobs("yaw = 0.0");
    let (right, c1) = blobs("gaze_yaw = 20.0");
    let (up, c2) = blobs("gaze_pitch = 15.0");
    for e in 0..2 {
        assert!(right[e].x > front[e].x + 3.0, "{right:?} vs {front:?}");
        assert!(up[e].y < front[e].y - 2.0, "{up:?} vs {front:?}");
    }
    assert_eq!(c0, c1);
    assert_eq!(c0, c2);
}
