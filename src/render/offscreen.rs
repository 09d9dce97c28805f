//! `keyhole render`: the default scene rendered offscreen (no window), at
//! rest or with the probe pressed in, optionally tension coloured.

use super::scene::{self, Layout};
use super::{render_image, DrawOptions, Gpu, Lens, RenderError, Renderer, Shading, OFFSCREEN_FORMAT};
use crate::io::preset::bundled::{self, PresetsError};
use crate::io::preset::Preset;
use crate::sim::instrument::Instrument;
use crate::sim::organ_source::OrganSource;
use crate::sim::runtime::{SceneConfig, TensionField};
use crate::sim::spleen::{encloses, press_static, SceneError};

/// Probe depths `keyhole render` accepts (mm past the organ's top): up to
/// beyond the seed's deepest indentation (16 mm).
pub const PROBE_DEPTH_RANGE: (f64, f64) = (-40.0, 20.0);

/// What to render.
#[derive(Debug, Clone)]
pub struct RenderRequest {
    pub width: u32,
    pub height: u32,
    /// The tissue (default: the bundled default preset).
    pub preset: Option<Preset>,
    /// Probe tip depth past the organ's top along the shaft (mm); negative: above.
    pub probe_depth: f64,
    /// Colour the capsule by tension relative to the preset's damage tension.
    pub tension: bool,
    pub shading: Shading,
    /// The scope's lens (distortion, vignetting).
    pub lens: Lens,
    /// The scope's optics (0° or 30°).
    pub optics: crate::sim::controls::Optics,
    /// Instruments cast shadows from the scope's light.
    pub shadows: bool,
    /// Internal render scale (what the window's frame budget lowers; 1: full).
    pub render_scale: f32,
    /// The organ (default: the bundled spleen, surface-graded).
    pub organ: OrganSource,
    /// Attachment radius round the hilum (mm); `None`: the default.
    pub attach_radius: Option<f64>,
}

impl Default for RenderRequest {
    fn default() -> Self {
        Self {
            width: 1280,
            height: 720,
            preset: None,
            probe_depth: -5.0,
            tension: false,
            shading: Shading::Lit,
            lens: Lens::SCOPE_10MM,
            optics: crate::sim::controls::Optics::Zero,
            shadows: true,
            render_scale: 1.0,
            organ: OrganSource::default(),
            attach_radius: None,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum OffscreenError {
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Preset(#[from] PresetsError),
    #[error("preset: {0}")]
    Material(#[from] crate::mechanics::material::MaterialError),
    #[error("--probe-depth {0} mm is out of range [{lo}, {hi}] mm", lo = PROBE_DEPTH_RANGE.0, hi = PROBE_DEPTH_RANGE.1)]
    ProbeDepth(f64),
    #[error(
        "at --probe-depth {0} mm the probe passed through the capsule into the organ; \
         use a smaller depth"
    )]
    PassedThrough(f64),
}

/// What a render produced.
pub struct Rendered {
    pub image: image::RgbaImage,
    /// The adapter that drew it.
    pub adapter: String,
    /// Force on the probe tip (N) in the rendered state.
    pub probe_force: glam::DVec3,
    /// Largest tension ratio over the capsule (1 = damage tension).
    pub max_tension_ratio: f64,
}

/// A preset by bundled name (`default`, `cap1`…) or TOML path.
pub fn resolve_preset(name_or_path: &str) -> Result<Preset, PresetsError> {
    if bundled::bundled_names().contains(&name_or_path) {
        bundled::bundled(name_or_path)
    } else {
        bundled::load(std::path::Path::new(name_or_path))
    }
}

/// Renders the default scene: the bundled spleen as the simulator builds
/// it, with the preset's laws, the probe at `probe_depth` in static
/// equilibrium (gravity off), the grasper at its start, seen through the
/// laparoscope at its start.
pub fn render_default_scene(req: &RenderRequest) -> Result<Rendered, OffscreenError> {
    if !req.probe_depth.is_finite() || req.probe_depth < PROBE_DEPTH_RANGE.0 || req.probe_depth > PROBE_DEPTH_RANGE.1 {
        return Err(OffscreenError::ProbeDepth(req.probe_depth));
    }
    if req.width == 0 || req.height == 0 || req.width > super::MAX_SIDE || req.height > super::MAX_SIDE {
        return Err(RenderError::Size { width: req.width, height: req.height, max: super::MAX_SIDE }.into());
    }
    let preset = req.preset.clone().unwrap_or_else(bundled::default_preset);
    let (law, interior) = (preset.law()?, preset.interior()?);
    let damage = bundled::damage_tension(&preset)?;
    // The GPU first: with no adapter, fail before any physics.
    let gpu = Gpu::headless()?;
    let mut config = SceneConfig { preset: preset.clone(), organ: req.organ.clone(), ..SceneConfig::default() };
    if let Some(r) = req.attach_radius {
        config.attachment.radius = r;
    }
    let organ = config.build_organ()?;
    let layout = Layout::around(&organ);
    let tools_at = |depth: f64| {
        vec![
            Instrument { shape: config.probe, pose: layout.probe_pose(depth) },
            Instrument { shape: config.grasper_shape, pose: layout.grasper_pose() },
        ]
    };
    // Pressed from first touch in 1 mm steps (see `press_static`); the
    // static state never shows the probe inside the organ: if it went
    // through the capsule, that is reported, not drawn as a result.
    let mut x = organ.tets.vertices.clone();
    let from = req.probe_depth.min(0.0);
    let press =
        press_static(&organ, &law, interior, config.attachment, tools_at, (from, req.probe_depth), 1e-5, &mut x);
    let reactions = press?.1;
    // 1 mm behind the tip: penalty contact lets the tip itself sink a
    // fraction of a millimetre into the capsule.
    let pose = layout.probe_pose(req.probe_depth);
    if encloses(&x, &organ.tets.boundary, pose.tip() - pose.direction) {
        return Err(OffscreenError::PassedThrough(req.probe_depth));
    }
    let instruments = tools_at(req.probe_depth);
    let ratios: Vec<f32> = TensionField::new(&organ.tets.vertices, &organ.tets.boundary)
        .tensions(&law, &x)
        .into_iter()
        .map(|t| (t / damage) as f32)
        .collect();
    let max_tension_ratio = ratios.iter().copied().fold(0.0f32, f32::max) as f64;
    let looks = scene::looks(&config);
    let tools: Vec<_> = instruments.iter().zip(looks).map(|(i, l)| (i.pose, l)).collect();
    let positions: Vec<[f32; 3]> = x.iter().map(|p| p.map(|c| c as f32)).collect();
    let triangles: Vec<[u32; 3]> = organ.tets.boundary.iter().map(|t| t.map(|k| k as u32)).collect();
    let rest: Vec<[f32; 3]> = organ.tets.vertices.iter().map(|p| p.map(|c| c as f32)).collect();
    let frame = scene::frame(&positions, &rest, &triangles, req.tension.then_some(ratios.as_slice()), &tools);
    let mut renderer =
        Renderer::new(&gpu.device, OFFSCREEN_FORMAT, gpu.msaa_samples(OFFSCREEN_FORMAT), &scene::cavity(&organ));
    let mut camera = layout.controls.camera;
    camera.optics = req.optics;
    let view = super::camera::View::from(&camera);
    let options = match req.shading {
        Shading::Mask => DrawOptions::MASK,
        Shading::Lit => {
            DrawOptions { lens: req.lens, shadows: req.shadows, render_scale: req.render_scale, ..DrawOptions::SCOPE }
        }
    };
    let image = render_image(&gpu, &mut renderer, req.width, req.height, &frame, &view, &options)?;
    Ok(Rendered { image, adapter: gpu.describe(), probe_force: reactions[0].force, max_tension_ratio })
}
