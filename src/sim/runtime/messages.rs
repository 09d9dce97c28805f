//! What crosses between the physics thread and the front end: commands
//! in, snapshots and the scene's description out.

use super::{RuntimeError, Script, DEFAULT_STANDOFF};
use crate::io::preset::bundled::Parameter;
use crate::io::preset::Preset;
use crate::sim::controls::Controls;
use crate::sim::instrument::{Grasper, InstrumentRole, PerInstrument, TipShape, TrocarPose};
use crate::sim::metrics::{Exercise, Report, Thresholds};
use crate::sim::spleen::StepReport;
use glam::DVec3;
use std::sync::mpsc;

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
    /// Capsule vertex positions in [`SurfaceMesh`](super::SurfaceMesh) order (mm).
    pub positions: Vec<[f32; 3]>,
    /// Tension ratio of each capsule triangle (1 = damage tension).
    pub tension_ratio: Vec<f32>,
    pub max_tension_ratio: f64,
    pub damage_tension: f64,
    /// One per [`crate::sim::instrument::InstrumentRole`]: probe and grasper.
    pub instruments: PerInstrument<InstrumentState>,
    pub last_report: Option<StepReport>,
    /// Simulated over wall-clock time over the last half second.
    pub real_time_factor: f64,
    /// The engine cannot keep up with real time.
    pub behind_real_time: bool,
    /// Wall-clock time of the last step (ms).
    pub step_ms: f64,
    /// The time step in force (s): the configured one, or longer while the
    /// machine cannot keep real time at it ([`super::StepLadder`]).
    pub dt: f64,
    /// The configured time step (s).
    pub configured_dt: f64,
    pub paused: bool,
    /// A script is driving the instruments.
    pub scripted: bool,
    /// The last engine or command error, if any.
    pub error: Option<String>,
    pub preset: Preset,
    pub metrics: Report,
}

impl Snapshot {
    /// Whether the step in force is longer than the configured one (the
    /// [`super::StepLadder`] has lengthened it).
    pub fn step_lengthened(&self) -> bool {
        self.dt > self.configured_dt * (1.0 + 1e-9)
    }
}

/// What the UI can ask of the physics.
#[derive(Debug, Clone)]
pub enum Command {
    /// Target pose of the instrument playing `role`; jaw included.
    SetPose {
        role: InstrumentRole,
        pose: TrocarPose,
    },
    SetPoses(PerInstrument<TrocarPose>),
    /// Jaw opening of the instrument playing `role` (rad; at or below the
    /// grasper's `closed_below` the jaws are closed and take hold).
    SetJaw {
        role: InstrumentRole,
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
    /// Back to the preset's damage tension ([`bundled::damage_tension`](crate::io::preset::bundled::damage_tension): the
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
    /// Whether the real-time thread may lengthen its time step to keep
    /// real time ([`super::StepLadder`]; allowed unless said otherwise). A
    /// window that can still coarsen its view says no, so that the view
    /// gives way before the physics' accuracy does.
    AllowLongerSteps(bool),
    Shutdown,
}

/// What the front end needs to know about the scene once: where things are
/// and what the instruments look like.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneInfo {
    /// The highest point of the organ at rest (mm).
    pub organ_top: DVec3,
    /// Instrument poses at the start (and after a reset).
    pub initial_poses: PerInstrument<TrocarPose>,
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
        c.jaw_target = self.initial_poses.map(|p| p.jaw);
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
