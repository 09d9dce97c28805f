//! The frame budget: how much of the machine the window may take from the
//! physics.
//!
//! The physics thread paces itself to the wall clock and never waits for a
//! frame, but on a small machine (two cores, a software rasteriser whose
//! worker threads want every core) drawing competes with it for the CPU. The
//! window therefore watches the physics' real-time factor (simulated over
//! wall time, the runtime's half-second window) and, while it is below
//! [`TARGET_REAL_TIME`], first lowers the internal render resolution (the
//! lens pass scales the image up to the window) and then the frame rate; when
//! the physics has kept up for a while it gives them back, more slowly than
//! it took them, and not past a resolution at which the physics fell behind
//! recently. A machine that keeps up with both at full resolution and frame
//! rate is never touched. On two cores, the software rasteriser is also
//! held to one of them ([`share_cores_with_the_physics`]). [`FrameBudget`] is that controller, free of the
//! window so that it is tested on its own.

/// On a machine of two cores or fewer, gives a software rasteriser (Mesa's
/// llvmpipe/lavapipe, which starts a worker thread per core) one core and
/// leaves the other to the physics thread, unless the user chose
/// (`LP_NUM_THREADS` set). A hardware driver ignores the variable. Called
/// before the GPU is opened, while the process has no other thread that
/// reads the environment.
pub fn share_cores_with_the_physics() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if cores <= 2 && std::env::var_os("LP_NUM_THREADS").is_none() {
        std::env::set_var("LP_NUM_THREADS", "1");
    }
}

/// The physics' real-time factor the window protects.
pub const TARGET_REAL_TIME: f64 = 0.95;
/// Real-time factor above which the physics has room to spare.
const COMFORTABLE: f64 = 0.99;
/// Render scales the controller steps through (fractions of the window).
pub const SCALES: [f32; 6] = [1.0, 0.85, 0.7, 0.6, 0.5, 0.4];
/// Frame-rate caps it steps through once the scale is at its lowest (Hz).
pub const FRAME_RATES: [f64; 4] = [60.0, 40.0, 30.0, 20.0];
/// Seconds between decisions: the runtime's real-time factor is a half-second
/// mean, so a change needs that long to show.
const DECISION_S: f64 = 0.75;
/// Seconds of spare real time before something is given back.
const RECOVER_S: f64 = 3.0;
/// Seconds a level at which the physics fell behind stays out of reach.
const MEMORY_S: f64 = 20.0;

/// The frame budget's state (see the module doc).
#[derive(Debug, Clone)]
pub struct FrameBudget {
    /// Index into `SCALES` and `FRAME_RATES` as one ladder: 0 is full
    /// resolution at 60 Hz, the last rung the lowest scale at 20 Hz.
    level: usize,
    /// When the last decision was taken (s).
    last_decision: f64,
    /// Since when the physics has had room to spare (s).
    comfortable_since: Option<f64>,
    /// The lowest level at which the physics fell behind, and when.
    fell_behind_at: Option<(usize, f64)>,
    /// Frames drawn at each level (for the run's summary).
    frames_at: Vec<u64>,
    /// Never leaves full resolution at 60 Hz (`keyhole --no-frame-budget`).
    fixed: bool,
    /// The physics is on a lengthened time step
    /// ([`crate::sim::runtime::StepLadder`]): it has no room to spare, so
    /// the budget does not give a step back.
    physics_stretched: bool,
}

impl Default for FrameBudget {
    fn default() -> Self {
        Self::new()
    }
}

impl FrameBudget {
    /// Rungs on the ladder: each scale at 60 Hz, then the lowest scale at
    /// the lower frame rates.
    pub const LEVELS: usize = SCALES.len() + FRAME_RATES.len() - 1;

    pub fn new() -> Self {
        FrameBudget {
            level: 0,
            last_decision: f64::NEG_INFINITY,
            comfortable_since: None,
            fell_behind_at: None,
            frames_at: vec![0; Self::LEVELS],
            fixed: false,
            physics_stretched: false,
        }
    }

    /// Whether the budget has nothing left to give: at its lowest rung, or
    /// fixed. Only then may the physics lengthen its time step (the view
    /// is coarsened first; the physics keeps its accuracy while that
    /// suffices).
    pub fn exhausted(&self) -> bool {
        self.fixed || self.level + 1 == Self::LEVELS
    }

    /// Says whether the physics is on a lengthened time step (see
    /// [`Self::exhausted`]): while it is, no step is given back.
    pub fn set_physics_stretched(&mut self, stretched: bool) {
        self.physics_stretched = stretched;
    }

    /// A budget that always draws at full resolution and up to 60 Hz.
    pub fn fixed() -> Self {
        FrameBudget { fixed: true, ..Self::new() }
    }

    /// The render scale and frame-rate cap (Hz) of rung `level`.
    fn rung(level: usize) -> (f32, f64) {
        (SCALES[level.min(SCALES.len() - 1)], FRAME_RATES[level.saturating_sub(SCALES.len() - 1)])
    }

    /// The internal render scale to draw the next frame at.
    pub fn render_scale(&self) -> f32 {
        Self::rung(self.level).0
    }

    /// The most frames a second to draw.
    pub fn frame_rate(&self) -> f64 {
        Self::rung(self.level).1
    }

    /// The shortest interval between frames (s).
    pub fn min_interval(&self) -> f64 {
        1.0 / self.frame_rate()
    }

    /// Takes in one frame at wall time `now` (s): the physics' real-time
    /// factor, and whether it is running at all (paused or stopped physics
    /// says nothing about the budget).
    pub fn frame(&mut self, now: f64, real_time_factor: f64, running: bool) {
        self.frames_at[self.level] += 1;
        if self.fixed || !running || !real_time_factor.is_finite() || now - self.last_decision < DECISION_S {
            return;
        }
        if real_time_factor < TARGET_REAL_TIME {
            self.comfortable_since = None;
            if self.level + 1 < Self::LEVELS {
                self.fell_behind_at = Some((self.level, now));
                self.level += 1;
                self.last_decision = now;
            }
            return;
        }
        if real_time_factor < COMFORTABLE || self.level == 0 || self.physics_stretched {
            self.comfortable_since = None;
            return;
        }
        let since = *self.comfortable_since.get_or_insert(now);
        let blocked = self.fell_behind_at.is_some_and(|(level, t)| level >= self.level - 1 && now - t < MEMORY_S);
        if now - since >= RECOVER_S && !blocked {
            self.level -= 1;
            self.last_decision = now;
            self.comfortable_since = None;
        }
    }

    /// Frames drawn at each render scale and frame-rate cap:
    /// `(scale, frame rate Hz, frames)`, only levels that drew a frame.
    pub fn histogram(&self) -> Vec<(f32, f64, u64)> {
        (0..Self::LEVELS)
            .filter(|&l| self.frames_at[l] > 0)
            .map(|l| {
                let (scale, rate) = Self::rung(l);
                (scale, rate, self.frames_at[l])
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs `seconds` of 60 Hz frames with the real-time factor `rtf(level)`.
    fn run(b: &mut FrameBudget, from: f64, seconds: f64, rtf: impl Fn(usize) -> f64) -> f64 {
        let mut t = from;
        while t < from + seconds {
            b.frame(t, rtf(b.level), true);
            t += 1.0 / 60.0;
        }
        t
    }

    /// While the physics is on a lengthened step, nothing is given back,
    /// however comfortable its real-time factor; and only the lowest rung
    /// (or a fixed budget) lets the physics lengthen its step.
    #[test]
    fn a_stretched_physics_gets_no_resolution_back() {
        let mut b = FrameBudget::new();
        assert!(!b.exhausted() && FrameBudget::fixed().exhausted());
        let t = run(&mut b, 0.0, 20.0, |_| 0.5);
        assert!(b.exhausted(), "{}", b.level);
        b.set_physics_stretched(true);
        let t = run(&mut b, t, 30.0, |_| 1.0);
        assert!(b.exhausted(), "gave back while the physics was stretched: {}", b.level);
        b.set_physics_stretched(false);
        run(&mut b, t, 10.0, |_| 1.0);
        assert!(!b.exhausted(), "room to spare at the configured step gives back");
    }

    #[test]
    fn a_machine_that_keeps_up_is_never_touched() {
        let mut b = FrameBudget::new();
        run(&mut b, 0.0, 30.0, |_| 1.0);
        assert_eq!((b.render_scale(), b.frame_rate()), (1.0, 60.0));
        run(&mut b, 30.0, 5.0, |_| 0.96);
        assert_eq!(b.level, 0, "0.96 of real time is within the target");
        let mut fixed = FrameBudget::fixed();
        run(&mut fixed, 0.0, 10.0, |_| 0.2);
        assert_eq!((fixed.render_scale(), fixed.frame_rate()), (1.0, 60.0));
    }

    #[test]
    fn a_starved_physics_lowers_the_scale_first_then_the_frame_rate_and_settles() {
        // The physics keeps up from level 5 on (scale 0.4 at 60 Hz is rung 5;
        // it needs the frame rate lowered once more).
        let mut b = FrameBudget::new();
        let rtf = |level: usize| if level >= 6 { 1.0 } else { 0.7 };
        let t = run(&mut b, 0.0, 20.0, rtf);
        assert_eq!(b.level, 6);
        assert_eq!(b.render_scale(), *SCALES.last().unwrap());
        assert_eq!(b.frame_rate(), 40.0);
        // It tries to give back (after RECOVER_S), falls behind, steps down
        // again, and then remembers not to try for MEMORY_S.
        run(&mut b, t, 60.0, rtf);
        assert!(b.level >= 5, "{}", b.level);
        let hist = b.histogram();
        let total: u64 = hist.iter().map(|h| h.2).sum();
        let settled: u64 = hist.iter().filter(|h| h.1 == 40.0).map(|h| h.2).sum();
        assert!(settled as f64 > 0.8 * total as f64, "{hist:?}");
    }

    #[test]
    fn room_to_spare_gives_resolution_back_slowly_and_a_pause_changes_nothing() {
        let mut b = FrameBudget::new();
        let t = run(&mut b, 0.0, 3.2, |_| 0.5);
        let low = b.level;
        assert!(low >= 3, "{low}");
        // Paused: no decisions.
        let t = {
            let mut t = t;
            for _ in 0..600 {
                b.frame(t, 0.0, false);
                t += 1.0 / 60.0;
            }
            t
        };
        assert_eq!(b.level, low);
        // Now everything keeps up: back to full, one rung per RECOVER_S at
        // most (the fall-behind memory delays the first rungs).
        let t2 = run(&mut b, t, 2.0, |_| 1.0);
        assert_eq!(b.level, low, "nothing given back within RECOVER_S");
        run(&mut b, t2, 200.0, |_| 1.0);
        assert_eq!(b.level, 0);
        assert!(b.histogram().iter().any(|h| h.0 == 1.0));
        b.frame(1e6, f64::NAN, true);
        assert_eq!(b.level, 0);
    }
}
