//! Regions and lip/lid sides of an arbitrary mesh, inferred from its 22 feature points
//! (used for loaded OBJ heads; generated heads know theirs exactly).

use facecast_protocol::points::{NUM_POINTS, PointId};
use glam::{Vec2, Vec3};

use crate::region::{Half, Region, Side};

pub(crate) struct Inferred {
    pub regions: Vec<Region>,
    pub lip_halves: Vec<Half>,
    pub lid_halves: Vec<Half>,
}

/// Piecewise-linear `y` of a polyline (sorted by `x`) at `x`, held flat beyond its ends.
fn line_y(pts: &[Vec2], x: f32) -> f32 {
    if x <= pts[0].x {
        return pts[0].y;
    }
    for w in pts.windows(2) {
        if x <= w[1].x && w[1].x > w[0].x {
            return w[0].y + (w[1].y - w[0].y) * (x - w[0].x) / (w[1].x - w[0].x);
        }
    }
    pts[pts.len() - 1].y
}

fn seg_dist(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-9)).clamp(0.0, 1.0);
    (p - (a + ab * t)).length()
}

pub(crate) fn annotate(pos: &[Vec3], features: &[u32; NUM_POINTS]) -> Inferred {
    let f3 = |id: PointId| pos[features[id.index()] as usize];
    let f = |id: PointId| f3(id).truncate();
    let ipd = (f(PointId::LeftPupil) - f(PointId::RightPupil)).length().max(1.0);
    let front_z = f3(PointId::RightEyeOuter).z.max(f3(PointId::LeftEyeOuter).z) + 0.6 * ipd;
    // Lip line through the corners and the middle of the lips.
    let (cr, cl) = (f(PointId::MouthRightCorner), f(PointId::MouthLeftCorner));
    let mid = 0.5 * (f(PointId::UpperLipCenter) + f(PointId::LowerLipCenter));
    let lip_line = [cr, Vec2::new(mid.x, 0.5 * (mid.y + 0.5 * (cr.y + cl.y))), cl];
    let mh = 0.5 * (cl - cr).length().max(1.0);
    let mouth_c = (0.5 * (cr + cl)).lerp(mid, 0.5);
    // Eyes: corners, centre, half-width, lid templates (paper section 4.1, parabolas).
    struct Eye {
        c: Vec2,
        l: f32,
        line: [Vec2; 2],
        template: [Vec2; 10],
    }
    let eye = |outer: PointId, inner: PointId| {
        let (o, i) = (f(outer), f(inner));
        let c = 0.5 * (o + i);
        let l = 0.5 * (o - i).length().max(1.0);
        let out_dir = (o - c) / l;
        let at = |v: f32, h: f32| c + out_dir * v + Vec2::new(0.0, h * (1.0 - (v / l).powi(2)));
        let (hu, hl) = (-0.38 * l, 0.3 * l);
        let template = [
            o,
            at(0.8 * l, hu),
            at(0.3 * l, hu),
            at(-0.3 * l, hu),
            at(-0.8 * l, hu),
            i,
            at(-0.8 * l, hl),
            at(-0.3 * l, hl),
            at(0.3 * l, hl),
            at(0.8 * l, hl),
        ];
        let mut line = [o, i];
        line.sort_by(|a, b| a.x.total_cmp(&b.x));
        Eye { c, l, line, template }
    };
    let eyes = [
        eye(PointId::RightEyeOuter, PointId::RightEyeInner),
        eye(PointId::LeftEyeOuter, PointId::LeftEyeInner),
    ];
    let lid_line = [eyes[0].line[0], eyes[0].line[1], eyes[1].line[0], eyes[1].line[1]];
    let brows = [
        [
            PointId::RightBrowOuter,
            PointId::RightBrowMiddle,
            PointId::RightBrowInner,
        ]
        .map(f),
        [
            PointId::LeftBrowInner,
            PointId::LeftBrowMiddle,
            PointId::LeftBrowOuter,
        ]
        .map(f),
    ];
    let brow_y = brows.iter().flatten().map(|p| p.y).sum::<f32>() / 6.0;
    let nostrils = [f(PointId::RightNostril), f(PointId::LeftNostril)];
    let nose_half = 0.5 * (nostrils[1].x - nostrils[0].x).abs() + 0.08 * ipd;
    let nostril_y = 0.5 * (nostrils[0].y + nostrils[1].y);
    let chin_y = mouth_c.y + 0.72 * mouth_c.y;
    let lips = [14usize, 15, 16, 17, 18, 19, 20, 21];

    let mut regions = Vec::with_capacity(pos.len());
    let mut lip_halves = Vec::with_capacity(pos.len());
    let mut lid_halves = Vec::with_capacity(pos.len());
    for p3 in pos {
        let p = p3.truncate();
        let lip_half = if p.y < line_y(&lip_line, p.x) {
            Half::Upper
        } else {
            Half::Lower
        };
        let lid_half = if p.y <= line_y(&lid_line, p.x) {
            Half::Upper
        } else {
            Half::Lower
        };
        lip_halves.push(lip_half);
        lid_halves.push(lid_half);
        let side = if p.x < 0.0 { Side::Right } else { Side::Left };
        let e = &eyes[side.index()];
        let region = if p3.z > front_z {
            Region::Rest
        } else if ((p.x - e.c.x) / (1.35 * e.l)).powi(2) + ((p.y - e.c.y) / (0.9 * e.l)).powi(2) < 1.0 {
            let upper = lid_half == Half::Upper;
            let k = (0..10)
                .filter(|&k| matches!(k, 0 | 5) || (k < 5) == upper)
                .min_by(|&a, &b| {
                    (e.template[a] - p)
                        .length()
                        .total_cmp(&(e.template[b] - p).length())
                })
                .unwrap_or(0);
            Region::Eye(side, k as u8)
        } else if ((p.x - mouth_c.x) / (1.3 * mh)).powi(2) + ((p.y - mouth_c.y) / (0.9 * mh)).powi(2) < 1.0 {
            let upper = lip_half == Half::Upper;
            let k = lips
                .iter()
                .copied()
                .filter(|&i| matches!(i, 14 | 18) || (i < 18) == upper)
                .min_by(|&a, &b| {
                    (pos[features[a] as usize].truncate() - p)
                        .length()
                        .total_cmp(&(pos[features[b] as usize].truncate() - p).length())
                })
                .unwrap_or(14);
            Region::Lip((k - 14) as u8)
        } else if p.x.abs() < nose_half && p.y > brow_y + 0.1 * ipd && p.y < nostril_y + 0.1 * ipd {
            Region::Nose
        } else if brows[side.index()]
            .windows(2)
            .map(|w| seg_dist(p, w[0], w[1]))
            .fold(f32::INFINITY, f32::min)
            < 0.2 * ipd
        {
            Region::Brow(side)
        } else if p.y > e.c.y && p.y < mouth_c.y + 0.3 * mh && p.x.abs() < e.c.x.abs() + 1.6 * e.l {
            Region::Cheek(side)
        } else if p.y >= mouth_c.y && p.y < chin_y && p.x.abs() < 1.3 * mh {
            Region::Chin
        } else if p.y < brow_y && p.y > brow_y - 1.0 * ipd && p.x.abs() < e.c.x.abs() + e.l {
            Region::Forehead
        } else {
            Region::Rest
        };
        regions.push(region);
    }
    Inferred {
        regions,
        lip_halves,
        lid_halves,
    }
}
