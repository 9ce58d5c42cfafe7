//! The render mesh: the avatar's triangles with a material per triangle, and the
//! per-frame vertex stream built from the animated positions on the CPU (smooth
//! normals recomputed every frame, then one vertex per triangle corner, so material
//! boundaries such as the iris and pupil rings stay crisp while the shading is smooth).

use bytemuck::{Pod, Zeroable};
use facecast_face::{Head, Material, vertex_normals_into};
use glam::Vec3;

use super::palette::{Palette, Shade};

/// One triangle corner as the vertex shader reads it: position and normal, model frame.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct CornerVertex {
    /// Position, avatar units.
    pub position: [f32; 3],
    /// Unit smooth normal.
    pub normal: [f32; 3],
}

/// The fixed per-corner surface: albedo, specular strength, shininess and wrap.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct CornerSurface {
    /// Linear RGB albedo and specular strength.
    pub albedo_spec: [f32; 4],
    /// Blinn-Phong exponent, diffuse wrap (0 plain Lambert, skin about 0.35), unused ×2.
    pub shine_wrap: [f32; 4],
}

/// Triangles with their materials, and the scratch buffers of the per-frame stream.
#[derive(Clone, Debug)]
pub struct RenderMesh {
    triangles: Vec<[u32; 3]>,
    surfaces: Vec<CornerSurface>,
    normals: Vec<Vec3>,
    vertex_count: usize,
}

/// Why a render mesh could not be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// The triangle and material lists differ in length.
    #[error("{triangles} triangles but {materials} triangle materials")]
    MaterialCount {
        /// Triangles.
        triangles: usize,
        /// Materials.
        materials: usize,
    },
    /// A triangle names a vertex past the mesh.
    #[error("a triangle names vertex {vertex}, but the mesh has {len} vertices")]
    BadVertex {
        /// The index.
        vertex: u32,
        /// Vertices.
        len: usize,
    },
    /// The positions given are not the mesh's vertices (another avatar's).
    #[error("{got} positions given for a mesh of {expected} vertices")]
    PositionCount {
        /// The mesh's vertex count.
        expected: usize,
        /// Positions given.
        got: usize,
    },
}

impl RenderMesh {
    /// A mesh of `vertex_count` vertices from triangles and their materials, shaded with
    /// `palette`.
    ///
    /// # Errors
    /// [`MeshError`] when the lists disagree or an index is out of range.
    pub fn new(
        vertex_count: usize,
        triangles: &[[u32; 3]],
        materials: &[Material],
        palette: &Palette,
    ) -> Result<RenderMesh, MeshError> {
        if triangles.len() != materials.len() {
            return Err(MeshError::MaterialCount {
                triangles: triangles.len(),
                materials: materials.len(),
            });
        }
        if let Some(&vertex) = triangles.iter().flatten().find(|&&v| v as usize >= vertex_count) {
            return Err(MeshError::BadVertex {
                vertex,
                len: vertex_count,
            });
        }
        let surfaces = materials
            .iter()
            .flat_map(|&m| {
                let s = surface(palette.shade(m));
                [s; 3]
            })
            .collect();
        Ok(RenderMesh {
            triangles: triangles.to_vec(),
            surfaces,
            normals: vec![Vec3::ZERO; vertex_count],
            vertex_count,
        })
    }

    /// The render mesh of a face-model head (generated or loaded from OBJ).
    ///
    /// # Errors
    /// [`MeshError`] when the head's annotations are inconsistent.
    pub fn from_head(head: &Head, palette: &Palette) -> Result<RenderMesh, MeshError> {
        let mut m = RenderMesh::new(
            head.vertex_count(),
            head.triangles(),
            head.triangle_materials(),
            palette,
        )?;
        m.soften(head.triangle_materials(), head.vertex_materials(), palette);
        Ok(m)
    }

    /// Soften the hairline: a skin or hair triangle takes each corner's colour from
    /// its vertex's material when that is skin or hair, so the colour blends across
    /// the triangle instead of stepping along the mesh's edges. Brows, eyes, lips and
    /// mouth stay crisp (blended brows smear over the lids: the mesh is coarse there).
    pub fn soften(
        &mut self,
        triangle_materials: &[Material],
        vertex_materials: &[Material],
        palette: &Palette,
    ) {
        let soft = |m: Material| matches!(m, Material::Skin | Material::Hair);
        for (k, (t, &tm)) in self.triangles.iter().zip(triangle_materials).enumerate() {
            if !soft(tm) {
                continue;
            }
            for (j, &v) in t.iter().enumerate() {
                if let Some(&vm) = vertex_materials.get(v as usize)
                    && soft(vm)
                {
                    self.surfaces[3 * k + j] = surface(palette.shade(vm));
                }
            }
        }
    }
    /// Number of triangle corners (three per triangle): the draw's vertex count.
    pub fn corner_count(&self) -> usize {
        self.triangles.len() * 3
    }

    /// Number of mesh vertices the positions must have.
    pub fn vertex_count(&self) -> usize {
        self.vertex_count
    }

    /// The fixed surface of every corner, in corner order.
    pub fn surfaces(&self) -> &[CornerSurface] {
        &self.surfaces
    }

    /// Fill `out` with the corners of the mesh at `positions`: area-weighted smooth
    /// normals recomputed from these positions ([`facecast_face::vertex_normals_into`]),
    /// then one vertex per triangle corner.
    ///
    /// # Errors
    /// [`MeshError::PositionCount`] when `positions` is not one per mesh vertex (an
    /// avatar and a mesh that do not belong together).
    pub fn corners_into(&mut self, positions: &[Vec3], out: &mut Vec<CornerVertex>) -> Result<(), MeshError> {
        if positions.len() != self.vertex_count {
            return Err(MeshError::PositionCount {
                expected: self.vertex_count,
                got: positions.len(),
            });
        }
        vertex_normals_into(positions, &self.triangles, &mut self.normals);
        out.clear();
        out.reserve(self.corner_count());
        for t in &self.triangles {
            for &i in t {
                out.push(CornerVertex {
                    position: positions[i as usize].to_array(),
                    normal: self.normals[i as usize].to_array(),
                });
            }
        }
        Ok(())
    }
}

fn surface(s: Shade) -> CornerSurface {
    CornerSurface {
        albedo_spec: [s.albedo[0], s.albedo[1], s.albedo[2], s.specular],
        shine_wrap: [s.shininess, s.wrap, 0.0, 0.0],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        // Two triangles folded along the y axis, both seen from -z (the camera).
        let p = vec![
            Vec3::new(0.0, -1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(-1.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.5),
        ];
        (p, vec![[0, 1, 2], [1, 0, 3]])
    }

    #[test]
    fn corners_carry_smooth_normals_and_their_triangles_material() {
        let (p, t) = quad();
        let pal = Palette::for_avatar("male");
        let mut m = RenderMesh::new(4, &t, &[Material::Skin, Material::Pupil], &pal).unwrap();
        let mut out = Vec::new();
        m.corners_into(&p, &mut out).unwrap();
        assert_eq!(out.len(), 6);
        // The shared edge's vertices get the same normal in both triangles: smooth.
        assert_eq!(out[0].normal, out[4].normal);
        assert_eq!(out[1].normal, out[3].normal);
        let n0 = Vec3::from(out[0].normal);
        assert!((n0.length() - 1.0).abs() < 1e-5);
        // The fold makes the shared normal differ from either face's own normal.
        let face0 = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
        assert!(n0.dot(face0) < 0.999);
        assert!(n0.dot(face0) > 0.5);
        // Materials are per triangle.
        assert_eq!(m.surfaces()[0], m.surfaces()[2]);
        assert_ne!(m.surfaces()[2], m.surfaces()[3]);
    }

    #[test]
    fn normals_follow_the_positions_each_frame() {
        let (mut p, t) = quad();
        let pal = Palette::for_avatar("female");
        let mut m = RenderMesh::new(4, &t, &[Material::Skin; 2], &pal).unwrap();
        let mut a = Vec::new();
        m.corners_into(&p, &mut a).unwrap();
        p[3].z = -0.5;
        let mut b = Vec::new();
        m.corners_into(&p, &mut b).unwrap();
        assert_ne!(a[5].normal, b[5].normal);
        assert_eq!(b[5].position, [1.0, 0.0, -0.5]);
    }

    #[test]
    fn hair_and_skin_blend_but_the_pupil_stays_crisp() {
        let (_, t) = quad();
        let pal = Palette::for_avatar("male");
        let tm = [Material::Skin, Material::Pupil];
        let mut m = RenderMesh::new(4, &t, &tm, &pal).unwrap();
        let vm = [Material::Hair, Material::Skin, Material::Skin, Material::Hair];
        m.soften(&tm, &vm, &pal);
        let hair = surface(pal.shade(Material::Hair));
        let skin = surface(pal.shade(Material::Skin));
        // Triangle 0 (skin) over vertices 0 (hair), 1, 2 (skin).
        assert_eq!(&m.surfaces()[..3], &[hair, skin, skin]);
        // Triangle 1 is a pupil: untouched.
        assert!(
            m.surfaces()[3..]
                .iter()
                .all(|&s| s == surface(pal.shade(Material::Pupil)))
        );
    }

    #[test]
    fn inconsistent_inputs_are_errors() {
        let (p, t) = quad();
        let pal = Palette::for_avatar("male");
        assert!(matches!(
            RenderMesh::new(4, &t, &[Material::Skin], &pal),
            Err(MeshError::MaterialCount { .. })
        ));
        assert!(matches!(
            RenderMesh::new(3, &t, &[Material::Skin; 2], &pal),
            Err(MeshError::BadVertex { vertex: 3, .. })
        ));
        let mut m = RenderMesh::new(4, &t, &[Material::Skin; 2], &pal).unwrap();
        assert_eq!(
            m.corners_into(&p[..3], &mut Vec::new()),
            Err(MeshError::PositionCount { expected: 4, got: 3 })
        );
    }
}
