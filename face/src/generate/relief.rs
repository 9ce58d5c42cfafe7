//! The face's relief: smooth bumps and hollows added to the base head shape (brow
//! ridge, eye sockets, cheekbones, temples, nose, chin), in millimetres toward the camera.

use super::rows::Dims;
use crate::mathx::{bump, lerp, smoothstep};
use crate::shape::ShapeParams;

/// Forward relief of the face (mm toward the camera) at frontal `(x, y)`: brow ridge,
/// eye sockets, cheekbones, temples, nose and chin.
pub(super) fn relief(p: &ShapeParams, d: &Dims, x: f32, y: f32) -> f32 {
    let ax = x.abs();
    let mut f = 4.0 * bump(y - (d.brow_y + 3.0), 7.0) * (1.0 - smoothstep(40.0, 68.0, ax));
    f -= 6.5 * bump(ax - d.eye_x, d.half_eye * 1.05) * bump(y + 1.0, 10.0);
    f += 5.0 * bump(ax - (d.eye_x + 8.0), 16.0) * bump(y - 24.0, 13.0);
    f -= 4.0 * bump(ax - 62.0, 10.0) * bump(y + 25.0, 18.0);
    f += nose(p, d, x, y);
    f += p.chin_projection * bump(x, 16.0) * bump(y - (d.chin_y - 12.0), 11.0);
    f
}

fn nose(p: &ShapeParams, d: &Dims, x: f32, y: f32) -> f32 {
    let (n, t, s) = (d.nasion_y, d.tip_y, d.sn_y);
    let proj = p.nose_projection;
    let nw = p.nose_width;
    let (prof, sig) = if y < n {
        (4.0 * bump(y - n, 6.0), 6.0)
    } else if y < t {
        let u = (y - n) / (t - n);
        (lerp(4.0, proj, u.powf(1.6)), lerp(5.5, 0.2 * nw, u))
    } else if y < s {
        let u = (y - t) / (s - t);
        (lerp(proj, 3.0, u * u), 0.2 * nw + 0.05 * nw * u)
    } else {
        (3.0 * bump(y - s, 3.0), 0.25 * nw)
    };
    let ala = 7.0 * bump(x.abs() - 0.34 * nw, 0.11 * nw) * bump(y - (s - 5.5), 5.0);
    // A rounded, flat-topped cross-section rather than a ridge.
    let u = (x / (1.15 * sig)).abs();
    prof * (-u.powf(2.6)).exp() + ala
}
