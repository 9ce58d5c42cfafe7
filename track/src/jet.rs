//! Gabor jets (equation 1 evaluated at one point), their similarity, and the
//! phase-based displacement estimate the paper's "three-level coarse to fine
//! phase-sensitivity function" computes (section 2.3; after Wiskott et al.'s elastic
//! bunch graph matching and Fleet and Jepson's phase-based disparity).

use std::f32::consts::{PI, TAU};

use glam::Vec2;
use serde::{Deserialize, Serialize};

use crate::fields::Pyramid;
use crate::gabor::{Band, Bank, JET_LEN, ORIENTATIONS};

/// The 18 complex coefficients at one point, band-major (fine band first).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Jet {
    /// Real parts.
    pub re: [f32; JET_LEN],
    /// Imaginary parts.
    pub im: [f32; JET_LEN],
}

impl Jet {
    /// Amplitude of coefficient `j`.
    pub fn amp(&self, j: usize) -> f32 {
        self.re[j].hypot(self.im[j])
    }

    /// Phase of coefficient `j`, radians.
    pub fn phase(&self, j: usize) -> f32 {
        self.im[j].atan2(self.re[j])
    }

    /// The jet as it would be measured `d` frame pixels away: each phase turned by
    /// `k_j · d` (exact for the carrier, approximate for the envelope, so only for
    /// shifts well inside the envelope).
    pub fn shifted(&self, bank: &Bank, d: Vec2, bands: std::ops::Range<usize>) -> Jet {
        let mut out = *self;
        for j in bands.start * ORIENTATIONS..bands.end * ORIENTATIONS {
            let (s, c) = bank.k(j).dot(d).sin_cos();
            out.re[j] = self.re[j] * c - self.im[j] * s;
            out.im[j] = self.re[j] * s + self.im[j] * c;
        }
        out
    }

    /// Normalised amplitude similarity `Σ a a' / √(Σa² Σa'²)`, in `[0, 1]`: insensitive
    /// to small shifts and to the image's contrast, which is what feature search wants.
    pub fn similarity(&self, other: &Jet) -> f32 {
        let (mut ab, mut aa, mut bb) = (0f32, 0f32, 0f32);
        for j in 0..JET_LEN {
            let (a, b) = (self.amp(j), other.amp(j));
            ab += a * b;
            aa += a * a;
            bb += b * b;
        }
        if aa <= 0.0 || bb <= 0.0 {
            0.0
        } else {
            ab / (aa * bb).sqrt()
        }
    }

    /// Phase-sensitive similarity `Σ a a' cos(φ − φ') / √(Σa² Σa'²)`, in `[−1, 1]`: it
    /// peaks sharply where the two jets are at the same spot, which the amplitude
    /// similarity, flat near its optimum, does not tell apart within a few pixels.
    pub fn phase_similarity(&self, other: &Jet) -> f32 {
        let (mut ab, mut aa, mut bb) = (0f32, 0f32, 0f32);
        for j in 0..JET_LEN {
            // a a' cos(φ − φ') is the real part of c · conj(c').
            ab += self.re[j] * other.re[j] + self.im[j] * other.im[j];
            aa += self.re[j] * self.re[j] + self.im[j] * self.im[j];
            bb += other.re[j] * other.re[j] + other.im[j] * other.im[j];
        }
        if aa <= 0.0 || bb <= 0.0 {
            0.0
        } else {
            ab / (aa * bb).sqrt()
        }
    }

    /// The mean of several jets (coefficient-wise), for a calibrated reference.
    pub fn mean(jets: &[Jet]) -> Jet {
        let mut out = Jet::default();
        for jt in jets {
            for j in 0..JET_LEN {
                out.re[j] += jt.re[j];
                out.im[j] += jt.im[j];
            }
        }
        let n = jets.len().max(1) as f32;
        for j in 0..JET_LEN {
            out.re[j] /= n;
            out.im[j] /= n;
        }
        out
    }
}

/// Compute the coefficients of bands `bands` at frame point `p` into `jet`.
///
/// The dot products run at the pyramid pixel nearest `p`; the phases are then turned by
/// the sub-pixel remainder, so that the jet is that of `p` itself.
pub fn compute_bands(pyr: &Pyramid, bank: &Bank, p: Vec2, bands: std::ops::Range<usize>, jet: &mut Jet) {
    for b in bands {
        let band = &bank.bands[b];
        let (ci, cj) = pyr.levels[band.level].nearest(p.x, p.y);
        let raw = raw_band(pyr, band, ci, cj);
        turn_into(pyr, band, b, ci, cj, raw, p, jet);
    }
}

/// The dot products of `band`'s six kernels with its pyramid level at pixel `(ci, cj)`
/// (edge pixels repeated beyond the border).
fn raw_band(pyr: &Pyramid, band: &Band, ci: isize, cj: isize) -> ([f32; ORIENTATIONS], [f32; ORIENTATIONS]) {
    let level = &pyr.levels[band.level];
    let r = band.radius;
    let n = (2 * r + 1) as usize;
    let (mut re, mut im) = ([0f32; ORIENTATIONS], [0f32; ORIENTATIONS]);
    let (w, h) = (level.width as isize, level.height as isize);
    let inside = ci - r >= 0 && cj - r >= 0 && ci + r < w && cj + r < h;
    for v in 0..n {
        let y = cj - r + v as isize;
        for u in 0..n {
            let x = ci - r + u as isize;
            let px = if inside {
                level.data[(y * w + x) as usize]
            } else {
                level.data[(y.clamp(0, h - 1) * w + x.clamp(0, w - 1)) as usize]
            };
            let t = v * n + u;
            let (kr, ki) = (&band.re[t], &band.im[t]);
            for o in 0..ORIENTATIONS {
                re[o] += px * kr[o];
                im[o] += px * ki[o];
            }
        }
    }
    (re, im)
}

/// Band `b`'s coefficients of `jet` at frame point `p` from the dot products `raw` at
/// the level pixel `(ci, cj)` nearest it: the phases turned by the sub-pixel remainder.
#[allow(clippy::too_many_arguments)]
fn turn_into(
    pyr: &Pyramid,
    band: &Band,
    b: usize,
    ci: isize,
    cj: isize,
    raw: ([f32; ORIENTATIONS], [f32; ORIENTATIONS]),
    p: Vec2,
    jet: &mut Jet,
) {
    let (fx, fy) = pyr.levels[band.level].to_frame(ci, cj);
    let d = p - Vec2::new(fx, fy);
    let (re, im) = raw;
    for o in 0..ORIENTATIONS {
        let (s, c) = band.k[o].dot(d).sin_cos();
        let j = b * ORIENTATIONS + o;
        jet.re[j] = re[o] * c - im[o] * s;
        jet.im[j] = re[o] * s + im[o] * c;
    }
}

/// The jets at many frame points close together (a search along a line at 1 px steps):
/// the same as [`compute`] at each, but a coarse band's dot products are taken once per
/// pyramid pixel, which several neighbouring points share (the π/8 band's level pixel
/// spans 8 frame pixels), and only the phases differ.
pub fn compute_many(pyr: &Pyramid, bank: &Bank, points: &[Vec2]) -> Vec<Jet> {
    let mut out = vec![Jet::default(); points.len()];
    for (b, band) in bank.bands.iter().enumerate() {
        let mut cache: Vec<((isize, isize), ([f32; ORIENTATIONS], [f32; ORIENTATIONS]))> = Vec::new();
        for (p, jet) in points.iter().zip(&mut out) {
            let key = pyr.levels[band.level].nearest(p.x, p.y);
            let raw = match cache.iter().find(|(k, _)| *k == key) {
                Some((_, raw)) => *raw,
                None => {
                    let raw = raw_band(pyr, band, key.0, key.1);
                    cache.push((key, raw));
                    raw
                }
            };
            turn_into(pyr, band, b, key.0, key.1, raw, *p, jet);
        }
    }
    out
}

/// The whole jet at frame point `p`.
pub fn compute(pyr: &Pyramid, bank: &Bank, p: Vec2) -> Jet {
    let mut jet = Jet::default();
    compute_bands(pyr, bank, p, 0..3, &mut jet);
    jet
}

fn wrap(a: f32) -> f32 {
    let mut a = (a + PI).rem_euclid(TAU) - PI;
    if a <= -PI {
        a += TAU;
    }
    a
}

/// The displacement `d` that moves `current` onto `reference`: the least-squares
/// solution of `k_j · d = φ_ref,j − φ_cur,j` (wrapped), each coefficient weighted by
/// the product of the two amplitudes, over bands `bands`. `None` when the bands carry
/// no structure (a flat patch).
pub fn displacement(
    bank: &Bank,
    reference: &Jet,
    current: &Jet,
    bands: std::ops::Range<usize>,
) -> Option<Vec2> {
    let (mut gxx, mut gxy, mut gyy, mut bx, mut by) = (0f32, 0f32, 0f32, 0f32, 0f32);
    for j in bands.start * ORIENTATIONS..bands.end * ORIENTATIONS {
        let w = reference.amp(j) * current.amp(j);
        let k = bank.k(j);
        let dphi = wrap(reference.phase(j) - current.phase(j));
        gxx += w * k.x * k.x;
        gxy += w * k.x * k.y;
        gyy += w * k.y * k.y;
        bx += w * k.x * dphi;
        by += w * k.y * dphi;
    }
    let det = gxx * gyy - gxy * gxy;
    if det.is_nan() || det <= 1e-12 * (gxx + gyy).powi(2) || det <= 0.0 {
        return None;
    }
    Some(Vec2::new(
        (gyy * bx - gxy * by) / det,
        (gxx * by - gxy * bx) / det,
    ))
}

/// Where `reference` best matches near `start`: the coarse-to-fine phase estimate, one
/// displacement per band from `π/8` to `π/2`, each step bounded by half its band's
/// wavelength, then one more at the finest band. Returns the point and the amplitude
/// similarity of the jet there.
pub fn locate(pyr: &Pyramid, bank: &Bank, reference: &Jet, start: Vec2) -> (Vec2, f32) {
    locate_across(pyr, bank, reference, start, None)
}

/// [`locate`], moving only along `normal` (a unit vector) when given: for a point on a
/// contour, whose position along the edge the jets cannot tell (the aperture problem)
/// and the face geometry decides instead.
pub fn locate_across(
    pyr: &Pyramid,
    bank: &Bank,
    reference: &Jet,
    start: Vec2,
    normal: Option<Vec2>,
) -> (Vec2, f32) {
    let mut p = start;
    let mut jet = Jet::default();
    for b in (0..3).rev().chain(std::iter::once(0)) {
        compute_bands(pyr, bank, p, b..3, &mut jet);
        if let Some(d) = displacement(bank, reference, &jet, b..3) {
            let d = normal.map_or(d, |n| d.dot(n) * n);
            let half_wave = PI / bank.bands[b].k[0].length();
            p += d.clamp_length_max(half_wave);
        }
    }
    let jet = compute(pyr, bank, p);
    (p, reference.similarity(&jet))
}

/// [`locate_across`] scored by the phase-sensitive similarity at the point found.
pub fn locate_phase(
    pyr: &Pyramid,
    bank: &Bank,
    reference: &Jet,
    start: Vec2,
    normal: Option<Vec2>,
) -> (Vec2, f32) {
    let (p, _) = locate_across(pyr, bank, reference, start, normal);
    (p, reference.phase_similarity(&compute(pyr, bank, p)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fields::Fields;
    use crate::pattern::{Pattern, render};

    fn pyramid(p: &Pattern, seed: u64) -> Pyramid {
        let mut fields = Fields::default();
        fields.split(&render(p, seed)).unwrap();
        let mut pyr = Pyramid::default();
        pyr.build(&fields);
        pyr
    }

    #[test]
    fn jets_along_a_line_are_the_jets_of_each_point() {
        let a = Pattern::frontal(320.0, 220.0, 110.0);
        let pa = pyramid(&a, 1);
        let bank = Bank::for_ipd(110.0);
        let along = Vec2::new(0.96, 0.28);
        let places: Vec<Vec2> = (-11..=11).map(|t| a.points[14] + t as f32 * along).collect();
        let many = compute_many(&pa, &bank, &places);
        for (p, j) in places.iter().zip(&many) {
            let one = compute(&pa, &bank, *p);
            for k in 0..JET_LEN {
                assert!(
                    (one.re[k] - j.re[k]).abs() <= 1e-4 * (1.0 + one.re[k].abs()),
                    "{p}: {k}"
                );
                assert!(
                    (one.im[k] - j.im[k]).abs() <= 1e-4 * (1.0 + one.im[k].abs()),
                    "{p}: {k}"
                );
            }
        }
    }

    #[test]
    fn a_shifted_face_is_found_by_phase_to_subpixel() {
        let a = Pattern::frontal(320.0, 220.0, 110.0);
        let shift = Vec2::new(4.3, -2.6);
        let b = a.clone().shifted(shift);
        let (pa, pb) = (pyramid(&a, 1), pyramid(&b, 2));
        let bank = Bank::for_ipd(110.0);
        let mut errs = Vec::new();
        // Corners and nostrils: fixed spots that phase pins down in both directions.
        for i in [0usize, 2, 6, 7, 9, 12, 13, 14, 18] {
            let reference = compute(&pa, &bank, a.points[i]);
            let (found, sim) = locate(&pb, &bank, &reference, a.points[i]);
            errs.push(found.distance(b.points[i]));
            assert!(sim > 0.9, "point {i}: similarity {sim}");
        }
        let mean = errs.iter().sum::<f32>() / errs.len() as f32;
        assert!(mean < 0.5, "{errs:?}");
        // Mid-lip points sit on a nearly straight edge and may slide along it (the
        // aperture problem), but not across it.
        for i in [16usize, 20] {
            let reference = compute(&pa, &bank, a.points[i]);
            let (found, _) = locate(&pb, &bank, &reference, a.points[i]);
            assert!(
                (found.y - b.points[i].y).abs() < 0.6,
                "point {i}: {found} vs {}",
                b.points[i]
            );
            assert!(
                found.distance(b.points[i]) < 5.0,
                "point {i}: {found} vs {}",
                b.points[i]
            );
        }
    }

    #[test]
    fn similarity_is_one_for_itself_and_lower_elsewhere() {
        let a = Pattern::frontal(320.0, 220.0, 110.0);
        let pa = pyramid(&a, 1);
        let bank = Bank::for_ipd(110.0);
        let corner = compute(&pa, &bank, a.points[6]);
        assert!((corner.similarity(&corner) - 1.0).abs() < 1e-5);
        let nostril = compute(&pa, &bank, a.points[12]);
        assert!(corner.similarity(&nostril) < 0.9);
        let shifted = corner.shifted(&bank, Vec2::new(1.0, 0.0), 0..3);
        assert!(
            (shifted.similarity(&corner) - 1.0).abs() < 1e-5,
            "shifting keeps amplitudes"
        );
        let d = displacement(&bank, &shifted, &corner, 0..3).unwrap();
        assert!(d.distance(Vec2::new(1.0, 0.0)) < 1e-3, "{d}");
    }

    #[test]
    fn wrap_stays_in_range() {
        for a in [-10.0f32, -PI, 0.0, PI, 7.0] {
            let w = wrap(a);
            assert!(w > -PI - 1e-6 && w <= PI + 1e-6);
            assert!(((a - w) / TAU - ((a - w) / TAU).round()).abs() < 1e-5);
        }
    }
}
