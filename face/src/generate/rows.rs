//! The rows (horizontal rings) of the skin grid: their front and back profile points
//! and half-widths, derived from the shape parameters.

use crate::mathx::{lerp, spline};
use crate::shape::ShapeParams;

/// What a row is for; the generator places features on tagged rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Tag {
    Cranium,
    Hairline,
    Forehead,
    BrowTop,
    BrowMid,
    BrowBottom,
    /// Upper lid skin between brow and lid edge, 0 nearest the brow.
    Fold(u8),
    LidUpper,
    LidLower,
    /// Below the lower lid, 0 nearest the lid.
    Below(u8),
    Nose,
    NoseTip,
    Columella,
    Nostril,
    Subnasale,
    Philtrum(u8),
    UpperBorder,
    UpperLip(u8),
    MouthUpper,
    MouthLower,
    LowerLip(u8),
    LowerBorder,
    Chin(u8),
    ChinBottom,
    UnderChin,
    NeckCut,
}

/// One ring: the front (midline, `θ = 0`) and back (`θ = π`) profile points and the
/// half-width at the sides.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Row {
    pub yf: f32,
    pub zf: f32,
    pub yb: f32,
    pub zb: f32,
    pub a: f32,
    /// Half-width at the back of the ring (the skull, the nape), blended in from the
    /// sides so that the back of the head is not as narrow as the jaw.
    pub ab: f32,
    pub tag: Tag,
}

/// Derived key dimensions in the build frame (eye centre line at `y = 0`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Dims {
    pub z0: f32,
    pub nasion_y: f32,
    pub sn_y: f32,
    pub tip_y: f32,
    pub nostril_y: f32,
    pub st_y: f32,
    pub ub_y: f32,
    pub lb_y: f32,
    pub chin_y: f32,
    pub brow_y: f32,
    pub hair_y: f32,
    pub top_y: f32,
    pub h_up: f32,
    pub h_lo: f32,
    pub v_up: f32,
    pub v_lo: f32,
    pub half_eye: f32,
    pub eye_x: f32,
    pub mouth_half: f32,
    pub skull_y: f32,
    pub skull_z: f32,
    pub skull_ry: f32,
    pub skull_rzf: f32,
    pub skull_rzb: f32,
    pub neck_front_z: f32,
    pub neck_back_z: f32,
    pub neck_a: f32,
    pub skull_rx: f32,
}

impl Dims {
    pub fn new(p: &ShapeParams) -> Dims {
        let z0 = -80.0;
        let nasion_y = -4.0;
        let sn_y = nasion_y + p.nose_length;
        let lower = p.face_height - p.nose_length;
        let st_y = sn_y + 0.31 * lower;
        let v_up = 7.5 * p.lip_fullness;
        let v_lo = 9.5 * p.lip_fullness;
        let brow_y = -p.brow_height;
        let hair_y = brow_y - p.forehead_height;
        let top_y = hair_y - 50.0;
        let skull_y = -28.0;
        let skull_rzf = 0.47 * p.head_depth;
        let skull_z = z0 - 3.0 + skull_rzf;
        let neck_c = skull_z + 8.0;
        Dims {
            z0,
            nasion_y,
            sn_y,
            tip_y: sn_y - 8.0,
            nostril_y: sn_y - 3.5,
            st_y,
            ub_y: st_y - v_up,
            lb_y: st_y + v_lo,
            chin_y: nasion_y + p.face_height,
            brow_y,
            hair_y,
            top_y,
            h_up: 0.58 * p.eye_height,
            h_lo: 0.42 * p.eye_height,
            v_up,
            v_lo,
            half_eye: 0.5 * p.eye_width,
            eye_x: 0.5 * p.ipd,
            mouth_half: 0.5 * p.mouth_width,
            skull_y,
            skull_z,
            skull_ry: skull_y - top_y,
            skull_rzf,
            skull_rzb: p.head_depth - skull_rzf,
            neck_front_z: neck_c - 0.42 * p.jaw_width,
            neck_back_z: neck_c + 0.4 * p.jaw_width,
            neck_a: 0.3 * p.jaw_width + 0.12 * p.face_width,
            skull_rx: 0.5 * p.skull_width,
        }
    }

    /// Front z of the skull ellipse at height `y` (above the skull centre).
    fn skull_front_z(&self, y: f32) -> f32 {
        let c = ((self.skull_y - y) / self.skull_ry).clamp(-1.0, 1.0);
        self.skull_z - self.skull_rzf * (1.0 - c * c).sqrt()
    }

    /// Back z at back height `y`: the skull ellipse, then in to the nape and the neck.
    fn back_z(&self, y: f32) -> f32 {
        if y <= self.skull_y {
            let c = ((self.skull_y - y) / self.skull_ry).clamp(-1.0, 1.0);
            self.skull_z + self.skull_rzb * (1.0 - c * c).sqrt()
        } else {
            let full = self.skull_z + self.skull_rzb;
            spline(
                &[
                    (self.skull_y, full),
                    (self.skull_y + 40.0, full - 8.0),
                    (self.skull_y + 80.0, self.neck_back_z + 12.0),
                    (self.skull_y + 120.0, self.neck_back_z + 2.0),
                    (self.skull_y + 150.0, self.neck_back_z),
                ],
                y,
            )
        }
    }

    /// Half-width at the back at back height `y`: the skull, then the nape and neck.
    fn back_a(&self, y: f32) -> f32 {
        if y <= self.skull_y {
            let c = ((self.skull_y - y) / self.skull_ry).clamp(-1.0, 1.0);
            self.skull_rx * (1.0 - c * c).sqrt()
        } else {
            spline(
                &[
                    (self.skull_y, self.skull_rx),
                    (self.skull_y + 40.0, 0.93 * self.skull_rx),
                    (self.skull_y + 85.0, self.neck_a + 6.0),
                    (self.skull_y + 120.0, self.neck_a),
                ],
                y,
            )
        }
    }
}

/// The rows from just below the crown pole down to the neck cut.
pub(crate) fn rows(p: &ShapeParams, d: &Dims) -> Vec<Row> {
    let mut front: Vec<(f32, f32, Tag)> = Vec::new();
    // Cranium: rings on the skull ellipse down to the hairline.
    let c_hair = ((d.skull_y - d.hair_y) / d.skull_ry).clamp(-1.0, 1.0);
    let phi_hair = c_hair.acos();
    let mut skull_rows = Vec::new();
    for k in 1..=8 {
        let phi = phi_hair * k as f32 / 8.0;
        let y = d.skull_y - d.skull_ry * phi.cos();
        let a = 0.5 * p.skull_width * phi.sin();
        let zf = d.skull_z - d.skull_rzf * phi.sin();
        let zb = d.skull_z + d.skull_rzb * phi.sin();
        let tag = if k == 8 { Tag::Hairline } else { Tag::Cranium };
        skull_rows.push(Row {
            yf: y,
            zf,
            yb: y,
            zb,
            a,
            ab: a,
            tag,
        });
    }
    let brow_top = d.brow_y - 0.5 * p.brow_thickness;
    let brow_bot = d.brow_y + 0.5 * p.brow_thickness;
    for k in 1..=4 {
        front.push((lerp(d.hair_y, brow_top, k as f32 / 5.0), 0.0, Tag::Forehead));
    }
    front.push((brow_top, 0.0, Tag::BrowTop));
    front.push((d.brow_y, 0.0, Tag::BrowMid));
    front.push((brow_bot, 0.0, Tag::BrowBottom));
    for (k, f) in [0.35, 0.65, 0.93].into_iter().enumerate() {
        front.push((lerp(brow_bot, -d.h_up - 1.0, f), 0.0, Tag::Fold(k as u8)));
    }
    front.push((-0.25, 0.0, Tag::LidUpper));
    front.push((0.25, 0.0, Tag::LidLower));
    for (k, dy) in [2.0, 5.0, 9.5, 15.0].into_iter().enumerate() {
        front.push((d.h_lo + dy, 0.0, Tag::Below(k as u8)));
    }
    let below_end = d.h_lo + 15.0;
    for k in 1..=3 {
        front.push((lerp(below_end, d.tip_y, k as f32 / 4.0), 0.0, Tag::Nose));
    }
    front.push((d.tip_y, 0.0, Tag::NoseTip));
    front.push((d.tip_y + 2.5, 0.0, Tag::Columella));
    front.push((d.nostril_y, 0.0, Tag::Nostril));
    front.push((d.sn_y, 0.0, Tag::Subnasale));
    for k in 1..=2 {
        front.push((
            lerp(d.sn_y, d.ub_y, k as f32 / 3.0),
            0.0,
            Tag::Philtrum(k as u8 - 1),
        ));
    }
    // The lip rows are spread evenly between the lip borders; the generator bends them
    // into the lips' outline and the closed stomion at the front.
    let lip_tags = [
        Tag::UpperBorder,
        Tag::UpperLip(0),
        Tag::UpperLip(1),
        Tag::MouthUpper,
        Tag::MouthLower,
        Tag::LowerLip(0),
        Tag::LowerLip(1),
        Tag::LowerBorder,
    ];
    for (k, tag) in lip_tags.into_iter().enumerate() {
        front.push((lerp(d.ub_y, d.lb_y, k as f32 / 7.0), 0.0, tag));
    }
    for k in 1..=5 {
        front.push((
            lerp(d.lb_y, d.chin_y, k as f32 / 6.0),
            0.0,
            Tag::Chin(k as u8 - 1),
        ));
    }
    front.push((d.chin_y, 0.0, Tag::ChinBottom));

    // Front depth of the face plane (features are added as bumps later).
    let z0 = d.z0;
    let face_z = [
        (d.hair_y, d.skull_front_z(d.hair_y)),
        (brow_top - 6.0, z0 - 2.0),
        (d.brow_y, z0 - 3.0),
        (0.0, z0),
        (25.0, z0 - 1.0),
        (d.sn_y, z0 - 2.0),
        (d.st_y, z0 - 2.0),
        (d.lb_y + 8.0, z0),
        (d.chin_y - 6.0, z0 + 1.0),
        (d.chin_y, z0 + 9.0),
    ];
    let hw = 0.5 * p.face_width;
    let jw = 0.5 * p.jaw_width;
    let skull_a_hair = 0.5 * p.skull_width * phi_hair.sin();
    let half_width = [
        (d.hair_y, skull_a_hair),
        (d.brow_y, (0.5 * p.skull_width * 0.97).max(hw + 2.0)),
        (0.0, hw + 1.0),
        (25.0, hw),
        (d.st_y, lerp(hw, jw, 0.7)),
        (d.st_y + 20.0, jw),
        (d.chin_y, jw - 8.0),
    ];
    for (y, z, _) in front.iter_mut() {
        *z = spline(&face_z, *y);
    }
    // Under the chin and the neck: the front profile turns back, then runs down.
    let nf = d.neck_front_z;
    let cz = d.chin_y;
    let chin_back = z0 + 9.0;
    let under = [
        (cz + 3.0, lerp(chin_back, nf, 0.3)),
        (cz + 6.0, lerp(chin_back, nf, 0.55)),
        (cz + 10.0, lerp(chin_back, nf, 0.8)),
        (cz + 16.0, nf),
        (cz + 28.0, nf + 1.0),
        (cz + 41.0, nf + 2.0),
        (cz + 55.0, nf + 2.0),
    ];
    let mut out = skull_rows;
    // Back heights: spaced along the back from the hairline to the neck cut in
    // proportion to the front profile's arc length, so rows never cross.
    let mut all: Vec<(f32, f32, Tag, f32)> = Vec::new(); // y, z, tag, a
    for &(y, z, tag) in &front {
        all.push((y, z, tag, spline(&half_width, y)));
    }
    for (k, &(y, z)) in under.iter().enumerate() {
        let tag = if k == under.len() - 1 {
            Tag::NeckCut
        } else {
            Tag::UnderChin
        };
        let t = (k + 1) as f32 / under.len() as f32;
        all.push((y, z, tag, lerp(jw - 8.0, d.neck_a, t.sqrt())));
    }
    let mut arc = vec![0.0f32];
    let mut prev = (d.hair_y, d.skull_front_z(d.hair_y));
    for &(y, z, _, _) in &all {
        let s = arc.last().copied().unwrap_or(0.0) + ((y - prev.0).powi(2) + (z - prev.1).powi(2)).sqrt();
        arc.push(s);
        prev = (y, z);
    }
    let total = arc.last().copied().unwrap_or(1.0);
    let neck_y = cz + 55.0;
    for (k, &(y, z, tag, a)) in all.iter().enumerate() {
        let yb = lerp(d.hair_y, neck_y, arc[k + 1] / total);
        out.push(Row {
            yf: y,
            zf: z,
            yb,
            zb: d.back_z(yb),
            a,
            ab: d.back_a(yb),
            tag,
        });
    }
    out
}
