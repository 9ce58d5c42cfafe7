//! Ellipse fitting by second moments (paper section 2.1: "the ratio of pupil ellipse
//! axes is used to characterize the percentage of eye closure", after [13]).

use glam::Vec2;

/// Accumulated weighted moments of a point set, in frame pixels.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Moments {
    /// Σ w.
    pub w: f64,
    /// Σ w·x.
    pub x: f64,
    /// Σ w·y.
    pub y: f64,
    /// Σ w·x².
    pub xx: f64,
    /// Σ w·y².
    pub yy: f64,
    /// Σ w·x·y.
    pub xy: f64,
}

impl Moments {
    /// Add a point with weight `w`.
    #[inline]
    pub fn add(&mut self, x: f64, y: f64, w: f64) {
        self.w += w;
        self.x += w * x;
        self.y += w * y;
        self.xx += w * x * x;
        self.yy += w * y * y;
        self.xy += w * x * y;
    }

    /// The ellipse with the same centroid and covariance, or `None` without weight.
    ///
    /// `cell` is the size of the sampling cell `(dx, dy)` each point stands for; its
    /// variance `d²/12` is added so that a sampled disc of radius `R` gives axes `R`
    /// whatever the sampling (field rows are two frame pixels tall).
    pub fn ellipse(&self, cell: (f64, f64)) -> Option<Ellipse> {
        if self.w <= 1e-9 {
            return None;
        }
        let cx = self.x / self.w;
        let cy = self.y / self.w;
        let sxx = (self.xx / self.w - cx * cx).max(0.0) + cell.0 * cell.0 / 12.0;
        let syy = (self.yy / self.w - cy * cy).max(0.0) + cell.1 * cell.1 / 12.0;
        let sxy = self.xy / self.w - cx * cy;
        let tr = sxx + syy;
        let det = sxx * syy - sxy * sxy;
        let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
        let l1 = tr / 2.0 + disc;
        let l2 = (tr / 2.0 - disc).max(0.0);
        // A uniform disc of radius R has variance R²/4 along every axis.
        let major = 2.0 * l1.sqrt();
        let minor = 2.0 * l2.sqrt();
        let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
        Some(Ellipse {
            center: Vec2::new(cx as f32, cy as f32),
            major: major as f32,
            minor: minor as f32,
            angle: angle as f32,
            sigma_y: syy.sqrt() as f32,
        })
    }
}

/// An ellipse fitted to a blob.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipse {
    /// Centre, frame pixels.
    pub center: Vec2,
    /// Semi-major axis (a disc's radius), pixels.
    pub major: f32,
    /// Semi-minor axis, pixels.
    pub minor: f32,
    /// Orientation of the major axis, radians from image x.
    pub angle: f32,
    /// Standard deviation along image y: the blob's vertical extent, which is what the
    /// lids cut when the eye closes.
    pub sigma_y: f32,
}

impl Ellipse {
    /// Minor over major axis: 1 for a round pupil, toward 0 as the lids close.
    pub fn axis_ratio(&self) -> f32 {
        if self.major > 0.0 {
            self.minor / self.major
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn disc_moments(cx: f64, cy: f64, r: f64, cut_top: f64, row_step: usize) -> Moments {
        let mut m = Moments::default();
        for y in (0..200).step_by(row_step) {
            for x in 0..200 {
                let (fx, fy) = (x as f64, y as f64);
                if (fx - cx).powi(2) + (fy - cy).powi(2) <= r * r && fy >= cy - r + cut_top {
                    m.add(fx, fy, 1.0);
                }
            }
        }
        m
    }

    #[test]
    fn disc_gives_its_radius_and_ratio_one() {
        for step in [1usize, 2] {
            let e = disc_moments(100.3, 80.0, 12.0, 0.0, step)
                .ellipse((1.0, step as f64))
                .unwrap();
            let tol = 0.3 * step as f32;
            assert!((e.major - 12.0).abs() < tol, "{e:?}");
            assert!((e.minor - 12.0).abs() < tol, "{e:?}");
            assert!(e.center.distance(Vec2::new(100.3, 80.0)) < 0.3);
        }
    }

    #[test]
    fn a_lid_cut_flattens_the_ellipse() {
        let full = disc_moments(100.0, 100.0, 10.0, 0.0, 1)
            .ellipse((1.0, 1.0))
            .unwrap();
        let half = disc_moments(100.0, 100.0, 10.0, 10.0, 1)
            .ellipse((1.0, 1.0))
            .unwrap();
        let most = disc_moments(100.0, 100.0, 10.0, 16.0, 1)
            .ellipse((1.0, 1.0))
            .unwrap();
        assert!(full.axis_ratio() > 0.97);
        assert!(half.axis_ratio() < 0.6 && half.axis_ratio() > 0.45, "{half:?}");
        assert!(most.axis_ratio() < half.axis_ratio());
        assert!(most.sigma_y < half.sigma_y && half.sigma_y < full.sigma_y);
        assert!(full.angle.abs() < 0.2 || half.angle.abs() < 0.01);
    }

    #[test]
    fn empty_has_no_ellipse() {
        assert!(Moments::default().ellipse((1.0, 1.0)).is_none());
    }
}
