//! Gaze per eye from the pupil within the eye: the eyeball turns about a centre behind
//! the calibrated pupil, and the gaze angles are those that project the turned pupil
//! onto the measured one under the head's pose. Angles are relative to the head, with
//! the signs of yaw and pitch (brief, "Conventions"), and built with the one pose
//! convention, [`facecast_protocol::pose::rotation`].

use facecast_protocol::pose::rotation;
use facecast_protocol::{Calibration, Pose};
use glam::{Vec2, Vec3};

use crate::pose::PoseFit;

/// Where pupil `eye` (0 right, 1 left) projects for gaze `[yaw, pitch]` degrees.
pub fn project_pupil(eye: usize, gaze: [f32; 2], head: &PoseFit, calib: &Calibration, radius: f32) -> Vec2 {
    let p0 = Vec3::from(calib.points[10 + eye]);
    project_about(p0 + Vec3::new(0.0, 0.0, radius), radius, gaze, head, calib)
}

/// Where a pupil `radius` in front of `centre` (model frame, calibration units) along
/// gaze `[yaw, pitch]` (relative to the head) projects under the head's pose.
fn project_about(centre: Vec3, radius: f32, gaze: [f32; 2], head: &PoseFit, calib: &Calibration) -> Vec2 {
    let g = rotation(Pose {
        roll_deg: 0.0,
        pitch_deg: gaze[1],
        yaw_deg: gaze[0],
    });
    let pupil = centre + g * Vec3::new(0.0, 0.0, -radius);
    // Through the camera when the fit knows it: by weak perspective, a pupil that looks
    // straight ahead from 31 mm beside the optical axis at 600 mm reads as turned 2°
    // towards the nose (the calibration is metric then, so nothing absorbs it).
    head.project_point(calib, pupil)
}

/// The fraction of its height that a pupil looking along gaze `[yaw, pitch]` (relative
/// to the head) shows in the image under the head's pose, against a pupil facing the
/// camera: `√(1 − n_y²)` for its axis `n` in the camera's frame, the vertical extent of
/// a disc seen along `z`. [`crate::pupil::Pupil::height`] (area over the widest row)
/// scales with it and not with a sideways turn, while the eye opening it is read as
/// is the lids' alone (brief: in the head's own frontal view). Not below 0.5.
pub fn height_seen(gaze: [f32; 2], head: &PoseFit) -> f32 {
    let g = rotation(Pose {
        roll_deg: 0.0,
        pitch_deg: gaze[1],
        yaw_deg: gaze[0],
    });
    let n = rotation(head.pose) * (g * Vec3::NEG_Z);
    (1.0 - n.y * n.y).max(0.0).sqrt().max(0.5)
}

/// The gaze `[yaw, pitch]` of eye `eye` whose pupil is measured at `pupil`; `radius` is
/// the eyeball's radius in calibration units. Solved by Gauss-Newton from straight
/// ahead; limited to ±60°.
pub fn estimate(eye: usize, pupil: Vec2, head: &PoseFit, calib: &Calibration, radius: f32) -> [f32; 2] {
    let p0 = Vec3::from(calib.points[10 + eye]);
    solve(pupil, p0 + Vec3::new(0.0, 0.0, radius), radius, head, calib)
}

/// The gaze `[yaw, pitch]` (relative to the head) of an eye whose pupil is measured at
/// `pupil` and its corneal glint at `glint` (pixels, the same instant): the pupil lies
/// `lever` (calibration units) in front of the cornea's centre of curvature along the
/// eye's axis, and that centre projects at the glint ([`crate::glint`]). The centre is
/// placed on the glint's line of sight at the depth of the calibrated pupil plus
/// `lever`, so the head's fitted position enters only through that depth, and its
/// orientation through the angles being relative to the head. The pupil-based
/// [`estimate`] instead reads the pupil against an eyeball placed by the whole fit,
/// whose centre is 3–4 px off at ±30° of yaw (docs/tracker.md, "Gaze under head
/// rotation"). Limited to ±60°.
pub fn estimate_with_glint(
    eye: usize,
    pupil: Vec2,
    glint: Vec2,
    head: &PoseFit,
    calib: &Calibration,
    lever: f32,
) -> [f32; 2] {
    let p0 = Vec3::from(calib.points[10 + eye]);
    let centre = on_line_of_sight(calib, head, glint, p0 + Vec3::new(0.0, 0.0, lever));
    solve(pupil, centre, lever, head, calib)
}

/// Where the pupil of eye `eye` looking along `gaze` projects, less where its cornea's
/// centre of curvature does (`lever` behind the pupil on the eye's axis, in the eyeball
/// of `radius`): the pupil-minus-glint vector the eye model expects, pixels.
pub fn glint_offset(
    eye: usize,
    gaze: [f32; 2],
    head: &PoseFit,
    calib: &Calibration,
    radius: f32,
    lever: f32,
) -> Vec2 {
    let p0 = Vec3::from(calib.points[10 + eye]);
    let centre = p0 + Vec3::new(0.0, 0.0, radius);
    project_about(centre, radius, gaze, head, calib)
        - project_about(centre, radius - lever, gaze, head, calib)
}

/// `p` moved across the face (model x and y, its depth kept) until `head` projects it at
/// `target`: Newton on the two image coordinates.
fn on_line_of_sight(calib: &Calibration, head: &PoseFit, target: Vec2, mut p: Vec3) -> Vec3 {
    let h = 0.01 * calib.ipd.max(1e-3);
    for _ in 0..3 {
        let q = head.project_point(calib, p);
        let jx = (head.project_point(calib, p + Vec3::X * h) - q) / h;
        let jy = (head.project_point(calib, p + Vec3::Y * h) - q) / h;
        let det = jx.perp_dot(jy);
        if det.abs() < 1e-9 {
            break;
        }
        let r = target - q;
        p.x += r.perp_dot(jy) / det;
        p.y += jx.perp_dot(r) / det;
    }
    p
}

/// The gaze that turns a pupil `radius` in front of `centre` onto `pupil`, by
/// Gauss-Newton from straight ahead, limited to ±60°.
fn solve(pupil: Vec2, centre: Vec3, radius: f32, head: &PoseFit, calib: &Calibration) -> [f32; 2] {
    let at = |g: [f32; 2]| project_about(centre, radius, g, head, calib);
    let mut g = [0f32; 2];
    for _ in 0..6 {
        let here = at(g);
        let r = pupil - here;
        let h = 0.5;
        let jx = (at([g[0] + h, g[1]]) - here) / h;
        let jy = (at([g[0], g[1] + h]) - here) / h;
        let (a, b, d) = (jx.dot(jx), jx.dot(jy), jy.dot(jy));
        let det = a * d - b * b;
        if det.abs() < 1e-9 {
            break;
        }
        let (ex, ey) = (jx.dot(r), jy.dot(r));
        let dx = (d * ex - b * ey) / det;
        let dy = (a * ey - b * ex) / det;
        g[0] = (g[0] + dx).clamp(-60.0, 60.0);
        g[1] = (g[1] + dy).clamp(-60.0, 60.0);
        if dx.abs() + dy.abs() < 1e-3 {
            break;
        }
    }
    g
}

/// `calib` with its pupils moved, across the face only, to where `head` shows the
/// `measured` pupils `[right, left]` (pixels): the layout under which those pupils look
/// straight ahead. Calibration assumes as much of its frames; before it, a face's
/// generic layout puts the pupils where other faces have them, and a subject whose
/// pupils sit 2 px higher against the eye corners than that reads 6–9° of gaze until
/// calibrated (`leave_frame` on its second entry). A pupil further than a tenth of the
/// inter-pupil distance from the layout's (a mismeasured one) is left where it was.
pub fn pupils_ahead(calib: &Calibration, head: &PoseFit, measured: [Vec2; 2]) -> Calibration {
    let mut points = calib.points;
    for e in 0..2 {
        let p = on_line_of_sight(calib, head, measured[e], Vec3::from(points[10 + e]));
        let moved = p.distance(Vec3::from(calib.points[10 + e]));
        if p.is_finite() && moved <= 0.1 * calib.ipd {
            points[10 + e] = p.to_array();
        }
    }
    Calibration::new(calib.epoch, points)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pupils_ahead_makes_the_measured_pupils_look_straight_ahead() {
        let calib = Calibration::generic();
        let head = PoseFit {
            pose: Pose {
                roll_deg: 4.0,
                pitch_deg: -6.0,
                yaw_deg: 10.0,
            },
            scale: 1.8,
            center: Vec2::new(320.0, 240.0),
            rms: 0.0,
            camera: None,
        };
        let radius = 12.0;
        // This subject's pupils sit 2 mm higher and 1 mm further out than the layout's.
        let truth = [Vec3::new(-1.0, -2.0, 0.0), Vec3::new(1.0, -2.0, 0.0)];
        let measured: [Vec2; 2] =
            std::array::from_fn(|e| head.project_point(&calib, Vec3::from(calib.points[10 + e]) + truth[e]));
        let before = estimate(0, measured[0], &head, &calib, radius);
        assert!(
            before[1].abs() > 5.0,
            "the generic layout reads a gaze: {before:?}"
        );
        let own = pupils_ahead(&calib, &head, measured);
        for e in 0..2 {
            let g = estimate(e, measured[e], &head, &own, radius);
            assert!(g[0].abs() < 0.05 && g[1].abs() < 0.05, "eye {e}: {g:?}");
            assert_eq!(own.points[10 + e][2], calib.points[10 + e][2], "depth kept");
        }
        // A pupil measured far from any eye is not taken.
        let far = [measured[0] + Vec2::new(0.0, 40.0), measured[1]];
        let kept = pupils_ahead(&calib, &head, far);
        assert_eq!(kept.points[10], calib.points[10]);
    }

    #[test]
    fn gaze_round_trips_under_head_pose_and_signs_match() {
        let calib = Calibration::generic();
        let head = PoseFit {
            pose: Pose {
                roll_deg: 8.0,
                pitch_deg: -10.0,
                yaw_deg: 20.0,
            },
            scale: 1.8,
            center: Vec2::new(320.0, 240.0),
            rms: 0.0,
            camera: None,
        };
        for eye in 0..2 {
            for g in [[0.0, 0.0], [15.0, -5.0], [-20.0, 12.0]] {
                let p = project_pupil(eye, g, &head, &calib, 12.0);
                let got = estimate(eye, p, &head, &calib, 12.0);
                assert!(
                    (got[0] - g[0]).abs() < 0.05 && (got[1] - g[1]).abs() < 0.05,
                    "{g:?} -> {got:?}"
                );
            }
        }
        let frontal = PoseFit {
            pose: Pose::FRONTAL,
            ..head
        };
        let ahead = project_pupil(0, [0.0, 0.0], &frontal, &calib, 12.0);
        let right = project_pupil(0, [10.0, 0.0], &frontal, &calib, 12.0);
        let up = project_pupil(0, [0.0, 10.0], &frontal, &calib, 12.0);
        assert!(right.x > ahead.x, "gaze yaw > 0 looks toward image right");
        assert!(up.y < ahead.y, "gaze pitch > 0 looks up");
    }

    #[test]
    fn through_a_known_camera_a_pupil_on_its_calibrated_place_looks_straight_ahead() {
        // A metric face 600 mm from the simulated camera, turned and off the axis: its
        // pupils where the pinhole puts the calibrated ones read as gaze 0. By weak
        // perspective they read about 2° towards the nose.
        let calib = Calibration::generic();
        let head = PoseFit {
            pose: Pose {
                roll_deg: 3.0,
                pitch_deg: -8.0,
                yaw_deg: 15.0,
            },
            scale: 1.0,
            center: Vec2::new(380.0, 220.0),
            rms: 0.0,
            camera: Some(facecast_protocol::Pinhole {
                focal_px: 600.0,
                principal: [320.0, 240.0],
            }),
        };
        let pupils = head.project(&calib);
        for eye in 0..2 {
            let got = estimate(eye, pupils[10 + eye], &head, &calib, 12.0);
            assert!(got[0].abs() < 0.05 && got[1].abs() < 0.05, "eye {eye}: {got:?}");
            let g = [12.0, -6.0];
            let back = estimate(
                eye,
                project_pupil(eye, g, &head, &calib, 12.0),
                &head,
                &calib,
                12.0,
            );
            assert!(
                (back[0] - g[0]).abs() < 0.05 && (back[1] - g[1]).abs() < 0.05,
                "{back:?}"
            );
        }
    }
}

#[cfg(test)]
mod glint_tests {
    use super::*;

    #[test]
    fn the_glint_reads_the_gaze_where_the_fitted_eyeball_is_off() {
        // A head turned 30° whose fitted centre is 3 px off (the fit's error at ±30°,
        // docs/tracker.md "Gaze under head rotation"): the pupil read against the
        // fitted eyeball is 6–8° off, the pupil against its glint within 0.3°; by weak
        // perspective and through the camera.
        let calib = Calibration::generic();
        for camera in [
            None,
            Some(facecast_protocol::Pinhole {
                focal_px: 1050.0,
                principal: [320.0, 240.0],
            }),
        ] {
            let head = PoseFit {
                pose: Pose {
                    roll_deg: 4.0,
                    pitch_deg: -10.0,
                    yaw_deg: 30.0,
                },
                scale: 1.75,
                center: Vec2::new(350.0, 230.0),
                rms: 0.0,
                camera,
            };
            let off = PoseFit {
                center: head.center + Vec2::new(3.0, -1.5),
                ..head
            };
            let (radius, lever) = (15.2, 7.75);
            for eye in 0..2 {
                for g in [[0.0, 0.0], [12.0, -6.0], [-15.0, 8.0]] {
                    let pupil = project_pupil(eye, g, &head, &calib, radius);
                    let glint = pupil - glint_offset(eye, g, &head, &calib, radius, lever);
                    let by_ball = estimate(eye, pupil, &off, &calib, radius);
                    let by_glint = estimate_with_glint(eye, pupil, glint, &off, &calib, lever);
                    let err = |a: [f32; 2]| (a[0] - g[0]).hypot(a[1] - g[1]);
                    assert!(err(by_ball) > 5.0, "{camera:?} eye {eye} {g:?}: ball {by_ball:?}");
                    assert!(
                        err(by_glint) < 0.3,
                        "{camera:?} eye {eye} {g:?}: glint {by_glint:?}"
                    );
                    // With the fit right, both read the gaze.
                    assert!(err(estimate_with_glint(eye, pupil, glint, &head, &calib, lever)) < 0.05);
                }
            }
        }
    }
}

#[cfg(test)]
mod radius_tests {
    use super::*;
    use crate::TrackerConfig;

    #[test]
    fn a_pupil_turned_up_or_down_shows_less_height_and_one_turned_aside_all() {
        let at = |pitch_deg: f32, yaw_deg: f32| PoseFit {
            pose: Pose {
                roll_deg: 0.0,
                pitch_deg,
                yaw_deg,
            },
            scale: 1.0,
            center: Vec2::ZERO,
            rms: 0.0,
            camera: None,
        };
        let cos = |d: f32| d.to_radians().cos();
        // The head nodded 30°, the eyes ahead: the pupil's height is cos 30° of its own.
        assert!((height_seen([0.0, 0.0], &at(30.0, 0.0)) - cos(30.0)).abs() < 1e-3);
        assert!((height_seen([0.0, 0.0], &at(-30.0, 0.0)) - cos(30.0)).abs() < 1e-3);
        // Turned aside, the height stays (area over the widest row is a height).
        assert!((height_seen([0.0, 0.0], &at(0.0, 30.0)) - 1.0).abs() < 1e-3);
        assert!((height_seen([25.0, 0.0], &at(0.0, 0.0)) - 1.0).abs() < 1e-3);
        // The eyes looking up by what the head nods down face the camera again.
        assert!((height_seen([0.0, 20.0], &at(-20.0, 0.0)) - 1.0).abs() < 1e-3);
        assert!((height_seen([0.0, 20.0], &at(0.0, 0.0)) - cos(20.0)).abs() < 1e-3);
    }

    #[test]
    fn the_default_eyeball_reads_a_turned_eye_of_the_training_proportions() {
        // An eye whose pupil sits 0.242 IPD from its centre of rotation (the training
        // subjects' mean, `TrackerConfig::eyeball_radius_mm`) turned 20° under a turned
        // head: the default radius reads it within 0.5°. The anatomical 12 mm read it
        // 25.8° and every pixel the head's fit is off as 27 % more degrees.
        let calib = Calibration::generic();
        let head = PoseFit {
            pose: Pose {
                roll_deg: 0.0,
                pitch_deg: -20.0,
                yaw_deg: 25.0,
            },
            scale: 1.7,
            center: Vec2::new(320.0, 240.0),
            rms: 0.0,
            camera: None,
        };
        let radius = TrackerConfig::default().eyeball_radius_mm * calib.ipd / Calibration::generic().ipd;
        let true_radius = 0.242 * calib.ipd;
        for eye in 0..2 {
            for g in [[20.0, 0.0], [0.0, -15.0]] {
                let seen = project_pupil(eye, g, &head, &calib, true_radius);
                let got = estimate(eye, seen, &head, &calib, radius);
                assert!(
                    (got[0] - g[0]).abs() < 0.5 && (got[1] - g[1]).abs() < 0.5,
                    "eye {eye}: {g:?} read {got:?}"
                );
            }
            // A pupil 1 px off at a 107 px IPD reads under 2.6°.
            let ahead = project_pupil(eye, [0.0, 0.0], &head, &calib, radius);
            let off = estimate(eye, ahead + Vec2::new(1.0, 0.0), &head, &calib, radius);
            assert!(off[0].abs() < 2.6, "eye {eye}: {off:?}");
        }
    }
}
