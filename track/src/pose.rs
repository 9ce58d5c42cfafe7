//! Head pose from the tracked points and the calibrated 3D layout (section 2.4): a
//! weak-perspective fit of [`Calibration::project`] — roll, pitch, yaw, scale and the
//! eye-corner centre — by Gauss-Newton with robust (Cauchy) weights, started from the
//! previous frame's pose; and its filtering over time. With the camera known the fit
//! is through its pinhole instead, the model the receiver then inverts (see
//! [`facecast_protocol::camera`]).

use facecast_protocol::pose::rotation;
use facecast_protocol::{Calibration, NUM_POINTS, Pinhole, Pose};
use glam::{Vec2, Vec3};

use crate::kalman::{Kalman, KalmanConfig};

/// A fitted pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseFit {
    /// Orientation.
    pub pose: Pose,
    /// Image pixels per calibration unit.
    pub scale: f32,
    /// Where the layout's eye-corner centre projects, pixels.
    pub center: Vec2,
    /// Root-mean-square residual of the weighted points, pixels.
    pub rms: f32,
    /// The camera the layout is seen through, when known: the eye-corner centre then
    /// sits at depth `focal / scale` (calibration units) and points project by pinhole.
    pub camera: Option<Pinhole>,
}

impl PoseFit {
    /// Where the layout projects under this fit.
    pub fn project(&self, calib: &Calibration) -> [Vec2; NUM_POINTS] {
        match self.camera {
            None => calib
                .project(self.pose, self.center.to_array(), self.scale)
                .map(Vec2::from),
            Some(cam) => {
                let c = calib.corner_centroid();
                let r = rotation(self.pose);
                let th = [
                    self.pose.roll_deg,
                    self.pose.pitch_deg,
                    self.pose.yaw_deg,
                    self.scale,
                    self.center.x,
                    self.center.y,
                ];
                std::array::from_fn(|i| pinhole(&cam, &th, r * (Vec3::from(calib.points[i]) - c)))
            }
        }
    }

    /// Where the model point `x` (calibration units, model frame) projects under this
    /// fit: turned about the layout's eye-corner centre, then through the camera when
    /// known (as [`PoseFit::project`] does the 22 points).
    pub fn project_point(&self, calib: &Calibration, x: Vec3) -> Vec2 {
        let d = rotation(self.pose) * (x - calib.corner_centroid());
        match self.camera {
            None => self.center + self.scale * d.truncate(),
            Some(cam) => cam.project(self.center, self.scale.max(1e-6), d),
        }
    }

    /// The same fit seen through `camera` (or weak perspective without one).
    pub fn through(self, camera: Option<Pinhole>) -> PoseFit {
        PoseFit { camera, ..self }
    }

    /// A frontal start whose eye corners span the measured ones.
    pub fn from_corners(points: &[Vec2; NUM_POINTS], calib: &Calibration) -> PoseFit {
        let c = (points[6] + points[7] + points[8] + points[9]) / 4.0;
        let d = points[9] - points[6];
        let model = Vec3::from(calib.points[9]) - Vec3::from(calib.points[6]);
        PoseFit {
            pose: Pose {
                roll_deg: d.y.atan2(d.x).to_degrees(),
                ..Pose::FRONTAL
            },
            scale: d.length() / model.truncate().length().max(1e-3),
            center: c,
            rms: 0.0,
            camera: None,
        }
    }
}

/// `calib` as it looks nodded by `pitch_deg`: every point turned about the eye-corner
/// centre by the pitch rotation of [`rotation`]. Before a subject is calibrated the
/// generic layout's pitch is not the face's: faces differ in how far the nostrils sit
/// below the eye corners for their depth, and the generic layout read the shipped
/// subjects' frontal faces at −0.3 to +16° (20° through the pinhole). The calibration
/// then takes its frames as level in pitch, so the tracker does the same from the
/// acquisition on: it fits this layout, nodded by the acquisition frame's pitch, until
/// the subject's own is known.
pub fn nodded(calib: &Calibration, pitch_deg: f32) -> Calibration {
    let r = rotation(Pose {
        pitch_deg,
        ..Pose::FRONTAL
    });
    let c = calib.corner_centroid();
    let points = calib.points.map(|p| (c + r * (Vec3::from(p) - c)).to_array());
    Calibration::new(calib.epoch, points)
}

/// Where a point at `d` from the eye-corner centre (camera axes, calibration units)
/// lands through `cam`, with the centre imaged at `th[4..6]` and `th[3]` pixels per
/// unit there: the centre's camera position is `((t − pp) / s, f / s)`, the same
/// pinhole `facecast_receiver`'s MP → AP inverts.
fn pinhole(cam: &Pinhole, th: &[f32; 6], d: Vec3) -> Vec2 {
    cam.project(Vec2::new(th[4], th[5]), th[3].max(1e-6), d)
}

fn residuals(
    th: &[f32; 6],
    x: &[Vec3; NUM_POINTS],
    points: &[Vec2; NUM_POINTS],
    w: &[f32; NUM_POINTS],
    camera: Option<&Pinhole>,
    out: &mut [Vec2; NUM_POINTS],
) {
    let r = rotation(Pose {
        roll_deg: th[0],
        pitch_deg: th[1],
        yaw_deg: th[2],
    });
    for i in 0..NUM_POINTS {
        out[i] = if w[i] > 0.0 {
            let model = match camera {
                Some(cam) => pinhole(cam, th, r * x[i]),
                None => Vec2::new(th[4], th[5]) + th[3] * (r * x[i]).truncate(),
            };
            points[i] - model
        } else {
            Vec2::ZERO
        };
    }
}

/// Fit the pose to `points` weighted by `weights` (0 drops a point), from `init`.
///
/// At least four points with weight are needed; with fewer the start is returned.
pub fn fit(
    points: &[Vec2; NUM_POINTS],
    weights: &[f32; NUM_POINTS],
    calib: &Calibration,
    init: PoseFit,
) -> PoseFit {
    if weights.iter().filter(|&&w| w > 0.0).count() < 4 {
        return init;
    }
    let c = calib.corner_centroid();
    let x: [Vec3; NUM_POINTS] = std::array::from_fn(|i| Vec3::from(calib.points[i]) - c);
    let mut th = [
        init.pose.roll_deg,
        init.pose.pitch_deg,
        init.pose.yaw_deg,
        init.scale,
        init.center.x,
        init.center.y,
    ];
    let mut w = *weights;
    let mut res = [Vec2::ZERO; NUM_POINTS];
    let mut res2 = [Vec2::ZERO; NUM_POINTS];
    // The robust scale: 3 % of the inter-pupil distance (3.4 px at 115 px).
    let c = 0.03 * calib.ipd * init.scale.max(1e-3);
    for iter in 0..10 {
        residuals(&th, &x, points, &w, init.camera.as_ref(), &mut res);
        if iter > 0 {
            // Cauchy weights, 1 / (1 + (e / c)²): points far off the rigid model (an
            // expression) count little. Huber's c / e kept a raised brow (0.1 IPD, 11 px
            // off) at 0.3 of its weight, and the four brow ends then nodded the head by
            // 4° on `expressions` (a smile's mouth corners by 1.7°); Cauchy keeps 0.09.
            for i in 0..NUM_POINTS {
                if weights[i] > 0.0 {
                    let e = res[i].length();
                    w[i] = weights[i] / (1.0 + (e / c).powi(2));
                }
            }
        }
        // Numeric Jacobian, 6 parameters.
        let steps = [0.05f32, 0.05, 0.05, 1e-3 * th[3].abs().max(1e-3), 0.05, 0.05];
        let mut jac = [[Vec2::ZERO; 6]; NUM_POINTS];
        for k in 0..6 {
            let mut t2 = th;
            t2[k] += steps[k];
            residuals(&t2, &x, points, &w, init.camera.as_ref(), &mut res2);
            for i in 0..NUM_POINTS {
                jac[i][k] = (res2[i] - res[i]) / steps[k];
            }
        }
        let mut a = [[0f64; 6]; 6];
        let mut b = [0f64; 6];
        for i in 0..NUM_POINTS {
            if w[i] <= 0.0 {
                continue;
            }
            for p in 0..6 {
                for q in 0..6 {
                    a[p][q] += (w[i] * jac[i][p].dot(jac[i][q])) as f64;
                }
                b[p] -= (w[i] * jac[i][p].dot(res[i])) as f64;
            }
        }
        // Levenberg damping keeps a poorly constrained angle from running off.
        for (p, row) in a.iter_mut().enumerate() {
            row[p] *= 1.0 + 1e-3;
            row[p] += 1e-6;
        }
        let Some(d) = solve6(a, b) else { break };
        let mut small = true;
        for k in 0..6 {
            let dk = (d[k] as f32).clamp(-15.0, 15.0);
            th[k] += if k == 3 {
                dk.clamp(-0.2 * th[3], 0.2 * th[3])
            } else {
                dk
            };
            small &= dk.abs() < 1e-3;
        }
        if small {
            break;
        }
    }
    residuals(&th, &x, points, &w, init.camera.as_ref(), &mut res);
    let (mut se, mut sw) = (0f32, 0f32);
    for i in 0..NUM_POINTS {
        se += w[i] * res[i].length_squared();
        sw += w[i];
    }
    PoseFit {
        pose: Pose {
            roll_deg: th[0],
            pitch_deg: th[1],
            yaw_deg: th[2],
        },
        scale: th[3],
        center: Vec2::new(th[4], th[5]),
        rms: (se / sw.max(1e-6)).sqrt(),
        camera: init.camera,
    }
}

/// `a · x = b` for six unknowns by Gaussian elimination with partial pivoting; `None`
/// when `a` is singular.
pub(crate) fn solve6(mut a: [[f64; 6]; 6], mut b: [f64; 6]) -> Option<[f64; 6]> {
    for col in 0..6 {
        let piv = (col..6).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() < 1e-12 {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for r in col + 1..6 {
            let f = a[r][col] / a[col][col];
            let pivot_row = a[col];
            for (x, p) in a[r][col..].iter_mut().zip(&pivot_row[col..]) {
                *x -= f * p;
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = [0f64; 6];
    for r in (0..6).rev() {
        let s: f64 = (r + 1..6).map(|c| a[r][c] * x[c]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// The pose over time: a constant-velocity filter per angle, so that the fit's noise is
/// smoothed without lagging a steadily turning head.
#[derive(Clone, Debug)]
pub struct PoseFilter {
    roll_pitch: Kalman,
    yaw: Kalman,
}

impl PoseFilter {
    /// Noise model: angular acceleration (deg/s²) and the fit's noise (deg).
    pub const CONFIG: KalmanConfig = KalmanConfig {
        accel_std: 4000.0,
        meas_std: 0.8,
    };

    /// Start at a pose.
    pub fn new(p: Pose) -> PoseFilter {
        PoseFilter {
            roll_pitch: Kalman::new(Vec2::new(p.roll_deg, p.pitch_deg), Self::CONFIG),
            yaw: Kalman::new(Vec2::new(p.yaw_deg, 0.0), Self::CONFIG),
        }
    }

    /// Advance by `dt` and fold in a fitted pose; returns the filtered pose.
    pub fn step(&mut self, dt: f32, p: Pose) -> Pose {
        self.roll_pitch.predict(dt, Vec2::ZERO);
        self.yaw.predict(dt, Vec2::ZERO);
        self.roll_pitch.update(Vec2::new(p.roll_deg, p.pitch_deg), 1.0);
        self.yaw.update(Vec2::new(p.yaw_deg, 0.0), 1.0);
        self.pose()
    }

    /// Where the pose will be `dt` seconds on at its current angular velocity.
    pub fn predicted(&self, dt: f32) -> Pose {
        let rp = self.roll_pitch.pos + self.roll_pitch.vel * dt;
        Pose {
            roll_deg: rp.x,
            pitch_deg: rp.y,
            yaw_deg: self.yaw.pos.x + self.yaw.vel.x * dt,
        }
    }

    /// The current estimate.
    pub fn pose(&self) -> Pose {
        Pose {
            roll_deg: self.roll_pitch.pos.x,
            pitch_deg: self.roll_pitch.pos.y,
            yaw_deg: self.yaw.pos.x,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn through_the_camera_a_pinhole_view_is_fitted_where_weak_perspective_is_biased() {
        // A generic face 25° to the side, 100 px off centre, through a 1050 px lens.
        let calib = Calibration::generic();
        let cam = Pinhole::centred(1050.0, 640, 480);
        let truth = PoseFit {
            pose: Pose {
                roll_deg: 0.0,
                pitch_deg: 0.0,
                yaw_deg: 25.0,
            },
            scale: 1.8,
            center: Vec2::new(420.0, 240.0),
            rms: 0.0,
            camera: Some(cam),
        };
        let pts = truth.project(&calib);
        let w = [1.0; NUM_POINTS];
        let start = PoseFit::from_corners(&pts, &calib);
        let pin = fit(&pts, &w, &calib, start.through(Some(cam)));
        let weak = fit(&pts, &w, &calib, start);
        assert!((pin.pose.yaw_deg - 25.0).abs() < 0.05, "{pin:?}");
        assert!(pin.rms < 0.01, "{pin:?}");
        assert!(weak.rms > 10.0 * pin.rms.max(1e-4), "{weak:?}");
    }

    #[test]
    fn recovers_the_pose_of_a_projected_layout() {
        let calib = Calibration::generic();
        for &(r, p, y) in &[
            (0.0, 0.0, 0.0),
            (10.0, -15.0, 25.0),
            (-20.0, 28.0, -30.0),
            (5.0, 20.0, 0.0),
        ] {
            let truth = Pose {
                roll_deg: r,
                pitch_deg: p,
                yaw_deg: y,
            };
            let pts = calib.project(truth, [300.0, 220.0], 1.8).map(Vec2::from);
            let init = PoseFit::from_corners(&pts, &calib);
            let mut w = [1.0; NUM_POINTS];
            w[10] = 0.0;
            w[11] = 0.0;
            let got = fit(&pts, &w, &calib, init);
            for (a, b) in truth.to_array().into_iter().zip(got.pose.to_array()) {
                assert!((a - b).abs() < 0.3, "{truth:?} -> {got:?}");
            }
            assert!((got.scale - 1.8).abs() < 0.01);
            assert!(got.center.distance(Vec2::new(300.0, 220.0)) < 0.05);
        }
    }

    #[test]
    fn an_outlier_does_not_drag_the_pose() {
        let calib = Calibration::generic();
        let truth = Pose {
            roll_deg: 4.0,
            pitch_deg: 8.0,
            yaw_deg: -12.0,
        };
        let mut pts = calib.project(truth, [320.0, 240.0], 1.7).map(Vec2::from);
        pts[20].y += 30.0; // the jaw dropped
        let got = fit(
            &pts,
            &[1.0; NUM_POINTS],
            &calib,
            PoseFit::from_corners(&pts, &calib),
        );
        for (a, b) in truth.to_array().into_iter().zip(got.pose.to_array()) {
            assert!((a - b).abs() < 2.0, "{truth:?} -> {got:?}");
        }
    }

    /// The tracker's weights (`tracker::POSE_WEIGHTS`, mid-lips left out).
    const WEIGHTS: [f32; NUM_POINTS] = [
        0.5, 0.1, 0.5, 0.5, 0.1, 0.5, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.3, 0.0, 0.0, 0.0, 0.3, 0.0,
        0.0, 0.0,
    ];

    #[test]
    fn raised_brows_do_not_nod_the_head() {
        // `expressions`: the brows raised by a tenth of the IPD nodded the fit by 4°
        // under Huber weights.
        let calib = Calibration::generic();
        let truth = Pose {
            roll_deg: 0.0,
            pitch_deg: 5.0,
            yaw_deg: 10.0,
        };
        let s = 1.8;
        let mut pts = calib.project(truth, [320.0, 240.0], s).map(Vec2::from);
        for p in &mut pts[0..6] {
            p.y -= 0.1 * calib.ipd * s;
        }
        let got = fit(&pts, &WEIGHTS, &calib, PoseFit::from_corners(&pts, &calib));
        assert!((got.pose.pitch_deg - truth.pitch_deg).abs() < 0.5, "{got:?}");
        for (a, b) in truth.to_array().into_iter().zip(got.pose.to_array()) {
            assert!((a - b).abs() < 1.0, "{truth:?} -> {got:?}");
        }
    }

    #[test]
    fn a_nodded_layout_reads_its_nod_as_level() {
        // A face whose nostrils sit 6 mm lower than the generic layout's: frontal, the
        // generic layout reads it nodded; nodded by that reading, it reads level, and a
        // later 12° nod reads as a nod of that order (8°: the nodded layout's depths are
        // not the face's, which only its calibration tells).
        let generic = Calibration::generic();
        let mut points = generic.points;
        for i in [12, 13] {
            points[i][1] += 6.0;
        }
        let face = Calibration::new(0, points);
        let s = 1.8;
        let frontal = face.project(Pose::FRONTAL, [320.0, 240.0], s).map(Vec2::from);
        let g = fit(
            &frontal,
            &WEIGHTS,
            &generic,
            PoseFit::from_corners(&frontal, &generic),
        );
        assert!(g.pose.pitch_deg.abs() > 5.0, "{g:?}");
        let nodded = nodded(&generic, g.pose.pitch_deg);
        let level = fit(
            &frontal,
            &WEIGHTS,
            &nodded,
            PoseFit::from_corners(&frontal, &nodded),
        );
        assert!(level.pose.pitch_deg.abs() < 0.3, "{level:?}");
        let down = Pose {
            pitch_deg: 12.0,
            ..Pose::FRONTAL
        };
        let pts = face.project(down, [320.0, 240.0], s).map(Vec2::from);
        let got = fit(&pts, &WEIGHTS, &nodded, level);
        assert!((got.pose.pitch_deg - 12.0).abs() < 4.5, "{got:?}");
    }

    #[test]
    fn the_filter_follows_a_steady_turn() {
        let mut f = PoseFilter::new(Pose::FRONTAL);
        let dt = 1.0 / 30.0;
        let mut out = Pose::FRONTAL;
        for i in 1..40 {
            out = f.step(
                dt,
                Pose {
                    yaw_deg: 150.0 * dt * i as f32,
                    ..Pose::FRONTAL
                },
            );
        }
        assert!((out.yaw_deg - 150.0 * dt * 39.0).abs() < 1.0, "{out:?}");
    }
}
