//! Penalty contact between tissue surface points and instruments, and the
//! node penalty the static surroundings and plates share.

use super::tip::deepest_in;
use super::{dv, Instrument, InstrumentSet, SurfacePoint};
use crate::engine::solver::{EngineError, ForceField, HessianSink, V3};
use glam::DVec3;

/// Penalty contact between tissue surface points and instruments.
pub struct Contact {
    pub instruments: InstrumentSet,
    /// Tissue points that may touch an instrument (e.g. the capsule's nodes
    /// and points inside its triangles, [`surface_points`](super::surface_points)).
    pub points: Vec<SurfacePoint>,
    /// Penalty stiffness per point (N/mm).
    pub stiffness: f64,
}

/// Force and torque (about the tip) the tissue exerts on one instrument.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reaction {
    pub force: DVec3,
    pub torque: DVec3,
    /// Number of tissue surface points in contact.
    pub contacts: usize,
}

impl Contact {
    fn tools(&self) -> std::sync::RwLockReadGuard<'_, Vec<Instrument>> {
        // A poisoned lock only means a writer panicked mid-update; the poses
        // it holds are still whole values.
        self.instruments.read().unwrap_or_else(|e| e.into_inner())
    }

    /// The contact points (indices into `points`) touching each instrument.
    pub fn contact_sets(&self, x: &[V3]) -> Vec<Vec<usize>> {
        let mut out = vec![];
        self.contact_sets_into(x, &mut out);
        out
    }

    /// [`Contact::contact_sets`] into `out`, reusing its vectors (no
    /// allocation once they have grown to the contact sets' sizes).
    pub fn contact_sets_into(&self, x: &[V3], out: &mut Vec<Vec<usize>>) {
        let tools = self.tools();
        out.resize_with(tools.len(), Vec::new);
        out.iter_mut().for_each(Vec::clear);
        for (i, pt) in self.points.iter().enumerate() {
            if let Some((k, _)) = deepest_in(&tools, pt.position(x)) {
                out[k].push(i);
            }
        }
    }

    /// What each instrument feels at node positions `x`.
    pub fn reactions(&self, x: &[V3]) -> Vec<Reaction> {
        let mut out = vec![];
        self.reactions_into(x, &mut out);
        out
    }

    /// [`Contact::reactions`] into `out` (no allocation once it has one
    /// entry per instrument).
    pub fn reactions_into(&self, x: &[V3], out: &mut Vec<Reaction>) {
        let tools = self.tools();
        out.clear();
        out.resize(tools.len(), Reaction { force: DVec3::ZERO, torque: DVec3::ZERO, contacts: 0 });
        for pt in &self.points {
            let p = pt.position(x);
            if let Some((k, q)) = deepest_in(&tools, p) {
                // The point is pushed towards q; the instrument is pushed back.
                let f_tool = (p - q) * self.stiffness;
                let r = &mut out[k];
                r.force += f_tool;
                r.torque += (q - tools[k].pose.tip()).cross(f_tool);
                r.contacts += 1;
            }
        }
    }

    /// Energy, and gradient and Gauss–Newton Hessian when asked, of the
    /// penalty over all points.
    fn penalty(&self, x: &[V3], mut grad: Option<&mut [V3]>, mut hess: Option<&mut HessianSink>) -> f64 {
        let tools = self.tools();
        let k = self.stiffness;
        let mut scratch = [0.0; 81];
        let mut e = 0.0;
        for (stencil, pt) in self.points.iter().enumerate() {
            let p = pt.position(x);
            let Some((_, q)) = deepest_in(&tools, p) else { continue };
            let d = p - q;
            e += 0.5 * k * d.length_squared();
            if let Some(g) = grad.as_deref_mut() {
                pt.add_gradient(g, d * k);
            }
            if let (Some(h), Some(nrm)) = (hess.as_deref_mut(), d.try_normalize()) {
                let block: [f64; 9] = std::array::from_fn(|ij| k * nrm[ij / 3] * nrm[ij % 3]);
                h.add_stencil(stencil, pt.stencil_hessian(&block, &mut scratch));
            }
        }
        e
    }
}

/// The penalty energy, gradient and Gauss–Newton Hessian of nodes pushed
/// out of shapes: `closest(p)` is the surface point a penetrating node must
/// return to (None when outside). Used by the static surroundings and the
/// compression plates (node contact; instruments use [`Contact`]).
pub(crate) fn penalty_accumulate(
    nodes: &[usize],
    x: &[V3],
    grad: &mut [V3],
    mut hess: Option<&mut HessianSink>,
    k: f64,
    closest: impl Fn(DVec3) -> Option<DVec3>,
) -> f64 {
    let mut e = 0.0;
    for (stencil, &n) in nodes.iter().enumerate() {
        let p = dv(x[n]);
        let Some(q) = closest(p) else { continue };
        let d = p - q;
        e += 0.5 * k * d.length_squared();
        for i in 0..3 {
            grad[n][i] += k * d[i];
        }
        if let (Some(h), Some(nrm)) = (hess.as_deref_mut(), d.try_normalize()) {
            let block: [f64; 9] = std::array::from_fn(|ij| k * nrm[ij / 3] * nrm[ij % 3]);
            h.add_stencil(stencil, &block);
        }
    }
    e
}

/// Penalty energy only (line search).
pub(crate) fn penalty_energy(nodes: &[usize], x: &[V3], k: f64, closest: impl Fn(DVec3) -> Option<DVec3>) -> f64 {
    nodes.iter().filter_map(|&n| closest(dv(x[n])).map(|q| 0.5 * k * (dv(x[n]) - q).length_squared())).sum()
}

impl ForceField for Contact {
    fn stencils(&self) -> Vec<Vec<usize>> {
        self.points.iter().map(|p| p.nodes().to_vec()).collect()
    }

    fn energy(&self, x: &[V3]) -> Result<f64, EngineError> {
        Ok(self.penalty(x, None, None))
    }

    fn accumulate(&self, x: &[V3], grad: &mut [V3], hess: Option<&mut HessianSink>) -> Result<f64, EngineError> {
        Ok(self.penalty(x, Some(grad), hess))
    }

    /// A point's term is non-zero only while it touches an instrument: the
    /// solver corrects a reused factor for points that came or went
    /// (`engine::solver`'s low-rank correction) instead of refactorising.
    fn low_rank(&self) -> bool {
        true
    }
}
