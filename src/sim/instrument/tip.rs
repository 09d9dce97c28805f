//! Tip shapes and the instrument (a tip on a trocar pose): which points
//! are inside it, and where they must return to.

use super::TrocarPose;
use glam::DVec3;
use parry3d_f64::math::Pose;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::{Ball, Cylinder};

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

/// Length of shaft modelled behind the tip (mm): enough to cover any tissue
/// the shaft can touch, short enough to stay a bounded collider.
pub(super) const SHAFT_LENGTH: f64 = 200.0;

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
pub(super) fn deepest_in(tools: &[Instrument], p: DVec3) -> Option<(usize, DVec3)> {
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
