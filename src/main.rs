//! The `keyhole` command line: thin wrappers over the library.

use anyhow::{bail, Context, Result};
use clap::{Args, Parser, Subcommand};
use keyhole::identify::fit::{self, FitResult, Subset};
use keyhole::io::plot::{self, FitFigure, ProfileCurve};
use keyhole::io::preset::Preset;
use keyhole::io::recording::{Recording, Rig};
use keyhole::mechanics::material::{LawKind, MembraneLaw};
use keyhole::mechanics::membrane::{Geometry, IndentationSolver, SolverOptions};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(
    name = "keyhole",
    version,
    about = "Laparoscopic surgical-training simulator: membrane mechanics, tissue fitting, soft-tissue simulation"
)]
#[command(args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// With no subcommand: open the interactive simulator.
    #[cfg(feature = "gui")]
    #[command(flatten)]
    simulator: SimulatorArgs,
}

#[cfg(feature = "gui")]
#[derive(Args)]
struct SimulatorArgs {
    /// Run the scripted exercise for N frames (with --live-input: the live
    /// input), print frame time and physics real-time factor, and exit.
    #[arg(long)]
    frames: Option<u64>,
    /// With --frames N and/or --seconds S: steer by the live keyboard, mouse
    /// and gamepad instead of the script, then exit after N frames or S
    /// seconds (whichever comes first) with the same summary and metrics.
    #[arg(long)]
    live_input: bool,
    /// With --live-input: exit after S seconds of wall clock (from the first frame).
    #[arg(long, requires = "live_input")]
    seconds: Option<f64>,
    /// Write the exercise metrics (JSON) here on exit.
    #[arg(long)]
    metrics_out: Option<PathBuf>,
    /// Tissue preset to start with: a bundled name (default, cap1, cap2, cap3) or a TOML file.
    #[arg(long)]
    preset: Option<String>,
    #[arg(long, default_value_t = 1280)]
    width: u32,
    #[arg(long, default_value_t = 720)]
    height: u32,
    /// Overwrite an existing metrics file.
    #[arg(long)]
    force: bool,
    /// Threads for the tissue engine's element loops (helpers spin while
    /// the engine runs). Default: 2 on machines with 4 or more cores, else 1
    /// (the software renderer needs the other core).
    #[arg(long)]
    engine_threads: Option<usize>,
}

#[derive(Subcommand)]
enum Command {
    /// Solve the axisymmetric probe-indentation problem and print a force–displacement table.
    Indent(IndentArgs),
    /// Fit a membrane law and force offset to a force–displacement recording.
    Fit(FitArgs),
    /// Squeeze a liquid-filled capsule between parallel plates (Liu, Williams & Briscoe).
    Compress(CompressArgs),
    /// Small-deformation steady state of a capsule in simple shear flow (Barthès-Biesel).
    Shear(ShearArgs),
    /// Locate where a recording departs from the elastic model, name the left-out physics, fit it.
    Diagnose(DiagnoseArgs),
    /// Write synthetic recordings with a hidden effect, or run the blind evaluation of `diagnose`.
    Synth(SynthArgs),
    /// Render the default laparoscopic scene offscreen (no window) to a PNG.
    #[cfg(feature = "gui")]
    Render(RenderArgs),
}

#[cfg(feature = "gui")]
#[derive(Args)]
struct RenderArgs {
    /// Output PNG.
    #[arg(long)]
    out: PathBuf,
    #[arg(long, default_value_t = 1280)]
    width: u32,
    #[arg(long, default_value_t = 720)]
    height: u32,
    /// Tissue preset: a bundled name (default, cap1, cap2, cap3) or a TOML file.
    #[arg(long)]
    preset: Option<String>,
    /// Probe tip depth past the top of the organ along the shaft (mm; negative: above it).
    #[arg(long, default_value_t = -5.0, allow_negative_numbers = true)]
    probe_depth: f64,
    /// Colour the capsule by membrane tension relative to the damage threshold.
    #[arg(long)]
    tension: bool,
    /// Flat colour per material (organ red, instruments green, cavity blue).
    #[arg(long)]
    mask: bool,
    /// Overwrite an existing output file.
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct CompressArgs {
    /// Membrane law.
    #[arg(long, value_enum, default_value_t = LawKind::MooneyRivlin)]
    law: LawKind,
    /// Fung–Demiray stiffening exponent γ.
    #[arg(long)]
    gamma: Option<f64>,
    /// Mooney–Rivlin ratio β = C2/C1.
    #[arg(long, default_value_t = 0.1)]
    beta: f64,
    /// Pre-inflation stretch λs of the capsule before compression.
    #[arg(long, default_value_t = 1.0)]
    prestretch: f64,
    /// Largest dimensionless approach α = 1 − η̄/(r0 λs).
    #[arg(long, default_value_t = 0.58)]
    max_approach: f64,
    /// Smallest approach (an unstressed capsule has no wrinkle-free state below
    /// α = 0.206, and the solver converges from about 0.24).
    #[arg(long, default_value_t = 0.25)]
    min_approach: f64,
    /// Approach step.
    #[arg(long, default_value_t = 0.03)]
    step: f64,
    /// Capsule radius r0 (µm), for dimensional output.
    #[arg(long, default_value_t = 32.5)]
    radius_um: f64,
    /// Wall thickness h (µm), for dimensional output with --young-mpa.
    #[arg(long)]
    thickness_um: Option<f64>,
    /// Young's modulus E (MPa) of the wall, for dimensional output.
    #[arg(long)]
    young_mpa: Option<f64>,
    /// Write a PNG of the force curve and deformed profiles.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Write the dimensional force–approach curve as a compression recording
    /// (needs --young-mpa and --thickness-um); `keyhole fit` reads it back.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Overwrite existing output files.
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct ShearArgs {
    /// Capillary number ε = μGd/(Eh).
    #[arg(long)]
    epsilon: f64,
    /// Viscosity ratio λ (inside/outside).
    #[arg(long, default_value_t = 1.0)]
    lambda: f64,
    /// Ψ′ of the membrane law (second order).
    #[arg(long, default_value_t = 0.0)]
    psi: f64,
    /// Points in the printed profile.
    #[arg(long, default_value_t = 12)]
    points: usize,
    /// Write a PNG of the deformed profile in the shear plane.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Overwrite existing output files.
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct RigArgs {
    /// Probe radius a (mm).
    #[arg(long, default_value_t = 2.25)]
    probe_radius: f64,
    /// Clamp radius A (mm).
    #[arg(long, default_value_t = 22.35)]
    clamp_radius: f64,
}

/// Which solver computes the indentation.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Engine {
    /// The axisymmetric boundary value problem (shooting, reference accuracy).
    Axisymmetric,
    /// The finite-element tissue engine on a meshed clamped patch.
    Mesh,
}

/// Probe–membrane contact in the mesh engine.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Contact {
    /// The membrane sticks to the probe face (the paper's boundary condition (4.2)).
    Stuck,
    /// Frictionless sliding contact with the probe (parry3d queries, penalty in the implicit solve).
    Sliding,
}

#[derive(Args)]
#[command(allow_negative_numbers = true)]
struct IndentArgs {
    /// Membrane law (ignored with --preset, which names its own).
    #[arg(long, value_enum, default_value_t = LawKind::FungDemiray)]
    law: LawKind,
    /// Modulus μ (N/mm): shear modulus times thickness; μ = 2C1 for Mooney–Rivlin and neo-Hookean.
    #[arg(long, required_unless_present = "preset")]
    mu: Option<f64>,
    /// Take the law and its parameters from a tissue preset written by `keyhole fit`.
    #[arg(long, conflicts_with_all = ["mu", "gamma", "beta"])]
    preset: Option<PathBuf>,
    /// Solver: the axisymmetric reference or the finite-element engine.
    #[arg(long, value_enum, default_value_t = Engine::Axisymmetric)]
    engine: Engine,
    /// Mesh engine: nodes around each ring of the patch mesh.
    #[arg(long, default_value_t = keyhole::rigs::patch::DEFAULT_RESOLUTION)]
    resolution: usize,
    /// Mesh engine: probe–membrane contact.
    #[arg(long, value_enum, default_value_t = Contact::Stuck)]
    contact: Contact,
    /// Mesh engine, stuck contact: ramp to --max-depth in --ramp-s, then hold
    /// this long (s), stepping in time with the preset's [viscoelastic]
    /// relaxation; prints and writes the force–time trace.
    #[arg(long)]
    hold_s: Option<f64>,
    /// With --hold-s: duration of the loading ramp (s).
    #[arg(long, default_value_t = 0.5, requires = "hold_s")]
    ramp_s: f64,
    /// With --hold-s: time step (s); ramp and hold are whole multiples of it.
    #[arg(long, default_value_t = 0.05, requires = "hold_s")]
    dt: f64,
    /// With --hold-s: loading cycle (1-based), softened by the preset's
    /// [preconditioning] when it has one.
    #[arg(long, default_value_t = 1, requires = "hold_s")]
    cycle: usize,
    /// Fung–Demiray stiffening exponent γ.
    #[arg(long)]
    gamma: Option<f64>,
    /// Mooney–Rivlin ratio β = C2/C1.
    #[arg(long)]
    beta: Option<f64>,
    /// Force offset ε (N) added to the membrane force.
    #[arg(long, default_value_t = 0.0)]
    offset: f64,
    #[command(flatten)]
    rig: RigArgs,
    /// Largest probe depth (mm).
    #[arg(long)]
    max_depth: f64,
    /// Depth step (mm).
    #[arg(long, default_value_t = 0.5)]
    step: f64,
    /// Relative tolerance of the solver.
    #[arg(long, default_value_t = 1e-10)]
    rtol: f64,
    /// Write the curve as a recording (shared format).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write a PNG of the curve and deformed profiles.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Overwrite existing output files.
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct FitArgs {
    /// The recording (keyhole-recording v1 CSV).
    recording: PathBuf,
    /// Membrane law to fit.
    #[arg(long, value_enum, default_value_t = LawKind::FungDemiray)]
    law: LawKind,
    /// Use the paper's M-point subset (Section 4.3) instead of all points.
    #[arg(long, value_name = "M")]
    paper_subset: Option<usize>,
    /// Smallest displacement the paper's subset rule uses (mm).
    #[arg(long, default_value_t = 6.0)]
    min_depth: f64,
    /// Relative tolerance of the forward solver (compression fits use at most
    /// 1e-12: the plate shooting has a fast-growing mode and needs it).
    #[arg(long, default_value_t = 1e-8)]
    rtol: f64,
    /// Write a PNG of data, fit and residuals.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Write a tissue preset (TOML) for the simulator.
    #[arg(long)]
    preset_out: Option<PathBuf>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Which experiment the recording is (default: what the recording says,
    /// `# geometry:`); naming one checks the recording against it.
    #[arg(long, value_enum)]
    geometry: Option<FitGeometry>,
    /// Compression: hold the Mooney–Rivlin β at this value instead of fitting it
    /// (Liu et al. use 0.1).
    #[arg(long)]
    beta: Option<f64>,
    /// Compression: hold the Fung–Demiray γ at this value instead of fitting it.
    #[arg(long)]
    gamma: Option<f64>,
    /// Compression: leave out points below this dimensionless approach α
    /// (default 0.22 for an unstressed capsule, whose wrinkle-free model has no
    /// state below α ≈ 0.206; 0.005 for a pre-inflated one).
    #[arg(long)]
    min_approach: Option<f64>,
    /// Overwrite existing output files.
    #[arg(long)]
    force: bool,
}

/// The experiment a recording comes from.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum FitGeometry {
    /// Probe indentation of a clamped membrane (seed 000).
    Indentation,
    /// A liquid-filled capsule between parallel plates (seed 001).
    Compression,
}

fn main() {
    let cli = Cli::parse();
    // Before any thread: the graphics drivers want a private runtime directory.
    #[cfg(feature = "gui")]
    if matches!(cli.command, None | Some(Command::Render(_))) {
        keyhole::render::environment::prepare_runtime_dir();
    }
    let result = match cli.command {
        Some(Command::Indent(a)) => indent(a),
        Some(Command::Fit(a)) => fit_cmd(a),
        Some(Command::Compress(a)) => compress(a),
        Some(Command::Shear(a)) => shear(a),
        Some(Command::Diagnose(a)) => diagnose_cmd(a),
        Some(Command::Synth(a)) => synth_cmd(a),
        #[cfg(feature = "gui")]
        Some(Command::Render(a)) => render_cmd(a),
        #[cfg(feature = "gui")]
        None => simulator(cli.simulator),
        #[cfg(not(feature = "gui"))]
        None => {
            Err(anyhow::anyhow!("this keyhole was built without the `gui` feature; name a subcommand (see --help)"))
        }
    };
    if let Err(e) = result {
        eprintln!("keyhole: error: {e:#}");
        std::process::exit(1);
    }
}

#[cfg(feature = "gui")]
fn simulator(a: SimulatorArgs) -> Result<()> {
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

#[cfg(feature = "gui")]
fn render_cmd(a: RenderArgs) -> Result<()> {
    use keyhole::render::offscreen::{render_default_scene, RenderRequest};
    use keyhole::render::Shading;
    check_writable(&Some(a.out.clone()), a.force)?;
    let preset = a.preset.as_deref().map(keyhole::render::offscreen::resolve_preset).transpose()?;
    let req = RenderRequest {
        width: a.width,
        height: a.height,
        preset,
        probe_depth: a.probe_depth,
        tension: a.tension,
        shading: if a.mask { Shading::Mask } else { Shading::Lit },
    };
    let started = std::time::Instant::now();
    let r = render_default_scene(&req)?;
    let bytes = png_bytes(&r.image)?;
    keyhole::io::preset::write_new_file(&a.out, &bytes, a.force)
        .map_err(|e| anyhow::anyhow!(keyhole::ui::write_error(&a.out, e)))?;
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

#[cfg(feature = "gui")]
fn png_bytes(img: &image::RgbaImage) -> Result<Vec<u8>> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageOutputFormat::Png).context("encoding the PNG")?;
    Ok(out.into_inner())
}

fn law_params(law: LawKind, mu: f64, gamma: Option<f64>, beta: Option<f64>) -> Result<Vec<f64>> {
    Ok(match law {
        LawKind::FungDemiray => vec![mu, gamma.context("the fung-demiray law needs --gamma")?],
        LawKind::MooneyRivlin => vec![mu, beta.context("the mooney-rivlin law needs --beta")?],
        LawKind::NeoHookean => vec![mu],
    })
}

fn check_writable(path: &Option<PathBuf>, force: bool) -> Result<()> {
    if let Some(p) = path {
        if p.exists() && !force {
            bail!("{} exists; pass --force to overwrite it", p.display());
        }
    }
    Ok(())
}

fn depth_grid(max_depth: f64, step: f64) -> Result<Vec<f64>> {
    if !(max_depth > 0.0 && max_depth.is_finite()) {
        bail!("--max-depth must be a positive number of mm, got {max_depth}");
    }
    if !(step > 0.0 && step.is_finite()) || max_depth / step > 1e6 {
        bail!("--step must be positive (and not absurdly small), got {step}");
    }
    let n = (max_depth / step + 1e-9).floor() as usize;
    let mut d: Vec<f64> = (1..=n).map(|i| i as f64 * step).collect();
    if d.last().is_none_or(|&l| (l - max_depth).abs() > 1e-9 * max_depth) {
        d.push(max_depth);
    }
    Ok(d)
}

fn indent(a: IndentArgs) -> Result<()> {
    check_writable(&a.out, a.force)?;
    check_writable(&a.plot, a.force)?;
    let preset = a.preset.as_ref().map(|p| Preset::load(p)).transpose()?;
    let (kind, params) = match &preset {
        Some(preset) => (preset.capsule.law, preset.law_for_cycle(a.cycle)?.params()),
        None => (a.law, law_params(a.law, a.mu.context("--mu is required without --preset")?, a.gamma, a.beta)?),
    };
    let law = kind.build(&params)?;
    let geometry = Geometry::new(a.rig.probe_radius, a.rig.clamp_radius)?;
    let solver = IndentationSolver::new(&law, geometry, SolverOptions::with_rtol(a.rtol))?;
    let depths = depth_grid(a.max_depth, a.step)?;
    if let Some(hold_s) = a.hold_s {
        if a.engine != Engine::Mesh || a.contact != Contact::Stuck {
            bail!("--hold-s needs --engine mesh with stuck contact");
        }
        return indent_hold(&a, kind, &params, preset.as_ref(), geometry, hold_s);
    }
    if a.engine == Engine::Mesh {
        return indent_mesh(&a, kind, &params, geometry, &depths);
    }
    let sols = solver.solve_curve(&depths)?;

    println!(
        "# {} law, params {:?}, offset {} N, a = {} mm, A = {} mm",
        law.name(),
        params,
        a.offset,
        geometry.probe_radius,
        geometry.clamp_radius
    );
    println!(
        "{:>10} {:>16} {:>16} {:>14} {:>12} {:>12} {:>6}",
        "d_mm", "force_N", "membrane_N", "Lambda_N", "eta_probe", "lambda1", "newton"
    );
    for s in &sols {
        println!(
            "{:>10.4} {:>16.10} {:>16.10} {:>14.8} {:>12.8} {:>12.8} {:>6}",
            s.depth,
            s.force + a.offset,
            s.force,
            s.lambda,
            s.eta_probe,
            s.lambda1_probe,
            s.newton_iterations
        );
    }
    if let Some(out) = &a.out {
        let mut rec = Recording::new(
            geometry.probe_radius,
            geometry.clamp_radius,
            sols.iter().map(|s| s.depth).collect(),
            sols.iter().map(|s| s.force + a.offset).collect(),
        );
        describe_recording(
            &mut rec,
            kind,
            &params,
            a.offset,
            format!("keyhole indent, axisymmetric shooting, rtol {}", a.rtol),
        );
        rec.write(out, a.force)?;
        eprintln!("wrote {}", out.display());
    }
    if let Some(p) = &a.plot {
        let curve: Vec<(f64, f64)> =
            std::iter::once((0.0, a.offset)).chain(sols.iter().map(|s| (s.depth, s.force + a.offset))).collect();
        let radii = solver.uniform_radii(201);
        let mut profiles = vec![];
        for frac in [0.25, 0.5, 0.75, 1.0] {
            let target = frac * a.max_depth;
            let s = sols
                .iter()
                .min_by(|x, y| (x.depth - target).abs().total_cmp(&(y.depth - target).abs()))
                .expect("depths");
            if profiles.iter().any(|p: &ProfileCurve| p.depth == s.depth) {
                continue;
            }
            let pts = solver.profile(s, &radii)?;
            let mut points: Vec<(f64, f64)> = vec![(0.0, s.depth)];
            points.extend(pts.iter().map(|q| (q.r, q.z)));
            profiles.push(ProfileCurve { depth: s.depth, points });
        }
        let title = format!("{} indentation, {}", law.name(), fmt_params(kind, &params));
        plot::indentation_figure(p, a.force, &title, &curve, &profiles, geometry.probe_radius)?;
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}

fn fmt_params(kind: LawKind, params: &[f64]) -> String {
    kind.param_names().iter().zip(params).map(|(n, v)| format!("{n} = {v:.6}")).collect::<Vec<_>>().join(", ")
}

fn describe_recording(rec: &mut Recording, kind: LawKind, params: &[f64], offset: f64, source: String) {
    rec.set_meta("sample", format!("keyhole indent ({kind})"));
    rec.set_meta("law", kind.id());
    for (n, v) in kind.param_names().iter().zip(params) {
        rec.set_meta(if *n == "mu" { "mu_N_per_mm" } else { n }, v.to_string());
    }
    rec.set_meta("offset_N", offset.to_string());
    rec.set_meta("source", source);
}

/// `keyhole indent --engine mesh --hold-s T`: ramp and hold on the engine,
/// the capsule relaxing by the preset's `[viscoelastic]` Prony series
/// (elastic without one); the trace is written with a `time_s` column.
fn indent_hold(
    a: &IndentArgs,
    kind: LawKind,
    params: &[f64],
    preset: Option<&Preset>,
    geometry: Geometry,
    hold_s: f64,
) -> Result<()> {
    use keyhole::engine::viscous::Prony;
    use keyhole::rigs::hold::HoldProtocol;
    if a.plot.is_some() {
        bail!("--plot is not available with --hold-s (write the trace with --out)");
    }
    let law = kind.build(params)?;
    let prony = match preset.and_then(|p| p.viscoelastic.as_ref()) {
        Some(v) => Prony::from_preset(v)?,
        None => Prony::new(vec![], vec![])?,
    };
    let protocol = HoldProtocol { depth: a.max_depth, ramp_s: a.ramp_s, hold_s, dt: a.dt };
    let run = keyhole::rigs::hold::indent_hold(&law, geometry, a.resolution, protocol, &prony)?;
    println!(
        "# mesh engine hold ({} nodes, {} triangles, stuck contact), {} law, params {:?}, offset {} N, Prony g {:?} tau_s {:?}, cycle {}",
        run.nodes, run.elements, kind, params, a.offset, prony.g, prony.tau, a.cycle
    );
    println!("{:>10} {:>10} {:>16} {:>16}", "t_s", "d_mm", "force_N", "elastic_N");
    for s in &run.samples {
        println!("{:>10.4} {:>10.4} {:>16.10} {:>16.10}", s.time, s.depth, s.force + a.offset, s.elastic_force);
    }
    if let Some(out) = &a.out {
        let mut rec = Recording::new(
            geometry.probe_radius,
            geometry.clamp_radius,
            run.samples.iter().map(|s| s.depth).collect(),
            run.samples.iter().map(|s| s.force + a.offset).collect(),
        );
        rec.time_s = Some(run.samples.iter().map(|s| s.time).collect());
        describe_recording(
            &mut rec,
            kind,
            params,
            a.offset,
            format!(
                "keyhole indent --engine mesh --resolution {} --hold-s {hold_s} --ramp-s {} --dt {} --cycle {}",
                a.resolution, a.ramp_s, a.dt, a.cycle
            ),
        );
        rec.write(out, a.force)?;
        eprintln!("wrote {}", out.display());
    }
    Ok(())
}

/// `keyhole indent --engine mesh`: the clamped patch on the finite-element
/// engine, printed beside the axisymmetric reference.
fn indent_mesh(a: &IndentArgs, kind: LawKind, params: &[f64], geometry: Geometry, depths: &[f64]) -> Result<()> {
    let law = kind.build(params)?;
    let quarter: Vec<f64> = [0.25, 0.5, 0.75, 1.0]
        .iter()
        .map(|f| {
            let t = f * a.max_depth;
            *depths.iter().min_by(|x, y| (*x - t).abs().total_cmp(&(*y - t).abs())).expect("depths")
        })
        .collect();
    let run = match a.contact {
        Contact::Stuck => keyhole::rigs::patch::indent_stuck(&law, geometry, a.resolution, depths, &quarter)?,
        Contact::Sliding => keyhole::rigs::patch::indent_sliding(&law, geometry, a.resolution, depths)?,
    };
    let contact = match a.contact {
        Contact::Stuck => "stuck",
        Contact::Sliding => "sliding",
    };
    let reference = IndentationSolver::new(&law, geometry, SolverOptions::default())?.solve_curve(depths)?;
    println!(
        "# mesh engine ({} nodes, {} triangles, {contact} contact), {} law, params {:?}, offset {} N",
        run.mesh.vertices.len(),
        run.mesh.triangles.len(),
        kind,
        params,
        a.offset
    );
    println!(
        "{:>10} {:>16} {:>16} {:>16} {:>12} {:>6}",
        "d_mm", "force_N", "membrane_N", "axisym_N", "rel_error", "newton"
    );
    for (p, r) in run.points.iter().zip(&reference) {
        println!(
            "{:>10.4} {:>16.10} {:>16.10} {:>16.10} {:>12.3e} {:>6}",
            p.depth,
            p.force + a.offset,
            p.force,
            r.force,
            (p.force - r.force) / r.force,
            p.newton_iterations
        );
    }
    if let Some(out) = &a.out {
        let mut rec = Recording::new(
            geometry.probe_radius,
            geometry.clamp_radius,
            run.points.iter().map(|p| p.depth).collect(),
            run.points.iter().map(|p| p.force + a.offset).collect(),
        );
        describe_recording(
            &mut rec,
            kind,
            params,
            a.offset,
            format!("keyhole indent --engine mesh --resolution {} ({contact} contact)", a.resolution),
        );
        rec.write(out, a.force)?;
        eprintln!("wrote {}", out.display());
    }
    if let Some(p) = &a.plot {
        let curve: Vec<(f64, f64)> =
            std::iter::once((0.0, a.offset)).chain(run.points.iter().map(|s| (s.depth, s.force + a.offset))).collect();
        let profiles: Vec<ProfileCurve> = run
            .profiles
            .iter()
            .map(|(d, pts)| ProfileCurve {
                depth: *d,
                points: std::iter::once((0.0, *d)).chain(pts.iter().copied()).collect(),
            })
            .collect();
        let title = format!("mesh engine, {} law, {}, resolution {}", kind, fmt_params(kind, params), a.resolution);
        plot::indentation_figure(p, a.force, &title, &curve, &profiles, geometry.probe_radius)?;
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}

fn fit_cmd(a: FitArgs) -> Result<()> {
    check_writable(&a.plot, a.force)?;
    check_writable(&a.preset_out, a.force)?;
    let rec = Recording::read(&a.recording)?;
    for w in &rec.warnings {
        eprintln!("keyhole: warning: {w}");
    }
    let is_compression = matches!(rec.rig, Rig::Compression { .. });
    match (a.geometry, is_compression) {
        (Some(FitGeometry::Compression), false) => bail!(
            "{}: --geometry compression, but the recording is an indentation recording (it has no `# geometry: compression` line)",
            a.recording.display()
        ),
        (Some(FitGeometry::Indentation), true) => bail!(
            "{}: --geometry indentation, but the recording says `# geometry: compression`",
            a.recording.display()
        ),
        (_, true) => return fit_compression(a, rec),
        (_, false) => {}
    }
    if a.beta.is_some() || a.gamma.is_some() || a.min_approach.is_some() {
        bail!("--beta, --gamma and --min-approach apply to compression fits only");
    }
    let geometry = Geometry::new(rec.probe_radius_mm, rec.clamp_radius_mm)?;
    let subset = match a.paper_subset {
        Some(m) => Subset::Paper { m, min_depth: a.min_depth },
        None => Subset::All,
    };
    let bar = progress_bar(a.json, "fitting");
    let started = std::time::Instant::now();
    let (res, used) = fit::fit_indentation(
        a.law,
        geometry,
        &rec.displacement_mm,
        &rec.force_n,
        subset,
        SolverOptions::with_rtol(a.rtol),
        Some(&bar),
    )
    .with_context(|| format!("fitting {}", a.recording.display()))?;
    bar.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();
    let n_law = a.law.param_names().len();

    if a.json {
        println!("{}", serde_json::to_string_pretty(&json_report(a.law, &res, &a.recording, elapsed))?);
    } else {
        print_report(a.law, &res, &a.recording, elapsed);
    }
    if let Some(p) = &a.plot {
        let data: Vec<(f64, f64)> = rec.displacement_mm.iter().copied().zip(rec.force_n.iter().copied()).collect();
        let pts: Vec<(f64, f64)> = used.iter().map(|&i| data[i]).collect();
        let d_max = rec.displacement_mm.iter().copied().fold(0.0, f64::max);
        let grid: Vec<f64> = (0..=200).map(|i| d_max * i as f64 / 200.0).collect();
        let model = fit::indentation_curve(
            a.law,
            &res.values[..n_law],
            res.values[n_law],
            geometry,
            &grid,
            SolverOptions::with_rtol(a.rtol),
        )?;
        let model: Vec<(f64, f64)> = grid.iter().copied().zip(model).collect();
        write_fit_figure(&a, p, &rec, &res, "fit", &data, &pts, &model)?;
    }
    if let Some(p) = &a.preset_out {
        let name = preset_name(&a, &rec);
        let mut preset = Preset::new(&name, a.law, &res.values[..n_law], res.values[n_law]);
        preset.capsule.stderr = Some(keyhole::io::preset::Uncertainty {
            mu: res.stderr[0],
            gamma: (a.law == LawKind::FungDemiray).then(|| res.stderr[1]),
            beta: (a.law == LawKind::MooneyRivlin).then(|| res.stderr[1]),
            offset: res.stderr[n_law],
        });
        preset.source = Some(keyhole::io::preset::Source {
            recording: a.recording.display().to_string(),
            sample: rec.sample.clone(),
            n_points: Some(res.n_points),
            rms: Some(res.rms),
            probe_radius_mm: Some(geometry.probe_radius),
            clamp_radius_mm: Some(geometry.clamp_radius),
        });
        preset.validate(p)?;
        preset.save(p, a.force)?;
        if !a.json {
            eprintln!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// `keyhole fit` on a compression recording: the modulus (and unless held,
/// the law's shape parameter) and a force offset, by the compression forward
/// model of seed 001 ([`keyhole::mechanics::membrane::compression::CompressionModel`]).
fn fit_compression(a: FitArgs, rec: Recording) -> Result<()> {
    use keyhole::mechanics::membrane::compression::{
        young_thickness_per_modulus, Capsule, CompressionModel, CompressionOptions,
    };
    let Rig::Compression { capsule_radius_mm, prestretch } = rec.rig else { unreachable!("compression recording") };
    if a.paper_subset.is_some() {
        bail!("--paper-subset is the indentation paper's rule; it does not apply to a compression recording");
    }
    let fixed: Option<Vec<f64>> = match (a.law, a.beta, a.gamma) {
        (LawKind::MooneyRivlin, Some(b), None) => Some(vec![b]),
        (LawKind::FungDemiray, None, Some(g)) => Some(vec![g]),
        (_, None, None) => None,
        (LawKind::NeoHookean, _, _) => bail!("the neo-hookean law has no shape parameter to hold (--beta/--gamma)"),
        _ => bail!("--beta goes with --law mooney-rivlin, --gamma with --law fung-demiray"),
    };
    if let Some(shape) = &fixed {
        let mut p = vec![1.0];
        p.extend_from_slice(shape);
        a.law.build(&p).with_context(|| format!("the held shape parameter {shape:?}"))?;
    }
    let min_alpha = a.min_approach.unwrap_or(if prestretch < 1.02 { 0.22 } else { 0.005 });
    if !(min_alpha > 0.0 && min_alpha < 1.0) {
        bail!("--min-approach must lie strictly between 0 and 1, got {min_alpha}");
    }
    let alpha = rec.approach().expect("compression recording");
    let used: Vec<usize> = (0..alpha.len()).filter(|&i| alpha[i] >= min_alpha).collect();
    if used.len() < 4 {
        bail!(
            "{}: only {} points at approach α >= {min_alpha} (α = displacement/(2 r0 λs)); the fit needs at least 4",
            a.recording.display(),
            used.len()
        );
    }
    let x: Vec<f64> = used.iter().map(|&i| alpha[i]).collect();
    let y: Vec<f64> = used.iter().map(|&i| rec.force_n[i]).collect();
    let capsule = Capsule::new(capsule_radius_mm * 1e-3, prestretch)?;
    let mut model = CompressionModel::new(a.law, capsule, CompressionOptions::with_rtol(a.rtol.clamp(1e-13, 1e-12)));
    if let Some(shape) = &fixed {
        model = model.fix_shape(shape);
    }
    let bar = progress_bar(a.json, "fitting");
    let started = std::time::Instant::now();
    let res =
        fit::fit_model(&model, &x, &y, Some(&bar)).with_context(|| format!("fitting {}", a.recording.display()))?;
    bar.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();
    let mu = res.values[0];
    let shape: Vec<f64> = match &fixed {
        Some(s) => s.clone(),
        None => res.values[1..1 + a.law.shape_names().len()].to_vec(),
    };
    let offset = res.value("offset_N").unwrap_or(0.0);
    let mut unit = vec![1.0];
    unit.extend_from_slice(&shape);
    let eh_per_mu = young_thickness_per_modulus(&a.law.build(&unit)?)?;
    if a.json {
        let mut report = json_report(a.law, &res, &a.recording, elapsed);
        report["geometry"] = serde_json::json!("compression");
        report["capsule_radius_mm"] = serde_json::json!(capsule_radius_mm);
        report["prestretch"] = serde_json::json!(prestretch);
        report["min_approach"] = serde_json::json!(min_alpha);
        report["held_shape"] = serde_json::json!(fixed);
        report["Eh_N_per_m"] = serde_json::json!(mu * eh_per_mu);
        report["Eh_stderr_N_per_m"] = serde_json::json!(finite_or_null(res.stderr[0] * eh_per_mu));
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "compression: capsule r0 = {capsule_radius_mm} mm, λs = {prestretch}, {} of {} points at α >= {min_alpha}{}",
            used.len(),
            alpha.len(),
            fixed.as_ref().map(|s| format!(", shape held at {s:?}")).unwrap_or_default()
        );
        print_report(a.law, &res, &a.recording, elapsed);
        println!(
            "modulus μ = {mu:.6} N/m (C1 h = μ/2 = {:.6} N/m), small-strain E h = {:.6} ± {:.2e} N/m",
            mu / 2.0,
            mu * eh_per_mu,
            res.stderr[0] * eh_per_mu
        );
    }
    if let Some(p) = &a.plot {
        let data: Vec<(f64, f64)> = rec.displacement_mm.iter().copied().zip(rec.force_n.iter().copied()).collect();
        let pts: Vec<(f64, f64)> = used.iter().map(|&i| data[i]).collect();
        let (lo, hi) = x.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
        let grid: Vec<f64> = (0..=100).map(|i| lo + (hi - lo) * i as f64 / 100.0).collect();
        let unit_curve = model.unit_curve(&shape, &grid)?;
        let to_mm = 2.0 * capsule_radius_mm * prestretch;
        let curve: Vec<(f64, f64)> = grid.iter().zip(&unit_curve).map(|(g, f)| (g * to_mm, mu * f + offset)).collect();
        write_fit_figure(&a, p, &rec, &res, "fit between plates", &data, &pts, &curve)?;
    }
    if let Some(p) = &a.preset_out {
        let name = preset_name(&a, &rec);
        // Presets hold μ in N/mm (engine units).
        let mut params = vec![mu * 1e-3];
        params.extend_from_slice(&shape);
        let mut preset = Preset::new(&name, a.law, &params, offset);
        let shape_err = |k: LawKind| (a.law == k).then(|| if fixed.is_some() { 0.0 } else { res.stderr[1] });
        preset.capsule.stderr = Some(keyhole::io::preset::Uncertainty {
            mu: res.stderr[0] * 1e-3,
            gamma: shape_err(LawKind::FungDemiray),
            beta: shape_err(LawKind::MooneyRivlin),
            offset: res.error("offset_N").unwrap_or(0.0),
        });
        preset.source = Some(keyhole::io::preset::Source {
            recording: a.recording.display().to_string(),
            sample: rec.sample.clone(),
            n_points: Some(res.n_points),
            rms: Some(res.rms),
            probe_radius_mm: None,
            clamp_radius_mm: None,
        });
        preset.validate(p)?;
        preset.save(p, a.force)?;
        if !a.json {
            eprintln!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// The name of a preset fitted to `rec`: its sample, else the file's stem.
fn preset_name(a: &FitArgs, rec: &Recording) -> String {
    rec.sample
        .clone()
        .unwrap_or_else(|| a.recording.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default())
}

/// The fit figure of `keyhole fit` (indentation or compression): the
/// recording, the points used, the fitted `model` curve and the residuals,
/// titled with the sample, the law (`what`: "fit", "fit between plates")
/// and the fitted parameters.
#[allow(clippy::too_many_arguments)]
fn write_fit_figure(
    a: &FitArgs,
    path: &Path,
    rec: &Recording,
    res: &FitResult,
    what: &str,
    data: &[(f64, f64)],
    used: &[(f64, f64)],
    model: &[(f64, f64)],
) -> Result<()> {
    let residuals: Vec<(f64, f64)> = used.iter().zip(&res.residuals).map(|(p, r)| (p.0, *r)).collect();
    let title = format!(
        "{}: {} {what}, {}, rms {:.3e} N",
        rec.sample.clone().unwrap_or_else(|| a.recording.display().to_string()),
        a.law,
        res.names.iter().zip(&res.values).map(|(n, v)| format!("{n} = {v:.5}")).collect::<Vec<_>>().join(", "),
        res.rms
    );
    plot::fit_figure(path, a.force, &FitFigure { title, data, used, model, residuals: &residuals })?;
    if !a.json {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

fn progress_bar(quiet: bool, msg: &str) -> indicatif::ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_style(
        indicatif::ProgressStyle::with_template("{spinner} {msg} ({pos} model evaluations, {elapsed})")
            .expect("template"),
    );
    bar.set_message(msg.to_string());
    bar.enable_steady_tick(std::time::Duration::from_millis(100));
    bar
}

fn json_report(law: LawKind, res: &FitResult, recording: &Path, elapsed: f64) -> serde_json::Value {
    let obj = |vals: &[f64]| {
        serde_json::Value::Object(
            res.names.iter().cloned().zip(vals.iter().map(|&v| serde_json::json!(finite_or_null(v)))).collect(),
        )
    };
    let ci: serde_json::Map<String, serde_json::Value> = res
        .names
        .iter()
        .cloned()
        .zip(res.ci95.iter().map(|(a, b)| serde_json::json!([finite_or_null(*a), finite_or_null(*b)])))
        .collect();
    serde_json::json!({
        "recording": recording.display().to_string(),
        "law": law.id(),
        "params": obj(&res.values),
        "stderr": obj(&res.stderr),
        "ci95": ci,
        "correlation": {"names": res.names, "matrix": res.correlation.iter().map(|r| r.iter().map(|v| finite_or_null(*v)).collect::<Vec<_>>()).collect::<Vec<_>>()},
        "rms_N": res.rms,
        "n_points": res.n_points,
        "model_evaluations": res.evaluations,
        "seconds": elapsed,
    })
}

fn finite_or_null(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

fn print_report(law: LawKind, res: &FitResult, recording: &Path, elapsed: f64) {
    println!("{}: {} law fitted to {} points in {:.2} s", recording.display(), law, res.n_points, elapsed);
    println!("{:>10} {:>14} {:>12} {:>28}", "parameter", "value", "std. error", "95% interval");
    for i in 0..res.names.len() {
        println!(
            "{:>10} {:>14.6} {:>12.2e} [{:>12.6}, {:>12.6}]",
            res.names[i], res.values[i], res.stderr[i], res.ci95[i].0, res.ci95[i].1
        );
    }
    println!("correlation:");
    for (i, row) in res.correlation.iter().enumerate() {
        println!("{:>10} {}", res.names[i], row.iter().map(|v| format!("{v:>8.4}")).collect::<Vec<_>>().join(" "));
    }
    println!("rms residual {:.4e} N", res.rms);
}

fn compress(a: CompressArgs) -> Result<()> {
    use keyhole::mechanics::membrane::compression::{
        modulus_for_young, Capsule, CompressionOptions, CompressionSolver,
    };
    check_writable(&a.plot, a.force)?;
    check_writable(&a.out, a.force)?;
    let shape: Vec<f64> = match a.law {
        LawKind::FungDemiray => vec![a.gamma.context("the fung-demiray law needs --gamma")?],
        LawKind::MooneyRivlin => vec![a.beta],
        LawKind::NeoHookean => vec![],
    };
    let mut unit = vec![1.0];
    unit.extend_from_slice(&shape);
    let law = a.law.build(&unit)?;
    if !(a.min_approach > 0.0 && a.max_approach < 1.0 && a.min_approach <= a.max_approach && a.step > 0.0) {
        bail!("approaches must satisfy 0 < --min-approach <= --max-approach < 1 and --step > 0");
    }
    let r0 = a.radius_um * 1e-6;
    let capsule = Capsule::new(r0, a.prestretch)?;
    let solver = CompressionSolver::new(&law, capsule, CompressionOptions::default())?;
    let n = ((a.max_approach - a.min_approach) / a.step + 1e-9).floor() as usize;
    let mut alphas: Vec<f64> = (0..=n).map(|i| a.min_approach + i as f64 * a.step).collect();
    if alphas.last().is_some_and(|&l| (l - a.max_approach).abs() > 1e-9) {
        alphas.push(a.max_approach);
    }
    let sols = solver.solve_curve(&alphas)?;
    let mu = match (a.young_mpa, a.thickness_um) {
        (Some(e), Some(h)) => Some(modulus_for_young(a.law, &shape, e * 1e6, h * 1e-6)?),
        (None, None) => None,
        _ => bail!("dimensional output needs both --young-mpa and --thickness-um"),
    };
    if a.out.is_some() && mu.is_none() {
        bail!("--out writes forces in newtons: it needs --young-mpa and --thickness-um");
    }
    println!(
        "# {} law (shape {:?}), λs = {}, dimensionless: force F/(μ r0), pressure P r0/μ, tensions T/μ",
        a.law, shape, a.prestretch
    );
    println!(
        "{:>7} {:>12} {:>10} {:>12} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "alpha", "F/(mu r0)", "y_Liu", "P r0/mu", "Gamma_deg", "rho_c/r0", "rho_eq/r0", "T1_eq/mu", "T2_eq/mu"
    );
    for s in &sols {
        println!(
            "{:>7.3} {:>12.6} {:>10.5} {:>12.6} {:>10.3} {:>10.5} {:>10.5} {:>10.5} {:>10.5}",
            s.alpha,
            s.force,
            s.liu_force(),
            s.pressure,
            s.contact_angle.to_degrees(),
            s.contact_radius,
            s.lateral_extension,
            s.equator_t1,
            s.equator_t2
        );
    }
    if let Some(mu) = mu {
        println!("# dimensional, μ = {mu:.4} N/m (from E h), r0 = {} µm", a.radius_um);
        println!("{:>7} {:>12} {:>12} {:>12} {:>12}", "alpha", "force_mN", "pressure_kPa", "T2_eq_N/cm", "contact_um");
        for s in &sols {
            println!(
                "{:>7.3} {:>12.5} {:>12.4} {:>12.5} {:>12.3}",
                s.alpha,
                s.force_newton(mu, r0) * 1e3,
                s.pressure_pascal(mu, r0) / 1e3,
                s.equator_t2 * mu / 100.0,
                s.contact_radius_m(r0) * 1e6
            );
        }
    }
    if let (Some(path), Some(mu)) = (&a.out, mu) {
        let r0_mm = a.radius_um * 1e-3;
        let approach: Vec<f64> = sols.iter().map(|s| 2.0 * r0_mm * a.prestretch * s.alpha).collect();
        let force: Vec<f64> = sols.iter().map(|s| s.force_newton(mu, r0)).collect();
        let mut rec = Recording::new_compression(r0_mm, a.prestretch, approach, force);
        rec.set_meta(
            "source",
            format!("keyhole compress, {} law, E = {:?} MPa, h = {:?} µm", a.law, a.young_mpa, a.thickness_um),
        );
        rec.write(path, a.force)?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(p) = &a.plot {
        let curve: Vec<(f64, f64)> = sols.iter().map(|s| (s.alpha, s.force)).collect();
        let mut profiles = vec![];
        for frac in [0.0, 0.5, 1.0] {
            let s = &sols[((sols.len() - 1) as f64 * frac).round() as usize];
            let pts = solver.profile(s, 10, 60)?;
            profiles.push(ProfileCurve { depth: s.alpha, points: pts.iter().map(|q| (q.rho, q.eta)).collect() });
        }
        let title = format!("capsule between plates, {} law, λs = {}", a.law, a.prestretch);
        plot::compression_figure(p, a.force, &title, &curve, &profiles)?;
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}

fn shear(a: ShearArgs) -> Result<()> {
    use keyhole::mechanics::shear::ShearCapsule;
    check_writable(&a.plot, a.force)?;
    if !(a.epsilon >= 0.0 && a.epsilon < 0.1) {
        bail!("--epsilon {} is outside the small-deformation theory's range [0, 0.1)", a.epsilon);
    }
    if !(a.lambda >= 0.0 && a.lambda.is_finite()) {
        bail!("--lambda must be a non-negative viscosity ratio, got {}", a.lambda);
    }
    let c = ShearCapsule::new(a.epsilon, a.lambda, a.psi);
    let r = c.result();
    println!("capsule in simple shear: ε = {}, λ = {}, Ψ′ = {}", a.epsilon, a.lambda, a.psi);
    println!("Taylor deformation D = {:.6} (first order 25ε/4 = {:.6})", r.deformation, r.deformation_first_order);
    println!(
        "orientation {:.4}° (analytic), {:.4}° (profile)",
        r.orientation.to_degrees(),
        r.orientation_numeric.to_degrees()
    );
    println!("vorticity semi-axis {:.6}, tank-treading rate {} G", r.vorticity_axis, r.tank_treading_rate);
    let profile = c.profile(a.points.max(4));
    println!("{:>10} {:>10} {:>10} {:>10}", "theta_deg", "x1", "x2", "r");
    for p in &profile {
        println!("{:>10.2} {:>10.6} {:>10.6} {:>10.6}", p.theta.to_degrees(), p.x1, p.x2, p.r);
    }
    if let Some(path) = &a.plot {
        let fine = c.profile(361);
        let pts: Vec<(f64, f64)> = fine.iter().map(|p| (p.x1, p.x2)).collect();
        let title = format!(
            "capsule in shear, ε = {}, λ = {}: D = {:.4}, θ = {:.2}°",
            a.epsilon,
            a.lambda,
            r.deformation,
            r.orientation.to_degrees()
        );
        plot::shape_figure(path, a.force, &title, &pts)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

#[derive(Args)]
struct DiagnoseArgs {
    /// Recordings of one sample (keyhole-recording v1 CSV), analysed jointly.
    #[arg(required = true)]
    recordings: Vec<PathBuf>,
    /// Baseline from this preset (what the simulator predicts) instead of a fit.
    #[arg(long)]
    preset: Option<PathBuf>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Write a PNG of data, baseline, extended model and residuals with the located regions.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Write the extended preset (TOML) with the diagnosed physics.
    #[arg(long)]
    preset_out: Option<PathBuf>,
    /// Overwrite existing output files.
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct SynthArgs {
    /// Hidden effect (a catalogue id: none, viscoelastic_relaxation, preconditioning,
    /// bending_stiffness, pretension, displacement_offset, instrument_compliance).
    #[arg(long, default_value = "none")]
    effect: String,
    /// Seed of the random parameters, protocol and noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Samples in all (split over the recordings of a two-rate protocol).
    #[arg(long, default_value_t = 2000)]
    samples: usize,
    /// Output recording; a two-rate case writes OUT-1.csv and OUT-2.csv. The truth goes to OUT.truth.json.
    #[arg(long, required_unless_present = "evaluate")]
    out: Option<PathBuf>,
    /// Run the blind evaluation on N seeded cases cycling through the catalogue and print the confusion matrix.
    #[arg(long, value_name = "N")]
    evaluate: Option<usize>,
    /// Overwrite existing output files.
    #[arg(long)]
    force: bool,
}

fn diagnose_cmd(a: DiagnoseArgs) -> Result<()> {
    use keyhole::identify::diagnose::{self, hypotheses::Kind};
    check_writable(&a.plot, a.force)?;
    check_writable(&a.preset_out, a.force)?;
    let mut recs = vec![];
    for p in &a.recordings {
        let r = Recording::read(p)?;
        for w in &r.warnings {
            eprintln!("keyhole: warning: {w}");
        }
        recs.push(r);
    }
    let preset = a.preset.as_ref().map(|p| Preset::load(p)).transpose()?;
    let bar = if a.json || !std::io::stderr().is_terminal() {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(Kind::ALL.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} hypotheses fitted ({elapsed})")
                .expect("template"),
        );
        b.enable_steady_tick(std::time::Duration::from_millis(200));
        b
    };
    let started = std::time::Instant::now();
    let d = diagnose::diagnose(&recs, &diagnose::Options { preset, only: None }, Some(&bar)).with_context(|| {
        format!("diagnosing {}", a.recordings.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "))
    })?;
    bar.finish_and_clear();
    if a.json {
        let mut v = d.to_json();
        v["seconds"] = serde_json::json!(started.elapsed().as_secs_f64());
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print!("{}", diagnose::text_report(&d));
        println!("analysed in {:.2} s", started.elapsed().as_secs_f64());
    }
    if let Some(p) = &a.plot {
        diagnosis_plot(&d, p, a.force)?;
        if !a.json {
            eprintln!("wrote {}", p.display());
        }
    }
    if let Some(p) = &a.preset_out {
        let name = recs[0].sample.clone().unwrap_or_else(|| {
            a.recordings[0].file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
        });
        let preset = diagnose::extended_preset(&d, &name);
        preset.validate(p)?;
        preset.save(p, a.force)?;
        if !a.json {
            eprintln!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// Time axis running on across recordings (a 5 % gap between them).
fn cumulative_time(d: &keyhole::identify::diagnose::Diagnosis) -> Vec<f64> {
    let s = &d.samples;
    let mut t = vec![0.0; s.len()];
    let mut shift = 0.0;
    for r in &s.series {
        let (t0, t1) = (s.time[r.start], s.time[r.end - 1]);
        for i in r.clone() {
            t[i] = s.time[i] - t0 + shift;
        }
        shift += (t1 - t0) * 1.05 + 1e-9;
    }
    t
}

fn diagnosis_plot(d: &keyhole::identify::diagnose::Diagnosis, path: &Path, force: bool) -> Result<()> {
    let t = cumulative_time(d);
    let s = &d.samples;
    let ext = d.extended();
    let zip = |v: &[f64]| -> Vec<(f64, f64)> { t.iter().copied().zip(v.iter().copied()).collect() };
    let segments = |v: &[f64]| -> Vec<Vec<(f64, f64)>> {
        s.series.iter().map(|r| r.clone().map(|i| (t[i], v[i])).collect()).collect()
    };
    let before: Vec<f64> = s.force.iter().zip(&d.baseline_prediction).map(|(y, p)| y - p).collect();
    let after: Vec<f64> = s.force.iter().zip(&ext.prediction).map(|(y, p)| y - p).collect();
    let regions: Vec<(f64, f64)> = d
        .mismatch
        .iter()
        .map(|r| {
            let range = &s.series[r.recording];
            let shift = t[range.start] - s.time[range.start];
            (r.from_s + shift, r.to_s + shift)
        })
        .collect();
    let title = format!(
        "diagnosis: {} (rms {:.2e} → {:.2e} N, noise {:.2e} N)",
        d.verdict.id(),
        d.baseline_rms(),
        ext.rms(),
        d.noise_n
    );
    plot::diagnosis_figure(
        path,
        force,
        &plot::DiagnosisFigure {
            title,
            data: &zip(&s.force),
            baseline: &segments(&d.baseline_prediction),
            extended: &segments(&ext.prediction),
            extended_label: format!("extended ({})", ext.kind.id()),
            residual_before: &zip(&before),
            residual_after: &zip(&after),
            regions: &regions,
        },
    )?;
    Ok(())
}

fn synth_cmd(a: SynthArgs) -> Result<()> {
    use keyhole::identify::diagnose::hypotheses::Kind;
    use keyhole::identify::synth;
    if let Some(n) = a.evaluate {
        if n == 0 {
            bail!("--evaluate needs at least one case");
        }
        let bar = if std::io::stderr().is_terminal() {
            let b = indicatif::ProgressBar::new(n as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} cases ({elapsed})").expect("template"),
            );
            b
        } else {
            indicatif::ProgressBar::hidden()
        };
        let started = std::time::Instant::now();
        let ev = synth::evaluate(n, a.seed, a.samples, Some(&bar)).map_err(|e| anyhow::anyhow!(e))?;
        bar.finish_and_clear();
        println!(
            "blind evaluation: {n} cases, seed {}, {} samples each, {:.1} s",
            a.seed,
            a.samples,
            started.elapsed().as_secs_f64()
        );
        print!("{}", ev.report());
        return Ok(());
    }
    let kind = Kind::from_id(&a.effect).with_context(|| {
        format!(
            "unknown effect `{}`; the catalogue is: {}",
            a.effect,
            Kind::ALL.iter().map(|k| k.id()).collect::<Vec<_>>().join(", ")
        )
    })?;
    let out = a.out.as_ref().context("--out is required without --evaluate")?;
    let case = synth::generate(kind, a.seed, a.samples)?;
    let stem = out.with_extension("");
    let paths: Vec<PathBuf> = if case.recordings.len() == 1 {
        vec![out.clone()]
    } else {
        (1..=case.recordings.len()).map(|i| PathBuf::from(format!("{}-{i}.csv", stem.display()))).collect()
    };
    let truth_path = PathBuf::from(format!("{}.truth.json", stem.display()));
    for p in paths.iter().chain([&truth_path]) {
        check_writable(&Some(p.clone()), a.force)?;
    }
    for (r, p) in case.recordings.iter().zip(&paths) {
        r.write(p, a.force)?;
        eprintln!("wrote {}", p.display());
    }
    let t = &case.truth;
    let truth = serde_json::json!({
        "effect": t.effect.id(),
        "protocol": t.protocol.name(),
        "mu_N_per_mm": t.mu,
        "gamma": t.gamma,
        "offset_N": t.offset_n,
        "noise_N": t.noise_n,
        "params": t.params.iter().map(|(n, v)| (n.clone(), serde_json::json!(v))).collect::<serde_json::Map<_, _>>(),
        "main": t.main,
        "recordings": paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
    });
    keyhole::io::preset::write_new_file(&truth_path, serde_json::to_string_pretty(&truth)?.as_bytes(), a.force)
        .map_err(|e| anyhow::anyhow!("{}: cannot write: {e:?}", truth_path.display()))?;
    eprintln!("wrote {}", truth_path.display());
    Ok(())
}
