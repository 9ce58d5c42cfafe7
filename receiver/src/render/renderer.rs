//! The avatar renderer: draws an animated avatar into any texture view it is given
//! (STYLE.md 5, after wgpu's `Example::render(view, device, queue)`). It owns its
//! pipeline, buffers and its MSAA and depth attachments; it knows nothing of windows
//! or files.

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

use super::RenderError;
use super::camera::Framing;
use super::gpu::Gpu;
use super::mesh::{CornerSurface, CornerVertex, RenderMesh};
use super::palette::BACKGROUND;

/// The depth buffer's format.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The lights, model frame (`y` down, `−z` toward the viewer): directions toward each
/// light and linear colours.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lights {
    /// Toward the key light.
    pub key_dir: Vec3,
    /// Key colour and intensity.
    pub key_color: Vec3,
    /// Toward the fill light.
    pub fill_dir: Vec3,
    /// Fill colour and intensity.
    pub fill_color: Vec3,
    /// Ambient light.
    pub ambient: Vec3,
}

impl Default for Lights {
    /// A warm key from the upper left in front, a cool dimmer fill from the right.
    fn default() -> Lights {
        Lights {
            key_dir: Vec3::new(-0.45, -0.55, -0.70).normalize(),
            key_color: Vec3::new(1.0, 0.96, 0.9) * 0.95,
            fill_dir: Vec3::new(0.8, -0.05, -0.6).normalize(),
            fill_color: Vec3::new(0.75, 0.82, 1.0) * 0.35,
            ambient: Vec3::new(0.16, 0.17, 0.2),
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct Globals {
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    key_dir: [f32; 4],
    key_color: [f32; 4],
    fill_dir: [f32; 4],
    fill_color: [f32; 4],
    ambient: [f32; 4],
}

fn globals(view_proj: Mat4, eye: Vec3, l: &Lights) -> Globals {
    Globals {
        view_proj: view_proj.to_cols_array_2d(),
        eye: eye.extend(1.0).to_array(),
        key_dir: l.key_dir.extend(0.0).to_array(),
        key_color: l.key_color.extend(0.0).to_array(),
        fill_dir: l.fill_dir.extend(0.0).to_array(),
        fill_color: l.fill_color.extend(0.0).to_array(),
        ambient: l.ambient.extend(0.0).to_array(),
    }
}

/// MSAA colour and depth attachments of one size.
#[derive(Debug)]
struct Attachments {
    width: u32,
    height: u32,
    msaa: Option<wgpu::TextureView>,
    depth: wgpu::TextureView,
}

/// Draws one avatar.
#[derive(Debug)]
pub struct AvatarRenderer {
    pipeline: wgpu::RenderPipeline,
    globals: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    surfaces: wgpu::Buffer,
    corners_buf: wgpu::Buffer,
    corners: Vec<CornerVertex>,
    mesh: RenderMesh,
    framing: Framing,
    lights: Lights,
    format: wgpu::TextureFormat,
    samples: u32,
    attachments: Option<Attachments>,
}

impl AvatarRenderer {
    /// A renderer of `mesh` framed by `framing`, drawing into views of `format` with
    /// `samples`× MSAA (1 or 4; 1 where the adapter cannot).
    pub fn new(
        gpu: &Gpu,
        format: wgpu::TextureFormat,
        mesh: RenderMesh,
        framing: Framing,
        samples: u32,
    ) -> AvatarRenderer {
        let device = &gpu.device;
        let samples = gpu.samples_for(format, samples);
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("avatar shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("globals layout"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("globals"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("avatar layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let corner_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
        let surface_attrs = wgpu::vertex_attr_array![2 => Float32x4, 3 => Float32x4];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("avatar"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[
                    Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<CornerVertex>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &corner_attrs,
                    }),
                    Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<CornerSurface>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &surface_attrs,
                    }),
                ],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState {
                count: samples,
                ..Default::default()
            },
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let surfaces = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("surfaces"),
            contents: bytemuck::cast_slice(mesh.surfaces()),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let corners_buf = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("corners"),
            size: (mesh.corner_count() * std::mem::size_of::<CornerVertex>()).max(16) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        AvatarRenderer {
            pipeline,
            globals,
            bind_group,
            surfaces,
            corners_buf,
            corners: Vec::new(),
            mesh,
            framing,
            lights: Lights::default(),
            format,
            samples,
            attachments: None,
        }
    }

    /// The format of the views it draws into.
    pub fn format(&self) -> wgpu::TextureFormat {
        self.format
    }

    /// The MSAA sample count in use.
    pub fn samples(&self) -> u32 {
        self.samples
    }

    /// Replace the lights.
    pub fn set_lights(&mut self, lights: Lights) {
        self.lights = lights;
    }

    fn attachments(&mut self, device: &wgpu::Device, width: u32, height: u32) -> &Attachments {
        let stale = self
            .attachments
            .as_ref()
            .is_none_or(|a| a.width != width || a.height != height);
        if stale {
            let size = wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            };
            let make = |format, label| {
                device
                    .create_texture(&wgpu::TextureDescriptor {
                        label: Some(label),
                        size,
                        mip_level_count: 1,
                        sample_count: self.samples,
                        dimension: wgpu::TextureDimension::D2,
                        format,
                        usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                        view_formats: &[],
                    })
                    .create_view(&Default::default())
            };
            self.attachments = Some(Attachments {
                width,
                height,
                msaa: (self.samples > 1).then(|| make(self.format, "msaa colour")),
                depth: make(DEPTH_FORMAT, "depth"),
            });
        }
        self.attachments.as_ref().expect("set above")
    }

    /// Draw the avatar at `positions` (the animated, posed vertices, model frame) into
    /// `view`, a `width × height` view of this renderer's format, over the plain
    /// background. Submits the work; it does not wait for it.
    ///
    /// # Errors
    /// [`RenderError::Mesh`] when `positions` does not fit the mesh,
    /// [`RenderError::Size`] for an empty target.
    pub fn draw(
        &mut self,
        gpu: &Gpu,
        view: &wgpu::TextureView,
        width: u32,
        height: u32,
        positions: &[Vec3],
    ) -> Result<(), RenderError> {
        if width == 0 || height == 0 {
            return Err(RenderError::Size { width, height });
        }
        let mut corners = std::mem::take(&mut self.corners);
        let built = self.mesh.corners_into(positions, &mut corners);
        self.corners = corners;
        built?;
        let vp = self.framing.view_projection(width as f32 / height as f32);
        let g = globals(vp, self.framing.eye(), &self.lights);
        gpu.queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&g));
        gpu.queue
            .write_buffer(&self.corners_buf, 0, bytemuck::cast_slice(&self.corners));
        let count = self.corners.len() as u32;
        let a = self.attachments(&gpu.device, width, height);
        let (color_view, resolve) = match &a.msaa {
            Some(m) => (m, Some(view)),
            None => (view, None),
        };
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("avatar"),
            });
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("avatar"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: color_view,
                    depth_slice: None,
                    resolve_target: resolve,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: BACKGROUND[0],
                            g: BACKGROUND[1],
                            b: BACKGROUND[2],
                            a: 1.0,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &a.depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.set_vertex_buffer(0, self.corners_buf.slice(..));
            pass.set_vertex_buffer(1, self.surfaces.slice(..));
            pass.draw(0..count, 0..1);
        }
        gpu.queue.submit([encoder.finish()]);
        Ok(())
    }
}
