//! The default laparoscopic layout around an organ: its rest bounds, the
//! point the instruments aim at, and the trainee's controls in their
//! starting state (ports, scope), with the probe and grasper poses of the
//! default scene. Headless (no window, no GPU), so it builds without the
//! `gui` feature; the renderer (`render::scene`, which re-exports it), the
//! window and the scripted exercise share it.

use crate::sim::controls::Controls;
use crate::sim::instrument::{InstrumentRole, TrocarPose};
use crate::sim::spleen::OrganBody;
use glam::DVec3;

/// How far short of the organ's top the instruments start (mm): the
/// physics thread's default poses' [`crate::sim::runtime::DEFAULT_STANDOFF`].
pub const STANDOFF: f64 = crate::sim::runtime::DEFAULT_STANDOFF;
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
    pub fn around(organ: &OrganBody) -> Layout {
        let rest = &organ.tets.vertices;
        let lo = rest.iter().fold(DVec3::splat(f64::MAX), |a, p| a.min(DVec3::from(*p)));
        let hi = rest.iter().fold(DVec3::splat(f64::MIN), |a, p| a.max(DVec3::from(*p)));
        let target = crate::sim::runtime::top_of(organ);
        Layout { lo, hi, target, controls: Controls::around(target, STANDOFF) }
    }

    /// The probe aimed at the target, its tip `depth` mm past it along the
    /// shaft (negative: short of it).
    pub fn probe_pose(&self, depth: f64) -> TrocarPose {
        let h = &self.controls.handles[InstrumentRole::Probe];
        TrocarPose { insertion: (self.target - h.pivot).length() + depth, ..h.pose() }
    }

    /// The grasper at its start pose, jaws open.
    pub fn grasper_pose(&self) -> TrocarPose {
        TrocarPose { jaw: JAW_OPEN, ..self.controls.handles[InstrumentRole::Grasper].pose() }
    }

    /// The probe's depth past the target for a pose through its port.
    pub fn probe_depth(&self, probe: &TrocarPose) -> f64 {
        probe.insertion - (self.target - probe.pivot).length()
    }
}
