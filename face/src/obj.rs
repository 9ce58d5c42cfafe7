//! Wavefront OBJ reading and writing, and the landmark file that names a mesh's 22
//! feature vertices, so that any head mesh can serve as an avatar.
//!
//! # Supported OBJ
//! `v x y z [w]` (extra components such as vertex colours are ignored), `vt u v [w]`,
//! `vn x y z`, `f` with `v`, `v/vt`, `v//vn` or `v/vt/vn` corners (1-based or negative
//! relative indices; polygons are triangulated as fans), `usemtl NAME` (a name equal to
//! a [`Material`] name, such as `lip` or `brow`, ignoring case, gives that material;
//! anything else is skin). `o`, `g`, `s`, `mtllib`, `l`, `p` and comments are ignored.
//! A head vertex is an OBJ `v`; its skin coordinate is the first `vt` used with it
//! (zero if none); normals are recomputed from the faces.
//!
//! # Landmark file (JSON)
//! ```json
//! { "points": { "right_brow_outer": 123, "...": 0 },
//!   "y_up": true, "mm_per_unit": 1.0 }
//! ```
//! `points` maps each of the 22 feature names of BRIEF.md to a 0-based index into the
//! OBJ's `v` list (all 22 required). `y_up` (default `true`, the usual OBJ convention:
//! y up, z toward the viewer) converts to the model frame by `(x, −y, −z)`;
//! `mm_per_unit` (default 1) scales to millimetres. The loaded head is recentred on its
//! eye corners.
//!
//! # What a loaded head supports
//! Regions, lip and lid sides are inferred from the feature points' layout (see
//! [`crate::Head::from_obj`]); the six blend channels of the rig work (they are built
//! from the feature points); blink, gaze and the eye-open measure need separate
//! eyeballs and lid rows, which an arbitrary OBJ does not have, so they do nothing and
//! [`crate::Head::eye_open`] returns `None`.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use facecast_protocol::points::{FEATURE_POINTS, NUM_POINTS, PointId};
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::error::FaceError;
use crate::generate::LidBlock;
use crate::head::{Head, Surface, SurfaceKind};
use crate::infer;
use crate::material::{Material, Reflectance};
use crate::normals::vertex_normals;
use crate::rig::Rig;

/// A parsed OBJ: positions (file frame and units), per-position texture coordinate,
/// triangles and their materials.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ObjMesh {
    /// `v` positions as written.
    pub positions: Vec<Vec3>,
    /// Per position, the first `vt` used with it (zero if none).
    pub uv: Vec<Vec2>,
    /// Triangles (fans of the faces), indices into `positions`.
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle, the material named by the last `usemtl` (skin if unknown).
    pub materials: Vec<Material>,
}

fn err(line: usize, message: impl Into<String>) -> FaceError {
    FaceError::Obj {
        line,
        message: message.into(),
    }
}

fn floats<'a>(
    line: usize,
    what: &str,
    toks: impl Iterator<Item = &'a str>,
    need: usize,
) -> Result<Vec<f32>, FaceError> {
    let mut out = Vec::new();
    for t in toks {
        let v: f32 = t
            .parse()
            .map_err(|_| err(line, format!("`{what}` component `{t}` is not a number")))?;
        if !v.is_finite() {
            return Err(err(line, format!("`{what}` component `{t}` is not finite")));
        }
        out.push(v);
    }
    if out.len() < need {
        return Err(err(
            line,
            format!("`{what}` needs {need} numbers, found {}", out.len()),
        ));
    }
    Ok(out)
}

/// Resolve a 1-based or negative OBJ index against `count` defined elements.
fn index(line: usize, tok: &str, what: &str, count: usize) -> Result<usize, FaceError> {
    let i: i64 = tok
        .parse()
        .map_err(|_| err(line, format!("face {what} index `{tok}` is not an integer")))?;
    let resolved = if i > 0 { i - 1 } else { count as i64 + i };
    if i == 0 || resolved < 0 || resolved >= count as i64 {
        return Err(err(
            line,
            format!("face {what} index {i} is out of range ({count} defined so far)"),
        ));
    }
    Ok(resolved as usize)
}

impl ObjMesh {
    /// Parse OBJ text.
    ///
    /// # Errors
    /// [`FaceError::Obj`] with the 1-based line of the first malformed statement.
    pub fn parse(text: &str) -> Result<ObjMesh, FaceError> {
        let mut mesh = ObjMesh::default();
        let mut vts: Vec<Vec2> = Vec::new();
        let mut vn_count = 0usize;
        let mut uv_set: Vec<bool> = Vec::new();
        let mut material = Material::Skin;
        for (k, raw) in text.lines().enumerate() {
            let line = k + 1;
            let content = raw.split('#').next().unwrap_or("").trim();
            if content.is_empty() {
                continue;
            }
            let mut toks = content.split_whitespace();
            let Some(kw) = toks.next() else { continue };
            match kw {
                "v" => {
                    let v = floats(line, "v", toks, 3)?;
                    mesh.positions.push(Vec3::new(v[0], v[1], v[2]));
                    mesh.uv.push(Vec2::ZERO);
                    uv_set.push(false);
                }
                "vt" => {
                    let v = floats(line, "vt", toks, 1)?;
                    vts.push(Vec2::new(v[0], v.get(1).copied().unwrap_or(0.0)));
                }
                "vn" => {
                    floats(line, "vn", toks, 3)?;
                    vn_count += 1;
                }
                "f" => {
                    let mut corners = Vec::new();
                    for t in toks {
                        let mut parts = t.split('/');
                        let v = parts.next().unwrap_or("");
                        let vi = index(line, v, "vertex", mesh.positions.len())?;
                        if let Some(vt) = parts.next().filter(|s| !s.is_empty()) {
                            let ti = index(line, vt, "texture", vts.len())?;
                            if !uv_set[vi] {
                                mesh.uv[vi] = vts[ti];
                                uv_set[vi] = true;
                            }
                        }
                        if let Some(vn) = parts.next().filter(|s| !s.is_empty()) {
                            index(line, vn, "normal", vn_count)?;
                        }
                        if parts.next().is_some() {
                            return Err(err(line, format!("face corner `{t}` has more than three parts")));
                        }
                        corners.push(vi as u32);
                    }
                    if corners.len() < 3 {
                        return Err(err(
                            line,
                            format!("a face needs at least 3 corners, found {}", corners.len()),
                        ));
                    }
                    for j in 1..corners.len() - 1 {
                        let t = [corners[0], corners[j], corners[j + 1]];
                        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                            return Err(err(line, "a face repeats a vertex"));
                        }
                        mesh.triangles.push(t);
                        mesh.materials.push(material);
                    }
                }
                "usemtl" => {
                    let name = toks
                        .next()
                        .ok_or_else(|| err(line, "`usemtl` needs a material name"))?;
                    material = Material::from_name(name).unwrap_or(Material::Skin);
                }
                "o" | "g" | "s" | "mtllib" | "l" | "p" | "vp" => {}
                other => return Err(err(line, format!("unknown statement `{other}`"))),
            }
        }
        Ok(mesh)
    }
}

/// The landmark file: the 22 feature vertices of an OBJ and its frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Landmarks {
    /// Feature name (BRIEF.md) → 0-based OBJ vertex index.
    pub points: BTreeMap<String, u32>,
    /// Whether the OBJ is y-up, z-toward-viewer (the usual OBJ convention; default).
    #[serde(default = "yes")]
    pub y_up: bool,
    /// Millimetres per OBJ unit (default 1).
    #[serde(default = "one")]
    pub mm_per_unit: f32,
}

fn yes() -> bool {
    true
}

fn one() -> f32 {
    1.0
}

impl Landmarks {
    /// Parse a landmark file (JSON).
    ///
    /// # Errors
    /// [`FaceError::Landmarks`] naming the problem (with serde's line and column for
    /// syntax errors), an unknown or missing feature name, or a bad scale.
    pub fn parse(text: &str) -> Result<Landmarks, FaceError> {
        let l: Landmarks = serde_json::from_str(text).map_err(|e| FaceError::Landmarks(e.to_string()))?;
        l.validate()?;
        Ok(l)
    }

    /// Check that every feature name is known, all 22 are present and the scale is a
    /// positive number.
    ///
    /// # Errors
    /// [`FaceError::Landmarks`] naming the problem.
    pub fn validate(&self) -> Result<(), FaceError> {
        for name in self.points.keys() {
            if PointId::from_name(name).is_none() {
                return Err(FaceError::Landmarks(format!("unknown feature name `{name}`")));
            }
        }
        let missing: Vec<&str> = FEATURE_POINTS
            .iter()
            .map(|p| p.name)
            .filter(|n| !self.points.contains_key(*n))
            .collect();
        if !missing.is_empty() {
            return Err(FaceError::Landmarks(format!(
                "missing feature points: {}",
                missing.join(", ")
            )));
        }
        if !(self.mm_per_unit.is_finite() && self.mm_per_unit > 0.0) {
            return Err(FaceError::Landmarks(format!(
                "mm_per_unit must be a positive number, got {}",
                self.mm_per_unit
            )));
        }
        Ok(())
    }

    /// The vertex of each feature point in protocol order.
    pub fn indices(&self) -> [u32; NUM_POINTS] {
        FEATURE_POINTS.map(|p| self.points.get(p.name).copied().unwrap_or(0))
    }
}

fn read(path: &Path) -> Result<String, FaceError> {
    std::fs::read_to_string(path).map_err(|source| FaceError::Io {
        path: path.to_path_buf(),
        source,
    })
}

impl Head {
    /// A head from OBJ text and its landmark file (see the [module docs](crate::obj)).
    ///
    /// Regions are inferred from the feature layout: lip regions by the nearest lip
    /// point on the same side of the lip line, the ten eye regions by the nearest point
    /// of a parabolic lid template fitted to the eye corners, then brows, nose, cheeks,
    /// chin, forehead by their position relative to the features, the rest elsewhere.
    ///
    /// # Errors
    /// [`FaceError::Obj`] (with a line number) for malformed OBJ, [`FaceError::Mesh`] for
    /// an OBJ without faces, [`FaceError::Landmarks`] for a bad landmark file or an index
    /// past the mesh.
    pub fn from_obj(obj: &str, landmarks: &str) -> Result<Head, FaceError> {
        let mesh = ObjMesh::parse(obj)?;
        let marks = Landmarks::parse(landmarks)?;
        Head::from_obj_mesh(mesh, &marks)
    }

    /// [`Head::from_obj`] from files.
    ///
    /// # Errors
    /// As [`Head::from_obj`], plus [`FaceError::Io`] if a file cannot be read.
    pub fn load_obj(obj: impl AsRef<Path>, landmarks: impl AsRef<Path>) -> Result<Head, FaceError> {
        Head::from_obj(&read(obj.as_ref())?, &read(landmarks.as_ref())?)
    }

    /// A head from a parsed OBJ and landmarks.
    ///
    /// # Errors
    /// As [`Head::from_obj`].
    pub fn from_obj_mesh(mesh: ObjMesh, marks: &Landmarks) -> Result<Head, FaceError> {
        marks.validate()?;
        if mesh.triangles.is_empty() {
            return Err(FaceError::Mesh("it has no faces".into()));
        }
        let n = mesh.positions.len();
        if mesh.uv.len() != n || mesh.materials.len() != mesh.triangles.len() {
            return Err(FaceError::Mesh(format!(
                "{} positions with {} texture coordinates, {} triangles with {} materials: lengths must match",
                n,
                mesh.uv.len(),
                mesh.triangles.len(),
                mesh.materials.len()
            )));
        }
        if let Some(t) = mesh.triangles.iter().find(|t| t.iter().any(|&i| i as usize >= n)) {
            return Err(FaceError::Mesh(format!(
                "triangle {t:?} indexes past the {n} vertices"
            )));
        }
        let features = marks.indices();
        for (p, &v) in FEATURE_POINTS.iter().zip(&features) {
            if v as usize >= mesh.positions.len() {
                return Err(FaceError::Landmarks(format!(
                    "{} is vertex {v}, but the mesh has {} vertices (indices are 0-based)",
                    p.name,
                    mesh.positions.len()
                )));
            }
        }
        let k = marks.mm_per_unit;
        let mut positions: Vec<Vec3> = mesh
            .positions
            .iter()
            .map(|p| if marks.y_up { Vec3::new(p.x, -p.y, -p.z) } else { *p } * k)
            .collect();
        if positions.iter().any(|p| !p.is_finite()) {
            return Err(FaceError::Mesh(format!(
                "coordinates overflow when scaled by mm_per_unit {k}; check the scale"
            )));
        }
        let origin = [6, 7, 8, 9]
            .iter()
            .map(|&i| positions[features[i] as usize])
            .sum::<Vec3>()
            / 4.0;
        for p in &mut positions {
            *p -= origin;
        }
        let ipd = (positions[features[10] as usize] - positions[features[11] as usize]).length();
        if ipd.is_nan() || ipd <= 1.0 {
            return Err(FaceError::Landmarks(format!(
                "the pupils are only {ipd} mm apart; check the indices and mm_per_unit"
            )));
        }
        let n = positions.len();
        let mut vertex_materials = vec![Material::Skin; n];
        let mut seen = vec![false; n];
        for (t, &m) in mesh.triangles.iter().zip(&mesh.materials) {
            for &v in t {
                if !seen[v as usize] {
                    seen[v as usize] = true;
                    vertex_materials[v as usize] = m;
                }
            }
        }
        let inferred = infer::annotate(&positions, &features);
        let normals = vertex_normals(&positions, &mesh.triangles);
        let mut head = Head {
            normals,
            skin_uv: mesh.uv,
            surfaces: vec![Surface {
                kind: SurfaceKind::Skin,
                vertices: 0..n as u32,
                triangles: 0..mesh.triangles.len() as u32,
            }],
            triangles: mesh.triangles,
            triangle_materials: mesh.materials,
            vertex_materials,
            regions: inferred.regions,
            lip_halves: inferred.lip_halves,
            lid_halves: inferred.lid_halves,
            positions,
            features,
            eyeballs: Vec::new(),
            lids: None,
            lip_lines: None,
            reflectance: Reflectance::default(),
            params: None,
            rig: Rig::default(),
            neutral_eye_open: [1.0; 2],
        };
        head.rig = Rig::build(&head, &LidBlock { entries: Vec::new() });
        Ok(head)
    }

    /// Write `positions` (this head's vertices, e.g. [`Head::positions`] or a deformed
    /// buffer) as OBJ in the usual y-up, z-toward-viewer frame, millimetres, with skin
    /// coordinates as `vt` and one `usemtl` group per triangle material. Together with
    /// [`Head::landmarks_json`] it loads back with [`Head::from_obj`].
    ///
    /// # Errors
    /// Any error of `w`.
    ///
    /// # Panics
    /// If `positions.len() != self.vertex_count()`.
    pub fn write_obj(&self, positions: &[Vec3], w: &mut impl Write) -> std::io::Result<()> {
        assert_eq!(positions.len(), self.vertex_count(), "one position per vertex");
        writeln!(
            w,
            "# facecast head: {} vertices, {} triangles, millimetres, y up",
            positions.len(),
            self.triangles.len()
        )?;
        for p in positions {
            writeln!(w, "v {} {} {}", p.x, -p.y, -p.z)?;
        }
        for t in &self.skin_uv {
            writeln!(w, "vt {} {}", t.x, t.y)?;
        }
        let mut current = None;
        for (t, &m) in self.triangles.iter().zip(&self.triangle_materials) {
            if current != Some(m) {
                writeln!(w, "usemtl {}", m.name())?;
                current = Some(m);
            }
            let [a, b, c] = t.map(|i| i + 1);
            writeln!(w, "f {a}/{a} {b}/{b} {c}/{c}")?;
        }
        Ok(())
    }

    /// The landmark file (JSON) for an OBJ written by [`Head::write_obj`].
    pub fn landmarks_json(&self) -> String {
        let marks = Landmarks {
            points: FEATURE_POINTS
                .iter()
                .zip(&self.features)
                .map(|(p, &v)| (p.name.to_string(), v))
                .collect(),
            y_up: true,
            mm_per_unit: 1.0,
        };
        serde_json::to_string_pretty(&marks).unwrap_or_default()
    }
}
