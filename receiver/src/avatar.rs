//! The avatar: a mesh with what the animation needs precomputed (the paper's
//! "pre-defined control regions through a built-in lookup table", section 5.1), and
//! the per-frame animation that moves it.
//!
//! An [`Avatar`] is built once from [`AvatarParts`] (plain data: neutral mesh,
//! vertex classes, feature and lid vertices, eyeballs). An [`Animator`] then turns each
//! concealed [`FaceState`] into vertex positions: the APs adapted to the avatar
//! (section 3.2), the feature and lip vertices set, the lids moved by the parabolic
//! model and the eyeballs turned by the gaze (section 4.1), every other vertex inferred
//! from the precomputed table (section 4.2), all in the front view, and the model then
//! turned to the current view by `R` (the paper's `T · R`; the translation and scale in
//! pixels are handed to the renderer alongside).

use facecast_protocol::{Calibration, NUM_POINTS, PointId, rotation};
use glam::{Mat3, Vec2, Vec3};

use crate::animate::adapt::Adaptation;
use crate::animate::eyelid::{EyelidError, EyelidModel, LID_VERTICES, gaze_rotation};
use crate::animate::inference::{InferenceError, InferenceTable, MAX_NEIGHBOURS, Role, VertexClass};
use crate::conceal::FaceState;

/// One eyeball of an avatar: turned rigidly about its centre by the gaze.
#[derive(Clone, Debug, PartialEq)]
pub struct EyeballParts {
    /// Centre of rotation, avatar units, model frame.
    pub center: Vec3,
    /// Its vertices.
    pub vertices: Vec<u32>,
}

/// Everything an avatar is made of, as plain data. Units are the avatar's own
/// (millimetres for the built-in heads), in the model frame of
/// [`facecast_protocol::pose`].
#[derive(Clone, Debug, PartialEq)]
pub struct AvatarParts {
    /// A name for reports.
    pub name: String,
    /// Neutral vertex positions.
    pub positions: Vec<Vec3>,
    /// Triangles, vertex index triples.
    pub triangles: Vec<[u32; 3]>,
    /// What each vertex does in the inference.
    pub classes: Vec<VertexClass>,
    /// The vertex of each of the 22 feature points.
    pub features: [u32; NUM_POINTS],
    /// The ten lid vertices of each eye, `[right, left]`, in the order of
    /// [`LID_VERTICES`], if the avatar has lids.
    pub lids: Option<[[u32; LID_VERTICES]; 2]>,
    /// The eyeballs, `[right, left]`, if the avatar has separate ones.
    pub eyeballs: Option<[EyeballParts; 2]>,
}

/// Why an avatar could not be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AvatarError {
    /// A feature, lid or eyeball vertex index is past the mesh.
    #[error("{what} names vertex {vertex}, but the avatar has {len} vertices")]
    BadVertex {
        /// What named it.
        what: &'static str,
        /// The index.
        vertex: u32,
        /// Number of vertices.
        len: usize,
    },
    /// The inference table could not be built.
    #[error("the avatar's inference table: {0}")]
    Inference(#[from] InferenceError),
    /// An eye's lid model could not be built.
    #[error("the avatar's eyelids: {0}")]
    Eyelid(#[from] EyelidError),
    /// No built-in avatar has this name.
    #[error(
        "no built-in avatar is called `{name}`; the built-in avatars are \"male\" and \"female\", or give an OBJ file with its landmark file"
    )]
    Unknown {
        /// The name asked for.
        name: String,
    },
    /// An OBJ avatar or its landmark file could not be loaded.
    #[error("loading the avatar: {0}")]
    Load(#[from] facecast_face::FaceError),
    /// The pupils coincide, so the avatar has no size to adapt to.
    #[error("the avatar's pupils coincide; its inter-pupil distance is zero")]
    NoSize,
}

/// A feature point that drives a vertex directly each frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct FeatureControl {
    vertex: u32,
    point: u8,
}

/// A ready avatar: neutral mesh plus the precomputed animation tables.
#[derive(Clone, Debug)]
pub struct Avatar {
    name: String,
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    features: [u32; NUM_POINTS],
    feature_neutral: [Vec3; NUM_POINTS],
    centroid: Vec3,
    ipd: f32,
    controls: Vec<FeatureControl>,
    lids: Option<[([u32; LID_VERTICES], EyelidModel); 2]>,
    eyeballs: Option<[EyeballParts; 2]>,
    table: InferenceTable,
}

impl Avatar {
    /// Build an avatar and its tables.
    ///
    /// # Errors
    /// [`AvatarError`] when an index is out of range, the pupils coincide, an eye's
    /// corners coincide or the inference table cannot be built.
    pub fn new(parts: AvatarParts) -> Result<Avatar, AvatarError> {
        let len = parts.positions.len();
        let check = |what: &'static str, v: u32| {
            if (v as usize) < len {
                Ok(())
            } else {
                Err(AvatarError::BadVertex { what, vertex: v, len })
            }
        };
        for &v in &parts.features {
            check("a feature point", v)?;
        }
        for eye in parts.lids.iter().flatten() {
            for &v in eye {
                check("a lid vertex", v)?;
            }
        }
        for ball in parts.eyeballs.iter().flatten() {
            for &v in &ball.vertices {
                check("an eyeball", v)?;
            }
        }
        let table =
            InferenceTable::build(&parts.positions, &parts.triangles, &parts.classes, MAX_NEIGHBOURS)?;
        let feature_neutral = parts.features.map(|v| parts.positions[v as usize]);
        let ipd = feature_neutral[PointId::RightPupil.index()]
            .distance(feature_neutral[PointId::LeftPupil.index()]);
        if ipd.is_nan() || ipd <= 0.0 {
            return Err(AvatarError::NoSize);
        }
        let centroid = facecast_protocol::points::EYE_CORNERS
            .iter()
            .map(|&p| feature_neutral[p.index()])
            .sum::<Vec3>()
            / 4.0;
        let lid_set: Vec<u32> = parts.lids.iter().flatten().flatten().copied().collect();
        let controls = (0..NUM_POINTS)
            .filter(|&i| {
                let v = parts.features[i];
                parts
                    .classes
                    .get(v as usize)
                    .is_some_and(|c| c.role == Role::Control)
                    && !lid_set.contains(&v)
            })
            .map(|i| FeatureControl {
                vertex: parts.features[i],
                point: i as u8,
            })
            .collect();
        let lids = match parts.lids {
            Some(l) => {
                let model = |e: usize| {
                    let ball = parts.eyeballs.as_ref().map(|b| b[e].center);
                    EyelidModel::new(l[e].map(|v| parts.positions[v as usize]), ball).map(|m| (l[e], m))
                };
                Some([model(0)?, model(1)?])
            }
            None => None,
        };
        Ok(Avatar {
            name: parts.name,
            positions: parts.positions,
            triangles: parts.triangles,
            features: parts.features,
            feature_neutral,
            centroid,
            ipd,
            controls,
            lids,
            eyeballs: parts.eyeballs,
            table,
        })
    }

    /// The avatar's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Neutral vertex positions.
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// Triangles.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The vertex of each feature point.
    pub fn features(&self) -> &[u32; NUM_POINTS] {
        &self.features
    }

    /// Neutral positions of the 22 feature vertices.
    pub fn feature_neutral(&self) -> &[Vec3; NUM_POINTS] {
        &self.feature_neutral
    }

    /// The 3D inter-pupil distance, avatar units.
    pub fn ipd(&self) -> f32 {
        self.ipd
    }

    /// The mean of the four eye-corner vertices: the centre the head turns about.
    pub fn centroid(&self) -> Vec3 {
        self.centroid
    }

    /// The precomputed inference table.
    pub fn table(&self) -> &InferenceTable {
        &self.table
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }
}

/// One animated frame of an avatar.
#[derive(Clone, Copy, Debug)]
pub struct AvatarFrame<'a> {
    /// Vertex positions in the front view (expression, gaze, no head pose), avatar
    /// units, model frame.
    pub front: &'a [Vec3],
    /// Vertex positions turned to the current view, `R · (v − c) + c` about the
    /// eye-corner centroid `c`.
    pub posed: &'a [Vec3],
    /// The head rotation `R`.
    pub rotation: Mat3,
    /// Each eyeball's rotation relative to the head, `[right, left]`.
    pub eye_rotations: [Mat3; 2],
    /// Image position of the eye-corner centroid, pixels (from the frame).
    pub translation: Vec2,
    /// Pixels per avatar unit that give the avatar the source face's size in the image.
    pub pixels_per_unit: f32,
}

/// The per-frame animation of one avatar driven by one source subject.
#[derive(Clone, Debug)]
pub struct Animator {
    avatar: Avatar,
    adaptation: Adaptation,
    source_ipd: f32,
    displacement: Vec<Vec3>,
    front: Vec<Vec3>,
    posed: Vec<Vec3>,
}

impl Animator {
    /// An animator of `avatar` for the source subject `source`.
    pub fn new(avatar: Avatar, source: &Calibration) -> Animator {
        let n = avatar.vertex_count();
        Animator {
            adaptation: Adaptation::new(source, &avatar.feature_neutral),
            source_ipd: source.ipd,
            displacement: vec![Vec3::ZERO; n],
            front: avatar.positions.clone(),
            posed: avatar.positions.clone(),
            avatar,
        }
    }

    /// A new calibration epoch: adapt to the recalibrated source from now on.
    pub fn set_source(&mut self, source: &Calibration) {
        self.adaptation = Adaptation::new(source, &self.avatar.feature_neutral);
        self.source_ipd = source.ipd;
    }

    /// The avatar animated.
    pub fn avatar(&self) -> &Avatar {
        &self.avatar
    }

    /// The source subject's inter-pupil distance, in its calibration's units.
    pub fn source_ipd(&self) -> f32 {
        self.source_ipd
    }

    /// The adaptation in use.
    pub fn adaptation(&self) -> &Adaptation {
        &self.adaptation
    }

    /// Animate one frame: the avatar's vertices for a concealed face state.
    pub fn animate(&mut self, state: &FaceState) -> AvatarFrame<'_> {
        let a = &self.avatar;
        let aps = self.adaptation.apply(&state.deltas);
        let d = &mut self.displacement;
        d.fill(Vec3::ZERO);
        for c in &a.controls {
            d[c.vertex as usize] = aps[c.point as usize];
        }
        if let Some(lids) = &a.lids {
            let corners = [
                (PointId::RightEyeOuter, PointId::RightEyeInner),
                (PointId::LeftEyeOuter, PointId::LeftEyeInner),
            ];
            for (e, (verts, model)) in lids.iter().enumerate() {
                let (o, i) = corners[e];
                let moved = model.displacements(state.eye_open[e], aps[o.index()], aps[i.index()]);
                for (k, &v) in verts.iter().enumerate() {
                    d[v as usize] = moved[k];
                }
            }
        }
        a.table.apply(d);
        for ((f, p), dv) in self.front.iter_mut().zip(&a.positions).zip(d.iter()) {
            *f = *p + *dv;
        }
        let eye_rotations = [gaze_rotation(state.gaze_deg[0]), gaze_rotation(state.gaze_deg[1])];
        if let Some(balls) = &a.eyeballs {
            for (ball, r) in balls.iter().zip(&eye_rotations) {
                for &v in &ball.vertices {
                    self.front[v as usize] = ball.center + *r * (a.positions[v as usize] - ball.center);
                }
            }
        }
        let r = rotation(facecast_protocol::Pose::from_array(state.pose_deg));
        let c = a.centroid;
        for (p, f) in self.posed.iter_mut().zip(&self.front) {
            *p = r * (*f - c) + c;
        }
        AvatarFrame {
            front: &self.front,
            posed: &self.posed,
            rotation: r,
            eye_rotations,
            translation: state.translation,
            pixels_per_unit: state.scale * self.source_ipd / a.ipd,
        }
    }
}
