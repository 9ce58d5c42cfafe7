//! Face geometry shared by facecast's simulated camera and the receiver's avatars.
//!
//! A [`Head`] is one indexed triangle mesh in millimetres in the model frame of
//! [`facecast_protocol::pose`] (`x` toward image right = the subject's left, `y` down,
//! `z` away from the camera; origin at the mean of the four eye-corner feature
//! vertices), annotated with what the paper's animation (sections 4.1–4.2) and a
//! renderer need: per-triangle and per-vertex [`Material`]s, a skin coordinate fixed to
//! the surface, named [`Region`]s (eight lip regions, ten around each eye, brows, nose,
//! cheeks, chin, forehead, rest), the side of the lip and lid lines of every vertex, the
//! 22 feature vertices of BRIEF.md, separate [`Eyeball`]s, the lid vertices of the
//! parabolic eyelid model ([`EyeLids`]) and an expression rig ([`Expression`],
//! [`Head::deform`]).
//!
//! Heads come from [`Head::generate`] (a parametric human head, 2500–3500 vertices,
//! with presets [`Head::male`], [`Head::female`] and seeded [`Head::random`] subjects)
//! or from an OBJ mesh plus a landmark file ([`Head::from_obj`]).
//!
//! It is not a renderer and it does no I/O beyond the explicit OBJ functions.
#![warn(missing_docs)]

mod error;
mod generate;
mod head;
mod infer;
mod material;
mod mathx;
mod normals;
pub mod obj;
mod region;
mod rig;
mod shape;

pub use error::FaceError;
pub use head::{EyeLids, Eyeball, Head, LidShape, LipLines, Surface, SurfaceKind};
pub use material::{Material, Reflectance};
pub use normals::{vertex_normals, vertex_normals_into};
pub use region::{Half, Region, Side};
pub use rig::Expression;
pub use shape::ShapeParams;

impl Head {
    /// Generate the head of the subject `params` describes.
    ///
    /// Parameters out of range are clamped into it ([`ShapeParams::clamped`]; check
    /// parameters from a file with [`ShapeParams::validate`] first to report them), so
    /// this never fails; [`Head::params`] gives the values used.
    pub fn generate(params: &ShapeParams) -> Head {
        generate::generate(&params.clamped())
    }

    /// The male preset subject ([`ShapeParams::male`]).
    pub fn male() -> Head {
        Head::generate(&ShapeParams::male())
    }

    /// The female preset subject ([`ShapeParams::female`]).
    pub fn female() -> Head {
        Head::generate(&ShapeParams::female())
    }

    /// A built-in avatar by name: `"male"` or `"female"` (the receiver's built-in
    /// avatars, issue 5 item 6), or `"random:SEED"`; `None` for any other name.
    pub fn preset(name: &str) -> Option<Head> {
        match name {
            "male" => Some(Head::male()),
            "female" => Some(Head::female()),
            _ => name
                .strip_prefix("random:")
                .and_then(|s| s.parse().ok())
                .map(Head::random),
        }
    }

    /// A random subject ([`ShapeParams::random`]); the same seed gives the same head.
    pub fn random(seed: u64) -> Head {
        Head::generate(&ShapeParams::random(seed))
    }
}
