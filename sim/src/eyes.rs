//! The eyeball shader: sclera, iris and pupil from the sphere, and the bright pupil.
//!
//! Eye pixels are shaded analytically rather than from the mesh's pupil polygon: the
//! view ray meets the eyeball sphere, and the angle of that point from the gaze axis
//! decides between pupil, iris and sclera, with edges softened over about half a pixel.
//! The pupil is where it really is on the ball, so its centroid is the truth point to
//! within a fraction of a pixel. Under the on-axis ring the pupil returns the light the
//! retina scatters back along the axis (the bright pupil; paper section 2.1, and Haro
//! et al., the paper's reference 15); it weakens as the eye turns away from the camera. Under the off-axis
//! ring the retro-reflection misses the lens and the pupil is dark.

use glam::Vec3;

use crate::light::{falloff, lambert};

/// Radiance of the retro-reflection of a pupil facing the camera at the reference
/// distance (where a white Lambertian surface would return 1).
pub const RETRO_RADIANCE: f32 = 0.8;

/// An eyeball as seen in one field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyeView {
    /// Centre, camera frame, mm.
    pub centre: Vec3,
    /// Unit gaze axis, camera frame.
    pub gaze: Vec3,
    /// Ball radius, mm.
    pub radius: f32,
    /// Angular radius of the pupil seen from the ball centre, radians.
    pub pupil_angle: f32,
    /// Angular radius of the iris, radians.
    pub iris_angle: f32,
    /// Angular softness of the edges (half a pixel), radians.
    pub edge: f32,
}

impl EyeView {
    /// A view of a ball of `radius` with pupil and iris radii in mm, `px_per_mm` the
    /// local image scale (for the edge softness).
    pub fn new(
        centre: Vec3,
        gaze: Vec3,
        radius: f32,
        pupil_mm: f32,
        iris_mm: f32,
        px_per_mm: f32,
    ) -> EyeView {
        EyeView {
            centre,
            gaze,
            radius,
            pupil_angle: (pupil_mm / radius).clamp(0.0, 1.0).asin(),
            iris_angle: (iris_mm / radius).clamp(0.0, 1.0).asin(),
            edge: 0.5 / (px_per_mm * radius).max(1e-3),
        }
    }

    /// The pupil centre on the ball, camera frame.
    pub fn pupil_centre(&self) -> Vec3 {
        self.centre + self.gaze * self.radius
    }

    /// Where the ray `dir` (from the camera at the origin) meets the ball, or `None`.
    pub fn hit(&self, dir: Vec3) -> Option<Vec3> {
        let a = dir.length_squared();
        let b = -2.0 * dir.dot(self.centre);
        let c = self.centre.length_squared() - self.radius * self.radius;
        let disc = b * b - 4.0 * a * c;
        (disc >= 0.0).then(|| dir * ((-b - disc.sqrt()) / (2.0 * a)))
    }
}

fn smooth(edge0: f32, edge1: f32, x: f32) -> f32 {
    let s = ((x - edge0) / (edge1 - edge0)).clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// Radiance of the eyeball point `p` (camera frame) of `eye`, under the inner ring
/// (`outer == false`, bright pupil) or the outer ring.
pub fn shade(eye: &EyeView, p: Vec3, sclera: f32, iris: f32, pupil: f32, outer: bool) -> f32 {
    let q = (p - eye.centre).normalize_or_zero();
    let theta = q.dot(eye.gaze).clamp(-1.0, 1.0).acos();
    let w_pupil = smooth(eye.pupil_angle + eye.edge, eye.pupil_angle - eye.edge, theta);
    let w_iris = smooth(eye.iris_angle + eye.edge, eye.iris_angle - eye.edge, theta);
    let sclera_v = lambert(p, q, sclera, outer);
    // The iris darkens toward its rim (the limbal ring).
    let limbus = 1.0 - 0.35 * smooth(eye.iris_angle * 0.6, eye.iris_angle, theta);
    let iris_v = lambert(p, q, iris * limbus, outer);
    let pupil_v = if outer {
        lambert(p, q, pupil, true)
    } else {
        let facing = eye.gaze.dot(-p.normalize_or_zero()).max(0.0);
        let f2 = facing * facing;
        RETRO_RADIANCE * falloff(p) * f2 * f2 + lambert(p, q, pupil, false)
    };
    w_pupil * pupil_v + (1.0 - w_pupil) * (w_iris * iris_v + (1.0 - w_iris) * sclera_v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pupil_is_bright_only_on_axis() {
        let c = Vec3::new(0.0, 0.0, 612.0);
        let eye = EyeView::new(c, Vec3::new(0.0, 0.0, -1.0), 12.0, 2.8, 5.8, 1.7);
        let p = eye.hit(Vec3::new(0.0, 0.0, 1.0)).unwrap();
        assert!((p.z - 600.0).abs() < 1e-3);
        let bright = shade(&eye, p, 0.75, 0.35, 0.04, false);
        let dark = shade(&eye, p, 0.75, 0.35, 0.04, true);
        assert!(bright > 0.7 && dark < 0.06, "{bright} {dark}");
        // The sclera looks the same under both rings.
        let s = eye.hit(Vec3::new(8.0 / 600.0, 0.0, 1.0)).unwrap();
        let (a, b) = (
            shade(&eye, s, 0.75, 0.35, 0.04, false),
            shade(&eye, s, 0.75, 0.35, 0.04, true),
        );
        assert!((a - b).abs() < 0.03 * a, "{a} {b}");
        // A gaze turned 40° away dims the retro-reflection.
        let turned = EyeView {
            gaze: Vec3::new(0.643, 0.0, -0.766),
            ..eye
        };
        let q = turned.pupil_centre();
        assert!(shade(&turned, q, 0.75, 0.35, 0.04, false) < 0.5 * bright);
        assert!(eye.hit(Vec3::new(1.0, 0.0, 1.0)).is_none());
    }
}
