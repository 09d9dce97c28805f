//! `keyhole` with no subcommand: the interactive simulator window (or, with
//! `--frames`/`--seconds`, a bounded run that prints its frame-time summary).

use crate::args::SimulatorArgs;
use anyhow::{bail, Result};
use keyhole::sim::organ_source::{MeshKind, OrganSource, Units};
use std::path::PathBuf;

/// Which organ to simulate or render and how to mesh it (flattened into
/// the simulator's and `render`'s arguments).
#[derive(clap::Args, Debug, Clone)]
pub struct OrganArgs {
    /// A patient's organ surface (OBJ, STL, GLB/glTF; closed) instead of the bundled spleen.
    #[arg(long)]
    pub organ: Option<PathBuf>,
    /// Length unit of --organ (auto: from its size, below 1 is metres, below 40 centimetres).
    #[arg(long, value_enum, default_value_t = UnitsArg::Auto)]
    pub units: UnitsArg,
    /// Scale --organ to this longest extent (mm), whatever its units.
    #[arg(long)]
    pub length_mm: Option<f64>,
    /// The part (object/node/mesh name) of a multi-part --organ file.
    #[arg(long)]
    pub part: Option<String>,
    /// Hilum centre x,y,z in the --organ file's own frame and units (default: the README's hilum rule).
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    pub attach: Option<[f64; 3]>,
    /// Radius (mm) round the hilum within which capsule nodes are attached (default 25).
    #[arg(long)]
    pub attach_radius: Option<f64>,
    /// Tetrahedral mesh: surface-graded (the engine benchmark's) or the uniform lattice, for comparison.
    #[arg(long, value_enum, default_value_t = MeshArg::Graded)]
    pub mesh: MeshArg,
}

#[derive(clap::ValueEnum, Debug, Clone, Copy)]
pub enum UnitsArg {
    Mm,
    Cm,
    M,
    Auto,
}

#[derive(clap::ValueEnum, Debug, Clone, Copy)]
pub enum MeshArg {
    Graded,
    Lattice,
}

fn parse_point(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|c| c.trim().parse::<f64>().map_err(|e| format!("{c:?}: {e}")))
        .collect::<Result<_, _>>()
        .map_err(|e| format!("expected x,y,z (three numbers): {e}"))?;
    match <[f64; 3]>::try_from(v) {
        Ok(p) if p.iter().all(|c| c.is_finite()) => Ok(p),
        _ => Err(format!("expected x,y,z (three finite numbers), got {s:?}")),
    }
}

impl OrganArgs {
    /// The organ source and the attachment radius override.
    pub fn source(&self) -> Result<(OrganSource, Option<f64>)> {
        if let Some(r) = self.attach_radius {
            keyhole::bounds::in_range("--attach-radius (mm)", r, keyhole::bounds::LENGTH_RANGE_MM)?;
        }
        if let Some(l) = self.length_mm {
            keyhole::bounds::in_range("--length-mm", l, keyhole::bounds::LENGTH_RANGE_MM)?;
        }
        if let Some(p) = self.attach {
            for (axis, v) in ["x", "y", "z"].iter().zip(p) {
                keyhole::bounds::finite(&format!("--attach ({axis}, mm)"), v)?;
            }
        }
        if self.organ.is_none() && (self.part.is_some() || self.attach.is_some() || self.length_mm.is_some()) {
            bail!("--part, --attach and --length-mm apply to a loaded organ: give --organ FILE");
        }
        let source = OrganSource {
            file: self.organ.clone(),
            units: match self.units {
                UnitsArg::Mm => Units::Mm,
                UnitsArg::Cm => Units::Cm,
                UnitsArg::M => Units::M,
                UnitsArg::Auto => Units::Auto,
            },
            length_mm: self.length_mm,
            part: self.part.clone(),
            attach: self.attach,
            mesh: match self.mesh {
                MeshArg::Graded => MeshKind::Graded,
                MeshArg::Lattice => MeshKind::Lattice,
            },
        };
        Ok((source, self.attach_radius))
    }
}

/// `--width` and `--height` of a window or an image, in
/// [`keyhole::bounds::IMAGE_SIZE_RANGE_PX`].
pub fn check_image_size(width: u32, height: u32) -> Result<()> {
    use keyhole::bounds::{count_in_range, IMAGE_SIZE_RANGE_PX};
    count_in_range("--width (px)", width as usize, IMAGE_SIZE_RANGE_PX)?;
    count_in_range("--height (px)", height as usize, IMAGE_SIZE_RANGE_PX)?;
    Ok(())
}

pub fn run(a: SimulatorArgs) -> Result<()> {
    use keyhole::bounds;
    check_image_size(a.width, a.height)?;
    if let Some(n) = a.frames {
        bounds::count_in_range("--frames", usize::try_from(n).unwrap_or(usize::MAX), (1, bounds::MAX_FRAMES))?;
    }
    if let Some(s) = a.seconds {
        bounds::in_range("--seconds", s, bounds::RUN_SECONDS_RANGE)?;
    }
    if let Some(n) = a.engine_threads {
        bounds::count_in_range("--engine-threads", n, bounds::ENGINE_THREADS_RANGE)?;
    }
    let preset = a.preset.as_deref().map(keyhole::render::offscreen::resolve_preset).transpose()?;
    let (organ, attach_radius) = a.organ.source()?;
    let opts = keyhole::ui::AppOptions {
        organ,
        attach_radius,
        frames: a.frames,
        seconds: a.seconds,
        live_input: a.live_input,
        frame_budget: !a.no_frame_budget,
        step_ladder: !a.fixed_physics_step,
        metrics_out: a.metrics_out,
        force: a.force,
        preset,
        preset_file: a.preset.as_deref().map(PathBuf::from).filter(|p| p.exists()),
        width: a.width,
        height: a.height,
    };
    let bounded = opts.bounded();
    if opts.live_input && !bounded {
        bail!(
            "--live-input needs --frames N or --seconds S (without them the simulator takes live input until closed)"
        );
    }
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    keyhole::engine::workers::set_threads(a.engine_threads.unwrap_or(if cores >= 4 { 2 } else { 1 }));
    let s = keyhole::ui::run(opts)?;
    if bounded {
        eprintln!(
            "{} frames ({} input) at {}x{} on {}: frame time mean {:.1} ms (p95 {:.1} ms); physics {} steps, {:.2} s simulated, \
             real-time factor {:.2} while rendering{}{}",
            s.frames,
            s.input,
            s.width,
            s.height,
            s.adapter,
            s.frame_ms_mean,
            s.frame_ms_p95,
            s.physics_steps,
            s.sim_time_s,
            s.real_time_factor,
            if s.behind_frames > 0 {
                format!(" (behind real time in {} frames)", s.behind_frames)
            } else {
                String::new()
            },
            s.real_time_factor_settled
                .map(|r| format!(", {r:.2} over the last {:.0} s", keyhole::ui::SETTLED_WINDOW_S))
                .unwrap_or_default()
        );
        let shares: Vec<String> = s
            .budget
            .iter()
            .map(|b| format!("{} at {:.0} % and ≤ {:.0} Hz", b.frames, 100.0 * b.render_scale, b.frame_rate_cap_hz))
            .collect();
        eprintln!("frame budget: frames {}", shares.join(", "));
        let steps: Vec<String> = s.physics_steps_ms.iter().map(|(ms, n)| format!("{n} at {ms:.0} ms")).collect();
        eprintln!("physics step: frames {}", steps.join(", "));
    }
    Ok(())
}
