//! The rigid world, held by rapier3d: instruments as kinematic bodies that
//! follow their trocar poses, and the static surroundings of the organ
//! (abdominal wall, neighbouring organs) as simple colliders. The soft
//! tissue is not a rapier body; it meets the surroundings through a penalty
//! force field ([`Surroundings`]) built on the same parry point queries as
//! instrument contact, resolved inside the implicit solve.

use crate::engine::solver::{EngineError, ForceField, HessianSink, V3};
use crate::sim::instrument::{penalty_accumulate, penalty_energy, Instrument, TipShape, TrocarPose};
use glam::DVec3;
use rapier3d_f64::math::Pose;
use rapier3d_f64::parry::bounding_volume::Aabb;
use rapier3d_f64::prelude::{
    ColliderBuilder, ColliderHandle, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle, SharedShape,
};

/// Collider of an instrument tip in its body frame (shaft along +y, tip at
/// the origin): what rapier sees of it.
fn tip_collider(shape: TipShape) -> ColliderBuilder {
    match shape {
        // The flat probe's cylinder ends at the tip and runs 100 mm up the shaft.
        TipShape::FlatProbe { radius } => {
            ColliderBuilder::cylinder(50.0, radius).translation(DVec3::new(0.0, -50.0, 0.0))
        }
        TipShape::BallProbe { radius } => ColliderBuilder::ball(radius).translation(DVec3::new(0.0, -radius, 0.0)),
    }
}

fn body_pose(pose: &TrocarPose) -> Pose {
    // Body +y points back up the shaft (towards the port).
    let rot = rapier3d_f64::math::Rotation::from_rotation_arc(DVec3::Y, -pose.direction);
    Pose::from_parts(pose.tip(), rot)
}

/// The rapier world of one scene.
pub struct RigidWorld {
    pub physics: PhysicsWorld,
    instruments: Vec<RigidBodyHandle>,
    statics: Vec<ColliderHandle>,
}

impl Default for RigidWorld {
    fn default() -> Self {
        Self::new()
    }
}

impl RigidWorld {
    /// An empty world (mm, s; no gravity on the kinematic instruments).
    pub fn new() -> Self {
        let mut physics = PhysicsWorld::new();
        physics.gravity = DVec3::ZERO;
        Self { physics, instruments: vec![], statics: vec![] }
    }

    /// Adds an instrument as a kinematic, position-driven body.
    pub fn add_instrument(&mut self, instrument: &Instrument) -> RigidBodyHandle {
        let body = RigidBodyBuilder::kinematic_position_based().pose(body_pose(&instrument.pose)).build();
        let handle = self.physics.bodies.insert(body);
        let collider = tip_collider(instrument.shape).build();
        self.physics.colliders.insert_with_parent(collider, handle, &mut self.physics.bodies);
        self.instruments.push(handle);
        handle
    }

    /// Drives an instrument to a new pose at the next [`RigidWorld::step`].
    pub fn move_instrument(&mut self, handle: RigidBodyHandle, pose: &TrocarPose) {
        if let Some(b) = self.physics.bodies.get_mut(handle) {
            b.set_next_kinematic_position(body_pose(pose));
        }
    }

    /// Where rapier has an instrument's tip now.
    pub fn instrument_tip(&self, handle: RigidBodyHandle) -> Option<DVec3> {
        self.physics.bodies.get(handle).map(|b| b.position().translation)
    }

    /// Adds a static collider (part of the surroundings).
    pub fn add_static(&mut self, shape: SharedShape, pose: Pose) -> ColliderHandle {
        let h = self.physics.colliders.insert(ColliderBuilder::new(shape).position(pose).build());
        self.statics.push(h);
        h
    }

    /// A simple abdominal cavity around an organ with vertices `organ` (mm):
    /// a wall plate above it, the kidney as a ball pressing 2 mm into its
    /// lowest point from below, the diaphragm as a plate beside it.
    pub fn abdominal_cavity(&mut self, organ: &[V3]) {
        let pts: Vec<DVec3> = organ.iter().map(|p| DVec3::new(p[0], p[1], p[2])).collect();
        let lo = pts.iter().fold(DVec3::splat(f64::MAX), |a, p| a.min(*p));
        let hi = pts.iter().fold(DVec3::splat(f64::MIN), |a, p| a.max(*p));
        let lowest = pts.iter().copied().min_by(|a, b| a.z.total_cmp(&b.z)).unwrap_or(lo);
        let centre = 0.5 * (lo + hi);
        let size = hi - lo;
        let wall = SharedShape::cuboid(2.0 * size.x, 2.0 * size.y, 5.0);
        self.add_static(wall, Pose::from_translation(DVec3::new(centre.x, centre.y, hi.z + 60.0)));
        let kidney_r = 0.3 * size.x;
        self.add_static(
            SharedShape::ball(kidney_r),
            Pose::from_translation(DVec3::new(lowest.x, lowest.y, lowest.z - kidney_r + 2.0)),
        );
        let diaphragm = SharedShape::cuboid(5.0, 2.0 * size.y, 2.0 * size.z);
        self.add_static(diaphragm, Pose::from_translation(DVec3::new(hi.x + 15.0, centre.y, centre.z)));
    }

    /// Advances the rigid world (moves the kinematic instruments).
    pub fn step(&mut self, dt: f64) {
        self.physics.integration_parameters.dt = dt;
        self.physics.step();
    }

    /// The static surroundings as a penalty force field on tissue `nodes`.
    pub fn surroundings(&self, nodes: Vec<usize>, stiffness: f64) -> Surroundings {
        let shapes = self
            .statics
            .iter()
            .filter_map(|&h| self.physics.colliders.get(h))
            .map(|c| {
                let (shape, pose) = (c.shared_shape().clone(), *c.position());
                let aabb = shape.compute_aabb(&pose);
                (shape, pose, aabb)
            })
            .collect();
        Surroundings { shapes, nodes, stiffness }
    }
}

/// Tissue against the static colliders of the rigid world.
pub struct Surroundings {
    /// Each static shape, its pose and its bounding box (nodes outside the
    /// box are rejected without a parry query: most nodes, every evaluation).
    shapes: Vec<(SharedShape, Pose, Aabb)>,
    pub nodes: Vec<usize>,
    pub stiffness: f64,
}

impl Surroundings {
    fn closest(&self, p: DVec3) -> Option<DVec3> {
        self.shapes
            .iter()
            .filter(|(_, _, aabb)| aabb.contains_local_point(p))
            .filter_map(|(s, pose, _)| {
                let pr = s.project_point(pose, p, false);
                pr.is_inside.then_some(pr.point)
            })
            .max_by(|a, b| (*a - p).length_squared().total_cmp(&(*b - p).length_squared()))
    }
}

impl ForceField for Surroundings {
    fn stencils(&self) -> Vec<Vec<usize>> {
        self.nodes.iter().map(|&n| vec![n]).collect()
    }
    fn energy(&self, x: &[V3]) -> Result<f64, EngineError> {
        Ok(penalty_energy(&self.nodes, x, self.stiffness, |p| self.closest(p)))
    }
    fn accumulate(&self, x: &[V3], grad: &mut [V3], hess: Option<&mut HessianSink>) -> Result<f64, EngineError> {
        Ok(penalty_accumulate(&self.nodes, x, grad, hess, self.stiffness, |p| self.closest(p)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinematic_instrument_follows_its_port_pose() {
        let mut w = RigidWorld::new();
        let pose = TrocarPose {
            pivot: DVec3::new(0.0, 0.0, 100.0),
            direction: DVec3::NEG_Z,
            insertion: 90.0,
            roll: 0.0,
            jaw: 0.0,
        };
        let h = w.add_instrument(&Instrument { shape: TipShape::BallProbe { radius: 5.0 }, pose });
        assert!((w.instrument_tip(h).unwrap() - pose.tip()).length() < 1e-9);
        let moved = TrocarPose { insertion: 95.0, ..pose };
        w.move_instrument(h, &moved);
        w.step(0.002);
        assert!((w.instrument_tip(h).unwrap() - moved.tip()).length() < 1e-9);
    }

    #[test]
    fn surroundings_push_tissue_nodes_out() {
        let mut w = RigidWorld::new();
        w.add_static(SharedShape::ball(10.0), Pose::from_translation(DVec3::ZERO));
        let s = w.surroundings(vec![0, 1], 5.0);
        let x = vec![[0.0, 0.0, 9.0], [0.0, 0.0, 11.0]];
        let mut g = vec![[0.0; 3]; 2];
        let e = s.accumulate(&x, &mut g, None).unwrap();
        assert!((e - 0.5 * 5.0 * 1.0).abs() < 1e-9);
        assert!((g[0][2] - (-5.0)).abs() < 1e-9, "{:?}", g[0]);
        assert_eq!(g[1], [0.0; 3]);
    }
}
