//! `keyhole` with no subcommand: the interactive simulator window (or, with
//! `--frames`/`--seconds`, a bounded run that prints its frame-time summary).

use crate::args::SimulatorArgs;
use anyhow::{bail, Result};
use std::path::PathBuf;

pub fn run(a: SimulatorArgs) -> Result<()> {
    let preset = a.preset.as_deref().map(keyhole::render::offscreen::resolve_preset).transpose()?;
    let opts = keyhole::ui::AppOptions {
        frames: a.frames,
        seconds: a.seconds,
        live_input: a.live_input,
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
             real-time factor {:.2} while rendering{}",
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
            }
        );
    }
    Ok(())
}
