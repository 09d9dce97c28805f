//! What the scene is built from and how the physics thread is paced.

use crate::engine::solver::NewtonOptions;
use crate::io::preset::bundled;
use crate::io::preset::Preset;
use crate::sim::instrument::{Grasper, InstrumentRole, PerInstrument, TipShape, TrocarPose};
use crate::sim::metrics::Thresholds;
use crate::sim::organ_source::OrganSource;
use crate::sim::spleen::{Attachment, ContactSampling, OrganBody, SceneError};
use glam::DVec3;

/// Everything the scene is built from.
#[derive(Debug, Clone)]
pub struct SceneConfig {
    pub preset: Preset,
    /// The organ and its mesh (default: the bundled spleen, surface-graded).
    pub organ: OrganSource,
    /// Bundled spleen surface resolution and tetrahedral spacing (mm) of
    /// the lattice mesh (`MeshKind::Lattice`).
    pub surface_resolution: usize,
    pub spacing: f64,
    pub attachment: Attachment,
    /// Rest the organ against the abdominal surroundings (rapier colliders).
    pub cavity: bool,
    /// Physics time step (s).
    pub dt: f64,
    /// Longest step the real-time thread may take to keep real time on a
    /// slow machine ([`StepLadder`](super::StepLadder); `dt` or less: the
    /// step is fixed). Manual pacing always steps `dt`.
    pub max_dt: f64,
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
    /// Where the instruments touch the capsule: the capsule's nodes and
    /// edge midpoints by default, so that the probe holds at any depth a
    /// trainee presses to (tests/graded_contact.rs: 16 mm on the graded
    /// spleen; see [`ContactSampling`]).
    pub contact_sampling: ContactSampling,
    /// Grasper jaw length, reach and holding limit (its pose is ignored).
    pub grasper: Grasper,
    /// Initial instrument poses (None: [`Controls::around`](crate::sim::controls::Controls::around) the organ's top).
    pub poses: Option<PerInstrument<TrocarPose>>,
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

impl SceneConfig {
    /// The scene's organ ([`SceneConfig::organ`]) with its contact sampling.
    pub fn build_organ(&self) -> Result<OrganBody, SceneError> {
        Ok(self
            .organ
            .build(self.surface_resolution, self.spacing, self.attachment)?
            .with_contact_sampling(self.contact_sampling))
    }

    /// The contact shape of the instrument playing `role`.
    pub fn shape(&self, role: InstrumentRole) -> TipShape {
        match role {
            InstrumentRole::Probe => self.probe,
            InstrumentRole::Grasper => self.grasper_shape,
        }
    }
}

/// How [`Runtime`](super::Runtime) paces the physics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pacing {
    /// One step per `dt` of wall-clock time.
    RealTime,
    /// Steps only on [`Command::Step`](super::Command::Step) (deterministic; tests, scripted runs).
    Manual,
}

impl Default for SceneConfig {
    fn default() -> Self {
        Self {
            preset: bundled::default_preset(),
            organ: OrganSource::default(),
            surface_resolution: 4,
            spacing: 8.0,
            attachment: Attachment::default(),
            cavity: true,
            dt: 0.002,
            max_dt: 0.008,
            damping: 50.0,
            newton: NewtonOptions { force_tol: 1e-6, max_iterations: 30 },
            probe: TipShape::BallProbe { radius: 10.0 },
            grasper_shape: TipShape::BallProbe { radius: 5.0 },
            contact_sampling: ContactSampling::Edges,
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
