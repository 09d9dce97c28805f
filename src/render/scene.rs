//! The default laparoscopic scene: the ports, the scope and the two
//! instruments around an organ (the same layout the physics thread starts
//! from, [`crate::sim::runtime::default_poses`]), the cavity geometry read from
//! the rigid world, and one frame's geometry.
//!
//! Shared by `keyhole render` (offscreen) and the interactive simulator, so
//! that the screenshots show exactly what the window shows.

use super::mesh::{self, Geometry, InstrumentLook, Solid};
use super::FrameGeometry;
use crate::sim::controls::Controls;
use crate::sim::instrument::TrocarPose;
use crate::sim::spleen::Organ;
use crate::sim::world::RigidWorld;
use glam::DVec3;

/// How far short of the organ's top the instruments start (mm), as in the
/// physics thread's default poses.
pub const STANDOFF: f64 = 15.0;
/// Jaw length of the grasper (mm), as drawn.
pub const JAW_LENGTH: f64 = 12.0;
/// Jaw opening of the open grasper (rad).
pub const JAW_OPEN: f64 = 0.6;

/// Where everything sits around one organ.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// The organ's rest bounding box (mm).
    pub lo: DVec3,
    pub hi: DVec3,
    /// The capsule point both instruments aim at (the organ's top).
    pub target: DVec3,
    /// The trainee's controls in their starting state (ports, scope).
    pub controls: Controls,
}

impl Layout {
    pub fn around(organ: &Organ) -> Layout {
        let rest = &organ.tets.vertices;
        let lo = rest.iter().fold(DVec3::splat(f64::MAX), |a, p| a.min(DVec3::from(*p)));
        let hi = rest.iter().fold(DVec3::splat(f64::MIN), |a, p| a.max(DVec3::from(*p)));
        let target = crate::sim::runtime::top_of(organ);
        Layout { lo, hi, target, controls: Controls::around(target, STANDOFF) }
    }

    /// The probe aimed at the target, its tip `depth` mm past it along the
    /// shaft (negative: short of it).
    pub fn probe_pose(&self, depth: f64) -> TrocarPose {
        let h = &self.controls.handles[0];
        TrocarPose { insertion: (self.target - h.pivot).length() + depth, ..h.pose() }
    }

    /// The grasper at its start pose, jaws open.
    pub fn grasper_pose(&self) -> TrocarPose {
        TrocarPose { jaw: JAW_OPEN, ..self.controls.handles[1].pose() }
    }

    /// The probe's depth past the target for a pose through its port.
    pub fn probe_depth(&self, probe: &TrocarPose) -> f64 {
        probe.insertion - (self.target - probe.pivot).length()
    }
}

/// How each instrument of the default scene is drawn, in instrument order,
/// matching the physics thread's default tips.
pub fn looks(config: &crate::sim::runtime::SceneConfig) -> [InstrumentLook; 2] {
    let probe = match config.probe {
        crate::sim::instrument::TipShape::BallProbe { radius } => InstrumentLook::BallProbe { radius },
        crate::sim::instrument::TipShape::FlatProbe { radius } => InstrumentLook::FlatProbe { radius },
    };
    [probe, InstrumentLook::Grasper { jaw_length: JAW_LENGTH }]
}

/// The static surroundings of a rigid world (colliders without a body).
pub fn surroundings(world: &RigidWorld) -> Vec<Solid> {
    world
        .physics
        .colliders
        .iter()
        .filter(|(_, c)| c.parent().is_none())
        .filter_map(|(_, c)| {
            let pose = c.position();
            let shape = c.shape();
            if let Some(b) = shape.as_ball() {
                Some(Solid::Ball { centre: pose.translation, radius: b.radius })
            } else {
                shape.as_cuboid().map(|q| Solid::Cuboid {
                    centre: pose.translation,
                    half: q.half_extents,
                    rotation: pose.rotation,
                })
            }
        })
        .collect()
}

/// The cavity around `organ`: the peritoneum and the same kidney and
/// diaphragm the physics uses (built here from the organ's rest shape).
pub fn cavity(organ: &Organ) -> Geometry {
    let mut world = RigidWorld::new();
    world.abdominal_cavity(&organ.tets.vertices);
    let layout = Layout::around(organ);
    mesh::cavity(layout.lo, layout.hi, &surroundings(&world))
}

/// One frame: the capsule at render-vertex positions `x` with `triangles`
/// (optionally tension coloured, one ratio per triangle) and the instruments.
pub fn frame(
    x: &[[f32; 3]],
    triangles: &[[u32; 3]],
    tension: Option<&[f32]>,
    instruments: &[(TrocarPose, InstrumentLook)],
) -> FrameGeometry {
    let mut tools = Geometry::default();
    for (pose, look) in instruments {
        tools.append(mesh::instrument(pose, *look));
    }
    FrameGeometry { organ: mesh::organ(x, triangles, tension), instruments: tools }
}
