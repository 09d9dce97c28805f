//! The grasper and its grasp: jaws that take hold of tissue surface points
//! and let go when the hold needs more than their limit.

use super::{SurfacePoint, TrocarPose};
use crate::engine::solver::{EngineError, ForceField, HessianSink, V3};
use glam::DVec3;

/// A grasper: two jaws of length `jaw_length` hinged at the tip end of the
/// shaft. Closing the jaws (jaw angle → 0) on tissue takes hold of the
/// capsule surface points (nodes, and triangle points where the organ
/// samples them, [`SurfacePoint`]) between them; the hold is a set of stiff
/// zero-length springs that move rigidly with the jaws ([`Grasp`]), and it
/// lets go — the tissue slips — once the force needed to hold it exceeds
/// `holding_limit` (N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grasper {
    pub pose: TrocarPose,
    pub jaw_length: f64,
    /// How far from the jaw axis tissue can be caught (mm): half the opening
    /// gap at full opening, about the jaw width.
    pub reach: f64,
    /// Jaw angle at or below which the jaws count as closed (rad).
    pub closed_below: f64,
    pub holding_limit: f64,
}

impl Grasper {
    /// A typical 5 mm laparoscopic grasper: 15 mm jaws, 3 mm reach, 10 N hold.
    pub fn laparoscopic(pose: TrocarPose) -> Self {
        Self { pose, jaw_length: 15.0, reach: 3.0, closed_below: 0.05, holding_limit: 10.0 }
    }

    pub fn is_closed(&self) -> bool {
        self.pose.jaw <= self.closed_below
    }

    /// Distance from `p` to the jaw axis segment (from the tip back along
    /// the shaft by `jaw_length`).
    fn distance_to_jaws(&self, p: DVec3) -> f64 {
        let tip = self.pose.tip();
        let back = -self.pose.direction;
        let t = (p - tip).dot(back).clamp(0.0, self.jaw_length);
        (p - (tip + back * t)).length()
    }

    /// The candidate points the closing jaws take hold of, with their
    /// positions in the jaw frame.
    pub fn catch(&self, x: &[V3], candidates: &[SurfacePoint]) -> Vec<Held> {
        let rot = self.pose.rotation();
        let tip = self.pose.tip();
        candidates
            .iter()
            .enumerate()
            .map(|(i, c)| (i, c.position(x)))
            .filter(|&(_, p)| self.distance_to_jaws(p) <= self.reach)
            .map(|(i, p)| Held { candidate: i, local: rot.inverse() * (p - tip) })
            .collect()
    }
}

/// One tissue point held by the jaws: candidate number `candidate` of the
/// [`Grasp`], at `local` in the jaw frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Held {
    pub candidate: usize,
    pub local: DVec3,
}

/// What a grasp holds, shared between the scene (which moves the jaws and
/// checks for slipping) and the force field inside the solver.
#[derive(Debug, Clone, Default)]
pub struct GraspState {
    pub held: Vec<Held>,
    /// The jaw pose the held points follow.
    pub pose: Option<TrocarPose>,
}

/// The grasp as a force field: `k/2 |p − (tip + R·local)|²` for each held
/// point `p`. Its stencils are all candidate points (the held set changes
/// between steps without rebuilding the solver's sparsity pattern).
pub struct Grasp {
    pub state: std::sync::Arc<std::sync::RwLock<GraspState>>,
    /// The points the jaws may take hold of ([`Held::candidate`] indexes them).
    pub candidates: Vec<SurfacePoint>,
    /// Spring stiffness per held point (N/mm).
    pub stiffness: f64,
}

impl Grasp {
    /// Calls `f(candidate, point, target)` for each held point with the
    /// point of the jaws it is held to. No allocation: the solver calls this
    /// at every evaluation.
    fn for_each_target(&self, mut f: impl FnMut(usize, &SurfacePoint, DVec3)) {
        let st = self.state.read().unwrap_or_else(|e| e.into_inner());
        let Some(pose) = st.pose else { return };
        let (rot, tip) = (pose.rotation(), pose.tip());
        for h in &st.held {
            if let Some(c) = self.candidates.get(h.candidate) {
                f(h.candidate, c, tip + rot * h.local);
            }
        }
    }

    /// Total force the held tissue pulls on the jaws with (N), and the
    /// number of held points.
    pub fn holding_force(&self, x: &[V3]) -> (DVec3, usize) {
        let (mut f, mut n) = (DVec3::ZERO, 0);
        self.for_each_target(|_, c, q| {
            f += (c.position(x) - q) * self.stiffness;
            n += 1;
        });
        (f, n)
    }
}

impl ForceField for Grasp {
    fn stencils(&self) -> Vec<Vec<usize>> {
        self.candidates.iter().map(|c| c.nodes().to_vec()).collect()
    }

    fn energy(&self, x: &[V3]) -> Result<f64, EngineError> {
        let mut e = 0.0;
        self.for_each_target(|_, c, q| e += 0.5 * self.stiffness * (c.position(x) - q).length_squared());
        Ok(e)
    }

    fn accumulate(&self, x: &[V3], grad: &mut [V3], mut hess: Option<&mut HessianSink>) -> Result<f64, EngineError> {
        let k = self.stiffness;
        let block = [k, 0.0, 0.0, 0.0, k, 0.0, 0.0, 0.0, k];
        let mut scratch = [0.0; 81];
        let mut e = 0.0;
        self.for_each_target(|i, c, q| {
            let d = c.position(x) - q;
            e += 0.5 * k * d.length_squared();
            c.add_gradient(grad, d * k);
            if let Some(h) = hess.as_deref_mut() {
                h.add_stencil(i, c.stencil_hessian(&block, &mut scratch));
            }
        });
        Ok(e)
    }
}
