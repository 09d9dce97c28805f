//! The command line's arguments: every clap structure of `keyhole` and its
//! subcommands, with the help text the user reads. This file owns the
//! flags, their defaults and their checks; the commands that act on them
//! live in [`crate::commands`], and the library sees none of clap.

use clap::builder::TypedValueParser;
use clap::{Args, Parser, Subcommand};
use keyhole::mechanics::material::LawKind;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "keyhole",
    version,
    about = "Laparoscopic surgical-training simulator: membrane mechanics, tissue fitting, soft-tissue simulation"
)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    /// With no subcommand: open the interactive simulator.
    #[cfg(feature = "gui")]
    #[command(flatten)]
    pub simulator: SimulatorArgs,
}

#[cfg(feature = "gui")]
#[derive(Args)]
pub struct SimulatorArgs {
    /// Run the scripted exercise for N frames (with --live-input: the live
    /// input), print frame time and physics real-time factor, and exit.
    #[arg(long)]
    pub frames: Option<u64>,
    /// With --frames N and/or --seconds S: steer by the live keyboard, mouse
    /// and gamepad instead of the script, then exit after N frames or S
    /// seconds (whichever comes first) with the same summary and metrics.
    #[arg(long)]
    pub live_input: bool,
    /// With --live-input: exit after S seconds of wall clock (from the first frame).
    #[arg(long, requires = "live_input")]
    pub seconds: Option<f64>,
    /// Draw every frame at full resolution and up to 60 Hz however far the
    /// physics falls behind (for comparison; by default the frame budget
    /// lowers both while the physics is below 0.95 of real time).
    #[arg(long)]
    pub no_frame_budget: bool,
    /// Keep the physics at its 2 ms time step however far behind real time
    /// it falls (for comparison; by default it lengthens the step, up to
    /// 8 ms, while the machine cannot keep real time at 2 ms).
    #[arg(long)]
    pub fixed_physics_step: bool,
    /// Write the exercise metrics (JSON) here on exit.
    #[arg(long)]
    pub metrics_out: Option<PathBuf>,
    /// Tissue preset to start with: a bundled name (default, cap1, cap2, cap3) or a TOML file.
    #[arg(long)]
    pub preset: Option<String>,
    #[arg(long, default_value_t = 1280)]
    pub width: u32,
    #[arg(long, default_value_t = 720)]
    pub height: u32,
    /// Overwrite an existing metrics file.
    #[arg(long)]
    pub force: bool,
    /// Threads for the tissue engine's element loops (helpers spin while
    /// the engine runs). Default: 2 on machines with 4 or more cores, else 1
    /// (the software renderer needs the other core).
    #[arg(long)]
    pub engine_threads: Option<usize>,
    #[command(flatten)]
    pub organ: crate::commands::simulator::OrganArgs,
}

#[derive(Subcommand)]
pub enum Command {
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
    /// Convert a testing-machine export (Instron, Zwick, Mach-1, CellScale, CSV) into a recording.
    Import(crate::commands::import::ImportArgs),
    /// Render the default laparoscopic scene offscreen (no window) to a PNG.
    #[cfg(feature = "gui")]
    Render(RenderArgs),
}

#[cfg(feature = "gui")]
#[derive(Args)]
pub struct RenderArgs {
    /// Output PNG.
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long, default_value_t = 1280)]
    pub width: u32,
    #[arg(long, default_value_t = 720)]
    pub height: u32,
    /// Tissue preset: a bundled name (default, cap1, cap2, cap3) or a TOML file.
    #[arg(long)]
    pub preset: Option<String>,
    /// Probe tip depth past the top of the organ along the shaft (mm; negative: above it).
    #[arg(long, default_value_t = -5.0, allow_negative_numbers = true)]
    pub probe_depth: f64,
    /// Colour the capsule by membrane tension relative to the damage threshold.
    #[arg(long)]
    pub tension: bool,
    /// Flat colour per material (organ red, instruments green, cavity blue).
    #[arg(long)]
    pub mask: bool,
    /// The scope's lens: `scope` (a 10 mm laparoscope's barrel distortion and vignetting) or `none`.
    #[arg(long, default_value = "scope", value_parser = ["scope", "none"])]
    pub lens: String,
    /// The scope's optics angle (degrees).
    #[arg(long, default_value_t = 0, value_parser = clap::builder::PossibleValuesParser::new(["0", "30"]).map(|s| s.parse::<u32>().unwrap_or(0)))]
    pub optics: u32,
    /// Draw no instrument shadows.
    #[arg(long)]
    pub no_shadows: bool,
    /// Overwrite an existing output file.
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub organ: crate::commands::simulator::OrganArgs,
}

#[derive(Args)]
pub struct CompressArgs {
    /// Membrane law.
    #[arg(long, value_parser = law_kind(), default_value_t = LawKind::MooneyRivlin)]
    pub law: LawKind,
    /// Fung–Demiray stiffening exponent γ.
    #[arg(long)]
    pub gamma: Option<f64>,
    /// Mooney–Rivlin ratio β = C2/C1.
    #[arg(long, default_value_t = 0.1)]
    pub beta: f64,
    /// Pre-inflation stretch λs of the capsule before compression.
    #[arg(long, default_value_t = 1.0)]
    pub prestretch: f64,
    /// Largest dimensionless approach α = 1 − η̄/(r0 λs).
    #[arg(long, default_value_t = 0.58)]
    pub max_approach: f64,
    /// Smallest approach (an unstressed capsule has no wrinkle-free state below
    /// α = 0.206, and the solver converges from about 0.24).
    #[arg(long, default_value_t = 0.25)]
    pub min_approach: f64,
    /// Approach step.
    #[arg(long, default_value_t = 0.03)]
    pub step: f64,
    /// Capsule radius r0 (µm), for dimensional output.
    #[arg(long, default_value_t = 32.5)]
    pub radius_um: f64,
    /// Wall thickness h (µm), for dimensional output with --young-mpa.
    #[arg(long)]
    pub thickness_um: Option<f64>,
    /// Young's modulus E (MPa) of the wall, for dimensional output.
    #[arg(long)]
    pub young_mpa: Option<f64>,
    /// Write a PNG of the force curve and deformed profiles.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Write the dimensional force–approach curve as a compression recording
    /// (needs --young-mpa and --thickness-um); `keyhole fit` reads it back.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
}

#[derive(Args)]
pub struct ShearArgs {
    /// Capillary number ε = μGd/(Eh).
    #[arg(long)]
    pub epsilon: f64,
    /// Viscosity ratio λ (inside/outside).
    #[arg(long, default_value_t = 1.0)]
    pub lambda: f64,
    /// Ψ′ of the membrane law (second order).
    #[arg(long, default_value_t = 0.0)]
    pub psi: f64,
    /// Points in the printed profile (4 to 10,000).
    #[arg(long, default_value_t = 12)]
    pub points: usize,
    /// Write a PNG of the deformed profile in the shear plane.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
}

#[derive(Args)]
pub struct RigArgs {
    /// Probe radius a (mm).
    #[arg(long, default_value_t = 2.25)]
    pub probe_radius: f64,
    /// Clamp radius A (mm).
    #[arg(long, default_value_t = 22.35)]
    pub clamp_radius: f64,
}

/// Which solver computes the indentation.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Engine {
    /// The axisymmetric boundary value problem (shooting, reference accuracy).
    Axisymmetric,
    /// The finite-element tissue engine on a meshed clamped patch.
    Mesh,
}

/// Probe–membrane contact in the mesh engine.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Contact {
    /// The membrane sticks to the probe face (the paper's boundary condition (4.2)).
    Stuck,
    /// Frictionless sliding contact with the probe (parry3d queries, penalty in the implicit solve).
    Sliding,
}

#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct IndentArgs {
    /// Membrane law (ignored with --preset, which names its own).
    #[arg(long, value_parser = law_kind(), default_value_t = LawKind::FungDemiray)]
    pub law: LawKind,
    /// Modulus μ (N/mm): shear modulus times thickness; μ = 2C1 for Mooney–Rivlin and neo-Hookean.
    #[arg(long, required_unless_present = "preset")]
    pub mu: Option<f64>,
    /// Take the law and its parameters from a tissue preset written by `keyhole fit`.
    #[arg(long, conflicts_with_all = ["mu", "gamma", "beta"])]
    pub preset: Option<PathBuf>,
    /// Solver: the axisymmetric reference or the finite-element engine.
    #[arg(long, value_enum, default_value_t = Engine::Axisymmetric)]
    pub engine: Engine,
    /// Mesh engine: nodes around each ring of the patch mesh (6 to 512).
    #[arg(long, default_value_t = keyhole::rigs::patch::DEFAULT_RESOLUTION)]
    pub resolution: usize,
    /// Mesh engine: probe–membrane contact.
    #[arg(long, value_enum, default_value_t = Contact::Stuck)]
    pub contact: Contact,
    /// Mesh engine, stuck contact: ramp to --max-depth in --ramp-s, then hold
    /// this long (s), stepping in time with the preset's [viscoelastic]
    /// relaxation; prints and writes the force–time trace.
    #[arg(long)]
    pub hold_s: Option<f64>,
    /// With --hold-s: duration of the loading ramp (s).
    #[arg(long, default_value_t = 0.5, requires = "hold_s")]
    pub ramp_s: f64,
    /// With --hold-s: time step (s); ramp and hold are whole multiples of it
    /// (at most 20,000 steps in all).
    #[arg(long, default_value_t = 0.05, requires = "hold_s")]
    pub dt: f64,
    /// With --hold-s: loading cycle (1-based), softened by the preset's
    /// [preconditioning] when it has one.
    #[arg(long, default_value_t = 1, requires = "hold_s")]
    pub cycle: usize,
    /// Fung–Demiray stiffening exponent γ.
    #[arg(long)]
    pub gamma: Option<f64>,
    /// Mooney–Rivlin ratio β = C2/C1.
    #[arg(long)]
    pub beta: Option<f64>,
    /// Force offset ε (N) added to the membrane force (default: the
    /// preset's offset_N with --preset, else 0).
    #[arg(long)]
    pub offset: Option<f64>,
    #[command(flatten)]
    pub rig: RigArgs,
    /// Largest probe depth (mm), at most 2 (A − a): 40.2 mm on the seed's rig.
    #[arg(long)]
    pub max_depth: f64,
    /// Depth step (mm); at most 10,000 depths.
    #[arg(long, default_value_t = 0.5)]
    pub step: f64,
    /// Relative tolerance of the solver.
    #[arg(long, default_value_t = 1e-10)]
    pub rtol: f64,
    /// Write the curve as a recording (shared format).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write a PNG of the curve and deformed profiles.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
}

impl IndentArgs {
    /// The force offset (N) in effect: `--offset`, or 0 before the command
    /// has resolved the preset's.
    pub fn offset(&self) -> f64 {
        self.offset.unwrap_or(0.0)
    }
}

#[derive(Args)]
pub struct FitArgs {
    /// The recording (keyhole-recording v1 CSV).
    pub recording: PathBuf,
    /// Membrane law to fit.
    #[arg(long, value_parser = law_kind(), default_value_t = LawKind::FungDemiray)]
    pub law: LawKind,
    /// Use the paper's M-point subset (Section 4.3) instead of all points.
    #[arg(long, value_name = "M")]
    pub paper_subset: Option<usize>,
    /// Smallest displacement the paper's subset rule uses (mm).
    #[arg(long, default_value_t = 6.0)]
    pub min_depth: f64,
    /// Relative tolerance of the forward solver (compression fits use at most
    /// 1e-12: the plate shooting has a fast-growing mode and needs it).
    #[arg(long, default_value_t = 1e-8)]
    pub rtol: f64,
    /// Write a PNG of data, fit and residuals.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Write a tissue preset (TOML) for the simulator.
    #[arg(long)]
    pub preset_out: Option<PathBuf>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Which experiment the recording is (default: what the recording says,
    /// `# geometry:`); naming one checks the recording against it.
    #[arg(long, value_enum)]
    pub geometry: Option<FitGeometry>,
    /// Compression: hold the Mooney–Rivlin β at this value instead of fitting it
    /// (Liu et al. use 0.1).
    #[arg(long)]
    pub beta: Option<f64>,
    /// Compression: hold the Fung–Demiray γ at this value instead of fitting it.
    #[arg(long)]
    pub gamma: Option<f64>,
    /// Compression: leave out points below this dimensionless approach α
    /// (default 0.22 for an unstressed capsule, whose wrinkle-free model has no
    /// state below α ≈ 0.206; 0.005 for a pre-inflated one).
    #[arg(long)]
    pub min_approach: Option<f64>,
    /// Read a testing-machine export directly (with its geometry flags).
    #[command(flatten, next_help_heading = "Reading a machine export")]
    pub export: crate::commands::import::ExportArgs,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
}

/// The experiment a recording comes from.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FitGeometry {
    /// Probe indentation of a clamped membrane (seed 000).
    Indentation,
    /// A liquid-filled capsule between parallel plates (seed 001).
    Compression,
    /// A rigid sphere pressed into a thick specimen.
    BulkSphere,
    /// A rigid flat cylindrical punch pressed into a thick specimen.
    BulkPunch,
}

#[derive(Args)]
pub struct DiagnoseArgs {
    /// Recordings of one sample (keyhole-recording v1 CSV), analysed jointly. Two or more
    /// at different ramp rates (e.g. `slow.csv fast.csv`) let `rate_dependence` be tried,
    /// the first recording's rate the reference; one recording cannot show it.
    #[arg(required = true)]
    pub recordings: Vec<PathBuf>,
    /// Baseline from this preset (what the simulator predicts) instead of a fit.
    #[arg(long)]
    pub preset: Option<PathBuf>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Write a PNG of data, baseline, extended model and residuals with the located regions.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Write the extended preset (TOML) with the diagnosed physics.
    #[arg(long)]
    pub preset_out: Option<PathBuf>,
    /// Which experiment the recordings are (for machine exports read directly).
    #[arg(long, value_enum)]
    pub geometry: Option<FitGeometry>,
    /// Read testing-machine exports directly (with their geometry flags).
    #[command(flatten, next_help_heading = "Reading a machine export")]
    pub export: crate::commands::import::ExportArgs,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
}

#[derive(Args)]
pub struct SynthArgs {
    /// Hidden effect: a catalogue id (none, viscoelastic_relaxation, power_law_relaxation,
    /// preconditioning, damage, bending_stiffness, pretension, slack_membrane, displacement_offset,
    /// instrument_compliance, load_cell_drift, rate_dependence), or two joined by `+` for a
    /// compound case. rate_dependence writes two recordings 10× apart in rate.
    #[arg(long, default_value = "none")]
    pub effect: String,
    /// Seed of the random parameters, protocol and noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Samples in all (split over the recordings of a two-rate protocol).
    #[arg(long, default_value_t = 2000, value_parser = samples_count)]
    pub samples: usize,
    /// Output recording; a two-rate case writes OUT-1.csv and OUT-2.csv. The truth goes to OUT.truth.json.
    #[arg(long, required_unless_present = "evaluate")]
    pub out: Option<PathBuf>,
    /// Run the blind evaluation on N seeded single-effect cases cycling through the catalogue and print the confusion matrix.
    #[arg(long, value_name = "N")]
    pub evaluate: Option<usize>,
    /// With --evaluate: also M compound cases (two hidden effects at once), scored separately.
    #[arg(long, value_name = "M", default_value_t = 0, requires = "evaluate")]
    pub compound: usize,
    /// Overwrite existing output files.
    #[arg(long)]
    pub force: bool,
}

/// A `--samples` count: 1 to [`keyhole::bounds::MAX_SAMPLES`].
fn samples_count(s: &str) -> Result<usize, String> {
    let n: usize = s.parse().map_err(|e| format!("{e}"))?;
    keyhole::bounds::count_in_range("--samples", n, (1, keyhole::bounds::MAX_SAMPLES)).map_err(|e| e.to_string())
}

/// The membrane laws as `--law` names them: [`LawKind`] under its ids.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LawArg {
    FungDemiray,
    MooneyRivlin,
    NeoHookean,
}

impl From<LawArg> for LawKind {
    fn from(a: LawArg) -> LawKind {
        match a {
            LawArg::FungDemiray => LawKind::FungDemiray,
            LawArg::MooneyRivlin => LawKind::MooneyRivlin,
            LawArg::NeoHookean => LawKind::NeoHookean,
        }
    }
}

/// The parser of a `--law` value: a [`LawArg`] name, read as its [`LawKind`].
fn law_kind() -> impl TypedValueParser<Value = LawKind> {
    clap::builder::EnumValueParser::<LawArg>::new().map(LawKind::from)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{CommandFactory, ValueEnum};

    #[test]
    fn law_names_are_the_library_ids() {
        for a in LawArg::value_variants() {
            let name = a.to_possible_value().expect("named").get_name().to_string();
            assert_eq!(name, LawKind::from(*a).id());
        }
    }

    #[test]
    fn command_line_is_consistent() {
        Cli::command().debug_assert();
    }
}
