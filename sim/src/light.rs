//! The active illuminator: two concentric LED rings around the lens.
//!
//! Both rings sit around the lens, so the light comes from (nearly) the camera's
//! position. Irradiance falls with the square of the distance and with the LEDs' beam
//! profile off the optical axis; a surface returns `albedo · cos(incidence)` of it
//! (Lambert). The inner ring is on the optical axis — the retina retro-reflects it back
//! into the lens, so pupils look bright in its field — while the outer ring is far
//! enough off axis that the retro-reflection misses the lens (dark pupils). Radiance is
//! in units where a surface of albedo 1 facing the camera at [`REFERENCE_MM`] on the
//! axis returns 1.

use glam::Vec3;

/// The distance at which irradiance is 1.
pub const REFERENCE_MM: f32 = 600.0;

/// Radius of the outer LED ring, mm. The inner ring is treated as a point on the axis.
pub const OUTER_RING_MM: f32 = 70.0;

/// The beam profile: relative irradiance at `cos_axis`, the cosine of the angle between
/// the optical axis and the direction to the point (LEDs of about ±30° half power).
#[inline]
pub fn beam(cos_axis: f32) -> f32 {
    let c2 = cos_axis * cos_axis;
    c2 * c2 * c2
}

/// Irradiance factor at camera-frame point `p`: inverse-square falloff times the beam.
#[inline]
pub fn falloff(p: Vec3) -> f32 {
    let d2 = p.length_squared().max(1.0);
    let cos_axis = p.z / d2.sqrt();
    REFERENCE_MM * REFERENCE_MM / d2 * beam(cos_axis)
}

/// Lambertian radiance of a surface point `p` with unit normal `n` and `albedo`, under
/// the inner ring (`outer = false`) or the outer ring (four LEDs on a circle of
/// [`OUTER_RING_MM`], averaged).
#[inline]
pub fn lambert(p: Vec3, n: Vec3, albedo: f32, outer: bool) -> f32 {
    if !outer {
        let l = -p.normalize_or_zero();
        return albedo * n.dot(l).max(0.0) * falloff(p);
    }
    let mut sum = 0.0;
    for s in [
        Vec3::new(OUTER_RING_MM, 0.0, 0.0),
        Vec3::new(-OUTER_RING_MM, 0.0, 0.0),
        Vec3::new(0.0, OUTER_RING_MM, 0.0),
        Vec3::new(0.0, -OUTER_RING_MM, 0.0),
    ] {
        let l = (s - p).normalize_or_zero();
        sum += n.dot(l).max(0.0);
    }
    albedo * 0.25 * sum * falloff(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn falloff_is_inverse_square_on_axis() {
        let a = falloff(Vec3::new(0.0, 0.0, 600.0));
        let b = falloff(Vec3::new(0.0, 0.0, 1200.0));
        assert!((a - 1.0).abs() < 1e-6 && (b - 0.25).abs() < 1e-6);
        let off = falloff(Vec3::new(300.0, 0.0, 600.0 * 0.0 + 520.0));
        assert!(off < 1.0);
    }

    #[test]
    fn rings_light_a_facing_surface_alike() {
        let p = Vec3::new(0.0, 0.0, 600.0);
        let n = Vec3::new(0.0, 0.0, -1.0);
        let inner = lambert(p, n, 0.5, false);
        let outer = lambert(p, n, 0.5, true);
        assert!((inner - 0.5).abs() < 1e-5);
        assert!((outer / inner - 1.0).abs() < 0.01, "{outer}");
        // A surface turned away is dark.
        assert_eq!(lambert(p, -n, 0.5, false), 0.0);
    }
}
