//! The expression rig: six blend channels (jaw open, smile, lip stretch, pucker, brow
//! raise, brow frown), lids that close by turning about the eyeball centre, and
//! eyeballs that turn with the gaze.
//!
//! The blend channels are sparse displacement fields built once per head from its
//! feature vertices and lip/lid sides, so they work for any annotated mesh (a loaded OBJ
//! too). Lids need the generator's lid rows and are present only on generated heads.
//! Every rotation goes through [`facecast_protocol::pose::rotation`], the system's one
//! pose convention.

use std::ops::Range;

use facecast_protocol::points::PointId;
use facecast_protocol::pose::{Pose, rotation};
use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::generate::LidBlock;
use crate::head::Head;
use crate::mathx::smoothstep;
use crate::region::{Half, Region};

/// The rig's inputs. Every channel is 0 at neutral; the rig at
/// [`Expression::NEUTRAL`] returns exactly the neutral positions.
///
/// Blend channels are clamped to `[0, 1]`, gaze to ±45°; non-finite values count as 0.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Expression {
    /// Jaw opening, 1 ≈ 25 mm between the lips (a 16° jaw rotation).
    pub jaw_open: f32,
    /// Smile: mouth corners up and out, cheeks raised.
    pub smile: f32,
    /// Lip stretch: mouth corners pulled sideways.
    pub lip_stretch: f32,
    /// Pucker: lips pushed forward and together.
    pub pucker: f32,
    /// Both brows raised (≈ 7 mm at 1).
    pub brow_raise: f32,
    /// Frown: inner brows lowered and drawn together.
    pub brow_frown: f32,
    /// Blink per eye `[right, left]`: 0 open … 1 shut.
    pub blink: [f32; 2],
    /// Gaze per eye `[right, left]` as `[yaw, pitch]` degrees relative to the head, with
    /// the head pose's signs: yaw > 0 looks toward image right, pitch > 0 looks up.
    pub gaze_deg: [[f32; 2]; 2],
}

impl Expression {
    /// The neutral face: every channel 0.
    pub const NEUTRAL: Expression = Expression {
        jaw_open: 0.0,
        smile: 0.0,
        lip_stretch: 0.0,
        pucker: 0.0,
        brow_raise: 0.0,
        brow_frown: 0.0,
        blink: [0.0; 2],
        gaze_deg: [[0.0; 2]; 2],
    };

    /// Linear interpolation between two expressions, every channel and gaze angle
    /// (`t = 0` gives `self`, `t = 1` gives `other`), for keyframed performances.
    pub fn lerp(&self, other: &Expression, t: f32) -> Expression {
        let l = |a: f32, b: f32| a + (b - a) * t;
        let l2 = |a: [f32; 2], b: [f32; 2]| [l(a[0], b[0]), l(a[1], b[1])];
        Expression {
            jaw_open: l(self.jaw_open, other.jaw_open),
            smile: l(self.smile, other.smile),
            lip_stretch: l(self.lip_stretch, other.lip_stretch),
            pucker: l(self.pucker, other.pucker),
            brow_raise: l(self.brow_raise, other.brow_raise),
            brow_frown: l(self.brow_frown, other.brow_frown),
            blink: l2(self.blink, other.blink),
            gaze_deg: [
                l2(self.gaze_deg[0], other.gaze_deg[0]),
                l2(self.gaze_deg[1], other.gaze_deg[1]),
            ],
        }
    }

    fn weights(&self) -> [f32; 6] {
        [
            self.jaw_open,
            self.smile,
            self.lip_stretch,
            self.pucker,
            self.brow_raise,
            self.brow_frown,
        ]
        .map(unit)
    }
}

fn unit(w: f32) -> f32 {
    if w.is_finite() { w.clamp(0.0, 1.0) } else { 0.0 }
}

fn angle(a: f32) -> f32 {
    if a.is_finite() { a.clamp(-45.0, 45.0) } else { 0.0 }
}

/// A lid vertex that follows its column's lid edge when the eye closes (generator data).
#[derive(Clone, Copy, Debug)]
pub(crate) struct LidEntry {
    pub eye: usize,
    pub vertex: u32,
    pub upper_edge: u32,
    pub lower_edge: u32,
    pub share: f32,
    pub upper: bool,
}

#[derive(Clone, Debug, Default)]
struct Channel {
    vertices: Vec<u32>,
    deltas: Vec<Vec3>,
}

#[derive(Clone, Copy, Debug)]
struct LidMove {
    vertex: u32,
    pitch_full_deg: f32,
    /// Share of the gaze pitch this vertex follows (upper lid 0.6, lower 0.25, times
    /// its share of the edge's motion).
    follow: f32,
}

/// The precomputed rig of one head.
#[derive(Clone, Debug, Default)]
pub(crate) struct Rig {
    channels: [Channel; 6],
    lids: [Vec<LidMove>; 2],
    eye_centers: [Vec3; 2],
    eyes: Vec<(Range<u32>, Vec3)>,
}

/// Angle (radians) of `p` about the horizontal axis through `c`, 0 straight ahead
/// (−z), positive downward.
fn lid_angle(p: Vec3, c: Vec3) -> f32 {
    (p.y - c.y).atan2(-(p.z - c.z))
}

impl Rig {
    /// Build the rig of `head` from its neutral positions and annotations.
    pub(crate) fn build(head: &Head, lid_block: &LidBlock) -> Rig {
        let pos = &head.positions;
        let f = |id: PointId| pos[head.feature_vertex(id) as usize];
        let ipd = head.ipd();
        let s = if ipd > 1.0 { ipd / 63.0 } else { 1.0 };
        let (c_r, c_l) = (f(PointId::MouthRightCorner), f(PointId::MouthLeftCorner));
        let m = (c_r + c_l + f(PointId::UpperLipCenter) + f(PointId::LowerLipCenter)) / 4.0;
        let mh = (0.5 * (c_l - c_r).length()).max(5.0 * s);
        let st_y = 0.5 * (c_r.y + c_l.y);
        let eye_y = 0.0;
        let chin_y = m.y + 0.72 * (m.y - eye_y);
        let pivot = Vec3::new(m.x, eye_y + 0.33 * (m.y - eye_y), m.z + 80.0 * s);
        let jaw_rot = rotation(Pose {
            pitch_deg: -16.0,
            ..Pose::FRONTAL
        });
        let brow_y = [
            PointId::RightBrowOuter,
            PointId::RightBrowMiddle,
            PointId::RightBrowInner,
            PointId::LeftBrowInner,
            PointId::LeftBrowMiddle,
            PointId::LeftBrowOuter,
        ]
        .iter()
        .map(|&p| f(p).y)
        .sum::<f32>()
            / 6.0;
        let bline = -brow_y;
        let g = |d: Vec3, sigma: f32| (-d.length_squared() / (2.0 * sigma * sigma)).exp();

        let mut dense: [Vec<Vec3>; 6] = std::array::from_fn(|_| vec![Vec3::ZERO; pos.len()]);
        for (v, &p) in pos.iter().enumerate() {
            let region = head.regions[v];
            if matches!(region, Region::Eyeball(_)) {
                continue;
            }
            let lower_lip = head.lip_halves[v] == Half::Lower;
            let upper_lid = head.lid_halves[v] == Half::Upper;
            // Jaw: the lower face turns about the jaw joints; the mouth corners (upper side
            // by convention) and the skin round them go a third of the way.
            let corner_w = if region == Region::MouthInside {
                0.0
            } else {
                [c_r, c_l]
                    .map(|c| 0.3 * g(p - c, 0.35 * mh))
                    .into_iter()
                    .fold(0.0f32, f32::max)
            };
            let w = if !lower_lip {
                corner_w
            } else if region == Region::MouthInside {
                smoothstep(st_y - 2.0 * s, st_y + 10.0 * s, p.y)
            } else {
                let ax = (p.x - m.x).abs();
                let vy = smoothstep(st_y + 0.15 * mh, st_y + 1.3 * mh, p.y);
                let taper = (1.0 - (ax / (1.05 * mh)).powi(2)).max(0.0).sqrt();
                let w = (taper + (1.0 - taper) * vy)
                    * (1.0 - smoothstep(2.0 * mh, 2.6 * mh, ax))
                    * (1.0 - smoothstep(pivot.z - 45.0 * s, pivot.z - 5.0 * s, p.z))
                    * (1.0 - smoothstep(chin_y + 10.0 * s, chin_y + 40.0 * s, p.y));
                w.max(corner_w)
            };
            if w > 0.0 {
                dense[0][v] = (jaw_rot * (p - pivot) + pivot - p) * w;
            }
            let front = 1.0 - smoothstep(m.z + 25.0 * s, m.z + 55.0 * s, p.z);
            // Smile and stretch about the mouth corners; smile also lifts the cheeks.
            for c in [c_r, c_l] {
                let sg = (c.x - m.x).signum();
                let gc = g(p - c, 0.5 * mh) * front;
                dense[1][v] += gc * Vec3::new(sg * 0.12 * mh, -0.18 * mh, 0.06 * mh);
                dense[2][v] += gc * Vec3::new(sg * 0.25 * mh, 0.03 * mh, 0.05 * mh);
                let cheek = Vec3::new(m.x + sg * 0.55 * ipd, 0.45 * m.y, p.z);
                let gk = if upper_lid {
                    0.0
                } else {
                    g(p - cheek, 0.35 * ipd) * front
                };
                dense[1][v] += gk * Vec3::new(0.0, -2.5 * s, -s);
            }
            // Pucker: lips forward and together.
            let gm = g(p - m, 0.8 * mh) * front;
            dense[3][v] = gm * Vec3::new(-0.35 * (p.x - m.x), -0.05 * (p.y - m.y), -0.32 * mh);
            if upper_lid {
                // Brow raise: brows and forehead up, fading above and at the lid edge.
                let hgt = eye_y - p.y;
                let w = smoothstep(0.14 * ipd, bline, hgt)
                    * (1.0 - 0.6 * smoothstep(bline + 10.0 * s, bline + 60.0 * s, hgt))
                    * (1.0 - smoothstep(1.0 * ipd, 1.3 * ipd, p.x.abs()))
                    * front;
                dense[4][v] = w * Vec3::new(0.0, -7.0 * s, -0.5 * s);
                // Frown: inner brows down and together.
                for b in [f(PointId::RightBrowInner), f(PointId::LeftBrowInner)] {
                    let sg = b.x.signum();
                    dense[5][v] += g(p - b, 12.0 * s) * Vec3::new(-sg * 3.5 * s, 3.5 * s, -0.8 * s);
                }
                let glabella = Vec3::new(0.0, brow_y, f(PointId::RightBrowInner).z);
                dense[5][v] += g(p - glabella, 10.0 * s) * Vec3::new(0.0, 1.5 * s, 0.0);
            }
        }
        let channels = dense.map(|d| {
            let mut ch = Channel::default();
            for (v, delta) in d.into_iter().enumerate() {
                if delta.length_squared() > 1e-8 {
                    ch.vertices.push(v as u32);
                    ch.deltas.push(delta);
                }
            }
            ch
        });

        let eye_centers = if head.eyeballs.len() == 2 {
            [head.eyeballs[0].center, head.eyeballs[1].center]
        } else {
            [Vec3::ZERO; 2]
        };
        let mut lids: [Vec<LidMove>; 2] = [Vec::new(), Vec::new()];
        for e in &lid_block.entries {
            let c = eye_centers[e.eye];
            let (u, l) = (pos[e.upper_edge as usize], pos[e.lower_edge as usize]);
            let meet = u.y + 0.78 * (l.y - u.y);
            // Both edges go to the same line, so a shut eye covers the pupil entirely.
            let edge = if e.upper { u } else { l };
            let target = meet;
            let rho = ((edge.y - c.y).powi(2) + (edge.z - c.z).powi(2)).sqrt();
            let psi_t = ((target - c.y) / rho).clamp(-1.0, 1.0).asin();
            let delta = psi_t - lid_angle(edge, c);
            lids[e.eye].push(LidMove {
                vertex: e.vertex,
                pitch_full_deg: -(delta * e.share).to_degrees(),
                follow: if e.upper { 0.6 } else { 0.25 } * e.share,
            });
        }
        let eyes = head
            .eyeballs
            .iter()
            .map(|e| (e.vertices.clone(), e.center))
            .collect();
        Rig {
            channels,
            lids,
            eye_centers,
            eyes,
        }
    }
}

/// Openings narrower than this (floating-point residue of lids that meet) count as shut.
const OPEN_TOLERANCE_MM: f32 = 1e-4;

impl Head {
    /// Deform the neutral head by an expression into `out` (one position per vertex),
    /// without allocating.
    ///
    /// Blend channels add their weighted displacements; then each lid turns about its
    /// eyeball's centre by its blink (the upper lid comes down about 80% of the way, the
    /// lower lid up the rest, so the edges meet over the pupil) and follows the eye's
    /// vertical gaze (upper lid 60%, lower 25% of the pitch, fading as the lid shuts), as
    /// real lids do; then each eyeball turns about its centre by its gaze. Channels at exactly zero are skipped, so the
    /// neutral expression writes the neutral positions bit for bit. A loaded OBJ head has
    /// the blend channels only (no lids or eyeballs to turn).
    ///
    /// # Panics
    /// If `out.len() != self.vertex_count()`.
    pub fn deform(&self, expression: &Expression, out: &mut [Vec3]) {
        assert_eq!(
            out.len(),
            self.positions.len(),
            "output buffer must hold one position per vertex"
        );
        out.copy_from_slice(&self.positions);
        let rig = &self.rig;
        for (ch, w) in rig.channels.iter().zip(expression.weights()) {
            if w == 0.0 {
                continue;
            }
            for (&v, &d) in ch.vertices.iter().zip(&ch.deltas) {
                out[v as usize] += d * w;
            }
        }
        for eye in 0..2 {
            let b = unit(expression.blink[eye]);
            let gaze_pitch = angle(expression.gaze_deg[eye][1]);
            if b == 0.0 && gaze_pitch == 0.0 {
                continue;
            }
            let c = rig.eye_centers[eye];
            for m in &rig.lids[eye] {
                // The lids follow the eye's vertical gaze, less so as they close.
                let r = rotation(Pose {
                    pitch_deg: m.pitch_full_deg * b + m.follow * gaze_pitch * (1.0 - b),
                    ..Pose::FRONTAL
                });
                let p = &mut out[m.vertex as usize];
                *p = c + r * (*p - c);
            }
        }
        for (eye, (range, c)) in rig.eyes.iter().enumerate() {
            let [yaw, pitch] = expression.gaze_deg[eye].map(angle);
            if yaw == 0.0 && pitch == 0.0 {
                continue;
            }
            let r = rotation(Pose {
                roll_deg: 0.0,
                pitch_deg: pitch,
                yaw_deg: yaw,
            });
            for p in &mut out[range.start as usize..range.end as usize] {
                *p = *c + r * (*p - *c);
            }
        }
    }

    /// [`Head::deform`] into a new vector (allocates; for tools and tests).
    pub fn deformed(&self, expression: &Expression) -> Vec<Vec3> {
        let mut out = vec![Vec3::ZERO; self.vertex_count()];
        self.deform(expression, &mut out);
        out
    }

    /// Per eye `[right, left]`, the fraction of the pupil's height that the lids leave
    /// uncovered in `positions` (front view, the model's `x`–`y` plane), 0..1.
    ///
    /// Along the vertical line through the pupil centre, the opening between the upper
    /// and lower lid polylines ([`crate::EyeLids::upper_line`], `lower_line`) is
    /// intersected with the pupil's vertical extent (its rim vertices). `None` if the head
    /// has no lids or eyeballs.
    ///
    /// # Panics
    /// If `positions` is shorter than the vertex count.
    pub fn eye_open_fraction(&self, positions: &[Vec3]) -> Option<[f32; 2]> {
        let lids = self.lids.as_ref()?;
        if self.eyeballs.len() != 2 {
            return None;
        }
        let mut out = [0.0; 2];
        for (k, eye) in self.eyeballs.iter().enumerate() {
            let px = positions[eye.pupil_vertex as usize].x;
            let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
            for &v in &eye.pupil_rim {
                let y = positions[v as usize].y;
                lo = lo.min(y);
                hi = hi.max(y);
            }
            let at = |line: [u32; 6]| -> Option<f32> {
                line.windows(2).find_map(|w| {
                    let (a, b) = (positions[w[0] as usize], positions[w[1] as usize]);
                    let (x0, x1) = (a.x.min(b.x), a.x.max(b.x));
                    (px >= x0 && px <= x1 && x1 > x0).then(|| a.y + (b.y - a.y) * (px - a.x) / (b.x - a.x))
                })
            };
            let l = &lids[k];
            out[k] = match (at(l.upper_line()), at(l.lower_line())) {
                (Some(top), Some(bottom)) if hi > lo => {
                    ((bottom.min(hi) - top.max(lo) - OPEN_TOLERANCE_MM).max(0.0) / (hi - lo)).min(1.0)
                }
                _ => 0.0,
            };
        }
        Some(out)
    }

    /// Per eye, the eye-open ratio of BRIEF.md in `positions`: the uncovered fraction of
    /// the pupil's height relative to the neutral head's (1.0 open as at calibration,
    /// 0.0 shut). This is the simulator's eye-open truth (issue 3, item 4).
    pub fn eye_open(&self, positions: &[Vec3]) -> Option<[f32; 2]> {
        let f = self.eye_open_fraction(positions)?;
        Some([0, 1].map(|k| {
            let n = self.neutral_eye_open[k];
            if n > 0.0 { f[k] / n } else { 0.0 }
        }))
    }
}
