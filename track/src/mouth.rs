//! The mouth's slit: the dark line between the lips (closed) or the dark opening
//! (open), measured directly in the dark field along the normal of the mouth corners'
//! line.
//!
//! A lip point's jet is learned on the neutral face, and an open jaw or a smile changes
//! its patch beyond recognition (the dark opening fills it): matched against that jet, a
//! lower lip stays where the closed mouth had it (17 px off at a 0.6 jaw opening on
//! `default`). The slit does not change its nature: it is the darkest structure of the
//! lower face under the active-IR light, closed or open, and its edges are the lips'
//! inner contours. The outer contour points (the protocol's mid-lip points) sit a lip's
//! thickness away from them, which a jaw opening leaves nearly as it was; that thickness
//! is measured on the subject at calibration, so nothing here is learned from truth.

use glam::Vec2;

use crate::fields::Level;

/// Bilinear sample of a pyramid level at frame point `p` (clamped to the level).
pub(crate) fn sample(level: &Level, p: Vec2) -> f32 {
    let x = ((p.x - level.origin_x) / level.step).clamp(0.0, level.width as f32 - 1.001);
    let y = ((p.y - level.origin_y) / level.step).clamp(0.0, level.height as f32 - 1.001);
    let (i, j) = (x.floor() as usize, y.floor() as usize);
    let (fx, fy) = (x - i as f32, y - j as f32);
    let w = level.width;
    let d = &level.data;
    let a = d[j * w + i] * (1.0 - fx) + d[j * w + i + 1] * fx;
    let b = d[(j + 1) * w + i] * (1.0 - fx) + d[(j + 1) * w + i + 1] * fx;
    a * (1.0 - fy) + b * fy
}

/// The slit's two edges across one point of the mouth, as offsets along `n` from `on`
/// (frame pixels; `n` points down the face, so `top < bottom`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slit {
    /// Offset of the upper lip's inner edge.
    pub top: f32,
    /// Offset of the lower lip's inner edge.
    pub bottom: f32,
    /// Grey levels between the lips' tissue and the slit's darkest point.
    pub contrast: f32,
    /// The lips' tissue brightness (the dimmer side's), grey levels.
    pub tissue: f32,
}

/// Profile samples per frame pixel across the mouth.
const STEPS_PER_PX: f32 = 1.0;

/// How far above the slit's darkest point (grey levels) the profile still counts as the
/// slit's dark core, beyond which [`measure`] looks for the lips' tissue: above the
/// smoothed profile's noise (about 2 grey levels in `noise_low_light`), well under the
/// contrast of any slit taken (10).
const SLIT_CORE: f32 = 6.0;

/// Measure the slit across the mouth at `on` along the unit normal `n`, looking for its
/// darkest point between offsets `lo` and `hi` (where the lips are predicted) and its
/// edges within `reach` pixels of `on`; `along` is the unit direction of the corners'
/// line, along which the profile is averaged over ±`width` pixels (noise). An edge is
/// where the profile crosses halfway between the darkest point and the brightest tissue
/// within `tissue` pixels of it on its side (so `tissue` must exceed the widest
/// opening looked for; a wider one reads as no contrast, and the jets stand). `None` when there is no slit darker than its
/// surround by `min_contrast` grey levels.
#[allow(clippy::too_many_arguments)]
pub fn measure(
    level: &Level,
    on: Vec2,
    n: Vec2,
    along: Vec2,
    (lo, hi): (f32, f32),
    reach: f32,
    tissue: f32,
    width: f32,
    min_contrast: f32,
) -> Option<Slit> {
    let count = (2.0 * reach * STEPS_PER_PX).ceil() as usize + 1;
    if count < 5 || !(reach.is_finite() && lo.is_finite() && hi.is_finite()) {
        return None;
    }
    let s_of = |k: usize| -reach + k as f32 / STEPS_PER_PX;
    let mut raw = Vec::with_capacity(count);
    for k in 0..count {
        let p = on + s_of(k) * n;
        raw.push(
            (sample(level, p - width * along) + sample(level, p) + sample(level, p + width * along)) / 3.0,
        );
    }
    // [1 2 1] smoothing against sensor noise.
    let prof: Vec<f32> = (0..count)
        .map(|k| {
            let a = raw[k.saturating_sub(1)];
            let b = raw[(k + 1).min(count - 1)];
            0.25 * (a + 2.0 * raw[k] + b)
        })
        .collect();
    let idx = |s: f32| {
        ((s + reach) * STEPS_PER_PX)
            .round()
            .clamp(0.0, count as f32 - 1.0) as usize
    };
    let (a, b) = (idx(lo.min(hi)), idx(lo.max(hi)));
    let kmin = (a..=b).min_by(|&x, &y| prof[x].total_cmp(&prof[y]))?;
    let dark = prof[kmin];
    // The slit's dark core: the samples either side of the darkest that stay within
    // [`SLIT_CORE`] of it. Where one side's tissue is not found within `tissue` of the
    // darkest point (an opening wider than that: a jaw opening's black, 0.17 ipd at 0.6
    // on `default`), it is looked for beyond the core.
    let (mut k_lo, mut k_hi) = (kmin, kmin);
    while k_lo > 0 && prof[k_lo - 1] <= dark + SLIT_CORE {
        k_lo -= 1;
    }
    while k_hi + 1 < count && prof[k_hi + 1] <= dark + SLIT_CORE {
        k_hi += 1;
    }
    let span = (tissue * STEPS_PER_PX).ceil() as usize;
    let max_of = |a: usize, b: usize| prof[a..=b].iter().copied().fold(f32::MIN, f32::max);
    let (mut up_ref, mut down_ref) = (
        max_of(kmin.saturating_sub(span), kmin),
        max_of(kmin, (kmin + span).min(count - 1)),
    );
    // A side whose tissue, within reach of the darkest point, is far dimmer than the
    // other side's, and whose dark core runs over half that reach, is still inside a
    // black opening wider than the reach: its tissue is looked for beyond the core.
    if up_ref - dark < 0.5 * (down_ref - dark) && 2 * (kmin - k_lo) >= span {
        up_ref = max_of(k_lo.saturating_sub(span), k_lo);
    } else if down_ref - dark < 0.5 * (up_ref - dark) && 2 * (k_hi - kmin) >= span {
        down_ref = max_of(k_hi, (k_hi + span).min(count - 1));
    }
    let contrast = (up_ref - dark).min(down_ref - dark);
    if contrast < min_contrast {
        return None;
    }
    // Walk out of the slit to the halfway crossing, interpolated between samples.
    let cross = |dir: isize, reference: f32| -> Option<f32> {
        let thr = dark + 0.5 * (reference - dark);
        let mut k = kmin as isize;
        loop {
            let next = k + dir;
            if next < 0 || next >= count as isize {
                return None;
            }
            let (v0, v1) = (prof[k as usize], prof[next as usize]);
            if v1 >= thr {
                let f = ((thr - v0) / (v1 - v0).max(1e-3)).clamp(0.0, 1.0);
                return Some(s_of(k as usize) + dir as f32 * f / STEPS_PER_PX);
            }
            k = next;
        }
    };
    Some(Slit {
        top: cross(-1, up_ref)?,
        bottom: cross(1, down_ref)?,
        contrast,
        tissue: up_ref.min(down_ref),
    })
}

/// The darkest point of the shading across a lip between offsets `lo` and `hi` along the
/// unit normal `n` from `on` (frame pixels), the profile averaged over ±`width` pixels
/// along the unit `along`: a lower lip's outline under the active-IR light, where the lip
/// turns under into the fold above the chin and the light falls off (the lit lip above,
/// the chin below). The minimum to a fraction of a pixel (a parabola through it and its
/// neighbours); `None` when it lies at either end of the window or is not at least
/// `min_depth` grey levels darker than the brightest sample on each side of it.
pub fn valley(
    level: &Level,
    on: Vec2,
    n: Vec2,
    along: Vec2,
    (lo, hi): (f32, f32),
    width: f32,
    min_depth: f32,
) -> Option<f32> {
    const STEP: f32 = 0.5;
    if !(lo.is_finite() && hi.is_finite()) || hi - lo < 4.0 * STEP {
        return None;
    }
    let count = ((hi - lo) / STEP).floor() as usize + 1;
    let prof: Vec<f32> = (0..count)
        .map(|k| {
            let p = on + (lo + k as f32 * STEP) * n;
            (sample(level, p - width * along) + sample(level, p) + sample(level, p + width * along)) / 3.0
        })
        .collect();
    let (k, &v) = prof.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1))?;
    if k == 0 || k + 1 == count {
        return None;
    }
    let above = prof[..k].iter().copied().fold(f32::MIN, f32::max);
    let below = prof[k + 1..].iter().copied().fold(f32::MIN, f32::max);
    if above - v < min_depth || below - v < min_depth {
        return None;
    }
    let (a, c) = (prof[k - 1], prof[k + 1]);
    let den = a - 2.0 * v + c;
    let frac = if den > 1e-3 {
        (0.5 * (a - c) / den).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    Some(lo + (k as f32 + frac) * STEP)
}

/// Where the slit ends along `dir` (a unit vector along the corners' line) from `centre`
/// (a point on the slit): a mouth corner.
///
/// The slit is followed one frame pixel at a time, its darkest point across it looked
/// for within ±`follow` pixels of the last one (so a smile's curve is followed), and its
/// contrast taken against the tissue on either side (out to `tissue`, twice and three
/// times that: an open mouth's slit is wide); the corner is where the contrast falls
/// under half of the most it had over the last `window` pixels — sharp, unlike an
/// opening's gradual narrowing into a closed line — beyond `min_len` pixels from the
/// centre and within `max_len`. `None` when the slit does not end in reach.
#[allow(clippy::too_many_arguments)]
pub fn slit_end(
    level: &Level,
    centre: Vec2,
    dir: Vec2,
    (min_len, max_len): (f32, f32),
    follow: f32,
    tissue: f32,
    window: f32,
    min_contrast: f32,
) -> Option<Vec2> {
    let n = dir.perp();
    let steps = max_len.ceil() as usize;
    if steps < 4 || !(min_len.is_finite() && max_len.is_finite()) {
        return None;
    }
    let mut y = 0.0f32;
    let mut track: Vec<(Vec2, f32)> = Vec::with_capacity(steps + 1);
    for t in 0..=steps {
        let base = centre + t as f32 * dir;
        // The first step looks wider: the centre given may sit off the slit.
        let reach = if t == 0 { 3.0 * follow } else { follow };
        let (mut best, mut best_v) = (y, f32::MAX);
        let mut o = y - reach;
        while o <= y + reach + 1e-3 {
            let v = sample(level, base + o * n);
            if v < best_v {
                best_v = v;
                best = o;
            }
            o += 0.5;
        }
        y = best;
        let p = base + y * n;
        let side = |sign: f32| {
            (1..=3)
                .map(|k| sample(level, p + sign * k as f32 * tissue * n))
                .fold(f32::MIN, f32::max)
        };
        track.push((p, side(-1.0).min(side(1.0)) - best_v));
    }
    // Contrast smoothed along the slit (three steps) against sensor noise.
    let c: Vec<f32> = (0..track.len())
        .map(|k| {
            let a = track[k.saturating_sub(1)].1;
            let b = track[(k + 1).min(track.len() - 1)].1;
            (a + track[k].1 + b) / 3.0
        })
        .collect();
    let w = window.max(2.0) as usize;
    for k in (min_len.max(1.0) as usize).max(1)..c.len() {
        let local = c[k.saturating_sub(w)..k].iter().copied().fold(f32::MIN, f32::max);
        let thr = 0.5 * local;
        if local >= min_contrast && c[k] < thr && c[(k + 1).min(c.len() - 1)] < thr {
            let f = ((c[k - 1] - thr) / (c[k - 1] - c[k]).max(1e-3)).clamp(0.0, 1.0);
            return Some(track[k - 1].0.lerp(track[k].0, f));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn level(f: impl Fn(f32, f32) -> f32) -> Level {
        let (w, h) = (80, 60);
        let mut data = vec![0.0; w * h];
        for j in 0..h {
            for i in 0..w {
                data[j * w + i] = f(1.0 + i as f32, 1.0 + j as f32);
            }
        }
        Level {
            width: w,
            height: h,
            step: 1.0,
            origin_x: 1.0,
            origin_y: 1.0,
            data,
        }
    }

    #[test]
    fn an_open_mouth_gives_its_edges() {
        // Skin 150, lips 130 from y 20 to 44, the opening (40) from y 28 to 37.
        let l = level(|_, y| {
            if (28.0..37.0).contains(&y) {
                40.0
            } else if (20.0..44.0).contains(&y) {
                130.0
            } else {
                150.0
            }
        });
        let s = measure(
            &l,
            Vec2::new(40.0, 30.0),
            Vec2::Y,
            Vec2::X,
            (-6.0, 8.0),
            20.0,
            12.0,
            2.0,
            10.0,
        )
        .unwrap();
        // The edges sit within a pixel of the opening's (smoothing blurs by one).
        assert!((s.top - (27.5 - 30.0)).abs() < 1.0, "{s:?}");
        assert!((s.bottom - (36.5 - 30.0)).abs() < 1.0, "{s:?}");
        assert!(s.contrast > 80.0);
    }

    #[test]
    fn an_opening_wider_than_the_tissue_reach_still_gives_its_edges() {
        // Skin 150, lips 130 from y 10 to 50, a black opening (5) from y 16 to 40: the
        // darkest point (the opening's top, 0.5 darker) has no tissue within 12 px below.
        let l = level(|_, y| {
            if (16.0..40.0).contains(&y) {
                if y < 17.0 { 5.0 } else { 5.5 }
            } else if (10.0..50.0).contains(&y) {
                130.0
            } else {
                150.0
            }
        });
        let s = measure(
            &l,
            Vec2::new(40.0, 28.0),
            Vec2::Y,
            Vec2::X,
            (-10.0, 10.0),
            25.0,
            12.0,
            2.0,
            10.0,
        )
        .expect("the opening");
        assert!((s.top - (15.5 - 28.0)).abs() < 1.0, "{s:?}");
        assert!((s.bottom - (39.5 - 28.0)).abs() < 1.0, "{s:?}");
        assert!(s.contrast > 100.0, "{s:?}");
    }

    #[test]
    fn a_lower_lip_is_at_the_shadings_valley_below_it() {
        // The opening (20) above y 20, the lit lip falling from 120 at y 22 to 90 at y 32,
        // then the chin rising steeply to 160: the valley at 32.
        let l = level(|_, y| {
            if y < 20.0 {
                20.0
            } else if y <= 32.0 {
                120.0 - 3.0 * (y - 22.0).max(0.0)
            } else {
                (90.0 + 7.0 * (y - 32.0)).min(160.0)
            }
        });
        let on = Vec2::new(40.0, 10.0);
        let v = valley(&l, on, Vec2::Y, Vec2::X, (16.0, 30.0), 2.0, 4.0).expect("the valley");
        assert!((v - 22.0).abs() < 0.75, "{v}");
        // A window that ends before the valley finds none (the minimum at its end), and
        // neither does one over a flat lip.
        assert!(valley(&l, on, Vec2::Y, Vec2::X, (14.0, 20.0), 2.0, 4.0).is_none());
        let flat = level(|_, _| 120.0);
        assert!(valley(&flat, on, Vec2::Y, Vec2::X, (10.0, 30.0), 2.0, 4.0).is_none());
    }

    #[test]
    fn the_slit_ends_at_the_corners() {
        // A dark line at y 30 from x 20 to 61, rising by 3 px over its last 10 (a smile).
        let l = level(|x, y| {
            let centre = 30.0 - if x > 51.0 { 0.3 * (x - 51.0) } else { 0.0 };
            if (20.0..=61.0).contains(&x) && (y - centre).abs() < 1.0 {
                60.0
            } else {
                140.0
            }
        });
        let c = Vec2::new(40.0, 30.0);
        let right = slit_end(&l, c, Vec2::X, (8.0, 35.0), 1.5, 4.0, 8.0, 10.0).unwrap();
        assert!(
            (right.x - 61.5).abs() < 1.5 && (right.y - 27.0).abs() < 1.5,
            "{right}"
        );
        let left = slit_end(&l, c, -Vec2::X, (8.0, 35.0), 1.5, 4.0, 8.0, 10.0).unwrap();
        assert!(
            (left.x - 19.5).abs() < 1.5 && (left.y - 30.0).abs() < 1.0,
            "{left}"
        );
        // No end within reach: none.
        assert!(slit_end(&l, c, Vec2::X, (8.0, 15.0), 1.5, 4.0, 8.0, 10.0).is_none());
    }

    #[test]
    fn no_slit_is_none() {
        let l = level(|_, _| 120.0);
        assert!(
            measure(
                &l,
                Vec2::new(40.0, 30.0),
                Vec2::Y,
                Vec2::X,
                (-6.0, 8.0),
                20.0,
                8.0,
                2.0,
                10.0
            )
            .is_none()
        );
    }
}
