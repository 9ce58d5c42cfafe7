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

/// The smallest singular value a posed kernel's map may have: squeezed by it, the fine
/// band's carrier (1.26 radians per level pixel at 110 px between the pupils) comes to
/// 2.1, two thirds of the sampling's π. At 0.4 it reached π: on `fast_motion` a brow's
/// outer end (its surface turned 45°, [`crate::surface`]) on the far side of a head
/// turned 25° then locked 8 px below the brow for the rest of the script (fixed points
/// 1.39 px by weak perspective, 1.03 at 0.6).
pub const MIN_SQUEEZE: f32 = 0.6;
/// The largest singular value a posed kernel's map may have (its taps widen by it).
pub const MAX_STRETCH: f32 = 1.5;

/// `shape` with its singular values bounded to `[MIN_SQUEEZE, MAX_STRETCH]`, and its
/// largest singular value after bounding; `None` when it is not finite, (nearly)
/// singular or mirrors. The closed-form 2×2 SVD `M = R(α) · diag(s₁, s₂) · R(β)`.
fn bounded(shape: Mat2) -> Option<(Mat2, f32)> {
    let [a, c, b, d] = shape.to_cols_array();
    // M = [[a, b], [c, d]] (rows).
    let (e, f, g, h) = ((a + d) / 2.0, (a - d) / 2.0, (c + b) / 2.0, (c - b) / 2.0);
    let (q, r) = (e.hypot(h), f.hypot(g));
    let (s1, s2) = (q + r, q - r);
    if !(s1.is_finite() && s2.is_finite()) || s2 < 1e-3 {
        return None;
    }
    let (a1, a2) = (g.atan2(f), h.atan2(e));
    let (alpha, beta) = ((a2 + a1) / 2.0, (a2 - a1) / 2.0);
    let (s1, s2) = (
        s1.clamp(MIN_SQUEEZE, MAX_STRETCH),
        s2.clamp(MIN_SQUEEZE, MAX_STRETCH),
    );
    let out = Mat2::from_angle(alpha) * Mat2::from_diagonal(Vec2::new(s1, s2)) * Mat2::from_angle(beta);
    Some((out, s1))
}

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
    /// A `shape` that is not invertible or that mirrors gives the unposed bank. One
    /// that stretches (a singular value above 1: a surface turned away from the camera
    /// at calibration and towards it now, [`crate::surface`]) widens the kernel's taps
    /// by the stretch, so that the envelope is not cut off; the singular values are
    /// bounded to [`MIN_SQUEEZE`]–[`MAX_STRETCH`] (beyond the squeeze the fine band's
    /// carrier would alias on its level, beyond the stretch the taps grow costly).
    pub fn posed(ipd_px: f32, shape: Mat2) -> Bank {
        let steps: Vec<f32> = (0..Pyramid::LEVELS).map(|l| 2.0 * (1 << l) as f32).collect();
        Bank::shaped(ipd_px, &steps, shape)
    }

    fn shaped(ipd_px: f32, steps: &[f32], shape: Mat2) -> Bank {
        let scale = (ipd_px / NORM_IPD).max(0.25);
        let (shape, stretch) = bounded(shape).unwrap_or((Mat2::IDENTITY, 1.0));
        let bands = std::array::from_fn(|b| band(WAVENUMBERS[b], scale, steps, shape, stretch));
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

fn band(k_norm: f32, scale: f32, steps: &[f32], shape: Mat2, stretch: f32) -> Band {
    let k_frame = k_norm / scale;
    // The finest level whose envelope (σ/k in level pixels) stays within MAX_ENVELOPE.
    let level = steps
        .iter()
        .position(|&st| SIGMA / (k_frame * st) <= MAX_ENVELOPE)
        .unwrap_or(steps.len() - 1);
    let kl = k_frame * steps[level];
    let env = SIGMA / kl;
    // A stretched kernel's envelope reaches further along the stretch.
    let radius = (2.5 * env * stretch.max(1.0)).ceil() as isize;
    let n = (2 * radius + 1) as usize;
    let mut re = vec![[0f32; ORIENTATIONS]; n * n];
    let mut im = vec![[0f32; ORIENTATIONS]; n * n];
    let dc = (-SIGMA * SIGMA / 2.0).exp();
    // Image offsets back onto the face's plane; the wave vectors carried the other way.
    let to_face = shape.inverse();
    let kvs: [Vec2; ORIENTATIONS] = std::array::from_fn(|o| {
        let th = o as f32 * PI / ORIENTATIONS as f32;
        to_face.transpose() * (kl * Vec2::new(th.cos(), th.sin()))
    });
    let k = kvs.map(|kv| kv / steps[level]);
    let amp = kl * kl / (SIGMA * SIGMA);
    let spread = kl * kl / (2.0 * SIGMA * SIGMA);
    // One step along a row turns each carrier by −k_x: a complex rotation, so that a row
    // takes one sin_cos per orientation and the envelope one exp per tap (the envelope
    // is the same for the six orientations).
    let step: [(f32, f32); ORIENTATIONS] = kvs.map(|kv| (-kv.x).sin_cos());
    let mut norm = [0f32; ORIENTATIONS];
    for v in -radius..=radius {
        let mut carrier: [(f32, f32); ORIENTATIONS] =
            kvs.map(|kv| (-kv.dot(Vec2::new(-radius as f32, v as f32))).sin_cos());
        for u in -radius..=radius {
            let x = Vec2::new(u as f32, v as f32);
            let g = amp * (-spread * (to_face * x).length_squared()).exp();
            let i = ((v + radius) as usize) * n + (u + radius) as usize;
            for o in 0..ORIENTATIONS {
                // The conjugate kernel, so that moving the point by δ turns the phase by
                // +k·δ.
                let (s, c) = carrier[o];
                re[i][o] = g * (c - dc);
                im[i][o] = g * s;
                norm[o] += re[i][o] * re[i][o] + im[i][o] * im[i][o];
                let (ss, cs) = step[o];
                carrier[o] = (s * cs + c * ss, c * cs - s * ss);
            }
        }
    }
    // Unit energy per kernel, so that bands computed on different levels weigh alike.
    let inv = norm.map(|e| 1.0 / e.sqrt());
    for i in 0..n * n {
        for o in 0..ORIENTATIONS {
            re[i][o] *= inv[o];
            im[i][o] *= inv[o];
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

    #[test]
    fn bounding_keeps_a_map_within_range_and_clamps_a_stretch() {
        let m = Mat2::from_angle(0.4) * Mat2::from_diagonal(Vec2::new(1.3, 0.6)) * Mat2::from_angle(-1.1);
        let (b, s1) = bounded(m).expect("invertible");
        assert!(
            (b - m).to_cols_array().iter().all(|v| v.abs() < 1e-5),
            "{b} vs {m}"
        );
        assert!((s1 - 1.3).abs() < 1e-5);
        let far = Mat2::from_angle(0.4) * Mat2::from_diagonal(Vec2::new(2.5, 0.2));
        let (b, s1) = bounded(far).expect("invertible");
        let want = Mat2::from_angle(0.4) * Mat2::from_diagonal(Vec2::new(MAX_STRETCH, MIN_SQUEEZE));
        assert!((b - want).to_cols_array().iter().all(|v| v.abs() < 1e-5), "{b}");
        assert_eq!(s1, MAX_STRETCH);
        assert!(
            bounded(Mat2::from_diagonal(Vec2::new(1.0, -1.0))).is_none(),
            "a mirror"
        );
    }

    #[test]
    fn a_stretched_bank_widens_its_taps_and_keeps_equation_1() {
        let shape = Mat2::from_angle(0.3) * Mat2::from_diagonal(Vec2::new(1.3, 0.8));
        let bank = Bank::posed(110.0, shape);
        let flat = Bank::for_ipd(110.0);
        for (b, f) in bank.bands.iter().zip(&flat.bands) {
            assert!(b.radius > f.radius, "{} vs {}", b.radius, f.radius);
            assert!(b.radius as f32 <= (f.radius as f32 * MAX_STRETCH).ceil() + 1.0);
        }
        // A tap's value against equation 1 evaluated directly at the tap's place on the
        // face's plane (the row recurrence of the carrier must not drift).
        let b = &bank.bands[1];
        let n = (2 * b.radius + 1) as usize;
        let kl = WAVENUMBERS[1] / bank.scale * [2.0f32, 4.0, 8.0][b.level];
        let to_face = shape.inverse();
        for &(u, v) in &[(b.radius, b.radius), (-3, 2), (b.radius - 1, -b.radius)] {
            let x = Vec2::new(u as f32, v as f32);
            let i = ((v + b.radius) as usize) * n + (u + b.radius) as usize;
            for o in 0..ORIENTATIONS {
                let th = o as f32 * PI / ORIENTATIONS as f32;
                let kv = to_face.transpose() * (kl * Vec2::new(th.cos(), th.sin()));
                let g = (-kl * kl * (to_face * x).length_squared() / (2.0 * SIGMA * SIGMA)).exp();
                let dc = (-SIGMA * SIGMA / 2.0).exp();
                // Up to the kernel's normalisation, which `re`'s ratio to `im` cancels.
                let (want_re, want_im) = (g * ((-kv.dot(x)).cos() - dc), g * (-kv.dot(x)).sin());
                let cross = b.re[i][o] * want_im - b.im[i][o] * want_re;
                let size = b.re[i][o].hypot(b.im[i][o]) * want_re.hypot(want_im);
                assert!(cross.abs() <= 1e-3 * size.max(1e-12), "tap ({u}, {v}) o {o}");
            }
        }
    }
}
