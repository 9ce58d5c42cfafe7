//! The simulated camera: a performance in, interlaced frames and their truth out.
//!
//! Frame `n` has its even field (inner ring, bright pupils) exposed at `n / fps` and its
//! odd field (outer ring, dark pupils) at `n / fps + 1 / (2 fps)`: each field is
//! rendered at its own instant, so fast motion combs. The frame's capture time and its
//! truth are those of the odd field (BRIEF.md, "Conventions").

use glam::{Vec2, Vec3};

use facecast_protocol::GrayFrame;
use facecast_protocol::pose::{Pose, rotation};
use facecast_protocol::record::FrameRecord;

use crate::background::Background;
use crate::camera::Camera;
use crate::eyes::{self, EyeView};
use crate::head::{Expression, HeadModel, Placement, TriKind};
use crate::light::{OUTER_RING_MM, lambert};
use crate::noise::{GaussTable, Rng};
use crate::props::{self, Lens, PropMesh, specular_point};
use crate::raster::{FieldTarget, NO_TRIANGLE, ScreenVertex};
use crate::script::{Channel, Script, State};
use crate::sensor::{GAIN, expose_field};
use crate::specular::{self, Spot, in_lens};
use crate::texture::Texture;
use crate::truth;

/// Triangle ids at and above this are props': prop `k`'s triangle `t` has id
/// `(k + 1) << 24 | t`.
const PROP_ID: u32 = 1 << 24;
/// Prop indices.
const PROP_GLASSES: usize = 0;
const PROP_HAND: usize = 1;

fn prop_id(k: usize, t: u32) -> u32 {
    ((k as u32 + 1) << 24) | t
}

/// A prop and its per-field scratch.
#[derive(Clone, Debug, Default)]
struct Prop {
    mesh: PropMesh,
    textured: bool,
    cull: bool,
    active: bool,
    cam: Vec<Vec3>,
    screen: Vec<ScreenVertex>,
    shade: Vec<f32>,
}

impl Prop {
    fn new(mesh: PropMesh, textured: bool, cull: bool) -> Prop {
        Prop {
            mesh,
            textured,
            cull,
            ..Default::default()
        }
    }
}

/// Radius of the cornea's front surface, mm.
const CORNEA_RADIUS_MM: f32 = 7.8;
/// How far the cornea's apex stands out of the eyeball's sphere, mm.
const CORNEA_BULGE_MM: f32 = 0.6;

/// The outer ring's LEDs as point lights for glints and glare (four of the ring).
const OUTER_LEDS: [Vec3; 4] = [
    Vec3::new(OUTER_RING_MM, 0.0, 0.0),
    Vec3::new(-OUTER_RING_MM, 0.0, 0.0),
    Vec3::new(0.0, OUTER_RING_MM, 0.0),
    Vec3::new(0.0, -OUTER_RING_MM, 0.0),
];

/// What can go wrong building a simulator.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The script is unusable.
    #[error(transparent)]
    Script(#[from] crate::script::ScriptError),
    /// The subject cannot be built.
    #[error("subject: {0}")]
    Subject(String),
}

/// The geometry of one rendered field, kept for the truth.
#[derive(Clone, Debug, Default)]
pub struct FieldGeometry {
    /// Head vertices in the camera frame.
    pub cam: Vec<Vec3>,
    /// Head vertices after the expression, model frame.
    pub deformed: Vec<Vec3>,
    /// Glare discs of this field.
    pub glare: Vec<Spot>,
}

/// The simulated camera running one performance.
pub struct Simulator {
    script: Script,
    camera: Camera,
    head: HeadModel,
    texture: Texture,
    hair: Texture,
    background: Background,
    gauss: GaussTable,
    lenses: [Lens; 2],
    neutral_open: [f32; 2],
    // Scratch, reused every field.
    geom: FieldGeometry,
    normals: Vec<Vec3>,
    screen: Vec<ScreenVertex>,
    shade: Vec<f32>,
    props: Vec<Prop>,
    radiance: Vec<f32>,
    tmp: Vec<f32>,
    target: FieldTarget,
    other_target: FieldTarget,
    next: u64,
}

impl std::fmt::Debug for Simulator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Simulator")
            .field("script", &self.script.name)
            .field("camera", &self.camera)
            .field("head", &self.head)
            .finish_non_exhaustive()
    }
}

/// One simulated frame and its truth.
#[derive(Clone, Debug)]
pub struct SimFrame {
    /// The interlaced frame; its capture time is the odd field's instant.
    pub frame: GrayFrame,
    /// The ground truth at the odd field's instant.
    pub truth: FrameRecord,
}

impl Simulator {
    /// A simulator of `script` with the subject the script names.
    ///
    /// # Example
    /// ```
    /// use facecast_sim::script::Script;
    /// use facecast_sim::simulator::Simulator;
    ///
    /// let mut sim = Simulator::new(Script::default_performance())?;
    /// let first = sim.next_frame().expect("the performance has frames");
    /// assert_eq!((first.frame.width, first.frame.height), (640, 480));
    /// // The frame's time is its odd field's: half a frame period in.
    /// assert_eq!(first.frame.capture_time_us, 16_667);
    /// assert!(first.truth.face);
    /// # Ok::<(), facecast_sim::simulator::SimError>(())
    /// ```
    ///
    /// # Errors
    /// [`SimError::Subject`] when the subject cannot be built (an unknown preset or
    /// shape parameter).
    pub fn new(script: Script) -> Result<Simulator, SimError> {
        let head = crate::subject::subject(&script.subject).map_err(SimError::Subject)?;
        // The skin is the subject's: the same subject has the same skin in every script.
        let texture_seed = match (script.subject.preset.as_deref(), script.subject.seed) {
            (Some("male"), _) => 101,
            (Some("female"), _) => 202,
            (_, Some(seed)) => seed,
            _ => 303,
        };
        Simulator::with_head(script, head, texture_seed)
    }

    /// A simulator of `script` rendering `head`, with the skin texture of
    /// `texture_seed`.
    ///
    /// # Errors
    /// [`SimError::Subject`] when the head's arrays disagree in length or name
    /// vertices it does not have.
    pub fn with_head(script: Script, head: HeadModel, texture_seed: u64) -> Result<Simulator, SimError> {
        let n = head.neutral.len();
        let bad = |m: &str| Err(SimError::Subject(format!("head model: {m}")));
        if head.albedo.len() != n || head.uv.len() != n || head.tri_kind.len() != head.triangles.len() {
            return bad("per-vertex or per-triangle arrays of the wrong length");
        }
        if head.triangles.iter().flatten().any(|&v| v as usize >= n)
            || head.features.iter().any(|&v| v as usize >= n)
            || head.eyes.iter().any(|e| e.pupil_vertex as usize >= n)
        {
            return bad("a triangle, feature or pupil names a vertex it does not have");
        }
        let camera = Camera::with_size(script.width, script.height);
        let background = Background::new(&camera, script.seed);
        let glasses = props::glasses(&head.eyes, 0.09);
        let target = FieldTarget::new(camera.width, camera.height, 0);
        let mut sim = Simulator {
            texture: Texture::skin(texture_seed, 1.0),
            hair: Texture::hair(texture_seed),
            script,
            camera,
            background,
            gauss: GaussTable::new(),
            lenses: glasses.1,
            neutral_open: [1.0; 2],
            geom: FieldGeometry::default(),
            normals: Vec::new(),
            screen: Vec::new(),
            shade: Vec::new(),
            props: vec![
                Prop::new(glasses.0.clone(), false, false),
                Prop::new(props::hand(0.55), true, false),
            ],
            radiance: Vec::new(),
            tmp: Vec::new(),
            target,
            other_target: FieldTarget::new(camera.width, camera.height, 1),
            next: 0,
            head,
        };
        let neutral = sim.head.neutral.clone();
        sim.neutral_open = truth::eye_uncovered(&sim.head, &neutral);
        Ok(sim)
    }

    /// The performance.
    pub fn script(&self) -> &Script {
        &self.script
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The head.
    pub fn head(&self) -> &HeadModel {
        &self.head
    }

    /// The rasterizer's output of the last field rendered (after [`Simulator::render`],
    /// the odd field: depth, triangle ids and barycentrics per pixel). Head triangles
    /// have ids `0..triangles`; props have higher ids.
    pub fn last_field(&self) -> &FieldTarget {
        &self.target
    }

    /// Frames in the performance.
    pub fn frame_count(&self) -> u64 {
        self.script.frame_count()
    }

    /// Frames per second.
    pub fn fps(&self) -> f64 {
        self.script.fps
    }

    /// The even field's instant of frame `n`, seconds.
    pub fn even_time(&self, n: u64) -> f64 {
        n as f64 / self.script.fps
    }

    /// The odd field's instant of frame `n` (the frame's capture time), seconds.
    pub fn odd_time(&self, n: u64) -> f64 {
        (n as f64 + 0.5) / self.script.fps
    }

    /// The next frame of the performance, or `None` after its end.
    pub fn next_frame(&mut self) -> Option<SimFrame> {
        if self.next >= self.frame_count() {
            return None;
        }
        let n = self.next;
        self.next += 1;
        Some(self.render(n))
    }

    /// Render frame `n` (any `n`, in any order: each frame's noise has its own seed).
    pub fn render(&mut self, n: u64) -> SimFrame {
        let mut frame = GrayFrame::new(self.camera.width, self.camera.height);
        let truth = self.render_into(n, &mut frame);
        SimFrame { frame, truth }
    }

    /// Render frame `n` into `frame` (which must have the camera's size; it is resized
    /// otherwise) and return its truth.
    pub fn render_into(&mut self, n: u64, frame: &mut GrayFrame) -> FrameRecord {
        let (w, h) = (self.camera.width, self.camera.height);
        if frame.width != w || frame.height != h || frame.data.len() != w * h {
            *frame = GrayFrame::new(w, h);
        }
        let mut rng = Rng::for_stream(self.script.seed, n);
        let te = self.even_time(n);
        let to = self.odd_time(n);
        self.render_field(0, te, &mut frame.data, &mut rng);
        let even_glare = std::mem::take(&mut self.geom.glare);
        let state = self.render_field(1, to, &mut frame.data, &mut rng);
        frame.capture_time_us = (to * 1e6).round() as u64;
        let mut glare = even_glare;
        glare.extend_from_slice(&self.geom.glare);
        truth::record(
            n,
            to,
            &state,
            &self.head,
            &self.camera,
            &self.geom,
            &self.target,
            &glare,
            self.neutral_open,
        )
    }

    /// The expression of a state (what the face rig is driven with).
    pub fn expression(state: &State) -> Expression {
        let gaze = [state.get(Channel::GazeYaw), state.get(Channel::GazePitch)];
        Expression {
            jaw_open: state.get(Channel::JawOpen),
            smile: state.get(Channel::Smile),
            lip_stretch: state.get(Channel::LipStretch),
            pucker: state.get(Channel::Pucker),
            brow_raise: state.get(Channel::BrowRaise),
            brow_frown: state.get(Channel::BrowFrown),
            blink: [state.get(Channel::BlinkRight), state.get(Channel::BlinkLeft)],
            gaze_deg: [gaze, gaze],
        }
    }

    /// The head's placement in a state.
    pub fn placement(&self, state: &State) -> Placement {
        let pose = Pose {
            roll_deg: state.get(Channel::Roll),
            pitch_deg: state.get(Channel::Pitch),
            yaw_deg: state.get(Channel::Yaw),
        };
        let at = Vec3::new(
            state.get(Channel::XMm),
            state.get(Channel::YMm),
            state.get(Channel::DistanceMm),
        );
        Placement::new(rotation(pose), self.head.eye_midpoint(), at)
    }

    /// Slow exposure drift (automatic gain hunting, LED warm-up): a few percent over
    /// seconds, the same function of time for both fields.
    fn exposure(&self, t: f64) -> f32 {
        let ph = (self.script.seed % 1000) as f64 * 0.7;
        let t = t + ph;
        (1.0 + 0.025 * (t * std::f64::consts::TAU / 6.7).sin()
            + 0.012 * (t * std::f64::consts::TAU / 2.3).sin()) as f32
    }

    /// Render one field at time `t` into the frame rows of `parity`.
    fn render_field(&mut self, parity: usize, t: f64, frame: &mut [u8], rng: &mut Rng) -> State {
        let outer = parity == 1;
        let state = self.script.state_at(t);
        let expr = Self::expression(&state);
        let place = self.placement(&state);
        let cam = &self.camera;
        let light = state.light;

        // Geometry: deform, place, normals, per-vertex shading.
        let n = self.head.neutral.len();
        self.geom.deformed.clear();
        self.geom.deformed.extend_from_slice(&self.head.neutral);
        (self.head.rig)(&expr, &mut self.geom.deformed);
        self.geom.cam.clear();
        self.geom
            .cam
            .extend(self.geom.deformed.iter().map(|&p| place.apply(p)));
        vertex_normals(&self.geom.cam, &self.head.triangles, &mut self.normals);
        self.screen.clear();
        self.shade.clear();
        for i in 0..n {
            let p = self.geom.cam[i];
            self.screen.push(to_screen(cam, p));
            self.shade
                .push(lambert(p, self.normals[i], self.head.albedo[i], outer) * light);
        }

        if self.target.parity != parity {
            std::mem::swap(&mut self.target, &mut self.other_target);
        }
        self.target.clear();
        self.target.draw(&self.screen, &self.head.triangles, 0, true);

        // Props: each placed by its own rule, drawn into the same z-buffer.
        let eyes_cam = place.apply(self.head.eye_midpoint());
        let hand_at = state.hand.map(|off| eyes_cam + Vec3::from(off));
        for (k, prop) in self.props.iter_mut().enumerate() {
            let to_cam = |p: Vec3| -> Vec3 {
                match k {
                    PROP_HAND => p + hand_at.unwrap_or_default(),
                    // Glasses ride on the head.
                    _ => place.apply(p),
                }
            };
            prop.active = match k {
                PROP_GLASSES => state.glasses.is_some(),
                _ => hand_at.is_some(),
            };
            if !prop.active {
                continue;
            }
            prop.cam.clear();
            prop.cam.extend(prop.mesh.positions.iter().map(|&p| to_cam(p)));
            vertex_normals(&prop.cam, &prop.mesh.triangles, &mut self.normals);
            prop.screen.clear();
            prop.shade.clear();
            for (i, &p) in prop.cam.iter().enumerate() {
                prop.screen.push(to_screen(cam, p));
                prop.shade
                    .push(lambert(p, self.normals[i], prop.mesh.albedo, outer) * light);
            }
            self.target
                .draw(&prop.screen, &prop.mesh.triangles, prop_id(k, 0), prop.cull);
        }

        // Eyes as seen in this field.
        let scale = cam.scale_at(place.apply(self.head.eye_midpoint()).z);
        let eye_views = [0, 1].map(|e| {
            let m = &self.head.eyes[e];
            let c = place.apply(m.centre);
            let pupil = self.geom.cam[m.pupil_vertex as usize];
            let gaze = (pupil - c).normalize_or(place.rotation * Vec3::NEG_Z);
            EyeView::new(c, gaze, m.radius, m.pupil_radius, m.iris_radius, scale)
        });

        // Shade every pixel once.
        let (w, rows) = (self.target.width, self.target.rows);
        self.radiance.resize(w * rows, 0.0);
        let ea = self.head.eye_albedo;
        for r in 0..rows {
            let fy = self.target.frame_row(r);
            let bg = &self.background.radiance[fy * w..(fy + 1) * w];
            // The room first, then the pixels something covers.
            for (o, &b) in self.radiance[r * w..(r + 1) * w].iter_mut().zip(bg) {
                *o = b * light;
            }
            for x in 0..w {
                let i = r * w + x;
                let id = self.target.id[i];
                if id == NO_TRIANGLE {
                    continue;
                }
                let v = {
                    let [b1, b2] = self.target.bary[i];
                    let b0 = 1.0 - b1 - b2;
                    if id < PROP_ID {
                        let tri = self.head.triangles[id as usize];
                        let [a, b, c] = tri.map(|k| k as usize);
                        let s = b0 * self.shade[a] + b1 * self.shade[b] + b2 * self.shade[c];
                        match self.head.tri_kind[id as usize] {
                            TriKind::Surface => {
                                let (ua, ub, uc) = (self.head.uv[a], self.head.uv[b], self.head.uv[c]);
                                let u = b0 * ua[0] + b1 * ub[0] + b2 * uc[0];
                                let vv = b0 * ua[1] + b1 * ub[1] + b2 * uc[1];
                                s * self.texture.at(u, vv)
                            }
                            TriKind::Plain => s,
                            TriKind::Hair => {
                                let (ua, ub, uc) = (self.head.uv[a], self.head.uv[b], self.head.uv[c]);
                                let u = b0 * ua[0] + b1 * ub[0] + b2 * uc[0];
                                let vv = b0 * ua[1] + b1 * ub[1] + b2 * uc[1];
                                s * self.hair.at(u, vv)
                            }
                            TriKind::Eye(e) => {
                                let view = &eye_views[e as usize];
                                let dir = cam.ray(Vec2::new(x as f32, fy as f32));
                                let p = view.hit(dir).unwrap_or(dir * self.target.depth[i]);
                                eyes::shade(view, p, ea.sclera, ea.iris, ea.pupil, outer) * light
                            }
                        }
                    } else {
                        let prop = &self.props[((id >> 24) - 1) as usize];
                        let [a, b, c] = prop.mesh.triangles[(id & 0xFF_FFFF) as usize].map(|k| k as usize);
                        let s = b0 * prop.shade[a] + b1 * prop.shade[b] + b2 * prop.shade[c];
                        if prop.textured {
                            let (ua, ub, uc) = (prop.mesh.uv[a], prop.mesh.uv[b], prop.mesh.uv[c]);
                            let u = b0 * ua[0] + b1 * ub[0] + b2 * uc[0];
                            let vv = b0 * ua[1] + b1 * ub[1] + b2 * uc[1];
                            s * self.texture.at(u, vv)
                        } else {
                            s
                        }
                    }
                };
                self.radiance[i] = v;
            }
        }

        // Specular spots: corneal glints, and glare on the lenses.
        let mut spots: Vec<Spot> = Vec::new();
        let leds: &[Vec3] = if outer { &OUTER_LEDS } else { &[Vec3::ZERO] };
        let led_peak = if outer { 1.4 } else { 3.0 };
        for (e, v) in eye_views.iter().enumerate() {
            let cornea = v.centre + v.gaze * (v.radius + CORNEA_BULGE_MM - CORNEA_RADIUS_MM);
            for &led in leds {
                let g = specular_point(cornea, CORNEA_RADIUS_MM, led);
                // Only on the cornea's cap, not on the sclera.
                if (g - cornea).normalize_or_zero().dot(v.gaze) < 0.7 {
                    continue;
                }
                if let Some(at) = cam.project(g) {
                    spots.push(Spot {
                        at,
                        radius: 0.6,
                        peak: led_peak * light,
                        z: g.z,
                        disc: false,
                        eye: Some(e as u8),
                    });
                }
            }
        }
        self.geom.glare.clear();
        if let Some(glare_mm) = state.glasses {
            for lens in &self.lenses {
                let lc = place.apply(lens.sphere_centre);
                for &led in leds {
                    let g = specular_point(lc, lens.sphere_radius, led);
                    if !in_lens(lens, &place, g) {
                        continue;
                    }
                    if let Some(at) = cam.project(g) {
                        // The outer ring's LEDs are single, dimmer points: smaller spots.
                        let r = glare_mm * cam.scale_at(g.z) * if outer { 0.4 } else { 1.0 };
                        let spot = Spot {
                            at,
                            radius: r,
                            peak: 4.0 * light.sqrt(),
                            z: g.z,
                            disc: true,
                            eye: None,
                        };
                        spots.push(spot);
                        self.geom.glare.push(spot);
                    }
                }
            }
            // Lenses pass about 92 % of near infrared each way.
            specular::dim_lenses(&self.target, cam, &self.lenses, &place, &mut self.radiance);
        }
        for s in &spots {
            specular::draw_spot(&self.target, &self.head, &mut self.radiance, s);
        }

        // In low light the camera's automatic gain makes up half the loss (in log
        // terms), raising the noise by the same factor.
        let agc = 1.0 / light.max(1e-3).sqrt();
        let sigma = state.noise_sigma * agc;
        let gain = GAIN * self.exposure(t) * agc;
        expose_field(
            &self.radiance,
            &mut self.tmp,
            w,
            rows,
            parity,
            gain,
            sigma,
            rng,
            &self.gauss,
            frame,
        );
        state
    }
}

/// A camera-frame point on screen; points behind the near plane become NaN, which
/// the rasterizer skips.
fn to_screen(cam: &Camera, p: Vec3) -> ScreenVertex {
    match cam.project(p) {
        Some(s) => ScreenVertex {
            x: s.x,
            y: s.y,
            z: p.z,
        },
        None => ScreenVertex {
            x: f32::NAN,
            y: f32::NAN,
            z: p.z,
        },
    }
}

/// Area-weighted vertex normals, oriented toward the camera where they face it (the
/// surfaces are lit from the camera, and a surface turned away is hidden anyway).
pub fn vertex_normals(pos: &[Vec3], tris: &[[u32; 3]], out: &mut Vec<Vec3>) {
    out.clear();
    out.resize(pos.len(), Vec3::ZERO);
    for t in tris {
        let [a, b, c] = t.map(|k| k as usize);
        if a >= pos.len() || b >= pos.len() || c >= pos.len() {
            continue;
        }
        let n = (pos[b] - pos[a]).cross(pos[c] - pos[a]);
        out[a] += n;
        out[b] += n;
        out[c] += n;
    }
    for (n, p) in out.iter_mut().zip(pos) {
        let u = n.normalize_or_zero();
        // Two-sided: light whichever side faces the camera.
        *n = if u.dot(*p) > 0.0 { -u } else { u };
    }
}
