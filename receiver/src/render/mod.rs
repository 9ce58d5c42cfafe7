//! The renderer (wgpu 30): draws the animated avatar into any texture view it is given
//! (STYLE.md 5). Meshes and matrices are built by pure CPU functions ([`mesh`],
//! [`camera`]) with unit tests; [`renderer::AvatarRenderer`] draws; the headless layer
//! ([`offscreen`], [`Headless`]) reads pictures back for PNG and Y4M ([`image`]);
//! [`interp`] holds a display rate above the data rate; [`window`] shows it live (winit).
//!
//! What is drawn: the skin with smooth normals recomputed every frame, shaded with a
//! key and a fill light (wrapped diffuse and a weak highlight), the lips, brows and
//! hair in their colours, eyeballs with sclera, iris and pupil that the animation turns,
//! the lids the animation closes over them, the mouth cavity seen when the lips part,
//! and a plain background.

pub mod camera;
pub mod gpu;
pub mod image;
pub mod interp;
pub mod mesh;
pub mod offscreen;
pub mod palette;
pub mod renderer;
pub mod showcase;
pub mod window;

use std::time::Instant;

use facecast_face::Head;
use glam::Vec3;

use crate::avatar::{Avatar, AvatarError};
use crate::builtin::from_head;
pub use camera::Framing;
pub use gpu::Gpu;
pub use image::{ColorY4mWriter, Difference, RgbaImage, compare};
pub use interp::Interpolator;
pub use mesh::{MeshError, RenderMesh};
pub use offscreen::Offscreen;
pub use renderer::AvatarRenderer;

/// What can go wrong rendering.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// No graphics adapter, not even a software one.
    #[error(
        "no graphics adapter found ({0}); on Linux without a GPU install Mesa's EGL and GL drivers (libegl1, libegl-mesa0, libgl1-mesa-dri)"
    )]
    NoAdapter(String),
    /// The device could not be created on the adapter.
    #[error("the graphics device could not be created: {0}")]
    Device(String),
    /// A target size that cannot be rendered.
    #[error("cannot render a {width}×{height} picture; give sides from 1 to 8192 pixels")]
    Size {
        /// Width asked for.
        width: u32,
        /// Height asked for.
        height: u32,
    },
    /// The mesh and the positions do not belong together.
    #[error("render mesh: {0}")]
    Mesh(#[from] MeshError),
    /// Copying the picture back failed.
    #[error("reading the picture back from the GPU: {0}")]
    Readback(String),
    /// A picture file could not be read or written.
    #[error("picture file: {0}")]
    Io(String),
    /// The avatar could not be built or loaded.
    #[error("{0}")]
    Avatar(#[from] AvatarError),
    /// The avatar has nothing to frame.
    #[error("the avatar has no finite vertices to frame")]
    Empty,
}

/// An avatar ready to animate and render: its face-model head (materials), the
/// animation avatar, the render mesh and the framing of its neutral pose.
#[derive(Clone, Debug)]
pub struct LoadedAvatar {
    /// The head it was built from.
    pub head: Head,
    /// The animation avatar ([`crate::Pipeline::new`], [`crate::Animator::new`]).
    pub avatar: Avatar,
    /// Its render mesh.
    pub mesh: RenderMesh,
    /// The portrait framing.
    pub framing: Framing,
}

/// Load the avatar a user names: "male", "female", or the path of an OBJ mesh with its
/// `NAME.landmarks.json` beside it (as [`crate::builtin::avatar`]).
///
/// # Errors
/// [`RenderError::Avatar`] for an unknown name or a file that does not load.
pub fn load_avatar(spec: &str) -> Result<LoadedAvatar, RenderError> {
    let path = std::path::Path::new(spec);
    let (head, name) = if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("obj")) {
        let marks = path.with_extension("landmarks.json");
        let head = Head::load_obj(path, &marks).map_err(AvatarError::from)?;
        let name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or(spec)
            .to_string();
        (head, name)
    } else {
        let head = match spec {
            "male" => Head::male(),
            "female" => Head::female(),
            _ => {
                return Err(AvatarError::Unknown {
                    name: spec.to_string(),
                }
                .into());
            }
        };
        (head, spec.to_string())
    };
    let avatar = from_head(&head, &name)?;
    let mesh = RenderMesh::from_head(&head, &palette::Palette::for_avatar(&name))?;
    let framing = Framing::fit(head.positions()).ok_or(RenderError::Empty)?;
    Ok(LoadedAvatar {
        head,
        avatar,
        mesh,
        framing,
    })
}

/// The whole headless path: a device, a renderer and an offscreen target. It renders
/// exactly the frames asked for.
#[derive(Debug)]
pub struct Headless {
    gpu: Gpu,
    renderer: AvatarRenderer,
    target: Offscreen,
}

impl Headless {
    /// A `width × height` headless renderer of `mesh` framed by `framing`, with 4×
    /// MSAA where the adapter has it (the pictures and the golden tests).
    ///
    /// # Errors
    /// [`RenderError`] when no adapter or device is available or the size is wrong.
    pub fn new(mesh: RenderMesh, framing: Framing, width: u32, height: u32) -> Result<Headless, RenderError> {
        Headless::on(Gpu::headless()?, mesh, framing, width, height, 4)
    }

    /// [`Headless::new`] on a device already made (wgpu devices are shared handles),
    /// with `samples`× MSAA (1 or 4).
    ///
    /// # Errors
    /// [`RenderError::Size`] for a wrong size.
    pub fn on(
        gpu: Gpu,
        mesh: RenderMesh,
        framing: Framing,
        width: u32,
        height: u32,
        samples: u32,
    ) -> Result<Headless, RenderError> {
        let target = Offscreen::new(&gpu, width, height)?;
        let renderer = AvatarRenderer::new(&gpu, offscreen::OFFSCREEN_FORMAT, mesh, framing, samples);
        Ok(Headless {
            gpu,
            renderer,
            target,
        })
    }

    /// Render the avatar at `positions` (posed vertices) and read the picture back.
    ///
    /// # Errors
    /// [`RenderError`] when the positions do not fit the mesh or the read-back fails.
    pub fn render(&mut self, positions: &[Vec3]) -> Result<RgbaImage, RenderError> {
        let (w, h) = (self.target.width(), self.target.height());
        self.renderer
            .draw(&self.gpu, self.target.view(), w, h, positions)?;
        self.target.read(&self.gpu)
    }

    /// The device in use.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// The renderer.
    pub fn renderer(&self) -> &AvatarRenderer {
        &self.renderer
    }
}

/// Seconds per headless frame: the male avatar animated through the showcase looks
/// (smile, jaw, blink, head turn), rendered at `width × height` with `samples`× MSAA
/// and read back, over `frames` frames after 3 warm-up frames. `facecast bench`
/// reports it as `render_frame_s` at 640×480 with [`Gpu::live_samples`], what the
/// daemon renders with.
///
/// # Errors
/// [`RenderError`] when no device is available.
pub fn render_frame_s(
    width: u32,
    height: u32,
    frames: u32,
    samples: Option<u32>,
) -> Result<f64, RenderError> {
    let loaded = load_avatar("male")?;
    let source = showcase::source(&loaded.head);
    let mut anim = crate::Animator::new(loaded.avatar.clone(), &source);
    let gpu = Gpu::headless()?;
    let samples = samples.unwrap_or_else(|| gpu.live_samples());
    let mut headless = Headless::on(gpu, loaded.mesh.clone(), loaded.framing, width, height, samples)?;
    let looks = showcase::Look::ALL;
    let states: Vec<_> = looks.iter().map(|&l| showcase::state(&loaded.head, l)).collect();
    for s in states.iter().take(3) {
        headless.render(anim.animate(s).posed)?;
    }
    let frames = frames.max(1);
    let t0 = Instant::now();
    for k in 0..frames {
        let s = &states[k as usize % states.len()];
        headless.render(anim.animate(s).posed)?;
    }
    Ok(t0.elapsed().as_secs_f64() / frames as f64)
}
