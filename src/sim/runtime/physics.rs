//! [`Physics`]: the spleen scene and everything the simulator adds around
//! it, stepped by its owner.

use super::{
    follow, Command, InstrumentState, LiveLaw, Pacing, RuntimeError, SceneConfig, SceneInfo, Script, Snapshot,
    SurfaceMesh, TensionField, MAX_TIP_SPEED,
};
use crate::engine::interior::Demiray3d;
use crate::engine::solver::V3;
use crate::engine::viscous::Prony;
use crate::io::preset::bundled::{self, Parameter};
use crate::io::preset::Preset;
use crate::mechanics::material::LawKind;
use crate::sim::controls::{Controls, Handle};
use crate::sim::instrument::{Grasper, Instrument, InstrumentRole, PerInstrument, TrocarPose};
use crate::sim::metrics::{Exercise, Sample, Thresholds};
use crate::sim::spleen::{OrganBody, SceneSetup, Simulation, StepReport};
use glam::DVec3;
use std::time::{Duration, Instant};

/// Least wall-clock time between two rebuilds of the force fields for
/// interior edits in real time (each costs about one scene construction).
pub const REBUILD_INTERVAL: Duration = Duration::from_millis(250);

/// How far short of the organ's top the default instrument tips start (mm).
pub const DEFAULT_STANDOFF: f64 = 15.0;

/// The largest force (N) an instrument may push the tissue with: beyond
/// it the instrument stops advancing against the tissue (moving away, or
/// along it, is still followed). The overlay's danger band starts at 2 N,
/// and a real capsule tears long before this; the stop is there for the
/// engine's sake. Driven through the organ (118 mm in, 250–270 N) the
/// engine split its steps until it ran at 0.01 of real time, and it did not
/// recover while the probe stayed there. The pressed graded spleen is at
/// 44 N at 16 mm (`tests/graded_contact.rs`).
pub const MAX_PUSH_FORCE: f64 = 50.0;

/// The scene and everything the simulator adds to it, stepped by whoever
/// owns it (the [`Runtime`](super::Runtime) thread, or a test calling [`Physics::step`]).
pub struct Physics<'l> {
    law: &'l LiveLaw,
    pub(super) sim: Simulation<'l>,
    template: OrganBody,
    config: SceneConfig,
    preset: Preset,
    surface: SurfaceMesh,
    tension: TensionField,
    damage_tension: f64,
    initial: PerInstrument<TrocarPose>,
    /// Where the trainee (or the script) wants the instruments.
    targets: PerInstrument<TrocarPose>,
    /// Where the instruments are: the targets followed at no more than
    /// [`MAX_TIP_SPEED`] (see [`follow`]).
    driven: PerInstrument<TrocarPose>,
    script: Option<(f64, Script)>,
    pub(super) exercise: Exercise,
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
    pub(super) error: Option<String>,
    step_ms: f64,
    /// Loading cycles so far (an instrument touching or holding the
    /// capsule after none did starts one) and whether one is under way:
    /// the preset's `[preconditioning]` softens the capsule law per cycle.
    loading_cycle: usize,
    loaded: bool,
}

fn copy_organ(o: &OrganBody) -> OrganBody {
    OrganBody {
        tets: o.tets.clone(),
        mass: o.mass.clone(),
        attached: o.attached.clone(),
        surface_nodes: o.surface_nodes.clone(),
        contact_sampling: o.contact_sampling,
    }
}

/// The default instrument poses: [`Controls::around`] the organ's top.
pub fn default_poses(organ: &OrganBody) -> PerInstrument<TrocarPose> {
    let c = Controls::around(top_of(organ), DEFAULT_STANDOFF);
    c.handles.each_ref().map(Handle::pose)
}

/// The highest capsule node's rest position.
pub fn top_of(organ: &OrganBody) -> DVec3 {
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
        let organ = config.build_organ()?;
        Self::with_organ(law, config, organ)
    }

    /// [`Physics::new`] on an organ already built by
    /// [`SceneConfig::build_organ`] (the window builds it once for its
    /// layout and hands it over instead of meshing it twice).
    pub fn with_organ(law: &'l LiveLaw, config: SceneConfig, organ: OrganBody) -> Result<Self, RuntimeError> {
        config.preset.validate(std::path::Path::new("<scene preset>"))?;
        if !(config.dt > 0.0 && config.dt.is_finite() && config.damping >= 0.0 && config.damping.is_finite()) {
            return Err(RuntimeError::BadCommand(format!(
                "time step {} s and damping {} /s must be positive and finite",
                config.dt, config.damping
            )));
        }
        let template = copy_organ(&organ);
        let initial = config.poses.unwrap_or_else(|| default_poses(&organ));
        let interior = config.preset.interior().map_err(|e| RuntimeError::BadCommand(e.to_string()))?;
        let damage_tension = match config.damage_tension {
            Some(t) => positive_tension(t)?,
            None => bundled::damage_tension(&config.preset)?,
        };
        let surface = SurfaceMesh::new(&organ);
        let tension = TensionField::new(&organ.tets.vertices, &organ.tets.boundary);
        let sim = Self::simulation(law, organ, interior, &config, &config.preset, initial)?;
        let exercise = new_exercise(config.thresholds)?;
        let config_closed_below = config.grasper.closed_below;
        // The derived damage tension is proportional to μ; see `damage_tension_of`.
        let damage_per_mu = match (config.damage_tension, config.preset.capsule.damage_tension) {
            (None, None) => Some((
                (config.preset.capsule.law, bundled::value(&config.preset, Parameter::CapsuleShape).map(f64::to_bits)),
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
            jaw_open: initial[InstrumentRole::Grasper].jaw > config_closed_below,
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
            loading_cycle: 0,
            loaded: false,
        })
    }

    fn simulation(
        law: &'l LiveLaw,
        organ: OrganBody,
        interior: Demiray3d,
        config: &SceneConfig,
        preset: &Preset,
        poses: PerInstrument<TrocarPose>,
    ) -> Result<Simulation<'l>, RuntimeError> {
        let instruments = InstrumentRole::ALL.map(|r| Instrument { shape: config.shape(r), pose: poses[r] }).to_vec();
        // The preset's [viscoelastic] table makes the capsule relax (QLV).
        let relaxation = preset
            .viscoelastic
            .as_ref()
            .map(Prony::from_preset)
            .transpose()
            .map_err(|e| RuntimeError::BadCommand(format!("preset [viscoelastic]: {e}")))?;
        let setup = SceneSetup {
            relaxation,
            dt: config.dt,
            ..SceneSetup::elastic(config.attachment, instruments, config.cavity)
        };
        let mut sim = Simulation::new(organ, law, interior, setup)?;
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

    /// The time step in force (s).
    pub fn dt(&self) -> f64 {
        self.sim.dt
    }

    /// Makes the next steps `dt` long (s): the [`super::StepLadder`]'s
    /// choice, kept across rebuilds of the force fields.
    pub fn set_dt(&mut self, dt: f64) -> Result<(), RuntimeError> {
        Ok(self.sim.set_dt(dt)?)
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

    /// Loading cycles so far (see [`Physics`]'s `[preconditioning]`).
    pub fn loading_cycle(&self) -> usize {
        self.loading_cycle
    }

    pub fn damage_tension(&self) -> f64 {
        self.damage_tension
    }

    /// Applies one command: `Step(n)` steps here, `Exercise` replies with a
    /// copy; `Pause`, `Shutdown` and `AllowLongerSteps` are the
    /// [`Runtime`](super::Runtime) loop's and do nothing here. Bad commands leave the state as it was and are
    /// reported.
    pub fn apply(&mut self, command: Command) -> Result<(), RuntimeError> {
        match command {
            Command::SetPose { role, pose } => {
                check_pose(&pose)?;
                self.targets[role] = pose;
            }
            Command::SetJaw { role, jaw } => {
                if !jaw.is_finite() || jaw < 0.0 {
                    return Err(RuntimeError::BadCommand(format!("jaw opening must be finite and ≥ 0, got {jaw} rad")));
                }
                self.targets[role].jaw = jaw;
            }
            Command::SetPoses(poses) => {
                poses.iter().try_for_each(check_pose)?;
                self.targets = poses;
            }
            Command::SetParameter { parameter, value } => {
                let p = bundled::with_parameter(&self.preset, parameter, value)?;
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
            // The runtime loop's (its pacing and step ladder).
            Command::Pause(_) | Command::Shutdown | Command::AllowLongerSteps(_) => {}
        }
        Ok(())
    }

    /// The tissue of `p` from now on: the capsule law changes in place at
    /// once. A different interior rebuilds the force fields (state kept)
    /// and a new law shape re-solves the damage tension, both before the
    /// next step, so a burst of edits (a dragged slider) costs one of each;
    /// in real time a rebuild happens at most every [`REBUILD_INTERVAL`].
    fn set_preset(&mut self, p: Preset) -> Result<(), RuntimeError> {
        let law = p.law_for_cycle(self.loading_cycle.max(1)).map_err(|e| RuntimeError::BadCommand(e.to_string()))?;
        let interior = p.interior().map_err(|e| RuntimeError::BadCommand(e.to_string()))?;
        if interior != self.interior || p.viscoelastic != self.preset.viscoelastic {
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

    /// [`bundled::damage_tension`], which is proportional to μ (the energy
    /// is): solved once per law shape and scaled, so that dragging μ costs
    /// nothing.
    fn damage_tension_of(&mut self, p: &Preset) -> Result<f64, RuntimeError> {
        if let Some(t) = p.capsule.damage_tension {
            return Ok(t);
        }
        let key = (p.capsule.law, bundled::value(p, Parameter::CapsuleShape).map(f64::to_bits));
        if let Some((k, per_mu)) = self.damage_per_mu {
            if k == key {
                return Ok(per_mu * p.capsule.mu);
            }
        }
        let t = bundled::derived_damage_tension(p)?;
        self.damage_per_mu = Some((key, t / p.capsule.mu));
        Ok(t)
    }

    /// A fresh simulation on the same organ with `interior`; with `rest`
    /// it starts from rest, else it continues from the current state
    /// (positions, velocities, time, the grasp re-taken where the jaws are).
    fn rebuild(&mut self, interior: Demiray3d, rest: bool) -> Result<(), RuntimeError> {
        let poses = if rest { self.initial } else { self.driven };
        let mut fresh =
            Self::simulation(self.law, copy_organ(&self.template), interior, &self.config, &self.preset, poses)?;
        fresh.gravity = self.sim.gravity;
        // The step in force stays (the runtime's ladder chose it).
        fresh.set_dt(self.sim.dt)?;
        if !rest {
            fresh.x.clone_from(&self.sim.x);
            fresh.v.clone_from(&self.sim.v);
            self.time_offset += self.sim.time();
        }
        self.sim = fresh;
        if rest {
            self.held = 0;
        } else if self.held > 0 {
            self.held = self.sim.grasp(&self.grasper(self.driven[InstrumentRole::Grasper]));
        }
        Ok(())
    }

    fn grasper(&self, pose: TrocarPose) -> Grasper {
        Grasper { pose, ..self.config.grasper }
    }

    /// Back to rest, initial poses, a new exercise.
    pub fn reset(&mut self) -> Result<(), RuntimeError> {
        self.loading_cycle = 0;
        self.loaded = false;
        self.law.set(self.preset.law().map_err(|e| RuntimeError::BadCommand(e.to_string()))?);
        self.rebuild(self.interior, true)?;
        self.interior_dirty = false;
        self.time_offset = 0.0;
        self.steps = 0;
        self.targets = self.initial;
        self.driven = self.initial;
        self.script = None;
        self.jaw_open = self.initial[InstrumentRole::Grasper].jaw > self.config.grasper.closed_below;
        self.last_report = None;
        self.last_tensions.clear();
        self.error = None;
        self.exercise = new_exercise(self.config.thresholds)?;
        Ok(())
    }

    /// Closing jaws take hold, opening jaws let go, held tissue follows.
    fn drive_grasp(&mut self) {
        let pose = self.driven[InstrumentRole::Grasper];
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

    /// `next` for instrument `index`, unless the tissue already pushes back
    /// with more than [`MAX_PUSH_FORCE`] and `next` would move the tip
    /// against that force: then the pose stays (the jaw still follows).
    fn stop_pushing(&self, index: usize, next: TrocarPose) -> TrocarPose {
        let Some(force) = self.last_report.as_ref().and_then(|r| r.reactions.get(index)).map(|r| r.force) else {
            return next;
        };
        let moved = next.tip() - self.driven[index].tip();
        if force.length() > MAX_PUSH_FORCE && moved.dot(force) < 0.0 {
            TrocarPose { jaw: next.jaw, ..self.driven[index] }
        } else {
            next
        }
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
            let next = follow(&self.driven[i], &self.targets[i], MAX_TIP_SPEED * self.sim.dt);
            self.driven[i] = self.stop_pushing(i, next);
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
        let loaded = self.held > 0 || report.reactions.iter().any(|r| r.contacts > 0);
        if loaded && !self.loaded {
            self.loading_cycle += 1;
            if self.preset.preconditioning.is_some() {
                match self.preset.law_for_cycle(self.loading_cycle) {
                    Ok(law) => self.law.set(law),
                    Err(e) => self.error = Some(format!("preset [preconditioning]: {e}")),
                }
            }
        }
        self.loaded = loaded;
        self.tension.tensions_into(self.law, &self.sim.x, &mut self.last_tensions);
        let max_ratio = self.last_tensions.iter().fold(0.0, |a: f64, &t| a.max(t)) / self.damage_tension;
        let time = self.time();
        let tips = self.driven.map(|p| p.tip());
        let forces = InstrumentRole::ALL.map(|r| match r {
            InstrumentRole::Probe => report.reactions[r.index()].force,
            InstrumentRole::Grasper => report.reactions[r.index()].force + report.grasp_force,
        });
        let recorded = self
            .exercise
            .record(Sample { time, tips: &tips, forces: &forces, max_tension_ratio: max_ratio })
            .and_then(|_| {
                self.exercise.record_probe(
                    time,
                    &self.driven[InstrumentRole::Probe],
                    report.reactions[InstrumentRole::Probe.index()].force,
                    report.reactions[InstrumentRole::Probe.index()].contacts > 0,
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
        let state = |role: InstrumentRole| {
            let grasper = role == InstrumentRole::Grasper;
            let r = self.last_report.as_ref().map(|r| (r.reactions[role.index()], r.grasp_force));
            let (force, torque, contacts) = match r {
                Some((re, g)) => (re.force + if grasper { g } else { DVec3::ZERO }, re.torque, re.contacts),
                None => (DVec3::ZERO, DVec3::ZERO, 0),
            };
            InstrumentState {
                pose: self.driven[role],
                force,
                torque,
                contacts,
                held: if grasper { self.held } else { 0 },
            }
        };
        Snapshot {
            step: self.steps,
            time: self.time(),
            positions: self.surface.positions(&self.sim.x),
            tension_ratio,
            max_tension_ratio,
            damage_tension: self.damage_tension,
            instruments: InstrumentRole::ALL.map(state),
            last_report: self.last_report.clone(),
            real_time_factor,
            behind_real_time,
            step_ms: self.step_ms,
            dt: self.sim.dt,
            configured_dt: self.config.dt,
            paused,
            scripted: self.script.is_some(),
            error: self.error.clone(),
            preset: self.preset.clone(),
            metrics: self.exercise.report(),
        }
    }
}

/// The exercise of the instruments, named by role.
fn new_exercise(thresholds: Thresholds) -> Result<Exercise, crate::sim::metrics::MetricsError> {
    Exercise::new(&InstrumentRole::ALL.map(InstrumentRole::name), thresholds)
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
