//! Vertex normals from triangles.

use glam::Vec3;

/// Area-weighted vertex normals of an indexed mesh, written into `out`.
///
/// Each vertex gets the normalised sum of its triangles' `(b − a) × (c − a)` (whose
/// length is twice the area, so large triangles weigh more). Vertices on no triangle,
/// and any whose sum vanishes, get `Vec3::ZERO`, which a renderer can detect. Use it to
/// shade a deformed head.
///
/// # Panics
/// If `out.len() != positions.len()` or a triangle indexes past `positions`.
pub fn vertex_normals_into(positions: &[Vec3], triangles: &[[u32; 3]], out: &mut [Vec3]) {
    assert_eq!(
        out.len(),
        positions.len(),
        "normal buffer length must equal the vertex count"
    );
    out.fill(Vec3::ZERO);
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let n = (b - a).cross(c - a);
        for &i in t {
            out[i as usize] += n;
        }
    }
    for n in out.iter_mut() {
        *n = n.normalize_or_zero();
    }
}

/// [`vertex_normals_into`] into a new vector.
pub fn vertex_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut out = vec![Vec3::ZERO; positions.len()];
    vertex_normals_into(positions, triangles, &mut out);
    out
}
