//! The camera: a portrait framing of the avatar and its view-projection matrix, pure
//! CPU functions.
//!
//! The model frame of [`facecast_protocol::pose`] is already camera-like (`x` right, `y`
//! down, `z` away from the viewer), so the camera sits on the model's `−z` side looking
//! along `+z`. The matrix maps to wgpu's clip space (`y` up, depth in `0..1`), hence the
//! sign flip of `y`. The head turns about its eye-corner centroid in the animation; the
//! framing stays put, so a turned head turns in place (the source's image translation
//! and scale are not applied: the receiver shows a portrait, not the sender's camera).

use glam::{Mat4, Vec3, Vec4};

/// Where the camera looks and how much it shows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Framing {
    /// The point at the centre of the picture, model frame.
    pub center: Vec3,
    /// Half the height shown at the centre's depth, avatar units.
    pub half_height: f32,
    /// Half the width the subject needs at the centre's depth, avatar units.
    pub half_width: f32,
    /// Distance from the camera to the centre, avatar units.
    pub distance: f32,
}

/// The fraction of the picture's height left free around the head.
const MARGIN: f32 = 1.12;

/// Camera distance in head heights: a portrait lens, little perspective distortion.
const DISTANCE_IN_HEIGHTS: f32 = 4.0;

impl Framing {
    /// A framing that shows the whole of `positions` (the neutral avatar), centred on
    /// their bounding box, with a margin. `None` for no or non-finite positions.
    pub fn fit(positions: &[Vec3]) -> Option<Framing> {
        let (lo, hi) = positions.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        if !(lo.is_finite() && hi.is_finite()) {
            return None;
        }
        let size = hi - lo;
        let height = size.y.max(size.x).max(1e-6);
        Some(Framing {
            center: (lo + hi) / 2.0,
            half_height: size.y.max(1e-6) / 2.0 * MARGIN,
            half_width: size.x.max(1e-6) / 2.0 * MARGIN,
            distance: DISTANCE_IN_HEIGHTS * height,
        })
    }

    /// The camera's position, model frame.
    pub fn eye(&self) -> Vec3 {
        self.center - Vec3::Z * self.distance
    }

    /// The view-projection matrix for a target of `aspect` = width / height: the
    /// subject fits both ways.
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        let aspect = if aspect.is_finite() && aspect > 0.0 {
            aspect
        } else {
            1.0
        };
        let half_h = self.half_height.max(self.half_width / aspect);
        let f = self.distance / half_h;
        let near = self.distance * 0.25;
        let far = self.distance * 4.0;
        let a = far / (far - near);
        let b = -far * near / (far - near);
        let proj = Mat4::from_cols(
            Vec4::new(f / aspect, 0.0, 0.0, 0.0),
            Vec4::new(0.0, -f, 0.0, 0.0),
            Vec4::new(0.0, 0.0, a, 1.0),
            Vec4::new(0.0, 0.0, b, 0.0),
        );
        proj * Mat4::from_translation(-self.eye())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn clip(m: Mat4, p: Vec3) -> Vec3 {
        let c = m * p.extend(1.0);
        c.truncate() / c.w
    }

    fn box_points() -> Vec<Vec3> {
        vec![Vec3::new(-80.0, -120.0, -40.0), Vec3::new(80.0, 110.0, 90.0)]
    }

    #[test]
    fn the_centre_is_in_the_middle_and_up_is_up() {
        let f = Framing::fit(&box_points()).unwrap();
        assert_eq!(f.center, Vec3::new(0.0, -5.0, 25.0));
        let m = f.view_projection(4.0 / 3.0);
        let c = clip(m, f.center);
        assert!(c.x.abs() < 1e-5 && c.y.abs() < 1e-5, "{c}");
        assert!(c.z > 0.0 && c.z < 1.0);
        // Model y points down, clip y up; model x right stays right.
        assert!(clip(m, f.center - Vec3::Y * 50.0).y > 0.1);
        assert!(clip(m, f.center + Vec3::X * 50.0).x > 0.1);
        // Nearer is smaller depth.
        assert!(clip(m, f.center - Vec3::Z * 30.0).z < c.z);
    }

    #[test]
    fn the_subject_fits_with_a_margin_in_any_aspect() {
        let f = Framing::fit(&box_points()).unwrap();
        for aspect in [0.5, 1.0, 4.0 / 3.0, 2.0] {
            let m = f.view_projection(aspect);
            for p in [Vec3::new(-80.0, -120.0, 25.0), Vec3::new(80.0, 110.0, 25.0)] {
                let c = clip(m, p);
                assert!(c.x.abs() < 0.95 && c.y.abs() < 0.95, "{aspect}: {c}");
            }
            // And fills it one way: the box's extreme reaches past 80 %.
            let top = clip(m, Vec3::new(0.0, -120.0, 25.0)).y;
            let side = clip(m, Vec3::new(80.0, 0.0, 25.0)).x;
            assert!(top > 0.8 || side > 0.8, "{aspect}: {top} {side}");
        }
    }

    #[test]
    fn nothing_to_frame_is_none() {
        assert!(Framing::fit(&[]).is_none());
        assert!(Framing::fit(&[Vec3::new(f32::NAN, 0.0, 0.0)]).is_none());
    }
}
