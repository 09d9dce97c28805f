//! Synthetic recordings with one hidden effect (or none), and the blind
//! evaluation of [`crate::identify::diagnose`] on them. This module owns the
//! generator behind `keyhole synth` and the evaluation behind `keyhole synth
//! --evaluate N`. A case draws the elastic parameters, the noise, the force
//! offset, a protocol and the effect's parameters from a seeded generator and
//! returns recordings in the shared format; the analysis sees only their CSV
//! text. The generator must not reuse the analysis's approximations (see
//! [`generate`]: no inverse crime), and this module writes no files: the
//! caller does.

use crate::identify::diagnose::hypotheses::{plate_stiffness, Kind};
use crate::identify::diagnose::{self, Diagnosis};
use crate::identify::progress::Progress;
use crate::io::recording::Recording;
use crate::mechanics::material::FungDemiray;
use crate::mechanics::membrane::{Geometry, IndentationSolver, Prestretched, SolveError, SolverOptions};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

/// Protocols of the probe.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Protocol {
    /// One ramp to the largest depth.
    Loading,
    /// Ramp, 40 s hold, ramp back.
    LoadHoldUnload,
    /// `n` load–unload triangles.
    Cycles(u32),
    /// Two recordings of one load–unload triangle, the second 8× faster.
    TwoRates,
}

impl Protocol {
    pub fn name(self) -> String {
        match self {
            Protocol::Loading => "loading".into(),
            Protocol::LoadHoldUnload => "load-hold-unload".into(),
            Protocol::Cycles(n) => format!("{n} cycles"),
            Protocol::TwoRates => "two rates".into(),
        }
    }
}

/// What the generator hid in a case.
#[derive(Debug, Clone)]
pub struct Truth {
    pub effect: Kind,
    pub protocol: Protocol,
    pub mu: f64,
    pub gamma: f64,
    pub offset_n: f64,
    pub noise_n: f64,
    /// The effect's parameters by catalogue name.
    pub params: Vec<(String, f64)>,
    /// The main parameter's true value.
    pub main: Option<f64>,
}

/// A generated case: the truth and the recordings.
#[derive(Debug, Clone)]
pub struct Case {
    pub truth: Truth,
    pub recordings: Vec<Recording>,
}

/// Piecewise-linear path: knots `(t, d)` and the cycle of each segment.
struct Path {
    knots: Vec<(f64, f64)>,
    cycles: Vec<u32>,
}

impl Path {
    fn duration(&self) -> f64 {
        self.knots.last().map(|k| k.0).unwrap_or(0.0)
    }
    fn at(&self, t: f64) -> (f64, u32) {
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

fn triangle(knots: &mut Vec<(f64, f64)>, cycles: &mut Vec<u32>, dmax: f64, rate: f64, c: u32) {
    let t0 = knots.last().map(|k| k.0).unwrap_or(0.0);
    if knots.is_empty() {
        knots.push((0.0, 0.0));
    }
    knots.push((t0 + dmax / rate, dmax));
    knots.push((t0 + 2.0 * dmax / rate, 0.0));
    cycles.extend([c, c]);
}

/// The paths (one per recording) of a protocol.
fn paths(p: Protocol, dmax: f64, rate: f64) -> Vec<Path> {
    match p {
        Protocol::Loading => vec![Path { knots: vec![(0.0, 0.0), (dmax / rate, dmax)], cycles: vec![1] }],
        Protocol::LoadHoldUnload => {
            let t1 = dmax / rate;
            vec![Path {
                knots: vec![(0.0, 0.0), (t1, dmax), (t1 + 40.0, dmax), (2.0 * t1 + 40.0, 0.0)],
                cycles: vec![1, 1, 1],
            }]
        }
        Protocol::Cycles(n) => {
            let (mut k, mut c) = (vec![], vec![]);
            for i in 1..=n {
                triangle(&mut k, &mut c, dmax, rate, i);
            }
            vec![Path { knots: k, cycles: c }]
        }
        Protocol::TwoRates => [rate, 8.0 * rate]
            .iter()
            .map(|&r| {
                let (mut k, mut c) = (vec![], vec![]);
                triangle(&mut k, &mut c, dmax, r, 1);
                Path { knots: k, cycles: c }
            })
            .collect(),
    }
}

/// Why a case could not be generated.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    #[error(transparent)]
    Solve(#[from] SolveError),
    #[error(transparent)]
    Material(#[from] crate::mechanics::material::MaterialError),
    #[error("at least 60 samples are needed, got {0}")]
    TooFewSamples(usize),
}

/// Reference tolerance of the generator (the analysis uses 1e-9 on a grid).
const GENERATOR_RTOL: f64 = 1e-11;

/// Below this depth (mm) the generator scales the force from a solve at it:
/// the shooting solver's bootstrap can fail at depths of a few hundredths of
/// a millimetre at tolerance 1e-11, and there the force (≈ 1e-6 N) follows
/// its small-depth law to relative accuracy `(d/A)²`.
const SMALL_DEPTH: f64 = 0.25;

/// Membrane force (N) at each depth, solved directly at each one (depths
/// below [`SMALL_DEPTH`] scaled by the small-depth law: Föppl `d³` for a
/// stress-free membrane, linear `d` for a pre-tensioned one).
fn membrane_forces(mu: f64, gamma: f64, lambda0: f64, depths: &[f64]) -> Result<Vec<f64>, SynthError> {
    let law = FungDemiray::new(mu, gamma)?;
    let opts = SolverOptions::with_rtol(GENERATOR_RTOL);
    let solve_at: Vec<f64> = depths.iter().map(|&d| if d > 0.0 && d < SMALL_DEPTH { SMALL_DEPTH } else { d }).collect();
    let sols = if lambda0 == 1.0 {
        IndentationSolver::new(&law, Geometry::SEED_RIG, opts)?.solve_curve(&solve_at)?
    } else {
        let pre = Prestretched::new(&law, lambda0)?;
        IndentationSolver::new(&pre, Geometry::SEED_RIG, opts)?.solve_curve(&solve_at)?
    };
    let power = if lambda0 == 1.0 { 3 } else { 1 };
    Ok(sols
        .iter()
        .zip(depths)
        .map(|(s, &d)| if d > 0.0 && d < SMALL_DEPTH { s.force * (d / SMALL_DEPTH).powi(power) } else { s.force })
        .collect())
}

fn pick(rng: &mut StdRng, lo: f64, hi: f64) -> f64 {
    rng.random_range(lo..hi)
}

/// Generates one case with `kind` hidden, `samples` samples in all.
///
/// **No inverse crime.** The analysis interpolates unit curves solved on a
/// 97-node depth grid at solver tolerance 1e-9 and updates viscoelastic
/// history recursively per sample. The generator instead solves the
/// boundary value problem directly at every sample depth at tolerance
/// 1e-11; integrates the viscoelastic history with the implicit trapezoidal
/// rule on four sub-steps per sample interval (the elastic force solved at
/// every sub-step); and inverts the rig compliance on a fine grid of 4,000
/// membrane depths by linear interpolation instead of Newton on a spline.
///
/// **Ranges** (chosen to be physical and detectable at the drawn noise of
/// 2–6 mN on forces of a few newtons, seed 000's scale): μ 0.12–0.30 N/mm,
/// γ 1.5–3.5, offset ±0.03 N, depth 10–14 mm at 0.5–2 mm/s; relaxation
/// g 0.15–0.40 with τ 2–15 s (shorter than the 40 s hold, longer than a
/// sample interval); preconditioning s 0.12–0.30, c0 0.7–2 over 3–4 cycles;
/// bending with plate stiffness 0.01–0.03 N/mm (0.03–0.09 N at 3 mm, where
/// the membrane force is of that size); pre-strain 2–6 %; contact-point
/// offset 0.6–1.5 mm either way; rig compliance 0.15–0.5 mm/N (0.5–2 mm at
/// the largest forces).
pub fn generate(kind: Kind, seed: u64, samples: usize) -> Result<Case, SynthError> {
    if samples < 60 {
        return Err(SynthError::TooFewSamples(samples));
    }
    let mut rng = StdRng::seed_from_u64(seed ^ 0x006b_6579_686f_6c65);
    let mu = pick(&mut rng, 0.12, 0.30);
    let gamma = pick(&mut rng, 1.5, 3.5);
    let offset = pick(&mut rng, -0.03, 0.03);
    let noise = pick(&mut rng, 0.002, 0.006);
    let dmax = pick(&mut rng, 10.0, 14.0);
    let rate = pick(&mut rng, 0.5, 2.0);
    let protocol = match kind {
        Kind::ViscoelasticRelaxation => {
            if rng.random_bool(0.5) {
                Protocol::LoadHoldUnload
            } else {
                Protocol::TwoRates
            }
        }
        Kind::Preconditioning => Protocol::Cycles(rng.random_range(3..=4)),
        _ => match rng.random_range(0..4) {
            0 => Protocol::Loading,
            1 => Protocol::LoadHoldUnload,
            2 => Protocol::Cycles(3),
            _ => Protocol::TwoRates,
        },
    };
    let mut params: Vec<(String, f64)> = vec![];
    let mut set = |n: &str, v: f64| {
        params.push((n.to_string(), v));
        v
    };
    let (mut g, mut tau, mut soft, mut c0, mut dplate, mut e0, mut delta, mut comp) =
        (0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0);
    let main = match kind {
        Kind::None => None,
        Kind::ViscoelasticRelaxation => {
            g = set("g", pick(&mut rng, 0.15, 0.4));
            tau = set("tau_s", pick(&mut rng, 2.0, 15.0));
            Some(g)
        }
        Kind::Preconditioning => {
            soft = set("s", pick(&mut rng, 0.12, 0.3));
            c0 = set("c0", pick(&mut rng, 0.7, 2.0));
            let Protocol::Cycles(n) = protocol else { unreachable!("preconditioning cases are cyclic") };
            Some(set("softening_last", soft * (1.0 - (-(n as f64 - 1.0) / c0).exp())))
        }
        Kind::BendingStiffness => {
            let k = pick(&mut rng, 0.01, 0.03);
            dplate = set("D_N_mm", k / plate_stiffness(1.0, Geometry::SEED_RIG));
            Some(dplate)
        }
        Kind::Pretension => {
            e0 = set("prestrain", pick(&mut rng, 0.02, 0.06));
            Some(e0)
        }
        Kind::DisplacementOffset => {
            let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            delta = set("delta_mm", sign * pick(&mut rng, 0.6, 1.5));
            Some(delta)
        }
        Kind::InstrumentCompliance => {
            comp = set("c_mm_per_N", pick(&mut rng, 0.15, 0.5));
            Some(comp)
        }
    };
    let truth = Truth { effect: kind, protocol, mu, gamma, offset_n: offset, noise_n: noise, params, main };
    let normal = Normal::new(0.0, noise).expect("positive noise");
    let paths = paths(protocol, dmax, rate);
    let per = samples / paths.len();
    let mut recordings = vec![];
    for path in &paths {
        let t_end = path.duration();
        let times: Vec<f64> = (0..per).map(|k| t_end * k as f64 / (per - 1) as f64).collect();
        let (depth, cycle): (Vec<f64>, Vec<u32>) = times.iter().map(|&t| path.at(t)).unzip();
        let kplate = plate_stiffness(dplate, Geometry::SEED_RIG);
        let lambda0 = 1.0 + e0;
        // Elastic force at a recorded depth (no time dependence).
        let elastic = |d_rec: &[f64]| -> Result<Vec<f64>, SynthError> {
            if kind == Kind::InstrumentCompliance {
                return compliant_forces(mu, gamma, comp, d_rec, dmax);
            }
            let d_mem: Vec<f64> = d_rec.iter().map(|d| d - delta).collect();
            let f = membrane_forces(mu, gamma, lambda0, &d_mem)?;
            Ok(f.iter().zip(&d_mem).map(|(f, d)| f + kplate * d.max(0.0)).collect())
        };
        let mut force = if kind == Kind::ViscoelasticRelaxation {
            const SUB: usize = 4;
            let fine_t: Vec<f64> =
                (0..(per - 1) * SUB + 1).map(|j| t_end * j as f64 / ((per - 1) * SUB) as f64).collect();
            let fine_d: Vec<f64> = fine_t.iter().map(|&t| path.at(t).0).collect();
            let fe = elastic(&fine_d)?;
            let f = qlv_trapezoid(&fine_t, &fe, g, tau);
            (0..per).map(|k| f[k * SUB]).collect()
        } else {
            elastic(&depth)?
        };
        if kind == Kind::Preconditioning {
            for (f, &c) in force.iter_mut().zip(&cycle) {
                *f *= 1.0 - soft * (1.0 - (-(c as f64 - 1.0) / c0).exp());
            }
        }
        let force: Vec<f64> = force.iter().map(|f| f + offset + normal.sample(&mut rng)).collect();
        let mut rec = Recording::new(Geometry::SEED_RIG.probe_radius, Geometry::SEED_RIG.clamp_radius, depth, force);
        rec.time_s = Some(times);
        rec.cycle = Some(cycle);
        rec.set_meta("sample", format!("synthetic case {seed}"));
        rec.set_meta("source", "keyhole synth (hidden effect not recorded here)");
        recordings.push(rec);
    }
    Ok(Case { truth, recordings })
}

/// Forces when the rig deflects by `c·F`: the membrane is solved directly on
/// 4,000 membrane depths, and the recorded depth `d_m + cF(d_m)` is inverted
/// by linear interpolation.
fn compliant_forces(mu: f64, gamma: f64, c: f64, d_rec: &[f64], dmax: f64) -> Result<Vec<f64>, SynthError> {
    let m: Vec<f64> = (0..=4000).map(|i| dmax * i as f64 / 4000.0).collect();
    let f = membrane_forces(mu, gamma, 1.0, &m)?;
    let rec: Vec<f64> = m.iter().zip(&f).map(|(d, f)| d + c * f).collect();
    Ok(d_rec
        .iter()
        .map(|&d| {
            if d <= 0.0 {
                return 0.0;
            }
            let k = rec.partition_point(|&x| x < d).clamp(1, rec.len() - 1);
            let w = (d - rec[k - 1]) / (rec[k] - rec[k - 1]);
            f[k - 1] + w * (f[k] - f[k - 1])
        })
        .collect())
}

/// QLV force by the implicit trapezoidal rule on `H' = Fe' − H/τ` (a
/// different scheme from the analysis's exact recursion).
fn qlv_trapezoid(t: &[f64], fe: &[f64], g: f64, tau: f64) -> Vec<f64> {
    let mut h = fe[0];
    let mut out = vec![(1.0 - g) * fe[0] + g * h];
    for k in 1..t.len() {
        let dt = t[k] - t[k - 1];
        let a = dt / (2.0 * tau);
        h = ((1.0 - a) * h + (fe[k] - fe[k - 1])) / (1.0 + a);
        out.push((1.0 - g) * fe[k] + g * h);
    }
    out
}

/// One evaluated case.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub seed: u64,
    pub truth: Truth,
    pub verdict: Kind,
    pub ambiguous_with: Vec<Kind>,
    pub extended_rms: f64,
    pub recovered: Option<f64>,
    pub seconds: f64,
}

impl Outcome {
    pub fn verdict_right(&self) -> bool {
        self.verdict == self.truth.effect
    }
    pub fn rms_ok(&self) -> bool {
        self.extended_rms <= 1.3 * self.truth.noise_n
    }
    /// Main parameter within 20 % (vacuously true for `none`).
    pub fn main_ok(&self) -> bool {
        match (self.truth.main, self.recovered) {
            (None, _) => true,
            (Some(t), Some(r)) => (r - t).abs() <= 0.2 * t.abs(),
            _ => false,
        }
    }
    pub fn passes(&self) -> bool {
        self.verdict_right() && self.rms_ok() && self.main_ok()
    }
}

/// Generates `case` blind: the analysis sees only the CSV text.
pub fn run_case(kind: Kind, seed: u64, samples: usize) -> Result<Outcome, String> {
    let case = generate(kind, seed, samples).map_err(|e| e.to_string())?;
    let blind: Vec<Recording> = case
        .recordings
        .iter()
        .enumerate()
        .map(|(i, r)| Recording::parse(&r.to_csv_string(), &format!("case-{seed}-{i}.csv")))
        .collect::<Result<_, _>>()
        .map_err(|e| e.to_string())?;
    let started = std::time::Instant::now();
    let d: Diagnosis = diagnose::diagnose(&blind, &diagnose::Options::default(), None).map_err(|e| e.to_string())?;
    let ext = d.extended();
    let recovered = case.truth.effect.main_param().and_then(|p| d.scored(case.truth.effect).and_then(|h| h.param(p)));
    Ok(Outcome {
        seed,
        verdict: d.verdict,
        ambiguous_with: d.ambiguous_with.clone(),
        extended_rms: ext.rms(),
        recovered: if d.verdict == case.truth.effect { recovered } else { None },
        truth: case.truth,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// The blind evaluation: `n` cases cycling through the catalogue.
pub fn evaluate(n: usize, seed: u64, samples: usize, progress: Option<&dyn Progress>) -> Result<Evaluation, String> {
    let outcomes: Result<Vec<Outcome>, String> = (0..n)
        .into_par_iter()
        .map(|i| {
            let kind = Kind::ALL[i % Kind::ALL.len()];
            let r = run_case(kind, seed.wrapping_mul(1_000_003).wrapping_add(i as u64), samples);
            if let Some(p) = progress {
                p.advance(1);
            }
            r
        })
        .collect();
    Ok(Evaluation { outcomes: outcomes? })
}

/// Results of a blind evaluation.
#[derive(Debug, Clone)]
pub struct Evaluation {
    pub outcomes: Vec<Outcome>,
}

impl Evaluation {
    pub fn right_fraction(&self) -> f64 {
        self.outcomes.iter().filter(|o| o.verdict_right()).count() as f64 / self.outcomes.len().max(1) as f64
    }
    pub fn false_effects_on_none(&self) -> usize {
        self.outcomes.iter().filter(|o| o.truth.effect == Kind::None && o.verdict != Kind::None).count()
    }
    pub fn rms_failures(&self) -> usize {
        self.outcomes.iter().filter(|o| !o.rms_ok()).count()
    }
    pub fn main_failures(&self) -> usize {
        self.outcomes.iter().filter(|o| o.verdict_right() && !o.main_ok()).count()
    }
    /// Whether the acceptance criteria hold.
    pub fn meets_criteria(&self) -> bool {
        self.right_fraction() >= 0.9
            && self.false_effects_on_none() == 0
            && self.rms_failures() == 0
            && self.main_failures() == 0
    }

    /// Confusion matrix (rows: truth, columns: verdict) and the criteria.
    pub fn report(&self) -> String {
        use std::fmt::Write;
        let mut o = String::new();
        let short = |k: Kind| match k {
            Kind::None => "none",
            Kind::ViscoelasticRelaxation => "visco",
            Kind::Preconditioning => "precond",
            Kind::BendingStiffness => "bending",
            Kind::Pretension => "pretens",
            Kind::DisplacementOffset => "d_offset",
            Kind::InstrumentCompliance => "complian",
        };
        let _ = write!(o, "{:<24}", "truth \\ verdict");
        for k in Kind::ALL {
            let _ = write!(o, "{:>9}", short(k));
        }
        let _ = writeln!(o);
        for t in Kind::ALL {
            let _ = write!(o, "{:<24}", t.id());
            for v in Kind::ALL {
                let n = self.outcomes.iter().filter(|c| c.truth.effect == t && c.verdict == v).count();
                let _ = write!(o, "{:>9}", n);
            }
            let _ = writeln!(o);
        }
        let n = self.outcomes.len();
        let _ = writeln!(
            o,
            "verdict right: {} / {} ({:.1} %, target ≥ 90 %)",
            (self.right_fraction() * n as f64).round(),
            n,
            100.0 * self.right_fraction()
        );
        let _ = writeln!(o, "false effects on none cases: {} (target 0)", self.false_effects_on_none());
        let _ = writeln!(o, "extended rms > 1.3 × true noise: {} cases (target 0)", self.rms_failures());
        let _ = writeln!(o, "main parameter off by > 20 % (right verdicts): {} cases (target 0)", self.main_failures());
        let worst = self.outcomes.iter().map(|o| o.extended_rms / o.truth.noise_n).fold(0.0, f64::max);
        let _ = writeln!(o, "largest extended rms / true noise: {worst:.3}");
        let secs: Vec<f64> = self.outcomes.iter().map(|o| o.seconds).collect();
        let _ = writeln!(
            o,
            "analysis time per case: mean {:.2} s, max {:.2} s",
            secs.iter().sum::<f64>() / secs.len().max(1) as f64,
            secs.iter().copied().fold(0.0, f64::max)
        );
        for c in self.outcomes.iter().filter(|c| !c.passes()) {
            let _ = writeln!(
                o,
                "  failed: seed {} {} ({}) → {} rms/σ {:.3}, main {:?} vs {:?}",
                c.seed,
                c.truth.effect.id(),
                c.truth.protocol.name(),
                c.verdict.id(),
                c.extended_rms / c.truth.noise_n,
                c.recovered,
                c.truth.main
            );
        }
        let _ = writeln!(o, "criteria met: {}", if self.meets_criteria() { "yes" } else { "no" });
        o
    }
}
