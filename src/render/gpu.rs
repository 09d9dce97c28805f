//! The GPU: adapter and device acquisition for a window or for offscreen
//! rendering, what the adapter supports (MSAA), and why rendering could not
//! happen ([`RenderError`]).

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
            && self.adapter.get_texture_format_features(super::renderer::DEPTH).flags.sample_count_supported(4)
        {
            4
        } else {
            1
        }
    }
}
