//! A slack clamped membrane under the probe: tension-field theory. A
//! membrane clamped with less than its free size (free radius `A/λ0`,
//! `λ0 < 1`) cannot carry the compression of its flat clamped state: it
//! wrinkles. It carries no force until the probe has drawn its meridians
//! taut, at the depth `d_t = (A − a)√(1/λ0² − 1)` where a straight meridian
//! from the probe edge to the clamp is as long as the free membrane's; beyond
//! it the hoop direction stays wrinkled over part or all of the annulus,
//! where the membrane is a field of radial strings. This room owns the
//! relaxed law ([`Slack`]), the exact solution while the whole annulus is
//! wrinkled ([`Cone`]) and the indentation solver that goes on from there
//! ([`SlackIndentation`]); the shooting itself is [`super::IndentationSolver`]'s.
//!
//! **The relaxed energy** (Pipkin 1986, "The relaxed energy density for
//! isotropic elastic membranes", *IMA J. Appl. Math.* 36, 85–99; Steigmann
//! 1990, "Tension-field theory", *Proc. R. Soc. A* 429, 141–173):
//! with `w(λ1, λ2)` the law's energy per unit free area, the wrinkled
//! membrane's energy is `w` where both principal tensions are non-negative
//! (taut), `w(λ1, ω(λ1))` where `λ2` is below the natural width `ω(λ1)` of a
//! strip in uniaxial tension (`t2(λ1, ω) = 0`; `ω = λ1^{-1/2}` for the
//! Fung–Demiray and neo-Hookean membranes), and zero where the membrane is
//! slack in both directions. In the wrinkled state `t2 = 0` and
//! `t1 = t1(λ1, ω(λ1))`, whose slope is
//! `dt1/dλ1 = ∂t1/∂λ1 − (∂t1/∂λ2)² / (∂t2/∂λ2)` (differentiating
//! `t2(λ1, ω(λ1)) = 0`).
//!
//! **In the indentation problem** (seed 000, eqs. (4.9)–(4.10)) the relaxed
//! law gives, where wrinkled, `(R t1 cos η)' = 0` and `R t1 sin η = Λ`: the
//! meridians are straight and `R t1` is constant. While the whole annulus is
//! wrinkled the solution is therefore a cone fixed by one number (the
//! quadrature of [`Cone`]); once part of it is taut the full equations hold
//! there, and [`super::IndentationSolver`] shoots across both kinds of
//! region with the relaxed law, started from the cone. The lengths the
//! solver sees are those of the flat clamped disc, as for
//! [`super::Prestretched`] (`λ0 > 1`), of which this is the other side.

use super::indentation::{Geometry, IndentationSolver, Solution, SolveError, SolverOptions};
use crate::mechanics::material::{InvariantDerivatives, MaterialError, MembraneLaw, StretchResponse};

/// Smallest `λ0` accepted: a membrane clamped at half its free size is not
/// a membrane on a rig any more.
pub const MIN_LAMBDA0: f64 = 0.5;

/// Stiffness left in a membrane slack in both directions, relative to the
/// modulus, so that the shooting equations (which divide by `∂t1/∂λ1`) stay
/// finite along a trial shot that passes through a slack state. A converged
/// indentation has no slack region (the probe pulls every meridian), so the
/// value does not enter any answer; it is small enough that a slack
/// stretch of order one would carry 1e-9 of the modulus.
const SLACK_STIFFNESS: f64 = 1e-9;

/// The state of the membrane at one point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tautness {
    /// Both principal tensions non-negative.
    Taut,
    /// Wrinkled across direction 2 (the hoop in indentation): a string
    /// along direction 1.
    WrinkledAcross2,
    /// Wrinkled across direction 1.
    WrinkledAcross1,
    /// Slack in both directions.
    Slack,
}

/// A membrane law seen from a flat clamped state that is smaller than its
/// free state by `λ0 ≤ 1`, with the wrinkling relaxation. Stretches and
/// tensions are per unit length of the clamped disc, as
/// [`super::Prestretched`]'s: `t̃α(λ1, λ2) = tα(λ0λ1, λ0λ2)/λ0`.
#[derive(Debug, Clone, Copy)]
pub struct Slack<'a, L: MembraneLaw + ?Sized> {
    law: &'a L,
    lambda0: f64,
}

impl<'a, L: MembraneLaw + ?Sized> Slack<'a, L> {
    /// `λ0` must lie in [[`MIN_LAMBDA0`], 1]; `λ0 = 1` is the law itself,
    /// relaxed where it would be compressed.
    pub fn new(law: &'a L, lambda0: f64) -> Result<Self, MaterialError> {
        if !(MIN_LAMBDA0..=1.0).contains(&lambda0) {
            return Err(MaterialError::InvalidParameter {
                law: "slack",
                name: "lambda0",
                value: lambda0,
                why:
                    "the slack membrane's clamped-to-free size ratio must lie in [0.5, 1] (above 1 it is pre-stretched)",
            });
        }
        Ok(Self { law, lambda0 })
    }

    pub fn lambda0(&self) -> f64 {
        self.lambda0
    }

    /// The natural width `ω(λ1)`: the stretch across a strip held at `λ1`
    /// (per unit free length) at which the cross tension vanishes,
    /// `t2(λ1, ω) = 0`, by safeguarded Newton from the incompressible
    /// strip's `λ1^{-1/2}` (the exact answer for the Fung–Demiray law).
    pub fn natural_width(&self, l1: f64) -> Result<f64, MaterialError> {
        let (mut lo, mut hi) = (1e-3 / l1.max(1e-3), 1e3);
        let mut w = 1.0 / l1.sqrt();
        for _ in 0..80 {
            let r = self.law.tensions(l1, w)?;
            if r.t2.abs() <= 1e-15 * (1.0 + r.dt2_dl2.abs()) {
                return Ok(w);
            }
            if r.t2 > 0.0 {
                hi = w;
            } else {
                lo = w;
            }
            let mut next = w - r.t2 / r.dt2_dl2;
            if !(next > lo && next < hi) || r.dt2_dl2 <= 0.0 {
                next = 0.5 * (lo + hi);
            }
            if (next - w).abs() <= 1e-15 * w {
                return Ok(next);
            }
            w = next;
        }
        Ok(w)
    }

    /// The state at clamped-disc stretches `(l1, l2)` and the response per
    /// unit free length at the free-state stretches `(λ0 l1, λ0 l2)`.
    pub fn state(&self, l1: f64, l2: f64) -> Result<(Tautness, StretchResponse), MaterialError> {
        let (e1, e2) = (self.lambda0 * l1, self.lambda0 * l2);
        let r = self.law.tensions(e1, e2)?;
        if r.t1 >= 0.0 && r.t2 >= 0.0 {
            return Ok((Tautness::Taut, r));
        }
        if r.t2 < 0.0 && e1 > 1.0 {
            let (t, stiffness) = self.strip(e1)?;
            if t > 0.0 {
                let s = StretchResponse { t1: t, t2: 0.0, dt1_dl1: stiffness, dt1_dl2: 0.0, dt2_dl2: 0.0 };
                return Ok((Tautness::WrinkledAcross2, s));
            }
        }
        if r.t1 < 0.0 && e2 > 1.0 {
            // The law is isotropic: the strip along direction 2 is the strip along 1.
            let (t, stiffness) = self.strip(e2)?;
            if t > 0.0 {
                let s = StretchResponse { t1: 0.0, t2: t, dt1_dl1: 0.0, dt1_dl2: 0.0, dt2_dl2: stiffness };
                return Ok((Tautness::WrinkledAcross1, s));
            }
        }
        Ok((Tautness::Slack, StretchResponse { t1: 0.0, t2: 0.0, dt1_dl1: 0.0, dt1_dl2: 0.0, dt2_dl2: 0.0 }))
    }

    /// A strip held at free-state stretch `e` along it, at its natural
    /// width: the tension per unit free length `t1(e, ω(e))` and its slope
    /// `∂t1/∂λ1 − (∂t1/∂λ2)²/(∂t2/∂λ2)` (module doc).
    fn strip(&self, e: f64) -> Result<(f64, f64), MaterialError> {
        let u = self.law.tensions(e, self.natural_width(e)?)?;
        Ok((u.t1, u.dt1_dl1 - u.dt1_dl2 * u.dt1_dl2 / u.dt2_dl2))
    }

    /// The relaxed tension along a string at clamped-disc stretch `l1`
    /// (hoop wrinkled), per unit clamped length, and its slope.
    fn string(&self, l1: f64) -> Result<(f64, f64), MaterialError> {
        let e1 = self.lambda0 * l1;
        if e1 <= 1.0 {
            return Ok((0.0, 0.0));
        }
        let (t, stiffness) = self.strip(e1)?;
        Ok((t / self.lambda0, stiffness))
    }

    /// The clamped-disc stretch of a string carrying tension `t` (per unit
    /// clamped length, `t > 0`): the inverse of [`Self::string`], by
    /// safeguarded Newton.
    fn string_stretch(&self, t: f64) -> Result<f64, MaterialError> {
        let slack = 1.0 / self.lambda0;
        let (mut lo, mut hi) = (slack, f64::INFINITY);
        let (_, k0) = self.string(slack * (1.0 + 1e-12))?;
        let mut x = slack + t / k0.max(1e-300);
        for _ in 0..100 {
            let (f, df) = self.string(x)?;
            let g = f - t;
            if g.abs() <= 1e-14 * t {
                return Ok(x);
            }
            if g > 0.0 {
                hi = x;
            } else {
                lo = x;
            }
            let mut next = x - g / df;
            if !(next > lo && next < hi) || df <= 0.0 {
                next = if hi.is_finite() { 0.5 * (lo + hi) } else { 2.0 * x - slack };
            }
            if (next - x).abs() <= 1e-15 * x {
                return Ok(next);
            }
            x = next;
        }
        Ok(x)
    }
}

impl<L: MembraneLaw + ?Sized> MembraneLaw for Slack<'_, L> {
    fn name(&self) -> &'static str {
        self.law.name()
    }

    fn modulus(&self) -> f64 {
        self.law.modulus()
    }

    /// The law's invariant form seen from the clamped disc, *without* the
    /// relaxation: right where the membrane is taut. The relaxed response
    /// is [`MembraneLaw::tensions`] and [`MembraneLaw::energy`], which is
    /// all the indentation solver uses.
    fn invariants(&self, i1: f64, i2: f64) -> Result<InvariantDerivatives, MaterialError> {
        super::prestretched::seen_from(self.law, self.lambda0, i1, i2)
    }

    /// The relaxed energy per unit clamped area.
    fn energy(&self, l1: f64, l2: f64) -> Result<f64, MaterialError> {
        let (e1, e2) = (self.lambda0 * l1, self.lambda0 * l2);
        let w = match self.state(l1, l2)?.0 {
            Tautness::Taut => self.law.energy(e1, e2)?,
            Tautness::WrinkledAcross2 => self.law.energy(e1, self.natural_width(e1)?)?,
            Tautness::WrinkledAcross1 => self.law.energy(self.natural_width(e2)?, e2)?,
            Tautness::Slack => 0.0,
        };
        Ok(w / (self.lambda0 * self.lambda0))
    }

    /// The relaxed tensions per unit clamped length. A state slack in a
    /// direction keeps a stiffness of 1e-9 of the modulus there, so that
    /// the shooting equations stay finite on a trial shot through it.
    fn tensions(&self, l1: f64, l2: f64) -> Result<StretchResponse, MaterialError> {
        let (state, r) = self.state(l1, l2)?;
        let k = SLACK_STIFFNESS * self.law.modulus();
        let slack = 1.0 / self.lambda0;
        let mut t = StretchResponse {
            t1: r.t1 / self.lambda0,
            t2: r.t2 / self.lambda0,
            dt1_dl1: r.dt1_dl1,
            dt1_dl2: r.dt1_dl2,
            dt2_dl2: r.dt2_dl2,
        };
        if matches!(state, Tautness::Slack | Tautness::WrinkledAcross1) {
            t.t1 = k * (l1 - slack);
            t.dt1_dl1 = k;
        }
        if matches!(state, Tautness::Slack | Tautness::WrinkledAcross2) {
            t.dt2_dl2 = t.dt2_dl2.max(k);
        }
        Ok(t)
    }
}

/// The indentation of a slack membrane while its whole annulus is wrinkled:
/// straight meridians from the probe edge `(a, d)` to the clamp `(A, 0)`,
/// each a string of tension `t1 = C/R` (per unit clamped length), with `C`
/// fixed by the meridian's length `∫_a^A λ1(C/R) dR = √((A − a)² + d²)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cone {
    pub depth: f64,
    /// `C = R t1` (N/mm · mm = N).
    pub tension: f64,
    /// Force on the probe `2π C d / L` (N).
    pub force: f64,
    /// Meridian angle at the probe edge (rad, negative: `z` falls outward).
    pub eta_probe: f64,
    /// Meridional stretch of the clamped disc at the probe edge.
    pub lambda1_probe: f64,
    /// Whether the hoop is wrinkled everywhere (checked at the quadrature
    /// nodes): only then is the cone the solution, else it is a start.
    pub wrinkled_everywhere: bool,
}

/// Composite Simpson intervals in `ln R` of the cone's quadrature.
const CONE_INTERVALS: usize = 512;

/// The indentation solver of a slack membrane.
pub struct SlackIndentation<'a, L: MembraneLaw + ?Sized> {
    slack: Slack<'a, L>,
    geometry: Geometry,
    options: SolverOptions,
}

impl<'a, L: MembraneLaw + ?Sized> SlackIndentation<'a, L> {
    pub fn new(law: &'a L, lambda0: f64, geometry: Geometry, options: SolverOptions) -> Result<Self, SolveError> {
        geometry.validate()?;
        let slack = Slack::new(law, lambda0).map_err(|source| SolveError::Material { depth: 0.0, source })?;
        IndentationSolver::new(&slack, geometry, options)?;
        Ok(Self { slack, geometry, options })
    }

    /// The slack membrane whose meridians become taut at probe depth `d_t`
    /// (mm): `λ0 = (A − a)/√((A − a)² + d_t²)`.
    pub fn with_onset(law: &'a L, onset: f64, geometry: Geometry, options: SolverOptions) -> Result<Self, SolveError> {
        geometry.validate()?;
        let lambda0 = lambda0_for_onset(onset, geometry)?;
        Self::new(law, lambda0, geometry, options)
    }

    pub fn lambda0(&self) -> f64 {
        self.slack.lambda0
    }

    /// The depth below which the membrane carries no force
    /// ([`onset_for_lambda0`]).
    pub fn onset_depth(&self) -> f64 {
        onset_for_lambda0(self.slack.lambda0, self.geometry)
    }

    /// The all-wrinkled cone at `depth`, `None` at or above the onset depth
    /// (no tension).
    pub fn cone(&self, depth: f64) -> Result<Option<Cone>, SolveError> {
        self.geometry.check_depth(depth)?;
        let material = |source| SolveError::Material { depth, source };
        let (a, big_a) = (self.geometry.probe_radius, self.geometry.clamp_radius);
        let span = big_a - a;
        let length = span.hypot(depth);
        let free = span / self.slack.lambda0;
        if length <= free {
            return Ok(None);
        }
        // Simpson nodes in s = ln R: ∫ f dR = ∫ f R ds.
        let n = CONE_INTERVALS;
        let (s0, s1) = (a.ln(), big_a.ln());
        let h = (s1 - s0) / n as f64;
        let nodes: Vec<(f64, f64)> = (0..=n)
            .map(|i| {
                let w = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                ((s0 + h * i as f64).exp(), w * h / 3.0)
            })
            .collect();
        // Length and its derivative in C: ∫ λ1 dR and ∫ (1/R)/t1'(λ1) dR.
        let measure = |c: f64| -> Result<(f64, f64), MaterialError> {
            let (mut len, mut dlen) = (0.0, 0.0);
            for &(r, w) in &nodes {
                let l1 = self.slack.string_stretch(c / r)?;
                let (_, k) = self.slack.string(l1)?;
                len += w * r * l1;
                dlen += w / k;
            }
            Ok((len, dlen))
        };
        let (_, k0) = self.slack.string((1.0 / self.slack.lambda0) * (1.0 + 1e-12)).map_err(material)?;
        let mut c = k0 * (length - free) / (big_a / a).ln();
        let (mut lo, mut hi) = (0.0, f64::INFINITY);
        let mut converged = false;
        for _ in 0..100 {
            let (len, dlen) = measure(c).map_err(material)?;
            let g = len - length;
            if g.abs() <= 1e-13 * length {
                converged = true;
                break;
            }
            if g > 0.0 {
                hi = c;
            } else {
                lo = c;
            }
            let mut next = c - g / dlen;
            if !(next > lo && next < hi) {
                next = if hi.is_finite() { 0.5 * (lo + hi) } else { 2.0 * c };
            }
            c = next;
        }
        if !converged {
            return Err(SolveError::NoConvergence { depth, residual: f64::NAN, iterations: 100 });
        }
        // The hoop at each node: r = a + (A − a) s(R)/L with s the arc length.
        let mut wrinkled = true;
        let mut arc = 0.0;
        let mut prev = (a, self.slack.string_stretch(c / a).map_err(material)?);
        for &(r, _) in nodes.iter().skip(1) {
            let l1 = self.slack.string_stretch(c / r).map_err(material)?;
            arc += 0.5 * (l1 + prev.1) * (r - prev.0);
            prev = (r, l1);
            let hoop = (a + span * arc / length) / r;
            let (state, _) = self.slack.state(l1, hoop).map_err(material)?;
            wrinkled &= state == Tautness::WrinkledAcross2;
        }
        let l1_probe = self.slack.string_stretch(c / a).map_err(material)?;
        Ok(Some(Cone {
            depth,
            tension: c,
            force: 2.0 * std::f64::consts::PI * c * depth / length,
            eta_probe: -(depth / span).atan(),
            lambda1_probe: l1_probe,
            wrinkled_everywhere: wrinkled,
        }))
    }

    /// The force–displacement curve (depths in any order; zero force at and
    /// below [`Self::onset_depth`]). The shooting of
    /// [`IndentationSolver`] with the relaxed law, started from the cone at
    /// the shallowest depth beyond the onset (or, when that start fails,
    /// from the cone closer to the onset, continuing from there).
    pub fn solve_curve(&self, depths: &[f64]) -> Result<Vec<Solution>, SolveError> {
        let solver = IndentationSolver::new(&self.slack, self.geometry, self.options)?;
        // Depths within rounding of the onset are not taut (the cone's own test).
        let onset = self.onset_depth() * (1.0 + 1e-12);
        let big_a = self.geometry.clamp_radius;
        let span = big_a - self.geometry.probe_radius;
        solver.solve_curve_after(depths, onset, |delta| {
            let depth = delta * big_a;
            let mut last = None;
            for step in [f64::INFINITY, 0.05, 0.01, 0.002] {
                let at = depth.min(onset + step * span);
                let Some(cone) = self.cone(at)? else { continue };
                match solver.bootstrap_from(at / big_a, cone.eta_probe, cone.lambda1_probe - 1.0) {
                    Ok(first) => return Ok(first),
                    Err(e) => last = Some(e),
                }
            }
            Err(last.unwrap_or(SolveError::NoConvergence { depth, residual: f64::NAN, iterations: 0 }))
        })
    }

    pub fn solve(&self, depth: f64) -> Result<Solution, SolveError> {
        Ok(self.solve_curve(&[depth])?.remove(0))
    }
}

/// The probe depth `d_t = (A − a)√(1/λ0² − 1)` (mm) at which a straight
/// meridian from the probe edge to the clamp is as long as the free
/// membrane's: below it a slack membrane carries no force.
pub fn onset_for_lambda0(lambda0: f64, geometry: Geometry) -> f64 {
    let span = geometry.clamp_radius - geometry.probe_radius;
    span * (1.0 / (lambda0 * lambda0) - 1.0).max(0.0).sqrt()
}

/// `λ0` of the slack membrane that becomes taut at probe depth `onset` (mm).
pub fn lambda0_for_onset(onset: f64, geometry: Geometry) -> Result<f64, SolveError> {
    let span = geometry.clamp_radius - geometry.probe_radius;
    if !(onset >= 0.0 && onset.is_finite()) {
        return Err(SolveError::InvalidDepth { depth: onset });
    }
    Ok(span / span.hypot(onset))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::material::{FungDemiray, NeoHookean};

    const G: Geometry = Geometry::SEED_RIG;

    fn opts() -> SolverOptions {
        SolverOptions::with_rtol(1e-10)
    }

    /// The Fung–Demiray strip's natural width is `λ1^{-1/2}`, and the
    /// neo-Hookean one's too (both are incompressible: `t2 ∝ λ2 − 1/(λ1²λ2³)`).
    #[test]
    fn natural_width_is_the_incompressible_strips() {
        let fd = FungDemiray::new(0.2, 3.0).unwrap();
        let nh = NeoHookean::new(0.2).unwrap();
        for l1 in [1.001, 1.1, 1.5, 2.0] {
            let w = Slack::new(&fd, 1.0).unwrap().natural_width(l1).unwrap();
            assert!((w - l1.powf(-0.5)).abs() < 1e-13, "{l1}: {w}");
            let w = Slack::new(&nh, 1.0).unwrap().natural_width(l1).unwrap();
            assert!((w - l1.powf(-0.5)).abs() < 1e-13, "{l1}: {w}");
        }
    }

    /// The relaxed tensions are the derivatives of the relaxed energy, and
    /// the hand-coded slopes the derivatives of the tensions, in each state
    /// (central differences).
    #[test]
    fn relaxed_tensions_match_finite_differences_of_the_energy() {
        let law = FungDemiray::new(0.3, 2.0).unwrap();
        let s = Slack::new(&law, 0.96).unwrap();
        let h = 1e-6;
        for (l1, l2, want) in [
            (1.15, 1.02, Tautness::Taut),
            (1.12, 0.98, Tautness::WrinkledAcross2),
            (0.98, 1.13, Tautness::WrinkledAcross1),
            (1.01, 1.0, Tautness::Slack),
        ] {
            let (state, _) = s.state(l1, l2).unwrap();
            assert_eq!(state, want, "({l1}, {l2})");
            let t = s.tensions(l1, l2).unwrap();
            let e = |a: f64, b: f64| s.energy(a, b).unwrap();
            let t1 = (e(l1 + h, l2) - e(l1 - h, l2)) / (2.0 * h);
            let t2 = (e(l1, l2 + h) - e(l1, l2 - h)) / (2.0 * h);
            let close = |x: f64, y: f64| (x - y).abs() <= 1e-6 * (1.0 + y.abs());
            if state != Tautness::Slack {
                assert!(close(t.t1, t1) || state == Tautness::WrinkledAcross1, "{want:?} t1 {} vs {t1}", t.t1);
                assert!(close(t.t2, t2), "{want:?} t2 {} vs {t2}", t.t2);
            }
            let tt = |a: f64, b: f64| s.tensions(a, b).unwrap();
            match state {
                Tautness::Taut => {
                    assert!(close(t.dt1_dl1, (tt(l1 + h, l2).t1 - tt(l1 - h, l2).t1) / (2.0 * h)));
                    assert!(close(t.dt1_dl2, (tt(l1, l2 + h).t1 - tt(l1, l2 - h).t1) / (2.0 * h)));
                    assert!(close(t.dt2_dl2, (tt(l1, l2 + h).t2 - tt(l1, l2 - h).t2) / (2.0 * h)));
                }
                Tautness::WrinkledAcross2 => {
                    assert!(close(t.dt1_dl1, (tt(l1 + h, l2).t1 - tt(l1 - h, l2).t1) / (2.0 * h)));
                    assert_eq!((t.t2, t.dt1_dl2), (0.0, 0.0));
                    // The string's tension does not depend on the wrinkled width.
                    assert_eq!(tt(l1, l2 * 0.99).t1, t.t1);
                }
                Tautness::WrinkledAcross1 => {
                    assert!(close(t.dt2_dl2, (tt(l1, l2 + h).t2 - tt(l1, l2 - h).t2) / (2.0 * h)));
                }
                Tautness::Slack => {
                    assert_eq!(e(l1, l2), 0.0);
                    assert!(t.t1.abs() < 1e-9 * law.modulus() && t.t2 == 0.0, "{t:?}");
                }
            }
        }
    }

    /// Across the wrinkling boundary `t2 = 0` the relaxed tensions are
    /// continuous: taut just inside, wrinkled just outside, the same `t1`.
    #[test]
    fn relaxed_tensions_are_continuous_where_the_hoop_wrinkles() {
        let law = FungDemiray::new(0.3, 2.0).unwrap();
        let s = Slack::new(&law, 0.96).unwrap();
        let l1 = 1.2;
        let boundary = s.natural_width(0.96 * l1).unwrap() / 0.96;
        let inside = s.tensions(l1, boundary * (1.0 + 1e-9)).unwrap();
        let outside = s.tensions(l1, boundary * (1.0 - 1e-9)).unwrap();
        assert_eq!(s.state(l1, boundary * (1.0 + 1e-9)).unwrap().0, Tautness::Taut);
        assert_eq!(s.state(l1, boundary * (1.0 - 1e-9)).unwrap().0, Tautness::WrinkledAcross2);
        assert!((inside.t1 - outside.t1).abs() < 1e-8 * inside.t1, "{inside:?} {outside:?}");
        assert!(inside.t2.abs() < 1e-8 * inside.t1);
    }

    /// No force up to the onset depth; beyond it the force rises linearly
    /// (a string's tension grows with its stretch, unlike the stress-free
    /// membrane's d³): F/(d − d_t) tends to a constant as d → d_t.
    #[test]
    fn a_slack_membrane_carries_nothing_until_taut_then_rises_linearly() {
        let law = FungDemiray::new(0.2, 2.0).unwrap();
        let solver = SlackIndentation::with_onset(&law, 3.0, G, opts()).unwrap();
        assert!((solver.onset_depth() - 3.0).abs() < 1e-12);
        let depths = [1.0, 2.999, 3.0, 3.01, 3.02, 3.04, 6.0, 12.0];
        let f: Vec<f64> = solver.solve_curve(&depths).unwrap().iter().map(|s| s.force).collect();
        assert_eq!(&f[..3], &[0.0, 0.0, 0.0]);
        let slopes = [f[3] / 0.01, f[4] / 0.02, f[5] / 0.04];
        println!("F/(d − d_t) at 0.01, 0.02, 0.04 mm: {slopes:?}");
        // Linear start: the slope changes by O(d − d_t), doubling the step doubles the change.
        let (c1, c2) = (slopes[1] - slopes[0], slopes[2] - slopes[1]);
        assert!(slopes[0] > 0.0 && c1.abs() < 0.05 * slopes[0], "{slopes:?}");
        assert!((c2 / c1 - 2.0).abs() < 0.3, "{slopes:?}");
        // The analytic limit: a string of small-strain stiffness 3μ (the
        // Fung–Demiray strip's) stretched by L − L_t ≈ (d_t/L_t)(d − d_t) gives
        // C = 3μ(L − L_t)/ln(A/a) and F = 2πC d/L, so F/(d − d_t) → 6πμ d_t²/(L_t² ln(A/a)).
        let (span, ln) = (G.clamp_radius - G.probe_radius, (G.clamp_radius / G.probe_radius).ln());
        let limit = 6.0 * std::f64::consts::PI * 0.2 * 9.0 / ((span * span + 9.0) * ln);
        let extrapolated = 2.0 * slopes[0] - slopes[1];
        assert!((extrapolated - limit).abs() < 1e-3 * limit, "{extrapolated} vs {limit}");
        assert!(f[6] > f[5] && f[7] > f[6]);
    }

    /// While the whole annulus is wrinkled, the shooting with the relaxed law
    /// and the cone's quadrature (two independent computations) agree.
    #[test]
    fn shooting_reproduces_the_cone_while_everything_is_wrinkled() {
        let law = FungDemiray::new(0.2, 2.0).unwrap();
        let solver = SlackIndentation::with_onset(&law, 4.0, G, opts()).unwrap();
        let depths = [4.05, 4.2, 4.4];
        let shot = solver.solve_curve(&depths).unwrap();
        let mut checked = 0;
        for (d, s) in depths.iter().zip(&shot) {
            let cone = solver.cone(*d).unwrap().unwrap();
            if !cone.wrinkled_everywhere {
                continue;
            }
            checked += 1;
            println!("d {d}: shooting {:.9e} N, cone {:.9e} N", s.force, cone.force);
            assert!((s.force - cone.force).abs() < 1e-7 * cone.force, "d {d}: {} vs {}", s.force, cone.force);
            assert!((s.eta_probe - cone.eta_probe).abs() < 1e-7);
            assert!((s.lambda1_probe - cone.lambda1_probe).abs() < 1e-8);
        }
        assert!(checked >= 1, "no depth with the whole annulus wrinkled");
    }

    /// Deeper, the inner annulus is taut: the cone stops being the
    /// solution, and the shot's force lies above it (the taut hoop stiffens).
    #[test]
    fn deeper_the_inner_annulus_is_taut_and_stiffer_than_the_cone() {
        let law = FungDemiray::new(0.2, 2.0).unwrap();
        let solver = SlackIndentation::with_onset(&law, 3.0, G, opts()).unwrap();
        let s = solver.solve(10.0).unwrap();
        let cone = solver.cone(10.0).unwrap().unwrap();
        assert!(!cone.wrinkled_everywhere);
        assert!(s.force > cone.force, "{} vs {}", s.force, cone.force);
        assert!(s.residual_mm < 1e-6, "{}", s.residual_mm);
    }

    /// The force converges as the integrator's tolerance tightens, across
    /// the taut and wrinkled regions.
    #[test]
    fn slack_force_converges_with_the_tolerance() {
        let law = FungDemiray::new(0.2, 2.0).unwrap();
        let depths = [3.5, 8.0, 14.0];
        let f = |rtol| {
            SlackIndentation::with_onset(&law, 3.0, G, SolverOptions::with_rtol(rtol))
                .unwrap()
                .solve_curve(&depths)
                .unwrap()
                .iter()
                .map(|s| s.force)
                .collect::<Vec<_>>()
        };
        let (a, b, c) = (f(1e-7), f(1e-9), f(1e-11));
        for i in 0..3 {
            println!("d {}: {:.10e} {:.10e} {:.10e}", depths[i], a[i], b[i], c[i]);
            assert!((b[i] - c[i]).abs() < 1e-6 * c[i], "d {}: {} vs {}", depths[i], b[i], c[i]);
            assert!((a[i] - c[i]).abs() >= (b[i] - c[i]).abs() * 0.5 || (a[i] - c[i]).abs() < 1e-9 * c[i]);
        }
    }

    /// At a vanishing slack the model tends to the stress-free membrane's
    /// (whose hoop the probe keeps in tension), so the entry's null value is
    /// the baseline.
    #[test]
    fn vanishing_slack_is_the_plain_membrane() {
        let law = FungDemiray::new(0.2, 2.0).unwrap();
        let depths = [2.0, 6.0, 12.0];
        let plain = IndentationSolver::new(&law, G, opts()).unwrap().solve_curve(&depths).unwrap();
        let slack = SlackIndentation::with_onset(&law, 0.02, G, opts()).unwrap().solve_curve(&depths).unwrap();
        for (p, s) in plain.iter().zip(&slack) {
            println!("d {}: plain {:.6e}, slack(0.02 mm) {:.6e}", p.depth, p.force, s.force);
            assert!((p.force - s.force).abs() < 2e-2 * p.force, "{} vs {}", p.force, s.force);
        }
    }

    #[test]
    fn bad_slack_is_refused() {
        let law = FungDemiray::new(0.2, 2.0).unwrap();
        assert!(SlackIndentation::new(&law, 1.01, G, opts()).is_err());
        assert!(SlackIndentation::new(&law, 0.2, G, opts()).is_err());
        assert!(SlackIndentation::new(&law, f64::NAN, G, opts()).is_err());
        assert!(SlackIndentation::with_onset(&law, -1.0, G, opts()).is_err());
        let s = SlackIndentation::with_onset(&law, 2.0, G, opts()).unwrap();
        assert!(matches!(s.solve_curve(&[1e3]), Err(SolveError::DepthBeyondGeometry { .. })));
    }
}
