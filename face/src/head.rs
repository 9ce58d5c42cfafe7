//! The head: one indexed triangle mesh with its annotations (materials, regions, lip
//! and lid sides, feature vertices, eyeballs, lids) and its expression rig.

use std::ops::Range;

use facecast_protocol::points::{EYE_CORNERS, NUM_POINTS, PointId};
use glam::{Vec2, Vec3};

use crate::material::{Material, Reflectance};
use crate::region::{Half, Region, Side};
use crate::rig::Rig;
use crate::shape::ShapeParams;

/// One eyeball: a closed sphere mesh that turns rigidly about its centre with the gaze.
#[derive(Clone, Debug, PartialEq)]
pub struct Eyeball {
    /// Which eye.
    pub side: Side,
    /// Centre of rotation, model frame, millimetres.
    pub center: Vec3,
    /// Sphere radius, millimetres.
    pub radius: f32,
    /// The vertex at the pupil centre on the eyeball surface (feature point 10 or 11).
    pub pupil_vertex: u32,
    /// The ring of vertices on the pupil's rim, for measuring how much of the pupil the
    /// lids uncover.
    pub pupil_rim: Vec<u32>,
    /// Radius of the pupil disc on the surface, millimetres.
    pub pupil_radius: f32,
    /// Radius of the iris disc on the surface, millimetres.
    pub iris_radius: f32,
    /// The eyeball's vertices (a contiguous range of the head's vertex array).
    pub vertices: Range<u32>,
}

/// The ten lid vertices of one eye: the paper's parabolic eyelid model (section 4.1,
/// Figure 7), `W_i = h_i · (1 − (V/L)²)`, with `V` the horizontal offset from the eye
/// centre, `L` half the eye width and `h_1`, `h_2` the upper and lower opening heights.
///
/// The upper lid line runs outer corner, `upper[0..4]`, inner corner; the lower lid line
/// inner corner, `lower[0..4]`, outer corner. The corners are shared by both lines (one
/// vertex each, the eye-corner feature vertices).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EyeLids {
    /// Which eye.
    pub side: Side,
    /// Outer corner vertex (feature point 6 or 9).
    pub outer_corner: u32,
    /// Inner corner vertex (feature point 7 or 8).
    pub inner_corner: u32,
    /// The upper lid's edge vertices, outer to inner.
    pub upper: [u32; 4],
    /// The lower lid's edge vertices, inner to outer.
    pub lower: [u32; 4],
}

impl EyeLids {
    /// The ten lid vertices in region order (see [`Region::Eye`]): outer corner, upper
    /// lid outer → inner, inner corner, lower lid inner → outer.
    pub fn vertices(&self) -> [u32; 10] {
        let [u0, u1, u2, u3] = self.upper;
        let [l0, l1, l2, l3] = self.lower;
        [
            self.outer_corner,
            u0,
            u1,
            u2,
            u3,
            self.inner_corner,
            l0,
            l1,
            l2,
            l3,
        ]
    }

    /// The upper lid edge as a polyline from outer corner to inner corner.
    pub fn upper_line(&self) -> [u32; 6] {
        let [u0, u1, u2, u3] = self.upper;
        [self.outer_corner, u0, u1, u2, u3, self.inner_corner]
    }

    /// The lower lid edge as a polyline from inner corner to outer corner.
    pub fn lower_line(&self) -> [u32; 6] {
        let [l0, l1, l2, l3] = self.lower;
        [self.inner_corner, l0, l1, l2, l3, self.outer_corner]
    }
}

/// The lip line: the edges of the mouth opening (the stomion), from the right mouth
/// corner (feature 14) to the left (feature 18). Both lines share the corner vertices.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LipLines {
    /// The upper lip's inner edge, right corner to left corner.
    pub upper: Vec<u32>,
    /// The lower lip's inner edge, right corner to left corner.
    pub lower: Vec<u32>,
}

/// The measured shape of one eye in the paper's parabolic eyelid model (section 4.1):
/// `W_i = h_i · (1 − (V/L)²)`, measured in the front view (model `x`, `y`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LidShape {
    /// Midpoint of the two corners (`x`, `y`), the model's central point.
    pub center: Vec2,
    /// `L`: half the corner-to-corner distance (the parabolas reach 0 at the corners).
    pub half_width: f32,
    /// `h_1`: how far the upper lid's highest vertex is above the centre.
    pub upper_height: f32,
    /// `h_2`: how far the lower lid's lowest vertex is below the centre.
    pub lower_height: f32,
}

impl EyeLids {
    /// Measure this eye's parabolic model in `positions` (neutral or deformed). The
    /// heights are the paper's "distance between the up-most (under-most) vertex and
    /// the central point", taken vertically.
    ///
    /// # Panics
    /// If `positions` is shorter than the vertex count.
    pub fn measure(&self, positions: &[Vec3]) -> LidShape {
        let p = |v: u32| positions[v as usize].truncate();
        let (o, i) = (p(self.outer_corner), p(self.inner_corner));
        let center = 0.5 * (o + i);
        let up = self
            .upper
            .iter()
            .map(|&v| center.y - p(v).y)
            .fold(0.0f32, f32::max);
        let down = self
            .lower
            .iter()
            .map(|&v| p(v).y - center.y)
            .fold(0.0f32, f32::max);
        LidShape {
            center,
            half_width: 0.5 * (o - i).length(),
            upper_height: up,
            lower_height: down,
        }
    }
}

/// What a contiguous part of the mesh is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SurfaceKind {
    /// The skin: scalp to neck cut, open at the eyes, the mouth and the neck.
    Skin,
    /// An eyeball (closed).
    Eyeball(Side),
    /// The mouth cavity behind the lips (closed).
    MouthInside,
    /// An ear: a closed, flattened ellipsoid set into the side of the head.
    Ear(Side),
}

/// A contiguous range of vertices and triangles forming one surface.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Surface {
    /// What the surface is.
    pub kind: SurfaceKind,
    /// Its vertices in the head's vertex array.
    pub vertices: Range<u32>,
    /// Its triangles in the head's triangle array.
    pub triangles: Range<u32>,
}

/// A head mesh in millimetres, in the model frame of [`facecast_protocol::pose`] (`x`
/// toward image right, i.e. the subject's left; `y` down; `z` away from the camera),
/// with its origin at the mean of the four eye-corner feature vertices of the neutral
/// head. Triangles wind counter-clockwise seen from outside in a right-handed frame
/// (their `(b − a) × (c − a)` normals point outward).
///
/// Built by [`Head::generate`] (and the presets) or loaded from OBJ
/// ([`Head::from_obj`]). The neutral positions are read-only; expressions are applied
/// with [`Head::deform`] into a caller's buffer.
#[derive(Clone, Debug)]
pub struct Head {
    pub(crate) positions: Vec<Vec3>,
    pub(crate) normals: Vec<Vec3>,
    pub(crate) skin_uv: Vec<Vec2>,
    pub(crate) triangles: Vec<[u32; 3]>,
    pub(crate) triangle_materials: Vec<Material>,
    pub(crate) vertex_materials: Vec<Material>,
    pub(crate) regions: Vec<Region>,
    pub(crate) lip_halves: Vec<Half>,
    pub(crate) lid_halves: Vec<Half>,
    pub(crate) features: [u32; NUM_POINTS],
    pub(crate) eyeballs: Vec<Eyeball>,
    pub(crate) lids: Option<[EyeLids; 2]>,
    pub(crate) lip_lines: Option<LipLines>,
    pub(crate) surfaces: Vec<Surface>,
    pub(crate) reflectance: Reflectance,
    pub(crate) params: Option<ShapeParams>,
    pub(crate) rig: Rig,
    pub(crate) neutral_eye_open: [f32; 2],
}

impl Head {
    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Neutral vertex positions, millimetres, model frame.
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// Neutral unit vertex normals, pointing out of the surface.
    pub fn normals(&self) -> &[Vec3] {
        &self.normals
    }

    /// Per-vertex skin coordinate fixed to the surface, in millimetres of the neutral
    /// surface (roughly arc length around the head and height along it), so a renderer
    /// can apply a skin texture that moves with the skin. Not injective across the
    /// mouth and lid openings (both lips' edges share coordinates), and eyeballs and the
    /// mouth cavity have their own (azimuthal) charts.
    pub fn skin_uv(&self) -> &[Vec2] {
        &self.skin_uv
    }

    /// Triangles as vertex index triples, outward winding.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Material of each triangle (crisp boundaries; use this to shade).
    pub fn triangle_materials(&self) -> &[Material] {
        &self.triangle_materials
    }

    /// Material of each vertex (for renderers that interpolate per vertex).
    pub fn vertex_materials(&self) -> &[Material] {
        &self.vertex_materials
    }

    /// The region of each vertex; every vertex is in exactly one.
    pub fn regions(&self) -> &[Region] {
        &self.regions
    }

    /// Per vertex, its side of the lip line (the stomion line extended across the
    /// face): an upper-lip-side vertex must never follow the lower lip (issue 5, item 4).
    /// Mouth corners count as upper.
    pub fn lip_halves(&self) -> &[Half] {
        &self.lip_halves
    }

    /// Per vertex, its side of the lid lines (the eye openings' line, extended across
    /// the face). Eye corners count as upper.
    pub fn lid_halves(&self) -> &[Half] {
        &self.lid_halves
    }

    /// The vertex of each of the 22 feature points of BRIEF.md, in protocol order.
    pub fn features(&self) -> &[u32; NUM_POINTS] {
        &self.features
    }

    /// The vertex of one feature point.
    pub fn feature_vertex(&self, point: PointId) -> u32 {
        self.features[point.index()]
    }

    /// Neutral 3D positions of the 22 feature points: the subject's front view `v_o`
    /// (paper, section 3.1), ready for [`facecast_protocol::Calibration::new`].
    pub fn feature_layout(&self) -> [[f32; 3]; NUM_POINTS] {
        self.features.map(|v| self.positions[v as usize].to_array())
    }

    /// The same positions taken from a deformed vertex buffer.
    ///
    /// # Panics
    /// If `positions` is shorter than the vertex count.
    pub fn feature_positions(&self, positions: &[Vec3]) -> [Vec3; NUM_POINTS] {
        self.features.map(|v| positions[v as usize])
    }

    /// The mean of the four eye-corner feature vertices in `positions`: the point a
    /// frame's translation refers to (BRIEF.md, "Conventions"). Zero for the neutral head.
    pub fn corner_centroid(&self, positions: &[Vec3]) -> Vec3 {
        EYE_CORNERS
            .iter()
            .map(|&p| positions[self.feature_vertex(p) as usize])
            .sum::<Vec3>()
            / 4.0
    }

    /// The eyeballs, `[right, left]`, or none for a mesh without separate eyeballs.
    pub fn eyeballs(&self) -> &[Eyeball] {
        &self.eyeballs
    }

    /// The lid vertices of both eyes, `[right, left]`, if the head has a lid rig.
    pub fn lids(&self) -> Option<&[EyeLids; 2]> {
        self.lids.as_ref()
    }

    /// The edges of the mouth opening, if the head has one (generated heads do).
    pub fn lip_lines(&self) -> Option<&LipLines> {
        self.lip_lines.as_ref()
    }

    /// The mesh's surfaces (skin, eyeballs, mouth cavity) as contiguous ranges.
    pub fn surfaces(&self) -> &[Surface] {
        &self.surfaces
    }

    /// The subject's IR reflectances.
    pub fn reflectance(&self) -> &Reflectance {
        &self.reflectance
    }

    /// The shape parameters a generated head was made from (`None` for a loaded mesh).
    pub fn params(&self) -> Option<&ShapeParams> {
        self.params.as_ref()
    }

    /// The most forward skin vertex of the neutral head (smallest `z`): the nose tip.
    pub fn nose_tip(&self) -> u32 {
        let skin = self
            .surfaces
            .iter()
            .find(|s| s.kind == SurfaceKind::Skin)
            .map(|s| s.vertices.clone())
            .unwrap_or(0..self.positions.len() as u32);
        skin.min_by(|&a, &b| {
            self.positions[a as usize]
                .z
                .total_cmp(&self.positions[b as usize].z)
        })
        .unwrap_or(0)
    }

    /// Each vertex's neighbours along mesh edges (sorted, no duplicates): the graph over
    /// which distances "along the surface" are measured. The mouth and eye openings are
    /// holes, so no edge crosses from one lip or lid to the other except at the corners.
    pub fn neighbors(&self) -> Vec<Vec<u32>> {
        let mut n: Vec<Vec<u32>> = vec![Vec::new(); self.positions.len()];
        for t in &self.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                n[a as usize].push(b);
                n[b as usize].push(a);
            }
        }
        for l in &mut n {
            l.sort_unstable();
            l.dedup();
        }
        n
    }

    /// The 3D inter-pupil distance of the neutral head, millimetres.
    pub fn ipd(&self) -> f32 {
        let p = |id: PointId| self.positions[self.feature_vertex(id) as usize];
        (p(PointId::RightPupil) - p(PointId::LeftPupil)).length()
    }
}
