//! The corneal glint: the off-axis ring's reflection on the cornea, found in the dark
//! field next to the tracked pupil (pupil centre / corneal reflection, "PCCR", eye
//! tracking).
//!
//! The cornea is a small sphere in front of the pupil; an LED beside the lens is
//! mirrored in it as a point of light where the sphere's normal bisects the directions
//! to the LED and to the camera. For the LEDs of a ring around the lens the glints sit
//! around the place where the cornea's centre of curvature projects (an LED on the
//! lens's axis would image exactly there, a ring's LEDs symmetrically about it). The
//! pupil lies a fixed length in front of that centre along the eye's optical axis, so
//! the pupil-minus-glint vector in the image is the eye's direction seen from the
//! camera, without the head's fitted position ([`crate::gaze::estimate_with_glint`]).
//!
//! In the dark (off-axis) field the pupil is black and the glint saturated on it: high
//! contrast. In the bright field it sits on the bright pupil, often saturated as well,
//! and is not used.

use glam::Vec2;

use crate::fields::Fields;

/// A glint found near a pupil.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Glint {
    /// Centre in frame pixels (the dark field's rows sit at odd frame rows).
    pub center: Vec2,
    /// Its brightest grey level.
    pub peak: f32,
    /// The local background it stands on, grey levels.
    pub background: f32,
    /// Field pixels at or above half-way from the background to the peak.
    pub area: usize,
}

/// The least a glint stands above what it sits on, grey levels.
pub const MIN_CONTRAST: f32 = 60.0;

/// The most field pixels a glint covers at half its height: the ring's glints are
/// points blurred by the lens (3–6 field pixels at 100–120 px between the pupils); a
/// lens's glare or a lit lid edge is larger.
pub const MAX_AREA: usize = 12;

/// The blur of a glint in the image, frame pixels: the model spot fitted to it is a
/// Gaussian of this standard deviation, clipped where the sensor saturates (the ring's
/// glints are points spread by the optics and by the ring's size). Tried 0.7–1.1 on the
/// shipped scripts' glints, 0.9–1.1 located them best; `sender/tests/accuracy.rs`'s
/// `glint_localisation` gives the error of this one against the simulator's corneal
/// centre (docs/tracker.md, "Gaze from the corneal glint").
pub const SIGMA_PX: f32 = 1.0;

/// The glint within `reach` frame pixels of `expected` (frame pixels, at the dark
/// field's instant): the brightest pixel there, if it is glint-like (at least
/// [`MIN_CONTRAST`] above its surroundings and at most [`MAX_AREA`] field pixels at half
/// height), located to a fraction of a pixel by fitting a clipped Gaussian spot on a
/// sloping background to its 7 × 3 field pixels. `None` otherwise.
pub fn find(fields: &Fields, expected: Vec2, reach: f32) -> Option<Glint> {
    if fields.width < 16 || fields.rows < 8 {
        return None;
    }
    let w = fields.width as isize;
    let rows = fields.rows as isize;
    let x0 = ((expected.x - reach).floor() as isize).max(6);
    let x1 = ((expected.x + reach).ceil() as isize).min(w - 7);
    // Dark field row r is frame row 2r + 1.
    let r0 = (((expected.y - reach - 1.0) / 2.0).floor() as isize).max(3);
    let r1 = (((expected.y + reach - 1.0) / 2.0).ceil() as isize).min(rows - 4);
    if x1 < x0 || r1 < r0 {
        return None;
    }
    let at = |x: isize, r: isize| fields.dark_at(x, r) as f32;
    let mut best = (f32::MIN, 0isize, 0isize);
    for r in r0..=r1 {
        for x in x0..=x1 {
            let d = Vec2::new(x as f32 - expected.x, (2 * r + 1) as f32 - expected.y);
            if d.length() > reach {
                continue;
            }
            let v = at(x, r);
            if v > best.0 {
                best = (v, x, r);
            }
        }
    }
    let (peak, bx, br) = best;
    // The background: the ring 3–5 px out (1–2 field rows), its lower half (the glint
    // sits on the dark pupil or the iris, and part of the ring may be brighter iris or
    // sclera).
    let mut ring = [0f32; 40];
    let mut n = 0;
    for dr in -2isize..=2 {
        for dx in -5isize..=5 {
            if dx.abs() <= 2 && dr.abs() <= 1 {
                continue;
            }
            ring[n] = at(bx + dx, br + dr);
            n += 1;
        }
    }
    ring.sort_by(f32::total_cmp);
    let background = ring[10..20].iter().sum::<f32>() / 10.0;
    if peak - background < MIN_CONTRAST {
        return None;
    }
    // Its size at half height, over the 11 × 5 neighbourhood: a glint is small.
    let half = 0.5 * (peak + background);
    let mut area = 0;
    for dr in -2isize..=2 {
        for dx in -5isize..=5 {
            if at(bx + dx, br + dr) >= half {
                area += 1;
            }
        }
    }
    if area > MAX_AREA {
        return None;
    }
    // A start: the centroid above half height of the 5 × 3 core.
    let (mut sw, mut sx, mut sy) = (0f32, 0f32, 0f32);
    for dr in -1isize..=1 {
        for dx in -2isize..=2 {
            let v = (at(bx + dx, br + dr) - half).max(0.0);
            sw += v;
            sx += v * (bx + dx) as f32;
            sy += v * (2 * (br + dr) + 1) as f32;
        }
    }
    if sw <= 0.0 {
        return None;
    }
    let start = Vec2::new(sx / sw, sy / sw);
    let mut px = [(0f32, 0f32, 0f32); 21];
    let mut k = 0;
    for dr in -1isize..=1 {
        for dx in -3isize..=3 {
            px[k] = ((bx + dx) as f32, (2 * (br + dr) + 1) as f32, at(bx + dx, br + dr));
            k += 1;
        }
    }
    let center = fit_spot(&px, start, peak - background, background)?;
    (center.distance(start) <= 1.5).then_some(Glint {
        center,
        peak,
        background,
        area,
    })
}

/// The grey level at which the sensor clips.
const SATURATED: f32 = 255.0;

/// Least squares of `min(b + bx·(x − x₀) + by·(y − y₀) + a·exp(−|p − c|² / 2σ²), 255)`
/// over the pixels `(x, y, value)`, by Gauss-Newton from centre `start`; returns the
/// centre `c`, or `None` when the fit fails.
fn fit_spot(px: &[(f32, f32, f32)], start: Vec2, height: f32, background: f32) -> Option<Vec2> {
    let s2 = 2.0 * SIGMA_PX * SIGMA_PX;
    // [cx, cy, a, b, bx, by]; a saturated spot is brighter than its clipped peak.
    let mut th = [start.x, start.y, 1.5 * height.max(1.0), background, 0.0, 0.0];
    for _ in 0..10 {
        let mut h = [[0f32; 6]; 6];
        let mut g = [0f32; 6];
        for &(x, y, v) in px {
            let (dx, dy) = (x - th[0], y - th[1]);
            let e = (-(dx * dx + dy * dy) / s2).exp();
            let m = th[3] + th[4] * (x - start.x) + th[5] * (y - start.y) + th[2] * e;
            if m >= SATURATED && v >= SATURATED {
                continue;
            }
            let (m, j) = if m >= SATURATED {
                (SATURATED, [0f32; 6])
            } else {
                let k = th[2] * e * 2.0 / s2;
                (m, [k * dx, k * dy, e, 1.0, x - start.x, y - start.y])
            };
            let r = v - m;
            for a in 0..6 {
                g[a] += j[a] * r;
                for b in 0..6 {
                    h[a][b] += j[a] * j[b];
                }
            }
        }
        for (a, row) in h.iter_mut().enumerate() {
            row[a] += 1e-3 * (1.0 + row[a]);
        }
        let step = crate::pose::solve6(h.map(|row| row.map(f64::from)), g.map(f64::from))?.map(|v| v as f32);
        for a in 0..6 {
            th[a] += step[a];
        }
        if !th.iter().all(|t| t.is_finite()) || th[2] <= 0.0 {
            return None;
        }
        if step[0].abs() + step[1].abs() < 1e-3 {
            break;
        }
    }
    Some(Vec2::new(th[0], th[1]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use facecast_protocol::GrayFrame;

    /// A 64 × 64 frame whose dark (odd) rows show an iris with a dark pupil at
    /// `(32, 32)` and the ring's four glints (σ 0.6 px, ±0.8 px about `glint`, each
    /// peaking at 400 grey levels before the sensor clips), and `extra` spots (centre,
    /// radius) of glare.
    fn frame(glint: Vec2, extra: &[(Vec2, f32)]) -> Fields {
        let (w, h) = (64usize, 64usize);
        let mut f = GrayFrame::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let p = Vec2::new(x as f32, y as f32);
                let d = p.distance(Vec2::new(32.0, 32.0));
                // Iris 90 with a gentle slope, pupil 20 within 5 px (edges soft).
                let mut v = 90.0 + 0.8 * (x as f32 - 32.0) - 70.0 * (5.5 - d).clamp(0.0, 1.0);
                for o in [Vec2::X, -Vec2::X, Vec2::Y, -Vec2::Y] {
                    let q = glint + 0.8 * o;
                    v += 400.0 * (-(p.distance_squared(q)) / (2.0 * 0.36)).exp();
                }
                for &(c, r) in extra {
                    v += 400.0 * (r + 0.5 - p.distance(c)).clamp(0.0, 1.0);
                }
                f.data[y * w + x] = if y % 2 == 1 {
                    v.round().clamp(0.0, 255.0) as u8
                } else {
                    200
                };
            }
        }
        let mut fields = Fields::default();
        fields.split(&f).unwrap();
        fields
    }

    #[test]
    fn a_saturated_glint_is_located_to_a_fraction_of_a_pixel() {
        let mut worst = 0f32;
        for (dx, dy) in [
            (0.0, 0.0),
            (0.3, 0.5),
            (-0.45, 1.0),
            (0.25, -0.7),
            (1.6, 1.3),
            (-2.2, -0.4),
        ] {
            let at = Vec2::new(31.0 + dx, 30.0 + dy);
            let g = find(&frame(at, &[]), at + Vec2::new(1.0, -1.0), 3.0).expect("found");
            worst = worst.max(g.center.distance(at));
            assert!(g.peak >= 250.0 && g.area <= MAX_AREA, "{g:?}");
        }
        // The half-height centroid the fit starts from: 0.39 px worst.
        assert!(worst < 0.15, "worst {worst} px");
    }

    #[test]
    fn glare_and_spots_beyond_reach_are_not_glints() {
        // Only a glare disc of 3 px radius in reach: too large for a glint.
        let glare = Vec2::new(30.0, 29.0);
        let at = Vec2::new(40.0, 40.0);
        assert!(find(&frame(at, &[(glare, 3.0)]), glare, 3.0).is_none());
        // The glint is 10 px from where it is looked for.
        assert!(find(&frame(at, &[]), at + Vec2::new(10.0, 0.0), 3.0).is_none());
        // No glint at all: the pupil and iris alone.
        let none = find(&frame(Vec2::new(-50.0, -50.0), &[]), Vec2::new(32.0, 32.0), 4.0);
        assert!(none.is_none(), "{none:?}");
    }
}
