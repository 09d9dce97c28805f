//! The spleen scene: the bundled organ (or a loaded one) as a soft body —
//! capsule membrane on its surface, Demiray interior tetrahedra, hilum
//! attachment springs — probed by instruments.

use crate::engine::capsule::Capsule;
use crate::engine::interior::{Demiray3d, Interior};
use crate::engine::mesh::TriMesh;
use crate::engine::organ::{
    generate_spleen, normalise, spleen_tets, tetrahedralize, OrganError, TetMesh, SPLEEN_CAPSULE_FREQUENCY,
};
use crate::engine::solver::{Anchors, EngineError, NewtonOptions, SolveReport, TissueSystem, V3};
use crate::engine::viscous::{Prony, Viscous};
use crate::math::tet_volume_of;
use crate::mechanics::material::MembraneLaw;
use crate::sim::instrument::{
    edge_points, instrument_set, node_points, surface_points, Contact, Friction, Grasp, GraspState, Instrument,
    InstrumentSet, Reaction, SurfacePoint, TipShape, TrocarPose, TISSUE_FRICTION,
};
use glam::DVec3;

mod simulation;
pub use simulation::{CommitStep, SceneSetup, Simulation, StepReport};

/// Density of spleen tissue (kg/mm³), ≈ 1.05 g/cm³.
pub const DENSITY: f64 = 1.05e-6;

/// How the organ is held: springs on the boundary nodes near the hilum.
#[derive(Debug, Clone, Copy)]
pub struct Attachment {
    /// Nodes within this distance (mm) of the hilum centre are attached.
    pub radius: f64,
    /// Spring stiffness per attached node (N/mm).
    pub stiffness: f64,
}

impl Default for Attachment {
    fn default() -> Self {
        Self { radius: 25.0, stiffness: 0.5 }
    }
}

/// A soft organ ready to simulate.
pub struct OrganBody {
    pub tets: TetMesh,
    /// Lumped node masses (kg).
    pub mass: Vec<f64>,
    /// Attached (hilum) nodes.
    pub attached: Vec<usize>,
    /// Nodes on the capsule (candidates for instrument contact).
    pub surface_nodes: Vec<usize>,
    /// Where instruments touch the capsule (see [`ContactSampling`]).
    pub contact_sampling: ContactSampling,
}

/// Where instrument contact acts on an organ's capsule.
///
/// With contact on the nodes only, a tip pressed deep into a capsule whose
/// triangles are not much smaller than the tip goes through the net of
/// nodes: the 10 mm ball did from 5–7 mm on the 8 mm lattice. Points inside
/// the triangles hold it past the seed's 16 mm (tested), at a price: more
/// points enter and leave contact as a tip moves. The reused factorisation
/// takes the points that came or went in by a low-rank correction
/// ([`crate::engine::solver::low_rank`]), so what remains of the price is
/// mostly the points' evaluation: on the default graded spleen edge
/// sampling runs at about two thirds of node sampling's step rate
/// (`engine_figures quick organs contact=edges|nodes`, README "Engine
/// speed"). The simulator samples edges (`SceneConfig::contact_sampling`):
/// on the graded spleen the 10 mm ball stays out at 16 mm
/// (`tests/graded_contact.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ContactSampling {
    /// The capsule's nodes.
    #[default]
    Nodes,
    /// The nodes and [`crate::sim::instrument::TRIANGLE_POINTS`] in each capsule triangle.
    Triangles,
    /// The nodes and the midpoint of each capsule edge
    /// ([`crate::sim::instrument::edge_points`]): the vertices of the
    /// capsule's 1-to-4 subdivision, as dense as the triangle points near
    /// a node but 4 V points of two nodes instead of 7 V of three (the
    /// simulator's choice on the graded capsule; `tests/graded_contact.rs`
    /// holds a 10 mm ball out at 16 mm with it).
    Edges,
}

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error(transparent)]
    Organ(#[from] OrganError),
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error(
        "{path}: the organ would be {extent_mm:.1} mm long in {units} (allowed {lo} … {hi} mm); give --units or \
         --length-mm",
        lo = crate::sim::organ_source::MIN_ORGAN_MM,
        hi = crate::sim::organ_source::MAX_ORGAN_MM
    )]
    Size { path: String, extent_mm: f64, units: String },
    #[error("--length-mm {0} is not a positive finite length")]
    Length(f64),
    #[error(
        "the attachment at {centre:?} mm (simulator frame) with radius {radius} mm holds {nodes} capsule nodes \
         (need at least 3): move --attach onto the surface or raise --attach-radius"
    )]
    Attachment { centre: [f64; 3], radius: f64, nodes: usize },
}

impl OrganBody {
    /// The bundled spleen (about 110 mm long), tetrahedralised at `spacing` mm.
    pub fn bundled_spleen(surface_resolution: usize, spacing: f64, attachment: Attachment) -> Result<Self, SceneError> {
        let mut surface = generate_spleen(surface_resolution);
        normalise(&mut surface, Some(110.0));
        Self::from_surface(&surface, spacing, attachment)
    }

    /// The default organ of the spleen scene: the bundled spleen (110 mm)
    /// meshed by [`spleen_tets`], graded towards the capsule, with a capsule
    /// grid of `frequency` (`10 f² + 2` capsule nodes; the default
    /// [`SPLEEN_CAPSULE_FREQUENCY`] = 10 gives 1,002 capsule nodes and 4,000
    /// tetrahedra on 1,255 nodes).
    pub fn graded_spleen(frequency: usize, attachment: Attachment) -> Result<Self, SceneError> {
        Ok(Self::from_tets(spleen_tets(frequency, 110.0)?, attachment))
    }

    /// [`OrganBody::graded_spleen`] at the default capsule resolution.
    pub fn default_spleen(attachment: Attachment) -> Result<Self, SceneError> {
        Self::graded_spleen(SPLEEN_CAPSULE_FREQUENCY, attachment)
    }

    /// Any closed organ surface (mm), tetrahedralised at `spacing` mm; the
    /// hilum is taken at the middle of the lowest (−z) face.
    pub fn from_surface(surface: &TriMesh, spacing: f64, attachment: Attachment) -> Result<Self, SceneError> {
        Ok(Self::from_tets(tetrahedralize(surface, spacing)?, attachment))
    }

    /// An organ from its tetrahedral mesh (mm): lumped masses, capsule nodes,
    /// hilum attachment (the middle of the lowest (−z) face).
    pub fn from_tets(tets: TetMesh, attachment: Attachment) -> Self {
        let mut organ = Self::unattached(tets);
        let z_min = organ.surface_nodes.iter().map(|&n| organ.tets.vertices[n][2]).fold(f64::MAX, f64::min);
        organ.attach_at([0.0, 0.0, z_min], attachment.radius);
        organ
    }

    /// An organ from its tetrahedral mesh (mm) attached round `hilum`, or
    /// where [`OrganBody::hilum_point`] puts it for a loaded organ of any
    /// shape (see [`crate::sim::organ_source::hilum_rule`]).
    pub fn from_tets_attached_at(tets: TetMesh, attachment: Attachment, hilum: Option<V3>) -> Self {
        let mut organ = Self::unattached(tets);
        let hilum = hilum.unwrap_or_else(|| organ.hilum_point(attachment.radius));
        organ.attach_at(hilum, attachment.radius);
        organ
    }

    fn unattached(tets: TetMesh) -> Self {
        let mut mass = vec![0.0; tets.vertices.len()];
        for t in &tets.tets {
            let v = tet_volume_of(&tets.vertices, *t);
            for &n in t {
                mass[n] += DENSITY * v / 4.0;
            }
        }
        let mut surface_nodes: Vec<usize> = tets.boundary.iter().flatten().copied().collect();
        surface_nodes.sort_unstable();
        surface_nodes.dedup();
        Self { tets, mass, attached: vec![], surface_nodes, contact_sampling: ContactSampling::Nodes }
    }

    /// Attaches the capsule nodes within `radius` mm of `hilum`.
    fn attach_at(&mut self, hilum: V3, radius: f64) {
        let x = &self.tets.vertices;
        self.attached = self
            .surface_nodes
            .iter()
            .copied()
            .filter(|&n| (DVec3::from_array(x[n]) - DVec3::from_array(hilum)).length() < radius)
            .collect();
    }

    /// The hilum of a loaded organ: the lowest capsule node within
    /// `radius` mm of the vertical axis through the centre of the capsule's
    /// box (the lowest capsule node when none is that close).
    pub fn hilum_point(&self, radius: f64) -> V3 {
        let x = &self.tets.vertices;
        let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
        for &n in &self.surface_nodes {
            for a in 0..2 {
                lo[a] = lo[a].min(x[n][a]);
                hi[a] = hi[a].max(x[n][a]);
            }
        }
        let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
        let lowest = |near: bool| {
            self.surface_nodes
                .iter()
                .copied()
                .filter(|&n| !near || (x[n][0] - centre[0]).hypot(x[n][1] - centre[1]) < radius)
                .min_by(|&a, &b| x[a][2].total_cmp(&x[b][2]))
        };
        lowest(true).or_else(|| lowest(false)).map(|n| x[n]).unwrap_or([0.0; 3])
    }

    /// The organ with instrument contact sampled as `sampling`.
    pub fn with_contact_sampling(mut self, sampling: ContactSampling) -> Self {
        self.contact_sampling = sampling;
        self
    }

    /// The highest capsule node (rest position) within `within` mm of
    /// `(x, y)` in both coordinates: where a probe coming from above lands.
    pub fn top_node_near(&self, x: f64, y: f64, within: f64) -> Option<usize> {
        let rest = &self.tets.vertices;
        self.surface_nodes
            .iter()
            .copied()
            .filter(|&k| (rest[k][0] - x).abs() < within && (rest[k][1] - y).abs() < within)
            .max_by(|&a, &b| rest[a][2].total_cmp(&rest[b][2]))
    }

    /// Where instruments touch the organ: the capsule's nodes, and with
    /// [`ContactSampling::Triangles`] points inside its triangles
    /// ([`surface_points`]).
    pub fn contact_points(&self) -> Vec<SurfacePoint> {
        match self.contact_sampling {
            ContactSampling::Nodes => node_points(&self.surface_nodes),
            ContactSampling::Triangles => surface_points(&self.surface_nodes, &self.tets.boundary),
            ContactSampling::Edges => edge_points(&self.surface_nodes, &self.tets.boundary),
        }
    }

    /// Instrument contact on [`OrganBody::contact_points`] with penalty
    /// `stiffness` per capsule node (N/mm), shared among the points: each
    /// point gets `stiffness × nodes / Σ_points Σ_i wᵢ²`, so a patch of
    /// capsule pressed flat has the same contact stiffness on its nodes as
    /// with node contact (about a quarter each on a closed triangulation;
    /// exactly `stiffness` with node contact). Why: four times the penalty
    /// would only stiffen the solve (twice the refactorisations as contact
    /// changes) for a penetration already a small fraction of a millimetre.
    pub fn contact(&self, instruments: InstrumentSet, stiffness: f64) -> Contact {
        let points = self.contact_points();
        let weight: f64 = points.iter().map(SurfacePoint::weight_squared).sum();
        let share = self.surface_nodes.len() as f64 / weight.max(1.0);
        Contact { instruments, points, stiffness: stiffness * share }
    }

    pub fn capsule_mesh(&self) -> TriMesh {
        TriMesh { vertices: self.tets.vertices.clone(), triangles: self.tets.boundary.clone() }
    }
}

/// The organ's force fields with the given instruments, as a [`TissueSystem`]
/// (frictionless contact; [`SceneFields`] with a `friction` adds friction).
/// (One argument per force field of the scene: grouping them would only hide
/// which fields a caller is switching on.)
#[allow(clippy::too_many_arguments)]
pub fn system<'l, L: MembraneLaw + ?Sized>(
    organ: &OrganBody,
    capsule_law: &'l L,
    interior: Demiray3d,
    attachment: Attachment,
    instruments: InstrumentSet,
    contact_stiffness: f64,
    grasp: Option<std::sync::Arc<std::sync::RwLock<GraspState>>>,
    extra: Vec<Box<dyn crate::engine::solver::ForceField + 'l>>,
) -> Result<TissueSystem<'l>, SceneError> {
    SceneFields {
        organ,
        capsule_law,
        interior,
        attachment,
        instruments,
        contact_stiffness,
        grasp,
        friction: None,
        extra,
    }
    .system()
}

/// Instrument friction for the organ's capsule nodes, matching the contact
/// of [`system`] (coefficient `coefficient`, e.g. [`TISSUE_FRICTION`]). Keep
/// a clone to call [`Friction::update`] after each step.
pub fn friction(organ: &OrganBody, instruments: InstrumentSet, contact_stiffness: f64, coefficient: f64) -> Friction {
    let contact = organ.contact(instruments, contact_stiffness);
    Friction::new(&contact, coefficient)
}

/// The force fields of [`system`], with instrument friction where `friction`
/// is given (see [`friction`]).
pub struct SceneFields<'a, 'l, L: MembraneLaw + ?Sized> {
    pub organ: &'a OrganBody,
    pub capsule_law: &'l L,
    pub interior: Demiray3d,
    pub attachment: Attachment,
    pub instruments: InstrumentSet,
    pub contact_stiffness: f64,
    pub grasp: Option<std::sync::Arc<std::sync::RwLock<GraspState>>>,
    pub friction: Option<Friction>,
    pub extra: Vec<Box<dyn crate::engine::solver::ForceField + 'l>>,
}

/// A capsule made quasi-linearly viscoelastic ([`Viscous`]), shared between
/// the solver (which evaluates it) and the scene (which advances its
/// history after each step).
pub type ViscousCapsule<'l, L> = std::sync::Arc<Viscous<Capsule<'l, L>>>;

impl<'l, L: MembraneLaw + ?Sized> SceneFields<'_, 'l, L> {
    /// The fields as a [`TissueSystem`] with the capsule `viscous` in place
    /// of the elastic one.
    pub fn system_with(self, viscous: ViscousCapsule<'l, L>) -> Result<TissueSystem<'l>, SceneError> {
        self.build(Some(Box::new(viscous)))
    }

    /// The fields as a [`TissueSystem`].
    pub fn system(self) -> Result<TissueSystem<'l>, SceneError> {
        self.build(None)
    }

    fn build(
        self,
        capsule: Option<Box<dyn crate::engine::solver::ForceField + 'l>>,
    ) -> Result<TissueSystem<'l>, SceneError> {
        let Self { organ, capsule_law, interior, attachment, instruments, contact_stiffness, grasp, friction, extra } =
            self;
        let capsule = match capsule {
            Some(c) => c,
            None => Box::new(Capsule::new(capsule_law, &organ.capsule_mesh()).map_err(EngineError::from)?),
        };
        let inside = Interior::new(interior, &organ.tets.vertices, &organ.tets.tets).map_err(EngineError::from)?;
        let anchors = Anchors {
            nodes: organ.attached.clone(),
            points: organ.attached.iter().map(|&n| organ.tets.vertices[n]).collect(),
            stiffness: attachment.stiffness,
        };
        let contact = organ.contact(instruments, contact_stiffness);
        // The jaws hold the same points contact pushes, at the same share.
        let hold = grasp_stiffness(contact.stiffness);
        let fixed = vec![false; organ.tets.vertices.len()];
        let mut fields: Vec<Box<dyn crate::engine::solver::ForceField + 'l>> =
            vec![capsule, Box::new(inside), Box::new(anchors), Box::new(contact)];
        if let Some(f) = friction {
            fields.push(Box::new(f));
        }
        if let Some(state) = grasp {
            fields.push(Box::new(Grasp { state, candidates: organ.contact_points(), stiffness: hold }));
        }
        fields.extend(extra);
        Ok(TissueSystem::new(&fixed, fields)?)
    }
}

/// Penalty stiffness of instrument contact (N/mm per node): stiff against
/// the capsule's modulus so that penetration stays a small fraction of a mm.
pub fn contact_stiffness<L: MembraneLaw + ?Sized>(capsule_law: &L) -> f64 {
    500.0 * capsule_law.modulus().max(1e-3)
}

/// Stiffness of the jaws' hold on each grasped node (N/mm): firmer than
/// contact, so the held tissue lags the jaws by well under a millimetre.
pub fn grasp_stiffness(contact_stiffness: f64) -> f64 {
    5.0 * contact_stiffness
}

/// Quasi-static probe of the organ: equilibrium with `instruments` in place
/// (gravity off), returning the positions, the solve report and what each
/// instrument feels.
pub fn probe_static<L: MembraneLaw + ?Sized>(
    organ: &OrganBody,
    capsule_law: &L,
    interior: Demiray3d,
    attachment: Attachment,
    instruments: Vec<Instrument>,
    x: &mut [V3],
) -> Result<(SolveReport, Vec<Reaction>), SceneError> {
    // One step of a press that stays where it is.
    press_static(organ, capsule_law, interior, attachment, |_| instruments.clone(), (0.0, 0.0), 1e-6, x)
}

/// Largest depth step (mm) of [`press_static`]'s continuation.
pub const PRESS_STEP_MM: f64 = 1.0;

/// A quasi-static press: equilibria (gravity off) with the instruments at
/// `tools_at(d)` for depths `d` from `from` to `to` in steps of at most
/// [`PRESS_STEP_MM`], starting from positions `x` (in equilibrium at
/// `from`). Returns the last solve and what each instrument feels at `to`.
///
/// Why a continuation rather than one solve at `to`: a tip placed deep in
/// the undeformed organ has capsule points inside it whose nearest way out
/// is *through* the tip, so one solve can wrap the capsule round the far
/// side of the tip. Pressed in steps, every point enters the tip from the
/// side it touched first. Intermediate equilibria are solved to 1e-4 N
/// (they only carry the state forward), the last to `force_tol`.
#[allow(clippy::too_many_arguments)]
pub fn press_static<L: MembraneLaw + ?Sized>(
    organ: &OrganBody,
    capsule_law: &L,
    interior: Demiray3d,
    attachment: Attachment,
    tools_at: impl Fn(f64) -> Vec<Instrument>,
    (from, to): (f64, f64),
    force_tol: f64,
    x: &mut [V3],
) -> Result<(SolveReport, Vec<Reaction>), SceneError> {
    let k = contact_stiffness(capsule_law);
    let set = instrument_set(tools_at(from));
    let contact = organ.contact(set.clone(), k);
    let mut sys = system(organ, capsule_law, interior, attachment, set.clone(), k, None, vec![])?;
    let steps = ((to - from).abs() / PRESS_STEP_MM).ceil().max(1.0) as usize;
    let mut report = None;
    for i in 1..=steps {
        let d = from + (to - from) * i as f64 / steps as f64;
        *set.write().unwrap_or_else(|e| e.into_inner()) = tools_at(d);
        let tol = if i == steps { force_tol } else { force_tol.max(1e-4) };
        report = Some(sys.equilibrate(x, NewtonOptions { force_tol: tol, max_iterations: 200 })?);
    }
    Ok((report.expect("at least one step"), contact.reactions(x)))
}

/// Whether `point` is inside the closed surface `triangles` at positions
/// `x`: its generalised winding number, the solid angle the surface
/// subtends at it over 4π, is above ½ in magnitude (either orientation).
/// Each triangle's solid angle `Ω` with corners `a, b, c` relative to the
/// point is `tan(Ω/2) = a·(b×c) / (|a||b||c| + (a·b)|c| + (a·c)|b| + (b·c)|a|)`
/// (van Oosterom and Strackee, IEEE Trans. Biomed. Eng. 30 (1983) 125).
/// The sum is exactly ±1 inside and 0 outside a closed surface, and stays
/// meaningful where the surface folds or touches itself, which is why it is
/// used to tell that an instrument has pushed through the capsule.
pub fn encloses(x: &[V3], triangles: &[[usize; 3]], point: DVec3) -> bool {
    let solid: f64 = triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|n| DVec3::from_array(x[n]) - point);
            let (la, lb, lc) = (a.length(), b.length(), c.length());
            2.0 * a.dot(b.cross(c)).atan2(la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la)
        })
        .sum();
    (solid / (4.0 * std::f64::consts::PI)).abs() > 0.5
}

/// The engine's speed scenario, shared by `benches/engine.rs` and
/// `examples/engine_figures.rs`: the organ with a 10 mm ball probe above
/// its top node (near the vertical axis), oscillating 2 ± 1.5 mm deep at
/// 1 Hz, instrument friction on, started from static equilibrium with the
/// probe 2 mm in, stepped at dt = 2 ms with damping 5/s and no gravity.
pub struct OscillatingProbe<'l> {
    pub system: TissueSystem<'l>,
    pub x: Vec<V3>,
    pub v: Vec<V3>,
    mass: Vec<f64>,
    contact: Contact,
    friction: Friction,
    top: glam::DVec3,
    /// Simulated time (s).
    pub time: f64,
    pub dt: f64,
}

impl<'l> OscillatingProbe<'l> {
    const RADIUS: f64 = 10.0;

    fn probe(top: glam::DVec3, time: f64) -> Instrument {
        let depth = 2.0 + 1.5 * (2.0 * std::f64::consts::PI * time).sin();
        Instrument { shape: TipShape::BallProbe { radius: Self::RADIUS }, pose: TrocarPose::above(top, depth) }
    }

    pub fn new<L: MembraneLaw + ?Sized>(
        organ: &OrganBody,
        capsule_law: &'l L,
        interior: Demiray3d,
        attachment: Attachment,
    ) -> Result<Self, SceneError> {
        let top = organ
            .top_node_near(0.0, 0.0, 8.0)
            .ok_or_else(|| EngineError::Invalid("no capsule node within 8 mm of the vertical axis".into()))?;
        let top = glam::DVec3::from_array(organ.tets.vertices[top]);
        let instruments = instrument_set(vec![Self::probe(top, 0.0)]);
        let k = contact_stiffness(capsule_law);
        let friction = friction(organ, instruments.clone(), k, TISSUE_FRICTION);
        let mut system = SceneFields {
            organ,
            capsule_law,
            interior,
            attachment,
            instruments: instruments.clone(),
            contact_stiffness: k,
            grasp: None,
            friction: Some(friction.clone()),
            extra: vec![],
        }
        .system()?;
        let mut x = organ.tets.vertices.clone();
        system.equilibrate(&mut x, NewtonOptions { force_tol: 1e-6, max_iterations: 100 })?;
        friction.update(&x);
        let v = vec![[0.0; 3]; x.len()];
        let contact = organ.contact(instruments, k);
        Ok(Self { system, x, v, mass: organ.mass.clone(), contact, friction, top, time: 0.0, dt: 0.002 })
    }

    /// One time step with the probe moved to its pose at the step's end.
    pub fn step(&mut self, newton: NewtonOptions) -> Result<SolveReport, SceneError> {
        self.time += self.dt;
        let probe = Self::probe(self.top, self.time);
        self.contact.instruments.write().unwrap_or_else(|e| e.into_inner())[0] = probe;
        let r = self.system.step(&mut self.x, &mut self.v, &self.mass, self.dt, [0.0; 3], 5.0, newton)?;
        self.friction.update(&self.x);
        Ok(r)
    }

    /// Capsule nodes touching the probe now.
    pub fn contacts(&self) -> usize {
        self.contact.reactions(&self.x)[0].contacts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The winding number of a closed tetrahedron's surface: inside 1, outside
    /// 0, whichever way its faces are oriented; and the same for the bundled
    /// spleen's capsule at its centre and beside it.
    #[test]
    fn encloses_tells_inside_from_outside() {
        let x = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let outward = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
        let inward = outward.map(|[a, b, c]| [a, c, b]);
        for faces in [outward, inward] {
            assert!(encloses(&x, &faces, DVec3::splat(0.2)));
            assert!(!encloses(&x, &faces, DVec3::splat(0.4)), "beyond the slanted face");
            assert!(!encloses(&x, &faces, DVec3::new(-0.1, 0.2, 0.2)));
        }
        let organ = OrganBody::bundled_spleen(4, 8.0, Attachment::default()).unwrap();
        let (x, tris) = (&organ.tets.vertices, &organ.tets.boundary);
        let n = x.len() as f64;
        let centre = x.iter().fold(DVec3::ZERO, |a, p| a + DVec3::from_array(*p)) / n;
        assert!(encloses(x, tris, centre));
        assert!(!encloses(x, tris, centre + DVec3::X * 200.0));
    }
}
