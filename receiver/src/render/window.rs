//! The window layer (`listen --window`): a thin winit 0.30 application around
//! [`AvatarRenderer`] drawing into a wgpu surface.
//!
//! winit's event loop must own the main thread, so the daemon (its tokio runtime) runs
//! on another thread and hands the window what to show through a [`DisplaySender`], a
//! wrapper of winit's event-loop proxy: [`Shown::Avatar`] when a call starts,
//! [`Shown::Frame`] for every frame the pipeline delivers, [`Shown::Stop`] when the
//! daemon ends. The window redraws continuously with `PresentMode::Fifo`, so vsync holds
//! the display rate (60 Hz on a usual screen) while frames arrive at 15–30 fps; each
//! redraw shows [`Interpolator::sample`] of the last two frames (one frame interval
//! behind the data, never extrapolated); where presenting does not block (Xvfb has no
//! vblank), the loop waits out the rest of a 60 Hz interval itself. Closing the window calls the `on_close` hook
//! given to [`Display::run`] (the binary raises SIGINT, so the daemon stops as on Ctrl-C)
//! and ends the loop.

use std::sync::Arc;
use std::time::{Duration, Instant};

use glam::Vec3;
use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{StartCause, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop, EventLoopProxy, OwnedDisplayHandle};
use winit::window::{Window, WindowId};

use super::{AvatarRenderer, Framing, Gpu, Interpolator, RenderError, RenderMesh};

/// The display interval held when presenting does not wait for vsync (Xvfb, some
/// compositors): 60 Hz.
const DISPLAY_INTERVAL: Duration = Duration::from_nanos(1_000_000_000 / 60);

/// What the daemon hands the window.
#[derive(Debug)]
pub enum Shown {
    /// A call started with this avatar: its mesh and framing (replaces the last one).
    Avatar(RenderMesh, Framing),
    /// One delivered frame's posed vertices, in arrival order.
    Frame(Vec<Vec3>),
    /// The daemon ended: close the window.
    Stop,
}

/// What can go wrong opening or driving the window.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WindowError {
    /// The event loop could not start (no display: set `DISPLAY`, or run under Xvfb).
    #[error("cannot open a window ({0}); is DISPLAY set? without a screen use --headless")]
    EventLoop(String),
    /// The window or its wgpu surface could not be created or configured.
    #[error("the window's surface: {0}")]
    Surface(String),
    /// The renderer failed.
    #[error("{0}")]
    Render(#[from] RenderError),
}

/// What a window run did, for the exit report and the tests.
#[derive(Clone, Debug, Default)]
pub struct WindowReport {
    /// Pictures presented to the surface.
    pub presented: u64,
    /// Frames received from the daemon.
    pub frames: u64,
    /// Seconds from the first presented picture to the end of the loop.
    pub seconds: f64,
    /// The adapter the window rendered on ([`Gpu::describe`]).
    pub adapter: String,
}

/// Sends what to show to the window from any thread.
#[derive(Clone, Debug)]
pub struct DisplaySender(EventLoopProxy<Shown>);

impl DisplaySender {
    /// Hand `what` to the window; false once the window is gone.
    pub fn send(&self, what: Shown) -> bool {
        self.0.send_event(what).is_ok()
    }
}

/// The window's event loop, created before it runs so senders can be handed out.
pub struct Display {
    event_loop: EventLoop<Shown>,
}

impl Display {
    /// The event loop. winit requires the main thread; `any_thread` lifts that on X11
    /// (tests, whose harness runs them on other threads).
    ///
    /// # Errors
    /// [`WindowError::EventLoop`] when there is no display to connect to.
    pub fn new(any_thread: bool) -> Result<Display, WindowError> {
        let mut builder = EventLoop::<Shown>::with_user_event();
        #[cfg(all(unix, not(target_os = "macos")))]
        {
            use winit::platform::x11::EventLoopBuilderExtX11;
            builder.with_any_thread(any_thread);
        }
        #[cfg(not(all(unix, not(target_os = "macos"))))]
        let _ = any_thread;
        let event_loop = builder
            .build()
            .map_err(|e| WindowError::EventLoop(e.to_string()))?;
        Ok(Display { event_loop })
    }

    /// A sender for the daemon's thread.
    pub fn sender(&self) -> DisplaySender {
        DisplaySender(self.event_loop.create_proxy())
    }

    /// Open a `width × height` window titled `title` and show what is sent until
    /// [`Shown::Stop`] or the window is closed (then `on_close` runs first).
    ///
    /// # Errors
    /// A window, surface or adapter that cannot be made, or a failed draw.
    pub fn run(
        self,
        title: &str,
        (width, height): (u32, u32),
        on_close: impl FnMut(),
    ) -> Result<WindowReport, WindowError> {
        let mut app = App {
            title: title.to_string(),
            size: (width, height),
            on_close,
            display: self.event_loop.owned_display_handle(),
            live: None,
            avatar: None,
            interp: Interpolator::new(),
            t0: Instant::now(),
            first: None,
            last_present: None,
            report: WindowReport::default(),
            error: None,
        };
        self.event_loop
            .run_app(&mut app)
            .map_err(|e| WindowError::EventLoop(e.to_string()))?;
        if let Some(e) = app.error {
            return Err(e);
        }
        app.report.seconds = app.first.map_or(0.0, |t| t.elapsed().as_secs_f64());
        Ok(app.report)
    }
}

/// The window and everything drawn into it, made when the loop resumes.
struct Live {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    gpu: Gpu,
    renderer: Option<AvatarRenderer>,
}

struct App<F> {
    title: String,
    size: (u32, u32),
    on_close: F,
    display: OwnedDisplayHandle,
    live: Option<Live>,
    /// The avatar sent before the window existed.
    avatar: Option<(RenderMesh, Framing)>,
    interp: Interpolator,
    t0: Instant,
    first: Option<Instant>,
    last_present: Option<Instant>,
    report: WindowReport,
    error: Option<WindowError>,
}

impl<F: FnMut()> App<F> {
    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<Live, WindowError> {
        let attrs = Window::default_attributes()
            .with_title(self.title.clone())
            .with_inner_size(PhysicalSize::new(self.size.0, self.size.1));
        let window = Arc::new(
            event_loop
                .create_window(attrs)
                .map_err(|e| WindowError::Surface(e.to_string()))?,
        );
        // On GL (llvmpipe through EGL) presenting needs the display connection.
        let mut desc = wgpu::InstanceDescriptor::new_with_display_handle(Box::new(self.display.clone()));
        desc.backends = (wgpu::Backends::PRIMARY | wgpu::Backends::GL).with_env();
        let instance = wgpu::Instance::new(desc);
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| WindowError::Surface(e.to_string()))?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: Some(&surface),
            ..Default::default()
        }))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let gpu = Gpu::on(adapter)?;
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&gpu.adapter, size.width.max(1), size.height.max(1))
            .ok_or_else(|| WindowError::Surface("the adapter cannot present to this window".into()))?;
        // The shader writes linear light; an sRGB target encodes it (as headless does).
        let caps = surface.get_capabilities(&gpu.adapter);
        if let Some(f) = caps.formats.iter().find(|f| f.is_srgb()) {
            config.format = *f;
        }
        config.present_mode = wgpu::PresentMode::Fifo;
        surface.configure(&gpu.device, &config);
        self.report.adapter = gpu.describe();
        Ok(Live {
            window,
            surface,
            config,
            gpu,
            renderer: None,
        })
    }

    fn set_avatar(live: &mut Live, mesh: RenderMesh, framing: Framing) {
        let samples = live.gpu.live_samples();
        live.renderer = Some(AvatarRenderer::new(
            &live.gpu,
            live.config.format,
            mesh,
            framing,
            samples,
        ));
    }

    /// Draw the interpolated frame and present it; false when nothing was presented
    /// (before the first frame, or the surface was not ready).
    fn redraw(&mut self) -> Result<bool, WindowError> {
        let t = self.t0.elapsed().as_secs_f64();
        let (Some(live), Some(positions)) = (self.live.as_mut(), self.interp.sample(t)) else {
            return Ok(false);
        };
        let Some(renderer) = live.renderer.as_mut() else {
            return Ok(false);
        };
        let texture = match live.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t) => t,
            wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => return Ok(false),
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                live.surface.configure(&live.gpu.device, &live.config);
                return Ok(false);
            }
            wgpu::CurrentSurfaceTexture::Validation => {
                return Err(WindowError::Surface(
                    "acquiring the next picture failed validation".into(),
                ));
            }
        };
        let view = texture
            .texture
            .create_view(&wgpu::TextureViewDescriptor::default());
        renderer.draw(&live.gpu, &view, live.config.width, live.config.height, positions)?;
        live.window.pre_present_notify();
        live.gpu.queue.present(texture);
        self.report.presented += 1;
        let now = Instant::now();
        self.first.get_or_insert(now);
        self.last_present = Some(now);
        Ok(true)
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, e: WindowError) {
        self.error = Some(e);
        event_loop.exit();
    }
}

impl<F: FnMut()> ApplicationHandler<Shown> for App<F> {
    fn new_events(&mut self, event_loop: &ActiveEventLoop, cause: StartCause) {
        if let StartCause::ResumeTimeReached { .. } = cause {
            event_loop.set_control_flow(ControlFlow::Wait);
            if let Some(live) = &self.live {
                live.window.request_redraw();
            }
        }
    }

    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.live.is_some() {
            return;
        }
        match self.open(event_loop) {
            Ok(mut live) => {
                if let Some((mesh, framing)) = self.avatar.take() {
                    App::<F>::set_avatar(&mut live, mesh, framing);
                }
                live.window.request_redraw();
                self.live = Some(live);
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn user_event(&mut self, event_loop: &ActiveEventLoop, what: Shown) {
        match what {
            Shown::Avatar(mesh, framing) => {
                self.interp = Interpolator::new();
                match self.live.as_mut() {
                    Some(live) => App::<F>::set_avatar(live, mesh, framing),
                    None => self.avatar = Some((mesh, framing)),
                }
            }
            Shown::Frame(positions) => {
                self.interp.push(self.t0.elapsed().as_secs_f64(), &positions);
                self.report.frames += 1;
                if let Some(live) = &self.live {
                    live.window.request_redraw();
                }
            }
            Shown::Stop => event_loop.exit(),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        match event {
            WindowEvent::CloseRequested => {
                (self.on_close)();
                event_loop.exit();
            }
            WindowEvent::Resized(size) => {
                if let Some(live) = self.live.as_mut() {
                    live.config.width = size.width.max(1);
                    live.config.height = size.height.max(1);
                    live.surface.configure(&live.gpu.device, &live.config);
                }
            }
            WindowEvent::RedrawRequested => match self.redraw() {
                // Continuous redraw: Fifo blocks in presenting, so vsync sets the pace;
                // when it did not block, wait for the next 60 Hz tick (`new_events`).
                // Otherwise the next frame from the daemon asks for a redraw.
                Ok(true) => {
                    let next = self.last_present.map(|t| t + DISPLAY_INTERVAL);
                    match (next, &self.live) {
                        (Some(next), Some(_)) if next > Instant::now() => {
                            event_loop.set_control_flow(ControlFlow::WaitUntil(next));
                        }
                        (_, Some(live)) => live.window.request_redraw(),
                        _ => {}
                    }
                }
                Ok(false) => {}
                Err(e) => self.fail(event_loop, e),
            },
            _ => {}
        }
    }
}
