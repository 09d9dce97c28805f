//! The default laparoscopic scene as drawn: the ports, the scope and the two
//! instruments around an organ ([`Layout`], the headless
//! [`crate::sim::layout`] re-exported here; the same layout the physics
//! thread starts from, [`crate::sim::runtime::default_poses`]), how each
//! instrument looks, the cavity geometry read from the rigid world, and one
//! frame's geometry.
//!
//! Shared by `keyhole render` (offscreen) and the interactive simulator, so
//! that the screenshots show exactly what the window shows.

use super::mesh::{self, DrawMesh, InstrumentLook, Solid};
use super::FrameGeometry;
use crate::sim::instrument::{InstrumentRole, PerInstrument, TrocarPose};
pub use crate::sim::layout::{Layout, JAW_OPEN, STANDOFF};
use crate::sim::spleen::OrganBody;
use crate::sim::world::RigidWorld;

/// Jaw length of the grasper (mm), as drawn.
pub const JAW_LENGTH: f64 = 12.0;

/// How each instrument of the default scene is drawn, in instrument order,
/// matching the physics thread's default tips.
pub fn looks(config: &crate::sim::runtime::SceneConfig) -> PerInstrument<InstrumentLook> {
    InstrumentRole::ALL.map(|role| match role {
        InstrumentRole::Probe => match config.shape(role) {
            crate::sim::instrument::TipShape::BallProbe { radius } => InstrumentLook::BallProbe { radius },
            crate::sim::instrument::TipShape::FlatProbe { radius } => InstrumentLook::FlatProbe { radius },
        },
        InstrumentRole::Grasper => InstrumentLook::Grasper { jaw_length: JAW_LENGTH },
    })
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
pub fn cavity(organ: &OrganBody) -> DrawMesh {
    let mut world = RigidWorld::new();
    world.abdominal_cavity(&organ.tets.vertices);
    let layout = Layout::around(organ);
    mesh::cavity(layout.lo, layout.hi, &surroundings(&world))
}

/// One frame: the capsule at render-vertex positions `x` (rest positions
/// `rest`) with `triangles` (optionally tension coloured, one ratio per
/// triangle) and the instruments.
pub fn frame(
    x: &[[f32; 3]],
    rest: &[[f32; 3]],
    triangles: &[[u32; 3]],
    tension: Option<&[f32]>,
    instruments: &[(TrocarPose, InstrumentLook)],
) -> FrameGeometry {
    let mut tools = DrawMesh::default();
    for (pose, look) in instruments {
        tools.append(mesh::instrument(pose, *look));
    }
    FrameGeometry { organ: mesh::organ(x, rest, triangles, tension), instruments: tools }
}
