//! The parametric head generator: a skin grid of rings around the head (dense on the
//! face), opened at the eyes, the mouth and the neck, with eyeballs and a mouth cavity.
//!
//! The grid's topology is the same for every subject: rows are horizontal rings from
//! the crown to the neck cut, columns run from the front midline (`θ = 0`) round both
//! sides to the back. Rows and columns are placed on the features (the lid lines, the
//! lip line, the brows, the nostrils), so every feature vertex is a grid vertex whose
//! index does not depend on the subject.

mod annotate;
mod relief;
mod rows;
mod spheres;

use std::f32::consts::PI;

use facecast_protocol::points::{NUM_POINTS, PointId};
use glam::{Mat3, Vec2, Vec3};

use crate::head::{EyeLids, Eyeball, Head, LipLines, Surface, SurfaceKind};
use crate::material::Material;
use crate::mathx::{bump, lerp, smoothstep};
use crate::normals::vertex_normals;
use crate::region::{Half, Region, Side};
use crate::rig::{LidEntry, Rig};
use crate::shape::ShapeParams;
use relief::relief;
use rows::{Dims, Row, Tag};

/// Half-columns: 0 is the front midline, `H` the back midline.
const H: usize = 22;
/// Columns around the head.
const NC: usize = 2 * H;
/// Half-columns laid out on face features (0..=FRONT); the rest are spread evenly.
const FRONT: usize = 11;
/// Superellipse exponent of the ring cross-sections (flatter than an ellipse at the front).
const E: f32 = 0.8;
/// Column of the inner and outer eye corners and of the mouth corners.
const EYE_IN: i32 = 3;
const EYE_OUT: i32 = 8;
const MOUTH: i32 = 6;

/// Grid column of signed half-column `h` (negative = subject's right, `x < 0`).
fn col(h: i32) -> usize {
    if h >= 0 { h as usize } else { NC - (-h) as usize }
}

/// Signed half-column of grid column `i`.
fn half_col(i: usize) -> i32 {
    if i <= H { i as i32 } else { i as i32 - NC as i32 }
}

struct Grid {
    rows: Vec<Row>,
}

impl Grid {
    fn row(&self, tag: Tag) -> usize {
        self.rows
            .iter()
            .position(|r| r.tag == tag)
            .expect("every tag the generator uses exists")
    }
}

fn theta_of_x(x: f32, a: f32) -> f32 {
    (x / a).clamp(0.0, 0.97).powf(1.0 / E).asin()
}

/// Indices of the tagged rows the generator places features on.
pub(crate) struct RowIx {
    pub lu: usize,
    pub ll: usize,
    pub mu: usize,
    pub ml: usize,
    pub ub: usize,
    pub lb: usize,
    pub bt: usize,
    pub bm: usize,
    pub bb: usize,
    pub f0: usize,
    pub b1: usize,
    pub b2: usize,
    pub nos: usize,
    pub sn: usize,
    pub ph0: usize,
    pub c0: usize,
    pub cb: usize,
    pub hair: usize,
    pub fh4: usize,
}

impl RowIx {
    fn new(grid: &Grid) -> RowIx {
        let bt = grid.row(Tag::BrowTop);
        RowIx {
            lu: grid.row(Tag::LidUpper),
            ll: grid.row(Tag::LidLower),
            mu: grid.row(Tag::MouthUpper),
            ml: grid.row(Tag::MouthLower),
            ub: grid.row(Tag::UpperBorder),
            lb: grid.row(Tag::LowerBorder),
            bt: grid.row(Tag::BrowTop),
            bm: grid.row(Tag::BrowMid),
            bb: grid.row(Tag::BrowBottom),
            f0: grid.row(Tag::Fold(0)),
            b1: grid.row(Tag::Below(1)),
            b2: grid.row(Tag::Below(2)),
            nos: grid.row(Tag::Nostril),
            sn: grid.row(Tag::Subnasale),
            ph0: grid.row(Tag::Philtrum(0)),
            c0: grid.row(Tag::Chin(0)),
            cb: grid.row(Tag::ChinBottom),
            hair: grid.row(Tag::Hairline),
            fh4: bt - 1,
        }
    }
}

/// Everything the rig builder needs to know about the generated lids.
pub(crate) struct LidBlock {
    pub entries: Vec<LidEntry>,
}

/// Generate the head of one subject.
pub(crate) fn generate(p: &ShapeParams) -> Head {
    let d = Dims::new(p);
    let grid = Grid {
        rows: rows::rows(p, &d),
    };
    let nr = grid.rows.len();
    let ix = RowIx::new(&grid);
    let half_eye = d.half_eye;
    let mh = d.mouth_half;

    // Column layouts (per side, half-columns 0..=FRONT) in millimetres of x.
    let a_eye = grid.rows[ix.lu].a;
    let a_m = grid.rows[ix.mu].a;
    let ic = d.eye_x - half_eye;
    let oc = d.eye_x + half_eye;
    let mut x_eye = [0.0f32; FRONT + 1];
    let mut x_mouth = [0.0f32; FRONT + 1];
    for h in 0..=FRONT {
        x_eye[h] = match h {
            0..=3 => ic * h as f32 / 3.0,
            4..=8 => ic + (oc - ic) * (h - 3) as f32 / 5.0,
            _ => (oc + [7.0, 14.0, 20.0][h - 9]).min(0.95 * a_eye),
        };
        x_mouth[h] = if h <= 6 {
            mh * h as f32 / 6.0
        } else {
            mh + (0.9 * a_m - mh) * (h - 6) as f32 / 5.0
        };
    }
    let th_eye: Vec<f32> = x_eye.iter().map(|&x| theta_of_x(x, a_eye)).collect();
    let th_mouth: Vec<f32> = x_mouth.iter().map(|&x| theta_of_x(x, a_m)).collect();
    let y_b1 = grid.rows[ix.b1].yf;
    let y_ub = grid.rows[ix.ub].yf;
    let thetas = |r: usize| -> [f32; H + 1] {
        let w = if r <= ix.ll {
            0.0
        } else if r >= ix.ub {
            1.0
        } else {
            smoothstep(y_b1, y_ub, grid.rows[r].yf)
        };
        let mut t = [0.0f32; H + 1];
        for h in 0..=FRONT {
            t[h] = lerp(th_eye[h], th_mouth[h], w);
        }
        for h in FRONT + 1..=H {
            t[h] = t[FRONT] + (PI - t[FRONT]) * (h - FRONT) as f32 / (H - FRONT) as f32;
        }
        t
    };
    let base = |r: usize, theta: f32| -> (Vec3, f32) {
        let row = &grid.rows[r];
        let (s, c) = theta.sin_cos();
        let cz = c.signum() * c.abs().powf(E);
        let t = 0.5 * (1.0 - cz);
        let a = lerp(row.a, row.ab, smoothstep(0.25, 0.9, t));
        let x = a * s.signum() * s.abs().powf(E);
        let y = lerp(row.yf, row.yb, t);
        let z = 0.5 * (row.zf + row.zb) - 0.5 * (row.zb - row.zf) * cz;
        (Vec3::new(x, y, z), smoothstep(0.25, 0.7, c))
    };

    // Eyeballs: spheres that cover the whole opening in front view.
    let radius = (half_eye + 1.2).max(11.5);
    let lid_r = radius + 0.8;
    let eye_centers: [Vec3; 2] = Side::BOTH.map(|side| {
        let th = theta_of_x(d.eye_x, a_eye);
        let (b, _) = base(ix.lu, th);
        let z_face = b.z - relief(p, &d, d.eye_x, 0.0);
        Vec3::new(side.sign() * d.eye_x, 0.0, z_face + lid_r + 1.0)
    });

    let yu = |v: f32| -d.h_up * (1.0 - (v / half_eye).powi(2)).max(0.0);
    let yl = |v: f32| d.h_lo * (1.0 - (v / half_eye).powi(2)).max(0.0);
    let brow_arch = |ax: f32| -2.5 * bump(ax - (d.eye_x + 3.0), 18.0);
    let brow_bot_y = |ax: f32| grid.rows[ix.bb].yf + brow_arch(ax);
    let on_lid_sphere = |c: Vec3, x: f32, y: f32| -> f32 {
        let (dx, dy) = (x - c.x, y - c.y);
        c.z - (lid_r * lid_r - dx * dx - dy * dy).max(0.25).sqrt()
    };
    let q = |ax: f32| 0.18 + 0.82 * (1.0 - (ax / mh).powi(2)).max(0.0).sqrt();
    let qs = |ax: f32| (1.0 - (ax / mh).powi(2)).max(0.0).sqrt();

    // Skin grid vertices (id 0 is the crown pole).
    let nv = 1 + nr * NC;
    let mut pos = vec![Vec3::ZERO; nv];
    let mut uv = vec![Vec2::ZERO; nv];
    pos[0] = Vec3::new(0.0, d.top_y, d.skull_z + 0.5 * (d.skull_rzb - d.skull_rzf));
    uv[0] = Vec2::new(0.0, d.top_y);
    let gid = |r: usize, i: usize| 1 + r * NC + (i % NC);
    for r in 0..nr {
        let th = thetas(r);
        let tag = grid.rows[r].tag;
        for i in 0..NC {
            let h = half_col(i);
            let ah = h.unsigned_abs() as usize;
            let theta = if h >= 0 { th[ah] } else { -th[ah] };
            let (mut v, front) = base(r, theta);
            let id = gid(r, i);
            uv[id] = Vec2::new(theta * 75.0, v.y);
            v.z -= front * relief(p, &d, v.x, v.y);
            let sgn = if h < 0 { -1.0 } else { 1.0 };
            let ax = v.x.abs();
            if matches!(tag, Tag::BrowTop | Tag::BrowMid | Tag::BrowBottom) {
                v.y += brow_arch(ax) * front;
                // Brows thin toward both ends.
                let u = ((ax - x_eye[6]) / (0.5 * (x_eye[9] - x_eye[3]))).clamp(-1.3, 1.3);
                let taper = p.brow_thickness * u * u * front;
                match tag {
                    Tag::BrowTop => v.y += 0.3 * taper,
                    Tag::BrowBottom => v.y -= 0.12 * taper,
                    _ => v.y += 0.09 * taper,
                }
            }
            // The eye block: lid lines on a sphere just outside the eyeball, lid skin
            // above and below blended into the face.
            let eye_rows = ix.f0..=ix.b1;
            if eye_rows.contains(&r) && ah <= FRONT {
                let c = eye_centers[if h < 0 { 0 } else { 1 }];
                let xe = sgn * x_eye[ah];
                let vv = x_eye[ah] - d.eye_x;
                let w = 1.0 - smoothstep(half_eye, half_eye + 10.0, vv.abs());
                let y_line_u = yu(vv);
                let y_line_l = yl(vv);
                let (ey, blend_z) = match tag {
                    Tag::Fold(k) => {
                        let f = [0.35, 0.65, 0.93][k as usize];
                        let g = [0.9, 0.65, 0.35][k as usize];
                        (
                            lerp(brow_bot_y(x_eye[ah]), y_line_u - 1.2, f),
                            Some((y_line_u, g)),
                        )
                    }
                    Tag::LidUpper => (y_line_u, None),
                    Tag::LidLower => (y_line_l, None),
                    Tag::Below(0) => (y_line_l + 2.0, Some((y_line_l, 0.45))),
                    _ => (y_line_l + 5.0, Some((y_line_l, 0.8))),
                };
                let x = lerp(v.x, xe, w);
                let y = lerp(v.y, ey, w);
                let z_line = match blend_z {
                    None => on_lid_sphere(c, x, y),
                    Some((yline, g)) => lerp(on_lid_sphere(c, x, yline), v.z, g),
                };
                v = Vec3::new(x, y, lerp(v.z, z_line, w));
            }
            // The mouth block: lip outlines, stomion, lip protrusion.
            if (ix.ph0..=ix.c0).contains(&r) {
                if (ix.ub..=ix.lb).contains(&r) {
                    let wm = (1.0 - smoothstep(mh, mh + 12.0, ax)) * front;
                    let bow = d.v_up / 8.0 * bump(v.x, 3.5);
                    let st = d.st_y;
                    let my = match tag {
                        Tag::UpperBorder => st - d.v_up * q(ax) + bow,
                        Tag::UpperLip(0) => st - 0.62 * d.v_up * q(ax) + 0.6 * bow,
                        Tag::UpperLip(_) => st - 0.28 * d.v_up * q(ax),
                        Tag::MouthUpper => st - 0.25 * qs(ax),
                        Tag::MouthLower => st + 0.25 * qs(ax),
                        Tag::LowerLip(0) => st + 0.3 * d.v_lo * q(ax),
                        Tag::LowerLip(_) => st + 0.65 * d.v_lo * q(ax),
                        _ => st + d.v_lo * q(ax),
                    };
                    v.y = lerp(v.y, my, wm);
                    if ah as i32 <= MOUTH {
                        v.x = sgn * mh * ah as f32 / MOUTH as f32;
                    }
                }
                let pr = match tag {
                    Tag::Philtrum(0) => 1.2,
                    Tag::Philtrum(_) => 2.2,
                    Tag::UpperBorder => 3.2,
                    Tag::UpperLip(0) => 4.6,
                    Tag::UpperLip(_) => 4.8,
                    Tag::MouthUpper | Tag::MouthLower => 3.6,
                    Tag::LowerLip(0) => 4.8,
                    Tag::LowerLip(_) => 4.6,
                    Tag::LowerBorder => 3.0,
                    _ => 0.3,
                };
                let across = 1.0 - smoothstep(0.7 * mh, 1.25 * mh, v.x.abs());
                v.z -= front * pr * p.lip_fullness.powf(0.7) * across;
            }
            pos[id] = v;
        }
    }
    // Nostrils: dark dimples under the nose.
    for s in [-2, 2] {
        let id = gid(ix.nos, col(s));
        pos[id] += Vec3::new(0.0, -1.5, 5.0);
        for (r, h) in [(ix.nos, s - 1), (ix.nos, s + 1), (ix.nos - 1, s), (ix.sn, s)] {
            pos[gid(r, col(h))].z += 1.5;
        }
    }
    // Keep every skin vertex outside the eyeballs (the lid edges sit at lid_r).
    for (id, v) in pos.iter_mut().enumerate().skip(1) {
        let r = (id - 1) / NC;
        let keep = if r == ix.lu || r == ix.ll {
            lid_r
        } else {
            radius + 1.4
        };
        for c in eye_centers {
            let dv = *v - c;
            let l = dv.length();
            if l < keep && l > 1e-3 {
                *v = c + dv * (keep / l);
            }
        }
    }

    // Openings and merged corners.
    let is_hole = |r: usize, i: usize| -> bool {
        let h = half_col(i);
        let h1 = half_col((i + 1) % NC);
        let (lo, hi) = (h.min(h1), h.max(h1));
        if hi - lo != 1 {
            return false;
        }
        let eye = r == ix.lu && ((lo >= EYE_IN && hi <= EYE_OUT) || (hi <= -EYE_IN && lo >= -EYE_OUT));
        let mouth = r == ix.mu && lo >= -MOUTH && hi <= MOUTH;
        eye || mouth
    };
    let mut canon: Vec<usize> = (0..nv).collect();
    for h in [EYE_IN, EYE_OUT, -EYE_IN, -EYE_OUT] {
        canon[gid(ix.ll, col(h))] = gid(ix.lu, col(h));
    }
    for h in [MOUTH, -MOUTH] {
        canon[gid(ix.ml, col(h))] = gid(ix.mu, col(h));
    }

    // Per grid vertex annotations.
    let mut vmat = vec![Material::Skin; nv];
    let mut region = vec![Region::Rest; nv];
    let mut lip_half = vec![Half::Upper; nv];
    let mut lid_half = vec![Half::Upper; nv];
    vmat[0] = Material::Hair;
    for r in 0..nr {
        for i in 0..NC {
            let id = gid(r, i);
            let a = annotate::grid_vertex(&ix, &d, r, half_col(i), uv[id].y);
            (vmat[id], region[id], lip_half[id], lid_half[id]) = a;
        }
    }

    // Triangles of the skin grid, in grid ids.
    let mut gtris: Vec<([usize; 3], Material)> = Vec::new();
    for i in 0..NC {
        let (a, b) = (gid(0, i), gid(0, i + 1));
        let m = if vmat[a] == Material::Hair && vmat[b] == Material::Hair {
            Material::Hair
        } else {
            Material::Skin
        };
        gtris.push(([0, a, b], m));
    }
    for r in 0..nr - 1 {
        for i in 0..NC {
            if is_hole(r, i) {
                continue;
            }
            let q4 = [gid(r, i), gid(r + 1, i), gid(r + 1, i + 1), gid(r, i + 1)].map(|g| canon[g]);
            for t in [[q4[0], q4[1], q4[2]], [q4[0], q4[2], q4[3]]] {
                if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
                    let mats = t.map(|g| vmat[g]);
                    // The nostril is the fan of triangles round its dimple vertex.
                    let m = if mats.contains(&Material::Nostril) {
                        Material::Nostril
                    } else if mats.iter().all(|&m| m == mats[0]) {
                        mats[0]
                    } else {
                        Material::Skin
                    };
                    gtris.push((t, m));
                }
            }
        }
    }

    // Compact: keep canonical vertices in grid order.
    let mut new_index = vec![u32::MAX; nv];
    let mut head_pos = Vec::new();
    let mut head_uv = Vec::new();
    let mut head_vmat = Vec::new();
    let mut head_region = Vec::new();
    let mut head_lip = Vec::new();
    let mut head_lid = Vec::new();
    for g in 0..nv {
        if canon[g] == g {
            new_index[g] = head_pos.len() as u32;
            head_pos.push(pos[g]);
            head_uv.push(uv[g]);
            head_vmat.push(vmat[g]);
            head_region.push(region[g]);
            head_lip.push(lip_half[g]);
            head_lid.push(lid_half[g]);
        }
    }
    let vi = |r: usize, h: i32| new_index[canon[gid(r, col(h))]];
    let mut triangles: Vec<[u32; 3]> = gtris.iter().map(|(t, _)| t.map(|g| new_index[g])).collect();
    let mut tri_mat: Vec<Material> = gtris.iter().map(|&(_, m)| m).collect();
    let skin_verts = head_pos.len() as u32;
    let skin_tris = triangles.len() as u32;
    let mut surfaces = vec![Surface {
        kind: SurfaceKind::Skin,
        vertices: 0..skin_verts,
        triangles: 0..skin_tris,
    }];

    // Eyeballs.
    let mut eyeballs = Vec::new();
    let mut append = |part: spheres::Part,
                      kind: SurfaceKind,
                      reg: Region,
                      lip: Half,
                      lid: &dyn Fn(Vec3) -> Half,
                      head_pos: &mut Vec<Vec3>,
                      surfaces: &mut Vec<Surface>|
     -> (u32, Vec<u32>) {
        let off = head_pos.len() as u32;
        let t0 = triangles.len() as u32;
        for (k, v) in part.positions.iter().enumerate() {
            head_pos.push(*v);
            head_uv.push(part.uv[k]);
            head_vmat.push(part.vertex_materials[k]);
            head_region.push(reg);
            head_lip.push(lip);
            head_lid.push(lid(*v));
        }
        triangles.extend(part.triangles.iter().map(|t| t.map(|i| i + off)));
        tri_mat.extend(part.triangle_materials.iter().copied());
        surfaces.push(Surface {
            kind,
            vertices: off..head_pos.len() as u32,
            triangles: t0..triangles.len() as u32,
        });
        (off, part.rim.iter().map(|i| i + off).collect())
    };
    for side in Side::BOTH {
        let c = eye_centers[side.index()];
        let part = spheres::eyeball(c, radius, p.pupil_radius, p.iris_radius);
        let n = part.positions.len() as u32;
        let (off, rim) = append(
            part,
            SurfaceKind::Eyeball(side),
            Region::Eyeball(side),
            Half::Upper,
            &|v: Vec3| if v.y < c.y { Half::Upper } else { Half::Lower },
            &mut head_pos,
            &mut surfaces,
        );
        eyeballs.push(Eyeball {
            side,
            center: c,
            radius,
            pupil_vertex: off,
            pupil_rim: rim,
            pupil_radius: p.pupil_radius,
            iris_radius: p.iris_radius,
            vertices: off..off + n,
        });
    }
    // Ears: flattened ellipsoids half set into the sides of the head, from brow level
    // to the nose base, tilted back.
    let ear_y = 0.5 * (d.brow_y + d.sn_y);
    let ear_row = (0..nr)
        .min_by(|&a, &b| {
            (grid.rows[a].yf - ear_y)
                .abs()
                .total_cmp(&(grid.rows[b].yf - ear_y).abs())
        })
        .unwrap_or(ix.lu);
    let ear_radii = Vec3::new(6.0, 0.5 * (d.sn_y - d.brow_y) + 4.0, 15.0);
    for side in Side::BOTH {
        let (side_pt, _) = base(ear_row, side.sign() * 0.5 * PI);
        let c = Vec3::new(side_pt.x + side.sign() * 2.5, side_pt.y, side_pt.z + 12.0);
        let mut part = spheres::cavity(c, ear_radii);
        let tilt = Mat3::from_rotation_x(-12f32.to_radians())
            * Mat3::from_rotation_y(side.sign() * 15f32.to_radians());
        for v in &mut part.positions {
            *v = c + tilt * (*v - c);
        }
        part.vertex_materials.fill(Material::Skin);
        part.triangle_materials.fill(Material::Skin);
        append(
            part,
            SurfaceKind::Ear(side),
            Region::Rest,
            Half::Upper,
            &|v: Vec3| if v.y < 0.0 { Half::Upper } else { Half::Lower },
            &mut head_pos,
            &mut surfaces,
        );
    }
    // Mouth cavity, behind the closed lips.
    let z_st = pos[gid(ix.mu, 0)].z;
    let radii = Vec3::new(1.1 * mh, 15.0, 22.0);
    let cav_c = Vec3::new(0.0, d.st_y + 3.0, z_st + 3.0 + radii.z);
    let st_y = d.st_y;
    append(
        spheres::cavity(cav_c, radii),
        SurfaceKind::MouthInside,
        Region::MouthInside,
        Half::Lower,
        &|v: Vec3| if v.y < st_y { Half::Upper } else { Half::Lower },
        &mut head_pos,
        &mut surfaces,
    );
    // The cavity's lip halves follow the stomion line too.
    let cav = surfaces.last().map(|s| s.vertices.clone()).unwrap_or(0..0);
    for v in cav {
        head_lip[v as usize] = if head_pos[v as usize].y < st_y {
            Half::Upper
        } else {
            Half::Lower
        };
    }

    // Feature vertices.
    let mut features = [0u32; NUM_POINTS];
    let set = |f: &mut [u32; NUM_POINTS], id: PointId, v: u32| f[id.index()] = v;
    set(&mut features, PointId::RightBrowOuter, vi(ix.bm, -9));
    set(&mut features, PointId::RightBrowMiddle, vi(ix.bm, -6));
    set(&mut features, PointId::RightBrowInner, vi(ix.bm, -3));
    set(&mut features, PointId::LeftBrowInner, vi(ix.bm, 3));
    set(&mut features, PointId::LeftBrowMiddle, vi(ix.bm, 6));
    set(&mut features, PointId::LeftBrowOuter, vi(ix.bm, 9));
    set(&mut features, PointId::RightEyeOuter, vi(ix.lu, -EYE_OUT));
    set(&mut features, PointId::RightEyeInner, vi(ix.lu, -EYE_IN));
    set(&mut features, PointId::LeftEyeInner, vi(ix.lu, EYE_IN));
    set(&mut features, PointId::LeftEyeOuter, vi(ix.lu, EYE_OUT));
    set(&mut features, PointId::RightPupil, eyeballs[0].pupil_vertex);
    set(&mut features, PointId::LeftPupil, eyeballs[1].pupil_vertex);
    set(&mut features, PointId::RightNostril, vi(ix.nos, -2));
    set(&mut features, PointId::LeftNostril, vi(ix.nos, 2));
    set(&mut features, PointId::MouthRightCorner, vi(ix.mu, -MOUTH));
    set(&mut features, PointId::UpperLipRight, vi(ix.ub, -2));
    set(&mut features, PointId::UpperLipCenter, vi(ix.ub, 0));
    set(&mut features, PointId::UpperLipLeft, vi(ix.ub, 2));
    set(&mut features, PointId::MouthLeftCorner, vi(ix.mu, MOUTH));
    set(&mut features, PointId::LowerLipLeft, vi(ix.lb, 2));
    set(&mut features, PointId::LowerLipCenter, vi(ix.lb, 0));
    set(&mut features, PointId::LowerLipRight, vi(ix.lb, -2));

    // Lids (signed half-columns: outer corner at ±EYE_OUT).
    let lids = Side::BOTH.map(|side| {
        let s = if side == Side::Right { -1 } else { 1 };
        EyeLids {
            side,
            outer_corner: vi(ix.lu, s * EYE_OUT),
            inner_corner: vi(ix.lu, s * EYE_IN),
            upper: [7, 6, 5, 4].map(|h| vi(ix.lu, s * h)),
            lower: [4, 5, 6, 7].map(|h| vi(ix.ll, s * h)),
        }
    });
    // Lid skin that follows the lid edges when the eye closes: (vertex, column's upper
    // and lower edge vertices, share of the edge's rotation, moves with upper lid).
    let mut lid_entries = Vec::new();
    for (e, side) in Side::BOTH.into_iter().enumerate() {
        let s = if side == Side::Right { -1 } else { 1 };
        for h in EYE_IN + 1..EYE_OUT {
            let (u, l) = (vi(ix.lu, s * h), vi(ix.ll, s * h));
            let f0 = grid.row(Tag::Fold(0));
            for (r, share, upper) in [
                (f0, 0.1, true),
                (f0 + 1, 0.3, true),
                (f0 + 2, 0.6, true),
                (ix.lu, 1.0, true),
                (ix.ll, 1.0, false),
                (ix.ll + 1, 0.5, false),
            ] {
                lid_entries.push(LidEntry {
                    eye: e,
                    vertex: vi(r, s * h),
                    upper_edge: u,
                    lower_edge: l,
                    share,
                    upper,
                });
            }
        }
    }

    // Recentre on the eye-corner mean.
    let origin = [6, 7, 8, 9]
        .iter()
        .map(|&k| head_pos[features[k] as usize])
        .sum::<Vec3>()
        / 4.0;
    for v in &mut head_pos {
        *v -= origin;
    }
    for e in &mut eyeballs {
        e.center -= origin;
    }
    let normals = vertex_normals(&head_pos, &triangles);
    let mut head = Head {
        positions: head_pos,
        normals,
        skin_uv: head_uv,
        triangles,
        triangle_materials: tri_mat,
        vertex_materials: head_vmat,
        regions: head_region,
        lip_halves: head_lip,
        lid_halves: head_lid,
        features,
        eyeballs,
        lids: Some(lids),
        lip_lines: Some(LipLines {
            upper: (-MOUTH..=MOUTH).map(|h| vi(ix.mu, h)).collect(),
            lower: (-MOUTH..=MOUTH).map(|h| vi(ix.ml, h)).collect(),
        }),
        surfaces,
        reflectance: p.reflectance,
        params: Some(p.clone()),
        rig: Rig::default(),
        neutral_eye_open: [1.0; 2],
    };
    head.rig = Rig::build(&head, &LidBlock { entries: lid_entries });
    head.neutral_eye_open = head.eye_open_fraction(&head.positions).unwrap_or([1.0; 2]);
    head
}
