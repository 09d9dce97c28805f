//! The scripted exercise of `--frames N`: a fixed instrument motion as a
//! function of progress `s` in [0, 1], so a run without a user is the same
//! every time. The probe presses 6 mm into the top of the organ and out
//! twice; the grasper descends with open jaws, closes them (the physics
//! thread grasps on closure), lifts a fold and opens again.

use crate::instrument::TrocarPose;
use crate::render::scene::{Layout, JAW_OPEN};

/// Deepest scripted probe press (mm past the organ's top).
pub const PROBE_PRESS: f64 = 6.0;
/// Scripted lift of the grasped fold (mm).
pub const LIFT: f64 = 6.0;

/// Both instrument targets at progress `s`.
pub fn at(layout: &Layout, s: f64) -> [TrocarPose; 2] {
    let s = s.clamp(0.0, 1.0);
    // Two presses from 3 mm above the top to PROBE_PRESS mm into it.
    let press = (2.0 * std::f64::consts::PI * s).sin().powi(2);
    let probe = layout.probe_pose(-3.0 + (PROBE_PRESS + 3.0) * press);
    let start = layout.grasper_pose();
    let along = |mm: f64, jaw: f64| TrocarPose { insertion: start.insertion + mm, jaw, ..start };
    // Descend to 1 mm past the top by s = 0.3, close, lift until 0.7, hold, open at 0.8.
    let reach = crate::render::scene::STANDOFF + 1.0;
    let grasper = if s < 0.3 {
        along(reach * s / 0.3, JAW_OPEN)
    } else if s < 0.7 {
        along(reach - LIFT * (s - 0.3) / 0.4, 0.0)
    } else if s < 0.8 {
        along(reach - LIFT, 0.0)
    } else {
        along(reach - LIFT - 10.0 * (s - 0.8) / 0.2, JAW_OPEN)
    };
    [probe, grasper]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::spleen::{Attachment, Organ};

    #[test]
    fn the_script_presses_grasps_and_lets_go() {
        let organ = Organ::bundled_spleen(4, 10.0, Attachment::default()).unwrap();
        let layout = Layout::around(&organ);
        let depth = |s: f64| layout.probe_depth(&at(&layout, s)[0]);
        assert!((depth(0.0) + 3.0).abs() < 1e-9);
        assert!((depth(0.25) - PROBE_PRESS).abs() < 1e-9);
        let jaw = |s: f64| at(&layout, s)[1].jaw;
        assert!(jaw(0.1) > 0.0 && jaw(0.5) == 0.0 && jaw(0.9) > 0.0);
        // While closed the grasper lifts.
        assert!(at(&layout, 0.69)[1].insertion < at(&layout, 0.31)[1].insertion - 0.9 * LIFT);
    }
}
