//! Triangle rasterization with a z-buffer into one field.
//!
//! The rasterizer is purely geometric: it writes, per pixel, the depth, the id of the
//! nearest triangle and two barycentric weights. Shading runs afterwards over the
//! visible pixels only (deferred shading), so each pixel is shaded once and any
//! per-vertex attribute can be interpolated from the id and the weights.
//!
//! A field holds every other row of the frame: field row `r` of parity `p` is frame row
//! `2r + p`. Callers give vertices in frame pixels and the parity; pixel centres sit at
//! integer coordinates (see [`crate::camera`]). Edges follow a top-left fill rule, so
//! two triangles sharing an edge never both cover, nor both miss, a pixel on it.

/// The id of a pixel no triangle covers.
pub const NO_TRIANGLE: u32 = u32::MAX;

/// A vertex in frame pixels plus its camera depth in mm (smaller is nearer).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ScreenVertex {
    /// Column, pixels.
    pub x: f32,
    /// Row of the full frame, pixels.
    pub y: f32,
    /// Camera depth, mm.
    pub z: f32,
}

/// Per-pixel output of the rasterizer for one field.
#[derive(Clone, Debug)]
pub struct FieldTarget {
    /// Width in pixels.
    pub width: usize,
    /// Rows in this field.
    pub rows: usize,
    /// 0 for the even field, 1 for the odd field.
    pub parity: usize,
    /// Depth of the nearest surface, mm; `f32::INFINITY` where nothing was drawn.
    pub depth: Vec<f32>,
    /// Triangle id of the nearest surface, [`NO_TRIANGLE`] where nothing was drawn.
    pub id: Vec<u32>,
    /// Barycentric weights of the triangle's second and third vertex.
    pub bary: Vec<[f32; 2]>,
}

impl FieldTarget {
    /// An empty field of a `width × frame_height` frame.
    pub fn new(width: usize, frame_height: usize, parity: usize) -> FieldTarget {
        let rows = (frame_height + 1 - parity) / 2;
        let n = width * rows;
        FieldTarget {
            width,
            rows,
            parity,
            depth: vec![f32::INFINITY; n],
            id: vec![NO_TRIANGLE; n],
            bary: vec![[0.0; 2]; n],
        }
    }

    /// Forget everything drawn.
    pub fn clear(&mut self) {
        self.depth.fill(f32::INFINITY);
        self.id.fill(NO_TRIANGLE);
    }

    /// The frame row of field row `r`.
    pub fn frame_row(&self, r: usize) -> usize {
        2 * r + self.parity
    }

    /// The field index of the pixel nearest frame coordinate `(x, y)` whose row belongs
    /// to this field, or `None` outside.
    pub fn nearest(&self, x: f32, y: f32) -> Option<usize> {
        let c = x.round();
        let r = ((y - self.parity as f32) / 2.0).round();
        (c >= 0.0 && r >= 0.0 && (c as usize) < self.width && (r as usize) < self.rows)
            .then(|| r as usize * self.width + c as usize)
    }

    /// Draw triangles; triangle `k` gets id `id_base + k`. Degenerate triangles and
    /// triangles with a vertex behind the camera (non-finite coordinates) are skipped;
    /// with `cull`, so are triangles facing away from the camera — those whose
    /// outward normal `(b − a) × (c − a)` points away, i.e. that run clockwise on screen
    /// (positive area with `y` down) — which is right for closed, outward-wound
    /// meshes and halves the work.
    pub fn draw(&mut self, verts: &[ScreenVertex], tris: &[[u32; 3]], id_base: u32, cull: bool) {
        let p = self.parity as f32;
        for (k, t) in tris.iter().enumerate() {
            let (Some(a), Some(b), Some(c)) = (
                verts.get(t[0] as usize),
                verts.get(t[1] as usize),
                verts.get(t[2] as usize),
            ) else {
                continue;
            };
            // Into field coordinates: rows halve.
            let fa = [a.x, (a.y - p) * 0.5, a.z];
            let fb = [b.x, (b.y - p) * 0.5, b.z];
            let fc = [c.x, (c.y - p) * 0.5, c.z];
            if cull && (fb[0] - fa[0]) * (fc[1] - fa[1]) - (fb[1] - fa[1]) * (fc[0] - fa[0]) >= 0.0 {
                continue;
            }
            self.triangle(fa, fb, fc, id_base + k as u32);
        }
    }

    fn triangle(&mut self, a: [f32; 3], b: [f32; 3], c: [f32; 3], id: u32) {
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if !area.is_finite() || area.abs() < 1e-12 {
            return;
        }
        // Counter-clockwise in y-down coordinates is positive area; flip the others so
        // the edge tests below have one sign. The barycentric roles stay with the
        // original vertices.
        let (b, c, swapped) = if area < 0.0 { (c, b, true) } else { (b, c, false) };
        let area = area.abs();
        // Clamp first, then round: the values are then small and non-negative, and
        // truncation is a cheap floor (no libm call without SSE4.1).
        let (wmax, rmax) = (self.width as f32 - 1.0, self.rows as f32 - 1.0);
        let xmin = ceil_pos(a[0].min(b[0]).min(c[0]).clamp(0.0, wmax + 1.0));
        let xmax = a[0].max(b[0]).max(c[0]).min(wmax);
        let ymin = ceil_pos(a[1].min(b[1]).min(c[1]).clamp(0.0, rmax + 1.0));
        let ymax = a[1].max(b[1]).max(c[1]).min(rmax);
        if xmax < 0.0 || ymax < 0.0 {
            return;
        }
        let (xmax, ymax) = ((xmax as usize) as f32, (ymax as usize) as f32);
        if xmin > xmax || ymin > ymax {
            return;
        }
        // Edge function of edge (p, q) at point s; ≥ 0 inside.
        let inv = 1.0 / area;
        let edge = |p: [f32; 3], q: [f32; 3]| {
            let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
            // Top-left rule: a top edge (horizontal, going left... in this winding
            // dy == 0 && dx < 0) or a left edge (dy < 0) owns its pixels.
            let owns = (dy == 0.0 && dx > 0.0) || dy < 0.0;
            (dx, dy, p, if owns { 0.0 } else { f32::EPSILON })
        };
        // w_a is the weight of a: edge b -> c, etc.
        let ea = edge(b, c);
        let eb = edge(c, a);
        let ec = edge(a, b);
        let eval = |e: &(f32, f32, [f32; 3], f32), x: f32, y: f32| e.0 * (y - e.2[1]) - e.1 * (x - e.2[0]);
        let (x0, x1, y0, y1) = (xmin as usize, xmax as usize, ymin as usize, ymax as usize);
        for y in y0..=y1 {
            let fy = y as f32;
            let row = y * self.width;
            let mut wa = eval(&ea, x0 as f32, fy);
            let mut wb = eval(&eb, x0 as f32, fy);
            let mut wc = eval(&ec, x0 as f32, fy);
            // d/dx of the edge function is -dy.
            let (sa, sb, sc) = (-ea.1, -eb.1, -ec.1);
            for x in x0..=x1 {
                if wa >= ea.3 && wb >= eb.3 && wc >= ec.3 {
                    let (la, lb, lc) = (wa * inv, wb * inv, wc * inv);
                    let z = la * a[2] + lb * b[2] + lc * c[2];
                    let i = row + x;
                    if z < self.depth[i] {
                        self.depth[i] = z;
                        self.id[i] = id;
                        self.bary[i] = if swapped { [lc, lb] } else { [lb, lc] };
                    }
                }
                wa += sa;
                wb += sb;
                wc += sc;
            }
        }
    }
}

/// `ceil` of a non-negative value below 2³¹.
#[inline]
fn ceil_pos(x: f32) -> f32 {
    let t = (x as u32) as f32;
    if t < x { t + 1.0 } else { t }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f32, y: f32, z: f32) -> ScreenVertex {
        ScreenVertex { x, y, z }
    }

    /// A square of two triangles covers each pixel of its interior exactly once and the
    /// pixel count matches its area.
    #[test]
    fn shared_edges_cover_once() {
        // Integer corners put pixel centres exactly on every edge, the hard case.
        let verts = [
            v(2.0, 2.0, 10.0),
            v(12.0, 2.0, 10.0),
            v(12.0, 22.0, 10.0),
            v(2.0, 22.0, 10.0),
        ];
        for parity in 0..2 {
            let mut t = FieldTarget::new(20, 30, parity);
            let mut count = vec![0u32; t.id.len()];
            for (k, tri) in [[0u32, 1, 2], [0, 2, 3]].iter().enumerate() {
                t.clear();
                t.draw(&verts, std::slice::from_ref(tri), k as u32, false);
                for (c, &id) in count.iter_mut().zip(&t.id) {
                    *c += (id != NO_TRIANGLE) as u32;
                }
            }
            assert!(count.iter().all(|&c| c <= 1));
            // Half-open coverage: 10 columns and the 20 frame rows of one end, of this parity.
            let rows = (2..22).filter(|y| y % 2 == parity).count() as u32;
            assert_eq!(count.iter().sum::<u32>(), 10 * rows);
        }
    }

    #[test]
    fn nearer_wins_and_barycentrics_interpolate() {
        let mut t = FieldTarget::new(40, 40, 1);
        let far = [v(0.0, 0.0, 100.0), v(39.0, 0.0, 100.0), v(0.0, 39.0, 100.0)];
        let near = [v(0.0, 0.0, 50.0), v(0.0, 39.0, 50.0), v(39.0, 0.0, 50.0)];
        t.draw(&far, &[[0, 1, 2]], 0, false);
        t.draw(&near, &[[0, 1, 2]], 1, false);
        let i = t.nearest(10.0, 11.0).unwrap();
        assert_eq!(t.id[i], 1);
        assert!((t.depth[i] - 50.0).abs() < 1e-3);
        // Pixel (10, 11): weight of vertex 1 (0, 39) is 11/39, of vertex 2 (39, 0) 10/39.
        let [b1, b2] = t.bary[i];
        assert!(
            (b1 - 11.0 / 39.0).abs() < 1e-5 && (b2 - 10.0 / 39.0).abs() < 1e-5,
            "{b1} {b2}"
        );
        assert_eq!(t.frame_row(5), 11);
    }

    #[test]
    fn culling_drops_the_back_face_only() {
        // Seen from the camera (y down), a -> b -> c counter-clockwise on screen faces
        // the camera when its normal (b - a) x (c - a) points to -z.
        let front = [v(2.0, 2.0, 10.0), v(2.0, 12.0, 10.0), v(12.0, 2.0, 10.0)];
        let n = glam::Vec3::new(0.0, 10.0, 0.0).cross(glam::Vec3::new(10.0, 0.0, 0.0));
        assert!(n.z < 0.0);
        let mut t = FieldTarget::new(16, 16, 0);
        t.draw(&front, &[[0, 1, 2]], 0, true);
        assert!(t.id.contains(&0));
        t.clear();
        t.draw(&front, &[[0, 2, 1]], 0, true);
        assert!(t.id.iter().all(|&i| i == NO_TRIANGLE));
    }

    #[test]
    fn off_screen_and_degenerate_are_safe() {
        let mut t = FieldTarget::new(10, 10, 0);
        let verts = [
            v(-1e9, -5.0, 1.0),
            v(1e9, 3.0, 1.0),
            v(f32::NAN, 4.0, 1.0),
            v(5.0, 5.0, 1.0),
        ];
        t.draw(&verts, &[[0, 1, 2], [0, 1, 3], [3, 3, 3], [0, 1, 99]], 0, false);
        assert!(t.depth.iter().all(|d| !d.is_nan()));
    }
}
