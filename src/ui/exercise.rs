//! The scripted exercise of `--frames N`: a fixed instrument motion as a
//! function of progress `s` in [0, 1], so a run without a user is the same
//! every time. In the first half the probe presses 6 mm into the top of the
//! organ and out twice; in the second half, with the probe withdrawn, the
//! grasper descends with open jaws onto the same spot, closes them (the
//! physics thread grasps on closure), lifts a fold and opens again. (Both
//! instruments aim at the organ's top, so the grasper must not close while
//! the probe pushes the tissue away from its jaws.) [`Pacer`] holds each
//! frame's targets until the physics has stepped on them a fixed number of
//! times, so the exercise the physics sees does not depend on how fast the
//! machine runs it.

use crate::render::scene::{Layout, JAW_OPEN};
use crate::sim::instrument::{PerInstrument, TrocarPose};
use crate::sim::runtime::{Command, Runtime};
use std::time::{Duration, Instant};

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

/// Physics steps each scripted frame's targets get at the least. The
/// grasper descends `STANDOFF + GRASP_DEPTH` (17 mm) in 15 % of the frames
/// and its tip follows at [`MAX_TIP_SPEED`](crate::sim::runtime::MAX_TIP_SPEED)
/// (0.5 mm a 2 ms step): 10 steps a frame (5 mm) keep the tip within a frame
/// of the script for runs of 23 frames or more, so the jaws close where the
/// script put them, however slowly the physics runs.
pub const MIN_STEPS_PER_FRAME: u64 = 10;

/// How long a frame waits for those steps before the run fails (the physics
/// has stalled: 10 steps take well under a second even unoptimised).
pub const STEP_WAIT: Duration = Duration::from_secs(60);

/// Sends the scripted targets frame by frame, each once the physics has
/// stepped [`MIN_STEPS_PER_FRAME`] times on the previous ones. On a fast
/// machine the physics (paced by the wall clock) is ahead and nothing
/// waits; on a loaded one the frames wait for it, and the run is slower but
/// the same exercise.
#[derive(Debug, Clone, Copy)]
pub struct Pacer {
    frames: u64,
    /// Physics step count when the last targets were sent.
    sent_at: Option<u64>,
    wait: Duration,
}

impl Pacer {
    /// A pacer for an exercise of `frames` frames.
    pub fn new(frames: u64) -> Self {
        Self { frames, sent_at: None, wait: STEP_WAIT }
    }

    /// Waits (at most [`STEP_WAIT`]) until the physics has stepped on the
    /// last targets, then sends frame `frame`'s. An engine error ends the
    /// wait at once: the caller reads it from the snapshot.
    pub fn send(&mut self, runtime: &Runtime, layout: &Layout, frame: u64) -> Result<(), String> {
        if let Some(sent) = self.sent_at {
            let started = Instant::now();
            loop {
                let snap = runtime.snapshot();
                if snap.step >= sent + MIN_STEPS_PER_FRAME || snap.error.is_some() {
                    break;
                }
                if started.elapsed() > self.wait {
                    return Err(format!(
                        "the physics took {} of {MIN_STEPS_PER_FRAME} steps of scripted frame {frame} in {:.1} s",
                        snap.step - sent,
                        self.wait.as_secs_f64()
                    ));
                }
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        self.sent_at = Some(runtime.snapshot().step);
        let s = frame as f64 / self.frames.max(1) as f64;
        runtime.send(Command::SetPoses(at(layout, s))).map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::scene::STANDOFF;
    use crate::sim::instrument::InstrumentRole;
    use crate::sim::runtime::{Pacing, SceneConfig};
    use crate::sim::spleen::{Attachment, OrganBody};

    /// With the physics stepped only by hand, the pacer sends the first
    /// frame at once, holds the next until the previous targets had their
    /// steps, and says so by name when they never come.
    #[test]
    fn the_pacer_holds_each_frame_for_its_steps() {
        let runtime = Runtime::start(SceneConfig { pacing: Pacing::Manual, ..SceneConfig::default() }).unwrap();
        let organ = OrganBody::bundled_spleen(4, 8.0, Attachment::default()).unwrap();
        let layout = Layout::around(&organ);
        let mut pacer = Pacer { wait: Duration::from_millis(300), ..Pacer::new(40) };
        pacer.send(&runtime, &layout, 0).unwrap();
        let err = pacer.send(&runtime, &layout, 1).unwrap_err();
        assert!(err.contains("took 0 of 10 steps of scripted frame 1"), "{err}");
        // Steps short of the count still wait; the full count lets it go.
        // (The hand-driven steps run on the physics thread: wait for them
        // before asking, so a slow machine cannot make the count short.)
        runtime.send(Command::Step(MIN_STEPS_PER_FRAME as usize - 1)).unwrap();
        let asked = std::time::Instant::now();
        while runtime.snapshot().step < MIN_STEPS_PER_FRAME - 1 {
            assert!(asked.elapsed() < Duration::from_secs(120), "the physics did not take 9 hand-driven steps");
            std::thread::sleep(Duration::from_millis(5));
        }
        let err = pacer.send(&runtime, &layout, 1).unwrap_err();
        assert!(err.contains("took 9 of 10"), "{err}");
        runtime.send(Command::Step(1)).unwrap();
        pacer.wait = Duration::from_secs(120);
        pacer.send(&runtime, &layout, 1).unwrap();
        assert_eq!(pacer.sent_at, Some(MIN_STEPS_PER_FRAME));
        let snap = runtime.snapshot();
        assert!(snap.error.is_none(), "{:?}", snap.error);
    }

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
