//! Pupils from the bright-minus-dark difference (paper section 2.1, after [13] and
//! [15]): an adaptive threshold, connected components, candidates kept by size, shape
//! and contrast, the best pair by pairing geometry; then, frame to frame, mean shift on
//! the difference image from the Kalman prediction, and the pupil's ellipse by moments.
//!
//! Positions are frame pixels. The difference lives on field rows: field row `r` is
//! frame row `2r` (the bright field), so a pupil's frame `y` is twice its row centroid.

use glam::Vec2;

use crate::ellipse::{Ellipse, Moments};
use crate::fields::Fields;

/// How pupils are told apart from everything else in the difference image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PupilConfig {
    /// The lowest grey-level difference that can be a pupil.
    pub min_contrast: f32,
    /// The adaptive threshold is `mean + k_sigma · std` of the difference (but at least
    /// `min_contrast`).
    pub k_sigma: f32,
    /// Smallest pupil area in frame pixels.
    pub min_area: f32,
    /// Largest pupil area in frame pixels.
    pub max_area: f32,
    /// Smallest semi-minor axis of a detection candidate, pixels: a blob one field row
    /// tall is an edge, not a pupil.
    pub min_minor: f32,
    /// Smallest minor/major axis ratio of a detection candidate.
    pub min_axis_ratio: f32,
    /// Plausible pupil distance in frame pixels, `[min, max]`.
    pub ipd_range: [f32; 2],
    /// Largest tilt of the pupil line, degrees.
    pub max_tilt_deg: f32,
    /// Largest area ratio of the two pupils of a pair.
    pub max_area_ratio: f32,
    /// Smallest [`dark_contrast`] of a pupil measured while tracking ([`dark_enough`]):
    /// below it the blob is glare on glasses, not a pupil. Lower than a detection
    /// candidate's 0.28: a tracked pupil may be partly lidded or blurred by motion
    /// (behind the lenses of `glasses` pupils measure 0.10–0.19, the glare beside them
    /// 0.01–0.07; bare pupils 0.19–0.39).
    pub min_dark_tracking: f32,
    /// Below this [`dark_contrast`] a tracked pupil may be glare beside the pupil: a
    /// dark pupil candidate near the prediction then takes over.
    pub clear_dark_tracking: f32,
}

impl Default for PupilConfig {
    fn default() -> Self {
        PupilConfig {
            min_contrast: 25.0,
            k_sigma: 6.0,
            min_area: 12.0,
            min_minor: 1.8,
            max_area: 600.0,
            min_axis_ratio: 0.35,
            ipd_range: [30.0, 300.0],
            max_tilt_deg: 40.0,
            max_area_ratio: 4.0,
            min_dark_tracking: 0.085,
            clear_dark_tracking: 0.2,
        }
    }
}

/// A bright blob of the difference image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Blob {
    /// Ellipse of the blob, frame pixels.
    pub ellipse: Ellipse,
    /// Area in frame pixels.
    pub area: f32,
    /// Mean difference inside the blob.
    pub contrast: f32,
    /// Peak difference inside the blob.
    pub peak: f32,
    /// [`dark_contrast`] of the blob (0 until [`candidates`] measures it).
    pub dark: f32,
}

/// A measured pupil: the blob that mean shift converged on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pupil {
    /// Centre at the bright field's instant, frame pixels.
    pub center: Vec2,
    /// The fitted ellipse.
    pub ellipse: Ellipse,
    /// Visible pupil area in frame pixels (soft coverage).
    pub area: f32,
    /// Peak difference.
    pub peak: f32,
    /// Visible height measure: area over the widest row, frame pixels. A disc of
    /// radius `R` gives `πR/2` and a disc cut through its centre by the lid exactly
    /// half of that, so its ratio to the calibrated value reads the eye opening.
    pub height: f32,
}

/// The adaptive threshold of a difference image.
pub fn threshold(fields: &Fields, cfg: &PupilConfig) -> f32 {
    let s = fields.stats();
    (s.diff_mean + cfg.k_sigma * s.diff_std).max(cfg.min_contrast)
}

/// Every connected component above `thr` (8-connectivity), as blobs; components larger
/// than `max_pixels` field pixels are skipped (a lit wall, not a pupil).
pub fn blobs(fields: &Fields, thr: f32, max_pixels: usize) -> Vec<Blob> {
    let (w, h) = (fields.width, fields.rows);
    let t = thr.clamp(0.0, 255.0) as u8;
    let mut seen = vec![false; w * h];
    let mut stack = Vec::new();
    let mut out = Vec::new();
    for start in 0..w * h {
        if seen[start] || fields.diff[start] <= t {
            continue;
        }
        seen[start] = true;
        stack.push(start);
        let mut m = Moments::default();
        let (mut n, mut sum, mut peak) = (0usize, 0f32, 0u8);
        while let Some(i) = stack.pop() {
            let (x, r) = (i % w, i / w);
            let d = fields.diff[i];
            n += 1;
            sum += d as f32;
            peak = peak.max(d);
            if n <= max_pixels {
                m.add(x as f64, 2.0 * r as f64, 1.0);
            }
            for dr in -1isize..=1 {
                for dx in -1isize..=1 {
                    let (nx, nr) = (x as isize + dx, r as isize + dr);
                    if nx < 0 || nr < 0 || nx >= w as isize || nr >= h as isize {
                        continue;
                    }
                    let j = nr as usize * w + nx as usize;
                    if !seen[j] && fields.diff[j] > t {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        if n > max_pixels {
            continue;
        }
        if let Some(ellipse) = m.ellipse((1.0, 2.0)) {
            out.push(Blob {
                ellipse,
                area: 2.0 * n as f32,
                contrast: sum / n as f32,
                peak: peak as f32,
                dark: 0.0,
            });
        }
    }
    out
}

/// Blobs that could be pupils by size, shape and contrast.
pub fn candidates(fields: &Fields, cfg: &PupilConfig) -> Vec<Blob> {
    let thr = threshold(fields, cfg);
    let max_pixels = (cfg.max_area as usize / 2).max(1) * 2;
    blobs(fields, thr, max_pixels)
        .into_iter()
        .map(|mut b| {
            b.dark = dark_contrast(fields, &b);
            b
        })
        .filter(|b| {
            b.area >= cfg.min_area
                && b.area <= cfg.max_area
                && b.ellipse.axis_ratio() >= cfg.min_axis_ratio
                && b.ellipse.minor >= cfg.min_minor
                && b.peak >= cfg.min_contrast
                // A filled blob: its area is near that of its ellipse.
                && b.area >= 0.5 * std::f32::consts::PI * b.ellipse.major * b.ellipse.minor
                && b.dark >= 0.28
        })
        .collect()
}

/// The best pair of candidates as `[right, left]` pupils (the subject's right eye is at
/// image left), by pairing geometry: plausible distance and tilt, similar size, then
/// the strongest contrast. `expect` (a predicted pair) wins ties by proximity.
pub fn best_pair(cands: &[Blob], cfg: &PupilConfig, expect: Option<[Vec2; 2]>) -> Option<[Blob; 2]> {
    ranked_pairs(cands, cfg, expect).into_iter().next()
}

/// Every plausible pair, best first, by the score [`best_pair`] uses: where the best
/// pair is not a face's (a pupil and a glint at the frame's edge), the next may be.
pub fn ranked_pairs(cands: &[Blob], cfg: &PupilConfig, expect: Option<[Vec2; 2]>) -> Vec<[Blob; 2]> {
    let mut all: Vec<(f32, [Blob; 2])> = Vec::new();
    for (i, a) in cands.iter().enumerate() {
        for b in &cands[i + 1..] {
            let (r, l) = if a.ellipse.center.x <= b.ellipse.center.x {
                (a, b)
            } else {
                (b, a)
            };
            let d = l.ellipse.center - r.ellipse.center;
            let dist = d.length();
            if dist < cfg.ipd_range[0] || dist > cfg.ipd_range[1] {
                continue;
            }
            if d.y.atan2(d.x).to_degrees().abs() > cfg.max_tilt_deg {
                continue;
            }
            let ratio = r.area.max(l.area) / r.area.min(l.area);
            if ratio > cfg.max_area_ratio {
                continue;
            }
            // Pupils of one face are of one size; the contrast decides among the rest.
            // A pupil is also a dark disc in the dark field; glare is not.
            let mut score = (r.contrast * l.contrast).sqrt() * (r.dark * l.dark).max(0.0).sqrt() / ratio;
            if let Some([er, el]) = expect {
                let off = r.ellipse.center.distance(er) + l.ellipse.center.distance(el);
                score /= 1.0 + off / 10.0;
            }
            all.push((score, [*r, *l]));
        }
    }
    // Stable: among equal scores the first found stays first, as it did.
    all.sort_by(|a, b| b.0.total_cmp(&a.0));
    all.into_iter().map(|(_, p)| p).collect()
}

/// The bright-minus-dark difference around one pupil, with the dark field sampled
/// `comp` frame pixels away: where the head moved between the two fields (1/60 s), the
/// dark field is read where the bright field's content went, so that a moving iris
/// edge does not light up as a second pupil.
#[derive(Clone, Debug, Default)]
pub struct LocalDiff {
    /// First column.
    pub x0: isize,
    /// First field row.
    pub r0: isize,
    /// Columns.
    pub w: usize,
    /// Field rows.
    pub h: usize,
    /// Differences, row-major, clamped at 0.
    pub data: Vec<f32>,
}

impl LocalDiff {
    /// The window of half-width `radius` frame pixels around `center`.
    pub fn new(fields: &Fields, center: Vec2, radius: f32, comp: Vec2) -> LocalDiff {
        let rx = radius.max(3.0);
        let rr = (rx / 2.0).max(2.0);
        let x0 = (center.x - rx).floor() as isize;
        let r0 = ((center.y / 2.0) - rr).floor() as isize;
        let w = (2.0 * rx).ceil() as usize + 2;
        let h = (2.0 * rr).ceil() as usize + 2;
        let mut data = vec![0f32; w * h];
        let still = comp.length_squared() < 1e-4;
        for j in 0..h {
            let r = r0 + j as isize;
            for i in 0..w {
                let x = x0 + i as isize;
                if x < 0 || r < 0 || x as usize >= fields.width || r as usize >= fields.rows {
                    continue;
                }
                data[j * w + i] = if still {
                    fields.diff[r as usize * fields.width + x as usize] as f32
                } else {
                    let b = fields.bright[r as usize * fields.width + x as usize] as f32;
                    (b - dark_at_frame(fields, x as f32 + comp.x, 2.0 * r as f32 + comp.y)).max(0.0)
                };
            }
        }
        LocalDiff { x0, r0, w, h, data }
    }

    fn at(&self, i: usize, j: usize) -> f32 {
        self.data[j * self.w + i]
    }

    /// The blob a pupil near `c` is: of the 8-connected components of the window's
    /// positive `weights` (row-major, like [`LocalDiff::data`]), the one whose weight,
    /// discounted by how far its centroid lies from `c` (against `scale` frame pixels),
    /// is largest. Returns its mask.
    pub fn component(&self, weights: &[f32], c: Vec2, scale: f32) -> Vec<bool> {
        let (w, h) = (self.w, self.h);
        let mut label = vec![usize::MAX; w * h];
        let mut best = (f32::MIN, usize::MAX);
        let mut stack = Vec::new();
        let mut n = 0;
        for start in 0..w * h {
            if weights[start] <= 0.0 || label[start] != usize::MAX {
                continue;
            }
            let (mut sw, mut sx, mut sy) = (0f32, 0f32, 0f32);
            label[start] = n;
            stack.push(start);
            while let Some(t) = stack.pop() {
                let (i, j) = ((t % w) as isize, (t / w) as isize);
                let wt = weights[t];
                sw += wt;
                sx += wt * (self.x0 + i) as f32;
                sy += wt * 2.0 * (self.r0 + j) as f32;
                for dj in -1..=1 {
                    for di in -1..=1 {
                        let (a, b) = (i + di, j + dj);
                        if a < 0 || b < 0 || a >= w as isize || b >= h as isize {
                            continue;
                        }
                        let u = b as usize * w + a as usize;
                        if weights[u] > 0.0 && label[u] == usize::MAX {
                            label[u] = n;
                            stack.push(u);
                        }
                    }
                }
            }
            let d = Vec2::new(sx / sw, sy / sw).distance(c) / (0.5 * scale).max(1.0);
            let score = sw / (1.0 + d * d);
            if score > best.0 {
                best = (score, n);
            }
            n += 1;
        }
        label.iter().map(|&l| l == best.1).collect()
    }

    /// A noise-robust peak: the mean of the six largest differences (a single noisy
    /// pixel would raise the coverage thresholds and shrink the pupil).
    fn peak(&self) -> f32 {
        robust_peak(self.data.iter().copied())
    }
}

fn robust_peak(values: impl Iterator<Item = f32>) -> f32 {
    let mut top = [0f32; 6];
    for v in values {
        if v > top[5] {
            top[5] = v;
            top.sort_by(|a, b| b.total_cmp(a));
        }
    }
    top.iter().sum::<f32>() / top.len() as f32
}

/// Whether a blob sits on a dark spot of the dark field, as a pupil does (it is black
/// under off-axis light) and a glare spot of the on-axis ring on glasses does not.
pub fn dark_pupil(fields: &Fields, b: &Blob) -> bool {
    dark_contrast(fields, b) >= 0.28
}

/// Whether a measured pupil is dark enough in the dark field to be one
/// ([`dark_contrast`] of its ellipse at least `min`), read where the head moved it to
/// in the dark field (`comp`, as for [`mean_shift`]).
pub fn dark_enough(fields: &Fields, p: &Pupil, min: f32, comp: Vec2) -> bool {
    let b = Blob {
        ellipse: Ellipse {
            center: p.ellipse.center + comp,
            ..p.ellipse
        },
        area: p.area,
        contrast: p.peak,
        peak: p.peak,
        dark: 0.0,
    };
    dark_contrast(fields, &b) >= min
}

/// How much darker the dark field is inside a blob than around it, relative to around
/// it: near 0 for glare on glasses over skin, clearly positive for a pupil.
pub fn dark_contrast(fields: &Fields, b: &Blob) -> f32 {
    let r = b.ellipse.major.max(1.5);
    let c = b.ellipse.center;
    let (mut inside, mut ni, mut ring, mut nr) = (0f32, 0usize, 0f32, 0usize);
    let reach = (2.5 * r).ceil() as isize;
    for dy in (-reach..=reach).step_by(2) {
        for dx in -reach..=reach {
            let d = Vec2::new(dx as f32, dy as f32).length();
            let v = dark_at_frame(fields, c.x + dx as f32, c.y + dy as f32);
            if d <= 0.7 * r {
                inside += v;
                ni += 1;
            } else if d >= 1.5 * r && d <= 2.5 * r {
                ring += v;
                nr += 1;
            }
        }
    }
    if ni == 0 || nr == 0 {
        return 0.0;
    }
    let (inside, ring) = (inside / ni as f32, ring / nr as f32);
    (ring - inside) / ring.max(1.0)
}

/// The dark field at a frame point, bilinear (dark rows sit at frame `y = 2r + 1`).
fn dark_at_frame(fields: &Fields, x: f32, y: f32) -> f32 {
    let fr = (y - 1.0) / 2.0;
    let (x0, r0) = (x.floor(), fr.floor());
    let (ax, ar) = (x - x0, fr - r0);
    let (x0, r0) = (x0 as isize, r0 as isize);
    let v = |dx: isize, dr: isize| fields.dark_at(x0 + dx, r0 + dr) as f32;
    (v(0, 0) * (1.0 - ax) + v(1, 0) * ax) * (1.0 - ar) + (v(0, 1) * (1.0 - ax) + v(1, 1) * ax) * ar
}

/// Mean shift on the difference image (after [13]): from `start`, move to the
/// difference-weighted centroid of a window of half-width `radius` frame pixels until
/// it settles; then fit the pupil by moments of its soft coverage. `None` when the
/// window holds no difference above `min_peak` (the eye is shut or covered); the tracker
/// sets it from the pupil's calibrated brightness. `comp` is the head's motion from
/// the bright field to the dark one (see [`LocalDiff`]).
pub fn mean_shift(fields: &Fields, start: Vec2, radius: f32, min_peak: f32, comp: Vec2) -> Option<Pupil> {
    shift(fields, start, radius, min_peak, comp, false)
}

/// [`mean_shift`] on the pupil's own blob only, for tracking from a prediction: glare
/// of the on-axis ring on a lens lights the bright field as a pupil does and may reach
/// into the window beside it, and a centroid over both is dragged off the pupil (on
/// the `glasses` script, onto the glare 23 px above it, and the face with it). Of the
/// window's blobs the one largest for its distance from the estimate is taken
/// ([`LocalDiff::component`]). Acquisition keeps [`mean_shift`]: a fast face's pupil
/// split between the fields must fail there, not be taken by one of its halves.
pub fn mean_shift_isolated(
    fields: &Fields,
    start: Vec2,
    radius: f32,
    min_peak: f32,
    comp: Vec2,
) -> Option<Pupil> {
    shift(fields, start, radius, min_peak, comp, true)
}

fn shift(
    fields: &Fields,
    start: Vec2,
    radius: f32,
    min_peak: f32,
    comp: Vec2,
    isolate: bool,
) -> Option<Pupil> {
    // One window, twice the search radius, holds every step of the shift.
    let local = LocalDiff::new(fields, start, 2.0 * radius, comp);
    let rx = radius.max(3.0);
    let mut c = start;
    for _ in 0..12 {
        let in_window = |i: usize, j: usize| {
            let y = 2.0 * (local.r0 + j as isize) as f32;
            let x = (local.x0 + i as isize) as f32;
            ((y - c.y).abs() <= rx && (x - c.x).abs() <= rx).then_some((x, y))
        };
        let peak = robust_peak(
            (0..local.h)
                .flat_map(|j| (0..local.w).map(move |i| (i, j)))
                .filter(|&(i, j)| in_window(i, j).is_some())
                .map(|(i, j)| local.at(i, j)),
        );
        if peak < min_peak {
            return None;
        }
        let floor = 0.25 * peak;
        let weights: Vec<f32> = (0..local.h)
            .flat_map(|j| (0..local.w).map(move |i| (i, j)))
            .map(|(i, j)| in_window(i, j).map_or(0.0, |_| (local.at(i, j) - floor).max(0.0)))
            .collect();
        let blob = if isolate {
            local.component(&weights, c, rx)
        } else {
            vec![true; weights.len()]
        };
        let (mut sw, mut sx, mut sy) = (0f32, 0f32, 0f32);
        for j in 0..local.h {
            for i in 0..local.w {
                let t = j * local.w + i;
                if !blob[t] {
                    continue;
                }
                let (x, y) = (
                    (local.x0 + i as isize) as f32,
                    2.0 * (local.r0 + j as isize) as f32,
                );
                let wgt = weights[t];
                sw += wgt;
                sx += wgt * x;
                sy += wgt * y;
            }
        }
        if sw <= 0.0 {
            return None;
        }
        let next = Vec2::new(sx / sw, sy / sw);
        let moved = next.distance(c);
        c = next;
        if moved < 0.05 {
            break;
        }
    }
    let local = LocalDiff::new(fields, c, rx, comp);
    if isolate {
        fit_isolated(&local, min_peak)
    } else {
        fit(&local, min_peak)
    }
}

/// The pupil's ellipse by moments of its soft coverage in a window: a pixel at or above
/// 3/4 of the local peak counts fully, one at or below 1/4 not at all, linearly between,
/// which recovers sub-pixel edges of a blurred disc.
pub fn fit(local: &LocalDiff, min_peak: f32) -> Option<Pupil> {
    fit_blob(local, min_peak, false)
}

/// [`fit`] on the blob nearest the window's centre alone (see [`mean_shift_isolated`]).
pub fn fit_isolated(local: &LocalDiff, min_peak: f32) -> Option<Pupil> {
    fit_blob(local, min_peak, true)
}

fn fit_blob(local: &LocalDiff, min_peak: f32, isolate: bool) -> Option<Pupil> {
    let peak = local.peak();
    if peak < min_peak {
        return None;
    }
    let lo = 0.25 * peak;
    let hi = 0.75 * peak;
    let coverage: Vec<f32> = local
        .data
        .iter()
        .map(|&v| ((v - lo) / (hi - lo)).clamp(0.0, 1.0))
        .collect();
    // The moments of the pupil's blob alone (see [`LocalDiff::component`]).
    let centre = Vec2::new(
        local.x0 as f32 + 0.5 * (local.w as f32 - 1.0),
        2.0 * (local.r0 as f32 + 0.5 * (local.h as f32 - 1.0)),
    );
    let blob = if isolate {
        local.component(&coverage, centre, 0.5 * local.w as f32)
    } else {
        vec![true; coverage.len()]
    };
    let mut m = Moments::default();
    let mut widest = 0f32;
    for j in 0..local.h {
        let mut row = 0f32;
        let y = 2.0 * (local.r0 + j as isize) as f64;
        for i in 0..local.w {
            let cov = if blob[j * local.w + i] {
                coverage[j * local.w + i]
            } else {
                0.0
            };
            if cov > 0.0 {
                m.add((local.x0 + i as isize) as f64, y, cov as f64);
                row += cov;
            }
        }
        widest = widest.max(row);
    }
    let ellipse = m.ellipse((1.0, 2.0))?;
    let area = 2.0 * m.w as f32;
    // A pupil is one filled blob; scattered edge residue spreads thin over the window.
    if area < 3.0 || area < 0.4 * std::f32::consts::PI * ellipse.major * ellipse.minor {
        return None;
    }
    Some(Pupil {
        center: ellipse.center,
        ellipse,
        area,
        peak,
        height: if widest > 0.0 { area / widest } else { 0.0 },
    })
}

/// Whether a pupil position is covered by glare: the dark field there is near white, so
/// the pupil's bright-dark difference cannot show (glasses reflecting the LEDs).
pub fn glare_at(fields: &Fields, c: Vec2, radius: f32) -> bool {
    let rx = radius.max(3.0) as isize;
    let (cx, cr) = (c.x.round() as isize, (c.y / 2.0).round() as isize);
    let mut bright = 0usize;
    let mut n = 0usize;
    for r in cr - rx / 2..=cr + rx / 2 {
        for x in cx - rx..=cx + rx {
            n += 1;
            if fields.dark_at(x, r) >= 235 {
                bright += 1;
            }
        }
    }
    bright * 4 >= n
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::pattern::{Pattern, render};

    fn fields_of(p: &Pattern, seed: u64) -> Fields {
        let f = render(p, seed);
        let mut fields = Fields::default();
        fields.split(&f).unwrap();
        fields
    }

    #[test]
    fn the_pair_is_found_over_texture_and_noise() {
        let p = Pattern::frontal(320.0, 240.0, 110.0);
        let fields = fields_of(&p, 1);
        let c = candidates(&fields, &PupilConfig::default());
        let [r, l] = best_pair(&c, &PupilConfig::default(), None).expect("a pair");
        assert!(
            r.ellipse.center.distance(p.pupils[0]) < 1.0,
            "{:?} vs {}",
            r.ellipse.center,
            p.pupils[0]
        );
        assert!(l.ellipse.center.distance(p.pupils[1]) < 1.0);
    }

    #[test]
    fn pairs_are_ranked_best_first_and_the_best_is_best_pair() {
        let blob = |x: f32, contrast: f32| Blob {
            ellipse: Ellipse {
                center: Vec2::new(x, 240.0),
                major: 4.0,
                minor: 4.0,
                angle: 0.0,
                sigma_y: 2.0,
            },
            area: 50.0,
            contrast,
            peak: contrast,
            dark: 1.0,
        };
        // Two strong pupils 110 px apart and a weak spot 110 px beyond the second.
        let c = [blob(260.0, 80.0), blob(480.0, 20.0), blob(370.0, 80.0)];
        let cfg = PupilConfig::default();
        let ranked = ranked_pairs(&c, &cfg, None);
        assert_eq!(ranked.len(), 3);
        assert_eq!(ranked[0][0].ellipse.center.x, 260.0, "right pupil first");
        assert_eq!(ranked[0][1].ellipse.center.x, 370.0);
        assert!(ranked[1..].iter().all(|[_, l]| l.ellipse.center.x == 480.0));
        assert_eq!(best_pair(&c, &cfg, None), Some(ranked[0]));
    }

    #[test]
    fn mean_shift_converges_with_subpixel_accuracy() {
        let mut p = Pattern::frontal(300.0, 250.0, 104.0);
        p.pupils[0] += Vec2::new(0.3, 0.6);
        let fields = fields_of(&p, 2);
        let got = mean_shift(
            &fields,
            p.pupils[0] + Vec2::new(4.0, -3.0),
            10.0,
            25.0,
            Vec2::ZERO,
        )
        .unwrap();
        assert!(
            got.center.distance(p.pupils[0]) < 0.4,
            "{} vs {}",
            got.center,
            p.pupils[0]
        );
        assert!(
            (got.ellipse.major - p.pupil_radius).abs() < 0.8,
            "{:?}",
            got.ellipse
        );
        assert!(got.ellipse.axis_ratio() > 0.8);
    }

    #[test]
    fn closing_lids_shrink_the_pupil_and_shut_ones_hide_it() {
        let mut p = Pattern::frontal(320.0, 240.0, 110.0);
        let open = mean_shift(&fields_of(&p, 3), p.pupils[1], 10.0, 25.0, Vec2::ZERO).unwrap();
        let min_peak = 0.5 * open.peak;
        p.eye_open = [1.0, 0.5];
        let half = mean_shift(&fields_of(&p, 3), p.pupils[1], 10.0, min_peak, Vec2::ZERO).unwrap();
        let ratio = half.height / open.height;
        assert!((ratio - 0.5).abs() < 0.08, "height ratio {ratio}");
        assert!(half.ellipse.axis_ratio() < open.ellipse.axis_ratio());
        p.eye_open = [1.0, 0.0];
        assert!(mean_shift(&fields_of(&p, 3), p.pupils[1], 10.0, min_peak, Vec2::ZERO).is_none());
    }

    #[test]
    fn no_pair_without_pupils_and_an_ordinary_camera_shows_none() {
        let mut p = Pattern::frontal(320.0, 240.0, 110.0);
        p.pupil_gain = 0.0;
        let fields = fields_of(&p, 4);
        let c = candidates(&fields, &PupilConfig::default());
        assert!(best_pair(&c, &PupilConfig::default(), None).is_none(), "{c:?}");
    }

    #[test]
    fn a_lens_reflection_beside_the_pupil_does_not_take_it() {
        // The on-axis ring reflected by a lens lights the bright field only, as a pupil
        // does: a disc 22 px above the pupil, reaching into the search window.
        let p = Pattern::frontal(320.0, 240.0, 116.0);
        let mut frame = render(&p, 7);
        let glare = p.pupils[0] - Vec2::new(-8.0, 22.0);
        for y in (0..frame.height).step_by(2) {
            for x in 0..frame.width {
                let d = Vec2::new(x as f32, y as f32).distance(glare);
                if d < 9.0 {
                    let v = &mut frame.data[y * frame.width + x];
                    *v = v.saturating_add(200);
                }
            }
        }
        let mut fields = Fields::default();
        fields.split(&frame).unwrap();
        for start in [p.pupils[0], p.pupils[0] + Vec2::new(2.0, -3.0)] {
            let got = mean_shift_isolated(&fields, start, 0.12 * 116.0, 25.0, Vec2::ZERO)
                .expect("the pupil is seen");
            assert!(
                got.center.distance(p.pupils[0]) < 0.5,
                "{} vs {}",
                got.center,
                p.pupils[0]
            );
            assert!(got.ellipse.axis_ratio() > 0.8, "{:?}", got.ellipse);
        }
        // The pupil is dark in the dark field, the reflection is not.
        let at = |c: Vec2| mean_shift_isolated(&fields, c, 0.12 * 116.0, 25.0, Vec2::ZERO).unwrap();
        let (pupil, glare) = (at(p.pupils[0]), at(glare));
        assert!(glare.center.distance(p.pupils[0]) > 15.0, "{glare:?}");
        let cfg = PupilConfig::default();
        assert!(dark_enough(&fields, &pupil, cfg.clear_dark_tracking, Vec2::ZERO));
        assert!(!dark_enough(&fields, &glare, cfg.min_dark_tracking, Vec2::ZERO));
        // Over the whole window, the reflection spoils the pupil.
        let whole = mean_shift(&fields, p.pupils[0], 0.12 * 116.0, 25.0, Vec2::ZERO);
        assert!(
            whole.is_none_or(|m| m.center.distance(p.pupils[0]) > 1.0),
            "{whole:?}"
        );
    }

    #[test]
    fn glare_is_recognised() {
        let mut p = Pattern::frontal(320.0, 240.0, 110.0);
        p.glare = Some((p.pupils[0], 9.0));
        let fields = fields_of(&p, 5);
        assert!(glare_at(&fields, p.pupils[0], 6.0));
        assert!(!glare_at(&fields, p.pupils[1], 6.0));
    }
}

#[cfg(test)]
mod motion_tests {
    use super::*;
    use crate::pattern::{Pattern, render};

    #[test]
    fn compensating_the_field_lag_removes_the_iris_edge_ghost() {
        let mut p = Pattern::frontal(320.0, 240.0, 110.0);
        let lag = Vec2::new(4.0, 0.0);
        p.even_lag = lag;
        let mut fields = Fields::default();
        fields.split(&render(&p, 1)).unwrap();
        let bright_at = p.pupils[0] - lag;
        let got = mean_shift(&fields, p.pupils[0], 13.0, 25.0, lag).unwrap();
        assert!(
            got.center.distance(bright_at) < 0.5,
            "{} vs {bright_at}",
            got.center
        );
        assert!(got.ellipse.axis_ratio() > 0.8, "{:?}", got.ellipse);
    }
}
