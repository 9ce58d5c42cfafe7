//! The sender's camera as a pinhole: focal length and principal point, in pixels.
//!
//! The packet's geometry is weak perspective about the eye-corner centroid, the
//! paper's (`T_z = 0`). A real camera is a pinhole: at 600 mm a point 20 mm nearer than
//! the eye corners looks 3 % larger, and a head turned by 30° moves the eye corners'
//! depths by ±22 mm. A sender that knows its camera says so in its Hello; its
//! calibrations are then metric (each neutral point taken back along its pixel's ray to
//! its depth, not measured flat on the image) and the receiver inverts the pinhole
//! instead of weak perspective. Without it both ends keep to the paper's model.

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// Smallest and largest focal length accepted, pixels (a 170° fisheye on a 64-pixel
/// sensor to a long telephoto on an 8K one).
pub const FOCAL_PX_RANGE: (f32, f32) = (10.0, 100_000.0);

/// Largest distance of the principal point outside the frame it belongs to, pixels
/// in either axis.
pub const MAX_PRINCIPAL_PX: f32 = 100_000.0;

/// A pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pinhole {
    /// Focal length, pixels.
    pub focal_px: f32,
    /// Principal point, pixels of the full frame.
    pub principal: [f32; 2],
}

impl Pinhole {
    /// The camera of a `width × height` frame with its principal point at the centre
    /// (pixel `(i, j)` centred on coordinate `(i, j)`, so the centre is at
    /// `((w − 1) / 2, (h − 1) / 2)`).
    pub fn centred(focal_px: f32, width: u32, height: u32) -> Pinhole {
        Pinhole {
            focal_px,
            principal: [(width as f32 - 1.0) / 2.0, (height as f32 - 1.0) / 2.0],
        }
    }

    /// Whether a peer's camera is usable: finite, a focal length in
    /// [`FOCAL_PX_RANGE`], a principal point within [`MAX_PRINCIPAL_PX`].
    ///
    /// # Errors
    /// What is wrong with it.
    pub fn validate(&self) -> Result<(), &'static str> {
        let (lo, hi) = FOCAL_PX_RANGE;
        if !(self.focal_px.is_finite() && (lo..=hi).contains(&self.focal_px)) {
            return Err("the focal length is not between 10 and 100000 pixels");
        }
        if !self
            .principal
            .iter()
            .all(|c| c.is_finite() && c.abs() <= MAX_PRINCIPAL_PX)
        {
            return Err("the principal point is not a finite pixel position");
        }
        Ok(())
    }

    /// The camera-frame position of the eye-corner centroid, calibration units, when it
    /// is imaged at `t` with `s` pixels per unit there: `((t − pp) / s, f / s)`. This
    /// is the one pinhole model both ends use: the tracker fits the pose through it,
    /// the receiver inverts it.
    pub fn centre(&self, t: Vec2, s: f32) -> Vec3 {
        ((t - Vec2::from(self.principal)) / s).extend(self.focal_px / s)
    }

    /// Where a point `d` from that centroid (camera axes, calibration units) lands,
    /// pixels; a point at or behind the camera is held just in front of it.
    pub fn project(&self, t: Vec2, s: f32, d: Vec3) -> Vec2 {
        let q = self.centre(t, s) + d;
        Vec2::from(self.principal) + self.focal_px * q.truncate() / q.z.max(1e-3)
    }

    /// The metric front-view layout of a point measured flat on the image at
    /// calibration: `flat` is `(p − t) / s` (calibration units, `s` pixels per unit,
    /// `t` the image of the eye-corner centroid), `depth` its depth relative to the
    /// centroid, `pixel` where it was seen. Back along the pixel's ray to that depth:
    /// with the centroid at `Z = f / s`, `p − pp = f (C + d) / (Z + depth)`, so
    /// `d = flat + (p − pp) · depth / f` (the same pinhole the receiver inverts).
    pub fn unflatten(&self, flat: [f32; 2], depth: f32, pixel: [f32; 2]) -> [f32; 2] {
        let k = depth / self.focal_px;
        [
            flat[0] + (pixel[0] - self.principal[0]) * k,
            flat[1] + (pixel[1] - self.principal[1]) * k,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_cameras_are_valid_and_nonsense_is_not() {
        assert!(Pinhole::centred(1050.0, 640, 480).validate().is_ok());
        for bad in [0.0, -1.0, f32::NAN, f32::INFINITY, 1e9] {
            let c = Pinhole {
                focal_px: bad,
                principal: [320.0, 240.0],
            };
            assert!(c.validate().is_err(), "{bad}");
        }
        let c = Pinhole {
            focal_px: 1050.0,
            principal: [f32::NAN, 240.0],
        };
        assert!(c.validate().is_err());
    }

    #[test]
    fn unflattening_undoes_the_perspective_of_a_nearer_point() {
        // A point 20 units nearer than the centroid, seen 100 px right of the principal
        // point, looks 2 % too far out on a 1000 px camera at Z = 1000 (s = 1).
        let cam = Pinhole::centred(1000.0, 640, 480);
        let seen = [419.5, 239.5];
        let flat = [100.0, 0.0];
        let d = cam.unflatten(flat, -20.0, seen);
        assert!((d[0] - 98.0).abs() < 1e-4 && d[1].abs() < 1e-6, "{d:?}");
        // It projects back to where it was seen: pp + 1000 · 98 / 980.
        assert!((cam.principal[0] + 1000.0 * d[0] / 980.0 - seen[0]).abs() < 1e-3);
    }
}
