//! Each point's own surface orientation, and the posed kernel banks that follow it.
//!
//! [`Bank::posed`] treats the face as one plane carried by the head's rotation. The face
//! is curved: a brow's outer end or a mouth corner sits on a surface already turned
//! outward at the frontal pose, so under a head yaw `θ` its patch foreshortens by
//! `cos(θ + φ) / cos φ` relative to its calibrated one (and widens on the near side),
//! not by `cos θ`. Here each point's surface turn `φ_i` comes from the layout's depth
//! (the slope `dz/dx` along its feature), and its kernels are carried into the image by
//! `A_i(pose) · A_i(frontal)⁻¹`, `A_i` the image block (2×2 top-left) of
//! `R(pose) · R_local(φ_i)`: the identity at the frontal pose, where the calibrated jets
//! were taken. Nothing here reads the simulator: the turns come from a layout's depth
//! (the tracker turns the kernels once the subject is calibrated, from the calibrated
//! layout, whose depth is the learned pattern scaled to the subject).

use facecast_protocol::pose::rotation;
use facecast_protocol::{Calibration, NUM_POINTS, Pose};
use glam::{Mat2, Mat3};

use crate::gabor::Bank;

/// The largest surface turn a point is given, degrees: beyond it the slope between two
/// points says more about the layout's error than about the skin.
pub const MAX_TURN_DEG: f32 = 45.0;
/// The turns are quantised to this step (degrees), so that a handful of banks serves
/// the 20 jet points (9 banks on the learned depth pattern); half a step's error in a
/// surface turn of 30° moves its foreshortening under 30° of yaw by about 0.1.
pub const TURN_STEP_DEG: f32 = 7.5;

/// Each point's surface turn about the vertical axis in [`TURN_STEP_DEG`] steps,
/// positive where the surface faces towards +x (the subject's left, image right), from
/// the layout's depth: the slope of the parabola `z(x)` through the point and its
/// neighbours along its feature ([`THREE`]), at the point. On a convex feature the
/// chord to the inner neighbour understates an end's turn (the brow's outer end: 45°
/// by the chord, 53° by the parabola, so the bound) and overstates the inner end's
/// (the brow's inner end: 17° by the chord, about 0° by the parabola).
pub fn turns(layout: &Calibration) -> [i32; NUM_POINTS] {
    std::array::from_fn(|i| {
        let Some(slope) = tangent(layout, i) else {
            return 0;
        };
        let deg = slope.atan().to_degrees().clamp(-MAX_TURN_DEG, MAX_TURN_DEG);
        if deg.is_finite() {
            (deg / TURN_STEP_DEG).round() as i32
        } else {
            0
        }
    })
}

/// The three points along each point's feature through which a parabola `z(x)` gives
/// its surface's slope at the point (the point among them): a brow's three, a lip's
/// point with its neighbours along the lip (a mouth corner with the upper lip's side
/// and middle). Where two coincide the chord between the other two is taken: the eye
/// corners (equal in depth in the learned pattern) and the nostrils; the pupils are
/// not jet points.
const THREE: [[usize; 3]; NUM_POINTS] = [
    [2, 1, 0],
    [2, 1, 0],
    [2, 1, 0],
    [3, 4, 5],
    [3, 4, 5],
    [3, 4, 5],
    [6, 7, 7],
    [6, 7, 7],
    [8, 9, 9],
    [8, 9, 9],
    [10, 10, 10],
    [11, 11, 11],
    [12, 13, 13],
    [12, 13, 13],
    [16, 15, 14],
    [16, 15, 14],
    [15, 16, 17],
    [16, 17, 18],
    [16, 17, 18],
    [20, 19, 18],
    [21, 20, 19],
    [20, 21, 14],
];

/// The slope `dz/dx` at point `i` of the parabola through its [`THREE`] points (the
/// chord's where two coincide), `None` where they do not span x.
fn tangent(layout: &Calibration, i: usize) -> Option<f32> {
    let [a, b, c] = THREE[i].map(|k| layout.points[k]);
    let eps = 1e-3 * layout.ipd.max(1e-6);
    let x = layout.points[i][0];
    let chord = |p: [f32; 3], q: [f32; 3]| ((q[0] - p[0]).abs() > eps).then(|| (q[2] - p[2]) / (q[0] - p[0]));
    if (c[0] - b[0]).abs() <= eps {
        return chord(a, b);
    }
    let (ab, bc) = (chord(a, b)?, chord(b, c)?);
    let curv = (bc - ab) / (c[0] - a[0]);
    if !curv.is_finite() {
        return None;
    }
    // Newton's form: z'(x) = f[a,b] + f[a,b,c] · (2x − x_a − x_b).
    Some(ab + curv * (2.0 * x - a[0] - b[0]))
}

/// The image block (2×2 top-left) of a 3D rotation: how a plane through the model's
/// x and y axes, turned by it, shows in the image at unit scale.
fn image_block(m: Mat3) -> Mat2 {
    Mat2::from_cols(m.x_axis.truncate(), m.y_axis.truncate())
}

/// How a surface turned by `turn` [`TURN_STEP_DEG`] steps about the vertical axis shows
/// under the head rotation `r`, relative to how it showed at the frontal pose:
/// `A(r · L) · A(L)⁻¹` with `L` the surface's own turn and `A` the image block. With
/// `turn` 0 it is the head's image block, [`Bank::posed`]'s plane.
pub fn shape(r: Mat3, turn: i32) -> Mat2 {
    // A surface facing +x: its tangent along x, (1, 0, 0) turned to (cos φ, 0, sin φ),
    // recedes from the camera (z away) as x grows, as the brows' ends do.
    let local = rotation(Pose {
        yaw_deg: turn as f32 * TURN_STEP_DEG,
        ..Pose::FRONTAL
    });
    image_block(r * local) * image_block(local).inverse()
}

/// The posed banks of the 22 points: one [`Bank`] per surface turn in use, each posed by
/// [`shape`] and rebuilt only when its own shape moves ([`Bank::suits_posed`]).
#[derive(Clone, Debug, Default)]
pub struct PointBanks {
    /// `(turn, bank)` for each turn in use.
    banks: Vec<(i32, Bank)>,
    /// Index into `banks` of each point's bank.
    of: [usize; NUM_POINTS],
}

impl PointBanks {
    /// All 22 points on one bank (a face acquired frontal and level).
    pub fn uniform(bank: Bank) -> PointBanks {
        PointBanks {
            banks: vec![(0, bank)],
            of: [0; NUM_POINTS],
        }
    }

    /// Point `i`'s bank.
    pub fn bank(&self, i: usize) -> &Bank {
        &self.banks[self.of[i]].1
    }

    /// Frame pixels per normalised-face pixel (every bank is within 4 % of it).
    pub fn scale(&self) -> f32 {
        self.banks.first().map_or(1.0, |b| b.1.scale)
    }

    /// Whether there is no bank yet.
    pub fn is_empty(&self) -> bool {
        self.banks.is_empty()
    }

    /// Pose the banks for a face of `ipd_px` under the head rotation `r`, the points
    /// turned by `turns` ([`turns`]); `turned == false` poses every point's bank as the
    /// head's plane (turn 0), as [`Bank::posed`] does. Returns which points' banks
    /// changed (their last jets need taking again).
    pub fn pose(
        &mut self,
        ipd_px: f32,
        r: Mat3,
        turns: &[i32; NUM_POINTS],
        turned: bool,
    ) -> [bool; NUM_POINTS] {
        let turns = if turned { *turns } else { [0; NUM_POINTS] };
        let mut rebuilt = vec![false; self.banks.len()];
        let old = self.of;
        let mut used = vec![false; self.banks.len()];
        for i in 0..NUM_POINTS {
            let t = turns[i];
            let k = match self.banks.iter().position(|b| b.0 == t) {
                Some(k) => k,
                None => {
                    self.banks.push((t, Bank::posed(ipd_px, shape(r, t))));
                    rebuilt.push(true);
                    used.push(false);
                    self.banks.len() - 1
                }
            };
            if !used[k] {
                used[k] = true;
                let s = shape(r, t);
                if !self.banks[k].1.suits_posed(ipd_px, s) {
                    self.banks[k].1 = Bank::posed(ipd_px, s);
                    rebuilt[k] = true;
                }
            }
            self.of[i] = k;
        }
        std::array::from_fn(|i| rebuilt[self.of[i]] || old[i] != self.of[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_learned_depth_turns_the_brow_ends_and_mouth_corners_outward() {
        let layout = crate::ModelJets::builtin().expect("builtin").mean_layout();
        let t = turns(&layout);
        // The brows' outer ends 45° (the bound), their middles 30°, the mouth corners
        // 22.5°; mirrored on the right; the brows' inner ends, the eye corners and the
        // lips' middles flat.
        assert_eq!((t[5], t[4], t[18]), (6, 4, 3), "{t:?}");
        for (r, l) in [(0, 5), (1, 4), (2, 3), (14, 18), (15, 17), (19, 21)] {
            assert_eq!(t[r], -t[l], "{r} {l}: {t:?}");
        }
        for i in [2, 3, 6, 7, 8, 9, 16, 20] {
            assert_eq!(t[i], 0, "{i}: {t:?}");
        }
    }

    #[test]
    fn a_turned_surface_foreshortens_as_cos_theta_plus_phi_over_cos_phi() {
        let yaw = |deg: f32| {
            rotation(Pose {
                yaw_deg: deg,
                ..Pose::FRONTAL
            })
        };
        let phi = (4.0 * TURN_STEP_DEG).to_radians();
        let th = 25f32.to_radians();
        let far = shape(yaw(25.0), 4);
        assert!(
            (far.x_axis.x - (th + phi).cos() / phi.cos()).abs() < 1e-5,
            "{far}"
        );
        let near = shape(yaw(-25.0), 4);
        assert!(
            (near.x_axis.x - (phi - th).cos() / phi.cos()).abs() < 1e-5,
            "{near}"
        );
        assert!(near.x_axis.x > 1.0, "the near side widens");
        assert!((shape(yaw(25.0), 0).x_axis.x - th.cos()).abs() < 1e-5);
        assert!(
            (shape(Mat3::IDENTITY, 4) - Mat2::IDENTITY)
                .to_cols_array()
                .iter()
                .all(|v| v.abs() < 1e-6)
        );
    }

    #[test]
    fn banks_are_shared_by_turn_and_rebuilt_only_when_their_shape_moves() {
        let layout = crate::ModelJets::builtin().expect("builtin").mean_layout();
        let t = turns(&layout);
        let mut banks = PointBanks::default();
        let r = |deg: f32| {
            rotation(Pose {
                yaw_deg: deg,
                ..Pose::FRONTAL
            })
        };
        assert!(banks.pose(110.0, r(20.0), &t, true).iter().all(|&c| c));
        let distinct: std::collections::BTreeSet<i32> = t.iter().copied().collect();
        assert_eq!(banks.banks.len(), distinct.len());
        assert!(
            banks.pose(110.0, r(20.2), &t, true).iter().all(|&c| !c),
            "within the tolerance"
        );
        // A larger turn moves the far side's steep surfaces' shapes first.
        let changed = banks.pose(110.0, r(21.0), &t, true);
        assert!(changed[5] && !changed[0], "{changed:?}");
        assert_eq!(
            banks.bank(5).shape,
            Bank::posed(110.0, shape(r(21.0), t[5])).shape
        );
    }
}
