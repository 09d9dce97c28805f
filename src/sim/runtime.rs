//! The physics thread of the interactive simulator.
//!
//! This module owns running the spleen scene ([`Simulation`]) for a front
//! end: [`Physics`] is the scene with everything the simulator adds around
//! it (two instruments — a probe and a grasper — driven to target poses,
//! grasping on jaw closure, live tissue edits, scripted motion, the capsule's
//! tension field, exercise metrics); [`Runtime`] runs a `Physics` on its own
//! `std::thread`, stepping at the fixed time step against the wall clock
//! (with a catch-up limit) whatever the frame rate, taking [`Command`]s over
//! a channel and handing out the latest [`Snapshot`] without ever waiting
//! for the UI: the physics publishes with `try_lock` into an
//! `Arc<Mutex<Arc<Snapshot>>>` slot and simply retries next step if the UI
//! happens to hold it (the UI holds it only to clone an `Arc`).
//!
//! Live edits of the capsule law take effect at the next step through
//! [`LiveLaw`], the law object the capsule elements hold: its parameters
//! are atomics the physics thread changes between steps. An interior edit
//! rebuilds the force fields on the same organ (about as long as one
//! `Simulation::new`, at most every [`REBUILD_INTERVAL`] in real time),
//! keeping positions, velocities, instruments, grasp and time. Engine
//! errors never panic: the step is undone, the physics pauses and the
//! snapshot carries the message.
//!
//! The tension ratio of a capsule triangle is its largest principal tension
//! (seed 000 eqs. (4.7)–(4.8): `t_α = ∂w/∂λ_α`, N per mm of reference
//! length) over the preset's damage tension
//! ([`crate::io::presets::damage_tension`]). The principal stretches come from
//! the triangle's metric: with reference and current edge Gram matrices
//! `G₀`, `G`, the eigenvalues of `G₀⁻¹G` are `λ1²`, `λ2²`.

use crate::engine::interior::Demiray3d;
use crate::engine::solver::{NewtonOptions, V3};
use crate::io::preset::Preset;
use crate::io::presets::{self, Parameter};
use crate::mechanics::material::{Law, LawKind, MaterialError, MembraneLaw};
use crate::sim::controls::Controls;
use crate::sim::instrument::{Grasper, Instrument, TipShape, TrocarPose};
use crate::sim::metrics::{Exercise, Report, Sample, Thresholds};
use crate::sim::spleen::{Attachment, ContactSampling, Organ, SceneError, Simulation, StepReport};
use glam::DVec3;
use std::sync::atomic::{AtomicU64, AtomicU8, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A membrane law whose kind and parameters can change between steps while
/// the capsule elements hold a shared reference to it. Only the physics
/// thread writes it, and never during a step, so a reader never sees a
/// half-changed law.
#[derive(Debug)]
pub struct LiveLaw {
    kind: AtomicU8,
    mu: AtomicU64,
    shape: AtomicU64,
}

fn kind_code(k: LawKind) -> u8 {
    match k {
        LawKind::FungDemiray => 0,
        LawKind::MooneyRivlin => 1,
        LawKind::NeoHookean => 2,
    }
}

impl LiveLaw {
    pub fn new(law: Law) -> Self {
        let l = Self { kind: AtomicU8::new(0), mu: AtomicU64::new(0), shape: AtomicU64::new(0) };
        l.set(law);
        l
    }

    /// Replaces the law (takes effect at the next evaluation).
    pub fn set(&self, law: Law) {
        let p = law.params();
        self.kind.store(kind_code(law.kind()), Ordering::Relaxed);
        self.mu.store(p[0].to_bits(), Ordering::Relaxed);
        self.shape.store(p.get(1).copied().unwrap_or(0.0).to_bits(), Ordering::Relaxed);
    }

    /// The current law.
    pub fn get(&self) -> Result<Law, MaterialError> {
        let mu = f64::from_bits(self.mu.load(Ordering::Relaxed));
        let shape = f64::from_bits(self.shape.load(Ordering::Relaxed));
        let kind = match self.kind.load(Ordering::Relaxed) {
            0 => LawKind::FungDemiray,
            1 => LawKind::MooneyRivlin,
            _ => LawKind::NeoHookean,
        };
        let params = [mu, shape];
        kind.build(&params[..kind.param_names().len()])
    }
}

impl MembraneLaw for LiveLaw {
    fn name(&self) -> &'static str {
        self.get().map(|l| l.name()).unwrap_or("live")
    }
    fn modulus(&self) -> f64 {
        f64::from_bits(self.mu.load(Ordering::Relaxed))
    }
    fn invariants(&self, i1: f64, i2: f64) -> Result<crate::mechanics::material::InvariantDerivatives, MaterialError> {
        self.get()?.invariants(i1, i2)
    }
}

/// The capsule as the renderer sees it: its vertices (a subset of the
/// organ's nodes, in render order) and triangles indexing them.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceMesh {
    /// Organ node of each render vertex.
    pub nodes: Vec<usize>,
    /// Triangles into the render vertices, wound counter-clockwise seen
    /// from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Rest positions of the render vertices (mm).
    pub rest: Vec<[f32; 3]>,
}

impl SurfaceMesh {
    fn new(organ: &Organ) -> Self {
        let mut nodes: Vec<usize> = organ.tets.boundary.iter().flatten().copied().collect();
        nodes.sort_unstable();
        nodes.dedup();
        let mut index = vec![u32::MAX; organ.tets.vertices.len()];
        for (i, &n) in nodes.iter().enumerate() {
            index[n] = i as u32;
        }
        let triangles = organ.tets.boundary.iter().map(|t| t.map(|n| index[n])).collect();
        let rest = nodes.iter().map(|&n| organ.tets.vertices[n].map(|v| v as f32)).collect();
        Self { nodes, triangles, rest }
    }

    /// Render-order positions of the nodes `x`.
    pub fn positions(&self, x: &[V3]) -> Vec<[f32; 3]> {
        self.nodes.iter().map(|&n| x[n].map(|v| v as f32)).collect()
    }
}

/// Principal stretches and tensions of the capsule triangles.
#[derive(Debug, Clone)]
pub struct TensionField {
    triangles: Vec<[usize; 3]>,
    /// `G₀⁻¹` of each triangle (symmetric: `[a, b, c]` = `[[a, b], [b, c]]`).
    inverse_metric: Vec<[f64; 3]>,
}

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn gram(x: &[V3], t: &[usize; 3]) -> [f64; 3] {
    let (e1, e2) = (sub(x[t[1]], x[t[0]]), sub(x[t[2]], x[t[0]]));
    [dot(e1, e1), dot(e1, e2), dot(e2, e2)]
}

impl TensionField {
    /// Triangles `triangles` on the stress-free positions `rest`. Degenerate
    /// triangles (the capsule elements reject them too) get no tension.
    pub fn new(rest: &[V3], triangles: &[[usize; 3]]) -> Self {
        let inverse_metric = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = gram(rest, t);
                let det = a * c - b * b;
                if det > 0.0 {
                    [c / det, -b / det, a / det]
                } else {
                    [0.0; 3]
                }
            })
            .collect();
        Self { triangles: triangles.to_vec(), inverse_metric }
    }

    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Principal stretches `(λ1 ≥ λ2)` of triangle `k` at positions `x`.
    pub fn stretches(&self, x: &[V3], k: usize) -> (f64, f64) {
        let [ia, ib, ic] = self.inverse_metric[k];
        let [a, b, c] = gram(x, &self.triangles[k]);
        // M = G₀⁻¹ G; its trace and determinant are C's invariants.
        let m = [[ia * a + ib * b, ia * b + ib * c], [ib * a + ic * b, ib * b + ic * c]];
        let i1 = m[0][0] + m[1][1];
        let i2 = (m[0][0] * m[1][1] - m[0][1] * m[1][0]).max(0.0);
        let disc = (0.25 * i1 * i1 - i2).max(0.0).sqrt();
        let (big, small) = (0.5 * i1 + disc, (0.5 * i1 - disc).max(0.0));
        (big.sqrt(), small.sqrt())
    }

    /// Largest principal tension of each triangle (N/mm of reference
    /// length), 0 for compressed or degenerate triangles and where the law
    /// cannot be evaluated (a collapsed triangle is not a tension).
    pub fn tensions<L: MembraneLaw + ?Sized>(&self, law: &L, x: &[V3]) -> Vec<f64> {
        let mut out = vec![];
        self.tensions_into(law, x, &mut out);
        out
    }

    /// [`TensionField::tensions`] into `out`, reusing its storage.
    pub fn tensions_into<L: MembraneLaw + ?Sized>(&self, law: &L, x: &[V3], out: &mut Vec<f64>) {
        out.clear();
        out.extend((0..self.len()).map(|k| {
            let (l1, l2) = self.stretches(x, k);
            law.tensions(l1, l2).map(|t| t.t1.max(t.t2).max(0.0)).unwrap_or(0.0)
        }));
    }
}

/// Interpolated instrument motion: keyframes of both target poses at times
/// (s) from the script's start; linear between keys (
/// [`TrocarPose::lerp`]), the last pose held after the end.
#[derive(Debug, Clone, PartialEq)]
pub struct Script {
    pub keys: Vec<(f64, [TrocarPose; 2])>,
}

impl Script {
    /// Checks that there is a key and times are finite and non-decreasing.
    pub fn validate(&self) -> Result<(), RuntimeError> {
        let bad = |why: &str| Err(RuntimeError::BadCommand(format!("script: {why}")));
        if self.keys.is_empty() {
            return bad("no keyframes");
        }
        if self.keys.iter().any(|(t, p)| !t.is_finite() || p.iter().any(|q| !q.tip().is_finite())) {
            return bad("a keyframe time or pose is not finite");
        }
        if self.keys.windows(2).any(|w| w[1].0 < w[0].0) {
            return bad("keyframe times decrease");
        }
        Ok(())
    }

    pub fn duration(&self) -> f64 {
        self.keys.last().map_or(0.0, |k| k.0)
    }

    /// The poses at time `t` since the start.
    pub fn poses_at(&self, t: f64) -> [TrocarPose; 2] {
        let k = self.keys.partition_point(|(tk, _)| *tk <= t);
        if k == 0 {
            return self.keys[0].1;
        }
        if k == self.keys.len() {
            return self.keys[k - 1].1;
        }
        let ((t0, a), (t1, b)) = (self.keys[k - 1], self.keys[k]);
        let s = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
        [a[0].lerp(&b[0], s), a[1].lerp(&b[1], s)]
    }

    /// The probe pressed straight along its own shaft by `depth` mm beyond
    /// `start` and back over `period` s (half in, half out), `cycles`
    /// times, the grasper held at its pose: the scripted exercise of
    /// `--frames N` runs and the tests.
    pub fn probe_press(start: [TrocarPose; 2], depth: f64, period: f64, cycles: usize) -> Self {
        let mut keys = vec![(0.0, start)];
        let mut deep = start;
        deep[0].insertion += depth;
        for c in 0..cycles {
            let t0 = c as f64 * period;
            keys.push((t0 + 0.5 * period, deep));
            keys.push((t0 + period, start));
        }
        Self { keys }
    }
}

/// Fastest an instrument tip moves (mm/s). Laparoscopic tip speeds in
/// skills assessment are tens of mm/s, with peaks of a few hundred; what the
/// limit removes is the front end's frame-sized jumps: at 7 frames/s a
/// held insertion key moves the target about 4 mm per frame, which in one
/// 2 ms physics step would be a 2 m/s stab and a force spike of several
/// newtons in the metrics.
pub const MAX_TIP_SPEED: f64 = 250.0;

/// `from` moved towards `to` so that its tip travels at most `step` mm
/// (the whole way when closer): the pose is interpolated along
/// [`TrocarPose::lerp`], so it stays on its port. The jaw follows at once
/// (closing the jaws is the trainee's action, not a motion through tissue).
pub fn follow(from: &TrocarPose, to: &TrocarPose, step: f64) -> TrocarPose {
    let gap = (to.tip() - from.tip()).length();
    let s = if gap <= step { 1.0 } else { step / gap };
    TrocarPose { jaw: to.jaw, ..from.lerp(to, s) }
}

/// Everything the scene is built from.
#[derive(Debug, Clone)]
pub struct SceneConfig {
    pub preset: Preset,
    /// Bundled spleen surface resolution and tetrahedral spacing (mm).
    pub surface_resolution: usize,
    pub spacing: f64,
    pub attachment: Attachment,
    /// Rest the organ against the abdominal surroundings (rapier colliders).
    pub cavity: bool,
    /// Physics time step (s).
    pub dt: f64,
    /// Mass-proportional damping (1/s).
    pub damping: f64,
    /// Accuracy and effort limit of each step's Newton solve.
    pub newton: NewtonOptions,
    /// Tip of instrument 0, the probe (default: a 10 mm ball, as in the
    /// engine's tests). Contact acts on the capsule's nodes and on points
    /// inside its triangles ([`crate::sim::instrument::SurfacePoint`]), so the
    /// ball holds on the 8 mm lattice past the seed's 16 mm depth; a tip much
    /// smaller than the triangles could still slip between those points.
    pub probe: TipShape,
    /// Contact shape of instrument 1, the grasper's closed jaws (5 mm: it
    /// grasps rather than pushes, see [`SceneConfig::probe`] on size).
    pub grasper_shape: TipShape,
    /// Where the instruments touch the capsule: points inside the lattice's
    /// triangles too by default, so that the probe holds at any depth a
    /// trainee presses to (see [`ContactSampling`]).
    pub contact_sampling: ContactSampling,
    /// Grasper jaw length, reach and holding limit (its pose is ignored).
    pub grasper: Grasper,
    /// Initial instrument poses (None: [`Controls::around`] the organ's top).
    pub poses: Option<[TrocarPose; 2]>,
    pub thresholds: Thresholds,
    /// Damage tension override (N/mm); None: from the preset.
    pub damage_tension: Option<f64>,
    /// How the thread paces its steps.
    pub pacing: Pacing,
    /// Most steps taken at once to catch up with the wall clock; when the
    /// engine is further behind, the excess is dropped (the simulation runs
    /// slower than real time rather than spiralling) and the snapshot says so.
    pub max_catch_up: usize,
}

/// How [`Runtime`] paces the physics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pacing {
    /// One step per `dt` of wall-clock time.
    RealTime,
    /// Steps only on [`Command::Step`] (deterministic; tests, scripted runs).
    Manual,
}

impl Default for SceneConfig {
    fn default() -> Self {
        Self {
            preset: presets::default_preset(),
            surface_resolution: 4,
            spacing: 8.0,
            attachment: Attachment::default(),
            cavity: true,
            dt: 0.002,
            damping: 50.0,
            newton: NewtonOptions { force_tol: 1e-6, max_iterations: 30 },
            probe: TipShape::BallProbe { radius: 10.0 },
            grasper_shape: TipShape::BallProbe { radius: 5.0 },
            contact_sampling: ContactSampling::Triangles,
            // Reach 5 mm (the engine's grasp test uses the same): with the
            // default 3 mm, jaws closed between the 8 mm-spaced capsule
            // nodes often catch none.
            grasper: Grasper { reach: 5.0, ..Grasper::laparoscopic(TrocarPose::above(DVec3::ZERO, 0.0)) },
            poses: None,
            thresholds: Thresholds::default(),
            damage_tension: None,
            pacing: Pacing::RealTime,
            max_catch_up: 8,
        }
    }
}

/// Why the runtime could not do what was asked.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    #[error("building the scene: {0}")]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Presets(#[from] presets::PresetsError),
    #[error(transparent)]
    Preset(#[from] crate::io::preset::PresetError),
    #[error(transparent)]
    Metrics(#[from] crate::sim::metrics::MetricsError),
    #[error("{0}")]
    BadCommand(String),
    /// A step failed in the engine (it was undone; the physics pauses).
    #[error("{0}")]
    Engine(String),
    #[error("the physics thread has stopped")]
    Stopped,
    #[error("the physics thread panicked: {0}")]
    Panicked(String),
}

/// What one instrument is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InstrumentState {
    pub pose: TrocarPose,
    /// Force on the tip (N): tissue contact plus, for the grasper, the pull
    /// of the held tissue.
    pub force: DVec3,
    /// Torque about the tip (N·mm) of the contact forces.
    pub torque: DVec3,
    /// Capsule nodes touching it.
    pub contacts: usize,
    /// Capsule surface points held in the jaws (grasper only).
    pub held: usize,
}

/// The state the UI draws, published after every step.
#[derive(Debug, Clone)]
pub struct Snapshot {
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Capsule vertex positions in [`SurfaceMesh`] order (mm).
    pub positions: Vec<[f32; 3]>,
    /// Tension ratio of each capsule triangle (1 = damage tension).
    pub tension_ratio: Vec<f32>,
    pub max_tension_ratio: f64,
    pub damage_tension: f64,
    /// Probe (0) and grasper (1).
    pub instruments: [InstrumentState; 2],
    pub last_report: Option<StepReport>,
    /// Simulated over wall-clock time over the last half second.
    pub real_time_factor: f64,
    /// The engine cannot keep up with real time.
    pub behind_real_time: bool,
    /// Wall-clock time of the last step (ms).
    pub step_ms: f64,
    pub paused: bool,
    /// A script is driving the instruments.
    pub scripted: bool,
    /// The last engine or command error, if any.
    pub error: Option<String>,
    pub preset: Preset,
    pub metrics: Report,
}

/// What the UI can ask of the physics.
#[derive(Debug, Clone)]
pub enum Command {
    /// Target pose of instrument `index` (0 probe, 1 grasper); jaw included.
    SetPose {
        index: usize,
        pose: TrocarPose,
    },
    SetPoses([TrocarPose; 2]),
    /// Jaw opening of instrument `index` (rad; at or below the grasper's
    /// `closed_below` the jaws are closed and take hold).
    SetJaw {
        index: usize,
        jaw: f64,
    },
    /// Live edit of one tissue parameter.
    SetParameter {
        parameter: Parameter,
        value: f64,
    },
    /// Switch to another preset (tissue changes in place, the scene stays).
    SetPreset(Box<Preset>),
    /// Damage tension (N/mm) the tension ratio is relative to, kept through
    /// preset edits until [`Command::UsePresetDamageTension`], and written
    /// into the preset (`capsule.damage_tension_N_per_mm`), so that saving
    /// it keeps it.
    SetDamageTension(f64),
    /// Back to the preset's damage tension ([`presets::damage_tension`]: the
    /// value it was loaded with, else derived from its law, following its
    /// edits).
    UsePresetDamageTension,
    SetThresholds(Thresholds),
    /// Back to the rest state with the initial poses; a new exercise.
    Reset,
    Pause(bool),
    /// Run `n` steps now (any pacing, also when paused).
    Step(usize),
    /// Drive the instruments by a script from now on.
    Script(Script),
    StopScript,
    /// Start a new exercise (metrics cleared).
    RestartExercise,
    /// The exercise's ideal tip path for instrument `index` (mm), which the
    /// economy of motion is measured against (see [`crate::sim::metrics`]).
    SetIdealPath {
        index: usize,
        mm: f64,
    },
    /// A copy of the exercise so far (metrics and probe trace).
    Exercise(mpsc::Sender<Exercise>),
    Shutdown,
}

/// What the front end needs to know about the scene once: where things are
/// and what the instruments look like.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneInfo {
    /// The highest point of the organ at rest (mm).
    pub organ_top: DVec3,
    /// Instrument poses at the start (and after a reset).
    pub initial_poses: [TrocarPose; 2],
    pub probe: TipShape,
    pub grasper_shape: TipShape,
    pub grasper: Grasper,
    /// Radius of the hilum attachment holding the organ (mm): the support
    /// radius of an exported probe recording.
    pub attachment_radius: f64,
    pub dt: f64,
    pub nodes: usize,
    pub tetrahedra: usize,
}

impl SceneInfo {
    /// Controls whose handles start at the scene's initial poses, the
    /// laparoscope as in [`Controls::around`] the organ's top.
    pub fn controls(&self) -> Controls {
        let mut c = Controls::around(self.organ_top, DEFAULT_STANDOFF);
        for (h, pose) in c.handles.iter_mut().zip(self.initial_poses) {
            *h = crate::sim::controls::Handle::from_pose(&pose, h.limits);
        }
        c.jaw_target = [self.initial_poses[0].jaw, self.initial_poses[1].jaw];
        c
    }

    /// Writes the probe's force–depth trace of `exercise` as a recording
    /// (probe radius: the probe tip's; support radius: the attachment's).
    pub fn write_probe_recording(
        &self,
        exercise: &Exercise,
        path: &std::path::Path,
        overwrite: bool,
    ) -> Result<(), RuntimeError> {
        let radius = self.probe.size();
        // The recording format needs probe < clamp radius.
        let support = self.attachment_radius.max(2.0 * radius);
        Ok(exercise.probe_trace().write_recording(path, radius, support, overwrite)?)
    }
}

/// Least wall-clock time between two rebuilds of the force fields for
/// interior edits in real time (each costs about one scene construction).
pub const REBUILD_INTERVAL: Duration = Duration::from_millis(250);

/// How far short of the organ's top the default instrument tips start (mm).
pub const DEFAULT_STANDOFF: f64 = 15.0;

/// The scene and everything the simulator adds to it, stepped by whoever
/// owns it (the [`Runtime`] thread, or a test calling [`Physics::step`]).
pub struct Physics<'l> {
    law: &'l LiveLaw,
    sim: Simulation<'l>,
    template: Organ,
    config: SceneConfig,
    preset: Preset,
    surface: SurfaceMesh,
    tension: TensionField,
    damage_tension: f64,
    initial: [TrocarPose; 2],
    /// Where the trainee (or the script) wants the instruments.
    targets: [TrocarPose; 2],
    /// Where the instruments are: the targets followed at no more than
    /// [`MAX_TIP_SPEED`] (see [`follow`]).
    driven: [TrocarPose; 2],
    script: Option<(f64, Script)>,
    exercise: Exercise,
    /// Simulated time before the last rebuild of the simulation.
    time_offset: f64,
    steps: u64,
    /// Jaws were open at the last step (closing them grasps).
    jaw_open: bool,
    /// Capsule surface points held in the grasper's jaws.
    held: usize,
    /// The interior law in force, and whether the fields must be rebuilt
    /// for it before the next step.
    interior: Demiray3d,
    interior_dirty: bool,
    last_rebuild: Option<Instant>,
    /// The damage tension must be re-solved for a new capsule law.
    damage_dirty: bool,
    /// Damage tension per unit μ for a law kind and shape parameter.
    damage_per_mu: Option<((LawKind, Option<u64>), f64)>,
    /// The damage tension the current preset named when it was loaded
    /// (None: derived), restored by [`Command::UsePresetDamageTension`].
    preset_damage: Option<f64>,
    last_report: Option<StepReport>,
    last_tensions: Vec<f64>,
    /// Positions and velocities before the current step, to undo a failed one.
    undo_x: Vec<V3>,
    undo_v: Vec<V3>,
    error: Option<String>,
    step_ms: f64,
}

fn copy_organ(o: &Organ) -> Organ {
    Organ {
        tets: o.tets.clone(),
        mass: o.mass.clone(),
        attached: o.attached.clone(),
        surface_nodes: o.surface_nodes.clone(),
        contact_sampling: o.contact_sampling,
    }
}

/// The default instrument poses: [`Controls::around`] the organ's top.
pub fn default_poses(organ: &Organ) -> [TrocarPose; 2] {
    let c = Controls::around(top_of(organ), DEFAULT_STANDOFF);
    [c.handles[0].pose(), c.handles[1].pose()]
}

/// The highest capsule node's rest position.
pub fn top_of(organ: &Organ) -> DVec3 {
    let top = organ.top_node_near(0.0, 0.0, f64::INFINITY).unwrap_or(0);
    DVec3::from_array(organ.tets.vertices[top])
}

impl<'l> Physics<'l> {
    /// The laws the scene needs, to be kept alive beside it.
    pub fn law_for(config: &SceneConfig) -> Result<LiveLaw, RuntimeError> {
        let law = config.preset.law().map_err(|e| RuntimeError::BadCommand(format!("preset law: {e}")))?;
        Ok(LiveLaw::new(law))
    }

    /// Builds the scene (tetrahedralises the bundled spleen) with capsule
    /// law `law` (from [`Physics::law_for`]).
    pub fn new(law: &'l LiveLaw, config: SceneConfig) -> Result<Self, RuntimeError> {
        config.preset.validate(std::path::Path::new("<scene preset>"))?;
        if !(config.dt > 0.0 && config.dt.is_finite() && config.damping >= 0.0 && config.damping.is_finite()) {
            return Err(RuntimeError::BadCommand(format!(
                "time step {} s and damping {} /s must be positive and finite",
                config.dt, config.damping
            )));
        }
        let organ = Organ::bundled_spleen(config.surface_resolution, config.spacing, config.attachment)?
            .with_contact_sampling(config.contact_sampling);
        let template = copy_organ(&organ);
        let initial = config.poses.unwrap_or_else(|| default_poses(&organ));
        let interior = config.preset.interior().map_err(|e| RuntimeError::BadCommand(e.to_string()))?;
        let damage_tension = match config.damage_tension {
            Some(t) => positive_tension(t)?,
            None => presets::damage_tension(&config.preset)?,
        };
        let surface = SurfaceMesh::new(&organ);
        let tension = TensionField::new(&organ.tets.vertices, &organ.tets.boundary);
        let sim = Self::simulation(law, organ, interior, &config, initial)?;
        let exercise = new_exercise(config.thresholds)?;
        let config_closed_below = config.grasper.closed_below;
        // The derived damage tension is proportional to μ; see `damage_tension_of`.
        let damage_per_mu = match (config.damage_tension, config.preset.capsule.damage_tension) {
            (None, None) => Some((
                (config.preset.capsule.law, presets::value(&config.preset, Parameter::CapsuleShape).map(f64::to_bits)),
                damage_tension / config.preset.capsule.mu,
            )),
            _ => None,
        };
        let preset_damage = config.preset.capsule.damage_tension;
        let mut preset = config.preset.clone();
        if config.damage_tension.is_some() {
            preset.capsule.damage_tension = config.damage_tension;
        }
        Ok(Self {
            law,
            sim,
            template,
            preset,
            preset_damage,
            config,
            surface,
            tension,
            damage_tension,
            initial,
            targets: initial,
            driven: initial,
            script: None,
            exercise,
            time_offset: 0.0,
            steps: 0,
            jaw_open: initial[1].jaw > config_closed_below,
            held: 0,
            interior,
            interior_dirty: false,
            last_rebuild: None,
            damage_dirty: false,
            damage_per_mu,
            last_report: None,
            last_tensions: vec![],
            undo_x: vec![],
            undo_v: vec![],
            error: None,
            step_ms: 0.0,
        })
    }

    fn simulation(
        law: &'l LiveLaw,
        organ: Organ,
        interior: Demiray3d,
        config: &SceneConfig,
        poses: [TrocarPose; 2],
    ) -> Result<Simulation<'l>, RuntimeError> {
        let instruments = vec![
            Instrument { shape: config.probe, pose: poses[0] },
            Instrument { shape: config.grasper_shape, pose: poses[1] },
        ];
        let mut sim = Simulation::new(organ, law, interior, config.attachment, instruments, config.cavity)?;
        sim.dt = config.dt;
        sim.damping = config.damping;
        sim.newton = config.newton;
        Ok(sim)
    }

    pub fn surface(&self) -> &SurfaceMesh {
        &self.surface
    }

    pub fn info(&self) -> SceneInfo {
        let organ = &self.template;
        SceneInfo {
            organ_top: top_of(organ),
            initial_poses: self.initial,
            probe: self.config.probe,
            grasper_shape: self.config.grasper_shape,
            grasper: self.config.grasper,
            attachment_radius: self.config.attachment.radius,
            dt: self.config.dt,
            nodes: organ.tets.vertices.len(),
            tetrahedra: organ.tets.tets.len(),
        }
    }

    pub fn simulation_ref(&self) -> &Simulation<'l> {
        &self.sim
    }

    pub fn time(&self) -> f64 {
        self.time_offset + self.sim.time()
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn preset(&self) -> &Preset {
        &self.preset
    }

    pub fn exercise(&self) -> &Exercise {
        &self.exercise
    }

    pub fn damage_tension(&self) -> f64 {
        self.damage_tension
    }

    /// Applies one command: `Step(n)` steps here, `Exercise` replies with a
    /// copy; `Pause` and `Shutdown` are the [`Runtime`] loop's and do
    /// nothing here. Bad commands leave the state as it was and are
    /// reported.
    pub fn apply(&mut self, command: Command) -> Result<(), RuntimeError> {
        match command {
            Command::SetPose { index, pose } => {
                let slot = self
                    .targets
                    .get_mut(index)
                    .ok_or_else(|| RuntimeError::BadCommand(format!("no instrument {index} (0 probe, 1 grasper)")))?;
                check_pose(&pose)?;
                *slot = pose;
            }
            Command::SetJaw { index, jaw } => {
                let slot = self
                    .targets
                    .get_mut(index)
                    .ok_or_else(|| RuntimeError::BadCommand(format!("no instrument {index} (0 probe, 1 grasper)")))?;
                if !jaw.is_finite() || jaw < 0.0 {
                    return Err(RuntimeError::BadCommand(format!("jaw opening must be finite and ≥ 0, got {jaw} rad")));
                }
                slot.jaw = jaw;
            }
            Command::SetPoses(poses) => {
                poses.iter().try_for_each(check_pose)?;
                self.targets = poses;
            }
            Command::SetParameter { parameter, value } => {
                let p = presets::with_parameter(&self.preset, parameter, value)?;
                self.set_preset(p)?;
            }
            Command::SetPreset(p) => {
                p.validate(std::path::Path::new("<preset>"))?;
                self.preset_damage = p.capsule.damage_tension;
                self.set_preset(*p)?;
            }
            Command::SetDamageTension(t) => {
                self.damage_tension = positive_tension(t)?;
                self.config.damage_tension = Some(t);
                // Saved with the preset ("save as" writes what is in force).
                self.preset.capsule.damage_tension = Some(t);
            }
            Command::UsePresetDamageTension => {
                self.config.damage_tension = None;
                self.preset.capsule.damage_tension = self.preset_damage;
                let p = self.preset.clone();
                self.damage_tension = self.damage_tension_of(&p)?;
            }
            Command::SetThresholds(t) => {
                let fresh = new_exercise(t)?;
                self.config.thresholds = t;
                self.exercise = fresh;
            }
            Command::Reset => self.reset()?,
            Command::Step(n) => {
                for _ in 0..n {
                    self.step()?;
                }
            }
            Command::Script(s) => {
                s.validate()?;
                self.script = Some((self.time(), s));
            }
            Command::StopScript => self.script = None,
            Command::RestartExercise => self.exercise = new_exercise(self.config.thresholds)?,
            Command::SetIdealPath { index, mm } => self.exercise.set_ideal_path(index, mm)?,
            Command::Exercise(reply) => {
                let _ = reply.send(self.exercise.clone());
            }
            Command::Pause(_) | Command::Shutdown => {}
        }
        Ok(())
    }

    /// The tissue of `p` from now on: the capsule law changes in place at
    /// once. A different interior rebuilds the force fields (state kept)
    /// and a new law shape re-solves the damage tension, both before the
    /// next step, so a burst of edits (a dragged slider) costs one of each;
    /// in real time a rebuild happens at most every [`REBUILD_INTERVAL`].
    fn set_preset(&mut self, p: Preset) -> Result<(), RuntimeError> {
        let law = p.law().map_err(|e| RuntimeError::BadCommand(e.to_string()))?;
        let interior = p.interior().map_err(|e| RuntimeError::BadCommand(e.to_string()))?;
        if interior != self.interior {
            self.interior = interior;
            self.interior_dirty = true;
        }
        self.law.set(law);
        self.damage_dirty = self.config.damage_tension.is_none();
        self.preset = p;
        if let Some(t) = self.config.damage_tension {
            // An explicit damage tension outlives preset changes (and is saved with them).
            self.preset.capsule.damage_tension = Some(t);
        }
        Ok(())
    }

    /// Pending rebuild and damage tension, before a step.
    fn settle_edits(&mut self) -> Result<(), RuntimeError> {
        if self.damage_dirty {
            self.damage_dirty = false;
            let p = self.preset.clone();
            self.damage_tension = self.damage_tension_of(&p)?;
        }
        let due =
            self.config.pacing == Pacing::Manual || self.last_rebuild.is_none_or(|t| t.elapsed() >= REBUILD_INTERVAL);
        if self.interior_dirty && due {
            self.rebuild(self.interior, false)?;
            self.interior_dirty = false;
            self.last_rebuild = Some(Instant::now());
        }
        Ok(())
    }

    /// [`presets::damage_tension`], which is proportional to μ (the energy
    /// is): solved once per law shape and scaled, so that dragging μ costs
    /// nothing.
    fn damage_tension_of(&mut self, p: &Preset) -> Result<f64, RuntimeError> {
        if let Some(t) = p.capsule.damage_tension {
            return Ok(t);
        }
        let key = (p.capsule.law, presets::value(p, Parameter::CapsuleShape).map(f64::to_bits));
        if let Some((k, per_mu)) = self.damage_per_mu {
            if k == key {
                return Ok(per_mu * p.capsule.mu);
            }
        }
        let t = presets::derived_damage_tension(p)?;
        self.damage_per_mu = Some((key, t / p.capsule.mu));
        Ok(t)
    }

    /// A fresh simulation on the same organ with `interior`; with `rest`
    /// it starts from rest, else it continues from the current state
    /// (positions, velocities, time, the grasp re-taken where the jaws are).
    fn rebuild(&mut self, interior: Demiray3d, rest: bool) -> Result<(), RuntimeError> {
        let poses = if rest { self.initial } else { self.driven };
        let mut fresh = Self::simulation(self.law, copy_organ(&self.template), interior, &self.config, poses)?;
        fresh.gravity = self.sim.gravity;
        if !rest {
            fresh.x.clone_from(&self.sim.x);
            fresh.v.clone_from(&self.sim.v);
            self.time_offset += self.sim.time();
        }
        self.sim = fresh;
        if rest {
            self.held = 0;
        } else if self.held > 0 {
            self.held = self.sim.grasp(&self.grasper(self.driven[1]));
        }
        Ok(())
    }

    fn grasper(&self, pose: TrocarPose) -> Grasper {
        Grasper { pose, ..self.config.grasper }
    }

    /// Back to rest, initial poses, a new exercise.
    pub fn reset(&mut self) -> Result<(), RuntimeError> {
        self.rebuild(self.interior, true)?;
        self.interior_dirty = false;
        self.time_offset = 0.0;
        self.steps = 0;
        self.targets = self.initial;
        self.driven = self.initial;
        self.script = None;
        self.jaw_open = self.initial[1].jaw > self.config.grasper.closed_below;
        self.last_report = None;
        self.last_tensions.clear();
        self.error = None;
        self.exercise = new_exercise(self.config.thresholds)?;
        Ok(())
    }

    /// Closing jaws take hold, opening jaws let go, held tissue follows.
    fn drive_grasp(&mut self) {
        let pose = self.driven[1];
        let closed = pose.jaw <= self.config.grasper.closed_below;
        if self.jaw_open && closed {
            self.held = self.sim.grasp(&self.grasper(pose));
        } else if !closed && self.held > 0 {
            self.sim.release();
            self.held = 0;
        }
        if self.held > 0 {
            self.sim.move_grasp(pose);
        }
        self.jaw_open = !closed;
    }

    /// Advances one time step. On an engine error the step is undone (the
    /// state is as before it) and the error is kept for the snapshot.
    pub fn step(&mut self) -> Result<&StepReport, RuntimeError> {
        let started = Instant::now();
        if let Err(e) = self.settle_edits() {
            self.error = Some(e.to_string());
        }
        if let Some((t0, script)) = &self.script {
            let t = self.time() + self.sim.dt - t0;
            self.targets = script.poses_at(t);
            if t >= script.duration() {
                // Done: the instruments stay at the last keyframe.
                self.script = None;
            }
        }
        for i in 0..2 {
            self.driven[i] = follow(&self.driven[i], &self.targets[i], MAX_TIP_SPEED * self.sim.dt);
            self.sim.set_instrument_pose(i, self.driven[i]);
        }
        self.drive_grasp();
        // Undo copies in buffers kept between steps (a step that fails
        // after a successful sub-step has moved the nodes).
        self.undo_x.clone_from(&self.sim.x);
        self.undo_v.clone_from(&self.sim.v);
        let had_report = self.last_report.is_some();
        let mut report = self.last_report.take().unwrap_or_default();
        match self.sim.step_into(&mut report) {
            Ok(()) => {}
            Err(e) => {
                // The last good report stays (step_into left it untouched).
                self.last_report = had_report.then_some(report);
                self.sim.x.clone_from(&self.undo_x);
                self.sim.v.clone_from(&self.undo_v);
                let msg = format!("step {} at t = {:.3} s failed and was undone: {e}", self.steps + 1, self.time());
                self.error = Some(msg.clone());
                return Err(RuntimeError::Engine(msg));
            }
        };
        if report.slipped {
            self.held = 0;
        }
        self.tension.tensions_into(self.law, &self.sim.x, &mut self.last_tensions);
        let max_ratio = self.last_tensions.iter().fold(0.0, |a: f64, &t| a.max(t)) / self.damage_tension;
        let time = self.time();
        let tips = [self.driven[0].tip(), self.driven[1].tip()];
        let forces = [report.reactions[0].force, report.reactions[1].force + report.grasp_force];
        let recorded = self
            .exercise
            .record(Sample { time, tips: &tips, forces: &forces, max_tension_ratio: max_ratio })
            .and_then(|_| {
                self.exercise.record_probe(
                    time,
                    &self.driven[0],
                    report.reactions[0].force,
                    report.reactions[0].contacts > 0,
                )
            });
        if let Err(e) = recorded {
            self.error = Some(format!("metrics at t = {time:.3} s: {e}"));
        }
        self.steps += 1;
        self.step_ms = started.elapsed().as_secs_f64() * 1e3;
        Ok(self.last_report.insert(report))
    }

    /// The state for the UI (`real_time_factor`, `behind` and `paused` are
    /// the runtime's to say; a caller stepping by hand passes its own).
    pub fn snapshot(&self, real_time_factor: f64, behind_real_time: bool, paused: bool) -> Snapshot {
        let inv = 1.0 / self.damage_tension;
        let tension_ratio: Vec<f32> = if self.last_tensions.is_empty() {
            vec![0.0; self.tension.len()]
        } else {
            self.last_tensions.iter().map(|t| (t * inv) as f32).collect()
        };
        let max_tension_ratio = self.last_tensions.iter().fold(0.0, |a: f64, &t| a.max(t)) * inv;
        let state = |i: usize| {
            let r = self.last_report.as_ref().map(|r| (r.reactions[i], r.grasp_force));
            let (force, torque, contacts) = match r {
                Some((re, g)) => (re.force + if i == 1 { g } else { DVec3::ZERO }, re.torque, re.contacts),
                None => (DVec3::ZERO, DVec3::ZERO, 0),
            };
            InstrumentState { pose: self.driven[i], force, torque, contacts, held: if i == 1 { self.held } else { 0 } }
        };
        Snapshot {
            step: self.steps,
            time: self.time(),
            positions: self.surface.positions(&self.sim.x),
            tension_ratio,
            max_tension_ratio,
            damage_tension: self.damage_tension,
            instruments: [state(0), state(1)],
            last_report: self.last_report.clone(),
            real_time_factor,
            behind_real_time,
            step_ms: self.step_ms,
            paused,
            scripted: self.script.is_some(),
            error: self.error.clone(),
            preset: self.preset.clone(),
            metrics: self.exercise.report(),
        }
    }
}

/// The exercise of the two instruments.
fn new_exercise(thresholds: Thresholds) -> Result<Exercise, crate::sim::metrics::MetricsError> {
    Exercise::new(&["probe", "grasper"], thresholds)
}

fn check_pose(p: &TrocarPose) -> Result<(), RuntimeError> {
    let ok = p.pivot.is_finite()
        && p.insertion.is_finite()
        && p.roll.is_finite()
        && p.jaw.is_finite()
        && (p.direction.length() - 1.0).abs() < 1e-6;
    if ok {
        Ok(())
    } else {
        Err(RuntimeError::BadCommand(format!("instrument pose must be finite with a unit direction, got {p:?}")))
    }
}

fn positive_tension(t: f64) -> Result<f64, RuntimeError> {
    if t > 0.0 && t.is_finite() {
        Ok(t)
    } else {
        Err(RuntimeError::BadCommand(format!("damage tension must be positive and finite, got {t} N/mm")))
    }
}

/// The latest snapshot, shared between the physics (writer, `try_lock`
/// only) and the UI (reader, holds the lock only to clone the `Arc`).
type Slot = Arc<Mutex<Arc<Snapshot>>>;

/// Real-time factor over a sliding window of wall-clock time.
struct RateMeter {
    window: std::collections::VecDeque<(Instant, f64)>,
    span: Duration,
}

impl RateMeter {
    fn new() -> Self {
        Self { window: Default::default(), span: Duration::from_millis(500) }
    }
    fn clear(&mut self) {
        self.window.clear();
    }
    fn push(&mut self, now: Instant, sim_time: f64) {
        self.window.push_back((now, sim_time));
        while self.window.len() > 2 && now.duration_since(self.window[1].0) > self.span {
            self.window.pop_front();
        }
    }
    /// `(factor, whether the window is long enough to judge)`.
    fn factor(&self) -> (f64, bool) {
        match (self.window.front(), self.window.back()) {
            (Some(a), Some(b)) if b.0 > a.0 => {
                let wall = b.0.duration_since(a.0).as_secs_f64();
                ((b.1 - a.1) / wall, wall >= 0.2)
            }
            _ => (0.0, false),
        }
    }
}

/// The physics thread: a [`Physics`] stepped on its own thread.
pub struct Runtime {
    commands: mpsc::Sender<Command>,
    slot: Slot,
    surface: Arc<SurfaceMesh>,
    info: SceneInfo,
    thread: Option<std::thread::JoinHandle<Exercise>>,
}

impl Runtime {
    /// Builds the scene on a new thread and starts stepping it (paced by
    /// `config.pacing`). Returns once the scene is built, or with the
    /// error that stopped it being built.
    pub fn start(config: SceneConfig) -> Result<Self, RuntimeError> {
        let (tx, rx) = mpsc::channel::<Command>();
        let (ready_tx, ready_rx) = mpsc::channel::<Result<(Slot, SurfaceMesh, SceneInfo), RuntimeError>>();
        let thread = std::thread::Builder::new()
            .name("keyhole-physics".into())
            .spawn(move || {
                let law = match Physics::law_for(&config) {
                    Ok(l) => l,
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return Exercise::new(&[], Thresholds::default()).expect("default thresholds are valid");
                    }
                };
                let pacing = (config.pacing, config.max_catch_up.max(1));
                let physics = match Physics::new(&law, config) {
                    Ok(p) => p,
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return Exercise::new(&[], Thresholds::default()).expect("default thresholds are valid");
                    }
                };
                let slot: Slot = Arc::new(Mutex::new(Arc::new(physics.snapshot(0.0, false, false))));
                let _ = ready_tx.send(Ok((slot.clone(), physics.surface().clone(), physics.info())));
                run_loop(physics, rx, slot, pacing)
            })
            .map_err(|e| RuntimeError::BadCommand(format!("cannot start the physics thread: {e}")))?;
        match ready_rx.recv() {
            Ok(Ok((slot, surface, info))) => {
                Ok(Self { commands: tx, slot, surface: Arc::new(surface), info, thread: Some(thread) })
            }
            Ok(Err(e)) => {
                let _ = thread.join();
                Err(e)
            }
            Err(_) => Err(match thread.join() {
                Err(p) => RuntimeError::Panicked(panic_message(&p)),
                Ok(_) => RuntimeError::Stopped,
            }),
        }
    }

    /// Sends a command; it takes effect before the next step.
    pub fn send(&self, command: Command) -> Result<(), RuntimeError> {
        self.commands.send(command).map_err(|_| RuntimeError::Stopped)
    }

    /// The latest published state.
    pub fn snapshot(&self) -> Arc<Snapshot> {
        self.slot.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// The capsule's render mesh (fixed for the scene's life).
    pub fn surface(&self) -> Arc<SurfaceMesh> {
        self.surface.clone()
    }

    /// What the scene is made of (fixed for its life).
    pub fn info(&self) -> &SceneInfo {
        &self.info
    }

    /// A copy of the exercise so far (waits for the physics to answer,
    /// at most `timeout`).
    pub fn exercise(&self, timeout: Duration) -> Result<Exercise, RuntimeError> {
        let (tx, rx) = mpsc::channel();
        self.send(Command::Exercise(tx))?;
        rx.recv_timeout(timeout).map_err(|_| RuntimeError::Stopped)
    }

    /// Stops the thread and joins it; returns the exercise as it ended.
    pub fn shutdown(mut self) -> Result<Exercise, RuntimeError> {
        self.stop()
    }

    fn stop(&mut self) -> Result<Exercise, RuntimeError> {
        let _ = self.commands.send(Command::Shutdown);
        match self.thread.take() {
            Some(t) => t.join().map_err(|p| RuntimeError::Panicked(panic_message(&p))),
            None => Err(RuntimeError::Stopped),
        }
    }
}

impl Drop for Runtime {
    fn drop(&mut self) {
        if self.thread.is_some() {
            let _ = self.stop();
        }
    }
}

fn panic_message(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// The next command if one is waiting; a vanished sender reads as Shutdown.
fn receive(rx: &mpsc::Receiver<Command>) -> Option<Command> {
    match rx.try_recv() {
        Ok(c) => Some(c),
        Err(mpsc::TryRecvError::Empty) => None,
        Err(mpsc::TryRecvError::Disconnected) => Some(Command::Shutdown),
    }
}

/// The thread's loop: commands, then as many steps as the wall clock owes
/// (at most the catch-up limit), publish, sleep until the next step is due.
fn run_loop(
    mut physics: Physics,
    rx: mpsc::Receiver<Command>,
    slot: Slot,
    (pacing, catch_up): (Pacing, usize),
) -> Exercise {
    let dt = physics.sim.dt;
    let mut paused = false;
    let mut owed = 0.0f64;
    let mut last = Instant::now();
    let mut meter = RateMeter::new();
    let mut dropped_at: Option<Instant> = None;
    let mut pending: Option<Arc<Snapshot>> = None;
    let publish = |snap: Arc<Snapshot>, pending: &mut Option<Arc<Snapshot>>| match slot.try_lock() {
        Ok(mut g) => {
            *g = snap;
            *pending = None;
        }
        Err(_) => *pending = Some(snap),
    };
    loop {
        let idle = paused || pacing == Pacing::Manual;
        // Commands: block briefly when there is nothing to step.
        let wait = if idle { Duration::from_millis(20) } else { Duration::from_secs_f64(((1.0 - owed) * dt).max(0.0)) };
        let mut next = if pending.is_none() && !wait.is_zero() {
            match rx.recv_timeout(wait) {
                Ok(c) => Some(c),
                Err(mpsc::RecvTimeoutError::Timeout) => None,
                // The UI is gone without saying goodbye.
                Err(mpsc::RecvTimeoutError::Disconnected) => return physics.exercise.clone(),
            }
        } else {
            receive(&rx)
        };
        let mut changed = false;
        while let Some(cmd) = next {
            changed = true;
            match cmd {
                Command::Shutdown => return physics.exercise.clone(),
                Command::Pause(p) => {
                    paused = p;
                    if !p {
                        physics.error = None;
                    }
                    meter.clear();
                    owed = 0.0;
                    last = Instant::now();
                }
                cmd => {
                    if let Err(e) = physics.apply(cmd) {
                        paused |= matches!(e, RuntimeError::Engine(_));
                        physics.error = Some(e.to_string());
                    }
                }
            }
            next = receive(&rx);
        }
        let now = Instant::now();
        if !idle {
            owed += now.duration_since(last).as_secs_f64() / dt;
            if owed > catch_up as f64 {
                owed = catch_up as f64;
                dropped_at = Some(now);
            }
            while owed >= 1.0 {
                owed -= 1.0;
                if physics.step().is_err() {
                    paused = true;
                    owed = 0.0;
                    break;
                }
                meter.push(Instant::now(), physics.time());
                changed = true;
            }
        }
        last = now;
        if changed || pending.is_some() {
            let (rtf, judged) = if idle { (0.0, false) } else { meter.factor() };
            let recently_dropped = dropped_at.is_some_and(|t| now.duration_since(t) < Duration::from_millis(500));
            let behind = !idle && (recently_dropped || (judged && rtf < 0.95));
            let snap = match pending.take() {
                Some(p) if !changed => p,
                _ => Arc::new(physics.snapshot(rtf, behind, paused)),
            };
            publish(snap, &mut pending);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::capsule::MembraneElement;
    use crate::mechanics::material::FungDemiray;

    #[test]
    fn live_law_is_the_law_it_was_set_to() {
        let cap1 = Law::FungDemiray(FungDemiray::new(0.174839, 2.68764).unwrap());
        let live = LiveLaw::new(cap1);
        assert_eq!(live.get().unwrap(), cap1);
        assert_eq!(live.modulus(), 0.174839);
        let (i1, i2) = (2.3, 1.4);
        assert_eq!(live.invariants(i1, i2).unwrap(), cap1.invariants(i1, i2).unwrap());
        let neo = LawKind::NeoHookean.build(&[0.05]).unwrap();
        live.set(neo);
        assert_eq!(live.get().unwrap(), neo);
        assert_eq!(live.name(), "neo-hookean");
        assert_eq!(live.tensions(1.2, 0.9).unwrap(), neo.tensions(1.2, 0.9).unwrap());
    }

    #[test]
    fn triangle_stretches_reproduce_the_capsule_element_energy() {
        // A skew reference triangle, deformed by a general map: the element's
        // energy A₀·w(λ1, λ2) from the metric's stretches must equal the
        // capsule element's own (deformation-gradient) energy.
        let rest: Vec<V3> = vec![[0.1, -0.2, 0.05], [1.3, 0.1, -0.1], [0.4, 1.1, 0.2]];
        let x: Vec<V3> = vec![[0.0, -0.1, 0.3], [1.6, 0.3, -0.2], [0.2, 1.5, 0.6]];
        let field = TensionField::new(&rest, &[[0, 1, 2]]);
        let law = FungDemiray::new(0.2, 2.0).unwrap();
        let element = MembraneElement::new(0, [0, 1, 2], [rest[0], rest[1], rest[2]]).unwrap();
        let (l1, l2) = field.stretches(&x, 0);
        assert!(l1 >= l2 && l2 > 0.0);
        let w = element.area * law.energy(l1, l2).unwrap();
        let e = element.energy(&law, &x).unwrap();
        assert!((w - e).abs() < 1e-12 * e.abs(), "{w} vs {e}");
        // A uniaxial stretch of a flat triangle by 1.3 along x: λ = (1.3, 1).
        let flat: Vec<V3> = vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.5, 1.0, 0.0]];
        let pulled: Vec<V3> = flat.iter().map(|p| [1.3 * p[0], p[1], p[2]]).collect();
        let field = TensionField::new(&flat, &[[0, 1, 2]]);
        let (l1, l2) = field.stretches(&pulled, 0);
        assert!((l1 - 1.3).abs() < 1e-12 && (l2 - 1.0).abs() < 1e-12);
        let t = field.tensions(&law, &pulled)[0];
        assert!((t - law.tensions(1.3, 1.0).unwrap().t1).abs() < 1e-12);
        // Rigid motion: no tension; compression: none either.
        assert_eq!(field.tensions(&law, &flat)[0], 0.0);
        let squeezed: Vec<V3> = flat.iter().map(|p| [0.8 * p[0], 0.8 * p[1], 0.0]).collect();
        assert_eq!(field.tensions(&law, &squeezed)[0], 0.0);
    }

    /// The driven pose follows a far target at the speed limit, along the
    /// port, and lands on a near one exactly; the jaws do not wait.
    #[test]
    fn instruments_follow_their_targets_at_a_bounded_tip_speed() {
        let from = TrocarPose::above(DVec3::ZERO, -10.0);
        let to = TrocarPose { jaw: 0.0, ..TrocarPose::above(DVec3::ZERO, 5.0) };
        let step = MAX_TIP_SPEED * 0.002;
        let mut pose = TrocarPose { jaw: 0.6, ..from };
        let mut steps = 0;
        while (pose.tip() - to.tip()).length() > 1e-9 {
            let next = follow(&pose, &to, step);
            assert!((next.tip() - pose.tip()).length() <= step + 1e-12);
            assert!((next.pivot - from.pivot).length() < 1e-9 && (next.direction - from.direction).length() < 1e-12);
            assert_eq!(next.jaw, 0.0);
            pose = next;
            steps += 1;
            assert!(steps < 1000, "never arrived");
        }
        // 15 mm at 0.5 mm a step.
        assert_eq!(steps, (15.0 / step).ceil() as usize);
    }

    #[test]
    fn script_interpolates_and_holds() {
        let a = TrocarPose::above(DVec3::ZERO, 0.0);
        let b = TrocarPose { insertion: a.insertion + 4.0, jaw: 1.0, ..a };
        let s = Script::probe_press([a, a], 4.0, 1.0, 2);
        assert!(s.validate().is_ok());
        assert_eq!(s.duration(), 2.0);
        assert_eq!(s.poses_at(-1.0)[0], a);
        assert!((s.poses_at(0.25)[0].insertion - (a.insertion + 2.0)).abs() < 1e-12);
        assert!((s.poses_at(1.5)[0].insertion - (a.insertion + 4.0)).abs() < 1e-12);
        assert_eq!(s.poses_at(10.0)[0], a);
        let s = Script { keys: vec![(0.0, [a, a]), (2.0, [a, b])] };
        assert!((s.poses_at(1.0)[1].jaw - 0.5).abs() < 1e-12);
        assert!(Script { keys: vec![] }.validate().is_err());
        assert!(Script { keys: vec![(1.0, [a, a]), (0.5, [a, a])] }.validate().is_err());
        assert!(Script { keys: vec![(f64::NAN, [a, a])] }.validate().is_err());
    }
}
