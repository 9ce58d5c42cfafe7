//! Materials, regions and lip/lid sides of the skin grid's vertices, from their row and
//! column: the grid is laid out on the features, so these are exact rather than inferred.

use super::rows::Dims;
use super::{EYE_IN, EYE_OUT, MOUTH, RowIx};
use crate::material::Material;
use crate::region::{Half, Region, Side};

/// Scalp hair along grid lines, so its edges are straight rather than stepped: the crown
/// down to the hairline row, the temples and above the ears down to ear top, and behind
/// the ears down to the nape.
fn is_hair(ix: &RowIx, d: &Dims, r: usize, ah: i32, y: f32) -> bool {
    r < ix.hair || (ah >= 10 && y < d.skull_y + 18.0) || (ah >= 15 && y < d.skull_y + 95.0)
}

/// The material, region, lip side and lid side of grid vertex (row `r`, signed
/// half-column `h`) whose unmodified height is `y`.
pub(super) fn grid_vertex(ix: &RowIx, d: &Dims, r: usize, h: i32, y: f32) -> (Material, Region, Half, Half) {
    let ah = h.abs();
    let side = if h < 0 { Side::Right } else { Side::Left };
    let lip_rows = (ix.ub..=ix.mu).contains(&r) || (ix.ml..=ix.lb).contains(&r);
    let material = if lip_rows && ah <= MOUTH {
        Material::Lip
    } else if (ix.bt..=ix.bb).contains(&r) && (3..=9).contains(&ah) {
        Material::Brow
    } else if r == ix.nos && ah == 2 {
        Material::Nostril
    } else if (r == ix.lu || r + 1 == ix.lu) && (EYE_IN..=EYE_OUT).contains(&ah) {
        Material::Lash
    } else if is_hair(ix, d, r, ah, y) {
        Material::Hair
    } else {
        Material::Skin
    };
    let lip_half = if r <= ix.mu { Half::Upper } else { Half::Lower };
    let lid_half = if r <= ix.lu { Half::Upper } else { Half::Lower };
    let region = if (ix.f0..=ix.b1).contains(&r) && (2..=9).contains(&ah) {
        let k = if ah <= EYE_IN {
            5
        } else if ah >= EYE_OUT {
            0
        } else if r <= ix.lu {
            (EYE_OUT - ah) as u8
        } else {
            (ah + 2) as u8
        };
        Region::Eye(side, k)
    } else if (ix.ph0..=ix.c0).contains(&r) && ah <= MOUTH + 1 {
        let upper = r <= ix.mu;
        let point = if ah >= 5 {
            if h < 0 { 14 } else { 18 }
        } else if ah <= 1 {
            if upper { 16 } else { 20 }
        } else if upper {
            if h < 0 { 15 } else { 17 }
        } else if h < 0 {
            21
        } else {
            19
        };
        Region::Lip((point - 14) as u8)
    } else if ((ix.f0..=ix.sn).contains(&r) && ah <= 1) || ((ix.b2..=ix.sn).contains(&r) && ah <= 3) {
        Region::Nose
    } else if (ix.fh4..=ix.bb).contains(&r) && (2..=10).contains(&ah) {
        Region::Brow(side)
    } else if (ix.b2..=ix.lb).contains(&r) && (2..=11).contains(&ah) {
        Region::Cheek(side)
    } else if (ix.c0..=ix.cb).contains(&r) && ah <= 7 {
        Region::Chin
    } else if (ix.hair..ix.bt).contains(&r) && ah <= 10 {
        Region::Forehead
    } else {
        Region::Rest
    };
    (material, region, lip_half, lid_half)
}
