//! Automatic calibration (the paper's system is "fully automatic"): the first frames of
//! a frontal, level, open-eyed face give the subject's neutral layout, which becomes the
//! protocol's [`Calibration`] under a new epoch.
//!
//! Units are pixels of the calibration frames. The layout is levelled (its eye line
//! made horizontal) so that roll is measured from level; depth comes from the generic
//! depth pattern scaled to the subject, as the paper falls back on when no depth is
//! known.

use facecast_protocol::{Calibration, Epoch, NUM_POINTS, Pinhole};
use glam::Vec2;

/// When frames may calibrate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibConfig {
    /// Frames averaged into the layout.
    pub frames: usize,
    /// Largest tilt of the pupil line, degrees.
    pub max_tilt_deg: f32,
    /// Largest yaw or pitch by the generic model, degrees.
    pub max_turn_deg: f32,
    /// Largest pupil motion between accepted frames, as a fraction of the IPD.
    pub max_motion: f32,
}

impl Default for CalibConfig {
    fn default() -> Self {
        CalibConfig {
            frames: 5,
            max_tilt_deg: 8.0,
            max_turn_deg: 10.0,
            max_motion: 0.05,
        }
    }
}

/// What calibration learns besides the layout.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibrated {
    /// The neutral layout, in the protocol's form: measured flat on the image, or
    /// metric when the camera is known ([`Pinhole::unflatten`]).
    pub calibration: Calibration,
    /// Each pupil's visible-height measure at neutral, in calibration units.
    pub pupil_height: [f32; 2],
    /// Each pupil's peak bright-dark difference at calibration.
    pub pupil_peak: [f32; 2],
    /// Mean grey level of the dark field at calibration (the tracker sets it), against
    /// which later frames' light is compared.
    pub light: f32,
    /// Per eye, the glint gaze less the pupil-based gaze over the calibration frames,
    /// degrees `[yaw, pitch]` (the tracker sets it; `None` where the glint was not
    /// seen): what the glint reads while the eyes look straight ahead.
    pub glint_zero: [Option<[f32; 2]>; 2],
    /// The dark line between the lips beside each calibrated mouth corner (the tracker
    /// sets it; [`crate::features::FeatureTracks::lip_line`]), kept for the tracks of a
    /// face re-acquired under this calibration.
    pub lip_line: [Option<crate::features::LipLine>; 2],
    /// Each brow's band beside its inner end ([`crate::features::FeatureTracks::brow_band`]),
    /// kept for the tracks of a face re-acquired under this calibration.
    pub brow_band: [Option<crate::features::BrowBand>; 2],
}

/// Frames collected toward a calibration.
#[derive(Clone, Debug, Default)]
pub struct Calibrator {
    points: Vec<[Vec2; NUM_POINTS]>,
    heights: Vec<[f32; 2]>,
    peaks: Vec<[f32; 2]>,
}

impl Calibrator {
    /// Whether a frame qualifies: level, frontal by the generic model, still.
    pub fn accepts(&self, points: &[Vec2; NUM_POINTS], yaw_pitch: [f32; 2], cfg: &CalibConfig) -> bool {
        let d = points[11] - points[10];
        let ipd = d.length();
        let level = d.y.atan2(d.x).to_degrees().abs() <= cfg.max_tilt_deg;
        let frontal = yaw_pitch.iter().all(|a| a.abs() <= cfg.max_turn_deg);
        let still = self.points.last().is_none_or(|last| {
            (last[10] - points[10]).length() <= cfg.max_motion * ipd
                && (last[11] - points[11]).length() <= cfg.max_motion * ipd
        });
        level && frontal && still && ipd > 1.0
    }

    /// Add a frame (the caller checked [`Self::accepts`]).
    pub fn push(&mut self, points: [Vec2; NUM_POINTS], pupil_height: [f32; 2], pupil_peak: [f32; 2]) {
        self.points.push(points);
        self.heights.push(pupil_height);
        self.peaks.push(pupil_peak);
    }

    /// Start over (the face moved or turned during calibration).
    pub fn clear(&mut self) {
        *self = Calibrator::default();
    }

    /// Frames collected so far.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether none are collected.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The calibration from the frames collected, or `None` without frames. `depth` is
    /// a learned depth pattern (see [`crate::ModelJets::depth`]); without one the
    /// protocol's generic pattern is scaled to the subject. With the `camera` known the
    /// layout is metric: each point is taken back along its pixel's ray to its depth
    /// ([`Pinhole::unflatten`]) instead of being measured flat on the image, and the
    /// pose is then fitted through the same pinhole ([`crate::pose::PoseFit::through`]).
    pub fn finish(
        &self,
        epoch: Epoch,
        depth: Option<&[f32; NUM_POINTS]>,
        camera: Option<&Pinhole>,
    ) -> Option<Calibrated> {
        if self.points.is_empty() {
            return None;
        }
        let n = self.points.len() as f32;
        let mean: [Vec2; NUM_POINTS] =
            std::array::from_fn(|i| self.points.iter().map(|p| p[i]).sum::<Vec2>() / n);
        let d = mean[11] - mean[10];
        let ipd = d.length();
        let centre = (mean[6] + mean[7] + mean[8] + mean[9]) / 4.0;
        let level = Vec2::from_angle(-d.y.atan2(d.x));
        let generic = Calibration::generic();
        let learned = depth;
        let depth = ipd / generic.ipd;
        let z: [f32; NUM_POINTS] = std::array::from_fn(|i| match learned {
            Some(d) => d[i] * ipd,
            None => generic.points[i][2] * depth,
        });
        // Depth relative to the eye-corner centroid, the centre the pinhole is seen from.
        let corner_z = (z[6] + z[7] + z[8] + z[9]) / 4.0;
        let points = std::array::from_fn(|i| {
            let flat = mean[i] - centre;
            let p = match camera {
                Some(c) => Vec2::from(c.unflatten(flat.into(), z[i] - corner_z, mean[i].into())),
                None => flat,
            };
            let p = level.rotate(p);
            [p.x, p.y, z[i]]
        });
        let avg2 = |v: &[[f32; 2]]| {
            let m = v.len() as f32;
            [
                v.iter().map(|a| a[0]).sum::<f32>() / m,
                v.iter().map(|a| a[1]).sum::<f32>() / m,
            ]
        };
        Some(Calibrated {
            calibration: Calibration::new(epoch, points),
            pupil_height: avg2(&self.heights),
            pupil_peak: avg2(&self.peaks),
            light: 0.0,
            glint_zero: [None; 2],
            lip_line: [None; 2],
            brow_band: [None; 2],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use facecast_protocol::Pose;

    #[test]
    fn a_level_frontal_face_becomes_a_levelled_layout() {
        let g = Calibration::generic();
        let mut cal = Calibrator::default();
        let cfg = CalibConfig::default();
        for k in 0..5 {
            let pts = g
                .project(
                    Pose {
                        roll_deg: 3.0,
                        ..Pose::FRONTAL
                    },
                    [300.0 + 0.2 * k as f32, 200.0],
                    1.75,
                )
                .map(Vec2::from);
            assert!(cal.accepts(&pts, [0.0, 0.0], &cfg));
            cal.push(pts, [5.0, 5.2], [120.0, 118.0]);
        }
        let c = cal.finish(7, None, None).unwrap();
        assert_eq!(c.calibration.epoch, 7);
        c.calibration.validate().unwrap();
        assert!(
            (c.calibration.ipd - 1.75 * 63.0).abs() < 0.5,
            "{}",
            c.calibration.ipd
        );
        // Levelled: the pupils at one height; the layout then projects back onto the
        // frames with the roll they had.
        assert!((c.calibration.points[10][1] - c.calibration.points[11][1]).abs() < 1e-3);
        let back = c.calibration.project(
            Pose {
                roll_deg: 3.0,
                ..Pose::FRONTAL
            },
            [300.4, 200.0],
            1.0,
        );
        let want = g.project(
            Pose {
                roll_deg: 3.0,
                ..Pose::FRONTAL
            },
            [300.4, 200.0],
            1.75,
        );
        for i in 0..NUM_POINTS {
            assert!(
                Vec2::from(back[i]).distance(Vec2::from(want[i])) < 0.5,
                "point {i}"
            );
        }
        assert_eq!(c.pupil_height, [5.0, 5.2]);
    }

    #[test]
    fn a_tilted_turned_or_moving_face_is_refused() {
        let g = Calibration::generic();
        let cfg = CalibConfig::default();
        let mut cal = Calibrator::default();
        let tilt = g
            .project(
                Pose {
                    roll_deg: 20.0,
                    ..Pose::FRONTAL
                },
                [300.0, 200.0],
                1.7,
            )
            .map(Vec2::from);
        assert!(!cal.accepts(&tilt, [0.0, 0.0], &cfg));
        let ok = g.project(Pose::FRONTAL, [300.0, 200.0], 1.7).map(Vec2::from);
        assert!(!cal.accepts(&ok, [25.0, 0.0], &cfg));
        cal.push(ok, [5.0; 2], [100.0; 2]);
        let moved = g.project(Pose::FRONTAL, [330.0, 200.0], 1.7).map(Vec2::from);
        assert!(!cal.accepts(&moved, [0.0, 0.0], &cfg));
        assert!(Calibrator::default().finish(1, None, None).is_none());
    }

    #[test]
    fn with_the_camera_known_the_layout_is_metric_not_flat() {
        // The generic face frontal at Z = f / s through a pinhole, 80 px off centre.
        let g = Calibration::generic();
        let cam = Pinhole::centred(1050.0, 640, 480);
        let s = 1.75;
        let z0 = cam.focal_px / s;
        let c = g.corner_centroid();
        let at = glam::Vec2::new(400.0, 240.0);
        let centre_cam = (at - glam::Vec2::from(cam.principal)) / s;
        let pts: [Vec2; NUM_POINTS] = std::array::from_fn(|i| {
            let d = glam::Vec3::from(g.points[i]) - c;
            let q = centre_cam + d.truncate();
            glam::Vec2::from(cam.principal) + cam.focal_px * q / (z0 + d.z)
        });
        let mut cal = Calibrator::default();
        for _ in 0..3 {
            cal.push(pts, [5.0, 5.0], [120.0, 120.0]);
        }
        // The depth pattern is the generic one in both, so only x, y differ.
        let err = |camera: Option<&Pinhole>| {
            let got = cal.finish(1, None, camera).unwrap().calibration;
            let gc = got.corner_centroid();
            (0..NUM_POINTS)
                .map(|i| {
                    let want = (glam::Vec3::from(g.points[i]) - c).truncate() * s;
                    let have = (glam::Vec3::from(got.points[i]) - gc).truncate();
                    (want - have).length()
                })
                .fold(0.0f32, f32::max)
        };
        let (flat, metric) = (err(None), err(Some(&cam)));
        assert!(flat > 1.0, "the perspective should show flat: {flat} px");
        assert!(metric < 0.1 * flat, "metric {metric} px against flat {flat} px");
    }
}
