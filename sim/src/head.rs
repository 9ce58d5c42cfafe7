//! The head as the renderer sees it: a triangle mesh in the model frame (mm), what each
//! triangle and vertex is made of, the feature vertices, the eyeballs and the rig.
//!
//! [`HeadModel`] is filled from the face crate's parametric head
//! ([`crate::subject`]); keeping the renderer on this plain struct lets its tests use
//! simple meshes built in code.

use glam::{Mat3, Vec3};

use facecast_protocol::NUM_POINTS;

/// Where the head turns, relative to the midpoint of the eyeballs in the model frame:
/// the top of the neck, below and behind the eyes (mm).
pub const PIVOT_FROM_EYES_MM: Vec3 = Vec3::new(0.0, 75.0, 85.0);

/// How a triangle is shaded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TriKind {
    /// Lambertian surface with the per-vertex albedo and the skin texture.
    Surface,
    /// Surface with the albedo of its vertices and no texture (mouth cavity, nostrils).
    Plain,
    /// Hair (scalp, brows, lashes): per-vertex albedo and the hair texture.
    Hair,
    /// Part of eyeball `0` (right) or `1` (left), shaded from the sphere: sclera, iris
    /// and pupil by the angle from the gaze axis.
    Eye(u8),
}

/// One eyeball.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyeModel {
    /// Centre in the model frame, mm (the gaze turns the ball about it).
    pub centre: Vec3,
    /// Radius, mm.
    pub radius: f32,
    /// Iris radius (on the ball's surface, measured across), mm.
    pub iris_radius: f32,
    /// Pupil radius, mm.
    pub pupil_radius: f32,
    /// The vertex at the pupil centre (moves with the gaze).
    pub pupil_vertex: u32,
}

/// The expression channels the rig takes, neutral at zero: the face crate's own, so the
/// simulator drives the same rig the receiver's avatars are built from.
pub use facecast_face::Expression;

/// The rig: writes the deformed positions of an expression (all of them, starting
/// from the neutral ones).
pub type Rig = Box<dyn Fn(&Expression, &mut [Vec3]) + Send + Sync>;

/// The head's own eye-open measure for deformed positions, per eye, relative to
/// neutral (`None` when the head cannot say).
pub type EyeOpenFn = Box<dyn Fn(&[Vec3]) -> Option<[f32; 2]> + Send + Sync>;

/// Reflectances the eye shader needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyeAlbedo {
    /// White of the eye.
    pub sclera: f32,
    /// Iris.
    pub iris: f32,
    /// Pupil without retro-reflection.
    pub pupil: f32,
}

/// A renderable head.
pub struct HeadModel {
    /// Neutral vertex positions, model frame, mm.
    pub neutral: Vec<Vec3>,
    /// Triangles.
    pub triangles: Vec<[u32; 3]>,
    /// Shading of each triangle.
    pub tri_kind: Vec<TriKind>,
    /// Albedo of each vertex.
    pub albedo: Vec<f32>,
    /// Surface coordinate of each vertex in `[0, 1]²`, for the texture.
    pub uv: Vec<[f32; 2]>,
    /// The 22 feature vertices, BRIEF.md order.
    pub features: [u32; NUM_POINTS],
    /// Eyeballs `[right, left]`.
    pub eyes: [EyeModel; 2],
    /// Eye reflectances.
    pub eye_albedo: EyeAlbedo,
    /// The expression rig.
    pub rig: Rig,
    /// The head's eye-open measure; the renderer measures it itself when `None`.
    pub eye_open: Option<EyeOpenFn>,
}

impl std::fmt::Debug for HeadModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HeadModel")
            .field("vertices", &self.neutral.len())
            .field("triangles", &self.triangles.len())
            .field("features", &self.features)
            .field("eyes", &self.eyes)
            .finish_non_exhaustive()
    }
}

impl HeadModel {
    /// The midpoint of the two eyeball centres, the point a script's placement names.
    pub fn eye_midpoint(&self) -> Vec3 {
        (self.eyes[0].centre + self.eyes[1].centre) * 0.5
    }
}

/// The rigid placement of the head in the camera frame: `p_cam = R · p_model + t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Rotation from [`facecast_protocol::pose::rotation`].
    pub rotation: Mat3,
    /// Translation, mm.
    pub translation: Vec3,
}

impl Placement {
    /// The placement for a pose that puts the frontal head's eye midpoint at
    /// `eyes_at` (camera frame, mm) and turns it about the neck pivot.
    pub fn new(rotation: Mat3, eye_midpoint: Vec3, eyes_at: Vec3) -> Placement {
        let pivot = eye_midpoint + PIVOT_FROM_EYES_MM;
        // p_cam = R (p − pivot) + (pivot − eye_mid) + eyes_at.
        let translation = eyes_at + pivot - eye_midpoint - rotation * pivot;
        Placement {
            rotation,
            translation,
        }
    }

    /// A model point in the camera frame.
    #[inline]
    pub fn apply(&self, p: Vec3) -> Vec3 {
        self.rotation * p + self.translation
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use facecast_protocol::pose::{Pose, rotation};

    #[test]
    fn frontal_placement_puts_the_eyes_where_asked() {
        let mid = Vec3::new(0.0, -5.0, -20.0);
        let at = Vec3::new(10.0, 0.0, 600.0);
        let p = Placement::new(Mat3::IDENTITY, mid, at);
        assert!((p.apply(mid) - at).length() < 1e-4);
        // Turning keeps the pivot fixed.
        let r = rotation(Pose {
            yaw_deg: 30.0,
            ..Pose::FRONTAL
        });
        let q = Placement::new(r, mid, at);
        let pivot = mid + PIVOT_FROM_EYES_MM;
        assert!((q.apply(pivot) - p.apply(pivot)).length() < 1e-3);
    }
}
