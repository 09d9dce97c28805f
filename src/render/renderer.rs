//! The frame: one [`Renderer`] draws the laparoscopic view into a target in
//! three passes — the instruments' shadow map from the scope's light
//! ([`super::shadow`]), the lit scene (`shaders/scene.wgsl`, MSAA where the
//! adapter affords it) into a texture at the internal resolution, and the
//! lens pass that brings it into the target ([`super::lens`]). What changes
//! from frame to frame is [`FrameGeometry`]; how it is drawn is
//! [`DrawOptions`].

use super::camera::View;
use super::lens::{Lens, LensPass};
use super::light::ScopeLight;
use super::mesh::{DrawMesh, Vertex};
use super::shadow::ShadowMap;
use bytemuck::Zeroable;
use wgpu::util::DeviceExt;

pub(super) const DEPTH: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Smallest internal render scale [`DrawOptions::render_scale`] takes.
pub const MIN_RENDER_SCALE: f32 = 0.25;

/// Shading mode of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shading {
    /// Lit by the scope's light: diffuse, specular, wet sheen, textured
    /// tissue, metallic instruments, instrument shadows.
    Lit,
    /// Flat colour per material (organ red, instruments green, cavity blue,
    /// background black): for tests and picking. No lens, full resolution.
    Mask,
}

/// How a frame is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrawOptions {
    pub shading: Shading,
    pub lens: Lens,
    /// The scene is drawn at this fraction of the target's size and scaled
    /// up by the lens pass (`MIN_RENDER_SCALE` to 1; a mask is always
    /// drawn at 1).
    pub render_scale: f32,
    /// Instruments cast shadows from the scope's light.
    pub shadows: bool,
}

impl DrawOptions {
    /// The trainee's view: lit, through a 10 mm scope's lens, full
    /// resolution, with shadows.
    pub const SCOPE: DrawOptions =
        DrawOptions { shading: Shading::Lit, lens: Lens::SCOPE_10MM, render_scale: 1.0, shadows: true };
    /// The mask image of the tests.
    pub const MASK: DrawOptions =
        DrawOptions { shading: Shading::Mask, lens: Lens::NONE, render_scale: 1.0, shadows: false };

    /// The internal size of the scene for a target of `size`.
    pub fn internal_size(&self, (w, h): (u32, u32)) -> (u32, u32) {
        if self.shading == Shading::Mask {
            return (w, h);
        }
        let s = self.render_scale.clamp(MIN_RENDER_SCALE, 1.0);
        (((w as f32 * s).round() as u32).max(1), ((h as f32 * s).round() as u32).max(1))
    }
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
    light_view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    light: [f32; 4],
    light_dir: [f32; 4],
    params: [f32; 4],
}

/// A vertex/index buffer pair that grows as needed and is rewritten in place.
pub(super) struct GpuMesh {
    pub(super) vertices: wgpu::Buffer,
    pub(super) indices: wgpu::Buffer,
    pub(super) count: u32,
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

    fn set(slot: &mut Option<GpuMesh>, device: &wgpu::Device, queue: &wgpu::Queue, g: &DrawMesh) {
        match slot {
            Some(m) => m.update(device, queue, g),
            None => *slot = Some(GpuMesh::new(device, g)),
        }
    }
}

/// The passes and their buffers, for one colour format and sample count.
pub struct Renderer {
    pipeline: wgpu::RenderPipeline,
    globals: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    format: wgpu::TextureFormat,
    samples: u32,
    cavity: GpuMesh,
    organ: Option<GpuMesh>,
    instruments: Option<GpuMesh>,
    shadow: ShadowMap,
    lens: LensPass,
    targets: Option<Targets>,
}

/// Size-dependent render targets: the scene texture the lens pass reads,
/// its MSAA colour and its depth, at the internal size.
struct Targets {
    size: (u32, u32),
    scene: wgpu::TextureView,
    msaa: Option<wgpu::TextureView>,
    depth: wgpu::TextureView,
    lens_group: wgpu::BindGroup,
}

impl Renderer {
    /// The passes for `format` at `samples` MSAA samples, with the static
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
        let stride = std::mem::size_of::<Vertex>() as u64;
        let position_only =
            [wgpu::VertexAttribute { format: wgpu::VertexFormat::Float32x3, offset: 0, shader_location: 0 }];
        let shadow = ShadowMap::new(
            device,
            wgpu::VertexBufferLayout {
                array_stride: stride,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &position_only,
            },
        );
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("scene"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                    count: None,
                },
            ],
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene"),
            layout: &layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: globals.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&shadow.view) },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(&shadow.sampler) },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let attributes = wgpu::vertex_attr_array![
            0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 3 => Float32x4, 4 => Float32x3
        ];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("scene"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: stride,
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
            shadow,
            lens: LensPass::new(device, format),
            targets: None,
        }
    }

    pub fn format(&self) -> wgpu::TextureFormat {
        self.format
    }

    fn targets(&mut self, device: &wgpu::Device, (width, height): (u32, u32)) {
        if self.targets.as_ref().is_some_and(|t| t.size == (width, height)) {
            return;
        }
        let size = wgpu::Extent3d { width, height, depth_or_array_layers: 1 };
        let texture = |format, samples, usage, label| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size,
                    mip_level_count: 1,
                    sample_count: samples,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
                .create_view(&Default::default())
        };
        let attach = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let scene = texture(self.format, 1, attach | wgpu::TextureUsages::TEXTURE_BINDING, "scene");
        let msaa = (self.samples > 1).then(|| texture(self.format, self.samples, attach, "msaa colour"));
        let depth = texture(DEPTH, self.samples, attach, "depth");
        let lens_group = self.lens.bind(device, &scene);
        self.targets = Some(Targets { size: (width, height), scene, msaa, depth, lens_group });
    }

    /// Records the frame seen from `view` into `target` (a
    /// `width`×`height` single-sample view of this renderer's format).
    #[allow(clippy::too_many_arguments)]
    pub fn draw(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        size: (u32, u32),
        frame: &FrameGeometry,
        view: &View,
        options: &DrawOptions,
    ) {
        let internal = options.internal_size(size);
        self.targets(device, internal);
        GpuMesh::set(&mut self.organ, device, queue, &frame.organ);
        GpuMesh::set(&mut self.instruments, device, queue, &frame.instruments);
        let mask = options.shading == Shading::Mask;
        let shadows = options.shadows && !mask;
        let light = ScopeLight::of(view);
        let light_view_proj = light.view_proj();
        if shadows {
            let casters = self.instruments.as_ref().expect("set above");
            self.shadow.draw(queue, encoder, casters, light_view_proj);
        }
        let globals = Globals {
            view_proj: view.view_proj(size.0 as f64 / size.1 as f64).to_cols_array_2d(),
            light_view_proj: light_view_proj.to_cols_array_2d(),
            eye: view.eye.as_vec3().extend(1.0).to_array(),
            light: light.position.as_vec3().extend(1.0).to_array(),
            light_dir: light.direction.as_vec3().extend(light.outer.cos() as f32).to_array(),
            params: [
                if mask { 1.0 } else { 0.0 },
                light.intensity as f32,
                light.inner.cos() as f32,
                if shadows { 1.0 } else { 0.0 },
            ],
        };
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        let targets = self.targets.as_ref().expect("targets were just made");
        let (colour, resolve) = match &targets.msaa {
            Some(msaa) => (msaa, Some(&targets.scene)),
            None => (&targets.scene, None),
        };
        let background = if mask { wgpu::Color::BLACK } else { wgpu::Color { r: 0.004, g: 0.002, b: 0.002, a: 1.0 } };
        {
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
        let lens = if mask { Lens::NONE } else { options.lens };
        self.lens.draw(queue, encoder, &targets.lens_group, target, size, lens, view.fov_y, mask);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_internal_size_follows_the_scale_within_its_limits() {
        let o = |s| DrawOptions { render_scale: s, ..DrawOptions::SCOPE };
        assert_eq!(o(1.0).internal_size((1280, 720)), (1280, 720));
        assert_eq!(o(0.5).internal_size((1280, 720)), (640, 360));
        assert_eq!(o(0.01).internal_size((1280, 720)), (320, 180), "clamped to MIN_RENDER_SCALE");
        assert_eq!(o(3.0).internal_size((1280, 720)), (1280, 720));
        assert_eq!(o(0.25).internal_size((1, 1)), (1, 1));
        assert_eq!(DrawOptions { render_scale: 0.5, ..DrawOptions::MASK }.internal_size((64, 48)), (64, 48));
    }
}
