//! The GPU device: a wgpu adapter, device and queue.
//!
//! On machines without a GPU, wgpu finds Mesa's llvmpipe through GL (EGL, no display
//! needed). The adapter is requested with `force_fallback_adapter` false over the
//! primary backends plus GL, and a software adapter is accepted: the render tests run
//! on it and must not skip.

use super::RenderError;

/// A device and queue to render with, and what adapter they run on.
#[derive(Clone, Debug)]
pub struct Gpu {
    /// The adapter.
    pub adapter: wgpu::Adapter,
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
}

impl Gpu {
    /// A device for offscreen rendering on whatever adapter the machine has,
    /// software included.
    ///
    /// # Errors
    /// [`RenderError::NoAdapter`] when no backend offers an adapter (on Linux without a
    /// GPU: install Mesa's EGL and GL drivers, `libegl1 libegl-mesa0 libgl1-mesa-dri`),
    /// [`RenderError::Device`] when the device cannot be created.
    pub fn headless() -> Result<Gpu, RenderError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
        desc.backends = (wgpu::Backends::PRIMARY | wgpu::Backends::GL).with_env();
        let instance = wgpu::Instance::new(desc);
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            ..Default::default()
        }))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        Gpu::on(adapter)
    }

    /// A device on a chosen adapter (a window layer picks one compatible with its
    /// surface).
    ///
    /// # Errors
    /// [`RenderError::Device`] when the device cannot be created.
    pub fn on(adapter: wgpu::Adapter) -> Result<Gpu, RenderError> {
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("facecast"),
            required_features: wgpu::Features::empty(),
            required_limits: wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .map_err(|e| RenderError::Device(e.to_string()))?;
        Ok(Gpu {
            adapter,
            device,
            queue,
        })
    }

    /// A one-line description of the adapter, for logs and reports.
    pub fn describe(&self) -> String {
        let i = self.adapter.get_info();
        format!("{} ({:?}, {:?})", i.name, i.backend, i.device_type)
    }

    /// The MSAA sample count to use for `format`: `wanted` (1 or 4) where the adapter
    /// supports it for colour and depth, else 1.
    pub fn samples_for(&self, format: wgpu::TextureFormat, wanted: u32) -> u32 {
        let flags = self.adapter.get_texture_format_features(format).flags;
        let depth = self
            .adapter
            .get_texture_format_features(super::renderer::DEPTH_FORMAT)
            .flags;
        if wanted > 1 && flags.sample_count_supported(wanted) && depth.sample_count_supported(wanted) {
            wanted
        } else {
            1
        }
    }

    /// The sample count for live rendering: 4× MSAA on a hardware adapter; none on a
    /// software one (llvmpipe), where 4× MSAA costs about three times the frame time
    /// (measured 70 ms against 20 ms at 640×480 on this machine's two cores).
    pub fn live_samples(&self) -> u32 {
        if self.adapter.get_info().device_type == wgpu::DeviceType::Cpu {
            1
        } else {
            4
        }
    }
}

/// Give Mesa an `XDG_RUNTIME_DIR` when the environment has none, so that the software
/// adapter does not warn on every start (`facecast-runtime` in the temporary
/// directory, private to the user). Binaries call it first thing in `main`.
///
/// # Safety
/// It sets an environment variable, which is only sound while no other thread runs
/// (see [`std::env::set_var`]): call it before starting any.
pub unsafe fn ensure_runtime_dir() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return;
    }
    let dir = std::env::temp_dir().join("facecast-runtime");
    if std::fs::create_dir_all(&dir).is_ok() {
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700));
        }
        // SAFETY: the caller guarantees no other thread exists yet.
        unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
    }
}
