//! The room behind the subject: a wall with a door frame, a shelf and a picture, and
//! the back of a chair nearer the camera.
//!
//! It is lit by the same illuminator as the face, so being farther away it is darker
//! (inverse square) and it dims toward the frame's edges (beam profile), as on a real
//! active-IR camera. It is rendered once into a radiance image; each field then starts
//! from its rows.

use glam::{Vec2, Vec3};

use crate::camera::Camera;
use crate::light::falloff;
use crate::noise::Rng;

/// The background's radiance, one value per frame pixel.
#[derive(Clone, Debug)]
pub struct Background {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Radiance per pixel, row-major.
    pub radiance: Vec<f32>,
}

const WALL_Z: f32 = 2200.0;
const CHAIR_Z: f32 = 900.0;

/// Signed distance to a rounded rectangle centred at `c` with half-size `h`, radius `r`.
fn rounded_rect(p: Vec2, c: Vec2, h: Vec2, r: f32) -> f32 {
    let q = (p - c).abs() - h + Vec2::splat(r);
    q.max(Vec2::ZERO).length() + q.x.max(q.y).min(0.0) - r
}

impl Background {
    /// Render the room for `camera`; `seed` varies the wall's and chair's texture.
    pub fn new(camera: &Camera, seed: u64) -> Background {
        let mut rng = Rng::for_stream(seed, 0xBAC6);
        let grain: Vec<f32> = (0..64 * 64).map(|_| rng.range(-1.0, 1.0)).collect();
        let grain_at = |x: f32, y: f32, cell: f32| {
            let i = ((x / cell).floor() as isize).rem_euclid(64) as usize;
            let j = ((y / cell).floor() as isize).rem_euclid(64) as usize;
            grain[j * 64 + i]
        };
        let (w, h) = (camera.width, camera.height);
        let mut radiance = vec![0.0f32; w * h];
        for j in 0..h {
            for i in 0..w {
                let ray = camera.ray(Vec2::new(i as f32, j as f32));
                let chair = ray * CHAIR_Z;
                let d_chair = rounded_rect(
                    Vec2::new(chair.x, chair.y),
                    Vec2::new(0.0, 330.0),
                    Vec2::new(250.0, 280.0),
                    90.0,
                );
                let value = if d_chair < 0.0 {
                    // The chair back: dark fabric, a rim of piping, the lit curve of its
                    // top turning away from the light.
                    let rim = if d_chair > -12.0 { 1.25 } else { 1.0 };
                    let turn = (1.0 + d_chair / 60.0).clamp(0.0, 1.0);
                    let albedo =
                        0.28 * rim * (1.0 - 0.35 * turn) * (1.0 + 0.05 * grain_at(chair.x, chair.y, 6.0));
                    albedo * falloff(chair)
                } else {
                    let p: Vec3 = ray * WALL_Z;
                    let mut albedo = 0.62 * (1.0 + 0.03 * grain_at(p.x, p.y, 40.0));
                    // Door frame near the left edge: a recess and a bright moulding.
                    if (-640.0..-560.0).contains(&p.x) {
                        albedo *= 1.2;
                    } else if p.x < -640.0 {
                        albedo *= 0.55;
                    }
                    // A shelf edge across the top.
                    if (-470.0..-445.0).contains(&p.y) && p.x > -560.0 {
                        albedo *= 1.5;
                    } else if (-445.0..-400.0).contains(&p.y) && p.x > -560.0 {
                        albedo *= 0.7; // its shadow
                    }
                    // A framed picture on the right.
                    let d_pic = rounded_rect(
                        Vec2::new(p.x, p.y),
                        Vec2::new(430.0, -200.0),
                        Vec2::new(150.0, 110.0),
                        4.0,
                    );
                    if d_pic < 0.0 {
                        albedo *= if d_pic > -15.0 {
                            0.35
                        } else {
                            // A soft print: broad shapes, no hard-edged blocks.
                            0.85 + 0.2 * (p.x / 37.0).sin() * (p.y / 23.0).cos()
                                + 0.1 * ((p.x + p.y) / 61.0).sin()
                        };
                    }
                    let cos_inc = ray.z / ray.length();
                    albedo * cos_inc * falloff(p)
                };
                radiance[j * w + i] = value;
            }
        }
        Background {
            width: w,
            height: h,
            radiance,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn background_is_dim_and_structured() {
        let b = Background::new(&Camera::DEFAULT, 1);
        let max = b.radiance.iter().cloned().fold(0.0, f32::max);
        let min = b.radiance.iter().cloned().fold(1.0, f32::min);
        // Farther than the face, so darker than skin (albedo ≈ 0.5 at radiance ≈ 0.5).
        assert!(max < 0.35, "{max}");
        // Edges: the chair and the door frame give strong steps, not a flat field.
        assert!(max > 3.0 * min, "{min}..{max}");
        let row = 400 * b.width;
        let steps = (1..b.width)
            .filter(|&i| (b.radiance[row + i] - b.radiance[row + i - 1]).abs() > 0.01)
            .count();
        assert!(steps >= 2, "{steps}");
    }
}
