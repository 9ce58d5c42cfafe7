//! The expression rig: neutral at zero, each channel moves what it should.

use facecast_face::{Expression, Head};
use facecast_protocol::points::PointId;
use glam::Vec3;

fn moved(h: &Head, e: &Expression) -> Vec<Vec3> {
    h.deformed(e)
        .iter()
        .zip(h.positions())
        .map(|(a, b)| *a - *b)
        .collect()
}

fn fp(h: &Head, d: &[Vec3], id: PointId) -> Vec3 {
    d[h.feature_vertex(id) as usize]
}

const BROWS: [PointId; 6] = [
    PointId::RightBrowOuter,
    PointId::RightBrowMiddle,
    PointId::RightBrowInner,
    PointId::LeftBrowInner,
    PointId::LeftBrowMiddle,
    PointId::LeftBrowOuter,
];

#[test]
fn neutral_is_bitwise_neutral() {
    for h in [Head::male(), Head::female(), Head::random(3)] {
        let mut out = vec![Vec3::splat(f32::NAN); h.vertex_count()];
        h.deform(&Expression::NEUTRAL, &mut out);
        for (a, b) in out.iter().zip(h.positions()) {
            assert_eq!(a.to_array().map(f32::to_bits), b.to_array().map(f32::to_bits));
        }
        assert_eq!(h.eye_open(&out), Some([1.0, 1.0]));
    }
}

#[test]
fn jaw_open_drops_the_lower_lip_not_the_brows() {
    let h = Head::male();
    let d = moved(
        &h,
        &Expression {
            jaw_open: 1.0,
            ..Expression::NEUTRAL
        },
    );
    let lower = fp(&h, &d, PointId::LowerLipCenter);
    assert!(lower.y > 5.0, "lower lip moved {lower}");
    assert!(fp(&h, &d, PointId::UpperLipCenter).length() < 1.0);
    let corner = fp(&h, &d, PointId::MouthLeftCorner);
    assert!(corner.y > 1.0 && corner.y < 0.6 * lower.y, "corner {corner}");
    for b in BROWS {
        assert!(fp(&h, &d, b).length() < 1e-3, "{b:?} moved");
    }
    let lines = h.lip_lines().unwrap();
    let p = h.deformed(&Expression {
        jaw_open: 1.0,
        ..Expression::NEUTRAL
    });
    let gap = p[lines.lower[6] as usize].y - p[lines.upper[6] as usize].y;
    assert!(gap > 15.0, "mouth opening {gap} mm");
}

#[test]
fn smile_stretch_pucker_move_the_mouth() {
    let h = Head::female();
    let smile = moved(
        &h,
        &Expression {
            smile: 1.0,
            ..Expression::NEUTRAL
        },
    );
    let (r, l) = (
        fp(&h, &smile, PointId::MouthRightCorner),
        fp(&h, &smile, PointId::MouthLeftCorner),
    );
    assert!(
        r.y < -2.0 && l.y < -2.0 && r.x < -1.0 && l.x > 1.0,
        "smile corners {r} {l}"
    );
    assert!(fp(&h, &smile, PointId::LeftBrowOuter).length() < 0.05);
    let st = moved(
        &h,
        &Expression {
            lip_stretch: 1.0,
            ..Expression::NEUTRAL
        },
    );
    let (r, l) = (
        fp(&h, &st, PointId::MouthRightCorner),
        fp(&h, &st, PointId::MouthLeftCorner),
    );
    assert!(r.x < -3.0 && l.x > 3.0, "stretch corners {r} {l}");
    let pk = moved(
        &h,
        &Expression {
            pucker: 1.0,
            ..Expression::NEUTRAL
        },
    );
    assert!(fp(&h, &pk, PointId::UpperLipCenter).z < -4.0);
    let (r, l) = (
        fp(&h, &pk, PointId::MouthRightCorner),
        fp(&h, &pk, PointId::MouthLeftCorner),
    );
    assert!(r.x > 1.0 && l.x < -1.0, "pucker narrows the mouth {r} {l}");
    for d in [&smile, &st, &pk] {
        assert!(fp(&h, d, PointId::RightBrowMiddle).length() < 0.05);
    }
}

#[test]
fn brows_raise_and_frown() {
    let h = Head::male();
    let up = moved(
        &h,
        &Expression {
            brow_raise: 1.0,
            ..Expression::NEUTRAL
        },
    );
    for b in BROWS {
        assert!(fp(&h, &up, b).y < -4.0, "{b:?} {}", fp(&h, &up, b));
    }
    assert!(fp(&h, &up, PointId::UpperLipCenter).length() < 1e-3);
    assert!(fp(&h, &up, PointId::RightPupil).length() < 1e-6);
    let fr = moved(
        &h,
        &Expression {
            brow_frown: 1.0,
            ..Expression::NEUTRAL
        },
    );
    let (ri, li) = (
        fp(&h, &fr, PointId::RightBrowInner),
        fp(&h, &fr, PointId::LeftBrowInner),
    );
    assert!(
        ri.y > 2.0 && li.y > 2.0 && ri.x > 1.0 && li.x < -1.0,
        "frown {ri} {li}"
    );
    assert!(fp(&h, &fr, PointId::LowerLipCenter).length() < 1e-3);
}

#[test]
fn blink_closes_the_lids_over_the_pupil() {
    for h in [Head::male(), Head::female(), Head::random(11)] {
        let mut last = 1.01;
        for k in 0..=10 {
            let b = k as f32 / 10.0;
            let p = h.deformed(&Expression {
                blink: [b, b],
                ..Expression::NEUTRAL
            });
            let open = h.eye_open(&p).unwrap();
            assert!(
                open[0] <= last + 1e-4,
                "eye opening not decreasing at blink {b}: {open:?}"
            );
            assert!((open[0] - open[1]).abs() < 1e-3);
            last = open[0];
            if k == 10 {
                assert!(open[0] < 0.02, "shut eye still {open:?} open");
            }
            // Lids stay outside the eyeball.
            for (e, lids) in h.lids().unwrap().iter().enumerate() {
                let eb = &h.eyeballs()[e];
                for v in lids.vertices() {
                    assert!((p[v as usize] - eb.center).length() > eb.radius);
                }
            }
        }
        let wink = h.deformed(&Expression {
            blink: [0.0, 1.0],
            ..Expression::NEUTRAL
        });
        let open = h.eye_open(&wink).unwrap();
        assert!(open[0] > 0.99 && open[1] < 0.02, "wink {open:?}");
    }
}

#[test]
fn gaze_turns_the_pupils_with_the_pose_signs() {
    let h = Head::male();
    let d = moved(
        &h,
        &Expression {
            gaze_deg: [[20.0, 0.0], [20.0, 0.0]],
            ..Expression::NEUTRAL
        },
    );
    assert!(fp(&h, &d, PointId::RightPupil).x > 3.0 && fp(&h, &d, PointId::LeftPupil).x > 3.0);
    let d = moved(
        &h,
        &Expression {
            gaze_deg: [[0.0, 15.0], [0.0, -15.0]],
            ..Expression::NEUTRAL
        },
    );
    assert!(fp(&h, &d, PointId::RightPupil).y < -2.0, "pitch > 0 looks up");
    assert!(fp(&h, &d, PointId::LeftPupil).y > 2.0);
    assert!(
        fp(&h, &d, PointId::RightEyeOuter).length() == 0.0,
        "gaze moves only the eyeballs"
    );
    // The pupil stays on the eyeball.
    let p = h.deformed(&Expression {
        gaze_deg: [[30.0, 10.0], [-30.0, -10.0]],
        ..Expression::NEUTRAL
    });
    for e in h.eyeballs() {
        assert!(((p[e.pupil_vertex as usize] - e.center).length() - e.radius).abs() < 1e-3);
    }
    // Looking sideways keeps the pupil open.
    let open = h
        .eye_open(&h.deformed(&Expression {
            gaze_deg: [[15.0, 0.0]; 2],
            ..Expression::NEUTRAL
        }))
        .unwrap();
    assert!(open[0] > 0.95 && open[1] > 0.95, "{open:?}");
}

#[test]
fn out_of_range_and_nan_inputs_are_clamped() {
    let h = Head::male();
    let wild = Expression {
        jaw_open: f32::NAN,
        smile: 7.0,
        blink: [f32::INFINITY, -3.0],
        gaze_deg: [[1e9, f32::NAN], [0.0, 0.0]],
        ..Expression::NEUTRAL
    };
    let p = h.deformed(&wild);
    assert!(p.iter().all(|v| v.is_finite()));
    let one = h.deformed(&Expression {
        smile: 1.0,
        blink: [0.0, 0.0],
        gaze_deg: [[45.0, 0.0], [0.0, 0.0]],
        ..Expression::NEUTRAL
    });
    // smile 7 = smile 1, infinite blink = 0 (not finite), 1e9° yaw = 45°.
    let corner = h.feature_vertex(PointId::MouthLeftCorner) as usize;
    assert_eq!(p[corner], one[corner]);
}

#[test]
fn expressions_interpolate_and_deserialize_with_defaults() {
    let a = Expression {
        jaw_open: 1.0,
        blink: [0.0, 1.0],
        gaze_deg: [[10.0, -4.0], [0.0, 0.0]],
        ..Expression::NEUTRAL
    };
    let mid = Expression::NEUTRAL.lerp(&a, 0.5);
    assert_eq!(mid.jaw_open, 0.5);
    assert_eq!(mid.blink, [0.0, 0.5]);
    assert_eq!(mid.gaze_deg[0], [5.0, -2.0]);
    assert_eq!(Expression::NEUTRAL.lerp(&a, 1.0), a);
    let e: Expression = serde_json::from_str(r#"{"smile": 0.5, "blink": [1.0, 0.0]}"#).unwrap();
    assert_eq!(
        e,
        Expression {
            smile: 0.5,
            blink: [1.0, 0.0],
            ..Expression::NEUTRAL
        }
    );
    let p: facecast_face::ShapeParams =
        serde_json::from_str(r#"{"ipd": 61.5, "reflectance": {"skin": 0.5}}"#).unwrap();
    assert_eq!(p.ipd, 61.5);
    assert_eq!(p.reflectance.skin, 0.5);
    assert_eq!(p.reflectance.brow, facecast_face::Reflectance::default().brow);
}

#[test]
fn lid_shape_follows_the_parabolic_model() {
    let h = Head::male();
    let params = h.params().unwrap().clone();
    for lids in h.lids().unwrap() {
        let s = lids.measure(h.positions());
        assert!((2.0 * s.half_width - params.eye_width).abs() < 0.5, "{s:?}");
        assert!(
            (s.upper_height + s.lower_height - params.eye_height).abs() < 1.5,
            "{s:?}"
        );
        assert!(s.upper_height > s.lower_height);
        let shut = lids.measure(&h.deformed(&Expression {
            blink: [1.0; 2],
            ..Expression::NEUTRAL
        }));
        assert!(shut.upper_height < 0.5 * s.upper_height, "{shut:?}");
        assert!((shut.half_width - s.half_width).abs() < 1e-4, "corners stay put");
    }
}

#[test]
fn surface_graph_does_not_cross_the_mouth() {
    let h = Head::male();
    let n = h.neighbors();
    let lines = h.lip_lines().unwrap();
    let inner_upper = &lines.upper[1..lines.upper.len() - 1];
    let inner_lower = &lines.lower[1..lines.lower.len() - 1];
    for &u in inner_upper {
        assert!(
            n[u as usize].iter().all(|v| !inner_lower.contains(v)),
            "an edge crosses the mouth"
        );
        assert!(n[u as usize].len() >= 3);
    }
    assert_eq!(h.regions()[h.nose_tip() as usize], facecast_face::Region::Nose);
}
