//! The wgpu renderer of the laparoscopic view (feature `gui`).
//!
//! Owns the GPU side of the simulator: adapter and device acquisition
//! ([`Gpu`]), the lit scene pipeline of `shaders/scene.wgsl` with MSAA
//! ([`Renderer`]), offscreen rendering to an image for `keyhole render`
//! ([`render_image`]), the camera ([`camera`]), scene geometry
//! ([`mesh`]), the default scene layout ([`scene`]) and the run-time checks
//! of the machine (a display, a runtime directory: [`environment`]). The physics
//! library never depends on this module.

pub mod camera;
pub mod environment;
pub mod mesh;
pub mod offscreen;
pub mod scene;

use camera::View;
use mesh::{DrawMesh, Vertex};
use wgpu::util::DeviceExt;

/// Why rendering could not happen.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(
        "no GPU adapter is available ({0}); install a Vulkan or OpenGL driver: the GPU's own, \
         or Mesa's software one (Debian/Ubuntu package `mesa-vulkan-drivers`, with `libvulkan1`)"
    )]
    NoAdapter(String),
    #[error("the GPU device could not be opened: {0}")]
    Device(String),
    #[error("reading the rendered image back failed: {0}")]
    Readback(String),
    #[error("image size {width}x{height} is out of range (1 to {max} pixels a side)")]
    Size { width: u32, height: u32, max: u32 },
}

/// An adapter with its device and queue.
pub struct Gpu {
    pub instance: wgpu::Instance,
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
}

impl Gpu {
    /// A device for offscreen rendering (no window): any adapter, software
    /// ones (lavapipe, llvmpipe) included. `WGPU_BACKEND` picks a backend.
    pub fn headless() -> Result<Gpu, RenderError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        Self::with_instance(instance, None)
    }

    /// A device on `instance` able to present to `surface` (if given).
    pub fn with_instance(instance: wgpu::Instance, surface: Option<&wgpu::Surface<'_>>) -> Result<Gpu, RenderError> {
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: surface,
            apply_limit_buckets: false,
        }))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("keyhole"),
            required_limits: wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .map_err(|e| RenderError::Device(e.to_string()))?;
        Ok(Gpu { instance, adapter, device, queue })
    }

    /// "name (backend, device type)" of the adapter, for logs and README figures.
    pub fn describe(&self) -> String {
        let i = self.adapter.get_info();
        format!("{} ({:?}, {:?})", i.name, i.backend, i.device_type)
    }

    /// The MSAA sample count to use for `format`: 4 where supported, else 1.
    /// A software rasteriser (lavapipe/llvmpipe, device type `Cpu`) gets 1:
    /// it shades every sample on the CPU the physics thread also needs.
    pub fn msaa_samples(&self, format: wgpu::TextureFormat) -> u32 {
        if self.adapter.get_info().device_type == wgpu::DeviceType::Cpu {
            return 1;
        }
        let flags = self.adapter.get_texture_format_features(format).flags;
        if flags.sample_count_supported(4)
            && self.adapter.get_texture_format_features(DEPTH).flags.sample_count_supported(4)
        {
            4
        } else {
            1
        }
    }
}

/// Intensity of the scope's light (the shader's fall-off is 1 at the lens).
const LIGHT: f32 = 1.5;

const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Shading mode of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shading {
    /// Lit: diffuse, specular, wet sheen; metallic instruments.
    Lit,
    /// Flat colour per material (organ red, instruments green, cavity blue,
    /// background black): for tests and picking.
    Mask,
}

/// What changes from frame to frame: the organ and the instruments.
#[derive(Debug, Clone, Default)]
pub struct FrameGeometry {
    pub organ: DrawMesh,
    pub instruments: DrawMesh,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Globals {
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    light: [f32; 4],
    params: [f32; 4],
}

/// A vertex/index buffer pair that grows as needed and is rewritten in place.
struct GpuMesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    count: u32,
}

impl GpuMesh {
    fn new(device: &wgpu::Device, g: &DrawMesh) -> Self {
        // Never empty: wgpu rejects zero-sized vertex buffers in draws.
        let v: &[Vertex] = if g.vertices.is_empty() { &[Vertex::zeroed()] } else { &g.vertices };
        let i: &[u32] = if g.indices.is_empty() { &[0, 0, 0] } else { &g.indices };
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("vertices"),
            contents: bytemuck::cast_slice(v),
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        });
        let indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("indices"),
            contents: bytemuck::cast_slice(i),
            usage: wgpu::BufferUsages::INDEX | wgpu::BufferUsages::COPY_DST,
        });
        Self { vertices, indices, count: g.indices.len() as u32 }
    }

    fn update(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, g: &DrawMesh) {
        let vbytes = std::mem::size_of_val(g.vertices.as_slice()) as u64;
        let ibytes = std::mem::size_of_val(g.indices.as_slice()) as u64;
        if g.vertices.is_empty() || vbytes > self.vertices.size() || ibytes > self.indices.size() {
            *self = Self::new(device, g);
            return;
        }
        queue.write_buffer(&self.vertices, 0, bytemuck::cast_slice(&g.vertices));
        queue.write_buffer(&self.indices, 0, bytemuck::cast_slice(&g.indices));
        self.count = g.indices.len() as u32;
    }
}

use bytemuck::Zeroable;

/// The scene pipeline and its buffers, for one colour format and sample count.
pub struct Renderer {
    pipeline: wgpu::RenderPipeline,
    globals: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    format: wgpu::TextureFormat,
    samples: u32,
    cavity: GpuMesh,
    organ: Option<GpuMesh>,
    instruments: Option<GpuMesh>,
    targets: Option<Targets>,
}

/// Size-dependent render targets (MSAA colour and depth).
struct Targets {
    size: (u32, u32),
    msaa: Option<wgpu::TextureView>,
    depth: wgpu::TextureView,
}

impl Renderer {
    /// The pipeline for `format` at `samples` MSAA samples, with the static
    /// `cavity` geometry.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat, samples: u32, cavity: &DrawMesh) -> Self {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("scene.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/scene.wgsl").into()),
        });
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("globals"),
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
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: globals.as_entire_binding() }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 3 => Float32x4];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("scene"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<Vertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &attributes,
                })],
            },
            // Two-sided: the shader flips back-facing normals, so a capsule
            // pushed through by a probe still shades correctly.
            primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState { count: samples, ..Default::default() },
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState { format, blend: None, write_mask: wgpu::ColorWrites::ALL })],
            }),
            multiview_mask: None,
            cache: None,
        });
        Self {
            pipeline,
            globals,
            bind_group,
            format,
            samples,
            cavity: GpuMesh::new(device, cavity),
            organ: None,
            instruments: None,
            targets: None,
        }
    }

    pub fn format(&self) -> wgpu::TextureFormat {
        self.format
    }

    fn targets(&mut self, device: &wgpu::Device, width: u32, height: u32) {
        if self.targets.as_ref().is_some_and(|t| t.size == (width, height)) {
            return;
        }
        let size = wgpu::Extent3d { width, height, depth_or_array_layers: 1 };
        let texture = |format, label| {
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
        let msaa = (self.samples > 1).then(|| texture(self.format, "msaa colour"));
        let depth = texture(DEPTH, "depth");
        self.targets = Some(Targets { size: (width, height), msaa, depth });
    }

    /// Records the scene seen from `view` into `target` (a
    /// `width`×`height` single-sample view of this renderer's format).
    #[allow(clippy::too_many_arguments)]
    pub fn draw(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        (width, height): (u32, u32),
        frame: &FrameGeometry,
        view: &View,
        shading: Shading,
    ) {
        self.targets(device, width, height);
        match &mut self.organ {
            Some(m) => m.update(device, queue, &frame.organ),
            None => self.organ = Some(GpuMesh::new(device, &frame.organ)),
        }
        match &mut self.instruments {
            Some(m) => m.update(device, queue, &frame.instruments),
            None => self.instruments = Some(GpuMesh::new(device, &frame.instruments)),
        }
        let eye = view.eye;
        // The scope's light sits on its lens ring, a little above the lens.
        let light = eye + view.up * 3.0;
        let globals = Globals {
            view_proj: view.view_proj(width as f64 / height as f64).to_cols_array_2d(),
            eye: eye.as_vec3().extend(1.0).to_array(),
            light: light.as_vec3().extend(1.0).to_array(),
            params: [if shading == Shading::Mask { 1.0 } else { 0.0 }, LIGHT, 0.0, 0.0],
        };
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        let targets = self.targets.as_ref().expect("targets were just made");
        let (colour, resolve) = match &targets.msaa {
            Some(msaa) => (msaa, Some(target)),
            None => (target, None),
        };
        let background = if shading == Shading::Mask {
            wgpu::Color::BLACK
        } else {
            wgpu::Color { r: 0.004, g: 0.002, b: 0.002, a: 1.0 }
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: colour,
                depth_slice: None,
                resolve_target: resolve,
                ops: wgpu::Operations { load: wgpu::LoadOp::Clear(background), store: wgpu::StoreOp::Store },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        for mesh in [Some(&self.cavity), self.organ.as_ref(), self.instruments.as_ref()].into_iter().flatten() {
            if mesh.count == 0 {
                continue;
            }
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..mesh.count, 0, 0..1);
        }
    }
}

/// Largest image side `render_image` accepts.
pub const MAX_SIDE: u32 = 8192;

/// Renders one frame offscreen and reads it back as an RGBA image.
pub fn render_image(
    gpu: &Gpu,
    renderer: &mut Renderer,
    width: u32,
    height: u32,
    frame: &FrameGeometry,
    view: &View,
    shading: Shading,
) -> Result<image::RgbaImage, RenderError> {
    let max = MAX_SIDE.min(gpu.device.limits().max_texture_dimension_2d);
    if width == 0 || height == 0 || width > max || height > max {
        return Err(RenderError::Size { width, height, max });
    }
    let device = &gpu.device;
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("offscreen"),
        size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: renderer.format(),
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let target = texture.create_view(&Default::default());
    let mut encoder = device.create_command_encoder(&Default::default());
    renderer.draw(device, &gpu.queue, &mut encoder, &target, (width, height), frame, view, shading);
    // Rows of a texture-to-buffer copy are padded to 256 bytes.
    let row = 4 * width;
    let padded = row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: padded as u64 * height as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(height),
            },
        },
        wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
    );
    gpu.queue.submit([encoder.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    buffer.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| RenderError::Readback(e.to_string()))?;
    rx.recv().map_err(|e| RenderError::Readback(e.to_string()))?.map_err(|e| RenderError::Readback(e.to_string()))?;
    let data = buffer.slice(..).get_mapped_range().map_err(|e| RenderError::Readback(e.to_string()))?;
    let mut pixels = Vec::with_capacity((row * height) as usize);
    for y in 0..height as usize {
        let start = y * padded as usize;
        pixels.extend_from_slice(&data[start..start + row as usize]);
    }
    drop(data);
    buffer.unmap();
    if matches!(renderer.format(), wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb) {
        for p in pixels.chunks_mut(4) {
            p.swap(0, 2);
        }
    }
    image::RgbaImage::from_raw(width, height, pixels).ok_or_else(|| RenderError::Readback("short image".into()))
}

/// The offscreen colour format (sRGB, so the shader works in linear light).
pub const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
