//! The stepped spleen scene: [`Simulation`] owns the organ's tissue system,
//! its rigid world and instruments, and advances them one time step at a
//! time (instrument poses interpolated over sub-steps, contact, friction,
//! grasp, the viscoelastic capsule's history); [`StepReport`] says what a
//! step did. The organ and its fields are built by the parent module.

use super::*;

/// The scene's handle on a field with a history to advance after each
/// accepted step (the viscoelastic capsule).
pub trait CommitStep: Send + Sync {
    fn commit(&self, x: &[V3]) -> Result<(), EngineError>;
    /// The time step the history's factors are for (s).
    fn step_length(&self) -> f64;
    /// Makes the next steps `dt` long (the history itself is kept).
    fn set_step_length(&self, dt: f64) -> Result<(), EngineError>;
}

impl<F: crate::engine::solver::ForceField + Send + Sync> CommitStep for std::sync::Arc<Viscous<F>> {
    fn commit(&self, x: &[V3]) -> Result<(), EngineError> {
        self.commit_step(x)
    }
    fn step_length(&self) -> f64 {
        self.dt()
    }
    fn set_step_length(&self, dt: f64) -> Result<(), EngineError> {
        self.set_dt(dt)
    }
}

/// What one real-time step did and what the instruments feel.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StepReport {
    /// Simulated time at the end of the step (s).
    pub time: f64,
    pub solve: SolveReport,
    /// Force and torque on each instrument tip (N, N·mm), in instrument order.
    pub reactions: Vec<Reaction>,
    /// Capsule nodes touching each instrument.
    pub contact_sets: Vec<Vec<usize>>,
    /// Force the grasped tissue pulls the jaws with (N), zero when nothing is held.
    pub grasp_force: glam::DVec3,
    /// The grasp let go during this step (holding force above the limit).
    pub slipped: bool,
}

/// The spleen scene stepped in time: the organ, its solver, the instruments
/// and a grasp, advanced by [`Simulation::step`] at a fixed time step. This
/// is what the interactive simulator runs on its own thread; nothing here
/// renders.
pub struct Simulation<'l> {
    pub organ: OrganBody,
    /// The rapier3d world: instruments as kinematic bodies, surroundings.
    pub world: crate::sim::world::RigidWorld,
    instrument_bodies: Vec<rapier3d_f64::prelude::RigidBodyHandle>,
    system: TissueSystem<'l>,
    instruments: InstrumentSet,
    grasp: std::sync::Arc<std::sync::RwLock<GraspState>>,
    /// The limit of the current grasp (N).
    holding_limit: f64,
    contact: Contact,
    /// The scene's handle on the solver's friction field (anchors updated
    /// after every sub-step).
    friction: Friction,
    grasp_field: Grasp,
    /// The capsule's relaxation history when it is viscoelastic (advanced
    /// after every step; `None`: elastic).
    history: Option<Box<dyn CommitStep + 'l>>,
    /// Node positions (mm) and velocities (mm/s).
    pub x: Vec<V3>,
    pub v: Vec<V3>,
    pub dt: f64,
    /// Mass-proportional damping (1/s).
    pub damping: f64,
    /// Gravity (mm/s²); off by default because the attachment springs alone
    /// do not model the organ's support.
    pub gravity: V3,
    pub newton: NewtonOptions,
    time: f64,
    /// Instrument poses at the end of the last step (for sub-stepping;
    /// empty before the first step) and the targets of the current one:
    /// buffers kept so that a step does not allocate.
    last_poses: Vec<Instrument>,
    target_poses: Vec<Instrument>,
}

/// What a [`Simulation`] is built with besides the organ and its laws.
#[derive(Debug, Clone)]
pub struct SceneSetup {
    /// How the organ is held at its hilum.
    pub attachment: Attachment,
    /// The instruments, in [`crate::sim::instrument::InstrumentRole`] order.
    pub instruments: Vec<Instrument>,
    /// The organ also rests against the static surroundings of
    /// [`crate::sim::world::RigidWorld::abdominal_cavity`].
    pub cavity: bool,
    /// The capsule's quasi-linear viscoelastic relaxation (a preset's
    /// `[viscoelastic]` table, [`Prony::from_preset`]): its force relaxes
    /// under a held deformation as `G(t) = 1 − Σ gᵢ (1 − e^{−t/τᵢ})` (Fung's
    /// QLV; [`Viscous`]). The history advances once per step (sub-steps
    /// within a step share it, as the wrapper's piecewise-linear history
    /// assumes). `None`: elastic.
    pub relaxation: Option<Prony>,
    /// Time step (s), which the scene keeps (a relaxation's history is made
    /// for it).
    pub dt: f64,
}

impl SceneSetup {
    /// An elastic capsule stepped at 2 ms.
    pub fn elastic(attachment: Attachment, instruments: Vec<Instrument>, cavity: bool) -> Self {
        SceneSetup { attachment, instruments, cavity, relaxation: None, dt: 0.002 }
    }
}

impl<'l> Simulation<'l> {
    /// The organ with its instruments, its capsule following `capsule_law`
    /// (viscoelastic by `setup.relaxation` if given) and its interior
    /// `interior`.
    pub fn new<L: MembraneLaw + ?Sized>(
        organ: OrganBody,
        capsule_law: &'l L,
        interior: Demiray3d,
        setup: SceneSetup,
    ) -> Result<Self, SceneError> {
        let SceneSetup { attachment, instruments, cavity, relaxation, dt } = setup;
        let k = contact_stiffness(capsule_law);
        let mut world = crate::sim::world::RigidWorld::new();
        let instrument_bodies = instruments.iter().map(|i| world.add_instrument(i)).collect();
        let mut extra: Vec<Box<dyn crate::engine::solver::ForceField + 'l>> = vec![];
        if cavity {
            world.abdominal_cavity(&organ.tets.vertices);
            extra.push(Box::new(world.surroundings(organ.surface_nodes.clone(), k)));
        }
        let set = instrument_set(instruments);
        let grasp = std::sync::Arc::new(std::sync::RwLock::new(GraspState::default()));
        let friction = friction(&organ, set.clone(), k, TISSUE_FRICTION);
        let fields = SceneFields {
            organ: &organ,
            capsule_law,
            interior,
            attachment,
            instruments: set.clone(),
            contact_stiffness: k,
            grasp: Some(grasp.clone()),
            friction: Some(friction.clone()),
            extra,
        };
        let (system, history): (_, Option<Box<dyn CommitStep + 'l>>) = match relaxation {
            Some(prony) if !prony.g.is_empty() => {
                let capsule = Capsule::new(capsule_law, &organ.capsule_mesh()).map_err(EngineError::from)?;
                let field = std::sync::Arc::new(
                    Viscous::new(capsule, prony, dt, &organ.tets.vertices).map_err(SceneError::from)?,
                );
                (fields.system_with(field.clone())?, Some(Box::new(field)))
            }
            _ => (fields.system()?, None),
        };
        let contact = organ.contact(set.clone(), k);
        let grasp_field = Grasp {
            state: grasp.clone(),
            candidates: organ.contact_points(),
            stiffness: grasp_stiffness(contact.stiffness),
        };
        let x = organ.tets.vertices.clone();
        let v = vec![[0.0; 3]; x.len()];
        Ok(Self {
            organ,
            world,
            instrument_bodies,
            system,
            instruments: set,
            grasp,
            holding_limit: f64::INFINITY,
            contact,
            friction,
            grasp_field,
            history,
            x,
            v,
            dt,
            damping: 5.0,
            gravity: [0.0; 3],
            newton: NewtonOptions { force_tol: 1e-6, max_iterations: 30 },
            time: 0.0,
            last_poses: vec![],
            target_poses: vec![],
        })
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    /// Moves instrument `index` (takes effect at the next step): the rapier
    /// body is driven there and tissue contact uses the new pose.
    pub fn set_instrument_pose(&mut self, index: usize, pose: crate::sim::instrument::TrocarPose) {
        if let Some(&h) = self.instrument_bodies.get(index) {
            self.world.move_instrument(h, &pose);
        }
        let mut tools = self.instruments.write().unwrap_or_else(|e| e.into_inner());
        if let Some(t) = tools.get_mut(index) {
            t.pose = pose;
        }
    }

    /// Advances by `h` with the instruments moving from fraction `t0` to `t1`
    /// of the way from `start` to `target`. A sub-step whose Newton solve
    /// does not converge (an extreme motion) is retried as two halves, up
    /// to 6 times; a failure after that is reported, never hidden.
    fn advance(
        &mut self,
        start: &[Instrument],
        target: &[Instrument],
        t0: f64,
        t1: f64,
        h: f64,
        level: usize,
    ) -> Result<SolveReport, SceneError> {
        {
            let mut tools = self.instruments.write().unwrap_or_else(|e| e.into_inner());
            for ((tool, to), from) in tools.iter_mut().zip(target).zip(start) {
                tool.pose = from.pose.lerp(&to.pose, t1);
            }
        }
        // A failed step leaves x and v as they were (TissueSystem::step restores
        // them), so nothing is copied on the normal path.
        match self.system.step(&mut self.x, &mut self.v, &self.organ.mass, h, self.gravity, self.damping, self.newton) {
            Ok(r) => {
                self.friction.update(&self.x);
                Ok(r)
            }
            Err(crate::engine::solver::EngineError::NoConvergence { .. }) if level < 6 => {
                let tm = 0.5 * (t0 + t1);
                self.advance(start, target, t0, tm, 0.5 * h, level + 1)?;
                self.advance(start, target, tm, t1, 0.5 * h, level + 1)
            }
            Err(e) => Err(e.into()),
        }
    }

    /// Nodes stuck or sliding on an instrument (friction engaged).
    pub fn friction_engaged(&self) -> usize {
        self.friction.engaged()
    }

    /// Where the rigid world has instrument `index`'s tip (mm).
    pub fn instrument_tip(&self, index: usize) -> Option<glam::DVec3> {
        self.instrument_bodies.get(index).and_then(|&h| self.world.instrument_tip(h))
    }

    /// Closes a grasper on the capsule: the surface points between its jaws
    /// are held from now on. Returns how many points it caught.
    pub fn grasp(&mut self, grasper: &crate::sim::instrument::Grasper) -> usize {
        let held = grasper.catch(&self.x, &self.grasp_field.candidates);
        let n = held.len();
        let mut st = self.grasp.write().unwrap_or_else(|e| e.into_inner());
        st.held = held;
        st.pose = Some(grasper.pose);
        self.holding_limit = grasper.holding_limit;
        n
    }

    /// Moves the jaws of the current grasp.
    pub fn move_grasp(&self, pose: crate::sim::instrument::TrocarPose) {
        self.grasp.write().unwrap_or_else(|e| e.into_inner()).pose = Some(pose);
    }

    /// Opens the jaws.
    pub fn release(&self) {
        self.grasp.write().unwrap_or_else(|e| e.into_inner()).held.clear();
    }

    /// Advances the scene by one time step.
    ///
    /// No tunnelling: if an instrument tip moved more than half its own size
    /// since the last step, the step is split into sub-steps along the
    /// motion, so every tissue node it reaches is caught on the near side and
    /// pushed ahead of it, whatever the step size.
    /// Makes the next steps `dt` long (s), with the viscoelastic capsule's
    /// factors along (its history is kept). Backward Euler is stable at
    /// any step; the engine refactorises for the new step by itself (its
    /// reused factor and warm start are keyed by the step length).
    pub fn set_dt(&mut self, dt: f64) -> Result<(), SceneError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(EngineError::Invalid(format!("time step {dt} s must be positive")).into());
        }
        if let Some(h) = &self.history {
            h.set_step_length(dt)?;
        }
        self.dt = dt;
        Ok(())
    }

    pub fn step(&mut self) -> Result<StepReport, SceneError> {
        let mut report = StepReport::default();
        self.step_into(&mut report)?;
        Ok(report)
    }

    /// [`Simulation::step`] writing into `report`, whose vectors are reused.
    /// On error `report` is left as it was.
    pub fn step_into(&mut self, report: &mut StepReport) -> Result<(), SceneError> {
        self.world.step(self.dt);
        self.step_tissue_into(report)
    }

    /// The tissue part of [`Simulation::step_into`]: everything but the
    /// rapier3d pipeline step (which moves the kinematic instrument bodies).
    /// Once its buffers are warm this allocates nothing — the simulator's
    /// physics thread runs it 500 times a second, and `tests/allocation.rs`
    /// counts. (rapier's own step allocates two small blocks per call inside
    /// its island solver and body set; that is rapier's.)
    pub fn step_tissue_into(&mut self, report: &mut StepReport) -> Result<(), SceneError> {
        if let Some(h) = &self.history {
            if (h.step_length() - self.dt).abs() > 1e-12 * self.dt {
                return Err(EngineError::Invalid(format!(
                    "the viscoelastic capsule was made for dt = {} s but the scene steps {} s",
                    h.step_length(),
                    self.dt
                ))
                .into());
            }
        }
        let mut target = std::mem::take(&mut self.target_poses);
        target.clone_from(&self.instruments.read().unwrap_or_else(|e| e.into_inner()));
        let mut start = std::mem::take(&mut self.last_poses);
        if start.len() != target.len() {
            start.clone_from(&target);
        }
        let substeps = target
            .iter()
            .zip(&start)
            .map(|(to, from)| ((to.pose.tip() - from.pose.tip()).length() / (0.5 * to.shape.size())).ceil() as usize)
            .max()
            .unwrap_or(1)
            .clamp(1, 1000);
        let mut solve = Ok(SolveReport::default());
        for k in 1..=substeps {
            let (t0, t1) = ((k - 1) as f64 / substeps as f64, k as f64 / substeps as f64);
            solve = self.advance(&start, &target, t0, t1, self.dt / substeps as f64, 0);
            if solve.is_err() {
                break;
            }
        }
        // After a failed step the tissue is where it was, so the next step
        // must sweep the instruments from the same start again.
        if solve.is_ok() {
            (self.last_poses, self.target_poses) = (target, start);
        } else {
            (self.last_poses, self.target_poses) = (start, target);
        }
        let solve = solve?;
        if let Some(h) = &self.history {
            h.commit(&self.x)?;
        }
        self.time += self.dt;
        let (grasp_force, _) = self.grasp_field.holding_force(&self.x);
        let slipped = grasp_force.length() > self.holding_limit;
        if slipped {
            self.release();
        }
        report.time = self.time;
        report.solve = solve;
        self.contact.reactions_into(&self.x, &mut report.reactions);
        self.friction.add_reactions(&self.x, &mut report.reactions);
        self.contact.contact_sets_into(&self.x, &mut report.contact_sets);
        report.grasp_force = grasp_force;
        report.slipped = slipped;
        Ok(())
    }
}
