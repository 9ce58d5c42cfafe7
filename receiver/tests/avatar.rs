//! The built-in avatars animated: the geometry of sections 4.1–4.2 on the face
//! model's real heads, and the rig's own expressions reproduced from their 22 points.

use facecast_face::{Expression, Half, Head, Region};
use facecast_protocol::{Calibration, NUM_POINTS, PointId, Pose};
use facecast_receiver::builtin::{avatar, builtin, from_head};
use facecast_receiver::conceal::FaceState;
use facecast_receiver::{Animator, Avatar};
use glam::{Vec2, Vec3};

fn source(head: &Head) -> Calibration {
    Calibration::new(1, head.feature_layout())
}

fn neutral_state() -> FaceState {
    FaceState::neutral(Vec2::new(320.0, 240.0), 1.7)
}

/// The APs a perfect source gives for a rig expression of the same head: the feature
/// vertices' front-view motion.
fn aps_of(head: &Head, e: &Expression) -> [Vec3; NUM_POINTS] {
    let moved = head.deformed(e);
    let now = head.feature_positions(&moved);
    let neutral = head.feature_positions(head.positions());
    std::array::from_fn(|i| now[i] - neutral[i])
}

#[test]
fn the_presets_are_avatars_of_different_people_in_the_size_range() {
    let male = builtin("male").unwrap();
    let female = builtin("female").unwrap();
    for a in [&male, &female] {
        assert!(
            (2500..=3500).contains(&a.vertex_count()),
            "{}: {}",
            a.name(),
            a.vertex_count()
        );
        assert_eq!(
            a.table().unreached(),
            0,
            "{}: every inferred vertex is reached",
            a.name()
        );
        for (v, n, w, fade) in a.table().entries() {
            assert!(!n.is_empty() && n.len() <= 9, "vertex {v}");
            assert!(
                (w.iter().sum::<f32>() - 1.0).abs() < 1e-5,
                "vertex {v}: weights {w:?}"
            );
            assert!((0.0..=1.0).contains(&fade));
        }
    }
    let differ = male
        .feature_neutral()
        .iter()
        .zip(female.feature_neutral())
        .map(|(a, b)| a.distance(*b))
        .fold(0.0, f32::max);
    assert!(
        differ > 3.0,
        "the two presets' feature layouts differ by {differ} mm at most"
    );
    assert!(matches!(
        builtin("robot"),
        Err(facecast_receiver::avatar::AvatarError::Unknown { .. })
    ));
}

#[test]
fn the_neutral_state_gives_the_neutral_mesh_and_the_pose_turns_it() {
    let head = Head::female();
    let avatar = from_head(&head, "female").unwrap();
    let mut anim = Animator::new(avatar, &source(&head));
    let f = anim.animate(&neutral_state());
    for (a, b) in f.front.iter().zip(head.positions()) {
        assert!(a.abs_diff_eq(*b, 1e-4), "{a} vs {b}");
    }
    let mut s = neutral_state();
    s.pose_deg = [10.0, -5.0, 20.0];
    let c = anim.avatar().centroid();
    let f = anim.animate(&s);
    let r = facecast_protocol::rotation(Pose::from_array(s.pose_deg));
    let nose = head.feature_vertex(PointId::RightNostril) as usize;
    assert!(f.posed[nose].abs_diff_eq(r * (f.front[nose] - c) + c, 1e-4));
    let turned = anim
        .animate(&FaceState {
            pose_deg: [0.0, 0.0, 20.0],
            ..neutral_state()
        })
        .posed[nose];
    assert!(
        turned.x > head.positions()[nose].x + 3.0,
        "yaw > 0 turns the nose to image right: {turned}"
    );
}

#[test]
fn an_upper_lip_vertex_never_follows_the_lower_lip() {
    let head = Head::male();
    let avatar = from_head(&head, "male").unwrap();
    let mut anim = Animator::new(avatar, &source(&head));
    let mut s = neutral_state();
    for k in [
        PointId::LowerLipLeft,
        PointId::LowerLipCenter,
        PointId::LowerLipRight,
    ] {
        s.deltas[k.index()] = Vec3::new(0.0, 12.0, 2.0);
    }
    let f = anim.animate(&s);
    let mut lower_moved = 0;
    for (i, (p, q)) in f.front.iter().zip(head.positions()).enumerate() {
        let moved = p.distance(*q);
        let lip_or_chin = matches!(head.regions()[i], Region::Lip(_) | Region::Chin);
        match head.lip_halves()[i] {
            Half::Upper => assert!(
                moved < 1e-5,
                "upper-side vertex {i} ({:?}) moved {moved}",
                head.regions()[i]
            ),
            Half::Lower if lip_or_chin && moved > 6.0 => lower_moved += 1,
            Half::Lower => {}
        }
    }
    assert!(
        lower_moved > 20,
        "the lower lip and chin follow the jaw: {lower_moved} vertices"
    );
}

#[test]
fn a_vertex_beside_a_moved_feature_moves_most_and_a_far_one_least() {
    let head = Head::female();
    let avatar = from_head(&head, "female").unwrap();
    let mut anim = Animator::new(avatar, &source(&head));
    let mut s = neutral_state();
    let corner = PointId::MouthLeftCorner;
    s.deltas[corner.index()] = Vec3::new(4.0, -3.0, 0.0);
    let f = anim.animate(&s);
    let cv = head.feature_vertex(corner) as usize;
    let origin = head.positions()[cv];
    // Motion against distance from the corner, over the skin that moved at all.
    let mut by_distance: Vec<(f32, f32)> = head
        .positions()
        .iter()
        .zip(f.front)
        .enumerate()
        .filter(|(i, _)| *i != cv && !matches!(head.regions()[*i], Region::Eyeball(_)))
        .map(|(_, (p, q))| (p.distance(origin), p.distance(*q)))
        .collect();
    by_distance.sort_by(|a, b| a.0.total_cmp(&b.0));
    let near: f32 = by_distance[..5].iter().map(|x| x.1).sum::<f32>() / 5.0;
    let mid: Vec<f32> = by_distance
        .iter()
        .filter(|x| (15.0..25.0).contains(&x.0))
        .map(|x| x.1)
        .collect();
    let mid = mid.iter().sum::<f32>() / mid.len() as f32;
    let far = by_distance
        .iter()
        .filter(|x| x.0 > 60.0)
        .map(|x| x.1)
        .fold(0.0, f32::max);
    assert!(
        near > 2.0 && near > mid && mid > far,
        "near {near}, 15–25 mm {mid}, > 60 mm {far}"
    );
    assert!(far < 1e-6, "the far face stays: {far}");
}

#[test]
fn a_shut_eye_closes_the_lids_and_the_gaze_turns_the_ball() {
    let head = Head::male();
    let avatar = from_head(&head, "male").unwrap();
    let mut anim = Animator::new(avatar, &source(&head));
    let lids = head.lids().unwrap();
    let open = anim.animate(&neutral_state()).front.to_vec();
    let mut s = neutral_state();
    s.eye_open = [0.0, 1.0];
    s.gaze_deg = [[0.0, 0.0], [15.0, 0.0]];
    let f = anim.animate(&s);
    let (upper, lower) = (lids[0].upper, lids[0].lower);
    let gap = |pos: &[Vec3]| {
        (0..4)
            .map(|k| pos[lower[3 - k] as usize].y - pos[upper[k] as usize].y)
            .fold(0.0, f32::max)
    };
    assert!(gap(&open) > 4.0, "open gap {}", gap(&open));
    assert!(gap(f.front) < 0.3, "shut gap {}", gap(f.front));
    for k in 0..4 {
        let v = lids[1].upper[k] as usize;
        assert!(f.front[v].abs_diff_eq(open[v], 1e-5), "the other eye stays open");
    }
    let pupil = head.feature_vertex(PointId::LeftPupil) as usize;
    assert!(
        f.front[pupil].x > open[pupil].x + 2.0,
        "the left eye looks to image right"
    );
    let still = head.feature_vertex(PointId::RightPupil) as usize;
    assert!(f.front[still].abs_diff_eq(open[still], 1e-5));
}

/// Mean vertex error over the skin, mm, of the avatar driven by the rig's own feature
/// motion against the rig itself.
fn reproduce(head: &Head, avatar: Avatar, e: &Expression) -> (f32, f32) {
    let mut anim = Animator::new(avatar, &source(head));
    let mut s = neutral_state();
    s.deltas = aps_of(head, e);
    s.eye_open = head.eye_open(&head.deformed(e)).unwrap_or([1.0; 2]);
    s.gaze_deg = e.gaze_deg;
    let truth = head.deformed(e);
    let f = anim.animate(&s);
    let skin: Vec<usize> = (0..head.vertex_count())
        .filter(|&i| truth[i].distance(head.positions()[i]) > 0.5)
        .collect();
    let err = skin.iter().map(|&i| f.front[i].distance(truth[i])).sum::<f32>() / skin.len().max(1) as f32;
    let base = skin
        .iter()
        .map(|&i| head.positions()[i].distance(truth[i]))
        .sum::<f32>()
        / skin.len().max(1) as f32;
    (err, base)
}

#[test]
fn the_rigs_expressions_are_reproduced_from_22_points_much_better_than_neutral() {
    let head = Head::female();
    let cases = [
        (
            "jaw_open",
            Expression {
                jaw_open: 0.8,
                ..Expression::NEUTRAL
            },
        ),
        (
            "smile",
            Expression {
                smile: 1.0,
                ..Expression::NEUTRAL
            },
        ),
        (
            "brow_raise",
            Expression {
                brow_raise: 1.0,
                ..Expression::NEUTRAL
            },
        ),
        (
            "blink",
            Expression {
                blink: [1.0, 1.0],
                ..Expression::NEUTRAL
            },
        ),
    ];
    for (name, e) in cases {
        let (err, base) = reproduce(&head, from_head(&head, "female").unwrap(), &e);
        println!("{name}: mean error over the moving vertices {err:.2} mm, neutral baseline {base:.2} mm");
        assert!(err < 0.7 * base, "{name}: {err} vs baseline {base}");
    }
}

#[test]
fn an_obj_with_its_landmarks_is_an_avatar_and_bad_files_are_errors() {
    let head = Head::male();
    let dir = std::env::temp_dir().join(format!("facecast-receiver-obj-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let obj = dir.join("bust.obj");
    let mut text = Vec::new();
    head.write_obj(head.positions(), &mut text).unwrap();
    std::fs::write(&obj, &text).unwrap();
    std::fs::write(dir.join("bust.landmarks.json"), head.landmarks_json()).unwrap();
    let a = avatar(obj.to_str().unwrap()).unwrap();
    assert_eq!(a.name(), "bust");
    assert_eq!(a.vertex_count(), head.vertex_count());
    let mut anim = Animator::new(a, &source(&head));
    let mut s = neutral_state();
    s.deltas[PointId::LowerLipCenter.index()] = Vec3::new(0.0, 8.0, 0.0);
    let f = anim.animate(&s);
    let v = head.feature_vertex(PointId::LowerLipCenter) as usize;
    assert!((f.front[v].y - head.positions()[v].y - 8.0).abs() < 1e-3);
    std::fs::write(dir.join("broken.obj"), "v 1 2\nf 1 2 3\n").unwrap();
    std::fs::write(dir.join("broken.landmarks.json"), head.landmarks_json()).unwrap();
    let err = avatar(dir.join("broken.obj").to_str().unwrap()).unwrap_err();
    assert!(
        matches!(err, facecast_receiver::avatar::AvatarError::Load(_)),
        "{err}"
    );
    let err = avatar(dir.join("missing.obj").to_str().unwrap()).unwrap_err();
    assert!(err.to_string().contains("missing"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn another_subjects_jaw_is_scaled_to_the_avatars_mouth() {
    let (male, female) = (Head::male(), Head::female());
    let mut anim = Animator::new(from_head(&female, "female").unwrap(), &source(&male));
    let e = Expression {
        jaw_open: 0.8,
        ..Expression::NEUTRAL
    };
    let mut s = neutral_state();
    s.deltas = aps_of(&male, &e);
    let f = anim.animate(&s);
    let lip = PointId::LowerLipCenter;
    let v = female.feature_vertex(lip) as usize;
    let moved = f.front[v] - female.positions()[v];
    let scale = anim.adaptation().scales[lip.index()];
    let expected = s.deltas[lip.index()] * scale;
    assert!(moved.abs_diff_eq(expected, 1e-4), "{moved} vs {expected}");
    // The factor is the ratio of the two mouths' heights (nostrils to lower lip).
    let height = |h: &Head| {
        let p = |id: PointId| h.positions()[h.feature_vertex(id) as usize];
        p(PointId::LowerLipCenter).y - (p(PointId::RightNostril).y + p(PointId::LeftNostril).y) / 2.0
    };
    assert!(
        (scale.y - height(&female) / height(&male)).abs() < 1e-4,
        "{scale}"
    );
    assert!(
        (scale.y - 1.0).abs() > 0.01,
        "the presets differ in mouth height: {scale}"
    );
}
