//! The pinhole camera: a stated focal length in pixels and the principal point.
//!
//! Camera frame = the model frame of `protocol::pose`: `x` right, `y` down, `z` away from
//! the camera, millimetres, camera at the origin looking along `+z`. A point
//! `(X, Y, Z)` lands at `(cx + f·X/Z, cy + f·Y/Z)` in pixels of the full interlaced
//! frame. **Pixel convention:** pixel `(i, j)` has its centre at coordinate `(i, j)`, so
//! a blob's centroid computed from pixel indices is directly comparable with the truth.

use glam::{Vec2, Vec3};

/// Distance in mm of the nearest point that is still projected.
pub const NEAR_MM: f32 = 50.0;

/// A pinhole camera over a `width × height` frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Frame width in pixels.
    pub width: usize,
    /// Frame height in pixels (both fields).
    pub height: usize,
    /// Focal length in pixels.
    pub focal_px: f32,
    /// Principal point, pixels.
    pub centre: Vec2,
}

impl Camera {
    /// The default camera: 640×480 and a 1050 px focal length (about a 6 mm lens on a
    /// 5.6 µm-pixel sensor, 34° horizontal field), so that an inter-pupil distance of
    /// 63 mm at the default 600 mm is 110 px.
    pub const DEFAULT: Camera = Camera {
        width: 640,
        height: 480,
        focal_px: 1050.0,
        centre: Vec2::new(319.5, 239.5),
    };

    /// The camera as the protocol announces it in a sender's Hello (the simulated
    /// camera knows its own intrinsics; see `facecast_protocol::camera`).
    pub fn pinhole(&self) -> facecast_protocol::Pinhole {
        facecast_protocol::Pinhole {
            focal_px: self.focal_px,
            principal: self.centre.to_array(),
        }
    }

    /// A camera of another size with the same field of view as [`Camera::DEFAULT`].
    pub fn with_size(width: usize, height: usize) -> Camera {
        Camera {
            width,
            height,
            focal_px: 1050.0 * width as f32 / 640.0,
            centre: Vec2::new((width as f32 - 1.0) / 2.0, (height as f32 - 1.0) / 2.0),
        }
    }

    /// Project a camera-frame point to pixels; `None` behind [`NEAR_MM`].
    pub fn project(&self, p: Vec3) -> Option<Vec2> {
        (p.z > NEAR_MM).then(|| self.centre + self.focal_px * Vec2::new(p.x, p.y) / p.z)
    }

    /// The ray direction (not normalised, `z = 1`) through a pixel coordinate.
    pub fn ray(&self, pixel: Vec2) -> Vec3 {
        let d = (pixel - self.centre) / self.focal_px;
        Vec3::new(d.x, d.y, 1.0)
    }

    /// Pixels per millimetre at depth `z_mm` (the local weak-perspective scale).
    pub fn scale_at(&self, z_mm: f32) -> f32 {
        self.focal_px / z_mm
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_ipd_is_about_110_px() {
        let c = Camera::DEFAULT;
        let a = c.project(Vec3::new(-31.5, 0.0, 600.0)).unwrap();
        let b = c.project(Vec3::new(31.5, 0.0, 600.0)).unwrap();
        let ipd = (b - a).length();
        assert!((100.0..=120.0).contains(&ipd), "{ipd}");
        assert_eq!(c.project(Vec3::new(0.0, 0.0, 600.0)).unwrap(), c.centre);
        assert!(c.project(Vec3::new(0.0, 0.0, 10.0)).is_none());
    }

    #[test]
    fn ray_inverts_project() {
        let c = Camera::DEFAULT;
        let p = Vec3::new(40.0, -25.0, 700.0);
        let px = c.project(p).unwrap();
        let r = c.ray(px) * p.z;
        assert!((r - p).length() < 1e-3);
    }
}
