//! Synthetic recordings with hidden effects — none, one, or two at once —
//! and the blind evaluation of [`crate::identify::diagnose`] on them. This
//! module owns the generator behind `keyhole synth` ([`generate`],
//! [`generate_effects`]); the probe protocols are in [`protocol`] and the
//! evaluation behind `keyhole synth --evaluate N` in [`mod@evaluate`]. A case
//! draws the elastic parameters, the noise, the force offset, a protocol and
//! the effects' parameters from a seeded generator and returns recordings in
//! the shared format; the analysis sees only their CSV text. The generator
//! must not reuse the analysis's approximations (see [`generate_effects`]:
//! no inverse crime), and this module writes no files: the caller does.

pub mod evaluate;
pub mod membrane_fe;
pub mod protocol;

pub use evaluate::{evaluate, run_case, run_generated, Evaluation, Outcome};
pub use protocol::Protocol;

use crate::identify::diagnose::hypotheses::{plate_stiffness, Kind};
use crate::io::recording::Recording;
use crate::mechanics::material::FungDemiray;
use crate::mechanics::membrane::slack::lambda0_for_onset;
use crate::mechanics::membrane::{Geometry, IndentationSolver, Prestretched, SolveError, SolverOptions};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};

/// What the generator hid in a case.
#[derive(Debug, Clone)]
pub struct Truth {
    /// The first hidden effect (`none` when nothing is hidden).
    pub effect: Kind,
    /// Every hidden effect.
    pub effects: Vec<Kind>,
    pub protocol: Protocol,
    pub mu: f64,
    pub gamma: f64,
    pub offset_n: f64,
    pub noise_n: f64,
    /// The effects' parameters by catalogue name.
    pub params: Vec<(String, f64)>,
    /// The first effect's main parameter's true value.
    pub main: Option<f64>,
}

/// A generated case: the truth and the recordings.
#[derive(Debug, Clone)]
pub struct Case {
    pub truth: Truth,
    pub recordings: Vec<Recording>,
}

/// Why a case could not be generated.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    #[error(transparent)]
    Solve(#[from] SolveError),
    #[error(transparent)]
    Material(#[from] crate::mechanics::material::MaterialError),
    #[error(transparent)]
    Elements(#[from] membrane_fe::FeError),
    #[error("at least 60 samples are needed, got {0}")]
    TooFewSamples(usize),
    #[error("at most {max} samples can be generated, got {got}")]
    TooManySamples { got: usize, max: usize },
    #[error("the rate exponent {0} is outside 0 to 1 (the catalogue's range for rate_dependence)")]
    RateExponent(f64),
    #[error("{0} and {1} describe one mechanism two ways and are not generated together")]
    Incompatible(&'static str, &'static str),
}

/// Most samples of one case.
pub const MAX_SAMPLES: usize = 200_000;

/// Frusta of the generator's slack-membrane elements (and twice as many
/// for the Richardson step).
const SLACK_ELEMENTS: usize = 100;

/// Reference tolerance of the generator (the analysis uses 1e-9 on a grid).
const GENERATOR_RTOL: f64 = 1e-11;

/// Depth step (mm) of the generator's retry when a curve's continuation fails.
const RETRY_DEPTH_STEP: f64 = 1e-4;

/// Below this depth (mm) the generator scales the force from a solve at it:
/// the shooting solver's bootstrap can fail at depths of a few hundredths of
/// a millimetre at tolerance 1e-11, and there the force (≈ 1e-6 N) follows
/// its small-depth law to relative accuracy `(d/A)²`.
const SMALL_DEPTH: f64 = 0.25;

/// Unit-modulus membrane force at each depth, solved directly at each one
/// (depths below [`SMALL_DEPTH`] scaled by the small-depth law: Föppl `d³`
/// for a stress-free membrane, linear `d` for a pre-tensioned one).
///
/// The continuation through thousands of nearly equal depths can fail at
/// tolerance 1e-11 (seeds 7000035 and 7000064 of the evaluation: shooting
/// did not converge near 1 mm); then the curve is solved again at depths
/// rounded to [`RETRY_DEPTH_STEP`] (an error of at most `F′ · 5e-5 mm`,
/// about 1e-5 N, far below the 2–6 mN noise), still at 1e-11, and last at
/// tolerance 1e-10 (ten times the analysis's).
fn unit_forces(gamma: f64, clamp: Clamp, depths: &[f64]) -> Result<Vec<f64>, SynthError> {
    let law = FungDemiray::new(1.0, gamma)?;
    if let Clamp::Slack { onset } = clamp {
        // The generator's own method: finite elements on the relaxed energy
        // (the analysis shoots), Richardson-extrapolated from 100 and 200
        // frusta (within 1e-6 of the shooting in `membrane_fe`'s test).
        let lambda0 = lambda0_for_onset(onset, Geometry::SEED_RIG)?;
        return Ok(membrane_fe::slack_forces(&law, lambda0, Geometry::SEED_RIG, SLACK_ELEMENTS, depths)?);
    }
    let Clamp::Stretched { lambda0 } = clamp else { unreachable!("slack handled above") };
    let solve_at: Vec<f64> = depths.iter().map(|&d| if d > 0.0 && d < SMALL_DEPTH { SMALL_DEPTH } else { d }).collect();
    let positive: Vec<f64> = solve_at.iter().map(|d| d.max(SMALL_DEPTH)).collect();
    let rounded: Vec<f64> =
        positive.iter().map(|d| ((d / RETRY_DEPTH_STEP).round() * RETRY_DEPTH_STEP).max(SMALL_DEPTH)).collect();
    let solve = |at: &[f64], rtol: f64| -> Result<Vec<crate::mechanics::membrane::Solution>, SynthError> {
        let opts = SolverOptions::with_rtol(rtol);
        Ok(if lambda0 == 1.0 {
            IndentationSolver::new(&law, Geometry::SEED_RIG, opts)?.solve_curve(at)?
        } else {
            let pre = Prestretched::new(&law, lambda0)?;
            IndentationSolver::new(&pre, Geometry::SEED_RIG, opts)?.solve_curve(at)?
        })
    };
    let sols = solve(&positive, GENERATOR_RTOL)
        .or_else(|_| solve(&rounded, GENERATOR_RTOL))
        .or_else(|_| solve(&rounded, 10.0 * GENERATOR_RTOL))?;
    let power = if lambda0 == 1.0 { 3 } else { 1 };
    Ok(sols
        .iter()
        .zip(depths)
        .map(|(s, &d)| {
            if d <= 0.0 {
                0.0
            } else if d < SMALL_DEPTH {
                s.force * (d / SMALL_DEPTH).powi(power)
            } else {
                s.force
            }
        })
        .collect())
}

/// How the membrane sits in its clamp: pre-stretched by `λ0 ≥ 1` (1: stress
/// free), or slack, taut only beyond the probe depth `onset` (mm).
#[derive(Debug, Clone, Copy)]
enum Clamp {
    Stretched { lambda0: f64 },
    Slack { onset: f64 },
}

fn pick(rng: &mut StdRng, lo: f64, hi: f64) -> f64 {
    rng.random_range(lo..hi)
}

/// Generates one case with `kind` hidden (or none), `samples` samples in all.
pub fn generate(kind: Kind, seed: u64, samples: usize) -> Result<Case, SynthError> {
    generate_effects(&[kind], seed, samples)
}

/// A protocol that can show every effect of `effects`.
fn protocol_for(effects: &[Kind], rng: &mut StdRng, three_terms: bool) -> Protocol {
    let has = |k: Kind| effects.contains(&k);
    let relax = has(Kind::ViscoelasticRelaxation) || has(Kind::PowerLawRelaxation);
    if three_terms {
        return Protocol::Staircase { hold_s: 100 };
    }
    if has(Kind::RateDependence) {
        return Protocol::TwoRates(10);
    }
    if has(Kind::Damage) {
        return Protocol::RisingCycles;
    }
    if has(Kind::Preconditioning) {
        return if relax || rng.random_bool(0.5) {
            Protocol::CyclesWithHold(3)
        } else {
            Protocol::Cycles(rng.random_range(3..=4))
        };
    }
    if relax {
        return match rng.random_range(0..4) {
            0 => Protocol::LoadHoldUnload,
            1 => Protocol::TwoRates(8),
            2 => Protocol::Staircase { hold_s: 30 },
            _ => Protocol::CyclesWithHold(2),
        };
    }
    if has(Kind::LoadCellDrift) {
        return match rng.random_range(0..3) {
            0 => Protocol::LoadHoldUnload,
            1 => Protocol::Staircase { hold_s: 30 },
            _ => Protocol::CyclesWithHold(2),
        };
    }
    match rng.random_range(0..6) {
        0 => Protocol::Loading,
        1 => Protocol::LoadHoldUnload,
        2 => Protocol::Cycles(3),
        3 => Protocol::Staircase { hold_s: 30 },
        4 => Protocol::CyclesWithHold(2),
        _ => Protocol::TwoRates(8),
    }
}

/// What a caller may fix instead of drawing it (the tests' exact cases).
#[derive(Debug, Clone, Copy, Default)]
pub struct Overrides {
    /// The protocol (drawn to suit the effects otherwise).
    pub protocol: Option<Protocol>,
    /// The rate exponent `m` of `rate_dependence` (drawn in 0.05–0.2 otherwise).
    pub rate_exponent: Option<f64>,
}

/// Generates one case with every effect of `effects` hidden at once.
///
/// **No inverse crime.** The analysis interpolates unit curves solved on a
/// 97-node depth grid at solver tolerance 1e-9, updates viscoelastic history
/// recursively per sample (exact for piecewise-linear input) and writes a
/// power law as a 28-node spectrum. The generator instead solves the
/// boundary value problem directly at every sample depth at tolerance
/// 1e-11; integrates each Prony term with the implicit trapezoidal rule on
/// four sub-steps per sample interval (the elastic force solved at every
/// sub-step); convolves a power law directly (product midpoint rule on two
/// sub-steps); and inverts the rig compliance on a fine grid of 4,000
/// membrane depths by linear interpolation instead of Newton on a spline.
///
/// **Ranges** (physical and detectable at the drawn noise of 2–6 mN on
/// forces of a few newtons, seed 000's scale): μ 0.12–0.30 N/mm, γ 1.5–3.5,
/// offset ±0.03 N, depth 10–14 mm at 0.5–2 mm/s; relaxation g 0.15–0.40 with
/// τ 2–15 s, or (a quarter of single cases) three terms g 0.08–0.15 each
/// with τ in 0.5–3, 5–30 and 60–300 s on a staircase with 100 s holds; power
/// law g 0.2–0.4, t0 0.5–5 s, α 0.2–0.8; preconditioning s 0.12–0.30, c0
/// 0.7–2 over 3–4 cycles; damage s 0.15–0.35 on rising cycles; bending with
/// plate stiffness 0.01–0.03 N/mm; pre-strain 2–6 %; a slack membrane taut
/// from a probe depth of 1–5 mm (λ0 0.97–0.999), solved at every sample depth
/// by the generator's own finite elements on the relaxed energy
/// ([`membrane_fe`]; the analysis shoots on a node grid); contact-point offset
/// 0.6–1.5 mm either way; rig compliance 0.15–0.5 mm/N; load-cell drift of
/// 0.02–0.05 N over the recording, either sign; rate dependence with
/// exponent 0.05–0.2 on two recordings 10× apart in rate, the modulus of
/// each scaled by `(v/v₁)^m` at the path's exact rate (the analysis
/// estimates the rate from the samples' slope).
pub fn generate_effects(effects: &[Kind], seed: u64, samples: usize) -> Result<Case, SynthError> {
    generate_with(effects, seed, samples, &Overrides::default())
}

/// [`generate_effects`] with some draws fixed by `fixed` (the random
/// stream is drawn the same either way).
pub fn generate_with(effects: &[Kind], seed: u64, samples: usize, fixed: &Overrides) -> Result<Case, SynthError> {
    if samples < 60 {
        return Err(SynthError::TooFewSamples(samples));
    }
    if samples > MAX_SAMPLES {
        return Err(SynthError::TooManySamples { got: samples, max: MAX_SAMPLES });
    }
    if let Some(m) = fixed.rate_exponent.filter(|m| !(0.0..=1.0).contains(m)) {
        return Err(SynthError::RateExponent(m));
    }
    let effects: Vec<Kind> = effects.iter().copied().filter(|k| *k != Kind::None).collect();
    for (i, a) in effects.iter().enumerate() {
        for b in &effects[i + 1..] {
            if a.excludes(*b) {
                return Err(SynthError::Incompatible(a.id(), b.id()));
            }
        }
    }
    let has = |k: Kind| effects.contains(&k);
    let mut rng = StdRng::seed_from_u64(seed ^ 0x006b_6579_686f_6c65);
    let mu = pick(&mut rng, 0.12, 0.30);
    let gamma = pick(&mut rng, 1.5, 3.5);
    let offset = pick(&mut rng, -0.03, 0.03);
    let noise = pick(&mut rng, 0.002, 0.006);
    let dmax = pick(&mut rng, 10.0, 14.0);
    let rate = pick(&mut rng, 0.5, 2.0);
    let three_terms = effects == [Kind::ViscoelasticRelaxation] && rng.random_bool(0.25);
    let protocol = protocol_for(&effects, &mut rng, three_terms);
    let protocol = fixed.protocol.unwrap_or(protocol);
    let mut params: Vec<(String, f64)> = vec![];
    let mut set = |n: &str, v: f64| {
        params.push((n.to_string(), v));
        v
    };
    let mut prony: Vec<(f64, f64)> = vec![];
    let (mut power, mut soft, mut c0, mut dplate, mut e0, mut delta, mut comp, mut dmg, mut drift_total) =
        (None, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let mut slack_onset = 0.0;
    let mut rate_m = 0.0;
    let mut mains = vec![];
    for &k in &effects {
        let main = match k {
            Kind::None => 0.0,
            Kind::ViscoelasticRelaxation if three_terms => {
                let mut total = 0.0;
                for (j, (lo, hi)) in [(0.5, 3.0), (5.0, 30.0), (60.0, 300.0)].into_iter().enumerate() {
                    let g = pick(&mut rng, 0.08, 0.15);
                    let tau = pick(&mut rng, lo, hi);
                    set(&format!("g{}", j + 1), g);
                    set(&format!("tau{}_s", j + 1), tau);
                    prony.push((g, tau));
                    total += g;
                }
                set("g_total", total)
            }
            Kind::ViscoelasticRelaxation => {
                let g = set("g", pick(&mut rng, 0.15, 0.4));
                prony.push((g, set("tau_s", pick(&mut rng, 2.0, 15.0))));
                set("g_total", g);
                g
            }
            Kind::PowerLawRelaxation => {
                let g = set("g", pick(&mut rng, 0.2, 0.4));
                power = Some((g, set("t0_s", pick(&mut rng, 0.5, 5.0)), set("alpha", pick(&mut rng, 0.2, 0.8))));
                g
            }
            Kind::Preconditioning => {
                soft = set("s", pick(&mut rng, 0.12, 0.3));
                c0 = set("c0", pick(&mut rng, 0.7, 2.0));
                let n = protocol.cycles() as f64;
                set("softening_last", soft * (1.0 - (-(n - 1.0) / c0).exp()))
            }
            Kind::Damage => {
                dmg = set("damage_s", pick(&mut rng, 0.15, 0.35));
                dmg
            }
            Kind::BendingStiffness => {
                let k = pick(&mut rng, 0.01, 0.03);
                dplate = set("D_N_mm", k / plate_stiffness(1.0, Geometry::SEED_RIG));
                dplate
            }
            Kind::Pretension => {
                e0 = set("prestrain", pick(&mut rng, 0.02, 0.06));
                e0
            }
            Kind::SlackMembrane => {
                slack_onset = set("slack_depth_mm", pick(&mut rng, 1.0, 5.0));
                slack_onset
            }
            Kind::DisplacementOffset => {
                let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                delta = set("delta_mm", sign * pick(&mut rng, 0.6, 1.5));
                delta
            }
            Kind::InstrumentCompliance => {
                comp = set("c_mm_per_N", pick(&mut rng, 0.15, 0.5));
                comp
            }
            Kind::LoadCellDrift => {
                let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                drift_total = sign * pick(&mut rng, 0.02, 0.05);
                drift_total
            }
            Kind::RateDependence => {
                let m = pick(&mut rng, 0.05, 0.2);
                rate_m = set("rate_exponent", fixed.rate_exponent.unwrap_or(m));
                rate_m
            }
        };
        mains.push(main);
    }
    let normal = Normal::new(0.0, noise).expect("positive noise");
    let paths = protocol::paths(protocol, dmax, rate);
    let per = samples / paths.len();
    let kplate = plate_stiffness(dplate, Geometry::SEED_RIG);
    let clamp = if has(Kind::SlackMembrane) {
        Clamp::Slack { onset: slack_onset }
    } else {
        Clamp::Stretched { lambda0: 1.0 + e0 }
    };
    let soften = |c: u32| 1.0 - soft * (1.0 - (-(c as f64 - 1.0) / c0).exp());
    // Compliant rig: unit curve on 4,000 membrane depths, inverted per cycle.
    let fine_m: Vec<f64> = (0..=4000).map(|i| (dmax + 2.0) * i as f64 / 4000.0).collect();
    let fine_u = if has(Kind::InstrumentCompliance) { unit_forces(gamma, clamp, &fine_m)? } else { vec![] };
    // The drift runs from the start of each recording (tared at its start).
    let longest_t: f64 = paths.iter().map(|p| p.duration()).fold(0.0, f64::max);
    let drift = drift_total / longest_t.max(1e-9);
    if has(Kind::LoadCellDrift) {
        params.push(("drift_N_per_s".into(), drift));
        mains[effects.iter().position(|k| *k == Kind::LoadCellDrift).expect("present")] = drift;
    }
    // Each path's modulus factor (v/v₁)^m, at the path's exact first-segment rate.
    let path_rate = |p: &protocol::Path| {
        let ((t0, d0), (t1, d1)) = (p.knots[0], p.knots[1]);
        (d1 - d0).abs() / (t1 - t0)
    };
    let v1 = path_rate(&paths[0]);
    // Elastic force along a (fine) depth history with its cycles, the
    // modulus (membrane and plate) scaled by `rf`.
    let elastic = |d_rec: &[f64], cyc: &[u32], rf: f64| -> Result<Vec<f64>, SynthError> {
        let kplate = kplate * rf;
        let d_off: Vec<f64> = d_rec.iter().map(|d| d - delta).collect();
        let (d_mem, u): (Vec<f64>, Vec<f64>) = if has(Kind::InstrumentCompliance) {
            d_off
                .iter()
                .zip(cyc)
                .map(|(&d, &c)| {
                    if d <= 0.0 {
                        return (d, 0.0);
                    }
                    let m = rf * mu * soften(c);
                    let rec = |k: usize| fine_m[k] + comp * (m * fine_u[k] + kplate * fine_m[k]);
                    let (mut lo, mut hi) = (0usize, fine_m.len() - 1);
                    while hi - lo > 1 {
                        let mid = (lo + hi) / 2;
                        if rec(mid) < d {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    let w = ((d - rec(lo)) / (rec(hi) - rec(lo))).clamp(0.0, 1.0);
                    (fine_m[lo] + w * (fine_m[hi] - fine_m[lo]), fine_u[lo] + w * (fine_u[hi] - fine_u[lo]))
                })
                .unzip()
        } else {
            let u = unit_forces(gamma, clamp, &d_off)?;
            (d_off, u)
        };
        let mut out = Vec::with_capacity(u.len());
        let (mut m_max, mut u_max) = (0.0f64, 0.0f64);
        for i in 0..u.len() {
            let mut f = rf * mu * soften(cyc[i]) * u[i] + kplate * d_mem[i].max(0.0);
            if has(Kind::Damage) {
                if d_mem[i] >= m_max {
                    m_max = d_mem[i];
                    u_max = u[i];
                } else if u_max > 0.0 {
                    f *= 1.0 - dmg * (1.0 - u[i] / u_max);
                }
            }
            out.push(f);
        }
        Ok(out)
    };
    let mut recordings = vec![];
    for path in &paths {
        let rf = (path_rate(path) / v1).powf(rate_m);
        let t_end = path.duration();
        let times: Vec<f64> = (0..per).map(|k| t_end * k as f64 / (per - 1) as f64).collect();
        let (depth, cycle): (Vec<f64>, Vec<u32>) = times.iter().map(|&t| path.at(t)).unzip();
        let force = if !prony.is_empty() || power.is_some() {
            let sub = if power.is_some() { 2 } else { 4 };
            let fine_t: Vec<f64> =
                (0..(per - 1) * sub + 1).map(|j| t_end * j as f64 / ((per - 1) * sub) as f64).collect();
            let (fine_d, fine_c): (Vec<f64>, Vec<u32>) = fine_t.iter().map(|&t| path.at(t)).unzip();
            let fe = elastic(&fine_d, &fine_c, rf)?;
            let f = match power {
                Some((g, t0, alpha)) => power_law_direct(&fine_t, &fe, g, t0, alpha),
                None => qlv_trapezoid(&fine_t, &fe, &prony),
            };
            (0..per).map(|k| f[k * sub]).collect()
        } else {
            elastic(&depth, &cycle, rf)?
        };
        let force: Vec<f64> =
            force.iter().zip(&times).map(|(f, t)| f + offset + drift * t + normal.sample(&mut rng)).collect();
        let mut rec = Recording::new(Geometry::SEED_RIG.probe_radius, Geometry::SEED_RIG.clamp_radius, depth, force);
        rec.time_s = Some(times);
        rec.cycle = Some(cycle);
        rec.set_meta("sample", format!("synthetic case {seed}"));
        rec.set_meta("source", "keyhole synth (hidden effect not recorded here)");
        recordings.push(rec);
    }
    let truth = Truth {
        effect: effects.first().copied().unwrap_or(Kind::None),
        main: if effects.is_empty() { None } else { Some(mains[0]) },
        effects,
        protocol,
        mu,
        gamma,
        offset_n: offset,
        noise_n: noise,
        params,
    };
    Ok(Case { truth, recordings })
}

/// QLV force by the implicit trapezoidal rule on each Prony term's
/// `H' = Fe' − H/τ` (a different scheme from the analysis's exact recursion).
fn qlv_trapezoid(t: &[f64], fe: &[f64], terms: &[(f64, f64)]) -> Vec<f64> {
    let g_sum: f64 = terms.iter().map(|p| p.0).sum();
    let mut h = vec![fe[0]; terms.len()];
    let mut out = vec![fe[0]];
    for k in 1..t.len() {
        let dt = t[k] - t[k - 1];
        let mut hist = 0.0;
        for (hj, &(g, tau)) in h.iter_mut().zip(terms) {
            let a = dt / (2.0 * tau);
            *hj = ((1.0 - a) * *hj + (fe[k] - fe[k - 1])) / (1.0 + a);
            hist += g * *hj;
        }
        out.push((1.0 - g_sum) * fe[k] + hist);
    }
    out
}

/// QLV force with `G = 1 − g + g(1 + t/t0)^{−α}` by direct convolution: each
/// increment of `Fe` is placed at the middle of its interval (product
/// midpoint rule, O(N²)), not through any spectrum.
fn power_law_direct(t: &[f64], fe: &[f64], g: f64, t0: f64, alpha: f64) -> Vec<f64> {
    let n = t.len();
    let mut out = vec![fe[0]; n];
    let mids: Vec<(f64, f64)> = (1..n).map(|j| (0.5 * (t[j] + t[j - 1]), fe[j] - fe[j - 1])).collect();
    for k in 1..n {
        let mut f = fe[0];
        for &(tm, df) in &mids[..k] {
            if df != 0.0 {
                f += df * (1.0 - g + g * (1.0 + (t[k] - tm).max(0.0) / t0).powf(-alpha));
            }
        }
        out[k] = f;
    }
    out
}
