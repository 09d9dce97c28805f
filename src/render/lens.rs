//! The scope's lens: the pass that brings the rendered scene into the
//! window (`shaders/lens.wgsl`).
//!
//! The scene is drawn rectilinear into a texture at an internal resolution
//! (the window's, or less when the frame budget asks: [`DrawOptions`]'s
//! `render_scale`), and this pass resamples it into the target with
//! bilinear filtering, optionally with the barrel distortion and the
//! vignetting of a laparoscope's optics ([`Lens`]). A mask image is copied
//! texel for texel, with no lens.
//!
//! [`DrawOptions`]: super::DrawOptions

/// What the lens does to the image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lens {
    /// Radial distortion coefficient k (0: none; positive: barrel).
    pub distortion: f32,
    /// Strength of the cos⁴ vignetting (0: none, 1: the natural fall-off).
    pub vignette: f32,
}

impl Lens {
    /// A perfect lens: the rectilinear image as rendered.
    pub const NONE: Lens = Lens { distortion: 0.0, vignette: 0.0 };
    /// A 10 mm laparoscope: moderate barrel distortion (the corners fall
    /// outside the image circle) and vignetting at half the strength of the
    /// natural cos⁴ fall-off (cos² of the ray's angle: 0.4 at the side
    /// edges of a 70° 16:9 view), on top of the light's own cone.
    pub const SCOPE_10MM: Lens = Lens { distortion: 0.08, vignette: 0.5 };

    /// Where the pixel shown at centred coordinate `c` (1 at the top and
    /// bottom edges' middles) comes from in the rectilinear image of aspect
    /// ratio `aspect` (what the shader computes).
    pub fn source(&self, c: [f32; 2], aspect: f32) -> [f32; 2] {
        let k = self.distortion;
        let s = (1.0 + k * (c[0] * c[0] + c[1] * c[1])) / (1.0 + k * aspect * aspect);
        [c[0] * s, c[1] * s]
    }

    /// Whether the image is changed at all.
    pub fn is_none(&self) -> bool {
        self.distortion == 0.0 && self.vignette == 0.0
    }
}

impl std::str::FromStr for Lens {
    type Err = String;
    fn from_str(s: &str) -> Result<Lens, String> {
        match s {
            "scope" => Ok(Lens::SCOPE_10MM),
            "none" => Ok(Lens::NONE),
            _ => Err(format!("unknown lens `{s}`: use `scope` (10 mm laparoscope) or `none`")),
        }
    }
}

#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    lens: [f32; 4],
    field: [f32; 4],
}

/// The lens pass's pipeline, for one target format.
pub(super) struct LensPass {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    params: wgpu::Buffer,
}

impl LensPass {
    pub(super) fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("lens.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/lens.wgsl").into()),
        });
        let entry = |binding, ty| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty,
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("lens"),
            entries: &[
                entry(
                    0,
                    wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                ),
                entry(1, wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering)),
                entry(
                    2,
                    wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                ),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("lens"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("lens"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState { format, blend: None, write_mask: wgpu::ColorWrites::ALL })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("lens"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("lens"),
            size: std::mem::size_of::<Params>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self { pipeline, layout, sampler, params }
    }

    /// The bind group reading `scene` (remade when the scene texture is).
    pub(super) fn bind(&self, device: &wgpu::Device, scene: &wgpu::TextureView) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("lens"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(scene) },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&self.sampler) },
                wgpu::BindGroupEntry { binding: 2, resource: self.params.as_entire_binding() },
            ],
        })
    }

    /// Records the pass from the scene texture (bound in `group`) into
    /// `target` of `size`; `exact` copies texel for texel.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn draw(
        &self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        group: &wgpu::BindGroup,
        target: &wgpu::TextureView,
        size: (u32, u32),
        lens: Lens,
        fov_y: f64,
        exact: bool,
    ) {
        let aspect = size.0 as f32 / size.1.max(1) as f32;
        let params = Params {
            lens: [lens.distortion, lens.vignette, aspect, if exact { 1.0 } else { 0.0 }],
            field: [(0.5 * fov_y).tan() as f32, 0.0, 0.0, 0.0],
        };
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("lens"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::BLACK), store: wgpu::StoreOp::Store },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, group, &[]);
        pass.draw(0..3, 0..1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn barrel_distortion_keeps_the_side_edges_and_loses_the_corners() {
        let lens = Lens::SCOPE_10MM;
        let a = 16.0 / 9.0;
        // The middle of the left and right edges stays put.
        let side = lens.source([a, 0.0], a);
        assert!((side[0] - a).abs() < 1e-6 && side[1] == 0.0);
        // The centre is fixed, and the image is magnified there (barrel:
        // a point near the centre is shown farther out than it is).
        assert_eq!(lens.source([0.0, 0.0], a), [0.0, 0.0]);
        assert!(lens.source([0.1, 0.0], a)[0] < 0.1);
        // A corner of the window comes from beyond the rendered image: black.
        let corner = lens.source([a, 1.0], a);
        assert!(corner[0] > a || corner[1] > 1.0, "{corner:?}");
        // Monotonic along a radius: no fold.
        let mut last = 0.0;
        for i in 1..=100 {
            let r = lens.source([a * i as f32 / 100.0, 0.0], a)[0];
            assert!(r > last);
            last = r;
        }
        assert_eq!(Lens::NONE.source([0.3, 0.7], a), [0.3, 0.7]);
        assert!(Lens::NONE.is_none() && !lens.is_none());
        assert_eq!("none".parse::<Lens>(), Ok(Lens::NONE));
        assert!("fisheye".parse::<Lens>().unwrap_err().contains("`scope`"));
    }
}
