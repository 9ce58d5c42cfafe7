//! The subject: a head of the face crate, turned into the renderer's [`HeadModel`].
//!
//! The script's `[subject]` names a preset (`male`, `female`) or a random subject's
//! seed, and may override any of the face model's shape parameters by name
//! (`facecast_face::ShapeParams` field names, e.g. `face_width`, `ipd`, `nose_length`;
//! `reflectance.skin` for a nested one).

use std::sync::Arc;

use facecast_face::{Head, Material, ShapeParams};
use glam::Vec3;

use crate::head::{Expression, EyeAlbedo, EyeModel, HeadModel, TriKind};
use crate::script::SubjectSpec;

/// Millimetres of skin per texture period (the texture's surface coordinate is the
/// face crate's, in millimetres of the neutral surface).
pub const TEXTURE_PERIOD_MM: f32 = 256.0;

/// The shape parameters a subject spec names.
///
/// # Errors
/// A message naming an unknown preset, an unknown parameter or a bad value.
pub fn shape_params(spec: &SubjectSpec) -> Result<ShapeParams, String> {
    let base = match (spec.preset.as_deref(), spec.seed) {
        (Some("male"), _) => ShapeParams::male(),
        (Some("female"), _) => ShapeParams::female(),
        (Some("average"), _) => ShapeParams::default(),
        (Some(other), _) => {
            return Err(format!(
                "unknown preset `{other}`: use \"male\", \"female\" or \"average\", or give `seed` for a random subject"
            ));
        }
        (None, Some(seed)) => ShapeParams::random(seed),
        (None, None) => ShapeParams::default(),
    };
    if spec.shape.is_empty() {
        return Ok(base);
    }
    let mut value = serde_json::to_value(&base).map_err(|e| e.to_string())?;
    for (name, &v) in &spec.shape {
        if !v.is_finite() || v <= 0.0 {
            return Err(format!(
                "shape parameter `{name}` = {v}: must be a positive number"
            ));
        }
        let mut slot = &mut value;
        for part in name.split('.') {
            slot = slot
                .get_mut(part)
                .ok_or_else(|| format!("unknown shape parameter `{name}`; see facecast_face::ShapeParams"))?;
        }
        if !slot.is_number() {
            return Err(format!("shape parameter `{name}` is not a number"));
        }
        *slot = serde_json::json!(v);
    }
    serde_json::from_value(value).map_err(|e| format!("shape parameters: {e}"))
}

/// The renderer's model of a face-crate head.
///
/// # Errors
/// A message when the head lacks what the camera needs: two eyeballs (a loaded OBJ
/// head without them cannot show pupils).
pub fn head_model(head: Head) -> Result<HeadModel, String> {
    if head.eyeballs().len() != 2 {
        return Err(format!(
            "the head has {} eyeballs; the IR camera needs two (with pupils) to render",
            head.eyeballs().len()
        ));
    }
    let n = head.vertex_count() as u32;
    if head.eyeballs().iter().any(|e| e.pupil_vertex >= n) || head.features().iter().any(|&v| v >= n) {
        return Err("the head's pupil or feature vertices are out of range".into());
    }
    let refl = *head.reflectance();
    let eye_of = |m: Material| matches!(m, Material::Sclera | Material::Iris | Material::Pupil);
    let eyeballs = head.eyeballs();
    let which_eye = |tri: &[u32; 3]| -> u8 {
        let v = tri[0];
        eyeballs.iter().position(|e| e.vertices.contains(&v)).unwrap_or(0) as u8
    };
    let tri_kind = head
        .triangles()
        .iter()
        .zip(head.triangle_materials())
        .map(|(t, &m)| {
            if eye_of(m) {
                TriKind::Eye(which_eye(t))
            } else if matches!(m, Material::MouthInside | Material::Nostril) {
                TriKind::Plain
            } else if matches!(m, Material::Hair | Material::Brow | Material::Lash) {
                TriKind::Hair
            } else {
                TriKind::Surface
            }
        })
        .collect();
    let albedo = head
        .vertex_materials()
        .iter()
        .map(|&m| if eye_of(m) { refl.skin } else { refl.of(m) })
        .collect();
    let uv = head
        .skin_uv()
        .iter()
        .map(|uv| [uv.x / TEXTURE_PERIOD_MM, uv.y / TEXTURE_PERIOD_MM])
        .collect();
    let eye = |k: usize| {
        let e = &eyeballs[k];
        EyeModel {
            centre: e.center,
            radius: e.radius,
            iris_radius: e.iris_radius,
            pupil_radius: e.pupil_radius,
            pupil_vertex: e.pupil_vertex,
        }
    };
    let eyes = [eye(0), eye(1)];
    let features = *head.features();
    let neutral = head.positions().to_vec();
    let triangles = head.triangles().to_vec();
    let head = Arc::new(head);
    let rig_head = Arc::clone(&head);
    Ok(HeadModel {
        neutral,
        triangles,
        tri_kind,
        albedo,
        uv,
        features,
        eyes,
        eye_albedo: EyeAlbedo {
            sclera: refl.sclera,
            iris: refl.iris,
            pupil: refl.pupil,
        },
        rig: Box::new(move |e: &Expression, out: &mut [Vec3]| rig_head.deform(e, out)),
        eye_open: Some(Box::new(move |pos: &[Vec3]| head.eye_open(pos))),
    })
}

/// The subject of a spec as a renderable head.
///
/// # Errors
/// As [`shape_params`] and [`head_model`].
pub fn subject(spec: &SubjectSpec) -> Result<HeadModel, String> {
    let params = shape_params(spec)?;
    head_model(Head::generate(&params))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subjects_and_overrides() {
        let spec = |preset: Option<&str>, seed: Option<u64>, shape: &[(&str, f32)]| SubjectSpec {
            preset: preset.map(String::from),
            seed,
            shape: shape.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
        };
        assert_eq!(
            shape_params(&spec(Some("male"), None, &[])).unwrap(),
            ShapeParams::male()
        );
        assert_eq!(
            shape_params(&spec(None, Some(7), &[])).unwrap(),
            ShapeParams::random(7)
        );
        let p = shape_params(&spec(
            Some("female"),
            None,
            &[("ipd", 60.0), ("reflectance.skin", 0.5)],
        ))
        .unwrap();
        assert_eq!(p.ipd, 60.0);
        assert_eq!(p.reflectance.skin, 0.5);
        assert_eq!(p.face_width, ShapeParams::female().face_width);
        for bad in [
            spec(Some("robot"), None, &[]),
            spec(None, None, &[("nose_size", 1.0)]),
            spec(None, None, &[("reflectance", 1.0)]),
            spec(None, None, &[("ipd", -3.0)]),
        ] {
            assert!(shape_params(&bad).is_err(), "{bad:?}");
        }
        let m = subject(&spec(Some("male"), None, &[])).unwrap();
        assert_eq!(m.neutral.len(), m.albedo.len());
        assert_eq!(m.triangles.len(), m.tri_kind.len());
        assert!(m.tri_kind.iter().any(|k| *k == TriKind::Eye(1)));
    }
}
