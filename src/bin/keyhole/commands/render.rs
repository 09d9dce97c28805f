//! `keyhole render`: the default laparoscopic scene drawn offscreen to a PNG.

use crate::args::RenderArgs;
use crate::commands::shared::check_writable;
use anyhow::{Context, Result};

pub fn run(a: RenderArgs) -> Result<()> {
    use keyhole::render::offscreen::{render_default_scene, RenderRequest};
    use keyhole::render::Shading;
    use keyhole::sim::controls::Optics;
    crate::commands::simulator::check_image_size(a.width, a.height)?;
    keyhole::bounds::in_range("--probe-depth (mm)", a.probe_depth, (-100.0, 100.0))?;
    check_writable(&Some(a.out.clone()), a.force)?;
    let preset = a.preset.as_deref().map(keyhole::render::offscreen::resolve_preset).transpose()?;
    let (organ, attach_radius) = a.organ.source()?;
    let req = RenderRequest {
        organ,
        attach_radius,
        width: a.width,
        height: a.height,
        preset,
        probe_depth: a.probe_depth,
        tension: a.tension,
        shading: if a.mask { Shading::Mask } else { Shading::Lit },
        lens: a.lens.parse().map_err(anyhow::Error::msg)?,
        optics: if a.optics == 30 { Optics::Thirty } else { Optics::Zero },
        shadows: !a.no_shadows,
        render_scale: 1.0,
    };
    let started = std::time::Instant::now();
    let r = render_default_scene(&req)?;
    let bytes = png_bytes(&r.image)?;
    keyhole::io::preset::write_new_file(&a.out, &bytes, a.force).map_err(|e| anyhow::anyhow!(e.message(&a.out)))?;
    eprintln!(
        "rendered {}x{} on {} in {:.2} s: probe force {:.3} N, max capsule tension {:.2} of the damage threshold -> {}",
        a.width,
        a.height,
        r.adapter,
        started.elapsed().as_secs_f64(),
        r.probe_force.length(),
        r.max_tension_ratio,
        a.out.display()
    );
    Ok(())
}

fn png_bytes(img: &image::RgbaImage) -> Result<Vec<u8>> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageOutputFormat::Png).context("encoding the PNG")?;
    Ok(out.into_inner())
}
