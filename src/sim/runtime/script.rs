//! Scripted instrument motion and the bounded-speed following of targets.

use super::RuntimeError;
use crate::sim::instrument::{InstrumentRole, PerInstrument, TrocarPose};

/// Interpolated instrument motion: keyframes of both target poses at times
/// (s) from the script's start; linear between keys (
/// [`TrocarPose::lerp`]), the last pose held after the end.
#[derive(Debug, Clone, PartialEq)]
pub struct Script {
    pub keys: Vec<(f64, PerInstrument<TrocarPose>)>,
}

impl Script {
    /// Checks that there is a key and times are finite and non-decreasing.
    pub fn validate(&self) -> Result<(), RuntimeError> {
        let bad = |why: &str| Err(RuntimeError::BadCommand(format!("script: {why}")));
        if self.keys.is_empty() {
            return bad("no keyframes");
        }
        if self.keys.iter().any(|(t, p)| !t.is_finite() || p.iter().any(|q| !q.tip().is_finite())) {
            return bad("a keyframe time or pose is not finite");
        }
        if self.keys.windows(2).any(|w| w[1].0 < w[0].0) {
            return bad("keyframe times decrease");
        }
        Ok(())
    }

    pub fn duration(&self) -> f64 {
        self.keys.last().map_or(0.0, |k| k.0)
    }

    /// The poses at time `t` since the start.
    pub fn poses_at(&self, t: f64) -> PerInstrument<TrocarPose> {
        let k = self.keys.partition_point(|(tk, _)| *tk <= t);
        if k == 0 {
            return self.keys[0].1;
        }
        if k == self.keys.len() {
            return self.keys[k - 1].1;
        }
        let ((t0, a), (t1, b)) = (self.keys[k - 1], self.keys[k]);
        let s = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
        std::array::from_fn(|i| a[i].lerp(&b[i], s))
    }

    /// The probe pressed straight along its own shaft by `depth` mm beyond
    /// `start` and back over `period` s (half in, half out), `cycles`
    /// times, the grasper held at its pose: the scripted exercise of
    /// `--frames N` runs and the tests.
    pub fn probe_press(start: PerInstrument<TrocarPose>, depth: f64, period: f64, cycles: usize) -> Self {
        let mut keys = vec![(0.0, start)];
        let mut deep = start;
        deep[InstrumentRole::Probe].insertion += depth;
        for c in 0..cycles {
            let t0 = c as f64 * period;
            keys.push((t0 + 0.5 * period, deep));
            keys.push((t0 + period, start));
        }
        Self { keys }
    }
}

/// Fastest an instrument tip moves (mm/s). Laparoscopic tip speeds in
/// skills assessment are tens of mm/s, with peaks of a few hundred; what the
/// limit removes is the front end's frame-sized jumps: at 7 frames/s a
/// held insertion key moves the target about 4 mm per frame, which in one
/// 2 ms physics step would be a 2 m/s stab and a force spike of several
/// newtons in the metrics.
pub const MAX_TIP_SPEED: f64 = 250.0;

/// `from` moved towards `to` so that its tip travels at most `step` mm
/// (the whole way when closer): the pose is interpolated along
/// [`TrocarPose::lerp`], so it stays on its port. The jaw follows at once
/// (closing the jaws is the trainee's action, not a motion through tissue).
pub fn follow(from: &TrocarPose, to: &TrocarPose, step: f64) -> TrocarPose {
    let gap = (to.tip() - from.tip()).length();
    let s = if gap <= step { 1.0 } else { step / gap };
    TrocarPose { jaw: to.jaw, ..from.lerp(to, s) }
}
