//! Things that are not the head: glasses and a hand, as small meshes built in code.
//!
//! Glasses ride on the head (placed relative to the eyeballs, moved by the head's
//! placement); a hand is placed in the camera frame. Their surfaces are drawn into the
//! same z-buffer as the face, so they hide what is behind them exactly as real objects
//! do. Lenses are transparent and are not drawn as triangles: see [`Lens`].

use glam::{Vec2, Vec3};

use crate::head::EyeModel;

/// A rigid triangle mesh with a uniform albedo.
#[derive(Clone, Debug, Default)]
pub struct PropMesh {
    /// Vertices in the prop's own frame, mm.
    pub positions: Vec<Vec3>,
    /// Triangles.
    pub triangles: Vec<[u32; 3]>,
    /// Surface coordinate per vertex, for texture.
    pub uv: Vec<[f32; 2]>,
    /// Albedo of the whole prop.
    pub albedo: f32,
}

impl PropMesh {
    /// An ellipsoid of `radii` whose local `y` axis points along `axis`.
    fn push_ellipsoid(
        &mut self,
        centre: Vec3,
        radii: Vec3,
        axis: Vec3,
        rings: usize,
        segs: usize,
        uv_off: [f32; 2],
    ) {
        let base = self.positions.len() as u32;
        let turn = glam::Quat::from_rotation_arc(Vec3::NEG_Y, -axis.normalize_or(Vec3::Y));
        for i in 0..=rings {
            let th = std::f32::consts::PI * i as f32 / rings as f32;
            for j in 0..=segs {
                let ph = std::f32::consts::TAU * j as f32 / segs as f32;
                let d = Vec3::new(th.sin() * ph.cos(), -th.cos(), th.sin() * ph.sin());
                self.positions.push(centre + turn * (d * radii));
                self.uv.push([
                    uv_off[0] + 0.25 * j as f32 / segs as f32,
                    uv_off[1] + 0.25 * i as f32 / rings as f32,
                ]);
            }
        }
        let w = segs as u32 + 1;
        for i in 0..rings as u32 {
            for j in 0..segs as u32 {
                let a = base + i * w + j;
                self.triangles.push([a, a + 1, a + w]);
                self.triangles.push([a + 1, a + w + 1, a + w]);
            }
        }
    }

    /// A flat ring between two closed contours (same point count), at the contours' z.
    fn push_band(&mut self, outer: &[Vec3], inner: &[Vec3]) {
        let base = self.positions.len() as u32;
        let n = outer.len() as u32;
        for (o, i) in outer.iter().zip(inner) {
            self.positions.push(*o);
            self.positions.push(*i);
            self.uv.push([0.0, 0.0]);
            self.uv.push([0.0, 0.0]);
        }
        for k in 0..n {
            let a = base + 2 * k;
            let b = base + 2 * ((k + 1) % n);
            self.triangles.push([a, b, a + 1]);
            self.triangles.push([b, b + 1, a + 1]);
        }
    }

    /// A box from `a` to `b` (a bar of square section `t`).
    fn push_bar(&mut self, a: Vec3, b: Vec3, t: f32) {
        let d = (b - a).normalize_or_zero();
        let u = d.cross(Vec3::Y).try_normalize().unwrap_or(Vec3::X) * t * 0.5;
        let v = d.cross(u).normalize_or_zero() * t * 0.5;
        let base = self.positions.len() as u32;
        for end in [a, b] {
            for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                self.positions.push(end + u * su + v * sv);
                self.uv.push([0.0, 0.0]);
            }
        }
        for k in 0..4u32 {
            let (p, q) = (base + k, base + (k + 1) % 4);
            self.triangles.push([p, q, p + 4]);
            self.triangles.push([q, q + 4, p + 4]);
        }
    }
}

/// A hand held up with the palm toward the camera: palm, four fingers, a thumb. Its
/// frame has the palm centre at the origin; `y` down.
pub fn hand(albedo: f32) -> PropMesh {
    let mut m = PropMesh {
        albedo,
        ..Default::default()
    };
    // Palm, and the forearm running down out of the frame.
    m.push_ellipsoid(
        Vec3::ZERO,
        Vec3::new(44.0, 52.0, 17.0),
        Vec3::Y,
        10,
        16,
        [0.0, 0.0],
    );
    m.push_ellipsoid(
        Vec3::new(4.0, 150.0, 12.0),
        Vec3::new(34.0, 120.0, 28.0),
        Vec3::Y,
        8,
        14,
        [0.25, 0.0],
    );
    // Four fingers rooted in the palm's top, slightly spread.
    for (k, x) in [-29.0f32, -10.0, 9.0, 27.0].into_iter().enumerate() {
        let len = [34.0, 41.0, 43.0, 37.0][k];
        let dir = Vec3::new(x * 0.006, -1.0, 0.0).normalize();
        let root = Vec3::new(x, -30.0, 2.0);
        m.push_ellipsoid(
            root + dir * (len * 0.85),
            Vec3::new(10.0, len, 9.0),
            dir,
            8,
            10,
            [0.25 * k as f32, 0.5],
        );
    }
    // The thumb, up and out from the palm's side.
    let dir = Vec3::new(-0.75, -0.66, -0.1).normalize();
    m.push_ellipsoid(
        Vec3::new(-38.0, 10.0, -4.0) + dir * 26.0,
        Vec3::new(10.5, 34.0, 10.5),
        dir,
        8,
        10,
        [0.0, 0.75],
    );
    m
}

/// One lens of a pair of glasses: a spherical front surface (the mirror that makes
/// glare) bounded by a rounded-rectangle outline, in the model frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lens {
    /// Centre of the front surface's sphere, behind the lens, mm.
    pub sphere_centre: Vec3,
    /// Radius of the front surface (base curve ≈ 4 dioptres), mm.
    pub sphere_radius: f32,
    /// The point of the lens in front of the pupil, mm.
    pub centre: Vec3,
    /// Half width and half height of the outline, mm.
    pub half_size: Vec2,
}

/// Distance from the cornea to the back of the lens, mm (the usual vertex distance).
pub const VERTEX_DISTANCE_MM: f32 = 13.0;

/// Pantoscopic tilt of the lenses, degrees: their lower edge sits nearer the cheek, so
/// a frontal face facing the camera sees the glare high on the lens, and a chin lifted
/// by about this much brings it onto the pupil.
pub const PANTOSCOPIC_DEG: f32 = 8.0;

/// A pair of glasses for eyes `[right, left]`: the frame mesh (model frame) and the two
/// lenses.
pub fn glasses(eyes: &[EyeModel; 2], albedo: f32) -> (PropMesh, [Lens; 2]) {
    let mut m = PropMesh {
        albedo,
        ..Default::default()
    };
    let half = Vec2::new(25.0, 17.0);
    let rim = 3.2;
    let lenses = eyes.map(|e| {
        let centre = e.centre - Vec3::new(0.0, 0.0, e.radius + VERTEX_DISTANCE_MM) + Vec3::new(0.0, 2.0, 0.0);
        let tilt = PANTOSCOPIC_DEG.to_radians();
        Lens {
            // The lens axis runs back and up from the lens: the front surface faces
            // slightly down.
            sphere_centre: centre + 130.0 * Vec3::new(0.0, -tilt.sin(), tilt.cos()),
            sphere_radius: 130.0,
            centre,
            half_size: half,
        }
    });
    let outline = |l: &Lens, grow: f32| -> Vec<Vec3> {
        (0..32)
            .map(|k| {
                let a = std::f32::consts::TAU * k as f32 / 32.0;
                // A superellipse: squarer than an ellipse, like a frame.
                let (c, s) = (a.cos(), a.sin());
                let x = c.signum() * c.abs().powf(0.6) * (l.half_size.x + grow);
                let y = s.signum() * s.abs().powf(0.6) * (l.half_size.y + grow);
                l.centre + Vec3::new(x, y, 0.0)
            })
            .collect()
    };
    for l in &lenses {
        m.push_band(&outline(l, rim), &outline(l, 0.0));
    }
    // Bridge between the rims, temples back toward the ears.
    let (r, l) = (&lenses[0], &lenses[1]);
    let y_top = -r.half_size.y * 0.55;
    m.push_bar(
        r.centre + Vec3::new(r.half_size.x + 1.0, y_top, 0.0),
        l.centre + Vec3::new(-l.half_size.x - 1.0, y_top, 0.0),
        3.0,
    );
    for (lens, side) in [(r, -1.0f32), (l, 1.0)] {
        let hinge = lens.centre + Vec3::new(side * (lens.half_size.x + rim), y_top, 1.0);
        m.push_bar(hinge, hinge + Vec3::new(side * 6.0, 4.0, 95.0), 3.5);
    }
    (m, lenses)
}

/// Where a convex spherical mirror (`centre`, `radius`) shows the image of a point
/// light at `light` to a camera at the origin: the surface point whose normal halves
/// the directions to the camera and to the light. For a light at the camera this is
/// where the line from the camera to the centre pierces the sphere — where a glint on
/// the cornea or a glare spot on a lens appears.
pub fn specular_point(centre: Vec3, radius: f32, light: Vec3) -> Vec3 {
    let to_cam = (-centre).normalize_or_zero();
    let to_light = (light - centre).normalize_or_zero();
    centre + (to_cam + to_light).normalize_or_zero() * radius
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_axis_specular_point_faces_the_camera() {
        let c = Vec3::new(30.0, 0.0, 600.0);
        let p = specular_point(c, 8.0, Vec3::ZERO);
        assert!(((p - c).length() - 8.0).abs() < 1e-4);
        // On the line from the camera to the centre.
        assert!(p.normalize().dot(c.normalize()) > 0.99999);
        // An off-axis light moves it toward the light.
        let q = specular_point(c, 8.0, Vec3::new(70.0, 0.0, 0.0));
        assert!(q.x > p.x);
    }

    #[test]
    fn props_are_well_formed() {
        let eye = EyeModel {
            centre: Vec3::new(-31.0, 0.0, 0.0),
            radius: 12.0,
            iris_radius: 6.0,
            pupil_radius: 2.8,
            pupil_vertex: 0,
        };
        let eyes = [
            eye,
            EyeModel {
                centre: Vec3::new(31.0, 0.0, 0.0),
                ..eye
            },
        ];
        for m in [hand(0.5), glasses(&eyes, 0.1).0] {
            assert_eq!(m.positions.len(), m.uv.len());
            let n = m.positions.len() as u32;
            assert!(m.triangles.iter().flatten().all(|&i| i < n));
            assert!(m.positions.iter().all(|p| p.is_finite()));
        }
        let (_, lenses) = glasses(&eyes, 0.1);
        assert!(lenses[0].centre.z < eyes[0].centre.z - eye.radius);
    }
}
