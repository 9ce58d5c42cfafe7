//! Skin texture fixed to the surface.
//!
//! A multiplicative albedo map over the skin's surface coordinate `(u, v)` in
//! `[0, 1]²`: low-frequency blotches, finer mottling, pores, and a few freckles and
//! moles scattered by the subject's seed. It is built once per subject and looked up by
//! the interpolated surface coordinate of each pixel, so it moves and stretches with the
//! skin instead of being redrawn each frame. Nothing in it depends on where the feature
//! points are: a real face offers no markers and neither does this one.

use crate::noise::Rng;

/// Side of the square map in texels.
pub const SIZE: usize = 512;

/// Texel value of 1.0: texels are bytes, so the whole map (256 KiB) stays in cache.
const ONE: f32 = 160.0;

/// A multiplicative albedo map (values around 1.0, stored in steps of 1/160).
#[derive(Clone, Debug)]
pub struct Texture {
    texels: Vec<u8>,
}

/// Value noise on a `cells × cells` lattice, smoothly interpolated, wrapping.
fn value_noise(rng: &mut Rng, cells: usize) -> impl Fn(f32, f32) -> f32 + use<> {
    let lattice: Vec<f32> = (0..cells * cells).map(|_| rng.range(-1.0, 1.0)).collect();
    move |u: f32, v: f32| {
        let (x, y) = (u * cells as f32, v * cells as f32);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
        let at = |i: f32, j: f32| {
            let i = (i as isize).rem_euclid(cells as isize) as usize;
            let j = (j as isize).rem_euclid(cells as isize) as usize;
            lattice[j * cells + i]
        };
        let a = at(x0, y0) + sx * (at(x0 + 1.0, y0) - at(x0, y0));
        let b = at(x0, y0 + 1.0) + sx * (at(x0 + 1.0, y0 + 1.0) - at(x0, y0 + 1.0));
        a + sy * (b - a)
    }
}

impl Texture {
    /// The skin map of a subject. `contrast` scales every variation (1.0 is typical
    /// skin in near infrared, where blemishes show less than in visible light).
    pub fn skin(seed: u64, contrast: f32) -> Texture {
        let mut rng = Rng::for_stream(seed, 0x5_4b1e);
        let blotch = value_noise(&mut rng, 6);
        let mottle = value_noise(&mut rng, 40);
        let fine = value_noise(&mut rng, 170);
        let mut texels = vec![0.0f32; SIZE * SIZE];
        for j in 0..SIZE {
            for i in 0..SIZE {
                let (u, v) = (i as f32 / SIZE as f32, j as f32 / SIZE as f32);
                let m = 0.05 * blotch(u, v) + 0.03 * mottle(u, v) + 0.025 * fine(u, v);
                texels[j * SIZE + i] = m;
            }
        }
        // Pores: many tiny dark dots.
        for _ in 0..2500 {
            let (i, j) = (
                (rng.uniform() * SIZE as f32) as usize,
                (rng.uniform() * SIZE as f32) as usize,
            );
            texels[j * SIZE + i] -= rng.range(0.02, 0.06);
        }
        // Freckles and moles: a few larger, darker spots.
        for k in 0..40 {
            let (ci, cj) = (rng.uniform() * SIZE as f32, rng.uniform() * SIZE as f32);
            let r = if k < 4 {
                rng.range(2.0, 3.5)
            } else {
                rng.range(0.8, 1.8)
            };
            let depth = if k < 4 {
                rng.range(0.15, 0.3)
            } else {
                rng.range(0.04, 0.1)
            };
            let ri = r.ceil() as isize + 1;
            for dj in -ri..=ri {
                for di in -ri..=ri {
                    let d2 = (di * di + dj * dj) as f32;
                    let w = (-(d2) / (r * r)).exp();
                    let i = (ci as isize + di).rem_euclid(SIZE as isize) as usize;
                    let j = (cj as isize + dj).rem_euclid(SIZE as isize) as usize;
                    texels[j * SIZE + i] -= depth * w;
                }
            }
        }
        let texels = texels
            .iter()
            .map(|t| ((1.0 + contrast * t).max(0.3) * ONE).round().min(255.0) as u8)
            .collect();
        Texture { texels }
    }

    /// The map value at surface coordinate `(u, v)` (nearest texel, wrapping).
    #[inline]
    pub fn at(&self, u: f32, v: f32) -> f32 {
        let i = ((u * SIZE as f32) as isize).rem_euclid(SIZE as isize) as usize;
        let j = ((v * SIZE as f32) as isize).rem_euclid(SIZE as isize) as usize;
        self.texels[j * SIZE + i] as f32 * (1.0 / ONE)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texture_varies_around_one_and_is_seeded() {
        let a = Texture::skin(1, 1.0);
        let b = Texture::skin(1, 1.0);
        let c = Texture::skin(2, 1.0);
        assert_eq!(a.texels, b.texels);
        assert_ne!(a.texels, c.texels);
        let values: Vec<f32> = (0..SIZE * SIZE)
            .map(|k| a.at((k % SIZE) as f32 / SIZE as f32, (k / SIZE) as f32 / SIZE as f32))
            .collect();
        let mean = values.iter().sum::<f32>() / values.len() as f32;
        assert!((mean - 1.0).abs() < 0.03, "{mean}");
        let spread = values.iter().fold(0.0f32, |m, &t| m.max((t - mean).abs()));
        assert!(spread > 0.05 && spread < 0.7, "{spread}");
        assert_eq!(a.at(0.25, 0.5), a.at(1.25, -0.5));
    }
}
