//! A drawn test pattern, not a simulator: a textured grey image with a face-like layout
//! of dark shapes (brows, eyes, nostrils, lips) at known points and two bright discs in
//! the even rows only. The tracker's unit tests and benches use it so that the crate
//! never depends on the simulated camera (`facecast-sim`), whose truth it must not see.
//!
//! It is deliberately crude: what it checks is the mechanics (fields, blobs, jets,
//! filters, state machine) on exactly known positions, while accuracy on faces is
//! measured against the simulator in the sender's tests.

use facecast_protocol::{Calibration, GrayFrame, NUM_POINTS};
use glam::Vec2;

/// What to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct Pattern {
    /// Frame width.
    pub width: usize,
    /// Frame height.
    pub height: usize,
    /// The 22 feature points, frame pixels.
    pub points: [Vec2; NUM_POINTS],
    /// Pupil centres `[right, left]` (also points 10 and 11 when drawn by `frontal`).
    pub pupils: [Vec2; 2],
    /// Pupil radius, pixels.
    pub pupil_radius: f32,
    /// How much brighter the pupil is in the even field (0: an ordinary camera).
    pub pupil_gain: f32,
    /// Uncovered fraction of each pupil's height `[right, left]`.
    pub eye_open: [f32; 2],
    /// A saturated glare spot `(centre, radius)` in both fields.
    pub glare: Option<(Vec2, f32)>,
    /// Sensor noise, grey levels.
    pub noise_std: f32,
    /// Whether the face is drawn at all.
    pub face: bool,
    /// Seed of the skin and background texture (fixed to the image, not to the face).
    pub texture_seed: u64,
    /// How far the face moves between the even field and the odd one (1/60 s): the
    /// even rows show it `even_lag` pixels back, as an interlaced camera does.
    pub even_lag: Vec2,
}

impl Pattern {
    /// A frontal face whose pupils are centred on `(cx, cy)`, `ipd` pixels apart, on a
    /// 640×480 frame, laid out as the generic calibration.
    pub fn frontal(cx: f32, cy: f32, ipd: f32) -> Pattern {
        let g = Calibration::generic();
        let s = ipd / g.ipd;
        let mid = (Vec2::from_slice(&g.points[10][..2]) + Vec2::from_slice(&g.points[11][..2])) / 2.0;
        let points = std::array::from_fn(|i| {
            Vec2::new(cx, cy) + s * (Vec2::new(g.points[i][0], g.points[i][1]) - mid)
        });
        Pattern {
            width: 640,
            height: 480,
            points,
            pupils: [points[10], points[11]],
            pupil_radius: 0.055 * ipd,
            pupil_gain: 120.0,
            eye_open: [1.0, 1.0],
            glare: None,
            noise_std: 2.0,
            face: true,
            texture_seed: 7,
            even_lag: Vec2::ZERO,
        }
    }

    /// The same face moved by `d` pixels.
    pub fn shifted(mut self, d: Vec2) -> Pattern {
        for p in &mut self.points {
            *p += d;
        }
        for p in &mut self.pupils {
            *p += d;
        }
        self
    }

    /// The inter-pupil distance drawn.
    pub fn ipd(&self) -> f32 {
        self.pupils[0].distance(self.pupils[1])
    }
}

fn hash(seed: u64, x: i64, y: i64) -> f32 {
    let mut h = seed
        ^ (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    h ^= h >> 31;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 29;
    (h >> 40) as f32 / (1u64 << 24) as f32
}

fn value_noise(seed: u64, x: f32, y: f32, cell: f32) -> f32 {
    let (u, v) = (x / cell, y / cell);
    let (i, j) = (u.floor() as i64, v.floor() as i64);
    let (fu, fv) = (u - i as f32, v - j as f32);
    let (su, sv) = (fu * fu * (3.0 - 2.0 * fu), fv * fv * (3.0 - 2.0 * fv));
    let a = hash(seed, i, j) * (1.0 - su) + hash(seed, i + 1, j) * su;
    let b = hash(seed, i, j + 1) * (1.0 - su) + hash(seed, i + 1, j + 1) * su;
    a * (1.0 - sv) + b * sv - 0.5
}

fn seg_dist(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-6)).clamp(0.0, 1.0);
    p.distance(a + t * ab)
}

/// Blend `img` toward `grey` by a coverage function over a bounding box.
fn blend(img: &mut [f32], w: usize, h: usize, lo: Vec2, hi: Vec2, grey: f32, cov: impl Fn(Vec2) -> f32) {
    let x0 = lo.x.floor().max(0.0) as usize;
    let y0 = lo.y.floor().max(0.0) as usize;
    let x1 = (hi.x.ceil().max(0.0) as usize).min(w);
    let y1 = (hi.y.ceil().max(0.0) as usize).min(h);
    for y in y0..y1 {
        for x in x0..x1 {
            let c = cov(Vec2::new(x as f32, y as f32)).clamp(0.0, 1.0);
            if c > 0.0 {
                let v = &mut img[y * w + x];
                *v += (grey - *v) * c;
            }
        }
    }
}

fn polyline(img: &mut [f32], w: usize, h: usize, pts: &[Vec2], half: f32, grey: f32) {
    let lo = pts.iter().fold(Vec2::splat(f32::MAX), |a, &p| a.min(p)) - Vec2::splat(half + 2.0);
    let hi = pts.iter().fold(Vec2::splat(f32::MIN), |a, &p| a.max(p)) + Vec2::splat(half + 2.0);
    blend(img, w, h, lo, hi, grey, |p| {
        let d = pts
            .windows(2)
            .map(|s| seg_dist(p, s[0], s[1]))
            .fold(f32::MAX, f32::min);
        half + 0.5 - d
    });
}

/// Draw the pattern into an interlaced frame; `seed` drives the sensor noise.
pub fn render(p: &Pattern, seed: u64) -> GrayFrame {
    if p.even_lag == Vec2::ZERO {
        return render_still(p, seed);
    }
    let odd = render_still(p, seed);
    let mut back = p.clone().shifted(-p.even_lag);
    back.even_lag = Vec2::ZERO;
    let mut even = render_still(&back, seed);
    for y in (1..p.height).step_by(2) {
        even.data[y * p.width..(y + 1) * p.width].copy_from_slice(&odd.data[y * p.width..(y + 1) * p.width]);
    }
    even
}

fn render_still(p: &Pattern, seed: u64) -> GrayFrame {
    let (w, h) = (p.width, p.height);
    let mut img = vec![0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = (x as f32, y as f32);
            img[y * w + x] = 90.0
                + 40.0 * value_noise(p.texture_seed, fx, fy, 37.0)
                + 14.0 * value_noise(p.texture_seed + 1, fx, fy, 9.0)
                + if x > w * 3 / 4 { 25.0 } else { 0.0 };
        }
    }
    let pt = &p.points;
    let ipd = p.ipd().max(1.0);
    if p.face {
        let c = (pt[6] + pt[9]) / 2.0 + Vec2::new(0.0, 0.35 * ipd);
        let (ax, ay) = (0.95 * ipd, 1.35 * ipd);
        blend(
            &mut img,
            w,
            h,
            c - Vec2::new(ax, ay) - 2.0,
            c + Vec2::new(ax, ay) + 2.0,
            165.0,
            |q| {
                let d = ((q - c) / Vec2::new(ax, ay)).length();
                (1.0 - d) * ax
            },
        );
        // Skin texture drawn relative to the face, so it moves with the face.
        let origin = (pt[6] + pt[9]) / 2.0;
        let seed = p.texture_seed + 2;
        blend(
            &mut img,
            w,
            h,
            c - Vec2::new(ax, ay),
            c + Vec2::new(ax, ay),
            0.0,
            |q| {
                let r = q - origin;
                let d = ((q - c) / Vec2::new(ax, ay)).length();
                if d < 1.0 {
                    0.08 * (0.5 + value_noise(seed, r.x + 500.0, r.y + 500.0, 5.0))
                } else {
                    0.0
                }
            },
        );
        let lw = 0.035 * ipd;
        polyline(&mut img, w, h, &[pt[0], pt[1], pt[2]], lw, 70.0);
        polyline(&mut img, w, h, &[pt[3], pt[4], pt[5]], lw, 70.0);
        for (o, i, pu) in [(6, 7, 0), (9, 8, 1)] {
            let (a, b) = (pt[o], pt[i]);
            let mid = (a + b) / 2.0;
            let half = a.distance(b) / 2.0;
            let dir = (b - a) / (2.0 * half).max(1e-3);
            let tall = 0.42 * half;
            // Almond: |along|/half + |across|/tall < 1 with rounded sides.
            blend(
                &mut img,
                w,
                h,
                mid - Vec2::splat(half + 2.0),
                mid + Vec2::splat(half + 2.0),
                205.0,
                |q| {
                    let r = q - mid;
                    let u = r.dot(dir) / half;
                    let v = (r.x * -dir.y + r.y * dir.x) / tall;
                    (1.0 - (u * u + v.abs())) * tall
                },
            );
            let iris = 2.1 * p.pupil_radius;
            let e = p.pupils[pu];
            blend(&mut img, w, h, e - iris - 2.0, e + iris + 2.0, 80.0, |q| {
                iris + 0.5 - q.distance(e)
            });
            blend(&mut img, w, h, e - iris - 2.0, e + iris + 2.0, 35.0, |q| {
                p.pupil_radius + 0.5 - q.distance(e)
            });
        }
        for n in [pt[12], pt[13]] {
            let r = 0.045 * ipd;
            blend(&mut img, w, h, n - r - 2.0, n + r + 2.0, 55.0, |q| {
                r + 0.5 - q.distance(n)
            });
        }
        polyline(
            &mut img,
            w,
            h,
            &[pt[14], pt[15], pt[16], pt[17], pt[18]],
            0.03 * ipd,
            75.0,
        );
        polyline(
            &mut img,
            w,
            h,
            &[pt[14], pt[21], pt[20], pt[19], pt[18]],
            0.03 * ipd,
            85.0,
        );
    }
    // The optics' slight blur (a 3×3 binomial), before the lids and pupils which are
    // drawn with soft edges of their own.
    let src = img.clone();
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let at = |dx: usize, dy: usize| src[(y + dy - 1) * w + x + dx - 1];
            img[y * w + x] = (4.0 * at(1, 1)
                + 2.0 * (at(0, 1) + at(2, 1) + at(1, 0) + at(1, 2))
                + at(0, 0)
                + at(2, 0)
                + at(0, 2)
                + at(2, 2))
                / 16.0;
        }
    }
    // Lids: skin over the part of each pupil the eye-open ratio hides (both fields), and
    // the bright-pupil retro-reflection in the even rows over the visible part.
    let mut out = vec![0u8; w * h];
    let mut rng = seed.wrapping_mul(0x2545_F491_4F6C_DD1D) | 1;
    let mut gauss = move || {
        let mut u = [0f32; 2];
        for v in &mut u {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            *v = ((rng >> 11) as f32 + 1.0) / (1u64 << 53) as f32;
        }
        (-2.0 * u[0].ln()).sqrt() * (std::f32::consts::TAU * u[1]).cos()
    };
    for y in 0..h {
        for x in 0..w {
            let q = Vec2::new(x as f32, y as f32);
            let mut v = img[y * w + x];
            if p.face {
                for (e, &open) in p.pupils.iter().zip(&p.eye_open) {
                    let r = p.pupil_radius;
                    let d = q.distance(*e);
                    if d < 2.3 * r {
                        let lid = e.y + r + 0.5 - (2.0 * r + 1.0) * open.clamp(0.0, 1.0);
                        let covered = (lid - q.y + 0.5).clamp(0.0, 1.0);
                        if covered > 0.0 && d < r + 1.0 {
                            v += (150.0 - v) * covered;
                        }
                        if y % 2 == 0 {
                            let inside = (r + 0.5 - d).clamp(0.0, 1.0) * (1.0 - covered);
                            v += p.pupil_gain * inside;
                        }
                    }
                }
            }
            if let Some((g, r)) = p.glare {
                v += (300.0 - v) * (r + 0.5 - q.distance(g)).clamp(0.0, 1.0);
            }
            v += p.noise_std * gauss();
            out[y * w + x] = v.round().clamp(0.0, 255.0) as u8;
        }
    }
    GrayFrame::from_data(w, h, out, 0).expect("sizes match by construction")
}
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_even_field_lags_the_odd_one() {
        let mut p = Pattern::frontal(320.0, 210.0, 108.0);
        p.even_lag = Vec2::new(2.0, 0.0);
        let f = render(&p, 1);
        let c = p.pupils[0];
        let row = |y: usize| &f.data[y * 640..(y + 1) * 640];
        // Bright pupil pixels of the even row through the centre, centred 2 px back.
        let bright: Vec<usize> = (0..640)
            .filter(|&x| row(c.y as usize)[x] > 130 && (x as f32 - c.x).abs() < 10.0)
            .collect();
        let mid = (bright[0] + bright[bright.len() - 1]) as f32 / 2.0;
        assert!((mid - (c.x - 2.0)).abs() <= 0.5, "{mid} vs {}", c.x - 2.0);
        // The odd row's dark pupil is centred on the point itself.
        let dark: Vec<usize> = (0..640)
            .filter(|&x| row(c.y as usize + 1)[x] < 50 && (x as f32 - c.x).abs() < 10.0)
            .collect();
        let mid = (dark[0] + dark[dark.len() - 1]) as f32 / 2.0;
        assert!((mid - c.x).abs() <= 0.5, "{mid} vs {}", c.x);
    }
}
