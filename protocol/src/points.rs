//! The 22 feature points of the brief, as a typed table.
//!
//! "Right" is the subject's right, which is image left in a frontal view. Eye pairs
//! elsewhere in the protocol are ordered `[right, left]`.

use serde::{Deserialize, Serialize};

/// Number of tracked feature points in every frame.
pub const NUM_POINTS: usize = 22;

/// The facial region a feature point belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Region {
    /// The subject's right eyebrow (image left).
    RightBrow,
    /// The subject's left eyebrow (image right).
    LeftBrow,
    /// The subject's right eye: corners and pupil.
    RightEye,
    /// The subject's left eye: corners and pupil.
    LeftEye,
    /// The nostrils.
    Nose,
    /// The lips and mouth corners.
    Mouth,
}

/// How a point is defined on the face, which decides how precisely it can be located.
///
/// Corners, pupils and nostrils are fixed anatomical spots; contour points (brow
/// middles and the mid-lip points) sit on an edge and may slide along it, so they are
/// scored with a looser threshold.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PointKind {
    /// An end point: brow ends, eye corners, mouth corners.
    Corner,
    /// A pupil centre.
    Pupil,
    /// A nostril centre.
    Nostril,
    /// A point on a contour: brow middle, upper and lower lip points.
    Contour,
}

/// Where a point sits among the iBUG-68 annotations (0-based indices).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Ibug {
    /// The point is one iBUG landmark.
    Point(u8),
    /// iBUG has no such point; the mean of these landmarks (the centre of the eye
    /// opening) stands in for it when scoring against iBUG annotations.
    Mean([u8; 4]),
}

/// One row of the feature table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FeaturePoint {
    /// Index in every 22-point array of the protocol.
    pub index: usize,
    /// Stable snake_case name, as in the brief.
    pub name: &'static str,
    /// The region the point belongs to.
    pub region: Region,
    /// How the point is defined.
    pub kind: PointKind,
    /// The iBUG-68 equivalent.
    pub ibug: Ibug,
}

macro_rules! table {
    ($( $idx:literal $id:ident $name:literal $region:ident $kind:ident $ibug:expr ;)*) => {
        /// Index of each feature point, usable wherever a `usize` index is wanted via
        /// `as usize`.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        #[repr(u8)]
        #[allow(missing_docs)]
        pub enum PointId { $( $id = $idx, )* }

        /// The feature table, indexed by point index.
        pub const FEATURE_POINTS: [FeaturePoint; NUM_POINTS] = [
            $( FeaturePoint { index: $idx, name: $name, region: Region::$region, kind: PointKind::$kind, ibug: $ibug }, )*
        ];

        impl PointId {
            /// Every point, in index order.
            pub const ALL: [PointId; NUM_POINTS] = [ $( PointId::$id, )* ];
        }
    };
}

table! {
    0 RightBrowOuter "right_brow_outer" RightBrow Corner Ibug::Point(17);
    1 RightBrowMiddle "right_brow_middle" RightBrow Contour Ibug::Point(19);
    2 RightBrowInner "right_brow_inner" RightBrow Corner Ibug::Point(21);
    3 LeftBrowInner "left_brow_inner" LeftBrow Corner Ibug::Point(22);
    4 LeftBrowMiddle "left_brow_middle" LeftBrow Contour Ibug::Point(24);
    5 LeftBrowOuter "left_brow_outer" LeftBrow Corner Ibug::Point(26);
    6 RightEyeOuter "right_eye_outer" RightEye Corner Ibug::Point(36);
    7 RightEyeInner "right_eye_inner" RightEye Corner Ibug::Point(39);
    8 LeftEyeInner "left_eye_inner" LeftEye Corner Ibug::Point(42);
    9 LeftEyeOuter "left_eye_outer" LeftEye Corner Ibug::Point(45);
    10 RightPupil "right_pupil" RightEye Pupil Ibug::Mean([37, 38, 40, 41]);
    11 LeftPupil "left_pupil" LeftEye Pupil Ibug::Mean([43, 44, 46, 47]);
    12 RightNostril "right_nostril" Nose Nostril Ibug::Point(32);
    13 LeftNostril "left_nostril" Nose Nostril Ibug::Point(34);
    14 MouthRightCorner "mouth_right_corner" Mouth Corner Ibug::Point(48);
    15 UpperLipRight "upper_lip_right" Mouth Contour Ibug::Point(50);
    16 UpperLipCenter "upper_lip_center" Mouth Contour Ibug::Point(51);
    17 UpperLipLeft "upper_lip_left" Mouth Contour Ibug::Point(52);
    18 MouthLeftCorner "mouth_left_corner" Mouth Corner Ibug::Point(54);
    19 LowerLipLeft "lower_lip_left" Mouth Contour Ibug::Point(56);
    20 LowerLipCenter "lower_lip_center" Mouth Contour Ibug::Point(57);
    21 LowerLipRight "lower_lip_right" Mouth Contour Ibug::Point(58);
}

impl PointId {
    /// The point's index in 22-point arrays.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The point's row in [`FEATURE_POINTS`].
    pub const fn info(self) -> &'static FeaturePoint {
        &FEATURE_POINTS[self as usize]
    }

    /// The point with this index, if there is one.
    pub fn from_index(index: usize) -> Option<PointId> {
        Self::ALL.get(index).copied()
    }

    /// The point with this snake_case name, if there is one.
    pub fn from_name(name: &str) -> Option<PointId> {
        FEATURE_POINTS
            .iter()
            .position(|p| p.name == name)
            .and_then(Self::from_index)
    }
}

/// The four eye corners whose mean is the frame's translation (brief, "Conventions").
pub const EYE_CORNERS: [PointId; 4] = [
    PointId::RightEyeOuter,
    PointId::RightEyeInner,
    PointId::LeftEyeInner,
    PointId::LeftEyeOuter,
];

/// The two pupils, ordered `[right, left]`.
pub const PUPILS: [PointId; 2] = [PointId::RightPupil, PointId::LeftPupil];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_indexed_in_order_with_unique_names() {
        for (i, p) in FEATURE_POINTS.iter().enumerate() {
            assert_eq!(p.index, i);
            assert_eq!(PointId::ALL[i].index(), i);
            assert_eq!(PointId::from_name(p.name), Some(PointId::ALL[i]));
        }
        let mut names: Vec<_> = FEATURE_POINTS.iter().map(|p| p.name).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), NUM_POINTS);
    }

    #[test]
    fn regions_match_names() {
        for p in &FEATURE_POINTS {
            let expect = match p.region {
                Region::RightBrow => p.name.starts_with("right_brow"),
                Region::LeftBrow => p.name.starts_with("left_brow"),
                Region::RightEye => p.name.starts_with("right_eye") || p.name == "right_pupil",
                Region::LeftEye => p.name.starts_with("left_eye") || p.name == "left_pupil",
                Region::Nose => p.name.ends_with("nostril"),
                Region::Mouth => p.name.contains("lip") || p.name.starts_with("mouth"),
            };
            assert!(expect, "{} in {:?}", p.name, p.region);
        }
    }
}
