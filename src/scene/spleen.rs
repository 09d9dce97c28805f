//! The spleen scene: the bundled organ (or a loaded one) as a soft body —
//! capsule membrane on its surface, Demiray interior tetrahedra, hilum
//! attachment springs — probed by instruments.

use crate::instrument::{instrument_set, Contact, Grasp, GraspState, Instrument, InstrumentSet, Reaction};
use crate::material::MembraneLaw;
use crate::tissue::capsule::Capsule;
use crate::tissue::interior::{Demiray3d, Interior};
use crate::tissue::mesh::TriMesh;
use crate::tissue::organ::{generate_spleen, normalise, tetrahedralize, OrganError, TetMesh};
use crate::tissue::solver::{Anchors, EngineError, NewtonOptions, SolveReport, System, V3};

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
pub struct Organ {
    pub tets: TetMesh,
    /// Lumped node masses (kg).
    pub mass: Vec<f64>,
    /// Attached (hilum) nodes.
    pub attached: Vec<usize>,
    /// Nodes on the capsule (candidates for instrument contact).
    pub surface_nodes: Vec<usize>,
}

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error(transparent)]
    Organ(#[from] OrganError),
    #[error(transparent)]
    Engine(#[from] EngineError),
}

impl Organ {
    /// The bundled spleen (about 110 mm long), tetrahedralised at `spacing` mm.
    pub fn bundled_spleen(surface_resolution: usize, spacing: f64, attachment: Attachment) -> Result<Self, SceneError> {
        let mut surface = generate_spleen(surface_resolution);
        normalise(&mut surface, Some(110.0));
        Self::from_surface(&surface, spacing, attachment)
    }

    /// Any closed organ surface (mm), tetrahedralised at `spacing` mm; the
    /// hilum is taken at the middle of the lowest (−z) face.
    pub fn from_surface(surface: &TriMesh, spacing: f64, attachment: Attachment) -> Result<Self, SceneError> {
        let tets = tetrahedralize(surface, spacing)?;
        let mut mass = vec![0.0; tets.vertices.len()];
        for t in &tets.tets {
            let v = tet_volume(&tets.vertices, t);
            for &n in t {
                mass[n] += DENSITY * v / 4.0;
            }
        }
        let mut surface_nodes: Vec<usize> = tets.boundary.iter().flatten().copied().collect();
        surface_nodes.sort_unstable();
        surface_nodes.dedup();
        let z_min = surface_nodes.iter().map(|&n| tets.vertices[n][2]).fold(f64::MAX, f64::min);
        let hilum = [0.0, 0.0, z_min];
        let attached = surface_nodes
            .iter()
            .copied()
            .filter(|&n| {
                let p = tets.vertices[n];
                ((p[0] - hilum[0]).powi(2) + (p[1] - hilum[1]).powi(2) + (p[2] - hilum[2]).powi(2)).sqrt()
                    < attachment.radius
            })
            .collect();
        Ok(Self { tets, mass, attached, surface_nodes })
    }

    pub fn capsule_mesh(&self) -> TriMesh {
        TriMesh { vertices: self.tets.vertices.clone(), triangles: self.tets.boundary.clone() }
    }
}

fn tet_volume(x: &[V3], t: &[usize; 4]) -> f64 {
    let (a, b, c, d) = (x[t[0]], x[t[1]], x[t[2]], x[t[3]]);
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let w = [d[0] - a[0], d[1] - a[1], d[2] - a[2]];
    (u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) + u[2] * (v[0] * w[1] - v[1] * w[0])) / 6.0
}

/// The organ's force fields with the given instruments, as a [`System`].
pub fn system<'l, L: MembraneLaw + ?Sized>(
    organ: &Organ,
    capsule_law: &'l L,
    interior: Demiray3d,
    attachment: Attachment,
    instruments: InstrumentSet,
    contact_stiffness: f64,
    grasp: Option<std::sync::Arc<std::sync::RwLock<GraspState>>>,
) -> Result<System<'l>, SceneError> {
    let capsule = Capsule::new(capsule_law, &organ.capsule_mesh()).map_err(EngineError::from)?;
    let inside = Interior::new(interior, &organ.tets.vertices, &organ.tets.tets).map_err(EngineError::from)?;
    let anchors = Anchors {
        nodes: organ.attached.clone(),
        points: organ.attached.iter().map(|&n| organ.tets.vertices[n]).collect(),
        stiffness: attachment.stiffness,
    };
    let contact = Contact { instruments, nodes: organ.surface_nodes.clone(), stiffness: contact_stiffness };
    let fixed = vec![false; organ.tets.vertices.len()];
    let mut fields: Vec<Box<dyn crate::tissue::solver::ForceField + 'l>> =
        vec![Box::new(capsule), Box::new(inside), Box::new(anchors), Box::new(contact)];
    if let Some(state) = grasp {
        fields.push(Box::new(Grasp {
            state,
            candidates: organ.surface_nodes.clone(),
            stiffness: grasp_stiffness(contact_stiffness),
        }));
    }
    Ok(System::new(&fixed, fields)?)
}

/// Penalty stiffness of instrument contact (N/mm per node): stiff against
/// the capsule's modulus so that penetration stays a small fraction of a mm.
pub fn contact_stiffness<L: MembraneLaw + ?Sized>(capsule_law: &L) -> f64 {
    50.0 * capsule_law.modulus().max(1e-3)
}

/// Stiffness of the jaws' hold on each grasped node (N/mm): firmer than
/// contact, so the held tissue lags the jaws by well under a millimetre.
pub fn grasp_stiffness(contact_stiffness: f64) -> f64 {
    20.0 * contact_stiffness
}

/// Quasi-static probe of the organ: equilibrium with `instruments` in place
/// (gravity off), returning the positions, the solve report and what each
/// instrument feels.
pub fn probe_static<L: MembraneLaw + ?Sized>(
    organ: &Organ,
    capsule_law: &L,
    interior: Demiray3d,
    attachment: Attachment,
    instruments: Vec<Instrument>,
    x: &mut [V3],
) -> Result<(SolveReport, Vec<Reaction>), SceneError> {
    let k = contact_stiffness(capsule_law);
    let set = instrument_set(instruments);
    let contact = Contact { instruments: set.clone(), nodes: organ.surface_nodes.clone(), stiffness: k };
    let mut sys = system(organ, capsule_law, interior, attachment, set, k, None)?;
    let report = sys.equilibrate(x, NewtonOptions { force_tol: 1e-6, max_iterations: 200 })?;
    Ok((report, contact.reactions(x)))
}
