//! Regularised Coulomb friction between tissue surface points and
//! instruments (lagged anchors, normals and normal forces).

use super::tip::deepest_in;
use super::{Contact, Instrument, InstrumentSet, Reaction, SurfacePoint};
use crate::engine::solver::{EngineError, ForceField, HessianSink, V3};
use glam::DVec3;

/// Coulomb friction coefficient of a wet instrument on the capsule (serosa
/// on steel, lubricated by peritoneal fluid): measured values are about
/// 0.05–0.3; 0.2 is the default.
pub const TISSUE_FRICTION: f64 = 0.2;

/// Where one contact point sticks to an instrument: a point fixed in the
/// instrument's frame, the contact normal (world) and the normal force that
/// bounds the friction (both lagged: taken at the end of the last step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stick {
    pub tool: usize,
    /// The anchor in the tool frame (relative to the tip, rotated back).
    pub local: DVec3,
    pub normal: DVec3,
    /// Normal force (N) at the last update.
    pub normal_force: f64,
}

/// Regularised Coulomb friction between tissue surface points and instruments, the
/// tangential partner of [`Contact`].
///
/// Each point in contact sticks to its anchor on the instrument with a
/// tangential spring of stiffness `k_t`; the spring force is capped at the
/// Coulomb limit `μ f_n`, beyond which the point slides. Within one implicit
/// step the anchor (in the instrument frame, so it moves with the tool), the
/// normal `n` and the normal force `f_n` are held at their values from the
/// end of the previous step (a lagged, "semi-implicit" friction as in
/// incremental-potential contact, Li et al. 2020, §5), so the friction is the
/// gradient of a potential of the tangential offset `d = (I − n nᵀ)(x − a)`
/// with slip radius `r = μ f_n / k_t`:
/// `E = k_t |d|²/2` for `|d| ≤ r` (stick), `E = k_t r (|d| − r/2)` beyond
/// (slip: constant force `μ f_n`). It is C¹ and convex, so Newton and the
/// line search treat it like any other energy, and the solve stays
/// energy-consistent. After each step [`Friction::update`] moves anchors of
/// sliding points back to the slip radius (the stick point slides along),
/// anchors new contacts and drops points that left every instrument.
pub struct Friction {
    pub instruments: InstrumentSet,
    pub points: Vec<SurfacePoint>,
    /// Normal penalty stiffness of the matching [`Contact`] (N/mm): normal
    /// forces are `stiffness × penetration`.
    pub stiffness: f64,
    /// Tangential stick stiffness (N/mm).
    pub tangential_stiffness: f64,
    pub coefficient: f64,
    /// One entry per point of `points`; shared with clones of this field.
    state: std::sync::Arc<std::sync::RwLock<Vec<Option<Stick>>>>,
}

impl Clone for Friction {
    /// A handle on the same stick state (the scene keeps one to update the
    /// anchors after each step while the solver owns the other).
    fn clone(&self) -> Self {
        Self {
            instruments: self.instruments.clone(),
            points: self.points.clone(),
            stiffness: self.stiffness,
            tangential_stiffness: self.tangential_stiffness,
            coefficient: self.coefficient,
            state: self.state.clone(),
        }
    }
}

/// Tangential offset, energy, gradient and Hessian of one stuck node.
pub(super) struct FrictionTerm {
    pub(super) energy: f64,
    pub(super) grad: DVec3,
    pub(super) hess: [f64; 9],
}

pub(super) fn friction_term(p: DVec3, anchor: DVec3, normal: DVec3, k_t: f64, limit: f64) -> FrictionTerm {
    let w = p - anchor;
    let d = w - normal * normal.dot(w);
    let len = d.length();
    let r = limit / k_t;
    let proj: [f64; 9] =
        std::array::from_fn(|ij| f64::from(u8::from(ij / 3 == ij % 3)) - normal[ij / 3] * normal[ij % 3]);
    if len <= r {
        FrictionTerm { energy: 0.5 * k_t * len * len, grad: d * k_t, hess: proj.map(|v| k_t * v) }
    } else {
        let t = d / len;
        let c = k_t * r / len;
        FrictionTerm {
            energy: k_t * r * (len - 0.5 * r),
            grad: t * (k_t * r),
            hess: std::array::from_fn(|ij| c * (proj[ij] - t[ij / 3] * t[ij % 3])),
        }
    }
}

impl Friction {
    /// Friction for the points of `contact`, coefficient `coefficient`, stick
    /// stiffness equal to the normal stiffness (the stick offset then stays
    /// `μ` times the penetration: well under a millimetre).
    pub fn new(contact: &Contact, coefficient: f64) -> Self {
        Self {
            instruments: contact.instruments.clone(),
            points: contact.points.clone(),
            stiffness: contact.stiffness,
            tangential_stiffness: contact.stiffness,
            coefficient,
            state: std::sync::Arc::new(std::sync::RwLock::new(vec![None; contact.points.len()])),
        }
    }

    fn tools(&self) -> std::sync::RwLockReadGuard<'_, Vec<Instrument>> {
        self.instruments.read().unwrap_or_else(|e| e.into_inner())
    }

    fn sticks(&self) -> std::sync::RwLockReadGuard<'_, Vec<Option<Stick>>> {
        self.state.read().unwrap_or_else(|e| e.into_inner())
    }

    /// The friction term of a point at `p` stuck by `s` to the anchor `a`.
    fn term(&self, p: DVec3, a: DVec3, s: &Stick) -> FrictionTerm {
        friction_term(p, a, s.normal, self.tangential_stiffness, self.coefficient * s.normal_force)
    }

    /// World position of a stick's anchor with the tools where they are now.
    fn anchor(tools: &[Instrument], s: &Stick) -> Option<DVec3> {
        tools.get(s.tool).map(|t| t.pose.tip() + t.pose.rotation() * s.local)
    }

    /// After a step: re-anchors sliding points at the slip radius, anchors
    /// points that came into contact where they touched, releases points
    /// that left contact, and takes the new normals and normal forces.
    /// Allocation-free.
    pub fn update(&self, x: &[V3]) {
        let tools = self.tools();
        let mut sticks = self.state.write().unwrap_or_else(|e| e.into_inner());
        for (slot, pt) in sticks.iter_mut().zip(&self.points) {
            let p = pt.position(x);
            let Some((k, q)) = deepest_in(&tools, p) else {
                *slot = None;
                continue;
            };
            let depth = (q - p).length();
            let Some(normal) = (q - p).try_normalize() else {
                *slot = None;
                continue;
            };
            let (rot, tip) = (tools[k].pose.rotation(), tools[k].pose.tip());
            let anchor = match slot {
                Some(s) if s.tool == k => {
                    let a = Self::anchor(&tools, s).unwrap_or(p);
                    // Keep the anchor on the tangent plane through the node,
                    // at most the slip radius away (it slides with a sliding node).
                    let w = p - a;
                    let d = w - normal * normal.dot(w);
                    let r = self.coefficient * self.stiffness * depth / self.tangential_stiffness;
                    let len = d.length();
                    if len > r {
                        p - d * (r / len)
                    } else {
                        p - d
                    }
                }
                _ => p,
            };
            *slot = Some(Stick {
                tool: k,
                local: rot.inverse() * (anchor - tip),
                normal,
                normal_force: self.stiffness * depth,
            });
        }
    }

    /// Adds the friction force (N) and its torque about the tip (N·mm) on
    /// each instrument to `out` (one entry per instrument; no allocation):
    /// minus the friction on the tissue points stuck to it, at positions `x`,
    /// acting at their anchors.
    pub fn add_reactions(&self, x: &[V3], out: &mut [Reaction]) {
        let tools = self.tools();
        for (s, pt) in self.sticks().iter().zip(&self.points) {
            let Some(s) = s else { continue };
            let Some(a) = Self::anchor(&tools, s) else { continue };
            let t = self.term(pt.position(x), a, s);
            if let Some(o) = out.get_mut(s.tool) {
                o.force += t.grad;
                o.torque += (a - tools[s.tool].pose.tip()).cross(t.grad);
            }
        }
    }

    /// How many points are stuck or sliding on an instrument.
    pub fn engaged(&self) -> usize {
        self.sticks().iter().flatten().count()
    }
}

impl ForceField for Friction {
    fn stencils(&self) -> Vec<Vec<usize>> {
        self.points.iter().map(|p| p.nodes().to_vec()).collect()
    }

    fn energy(&self, x: &[V3]) -> Result<f64, EngineError> {
        let mut g = vec![];
        self.accumulate_into(x, &mut g, None, false)
    }

    fn accumulate(&self, x: &[V3], grad: &mut [V3], hess: Option<&mut HessianSink>) -> Result<f64, EngineError> {
        self.accumulate_into(x, grad, hess, true)
    }

    /// A point's term is non-zero only while it touches an instrument: the
    /// solver corrects a reused factor for points that came or went
    /// (`engine::solver`'s low-rank correction) instead of refactorising.
    fn low_rank(&self) -> bool {
        true
    }
}

impl Friction {
    fn accumulate_into(
        &self,
        x: &[V3],
        grad: &mut [V3],
        mut hess: Option<&mut HessianSink>,
        with_grad: bool,
    ) -> Result<f64, EngineError> {
        let tools = self.tools();
        let mut scratch = [0.0; 81];
        let mut e = 0.0;
        for (stencil, (s, pt)) in self.sticks().iter().zip(&self.points).enumerate() {
            let Some(s) = s else { continue };
            let Some(a) = Self::anchor(&tools, s) else { continue };
            let t = self.term(pt.position(x), a, s);
            e += t.energy;
            if with_grad {
                pt.add_gradient(grad, t.grad);
            }
            if let Some(h) = hess.as_deref_mut() {
                h.add_stencil(stencil, pt.stencil_hessian(&t.hess, &mut scratch));
            }
        }
        Ok(e)
    }
}
