//! The named regions of the face (paper, section 4), and the sides of the lip and lid
//! lines that the receiver's dynamic inference must not cross.

use serde::{Deserialize, Serialize};

/// A side of the subject: "right" is the subject's right, image left in a frontal view
/// (negative model `x`). Pairs elsewhere are ordered `[right, left]`, as [`Side::index`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Side {
    /// The subject's right (image left, `x < 0`).
    Right,
    /// The subject's left (image right, `x > 0`).
    Left,
}

impl Side {
    /// Both sides in pair order.
    pub const BOTH: [Side; 2] = [Side::Right, Side::Left];

    /// 0 for right, 1 for left: the index in `[right, left]` pairs.
    pub const fn index(self) -> usize {
        match self {
            Side::Right => 0,
            Side::Left => 1,
        }
    }

    /// −1 for right, +1 for left: the sign of model `x` on this side.
    pub const fn sign(self) -> f32 {
        match self {
            Side::Right => -1.0,
            Side::Left => 1.0,
        }
    }
}

/// Which side of a horizontal feature line (the lip line, or the lid line) a vertex is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Half {
    /// Above the line (smaller model `y`): the upper lip side, the upper lid side.
    Upper,
    /// Below the line: the lower lip side, the lower lid side.
    Lower,
}

/// The region a vertex belongs to. Every vertex is in exactly one region.
///
/// The paper (section 4.1) divides the mouth into eight lip regions, one per lip
/// feature point, and the surroundings of each eye into ten regions, one per lid
/// vertex of its parabolic eyelid model; each region is represented by that vertex and
/// its other vertices are grouped with it. The rest of the face is divided coarsely.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Region {
    /// One of the eight lip regions: `Lip(k)` belongs to feature point `14 + k`
    /// (mouth_right_corner … lower_lip_right, BRIEF.md order), `k` in `0..8`.
    Lip(u8),
    /// One of the ten regions around an eye, `Eye(side, k)`, `k` in `0..10`, belonging to
    /// lid vertex `k` of [`crate::EyeLids::vertices`]: 0 the outer corner, 1–4 the upper
    /// lid from outer to inner, 5 the inner corner, 6–9 the lower lid from inner to outer.
    Eye(Side, u8),
    /// An eyebrow and the skin just around it.
    Brow(Side),
    /// The nose, nostrils included.
    Nose,
    /// A cheek.
    Cheek(Side),
    /// The chin below the lower lip.
    Chin,
    /// The forehead between the brows and the hairline.
    Forehead,
    /// An eyeball (turns rigidly with the gaze).
    Eyeball(Side),
    /// The mouth cavity behind the lips.
    MouthInside,
    /// Everything else: scalp, sides, ears' place, under the chin, the neck stub.
    Rest,
}

impl Region {
    /// The lip region of feature point `point` (14..=21), if it is a lip point.
    pub fn lip_of_point(point: usize) -> Option<Region> {
        (14..=21)
            .contains(&point)
            .then(|| Region::Lip((point - 14) as u8))
    }
}
