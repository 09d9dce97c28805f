//! The physics step ladder: when the physics thread cannot keep real time
//! at its time step (a slow machine, or a software renderer sharing its
//! cores), it lengthens the step, one rung at a time, up to a limit; when
//! the shorter step would fit again with room to spare, it goes back down.
//! The simulated time then keeps pace with the wall clock, and the trainee
//! sees and feels the tissue at the speed of their hands, at the price of a
//! coarser step. This module owns the rungs and the decision; the
//! [`Runtime`](super::Runtime) loop measures and applies.
//!
//! **Why this is safe for the engine:** its step is backward Euler, stable
//! at any length; its reused factorisation and warm start are keyed by the
//! step length, so a change refactorises once; the viscoelastic capsule's
//! history is exact for any step sequence (its factors are recomputed,
//! [`crate::engine::viscous::Viscous::set_dt`]); and an instrument that moves
//! more than half its size in a step is still swept in sub-steps (no
//! tunnelling). What a longer step costs is accuracy in fast motion:
//! backward Euler's numerical damping grows with the step. The quasi-static
//! response to a probe (force against depth) is the same
//! (`tests/graded_contact.rs` presses the graded spleen at the top rung).
//!
//! **The decision** (wall-clock seconds of the physics thread): over each
//! [`DECISION`] window, if the simulated time fell below [`KEEP_UP`] of the
//! wall time, the step goes up a rung. It comes down a rung when, for
//! [`RECOVER`], the time spent stepping, scaled to the shorter step's
//! number of steps, would have used at most [`HEADROOM`] of the wall time.
//! A rung left because of a failure to keep up is not tried again for
//! [`MEMORY`] (no oscillation between a rung that does not fit and one
//! that does).

/// The rungs as multiples of the configured step.
pub const MULTIPLES: [f64; 5] = [1.0, 1.5, 2.0, 3.0, 4.0];
/// The simulated time over wall time below which the step goes up.
pub const KEEP_UP: f64 = 0.95;
/// The share of the wall time the shorter step's steps may take for the
/// step to come down.
pub const HEADROOM: f64 = 0.7;
/// Wall time over which a rise is decided (s).
pub const DECISION: f64 = 0.75;
/// Wall time the shorter step must have fitted before coming down (s).
pub const RECOVER: f64 = 3.0;
/// Wall time a rung that failed to keep up is not tried again (s).
pub const MEMORY: f64 = 20.0;

/// The ladder's state.
#[derive(Debug, Clone)]
pub struct StepLadder {
    rungs: Vec<f64>,
    level: usize,
    /// Wall, stepping and simulated time over the current window (s).
    wall: f64,
    busy: f64,
    simulated: f64,
    /// Wall time since the start (s) and until when lowering is barred.
    clock: f64,
    barred_until: f64,
    /// When the step last came down (wall clock, s).
    lowered_at: Option<f64>,
    /// Whether the step may rise ([`StepLadder::allow_rising`]).
    may_rise: bool,
}

impl StepLadder {
    /// Rungs from `dt` up to `max_dt` (s; `max_dt ≤ dt`: the step is fixed).
    pub fn new(dt: f64, max_dt: f64) -> Self {
        let mut rungs: Vec<f64> = MULTIPLES.iter().map(|m| m * dt).filter(|r| *r <= max_dt * (1.0 + 1e-12)).collect();
        if rungs.is_empty() {
            rungs.push(dt);
        }
        Self {
            rungs,
            level: 0,
            wall: 0.0,
            busy: 0.0,
            simulated: 0.0,
            clock: 0.0,
            barred_until: 0.0,
            lowered_at: None,
            may_rise: true,
        }
    }

    /// Whether the step may go up (a window that can still coarsen its view
    /// says no); it still comes down when the shorter step fits.
    pub fn allow_rising(&mut self, allowed: bool) {
        self.may_rise = allowed;
    }

    /// The step in force (s).
    pub fn dt(&self) -> f64 {
        self.rungs[self.level]
    }

    /// The rungs (s), shortest first.
    pub fn rungs(&self) -> &[f64] {
        &self.rungs
    }

    /// Forgets the current window (after a pause: no time was owed).
    pub fn restart_window(&mut self) {
        (self.wall, self.busy, self.simulated) = (0.0, 0.0, 0.0);
    }

    /// Accounts `wall` seconds of the thread's loop, `busy` of them spent
    /// stepping, `simulated` seconds simulated; returns the new step when
    /// the rung changes.
    pub fn account(&mut self, wall: f64, busy: f64, simulated: f64) -> Option<f64> {
        if !(wall >= 0.0 && busy >= 0.0 && simulated >= 0.0) {
            return None;
        }
        self.wall += wall;
        self.busy += busy;
        self.simulated += simulated;
        self.clock += wall;
        let behind = self.simulated < KEEP_UP * self.wall;
        if self.wall >= DECISION && behind {
            self.restart_window();
            if self.level + 1 < self.rungs.len() && self.may_rise {
                // Just come down and behind again: stay up for a while.
                if self.lowered_at.is_some_and(|t| self.clock - t < DECISION + RECOVER) {
                    self.barred_until = self.clock + MEMORY;
                }
                self.level += 1;
                return Some(self.dt());
            }
            return None;
        }
        if self.level > 0 && self.wall >= RECOVER {
            let shorter = self.rungs[self.level - 1];
            let fits = self.busy * (self.dt() / shorter) <= HEADROOM * self.wall;
            self.restart_window();
            if fits && self.clock >= self.barred_until {
                self.level -= 1;
                self.lowered_at = Some(self.clock);
                return Some(self.dt());
            }
            return None;
        }
        if self.level == 0 && self.wall >= RECOVER {
            self.restart_window();
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds `seconds` of a thread whose steps each cost `cost` seconds of
    /// wall time and that steps as fast as it can (so it simulates
    /// `dt/cost` of real time when that is below 1, real time otherwise).
    fn run(l: &mut StepLadder, seconds: f64, cost: f64) -> Vec<f64> {
        run_with(l, seconds, |_| cost)
    }

    /// [`run`] with a step cost that depends on the step length.
    fn run_with(l: &mut StepLadder, seconds: f64, cost_at: impl Fn(f64) -> f64) -> Vec<f64> {
        let mut changes = vec![];
        let tick = 0.05;
        for _ in 0..(seconds / tick).round() as usize {
            let dt = l.dt();
            let cost = cost_at(dt);
            let steps_owed = tick / dt;
            let steps_done = steps_owed.min(tick / cost);
            if let Some(d) = l.account(tick, steps_done * cost, steps_done * dt) {
                changes.push(d);
            }
        }
        changes
    }

    #[test]
    fn rungs_stop_at_the_limit() {
        assert_eq!(StepLadder::new(0.002, 0.008).rungs(), &[0.002, 0.003, 0.004, 0.006, 0.008]);
        assert_eq!(StepLadder::new(0.002, 0.005).rungs(), &[0.002, 0.003, 0.004]);
        assert_eq!(StepLadder::new(0.002, 0.002).rungs(), &[0.002]);
        assert_eq!(StepLadder::new(0.002, 0.0).rungs(), &[0.002]);
    }

    /// A step costing 3.5 ms cannot keep 2 ms in real time: the step rises
    /// to the first rung where it can (4 ms) and stays there.
    #[test]
    fn a_slow_step_climbs_to_the_first_rung_that_keeps_up() {
        let mut l = StepLadder::new(0.002, 0.008);
        let changes = run(&mut l, 30.0, 0.0035);
        assert_eq!(l.dt(), 0.004, "{changes:?}");
        assert_eq!(changes[..2], [0.003, 0.004]);
        // At 4 ms the 3 ms rung would need 3.5/3 of the wall time: it never comes down.
        assert_eq!(changes.len(), 2, "{changes:?}");
    }

    /// A fast machine never leaves the configured step.
    #[test]
    fn a_fast_step_stays_at_the_configured_step() {
        let mut l = StepLadder::new(0.002, 0.008);
        assert!(run(&mut l, 30.0, 0.0008).is_empty());
        assert_eq!(l.dt(), 0.002);
    }

    /// A load that goes away: up while it lasts, then back down to the
    /// configured step, one rung per recovery window.
    #[test]
    fn the_step_comes_back_down_when_the_load_goes() {
        let mut l = StepLadder::new(0.002, 0.008);
        run(&mut l, 10.0, 0.005);
        assert_eq!(l.dt(), 0.006);
        let down = run(&mut l, 20.0, 0.0008);
        assert_eq!(down, [0.004, 0.003, 0.002]);
    }

    /// A step that fits only just (2.6 ms at the 3 ms rung, 87 %) does not
    /// come down: the 2 ms rung would need 130 % of the wall time.
    #[test]
    fn no_oscillation_between_a_rung_that_fits_and_one_that_does_not() {
        let mut l = StepLadder::new(0.002, 0.008);
        let changes = run(&mut l, 60.0, 0.0026);
        assert_eq!(changes, [0.003], "{changes:?}");
    }

    /// A lower rung that passes the headroom test but then cannot keep up
    /// (its steps cost more than the estimate: 3.2 ms at 3 ms against 1.5 ms
    /// at 4 ms) is tried, left, and then barred for [`MEMORY`]: over a
    /// minute it is tried three times, not every four seconds.
    #[test]
    fn a_rung_that_failed_is_barred_for_a_while() {
        let mut l = StepLadder::new(0.002, 0.004);
        let cost = |dt: f64| if dt < 0.0035 { 0.0032 } else { 0.0015 };
        let changes = run_with(&mut l, 60.0, cost);
        let downs = changes.windows(2).filter(|w| w[1] < w[0]).count();
        println!("{changes:?}");
        assert!(downs <= 3, "{downs} downs: {changes:?}");
        assert_eq!(l.dt(), 0.004);
        // Without the bar it would come down after every recovery window.
        assert!(changes.len() >= 4, "{changes:?}");
    }

    /// Not allowed to rise, a slow step stays at the configured step (and
    /// a lengthened one still comes down when the shorter fits).
    #[test]
    fn a_ladder_not_allowed_to_rise_stays() {
        let mut l = StepLadder::new(0.002, 0.008);
        l.allow_rising(false);
        assert!(run(&mut l, 10.0, 0.0035).is_empty());
        l.allow_rising(true);
        assert_eq!(run(&mut l, 5.0, 0.0035), [0.003, 0.004]);
        l.allow_rising(false);
        assert_eq!(run(&mut l, 10.0, 0.0008), [0.003, 0.002]);
    }

    #[test]
    fn nonsense_is_ignored() {
        let mut l = StepLadder::new(0.002, 0.008);
        assert_eq!(l.account(f64::NAN, 0.0, 0.0), None);
        assert_eq!(l.account(-1.0, 0.0, 0.0), None);
        assert_eq!(l.dt(), 0.002);
    }
}
