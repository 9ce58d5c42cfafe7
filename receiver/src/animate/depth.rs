//! The depth an expression moves each feature point, which the image cannot show
//! (issue 5, item 1; the paper's `z_p`, equations 15–17).
//!
//! Equation 17 takes an image point back to the front view at its *neutral* depth:
//! whatever the expression did along the camera's axis is lost, and the smallest 3D
//! motion consistent with the image, `Rᵀ · (Δq, 0)`, is taken instead. Frontally that
//! costs nothing in the front view. Under a turn or a nod it does: a jaw opening moves
//! the lower lip about as far back as down (30 % of the IPD down and 27 % back at full
//! opening, the rig's 16° jaw rotation), so at 10° of pitch the camera-plane reading
//! puts the lip 5 % of the IPD too high; a pucker pushes the lips 11 % forward, which a
//! 20° yaw turns into 4 % sideways. On `default` with the simulator's true 2D points
//! the lower lip's points were 2.5–3 % of the IPD off while the mouth corners were
//! under 1 % (a temporary per-point print in `eval::ap_error`, 14 Dec; what anyone can
//! rerun is the sum: `tests/fidelity_sim.rs`'s mouth, 0.41 → 0.31 % with the pinhole).
//!
//! The depth can be read from what the image *does* show, because expressions move the
//! points together: a jaw opening also drops the mouth corners, a pucker draws them in.
//! [`ExpressionDepth`] holds the motion of each of the face model's expression
//! channels (jaw, smile, lip stretch, pucker, brow raise, frown) at every feature point
//! in 3D, as the built-in subjects' rigs move them (`facecast_face`). For each frame the
//! channels are fitted, by ridge least squares, to the points' camera-plane motions;
//! each point's depth change is the fitted channels' motion along the camera axis.
//! MP → AP then takes the point back along its pixel's ray to that depth: the image
//! position stays exactly what the tracker measured, only the depth the image lost is
//! filled in. Motion the channels do not describe still reaches the avatar in the
//! camera plane, as before.
//!
//! The channels are a generic human motion prior, like the generic depth pattern the
//! paper falls back on: a jaw rotates about its joint, lips protrude forward. On the
//! simulator they are also the truth's own model (its subjects are other heads of the
//! same face model), so the true-point figures of `facecast eval` are the best case;
//! the tracked figures are limited by the tracker.

use std::sync::OnceLock;

use facecast_face::{Expression, Head};
use facecast_protocol::NUM_POINTS;
use glam::{Mat3, Vec3};

/// The expression channels that move the feature points (blink and gaze move only the
/// lids and eyes, which the 22 points do not include but for the pupils, whose motion
/// is gaze, not depth).
const CHANNELS: usize = 6;

/// The ridge of the fit: noise over prior spread, in inter-pupil distances per unit of
/// a channel. A tracked point carries about 1 % of the IPD of noise and a channel is
/// mostly near rest, about 0.1 of its full range; their ratio, 0.1, keeps a resting
/// face's noise from fitting a phantom expression while a real one (0.3–1 of a channel)
/// is barely shrunk. With this constant patched (14 Dec, not a flag), `facecast eval`
/// gave the tracked moved points 3.04×, 3.06×, 3.06×, 3.03× the neutral avatar at 0.05,
/// 0.1, 0.2, 0.4: the choice is not a sharp one.
pub const RIDGE: f32 = 0.1;

/// The channel amplitude at which the rig is linearised: the chord to half of each
/// channel's range, the middle of what the performances use.
const LINEARISE_AT: f32 = 0.5;

/// Each expression channel's motion of the 22 feature points, model frame, in
/// inter-pupil distances per unit of the channel.
#[derive(Clone, Debug, PartialEq)]
pub struct ExpressionDepth {
    basis: [[Vec3; NUM_POINTS]; CHANNELS],
}

fn unit_channel(k: usize, v: f32) -> Expression {
    let mut e = Expression::NEUTRAL;
    match k {
        0 => e.jaw_open = v,
        1 => e.smile = v,
        2 => e.lip_stretch = v,
        3 => e.pucker = v,
        4 => e.brow_raise = v,
        _ => e.brow_frown = v,
    }
    e
}

impl ExpressionDepth {
    /// The mean channel motions of `heads`' rigs, each head in its own inter-pupil
    /// distances.
    ///
    /// # Panics
    /// If `heads` is empty (a programming error, not input).
    pub fn of_heads(heads: &[Head]) -> ExpressionDepth {
        assert!(!heads.is_empty(), "ExpressionDepth needs at least one head");
        let mut basis = [[Vec3::ZERO; NUM_POINTS]; CHANNELS];
        let per = 1.0 / (LINEARISE_AT * heads.len() as f32);
        for head in heads {
            let ipd = head.ipd();
            let neutral = head.feature_positions(head.positions());
            for (k, col) in basis.iter_mut().enumerate() {
                let moved = head.feature_positions(&head.deformed(&unit_channel(k, LINEARISE_AT)));
                for i in 0..NUM_POINTS {
                    col[i] += (moved[i] - neutral[i]) * (per / ipd);
                }
            }
        }
        ExpressionDepth { basis }
    }

    /// The built-in subjects' mean (the "male" and "female" presets), built once.
    pub fn generic() -> &'static ExpressionDepth {
        static GENERIC: OnceLock<ExpressionDepth> = OnceLock::new();
        GENERIC.get_or_init(|| ExpressionDepth::of_heads(&[Head::male(), Head::female()]))
    }

    /// The camera-frame depth change of each point: the channels fitted (ridge
    /// [`RIDGE`]) to `motion`, each valid point's camera-frame motion of which only x
    /// and y are used, under the rotation `r` (model to camera frame). `ipd` is the
    /// inter-pupil distance in the units of `motion`, which the result is in too.
    /// Points not `valid` take no part in the fit but get their depth from it.
    pub fn depths(
        &self,
        motion: &[Vec3; NUM_POINTS],
        valid: &[bool; NUM_POINTS],
        r: Mat3,
        ipd: f32,
    ) -> [f32; NUM_POINTS] {
        // Each channel's camera-frame motion, in the units of `motion`.
        let cols: [[Vec3; NUM_POINTS]; CHANNELS] =
            std::array::from_fn(|k| std::array::from_fn(|i| r * self.basis[k][i] * ipd));
        // Normal equations of min Σ |xy(cols · c) − xy(motion)|² + (RIDGE · ipd)² |c|².
        let mut a = [[0.0f64; CHANNELS]; CHANNELS];
        let mut y = [0.0f64; CHANNELS];
        for i in (0..NUM_POINTS).filter(|&i| valid[i] && motion[i].is_finite()) {
            for k in 0..CHANNELS {
                let ck = cols[k][i];
                y[k] += f64::from(ck.x * motion[i].x + ck.y * motion[i].y);
                for l in 0..CHANNELS {
                    let cl = cols[l][i];
                    a[k][l] += f64::from(ck.x * cl.x + ck.y * cl.y);
                }
            }
        }
        let ridge = f64::from(RIDGE * ipd).powi(2);
        for (k, row) in a.iter_mut().enumerate() {
            row[k] += ridge;
        }
        let Some(c) = solve(a, y) else {
            return [0.0; NUM_POINTS];
        };
        std::array::from_fn(|i| (0..CHANNELS).map(|k| cols[k][i].z * c[k] as f32).sum())
    }
}

/// Gaussian elimination with partial pivoting; `None` when singular or not finite
/// (the ridge makes the system positive definite for any finite input).
fn solve(mut a: [[f64; CHANNELS]; CHANNELS], mut y: [f64; CHANNELS]) -> Option<[f64; CHANNELS]> {
    for col in 0..CHANNELS {
        let piv = (col..CHANNELS).max_by(|&p, &q| a[p][col].abs().total_cmp(&a[q][col].abs()))?;
        a.swap(col, piv);
        y.swap(col, piv);
        let d = a[col][col];
        if !(d.abs() > 1e-12) {
            return None;
        }
        for row in col + 1..CHANNELS {
            let f = a[row][col] / d;
            for k in col..CHANNELS {
                a[row][k] -= f * a[col][k];
            }
            y[row] -= f * y[col];
        }
    }
    let mut x = [0.0; CHANNELS];
    for row in (0..CHANNELS).rev() {
        let s: f64 = (row + 1..CHANNELS).map(|k| a[row][k] * x[k]).sum();
        x[row] = (y[row] - s) / a[row][row];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use facecast_protocol::{Calibration, Pose, rotation};

    /// A head the basis was not built from, its expression seen under `pose`: the
    /// front-view error of the lower lip's centre with and without the fitted depth.
    fn lip_errors(expression: Expression, pose: Pose) -> (f32, f32) {
        let head = Head::random(7);
        let calib = Calibration::new(1, head.feature_layout());
        let neutral = head.feature_positions(head.positions());
        let front = head.feature_positions(&head.deformed(&expression));
        let r = rotation(pose);
        let truth: [Vec3; NUM_POINTS] = std::array::from_fn(|i| front[i] - neutral[i]);
        // The camera sees the motion's x and y in the camera frame, no depth.
        let seen: [Vec3; NUM_POINTS] = std::array::from_fn(|i| {
            let d = r * truth[i];
            Vec3::new(d.x, d.y, 0.0)
        });
        let dz = ExpressionDepth::generic().depths(&seen, &[true; NUM_POINTS], r, calib.ipd);
        let i = 20;
        let plane = r.transpose() * seen[i];
        let fitted = r.transpose() * (seen[i] + Vec3::Z * dz[i]);
        let err = |v: Vec3| (v - truth[i]).truncate().length() / calib.ipd;
        (err(plane), err(fitted))
    }

    #[test]
    fn a_jaw_opening_under_a_nod_gets_its_depth_back() {
        let jaw = Expression {
            jaw_open: 0.8,
            ..Expression::NEUTRAL
        };
        for pitch in [-20.0, -10.0, 10.0, 20.0] {
            let pose = Pose {
                pitch_deg: pitch,
                yaw_deg: 10.0,
                ..Pose::FRONTAL
            };
            let (plane, fitted) = lip_errors(jaw, pose);
            // The camera-plane reading loses sin(pitch) of the lip's 20 % of the IPD
            // backward motion; the fit recovers most of it.
            assert!(plane > 0.02, "pitch {pitch}: camera plane {plane}");
            assert!(
                fitted < plane / 4.0,
                "pitch {pitch}: {fitted} vs camera plane {plane}"
            );
        }
    }

    #[test]
    fn a_pucker_under_a_turn_gets_its_depth_back() {
        let pucker = Expression {
            pucker: 1.0,
            ..Expression::NEUTRAL
        };
        let pose = Pose {
            yaw_deg: 25.0,
            ..Pose::FRONTAL
        };
        let (plane, fitted) = lip_errors(pucker, pose);
        assert!(plane > 0.03, "camera plane {plane}");
        assert!(fitted < plane / 3.0, "{fitted} vs camera plane {plane}");
    }

    #[test]
    fn no_motion_gives_no_depth_and_noise_little() {
        let r = rotation(Pose {
            roll_deg: 5.0,
            pitch_deg: 15.0,
            yaw_deg: -20.0,
        });
        let still =
            ExpressionDepth::generic().depths(&[Vec3::ZERO; NUM_POINTS], &[true; NUM_POINTS], r, 63.0);
        assert!(still.iter().all(|&z| z == 0.0), "{still:?}");
        // A pixel's worth of noise (1 % of the IPD) on every point fits no expression
        // that moves a point in depth by more than about that.
        let mut s = 12345u32;
        let mut noise = || {
            s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (s >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0
        };
        let motion: [Vec3; NUM_POINTS] = std::array::from_fn(|_| Vec3::new(noise(), noise(), 0.0) * 0.63);
        let dz = ExpressionDepth::generic().depths(&motion, &[true; NUM_POINTS], r, 63.0);
        let worst = dz.iter().fold(0.0f32, |m, z| m.max(z.abs()));
        assert!(worst < 0.63, "noise fitted a depth of {worst} (IPD 63)");
        // Garbage is ignored, not propagated.
        let mut bad = motion;
        bad[3] = Vec3::NAN;
        let dz = ExpressionDepth::generic().depths(&bad, &[true; NUM_POINTS], r, 63.0);
        assert!(dz.iter().all(|z| z.is_finite()));
    }
}
