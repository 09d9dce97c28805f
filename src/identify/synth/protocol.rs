//! The probe's protocols of the blind generator: piecewise-linear depth
//! histories (ramps, holds, cycles, staircases) with the loading cycle of
//! each segment. This module owns the paths; it knows nothing of forces.

/// Protocols of the probe.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Protocol {
    /// One ramp to the largest depth.
    Loading,
    /// Ramp, 40 s hold, ramp back.
    LoadHoldUnload,
    /// `n` load–unload triangles.
    Cycles(u32),
    /// `n` load–unload cycles with a 20 s hold at each peak.
    CyclesWithHold(u32),
    /// Three ramp-and-hold steps to ⅓, ⅔ and all of the depth, each hold
    /// `hold_s` long, then back to zero.
    Staircase { hold_s: u32 },
    /// Cycles to 60 %, 80 % and 100 % of the depth and a last one to 100 %
    /// (the Mullins protocol), with a 10 s hold at each peak.
    RisingCycles,
    /// Two recordings of one load–unload triangle, the second this many
    /// times faster (at least 1).
    TwoRates(u32),
}

impl Protocol {
    pub fn name(self) -> String {
        match self {
            Protocol::Loading => "loading".into(),
            Protocol::LoadHoldUnload => "load-hold-unload".into(),
            Protocol::Cycles(n) => format!("{n} cycles"),
            Protocol::CyclesWithHold(n) => format!("{n} cycles with hold"),
            Protocol::Staircase { hold_s } => format!("staircase ({hold_s} s holds)"),
            Protocol::RisingCycles => "rising cycles".into(),
            Protocol::TwoRates(k) => format!("two rates ({k}×)"),
        }
    }

    /// Loading cycles of the protocol.
    pub fn cycles(self) -> u32 {
        match self {
            Protocol::Cycles(n) | Protocol::CyclesWithHold(n) => n,
            Protocol::RisingCycles => 4,
            _ => 1,
        }
    }

    /// Whether it holds the depth somewhere.
    pub fn holds(self) -> bool {
        matches!(
            self,
            Protocol::LoadHoldUnload
                | Protocol::CyclesWithHold(_)
                | Protocol::Staircase { .. }
                | Protocol::RisingCycles
        )
    }
}

/// Piecewise-linear path: knots `(t, d)` and the cycle of each segment.
pub struct Path {
    pub knots: Vec<(f64, f64)>,
    pub cycles: Vec<u32>,
}

impl Path {
    fn new() -> Path {
        Path { knots: vec![(0.0, 0.0)], cycles: vec![] }
    }
    pub fn duration(&self) -> f64 {
        self.knots.last().map(|k| k.0).unwrap_or(0.0)
    }
    /// Moves to depth `d` at `rate` (or holds for `hold_s` when `d` is the
    /// current depth) in cycle `c`.
    fn go(&mut self, d: f64, rate: f64, c: u32) {
        let (t0, d0) = *self.knots.last().expect("a path starts at rest");
        self.knots.push((t0 + (d - d0).abs() / rate, d));
        self.cycles.push(c);
    }
    fn hold(&mut self, hold_s: f64, c: u32) {
        let (t0, d0) = *self.knots.last().expect("a path starts at rest");
        self.knots.push((t0 + hold_s, d0));
        self.cycles.push(c);
    }
    /// Depth and cycle at time `t`.
    pub fn at(&self, t: f64) -> (f64, u32) {
        for (w, seg) in self.knots.windows(2).enumerate() {
            let ((t0, d0), (t1, d1)) = (seg[0], seg[1]);
            if t <= t1 || w + 2 == self.knots.len() {
                let f = if t1 > t0 { ((t - t0) / (t1 - t0)).clamp(0.0, 1.0) } else { 1.0 };
                return (d0 + f * (d1 - d0), self.cycles[w]);
            }
        }
        (0.0, 1)
    }
}

/// The paths (one per recording) of a protocol.
pub fn paths(p: Protocol, dmax: f64, rate: f64) -> Vec<Path> {
    let mut path = Path::new();
    match p {
        Protocol::Loading => path.go(dmax, rate, 1),
        Protocol::LoadHoldUnload => {
            path.go(dmax, rate, 1);
            path.hold(40.0, 1);
            path.go(0.0, rate, 1);
        }
        Protocol::Cycles(n) => {
            for c in 1..=n {
                path.go(dmax, rate, c);
                path.go(0.0, rate, c);
            }
        }
        Protocol::CyclesWithHold(n) => {
            for c in 1..=n {
                path.go(dmax, rate, c);
                path.hold(20.0, c);
                path.go(0.0, rate, c);
            }
        }
        Protocol::Staircase { hold_s } => {
            for k in 1..=3 {
                path.go(dmax * k as f64 / 3.0, rate, 1);
                path.hold(hold_s as f64, 1);
            }
            path.go(0.0, rate, 1);
        }
        Protocol::RisingCycles => {
            for (c, f) in [0.6, 0.8, 1.0, 1.0].iter().enumerate() {
                path.go(dmax * f, rate, c as u32 + 1);
                path.hold(10.0, c as u32 + 1);
                path.go(0.0, rate, c as u32 + 1);
            }
        }
        Protocol::TwoRates(k) => {
            // A ratio of 0 would never move: read as 1 (one rate twice).
            let k = k.max(1);
            let mut fast = Path::new();
            path.go(dmax, rate, 1);
            path.go(0.0, rate, 1);
            fast.go(dmax, k as f64 * rate, 1);
            fast.go(0.0, k as f64 * rate, 1);
            return vec![path, fast];
        }
    }
    vec![path]
}
