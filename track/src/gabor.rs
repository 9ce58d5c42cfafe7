//! The Gabor kernel bank of the paper's equation 1:
//! `Ψ(k, x) = (k²/σ²) · exp(−k²x²/2σ²) · (exp(i k·x) − exp(−σ²/2))`, three wavenumbers
//! `π/2, π/4, π/8`, six orientations 0°–150°, `σ = π`, after Lee [16] and Wiskott's
//! elastic bunch graphs.
//!
//! The paper sets `σ = π` "for 128×128 images"; here the wavenumbers are in pixels of a
//! *normalised face* whose inter-pupil distance is [`NORM_IPD`], and the bank is built
//! for the face's actual size. Each band is computed on the dark-field pyramid level
//! whose pixel suits its wavelength (a band's envelope spans a few level pixels), so a
//! coefficient is a dot product of at most 15×15 pixels even for the wide `π/8` band.

use std::f32::consts::PI;

use glam::{Mat2, Vec2};

use crate::fields::Pyramid;

/// Wavenumbers of the three bands, radians per normalised-face pixel, fine to coarse.
pub const WAVENUMBERS: [f32; 3] = [PI / 2.0, PI / 4.0, PI / 8.0];
/// Orientations per band (0°, 30°, … 150°).
pub const ORIENTATIONS: usize = 6;
/// Coefficients per jet.
pub const JET_LEN: usize = 18;
/// The envelope width relative to the wavelength.
pub const SIGMA: f32 = PI;
/// Inter-pupil distance of the normalised face the wavenumbers refer to, pixels. In the
/// 128×128 face images the paper's `σ = π` was chosen for, the eyes are about this far
/// apart.
pub const NORM_IPD: f32 = 44.0;

/// Largest envelope standard deviation in level pixels: a band moves to a coarser
/// pyramid level before its kernel grows past this.
const MAX_ENVELOPE: f32 = 3.6;

/// One band (wavenumber) of the bank at one face size.
#[derive(Clone, Debug, PartialEq)]
pub struct Band {
    /// Index into [`Pyramid::levels`].
    pub level: usize,
    /// Kernel half-width in level pixels.
    pub radius: isize,
    /// Kernel taps, row-major over `(2·radius + 1)²`, each with 6 orientations: real
    /// parts.
    pub re: Vec<[f32; ORIENTATIONS]>,
    /// Imaginary parts, laid out as `re`.
    pub im: Vec<[f32; ORIENTATIONS]>,
    /// Wave vectors in frame pixels (radians per frame pixel), per orientation.
    pub k: [Vec2; ORIENTATIONS],
}

/// The 18-kernel bank for one face size and, optionally, one head orientation.
#[derive(Clone, Debug, PartialEq)]
pub struct Bank {
    /// Frame pixels per normalised-face pixel.
    pub scale: f32,
    /// How the face's frontal plane maps onto the image, at unit scale: the identity for
    /// a frontal, level face; see [`Bank::posed`].
    pub shape: Mat2,
    /// Bands fine to coarse, in [`WAVENUMBERS`] order.
    pub bands: [Band; 3],
}

impl Bank {
    /// The bank for a face whose pupils are `ipd_px` frame pixels apart, given the
    /// pyramid's level steps (frame pixels per level pixel, finest first).
    pub fn new(ipd_px: f32, steps: &[f32]) -> Bank {
        Bank::shaped(ipd_px, steps, Mat2::IDENTITY)
    }

    /// The bank for a face of `ipd_px` whose frontal plane the image shows through the
    /// linear map `shape` (unit scale; a turned head's foreshortening and an in-plane
    /// tilt), on the standard pyramid. Each kernel is equation 1's, drawn on the face's
    /// plane and carried into the image by `shape`: a tap at image offset `x` takes the
    /// kernel's value at `shape⁻¹·x`, so its wave vector in the image is `shape⁻ᵀ·k` and
    /// its envelope is squeezed along the foreshortened direction. A jet of a turned
    /// face computed with the bank of its pose then compares with the jet its frontal,
    /// level patch had at calibration, which the jets of an unposed bank do not: at 30°
    /// of yaw the patch is 13 % narrower and at 20° of roll each orientation is two
    /// thirds of the way to the next.
    ///
    /// A `shape` that is not invertible, or that stretches (a singular value above 1,
    /// which no rotated plane shows), gives the unposed bank.
    pub fn posed(ipd_px: f32, shape: Mat2) -> Bank {
        let steps: Vec<f32> = (0..Pyramid::LEVELS).map(|l| 2.0 * (1 << l) as f32).collect();
        Bank::shaped(ipd_px, &steps, shape)
    }

    fn shaped(ipd_px: f32, steps: &[f32], shape: Mat2) -> Bank {
        let scale = (ipd_px / NORM_IPD).max(0.25);
        let det = shape.determinant();
        let stretch = shape.x_axis.length().max(shape.y_axis.length());
        let shape = if det.abs() < 0.3 || !det.is_finite() || stretch > 1.0 + 1e-3 {
            Mat2::IDENTITY
        } else {
            shape
        };
        let bands = std::array::from_fn(|b| band(WAVENUMBERS[b], scale, steps, shape));
        Bank { scale, shape, bands }
    }

    /// The bank for a face size on the standard pyramid (steps 2, 4, 8).
    pub fn for_ipd(ipd_px: f32) -> Bank {
        let steps: Vec<f32> = (0..Pyramid::LEVELS).map(|l| 2.0 * (1 << l) as f32).collect();
        Bank::new(ipd_px, &steps)
    }

    /// The wave vector of coefficient `j` in frame pixels.
    pub fn k(&self, j: usize) -> Vec2 {
        self.bands[j / ORIENTATIONS].k[j % ORIENTATIONS]
    }

    /// Whether this bank still suits a face of `ipd_px` (within 4 %), so it need not be
    /// rebuilt.
    pub fn suits(&self, ipd_px: f32) -> bool {
        ((ipd_px / NORM_IPD) / self.scale - 1.0).abs() < 0.04
    }

    /// Whether this bank suits a face of `ipd_px` seen through `shape` (see
    /// [`Bank::posed`]): the size within 4 % and each entry of the map within 0.02 (about
    /// 1° of roll, or the foreshortening of 10° of yaw from frontal, 3° at 30°).
    pub fn suits_posed(&self, ipd_px: f32, shape: Mat2) -> bool {
        let d = (self.shape - shape).to_cols_array();
        self.suits(ipd_px) && d.iter().all(|v| v.abs() < 0.02)
    }
}

fn band(k_norm: f32, scale: f32, steps: &[f32], shape: Mat2) -> Band {
    let k_frame = k_norm / scale;
    // The finest level whose envelope (σ/k in level pixels) stays within MAX_ENVELOPE.
    let level = steps
        .iter()
        .position(|&st| SIGMA / (k_frame * st) <= MAX_ENVELOPE)
        .unwrap_or(steps.len() - 1);
    let kl = k_frame * steps[level];
    let env = SIGMA / kl;
    let radius = (2.5 * env).ceil() as isize;
    let n = (2 * radius + 1) as usize;
    let mut re = vec![[0f32; ORIENTATIONS]; n * n];
    let mut im = vec![[0f32; ORIENTATIONS]; n * n];
    let dc = (-SIGMA * SIGMA / 2.0).exp();
    let mut k = [Vec2::ZERO; ORIENTATIONS];
    // Image offsets back onto the face's plane; the wave vectors carried the other way.
    let to_face = shape.inverse();
    for o in 0..ORIENTATIONS {
        let th = o as f32 * PI / ORIENTATIONS as f32;
        let kv = to_face.transpose() * (kl * Vec2::new(th.cos(), th.sin()));
        k[o] = kv / steps[level];
        let mut norm = 0f32;
        for v in -radius..=radius {
            for u in -radius..=radius {
                let x = Vec2::new(u as f32, v as f32);
                let g = (kl * kl / (SIGMA * SIGMA))
                    * (-kl * kl * (to_face * x).length_squared() / (2.0 * SIGMA * SIGMA)).exp();
                // The conjugate kernel, so that moving the point by δ turns the phase by +k·δ.
                let ph = -kv.dot(x);
                let i = ((v + radius) as usize) * n + (u + radius) as usize;
                re[i][o] = g * (ph.cos() - dc);
                im[i][o] = g * ph.sin();
                norm += re[i][o] * re[i][o] + im[i][o] * im[i][o];
            }
        }
        // Unit energy per kernel, so that bands computed on different levels weigh alike.
        let inv = 1.0 / norm.sqrt();
        for i in 0..n * n {
            re[i][o] *= inv;
            im[i][o] *= inv;
        }
    }
    Band {
        level,
        radius,
        re,
        im,
        k,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernels_are_dc_free_and_unit_energy() {
        let bank = Bank::for_ipd(110.0);
        for b in &bank.bands {
            for o in 0..ORIENTATIONS {
                let s: f32 = b.re.iter().map(|t| t[o]).sum();
                let e: f32 =
                    b.re.iter()
                        .zip(&b.im)
                        .map(|(r, i)| r[o] * r[o] + i[o] * i[o])
                        .sum();
                assert!(s.abs() < 0.02, "DC {s}");
                assert!((e - 1.0).abs() < 1e-4);
            }
            assert!(b.radius <= 9, "taps stay small: radius {}", b.radius);
        }
    }

    #[test]
    fn bands_go_to_coarser_levels_and_wave_vectors_are_in_frame_pixels() {
        let bank = Bank::for_ipd(110.0);
        assert!(bank.bands[0].level <= bank.bands[1].level);
        assert!(bank.bands[1].level <= bank.bands[2].level);
        for (b, &kn) in bank.bands.iter().zip(&WAVENUMBERS) {
            for o in 0..ORIENTATIONS {
                assert!((b.k[o].length() - kn / bank.scale).abs() < 1e-5);
            }
        }
        assert!(bank.suits(112.0) && !bank.suits(130.0));
    }
}
