//! The closed sphere-like meshes: eyeballs (pupil, iris and sclera as rings around the
//! front pole) and the mouth cavity (an ellipsoid).

use std::f32::consts::PI;

use glam::{Vec2, Vec3};

use crate::material::Material;

/// A closed mesh in local coordinates, appended to the head by the generator.
pub(crate) struct Part {
    pub positions: Vec<Vec3>,
    pub uv: Vec<Vec2>,
    pub vertex_materials: Vec<Material>,
    pub triangles: Vec<[u32; 3]>,
    pub triangle_materials: Vec<Material>,
    /// Indices (local) of the ring at `rim_ring`, if asked for.
    pub rim: Vec<u32>,
}

/// A UV sphere around the front pole `(0, 0, −1)`: ring `k` at polar angle `rings[k]`
/// from the front axis, `segments` vertices per ring, poles at both ends. `material(k)`
/// gives the material of the band between ring `k − 1` and ring `k` (band 0 is the cap
/// around the front pole) and of the vertices of ring `k`. Triangles are wound outward.
pub(crate) fn uv_sphere(
    center: Vec3,
    radii: Vec3,
    rings: &[f32],
    segments: usize,
    material: impl Fn(usize) -> Material,
    rim_ring: Option<usize>,
) -> Part {
    let mut positions = vec![center + Vec3::new(0.0, 0.0, -radii.z)];
    let mut uv = vec![Vec2::ZERO];
    let mut vm = vec![material(0)];
    let mut rim = Vec::new();
    for (k, &alpha) in rings.iter().enumerate() {
        for j in 0..segments {
            let phi = 2.0 * PI * j as f32 / segments as f32;
            let dir = Vec3::new(alpha.sin() * phi.cos(), alpha.sin() * phi.sin(), -alpha.cos());
            positions.push(center + dir * radii);
            uv.push(Vec2::new(phi.cos(), phi.sin()) * alpha * radii.x);
            vm.push(material(k));
            if rim_ring == Some(k) {
                rim.push((positions.len() - 1) as u32);
            }
        }
    }
    positions.push(center + Vec3::new(0.0, 0.0, radii.z));
    uv.push(Vec2::new(PI * radii.x, 0.0));
    vm.push(material(rings.len()));
    let back = (positions.len() - 1) as u32;
    let ring = |k: usize, j: usize| (1 + k * segments + j % segments) as u32;
    let mut tris = Vec::new();
    let mut tm = Vec::new();
    for j in 0..segments {
        tris.push([0, ring(0, j), ring(0, j + 1)]);
        tm.push(material(0));
    }
    for k in 1..rings.len() {
        for j in 0..segments {
            let (a, b, c, d) = (ring(k - 1, j), ring(k, j), ring(k, j + 1), ring(k - 1, j + 1));
            tris.push([a, b, c]);
            tris.push([a, c, d]);
            tm.push(material(k));
            tm.push(material(k));
        }
    }
    let last = rings.len() - 1;
    for j in 0..segments {
        tris.push([ring(last, j), back, ring(last, j + 1)]);
        tm.push(material(rings.len()));
    }
    // Orient every triangle outward: the surface is star-shaped about its centre.
    for t in &mut tris {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        if (b - a).cross(c - a).dot((a + b + c) / 3.0 - center) < 0.0 {
            t.swap(1, 2);
        }
    }
    Part {
        positions,
        uv,
        vertex_materials: vm,
        triangles: tris,
        triangle_materials: tm,
        rim,
    }
}

/// An eyeball of radius `r` about `center`, pupil at the front pole.
pub(crate) fn eyeball(center: Vec3, r: f32, pupil_r: f32, iris_r: f32) -> Part {
    let ap = (pupil_r / r).clamp(0.01, 0.9).asin();
    let ai = (iris_r / r).clamp(ap + 0.02, 0.95).asin();
    let mut rings = vec![0.5 * ap, ap, 0.5 * (ap + ai), ai];
    let end = PI - 0.2;
    for j in 1..=8 {
        rings.push(ai + (end - ai) * j as f32 / 8.0);
    }
    let material = |k: usize| match k {
        0 | 1 => Material::Pupil,
        2 | 3 => Material::Iris,
        _ => Material::Sclera,
    };
    uv_sphere(center, Vec3::splat(r), &rings, 20, material, Some(1))
}

/// The mouth cavity: an ellipsoid with the given radii.
pub(crate) fn cavity(center: Vec3, radii: Vec3) -> Part {
    let rings: Vec<f32> = (1..=8).map(|k| PI * k as f32 / 9.0).collect();
    uv_sphere(center, radii, &rings, 16, |_| Material::MouthInside, None)
}
