//! The scripted exercise of `--frames N`: a fixed instrument motion as a
//! function of progress `s` in [0, 1], so a run without a user is the same
//! every time. In the first half the probe presses 6 mm into the top of the
//! organ and out twice; in the second half, with the probe withdrawn, the
//! grasper descends with open jaws onto the same spot, closes them (the
//! physics thread grasps on closure), lifts a fold and opens again. (Both
//! instruments aim at the organ's top, so the grasper must not close while
//! the probe pushes the tissue away from its jaws.)

use crate::render::scene::{Layout, JAW_OPEN};
use crate::sim::instrument::{PerInstrument, TrocarPose};

/// Deepest scripted probe press (mm past the organ's top).
pub const PROBE_PRESS: f64 = 6.0;
/// How far past the organ's top the grasper's tip goes before closing (mm).
pub const GRASP_DEPTH: f64 = 2.0;
/// Scripted lift of the grasped fold (mm).
pub const LIFT: f64 = 6.0;

/// Both instrument targets at progress `s`.
pub fn at(layout: &Layout, s: f64) -> PerInstrument<TrocarPose> {
    let s = s.clamp(0.0, 1.0);
    // Two presses from 3 mm above the top to PROBE_PRESS mm into it, then out.
    let press = if s < 0.5 { (4.0 * std::f64::consts::PI * s).sin().powi(2) } else { 0.0 };
    let probe = layout.probe_pose(-3.0 + (PROBE_PRESS + 3.0) * press);
    let start = layout.grasper_pose();
    let along = |mm: f64, jaw: f64| TrocarPose { insertion: start.insertion + mm, jaw, ..start };
    // Waits, descends to GRASP_DEPTH past the top by s = 0.65, closes, lifts
    // until 0.85, holds, opens at 0.9 and backs off.
    let reach = crate::render::scene::STANDOFF + GRASP_DEPTH;
    let grasper = if s < 0.5 {
        along(0.0, JAW_OPEN)
    } else if s < 0.65 {
        along(reach * (s - 0.5) / 0.15, JAW_OPEN)
    } else if s < 0.85 {
        along(reach - LIFT * (s - 0.65) / 0.2, 0.0)
    } else if s < 0.9 {
        along(reach - LIFT, 0.0)
    } else {
        along(reach - LIFT - 10.0 * (s - 0.9) / 0.1, JAW_OPEN)
    };
    [probe, grasper]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::scene::STANDOFF;
    use crate::sim::instrument::InstrumentRole;
    use crate::sim::spleen::{Attachment, OrganBody};

    #[test]
    fn the_script_presses_grasps_and_lets_go() {
        let organ = OrganBody::bundled_spleen(4, 10.0, Attachment::default()).unwrap();
        let layout = Layout::around(&organ);
        let depth = |s: f64| layout.probe_depth(&at(&layout, s)[InstrumentRole::Probe]);
        assert!((depth(0.0) + 3.0).abs() < 1e-9);
        assert!((depth(0.125) - PROBE_PRESS).abs() < 1e-9 && (depth(0.375) - PROBE_PRESS).abs() < 1e-9);
        // The probe is out while the grasper works.
        assert!((0..=50).all(|i| (depth(0.5 + 0.01 * i as f64) + 3.0).abs() < 1e-9));
        let jaw = |s: f64| at(&layout, s)[InstrumentRole::Grasper].jaw;
        assert!(jaw(0.1) > 0.0 && jaw(0.6) > 0.0 && jaw(0.7) == 0.0 && jaw(0.95) > 0.0);
        // Closed at GRASP_DEPTH past the top, then lifting while closed.
        let past_top =
            |s: f64| at(&layout, s)[InstrumentRole::Grasper].insertion - layout.grasper_pose().insertion - STANDOFF;
        assert!((past_top(0.65) - GRASP_DEPTH).abs() < 1e-9);
        assert!(
            at(&layout, 0.86)[InstrumentRole::Grasper].insertion
                < at(&layout, 0.65)[InstrumentRole::Grasper].insertion - 0.99 * LIFT
                && jaw(0.86) == 0.0
        );
    }
}
