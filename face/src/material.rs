//! What a surface is made of, so a renderer can shade it.

use serde::{Deserialize, Serialize};

/// The material of a vertex or a triangle.
///
/// The generated head gives materials both per triangle ([`crate::Head::triangle_materials`],
/// crisp boundaries: a pupil is exactly the triangles inside its ring) and per vertex
/// ([`crate::Head::vertex_materials`], for renderers that interpolate). The
/// reflectance of each material is a property of the subject, see [`Reflectance`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Material {
    /// Facial and neck skin.
    Skin,
    /// Eyebrow hair.
    Brow,
    /// The red of the lips (vermilion).
    Lip,
    /// The dark mouth cavity seen through parted lips.
    MouthInside,
    /// The white of the eye.
    Sclera,
    /// The iris ring around the pupil.
    Iris,
    /// The pupil; under on-axis IR light it retro-reflects (the bright pupil the
    /// paper's eye tracker rests on, section 2.1).
    Pupil,
    /// Scalp hair on the top and back of the skull.
    Hair,
    /// The dark interior of a nostril.
    Nostril,
    /// The upper lid's lash line: a dark strip along the upper lid edge that closes with
    /// the lid. Its albedo is the brow's ([`Reflectance::of`]).
    Lash,
}

impl Material {
    /// Every material, in declaration order.
    pub const ALL: [Material; 10] = [
        Material::Skin,
        Material::Brow,
        Material::Lip,
        Material::MouthInside,
        Material::Sclera,
        Material::Iris,
        Material::Pupil,
        Material::Hair,
        Material::Nostril,
        Material::Lash,
    ];

    /// Stable lower-case name (also what an OBJ `usemtl` line is matched against).
    pub const fn name(self) -> &'static str {
        match self {
            Material::Skin => "skin",
            Material::Brow => "brow",
            Material::Lip => "lip",
            Material::MouthInside => "mouth_inside",
            Material::Sclera => "sclera",
            Material::Iris => "iris",
            Material::Pupil => "pupil",
            Material::Hair => "hair",
            Material::Nostril => "nostril",
            Material::Lash => "lash",
        }
    }

    /// The material with this name, ignoring ASCII case.
    pub fn from_name(name: &str) -> Option<Material> {
        Material::ALL
            .into_iter()
            .find(|m| m.name().eq_ignore_ascii_case(name))
    }
}

/// Diffuse reflectance (albedo, 0..1) of each material in near infrared, per subject.
///
/// These are what distinguish one subject's appearance from another's under the
/// simulated camera's IR light: skin is bright in near IR whatever its visible colour,
/// brows and hair darker, the pupil's retro-reflection is the renderer's business (it
/// depends on the light's angle, not only on the surface).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Reflectance {
    /// Skin albedo.
    pub skin: f32,
    /// Eyebrow albedo.
    pub brow: f32,
    /// Lip albedo.
    pub lip: f32,
    /// Scalp hair albedo.
    pub hair: f32,
    /// Sclera albedo.
    pub sclera: f32,
    /// Iris albedo.
    pub iris: f32,
    /// Pupil albedo when not retro-reflecting (the dark pupil of the off-axis field).
    pub pupil: f32,
    /// Mouth cavity albedo.
    pub mouth_inside: f32,
    /// Nostril interior albedo.
    pub nostril: f32,
}

impl Reflectance {
    /// The albedo of one material.
    pub fn of(&self, material: Material) -> f32 {
        match material {
            Material::Skin => self.skin,
            Material::Brow => self.brow,
            Material::Lip => self.lip,
            Material::MouthInside => self.mouth_inside,
            Material::Sclera => self.sclera,
            Material::Iris => self.iris,
            Material::Pupil => self.pupil,
            Material::Hair => self.hair,
            Material::Nostril => self.nostril,
            Material::Lash => self.brow,
        }
    }
}

impl Default for Reflectance {
    fn default() -> Self {
        Reflectance {
            skin: 0.62,
            brow: 0.22,
            lip: 0.45,
            hair: 0.18,
            sclera: 0.75,
            iris: 0.35,
            pupil: 0.04,
            mouth_inside: 0.06,
            nostril: 0.05,
        }
    }
}
