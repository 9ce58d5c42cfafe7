//! The parabolic eyelid model (paper, section 4.1, figure 7) and the eyeballs turned
//! by the gaze.
//!
//! Each eye's template is a pair of parabolas over the corner line,
//! `W_i = h_i · (1 − (V/L)²)`, `i = 1, 2` for the upper and lower lid, with `V` the
//! position along the corner line from the eye's centre and `L` half the eye's width
//! (so that the lids meet the corners at `V = ±L`; the paper calls `L` "the width of
//! the eye" without saying where `V` starts). `h_1`, `h_2` are the neutral opening
//! heights, measured as the paper says: from the centre to the up-most upper-lid and
//! under-most lower-lid vertex. The eye-open ratio `ρ` moves them: the lids meet at
//! `CLOSED_AT × h_2` below the centre when `ρ = 0` (the upper lid does most of the
//! closing, as in a real blink) and are at their neutral heights when `ρ = 1`:
//! `H_1(ρ) = −m + ρ (h_1 + m)`, `H_2(ρ) = m + ρ (h_2 − m)`, `m = CLOSED_AT · h_2`.
//! A lid vertex at `V` moves between its neutral place and the shut curve
//! `−m (1 − (V/L)²)` linearly in `ρ`, which for vertices on the parabolas is exactly
//! `W_i` with the heights `H_i(ρ)`, and for a real mesh's lids (never exactly on a
//! parabola) still opens to the neutral lid and shuts to one common line. The
//! heights are fitted to each lid's four vertices (least squares on the parabola's
//! shape), which is the paper's "distance between up-most vertex and central point"
//! whenever a vertex sits at `V = 0`. Each vertex also moves with the two corners,
//! blended along the eye, and keeps its distance from the eyeball's centre so that a
//! closing lid slides over the ball rather than through it.

use facecast_protocol::{Pose, rotation};
use glam::{Mat3, Vec2, Vec3};

/// Where the lids meet when shut, as a fraction of the lower lid's height below the
/// eye's centre.
pub const CLOSED_AT: f32 = 0.7;

/// The largest eye-open ratio the model follows (the codec carries up to 1.5).
pub const MAX_OPEN: f32 = 1.4;

/// The number of lid vertices per eye: 0 the outer corner, 1–4 the upper lid from
/// outer to inner, 5 the inner corner, 6–9 the lower lid from inner to outer.
pub const LID_VERTICES: usize = 10;

/// One eye's lid model, built once from the avatar's neutral lid vertices.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyelidModel {
    /// Neutral lid vertex positions.
    neutral: [Vec3; LID_VERTICES],
    /// Centre of the corner line.
    centre: Vec3,
    /// Unit vector from the outer to the inner corner, in the x–y plane.
    along: Vec2,
    /// Unit vector toward the upper lid (model `−y` side), in the x–y plane.
    up: Vec2,
    /// Half the corner-to-corner width.
    half_width: f32,
    /// Neutral upper and lower opening heights `h_1`, `h_2`.
    heights: [f32; 2],
    /// `V / L` of each lid vertex.
    v_over_l: [f32; LID_VERTICES],
    /// Eyeball centre, if the avatar has one.
    ball: Option<Vec3>,
}

/// Why a lid model could not be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EyelidError {
    /// The corners coincide or a position is not finite.
    #[error("the eye's corners coincide or a lid vertex is not finite")]
    Degenerate,
}

impl EyelidModel {
    /// A model from the ten neutral lid vertices (order of [`LID_VERTICES`]) and the
    /// eyeball's centre.
    ///
    /// # Errors
    /// [`EyelidError::Degenerate`] when the corners coincide or a position is not finite.
    pub fn new(lids: [Vec3; LID_VERTICES], ball: Option<Vec3>) -> Result<EyelidModel, EyelidError> {
        if !lids.iter().all(|v| v.is_finite()) || !ball.is_none_or(|b| b.is_finite()) {
            return Err(EyelidError::Degenerate);
        }
        let (outer, inner) = (lids[0], lids[5]);
        let d = (inner - outer).truncate();
        let width = d.length();
        if width.is_nan() || width <= 1e-6 {
            return Err(EyelidError::Degenerate);
        }
        let along = d / width;
        let perp = Vec2::new(-along.y, along.x);
        let up = if perp.y < 0.0 { perp } else { -perp };
        let centre = (outer + inner) / 2.0;
        let half_width = width / 2.0;
        let v_over_l = lids.map(|p| (p - centre).truncate().dot(along) / half_width);
        let rise = |k: usize| (lids[k] - centre).truncate().dot(up);
        let shape = |k: usize| (1.0 - v_over_l[k] * v_over_l[k]).max(0.0);
        let fit = |ks: std::ops::Range<usize>, sign: f32| {
            let num: f32 = ks.clone().map(|k| sign * rise(k) * shape(k)).sum();
            let den: f32 = ks.map(|k| shape(k) * shape(k)).sum();
            if den > 1e-9 { (num / den).max(0.0) } else { 0.0 }
        };
        let (h1, h2) = (fit(1..5, 1.0), fit(6..10, -1.0));
        Ok(EyelidModel {
            neutral: lids,
            centre,
            along,
            up,
            half_width,
            heights: [h1, h2],
            v_over_l,
            ball,
        })
    }

    /// The opening heights `(H_1, H_2)` at eye-open ratio `rho`: upper lid above the
    /// centre, lower lid below it (negative `H_1` is below the centre).
    pub fn heights(&self, rho: f32) -> (f32, f32) {
        let rho = if rho.is_finite() {
            rho.clamp(0.0, MAX_OPEN)
        } else {
            1.0
        };
        let [h1, h2] = self.heights;
        let meet = CLOSED_AT * h2;
        (-meet + rho * (h1 + meet), meet + rho * (h2 - meet))
    }

    /// The displacement of each lid vertex at eye-open ratio `rho`, with the outer and
    /// inner corners displaced by `outer` and `inner` (the adapted eye-corner APs).
    pub fn displacements(&self, rho: f32, outer: Vec3, inner: Vec3) -> [Vec3; LID_VERTICES] {
        let rho = if rho.is_finite() {
            rho.clamp(0.0, MAX_OPEN)
        } else {
            1.0
        };
        let meet = CLOSED_AT * self.heights[1];
        std::array::from_fn(|k| {
            let s = self.v_over_l[k];
            let shape = (1.0 - s * s).max(0.0);
            let p0 = self.neutral[k];
            let lift = match k {
                1..=4 | 6..=9 => (rho - 1.0) * ((p0 - self.centre).truncate().dot(self.up) + meet * shape),
                _ => 0.0,
            };
            let mut d = (self.up * lift).extend(0.0);
            if let Some(ball) = self.ball {
                // Keep the vertex's distance from the ball's centre: z on the front
                // side of the sphere through the neutral vertex.
                let r2 = (p0 - ball).length_squared();
                let planar = (p0 + d - ball).truncate().length_squared();
                let z = ball.z - (r2 - planar).max(0.0).sqrt();
                let z_neutral = ball.z - (r2 - (p0 - ball).truncate().length_squared()).max(0.0).sqrt();
                d.z += z - z_neutral;
            }
            let t = ((s + 1.0) / 2.0).clamp(0.0, 1.0);
            d + outer.lerp(inner, t)
        })
    }

    /// Half the corner-to-corner width, the paper's `L`.
    pub fn half_width(&self) -> f32 {
        self.half_width
    }

    /// The centre of the corner line and the unit vector along it, outer to inner.
    pub fn axis(&self) -> (Vec3, Vec2) {
        (self.centre, self.along)
    }
}

/// The rotation of an eyeball for a gaze `[yaw, pitch]` in degrees, relative to the
/// head, through the protocol's one pose function (the gaze has the pose's signs).
pub fn gaze_rotation(gaze_deg: [f32; 2]) -> Mat3 {
    let clean = |v: f32| if v.is_finite() { v.clamp(-60.0, 60.0) } else { 0.0 };
    rotation(Pose {
        roll_deg: 0.0,
        pitch_deg: clean(gaze_deg[1]),
        yaw_deg: clean(gaze_deg[0]),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A right eye 30 mm wide with lids on parabolas 5 mm up and 4 mm down, on a ball
    /// of radius 12 centred 11 mm behind the corner line.
    fn eye() -> ([Vec3; LID_VERTICES], Vec3) {
        let (l, h1, h2) = (15.0f32, 5.0f32, 4.0f32);
        let c = Vec3::new(-31.0, 0.0, 0.0);
        let at = |s: f32, h: f32| {
            let x = c.x + s * l;
            let y = -h * (1.0 - s * s);
            let zc = 11.0;
            let z = zc - (144.0 - (x - c.x).powi(2) * 0.1 - y * y).sqrt();
            Vec3::new(x, y, z)
        };
        let lids = [
            at(-1.0, 0.0),
            at(-0.6, h1),
            at(-0.2, h1),
            at(0.2, h1),
            at(0.6, h1),
            at(1.0, 0.0),
            at(0.6, -h2),
            at(0.2, -h2),
            at(-0.2, -h2),
            at(-0.6, -h2),
        ];
        (lids, c + Vec3::new(0.0, 0.0, 11.0))
    }

    #[test]
    fn open_as_calibrated_is_neutral_and_corners_carry_the_lids() {
        let (lids, ball) = eye();
        let m = EyelidModel::new(lids, Some(ball)).unwrap();
        for d in m.displacements(1.0, Vec3::ZERO, Vec3::ZERO) {
            assert!(d.length() < 1e-4, "{d}");
        }
        let shift = Vec3::new(0.5, -1.0, 0.0);
        for d in m.displacements(1.0, shift, shift) {
            assert!(d.abs_diff_eq(shift, 1e-5));
        }
    }

    #[test]
    fn shut_lids_meet_along_the_eye() {
        let (lids, ball) = eye();
        let m = EyelidModel::new(lids, Some(ball)).unwrap();
        let d = m.displacements(0.0, Vec3::ZERO, Vec3::ZERO);
        let moved: Vec<Vec3> = lids.iter().zip(d).map(|(p, d)| *p + d).collect();
        // Upper vertex k and lower vertex 10 − k share their V: they meet.
        for k in 1..5 {
            let (u, l) = (moved[k], moved[10 - k]);
            assert!((u.y - l.y).abs() < 1e-4, "pair {k}: {u} {l}");
            assert!((lids[k].y - moved[k].y).abs() > 1.0, "the upper lid came down");
        }
        // Half open is half way for the upper lid's middle.
        let (h1, _) = m.heights(0.5);
        assert!((h1 - (-0.7 * 4.0 + 0.5 * (5.0 + 0.7 * 4.0))).abs() < 1e-5);
        // The closing lid keeps to the ball.
        for k in 1..10 {
            if k == 5 {
                continue;
            }
            let r0 = lids[k].distance(ball);
            let r1 = moved[k].distance(ball);
            assert!((r0 - r1).abs() < 1e-3, "vertex {k}: {r0} → {r1}");
        }
    }

    #[test]
    fn degenerate_eyes_are_errors_and_gaze_turns_the_ball() {
        let (mut lids, _) = eye();
        lids[5] = lids[0];
        assert!(EyelidModel::new(lids, None).is_err());
        let r = gaze_rotation([20.0, 0.0]);
        assert!(
            (r * Vec3::new(0.0, 0.0, -1.0)).x > 0.3,
            "yaw > 0 looks to image right"
        );
        let r = gaze_rotation([0.0, 20.0]);
        assert!((r * Vec3::new(0.0, 0.0, -1.0)).y < -0.3, "pitch > 0 looks up");
        assert_eq!(gaze_rotation([f32::NAN, 0.0]), Mat3::IDENTITY);
    }
}
