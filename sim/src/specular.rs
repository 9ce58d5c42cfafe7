//! Specular spots and lenses drawn into a field's radiance: corneal glints, glare on
//! glasses, and the lenses' slight darkening of what is seen through them.
//!
//! A glint or glare spot is the mirror image of an LED in a curved surface
//! ([`crate::props::specular_point`]); it is drawn where nothing nearer hides it — a
//! glint only where its eyeball is what the camera sees, so a lid covers it.

use glam::{Vec2, Vec3};

use crate::camera::Camera;
use crate::head::{HeadModel, Placement, TriKind};
use crate::props::Lens;
use crate::raster::FieldTarget;

/// A saturated spot: a glint on the cornea or a glare spot on a lens.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spot {
    /// Centre in frame pixels.
    pub at: Vec2,
    /// Radius in pixels (Gaussian sigma for glints, disc radius for glare).
    pub radius: f32,
    /// Peak radiance.
    pub peak: f32,
    /// Camera depth of the spot, mm (it is hidden behind anything nearer).
    pub z: f32,
    /// Glare disc (true) or small Gaussian glint (false).
    pub disc: bool,
    /// For a glint, the eye it is on: it shows only where that eyeball is what the
    /// camera sees (not on a lid that covers it).
    pub eye: Option<u8>,
}

/// The pixels `(column, field row, frame row)` of `target` inside a frame bbox
/// `[x0, y0, x1, y1]`.
fn field_pixels(target: &FieldTarget, bb: [f32; 4]) -> impl Iterator<Item = (usize, usize, usize)> + use<> {
    let (w, rows, parity) = (target.width, target.rows, target.parity);
    let x0 = bb[0].floor().max(0.0) as usize;
    let x1 = (bb[2].ceil().max(0.0) as usize).min(w.saturating_sub(1));
    let r0 = ((bb[1] - parity as f32) / 2.0).floor().max(0.0) as usize;
    let r1 = ((((bb[3] - parity as f32) / 2.0).ceil().max(0.0)) as usize).min(rows.saturating_sub(1));
    (r0..=r1).flat_map(move |r| (x0..=x1).map(move |x| (x, r, 2 * r + parity)))
}

/// Add spot `s` to `radiance` (laid out like `target`) where nothing nearer hides it.
pub fn draw_spot(target: &FieldTarget, head: &HeadModel, radiance: &mut [f32], s: &Spot) {
    let reach = if s.disc {
        s.radius + 1.5
    } else {
        3.0 * s.radius + 1.0
    };
    let bb = [s.at.x - reach, s.at.y - reach, s.at.x + reach, s.at.y + reach];
    for (x, r, fy) in field_pixels(target, bb) {
        let i = r * target.width + x;
        let shown = match s.eye {
            Some(e) => {
                let id = target.id[i] as usize;
                id < head.triangles.len() && head.tri_kind[id] == TriKind::Eye(e)
            }
            None => target.depth[i] >= s.z - 3.0,
        };
        if !shown {
            continue;
        }
        let d = Vec2::new(x as f32, fy as f32).distance(s.at);
        let k = if s.disc {
            ((s.radius + 0.5 - d).clamp(0.0, 1.0)) * (1.0 - 0.3 * (d / s.radius.max(0.5)).min(1.0))
        } else {
            (-(d * d) / (2.0 * s.radius * s.radius)).exp()
        };
        radiance[i] += s.peak * k;
    }
}

/// Darken what is seen through the lenses: near infrared passes about 92 % of the
/// way through each time, twice (light in, light out).
pub fn dim_lenses(
    target: &FieldTarget,
    cam: &Camera,
    lenses: &[Lens],
    place: &Placement,
    radiance: &mut [f32],
) {
    for lens in lenses {
        let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)].map(|(sx, sy)| {
            cam.project(
                place.apply(lens.centre + Vec3::new(sx * lens.half_size.x, sy * lens.half_size.y, 0.0)),
            )
        });
        let Some(bb) = bbox(&corners) else { continue };
        let normal = place.rotation * Vec3::NEG_Z;
        let c = place.apply(lens.centre);
        for (x, r, fy) in field_pixels(target, bb) {
            let i = r * target.width + x;
            let dir = cam.ray(Vec2::new(x as f32, fy as f32));
            // Ray–plane intersection with the lens plane.
            let denom = dir.dot(normal);
            if denom.abs() < 1e-6 {
                continue;
            }
            let p = dir * (c.dot(normal) / denom);
            if p.z < target.depth[i] && in_lens(lens, place, p) {
                radiance[i] *= 0.85;
            }
        }
    }
}

/// Whether camera-frame point `p` (on or near the lens) lies within the lens outline.
pub fn in_lens(lens: &Lens, place: &Placement, p: Vec3) -> bool {
    let local = place.rotation.transpose() * (p - place.translation) - lens.centre;
    let (x, y) = (local.x / lens.half_size.x, local.y / lens.half_size.y);
    // The superellipse of the frame's inner outline (exponent 1/0.6).
    let e = 1.0 / 0.6;
    x.abs().powf(e) + y.abs().powf(e) <= 1.0
}

fn bbox(points: &[Option<Vec2>]) -> Option<[f32; 4]> {
    let mut bb = [f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY];
    for p in points {
        let p = (*p)?;
        bb = [bb[0].min(p.x), bb[1].min(p.y), bb[2].max(p.x), bb[3].max(p.y)];
    }
    Some(bb)
}
