//! Laparoscopic instruments: trocar kinematics, tip shapes, and their
//! contact with tissue.
//!
//! An instrument enters the body through a trocar port, which acts as a
//! fulcrum: its pose is *pivot + direction + insertion depth + roll (+ jaw
//! angle)*, so a handle moved one way moves the tip the other way
//! ([`TrocarPose::from_handle`]). Tip shapes are parry3d colliders; tissue
//! contact is a penalty force field resolved *inside* the implicit solve
//! (never by moving nodes after the fact): every tissue surface point — a
//! capsule node or a point inside a capsule triangle ([`SurfacePoint`]) —
//! found inside a tip shape by parry's point query is pulled back to the
//! shape's surface by a stiff spring, energy `k/2 |x − proj(x)|²`. Its
//! gradient is exact (`k (x − proj)`, the projection moves orthogonally to
//! first order on a convex shape) and its Hessian is the Gauss–Newton
//! `k n nᵀ`, spread over a triangle's nodes by the barycentric weights.

use crate::engine::solver::{EngineError, ForceField, HessianSink, V3};
use glam::DVec3;
use parry3d_f64::math::{Pose, Rotation};
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::{Ball, Cylinder};

/// Pose of an instrument through its port.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrocarPose {
    /// The port (fulcrum) in world coordinates (mm).
    pub pivot: DVec3,
    /// Unit shaft direction, from the port into the body.
    pub direction: DVec3,
    /// Distance from the port to the tip (mm).
    pub insertion: f64,
    /// Rotation about the shaft (rad).
    pub roll: f64,
    /// Grasper jaw opening angle (rad), 0 = closed.
    pub jaw: f64,
}

impl TrocarPose {
    /// The tip point.
    pub fn tip(&self) -> DVec3 {
        self.pivot + self.direction * self.insertion
    }

    /// A vertical port 100 mm above `point`, the tip `depth` mm below it
    /// (negative: above it).
    pub fn above(point: DVec3, depth: f64) -> Self {
        Self { pivot: point + DVec3::Z * 100.0, direction: DVec3::NEG_Z, insertion: 100.0 + depth, roll: 0.0, jaw: 0.0 }
    }

    /// The pose a handle at `handle` (outside the body) gives through the
    /// port: the shaft runs from the handle through the pivot, so the tip
    /// moves opposite to the handle (the fulcrum effect).
    pub fn from_handle(pivot: DVec3, handle: DVec3, insertion: f64, roll: f64, jaw: f64) -> Option<Self> {
        let direction = (pivot - handle).try_normalize()?;
        Some(Self { pivot, direction, insertion, roll, jaw })
    }

    /// Rotation taking parry's local +y axis to the shaft direction, then
    /// rolled about it.
    pub fn rotation(&self) -> Rotation {
        let align = Rotation::from_rotation_arc(DVec3::Y, self.direction);
        Rotation::from_axis_angle(self.direction, self.roll) * align
    }
}

/// What the tip looks like.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TipShape {
    /// Flat-ended cylinder (the seed's rig: radius 2.25 mm).
    FlatProbe { radius: f64 },
    /// Blunt ball tip.
    BallProbe { radius: f64 },
}

impl TipShape {
    /// The smallest dimension of the tip (mm): how far it may move in one
    /// contact resolution without a tissue node slipping past it.
    pub fn size(&self) -> f64 {
        match *self {
            TipShape::FlatProbe { radius } | TipShape::BallProbe { radius } => radius,
        }
    }
}

impl TrocarPose {
    /// The pose a fraction `t` of the way from `self` to `other` (port,
    /// direction and insertion interpolated; used to sub-step fast motions).
    pub fn lerp(&self, other: &TrocarPose, t: f64) -> TrocarPose {
        let direction = self.direction.lerp(other.direction, t).try_normalize().unwrap_or(other.direction);
        TrocarPose {
            pivot: self.pivot.lerp(other.pivot, t),
            direction,
            insertion: self.insertion + t * (other.insertion - self.insertion),
            roll: self.roll + t * (other.roll - self.roll),
            jaw: self.jaw + t * (other.jaw - self.jaw),
        }
    }
}

/// Length of shaft modelled behind the tip (mm): enough to cover any tissue
/// the shaft can touch, short enough to stay a bounded collider.
const SHAFT_LENGTH: f64 = 200.0;

/// An instrument: a tip shape on a trocar pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Instrument {
    pub shape: TipShape,
    pub pose: TrocarPose,
}

impl Instrument {
    /// Projection of `p` onto the tip's surface if `p` is inside the tip.
    pub fn penetration(&self, p: DVec3) -> Option<DVec3> {
        if !self.may_contain(p) {
            return None;
        }
        let rot = self.pose.rotation();
        let (proj, inside) = match self.shape {
            TipShape::FlatProbe { radius } => {
                // Cylinder centred half a shaft behind the tip face.
                let centre = self.pose.tip() - self.pose.direction * (0.5 * SHAFT_LENGTH);
                let pose = Pose::from_parts(centre, rot);
                let pr = Cylinder::new(0.5 * SHAFT_LENGTH, radius).project_point(&pose, p, false);
                (pr.point, pr.is_inside)
            }
            TipShape::BallProbe { radius } => {
                let centre = self.pose.tip() - self.pose.direction * radius;
                let pose = Pose::from_parts(centre, rot);
                let pr = Ball::new(radius).project_point(&pose, p, false);
                (pr.point, pr.is_inside)
            }
        };
        inside.then_some(proj)
    }
}

impl Instrument {
    /// `false` when `p` is certainly outside the tip (strictly outside, or on
    /// its surface, where the penetration is zero anyway).
    ///
    /// Why: contact asks this for every capsule node at every energy
    /// evaluation, and nearly all nodes are far from every tool. Both tip
    /// shapes are solids of revolution about the shaft, so the test needs
    /// only the axis: no rotation (trigonometry) and no parry query for the
    /// nodes it rejects; parry projects the few that remain.
    fn may_contain(&self, p: DVec3) -> bool {
        let axis = self.pose.direction;
        match self.shape {
            TipShape::FlatProbe { radius } => {
                let half = 0.5 * SHAFT_LENGTH;
                let r = p - (self.pose.tip() - axis * half);
                let along = r.dot(axis);
                along.abs() < half && (r - axis * along).length_squared() < radius * radius
            }
            TipShape::BallProbe { radius } => {
                (p - (self.pose.tip() - axis * radius)).length_squared() < radius * radius
            }
        }
    }
}

/// The instrument `p` is deepest inside, and the surface point it must
/// return to (contact and friction ask the same question).
fn deepest_in(tools: &[Instrument], p: DVec3) -> Option<(usize, DVec3)> {
    tools
        .iter()
        .enumerate()
        .filter_map(|(k, ins)| ins.penetration(p).map(|q| (k, q)))
        .max_by(|a, b| (a.1 - p).length_squared().total_cmp(&(b.1 - p).length_squared()))
}

/// Instruments shared between the scene (which moves them every step) and
/// the contact force field inside the solver (which reads them).
pub type InstrumentSet = std::sync::Arc<std::sync::RwLock<Vec<Instrument>>>;

/// A new shared instrument set.
pub fn instrument_set(instruments: Vec<Instrument>) -> InstrumentSet {
    std::sync::Arc::new(std::sync::RwLock::new(instruments))
}

/// A point of the tissue surface that instruments touch: a node, or a
/// fixed barycentric point inside a surface triangle, moving with the
/// triangle's nodes (`p = Σ wᵢ xᵢ`).
///
/// Why points inside triangles: with contact on nodes only, a tip pressed
/// deep into a coarse capsule pushes the nodes round its surface until they
/// pass behind it, and the tip goes through the net of nodes into the organ.
/// With points inside each triangle the triangle itself is pushed, so the
/// capsule holds the tip at any node spacing. A point's force on the nodes
/// is `wᵢ f` (the gradient through `p`), its Hessian blocks `wᵢ wⱼ H`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfacePoint {
    nodes: [usize; 3],
    weights: [f64; 3],
    len: usize,
}

/// Barycentric points each surface triangle adds to the contact
/// ([`surface_points`]): the three points half-way from the centroid to
/// the corners. With the nodes they sample the capsule about four times as
/// densely as the nodes alone (tested: a 10 mm ball then presses 16 mm into
/// the 8 mm lattice spleen without passing through).
pub const TRIANGLE_POINTS: [[f64; 3]; 3] =
    [[2.0 / 3.0, 1.0 / 6.0, 1.0 / 6.0], [1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0], [1.0 / 6.0, 1.0 / 6.0, 2.0 / 3.0]];

impl SurfacePoint {
    /// A tissue node.
    pub fn node(n: usize) -> Self {
        Self { nodes: [n, n, n], weights: [1.0, 0.0, 0.0], len: 1 }
    }

    /// The point with barycentric weights `w` (summing to 1) of triangle `t`.
    pub fn in_triangle(t: [usize; 3], w: [f64; 3]) -> Self {
        Self { nodes: t, weights: w, len: 3 }
    }

    /// The nodes the point moves with.
    pub fn nodes(&self) -> &[usize] {
        &self.nodes[..self.len]
    }

    fn weights(&self) -> &[f64] {
        &self.weights[..self.len]
    }

    /// `Σ wᵢ²`: the share of the point's penalty on its nodes' diagonal.
    pub fn weight_squared(&self) -> f64 {
        self.weights().iter().map(|w| w * w).sum()
    }

    pub fn position(&self, x: &[V3]) -> DVec3 {
        self.nodes().iter().zip(self.weights()).fold(DVec3::ZERO, |p, (&n, &w)| p + dv(x[n]) * w)
    }

    /// Adds the gradient `g` with respect to the point's position to the
    /// gradient of its nodes.
    fn add_gradient(&self, grad: &mut [V3], g: DVec3) {
        for (&n, &w) in self.nodes().iter().zip(self.weights()) {
            for i in 0..3 {
                grad[n][i] += w * g[i];
            }
        }
    }

    /// The stencil Hessian (row-major `(3·len)²`, nodes in order) of a term
    /// whose Hessian with respect to the point's position is `block`.
    fn stencil_hessian<'a>(&self, block: &[f64; 9], out: &'a mut [f64; 81]) -> &'a [f64] {
        let m = 3 * self.len;
        for a in 0..self.len {
            for b in 0..self.len {
                let wab = self.weights[a] * self.weights[b];
                for i in 0..3 {
                    for j in 0..3 {
                        out[(3 * a + i) * m + 3 * b + j] = wab * block[3 * i + j];
                    }
                }
            }
        }
        &out[..m * m]
    }
}

/// The contact points of a tissue surface: each of `nodes`, then the
/// [`TRIANGLE_POINTS`] of each of `triangles`.
pub fn surface_points(nodes: &[usize], triangles: &[[usize; 3]]) -> Vec<SurfacePoint> {
    let inside = triangles.iter().flat_map(|&t| TRIANGLE_POINTS.iter().map(move |&w| SurfacePoint::in_triangle(t, w)));
    nodes.iter().map(|&n| SurfacePoint::node(n)).chain(inside).collect()
}

/// Points on nodes only.
pub fn node_points(nodes: &[usize]) -> Vec<SurfacePoint> {
    nodes.iter().map(|&n| SurfacePoint::node(n)).collect()
}

/// Penalty contact between tissue surface points and instruments.
pub struct Contact {
    pub instruments: InstrumentSet,
    /// Tissue points that may touch an instrument (e.g. the capsule's nodes
    /// and points inside its triangles, [`surface_points`]).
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

pub(crate) fn dv(p: V3) -> DVec3 {
    DVec3::new(p[0], p[1], p[2])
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
}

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
struct FrictionTerm {
    energy: f64,
    grad: DVec3,
    hess: [f64; 9],
}

fn friction_term(p: DVec3, anchor: DVec3, normal: DVec3, k_t: f64, limit: f64) -> FrictionTerm {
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
            let t = friction_term(
                pt.position(x),
                a,
                s.normal,
                self.tangential_stiffness,
                self.coefficient * s.normal_force,
            );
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
            let t = friction_term(
                pt.position(x),
                a,
                s.normal,
                self.tangential_stiffness,
                self.coefficient * s.normal_force,
            );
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fulcrum_inverts_handle_motion() {
        let pivot = DVec3::new(0.0, 0.0, 100.0);
        let a = TrocarPose::from_handle(pivot, DVec3::new(-50.0, 0.0, 200.0), 120.0, 0.0, 0.0).unwrap();
        let b = TrocarPose::from_handle(pivot, DVec3::new(-40.0, 0.0, 200.0), 120.0, 0.0, 0.0).unwrap();
        // Handle moved +x: tip moves −x.
        assert!(b.tip().x < a.tip().x);
        assert!(((a.tip() - pivot).length() - 120.0).abs() < 1e-12);
        assert!(TrocarPose::from_handle(pivot, pivot, 1.0, 0.0, 0.0).is_none());
    }

    #[test]
    fn flat_probe_pushes_points_out_through_its_face() {
        let probe = Instrument {
            shape: TipShape::FlatProbe { radius: 2.25 },
            pose: TrocarPose {
                pivot: DVec3::new(0.0, 0.0, -100.0),
                direction: DVec3::Z,
                insertion: 105.0,
                roll: 0.3,
                jaw: 0.0,
            },
        };
        // Tip face at z = 5; a point just behind it on the axis is inside.
        let q = probe.penetration(DVec3::new(0.5, 0.0, 4.9)).unwrap();
        assert!((q - DVec3::new(0.5, 0.0, 5.0)).length() < 1e-12);
        assert!(probe.penetration(DVec3::new(0.5, 0.0, 5.1)).is_none());
        assert!(probe.penetration(DVec3::new(3.0, 0.0, 4.0)).is_none());
        let ball = Instrument { shape: TipShape::BallProbe { radius: 2.0 }, ..probe };
        let q = ball.penetration(DVec3::new(0.0, 0.0, 4.5)).unwrap();
        assert!((q.z - 5.0).abs() < 1e-12);
    }

    /// The axis-only rejection never drops a point parry calls inside: over
    /// points scattered round tilted, rolled tips of both shapes, the
    /// penetration with the rejection equals parry's answer alone.
    #[test]
    fn cheap_rejection_agrees_with_parry() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let pose = TrocarPose::from_handle(DVec3::new(5.0, -3.0, 80.0), DVec3::new(40.0, 20.0, 190.0), 95.0, 0.8, 0.0)
            .unwrap();
        for shape in [TipShape::FlatProbe { radius: 2.25 }, TipShape::BallProbe { radius: 4.0 }] {
            let tool = Instrument { shape, pose };
            let (mut inside, mut outside) = (0, 0);
            for _ in 0..20_000 {
                let offset =
                    DVec3::new(rng.random_range(-6.0..6.0), rng.random_range(-6.0..6.0), rng.random_range(-6.0..6.0));
                let p = tool.pose.tip() + offset - tool.pose.direction * 2.0;
                let rot = tool.pose.rotation();
                let parry = match shape {
                    TipShape::FlatProbe { radius } => {
                        let c = tool.pose.tip() - tool.pose.direction * (0.5 * SHAFT_LENGTH);
                        let pr = Cylinder::new(0.5 * SHAFT_LENGTH, radius).project_point(
                            &Pose::from_parts(c, rot),
                            p,
                            false,
                        );
                        pr.is_inside.then_some(pr.point)
                    }
                    TipShape::BallProbe { radius } => {
                        let c = tool.pose.tip() - tool.pose.direction * radius;
                        let pr = Ball::new(radius).project_point(&Pose::from_parts(c, rot), p, false);
                        pr.is_inside.then_some(pr.point)
                    }
                };
                assert_eq!(tool.penetration(p), parry, "{shape:?} at {p}");
                if parry.is_some() {
                    inside += 1;
                } else {
                    outside += 1;
                }
            }
            assert!(inside > 1000 && outside > 1000, "{shape:?}: {inside} inside, {outside} outside");
        }
    }

    /// The friction potential's gradient and Hessian match finite
    /// differences in stick and in slip.
    #[test]
    fn friction_term_derivatives_match_finite_differences() {
        let n = DVec3::new(0.3, -0.2, 0.9).normalize();
        let a = DVec3::new(0.1, 0.2, -0.1);
        for (p, limit) in [(DVec3::new(0.15, 0.22, 0.0), 10.0), (DVec3::new(1.5, -0.7, 0.4), 0.5)] {
            let t = friction_term(p, a, n, 2.0, limit);
            let h = 1e-6;
            for i in 0..3 {
                let mut e = DVec3::ZERO;
                e[i] = h;
                let fd = (friction_term(p + e, a, n, 2.0, limit).energy
                    - friction_term(p - e, a, n, 2.0, limit).energy)
                    / (2.0 * h);
                assert!((fd - t.grad[i]).abs() < 1e-7, "grad {i}: {fd} vs {}", t.grad[i]);
                let gp = friction_term(p + e, a, n, 2.0, limit).grad;
                let gm = friction_term(p - e, a, n, 2.0, limit).grad;
                for j in 0..3 {
                    let fd = (gp[j] - gm[j]) / (2.0 * h);
                    assert!((fd - t.hess[3 * j + i]).abs() < 1e-6, "hess {j}{i}: {fd} vs {}", t.hess[3 * j + i]);
                }
            }
            // Never more than the Coulomb limit, never any normal component.
            assert!(t.grad.length() <= limit + 1e-12 && t.grad.dot(n).abs() < 1e-12);
        }
    }

    /// A vertical port 100 mm above `(x, 0, 0)`, the tip at `z = 0`.
    fn vertical_port(x: f64) -> TrocarPose {
        TrocarPose { pivot: DVec3::new(x, 0.0, 100.0), direction: DVec3::NEG_Z, insertion: 100.0, roll: 0.0, jaw: 0.0 }
    }

    /// A node pressed by a flat probe that then moves sideways: it is carried
    /// along (stick) while the spring force is under μ f_n and slides at
    /// exactly μ f_n beyond.
    #[test]
    fn friction_sticks_then_slides_at_the_coulomb_limit() {
        let pose = vertical_port;
        let probe = |x: f64| Instrument { shape: TipShape::FlatProbe { radius: 5.0 }, pose: pose(x) };
        let set = instrument_set(vec![probe(0.0)]);
        let contact = Contact { instruments: set.clone(), points: node_points(&[0]), stiffness: 100.0 };
        let friction = Friction::new(&contact, 0.3);
        // The node 0.01 mm behind the face: normal force 1 N, limit 0.3 N.
        let x = vec![[0.0, 0.0, 0.01]];
        friction.update(&x);
        assert_eq!(friction.engaged(), 1);
        let force = |shift: f64| {
            *set.write().unwrap() = vec![probe(shift)];
            let mut g = vec![[0.0; 3]];
            friction.accumulate(&x, &mut g, None).unwrap();
            DVec3::from_array(g[0])
        };
        // Tool moved +x by 1 µm: the node is held back elastically, 0.1 N.
        let f = force(0.001);
        assert!((f.x + 0.1).abs() < 1e-9 && f.y.abs() < 1e-12 && f.z.abs() < 1e-12, "{f}");
        // Moved 1 mm: beyond the slip radius (3 µm): exactly the Coulomb limit.
        let f = force(1.0);
        assert!((f.x + 0.3).abs() < 1e-9, "{f}");
        // After the step the anchor slides with the tool: the node sits at
        // the slip radius behind it, still pulled at the limit.
        friction.update(&x);
        let f = force(1.0);
        assert!((f.x + 0.3).abs() < 1e-9, "{f}");
        // Reaction on the tool: opposite to the force on the node.
        let mut on_tool = [Reaction { force: DVec3::ZERO, torque: DVec3::ZERO, contacts: 0 }];
        friction.add_reactions(&x, &mut on_tool);
        assert!((on_tool[0].force.x + 0.3).abs() < 1e-9);
        // Lifting the tool off releases the node.
        *set.write().unwrap() = vec![Instrument { pose: TrocarPose { insertion: 90.0, ..pose(1.0) }, ..probe(1.0) }];
        friction.update(&x);
        assert_eq!(friction.engaged(), 0);
    }

    #[test]
    fn contact_gradient_matches_finite_differences_and_reaction() {
        let probe = Instrument {
            shape: TipShape::BallProbe { radius: 3.0 },
            pose: TrocarPose {
                pivot: DVec3::new(0.0, 0.0, -50.0),
                direction: DVec3::Z,
                insertion: 50.0,
                roll: 0.0,
                jaw: 0.0,
            },
        };
        let c = Contact { instruments: instrument_set(vec![probe]), points: node_points(&[0, 1]), stiffness: 10.0 };
        let x = vec![[0.4, 0.3, -0.5], [5.0, 0.0, 0.0]];
        let mut g = vec![[0.0; 3]; 2];
        c.accumulate(&x, &mut g, None).unwrap();
        for i in 0..3 {
            let h = 1e-7;
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[0][i] += h;
            xm[0][i] -= h;
            let fd = (c.energy(&xp).unwrap() - c.energy(&xm).unwrap()) / (2.0 * h);
            assert!((fd - g[0][i]).abs() < 1e-5, "{i}: {fd} vs {}", g[0][i]);
        }
        assert_eq!(g[1], [0.0; 3]);
        let r = c.reactions(&x);
        assert_eq!(r[0].contacts, 1);
        // Newton's third law: the tool feels minus the force on the nodes.
        assert!((r[0].force - DVec3::new(g[0][0], g[0][1], g[0][2])).length() < 1e-12);
    }

    /// A point inside a triangle pressed by a flat probe (and held by jaws):
    /// contact, friction and grasp spread their force and stiffness over the
    /// triangle's nodes by the barycentric weights. On a flat face both penalty Hessians are
    /// exact (the projection is affine), so the assembled stencil Hessians
    /// are checked against finite differences of the gradients, and the
    /// gradients against differences of the energies.
    #[test]
    fn triangle_points_spread_contact_and_friction_over_their_nodes() {
        use crate::engine::solver::System;
        let pose = vertical_port;
        let probe = |x: f64| Instrument { shape: TipShape::FlatProbe { radius: 20.0 }, pose: pose(x) };
        let set = instrument_set(vec![probe(0.0)]);
        let point = SurfacePoint::in_triangle([0, 1, 2], TRIANGLE_POINTS[0]);
        let contact = Contact { instruments: set.clone(), points: vec![point], stiffness: 10.0 };
        // The face is at z = 0; the point is 0.15 mm behind it, one node is in front.
        let x = vec![[-3.0, -2.0, 0.3], [3.0, -1.0, -0.5], [0.0, 3.0, 0.2]];
        assert!((point.position(&x).z - 0.15).abs() < 1e-12);
        let friction = Friction::new(&contact, 0.3);
        friction.update(&x);
        assert_eq!(friction.engaged(), 1);
        // The tool moved 10 µm sideways: friction in its stick range.
        *set.write().unwrap() = vec![probe(0.01)];
        // Jaws holding the point 1 mm off where it is.
        let held = Held { candidate: 0, local: DVec3::new(0.3, -1.0, 0.2) };
        let grasp = std::sync::Arc::new(std::sync::RwLock::new(GraspState { held: vec![held], pose: Some(pose(0.0)) }));
        let h = 1e-6;
        for which in ["contact", "friction", "grasp"] {
            let boxed = || -> Box<dyn ForceField + '_> {
                match which {
                    "contact" => Box::new(Contact { instruments: set.clone(), points: vec![point], stiffness: 10.0 }),
                    "friction" => Box::new(friction.clone()),
                    _ => Box::new(Grasp { state: grasp.clone(), candidates: vec![point], stiffness: 7.0 }),
                }
            };
            let field = boxed();
            let grad = |x: &[V3]| {
                let mut g = vec![[0.0; 3]; 3];
                field.accumulate(x, &mut g, None).unwrap();
                g
            };
            let g = grad(&x);
            assert!(g.iter().flatten().any(|v| v.abs() > 1e-3), "{which} acts: {g:?}");
            let k = System::new(&[false; 3], vec![boxed()]).unwrap().dense_hessian(&x).unwrap();
            for (n, i) in (0..3).flat_map(|n| (0..3).map(move |i| (n, i))) {
                let (mut xp, mut xm) = (x.clone(), x.clone());
                xp[n][i] += h;
                xm[n][i] -= h;
                let fd = (field.energy(&xp).unwrap() - field.energy(&xm).unwrap()) / (2.0 * h);
                assert!((fd - g[n][i]).abs() < 1e-6, "{which} grad {n}.{i}: {fd} vs {}", g[n][i]);
                let (gp, gm) = (grad(&xp), grad(&xm));
                for (m, j) in (0..3).flat_map(|m| (0..3).map(move |j| (m, j))) {
                    let fd = (gp[m][j] - gm[m][j]) / (2.0 * h);
                    let an = k[(3 * m + j) * 9 + 3 * n + i];
                    assert!((fd - an).abs() < 1e-5, "{which} hess {m}.{j},{n}.{i}: {fd} vs {an}");
                }
            }
        }
        // Newton's third law over the triangle: the tool feels minus the sum
        // of the forces on the three nodes, and the weights share the push.
        let mut g = vec![[0.0; 3]; 3];
        contact.accumulate(&x, &mut g, None).unwrap();
        let on_nodes = g.iter().fold(DVec3::ZERO, |a, v| a + DVec3::from_array(*v));
        let r = contact.reactions(&x);
        assert_eq!(r[0].contacts, 1);
        assert!((r[0].force - on_nodes).length() < 1e-12 && (on_nodes.z - 10.0 * 0.15).abs() < 1e-12);
        assert!((g[0][2] / g[1][2] - 4.0).abs() < 1e-12, "weights 2/3 : 1/6");
    }
}
