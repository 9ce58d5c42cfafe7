//! Avatars from the face model: the presets "male" and "female", and any
//! [`facecast_face::Head`] (a loaded OBJ with its landmark file included).
//!
//! The head's regions become the inference's vertex classes:
//!
//! | region | role | family | fade |
//! |---|---|---|---|
//! | lip (8) | inferred, feature vertices control | lips | no |
//! | eye (10 per eye) | inferred, lid vertices control | that eye | yes |
//! | brow | inferred, feature vertices control | that brow | no |
//! | nose | inferred, nostrils control | nose | yes |
//! | cheek, forehead | inferred | any | yes |
//! | chin | inferred (moves with the jaw) | any | no |
//! | mouth inside | inferred (moves with the lips) | any | no |
//! | eyeball | turned by the gaze, not inferred | — | — |
//! | rest under the jaw (below the lip line, within 1.1 IPD of the mouth) | inferred | any | yes |
//! | rest (scalp, neck, sides) | anchor | — | — |
//!
//! and the head's lip and lid halves its sides of the lip and lid lines, except that
//! the mouth and eye corners sit on their lines (both sides may follow them).

use facecast_face::{Head, Region, Side};
use facecast_protocol::PointId;

use crate::animate::inference::{LineSide, Role, VertexClass};
use crate::avatar::{Avatar, AvatarError, AvatarParts, EyeballParts};

/// The names of the built-in avatars.
pub const BUILTIN: [&str; 2] = ["male", "female"];

/// Region families of the inference: a vertex of a family follows only its family.
mod family {
    pub const LIPS: u16 = 1;
    pub const EYE: [u16; 2] = [2, 3];
    pub const BROW: [u16; 2] = [4, 5];
    pub const NOSE: u16 = 6;
}

fn half(h: facecast_face::Half) -> LineSide {
    match h {
        facecast_face::Half::Upper => LineSide::Upper,
        facecast_face::Half::Lower => LineSide::Lower,
    }
}

/// The inference class of a vertex of `region`.
fn class_of(region: Region) -> VertexClass {
    let (role, family, fade) = match region {
        Region::Lip(_) => (Role::Inferred, Some(family::LIPS), false),
        Region::Eye(side, _) => (Role::Inferred, Some(family::EYE[side.index()]), true),
        Region::Brow(side) => (Role::Inferred, Some(family::BROW[side.index()]), false),
        Region::Nose => (Role::Inferred, Some(family::NOSE), true),
        Region::Cheek(_) | Region::Forehead => (Role::Inferred, None, true),
        Region::Chin => (Role::Inferred, None, false),
        Region::MouthInside => (Role::Inferred, None, false),
        Region::Eyeball(_) => (Role::Excluded, None, false),
        Region::Rest => (Role::Anchor, None, false),
    };
    VertexClass {
        role,
        family,
        lip: LineSide::None,
        lids: [LineSide::None; 2],
        fade,
    }
}

/// An avatar from a face-model head.
///
/// # Errors
/// [`AvatarError`] when the head's annotations are inconsistent (see [`Avatar::new`]).
pub fn from_head(head: &Head, name: &str) -> Result<Avatar, AvatarError> {
    let mut classes: Vec<VertexClass> = head.regions().iter().map(|&r| class_of(r)).collect();
    for (i, c) in classes.iter_mut().enumerate() {
        if c.role == Role::Excluded {
            continue;
        }
        if let Some(&h) = head.lip_halves().get(i) {
            c.lip = half(h);
        }
        // The mouth cavity is nowhere near the lid lines, whatever its label says.
        if let (Some(&h), false) = (head.lid_halves().get(i), head.regions()[i] == Region::MouthInside) {
            c.lids = [half(h); 2];
        }
    }
    // The skin under the jaw turns with it: free skin below the lip line near the mouth.
    let features = *head.features();
    let f = |p: PointId| head.positions()[features[p.index()] as usize];
    let mouth =
        (f(PointId::MouthRightCorner) + f(PointId::MouthLeftCorner) + f(PointId::LowerLipCenter)) / 3.0;
    let reach = 1.1 * head.ipd();
    for (i, c) in classes.iter_mut().enumerate() {
        if c.role == Role::Anchor && c.lip == LineSide::Lower && head.positions()[i].distance(mouth) < reach {
            c.role = Role::Inferred;
            c.fade = true;
        }
    }
    for (k, &v) in features.iter().enumerate() {
        let Some(c) = classes.get_mut(v as usize) else {
            continue;
        };
        if c.role == Role::Excluded {
            continue; // the pupils, on the eyeballs: the gaze moves them
        }
        c.role = Role::Control;
        if k == PointId::MouthRightCorner.index() || k == PointId::MouthLeftCorner.index() {
            c.lip = LineSide::None;
        }
    }
    let lids = head.lids().map(|l| [l[0].vertices(), l[1].vertices()]);
    for eye in lids.iter().flatten() {
        for (k, &v) in eye.iter().enumerate() {
            let Some(c) = classes.get_mut(v as usize) else {
                continue;
            };
            c.role = Role::Control;
            if k == 0 || k == 5 {
                c.lids = [LineSide::None; 2];
            }
        }
    }
    let balls = head.eyeballs();
    let ball = |side: Side| {
        balls.iter().find(|b| b.side == side).map(|b| EyeballParts {
            center: b.center,
            vertices: b.vertices.clone().collect(),
        })
    };
    let eyeballs = match (ball(Side::Right), ball(Side::Left)) {
        (Some(r), Some(l)) => Some([r, l]),
        _ => None,
    };
    Avatar::new(AvatarParts {
        name: name.to_string(),
        positions: head.positions().to_vec(),
        triangles: head.triangles().to_vec(),
        classes,
        features,
        lids,
        eyeballs,
    })
}

/// The avatar a user names: a built-in name, or the path of an OBJ mesh whose landmark
/// file sits beside it as `NAME.landmarks.json` (the face crate's export convention).
///
/// # Errors
/// [`AvatarError::Unknown`] for a name that is neither built in nor ends in `.obj`;
/// [`AvatarError::Load`] when the OBJ or its landmarks cannot be read or do not fit.
pub fn avatar(spec: &str) -> Result<Avatar, AvatarError> {
    let path = std::path::Path::new(spec);
    if !path.extension().is_some_and(|e| e.eq_ignore_ascii_case("obj")) {
        return builtin(spec);
    }
    let marks = path.with_extension("landmarks.json");
    let head = Head::load_obj(path, &marks)?;
    let name = path.file_stem().and_then(|s| s.to_str()).unwrap_or(spec);
    from_head(&head, name)
}

/// A built-in avatar by name: "male" or "female", the face model's presets.
///
/// # Errors
/// [`AvatarError::Unknown`] for any other name.
pub fn builtin(name: &str) -> Result<Avatar, AvatarError> {
    let head = match name {
        "male" => Head::male(),
        "female" => Head::female(),
        _ => {
            return Err(AvatarError::Unknown {
                name: name.to_string(),
            });
        }
    };
    from_head(&head, name)
}
