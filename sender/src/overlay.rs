//! Tracking overlays like the paper's Figure 3, and a small RGB image type for the
//! pictures the project makes of itself (`docs/images/`, the demo's contact sheet).
//!
//! The overlay draws the 22 points as diamonds (hollow when inferred, `valid: false`),
//! the head orientation arrow from between the nostrils along the face normal, and a
//! gaze arrow at each pupil. Pure functions over pixels: no file is opened here except
//! through the writer the caller passes.

use std::io::Write;

use facecast_protocol::pose::rotation;
use facecast_protocol::{FrameParams, GrayFrame, NUM_POINTS, Pose};
use glam::{Vec2, Vec3};

/// Point colour: yellow.
const POINT: [u8; 3] = [255, 230, 0];
/// Head orientation arrow colour: red.
const HEAD: [u8; 3] = [255, 60, 60];
/// Gaze arrow colour: cyan.
const GAZE: [u8; 3] = [60, 220, 255];

/// An 8-bit RGB image, row-major.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RgbImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width × height` pixels.
    pub pixels: Vec<[u8; 3]>,
}

impl RgbImage {
    /// A filled image.
    pub fn new(width: usize, height: usize, fill: [u8; 3]) -> RgbImage {
        RgbImage {
            width,
            height,
            pixels: vec![fill; width * height],
        }
    }

    /// A grey frame as RGB.
    pub fn from_gray(frame: &GrayFrame) -> RgbImage {
        RgbImage {
            width: frame.width,
            height: frame.height,
            pixels: frame.data.iter().map(|&v| [v, v, v]).collect(),
        }
    }

    /// Set one pixel; outside the image nothing happens.
    pub fn put(&mut self, x: i32, y: i32, c: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            self.pixels[y as usize * self.width + x as usize] = c;
        }
    }

    /// Copy `other` with its top-left corner at `(x, y)`, clipped to this image.
    pub fn blit(&mut self, other: &RgbImage, x: usize, y: usize) {
        for row in 0..other.height.min(self.height.saturating_sub(y)) {
            let n = other.width.min(self.width.saturating_sub(x));
            let dst = (y + row) * self.width + x;
            self.pixels[dst..dst + n]
                .copy_from_slice(&other.pixels[row * other.width..row * other.width + n]);
        }
    }

    fn line(&mut self, a: Vec2, b: Vec2, c: [u8; 3]) {
        let n = (b - a).length().ceil().max(1.0) as i32;
        for k in 0..=n {
            let p = a + (b - a) * (k as f32 / n as f32);
            self.put(p.x.round() as i32, p.y.round() as i32, c);
        }
    }

    fn arrow(&mut self, a: Vec2, b: Vec2, c: [u8; 3]) {
        self.line(a, b, c);
        let d = (b - a).normalize_or_zero() * 6.0;
        self.line(b, b - d + d.perp() * 0.6, c);
        self.line(b, b - d - d.perp() * 0.6, c);
    }

    fn diamond(&mut self, p: Vec2, r: i32, c: [u8; 3], filled: bool) {
        for dy in -r..=r {
            for dx in -r..=r {
                let m = dx.abs() + dy.abs();
                if m == r || (filled && m < r) {
                    self.put(p.x.round() as i32 + dx, p.y.round() as i32 + dy, c);
                }
            }
        }
    }

    /// Draw one frame's tracking result (nothing when it has no face).
    pub fn draw_tracking(&mut self, p: &FrameParams) {
        if !p.face {
            return;
        }
        let pt = |i: usize| Vec2::from(p.points[i]);
        let ipd = pt(10).distance(pt(11)).max(10.0);
        // The face normal points toward the camera, −z in the model frame.
        let r = rotation(p.pose);
        let normal = r * Vec3::NEG_Z;
        let nose = (pt(12) + pt(13)) / 2.0;
        self.arrow(nose, nose + normal.truncate() * ipd * 0.8, HEAD);
        for e in 0..2 {
            let g = p.gaze_deg[e];
            let eye = rotation(Pose {
                roll_deg: 0.0,
                pitch_deg: g[1],
                yaw_deg: g[0],
            });
            let dir = r * eye * Vec3::NEG_Z;
            self.arrow(pt(10 + e), pt(10 + e) + dir.truncate() * ipd * 0.5, GAZE);
        }
        for i in 0..NUM_POINTS {
            self.diamond(pt(i), 3, POINT, p.valid[i]);
        }
    }

    /// Write as an 8-bit RGB PNG.
    ///
    /// # Errors
    /// Whatever the writer or the encoder reports.
    pub fn write_png(&self, out: impl Write) -> Result<(), png::EncodingError> {
        let mut enc = png::Encoder::new(out, self.width as u32, self.height as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header()?;
        w.write_image_data(self.pixels.as_flattened())?;
        w.finish()
    }
}

/// A grey frame with its tracking result drawn over it.
pub fn overlay(frame: &GrayFrame, p: &FrameParams) -> RgbImage {
    let mut img = RgbImage::from_gray(frame);
    img.draw_tracking(p);
    img
}

#[cfg(test)]
mod tests {
    use super::*;
    use facecast_protocol::Calibration;

    #[test]
    fn points_and_arrows_are_drawn_where_the_frame_says() {
        let frame = GrayFrame::new(200, 160);
        let calib = Calibration::generic();
        let mut p = FrameParams::no_face(0, 0, 0);
        assert_eq!(
            overlay(&frame, &p),
            RgbImage::from_gray(&frame),
            "no face, nothing drawn"
        );
        p.face = true;
        p.scale = 1.0;
        p.points = calib.project(Pose::FRONTAL, [100.0, 60.0], 1.0);
        p.valid = [true; NUM_POINTS];
        p.valid[0] = false;
        let img = overlay(&frame, &p);
        let at = |x: f32, y: f32| img.pixels[y.round() as usize * 200 + x.round() as usize];
        assert_eq!(
            at(p.points[5][0], p.points[5][1]),
            POINT,
            "a measured point is filled"
        );
        assert_eq!(
            at(p.points[0][0], p.points[0][1]),
            [0, 0, 0],
            "an inferred one is hollow"
        );
        let mut png = Vec::new();
        img.write_png(&mut png).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }

    #[test]
    fn blit_clips() {
        let mut big = RgbImage::new(4, 3, [0; 3]);
        let small = RgbImage::new(3, 3, [9; 3]);
        big.blit(&small, 2, 1);
        assert_eq!(big.pixels.iter().filter(|p| p[0] == 9).count(), 4);
    }
}
