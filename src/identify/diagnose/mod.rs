//! Mismatch diagnosis: where a recording and the elastic simulation differ,
//! which left-out physics explains it, and how much the fit improves. This
//! module owns the pipeline behind `keyhole diagnose` ([`diagnose`], its
//! stages in [`noise`], [`locate`] and [`hypotheses`]) and its report (text,
//! JSON, the extended preset); it fits through [`crate::identify::fit`] and
//! must not read or write files, print, or draw.

pub mod hypotheses;
pub mod locate;
pub mod noise;

use crate::identify::fit::{fit_model, FitResult};
use crate::identify::progress::Progress;
use crate::io::preset::Preset;
use crate::io::recording::Recording;
use crate::mechanics::membrane::Geometry;
use hypotheses::{Candidate, Kind, Samples};
use locate::{Phase, Region, Run};
use rayon::prelude::*;
use serde_json::{json, Map, Value};

/// BIC advantage an extension needs over the baseline to be the verdict.
/// `ΔBIC > 10` is "very strong" evidence (Kass & Raftery 1995).
pub const DECISION_MARGIN: f64 = 10.0;
/// Entries within this BIC of the winner are reported as ambiguous with it
/// (`ΔBIC < 6`: not "strong" evidence either way).
pub const AMBIGUITY_MARGIN: f64 = 6.0;

#[derive(Debug, thiserror::Error)]
pub enum DiagnoseError {
    #[error("no recordings given")]
    NoRecordings,
    #[error("recording {index} has rig a = {a} mm, A = {big_a} mm but the first has a = {a0} mm, A = {big_a0} mm: recordings analysed jointly must come from one rig and sample")]
    MixedRigs { index: usize, a: f64, big_a: f64, a0: f64, big_a0: f64 },
    #[error("{0} samples are too few to estimate the noise and test the catalogue (need at least 30)")]
    TooFewSamples(usize),
    #[error("the noise cannot be estimated: the force is constant or the samples are too few within each phase")]
    NoNoise,
    #[error("the preset's law is {0}; the diagnosis baseline is the Fung–Demiray law")]
    PresetLaw(crate::mechanics::material::LawKind),
    #[error("the baseline fit failed: {0}")]
    Baseline(crate::identify::fit::FitError),
    #[error(transparent)]
    Solve(#[from] crate::mechanics::membrane::SolveError),
}

/// One fitted catalogue entry.
#[derive(Debug, Clone)]
pub struct Scored {
    pub kind: Kind,
    pub fit: Result<FitResult, String>,
    /// Derived parameters (e.g. `softening_last`).
    pub derived: Vec<(String, f64)>,
    pub rss: f64,
    pub bic: f64,
    pub chi2_red: f64,
    /// Predictions at every sample.
    pub prediction: Vec<f64>,
}

impl Scored {
    pub fn rms(&self) -> f64 {
        self.fit.as_ref().map(|f| f.rms).unwrap_or(f64::NAN)
    }
    /// Fitted and derived parameters by name.
    pub fn param(&self, name: &str) -> Option<f64> {
        let fit = self.fit.as_ref().ok()?;
        fit.value(name).or_else(|| self.derived.iter().find(|(n, _)| n == name).map(|(_, v)| *v))
    }
    pub fn params_json(&self) -> Value {
        let mut m = Map::new();
        if let Ok(f) = &self.fit {
            for (n, v) in f.names.iter().zip(&f.values) {
                m.insert(n.clone(), json!(v));
            }
        }
        for (n, v) in &self.derived {
            m.insert(n.clone(), json!(v));
        }
        Value::Object(m)
    }
    pub fn stderr_json(&self) -> Value {
        let mut m = Map::new();
        if let Ok(f) = &self.fit {
            for (n, v) in f.names.iter().zip(&f.stderr) {
                m.insert(n.clone(), if v.is_finite() { json!(v) } else { Value::Null });
            }
        }
        Value::Object(m)
    }
}

/// The whole diagnosis.
#[derive(Debug, Clone)]
pub struct Diagnosis {
    pub samples: Samples,
    pub noise_n: f64,
    /// Baseline predictions (preset or fitted) and its parameters.
    pub baseline_prediction: Vec<f64>,
    pub baseline_params: Vec<(String, f64)>,
    pub baseline_from_preset: bool,
    pub verdict: Kind,
    pub ambiguous_with: Vec<Kind>,
    /// Every entry, in catalogue order (inapplicable entries left out).
    pub hypotheses: Vec<Scored>,
    pub mismatch: Vec<Region>,
    pub mismatch_after: Vec<Region>,
    /// Text notes: the unphysical baseline, the separating measurement.
    pub notes: Vec<String>,
}

impl Diagnosis {
    pub fn scored(&self, kind: Kind) -> Option<&Scored> {
        self.hypotheses.iter().find(|h| h.kind == kind)
    }
    /// The chosen model (the baseline fit when the verdict is `none`).
    pub fn extended(&self) -> &Scored {
        self.scored(self.verdict).or_else(|| self.scored(Kind::None)).expect("the none entry is always fitted")
    }
    fn rss(&self, pred: &[f64]) -> f64 {
        pred.iter().zip(&self.samples.force).map(|(p, y)| (p - y).powi(2)).sum()
    }
    pub fn baseline_rms(&self) -> f64 {
        (self.rss(&self.baseline_prediction) / self.samples.len() as f64).sqrt()
    }
    pub fn baseline_chi2_red(&self) -> f64 {
        self.rss(&self.baseline_prediction) / ((self.samples.len() - 3) as f64 * self.noise_n.powi(2))
    }

    /// The report as JSON, in the shape the CLI documents.
    pub fn to_json(&self) -> Value {
        let ext = self.extended();
        let region = |r: &Region| serde_json::to_value(r).expect("regions serialise");
        json!({
            "verdict": self.verdict.id(),
            "ambiguous_with": self.ambiguous_with.iter().map(|k| k.id()).collect::<Vec<_>>(),
            "noise_N": self.noise_n,
            "n_samples": self.samples.len(),
            "baseline": {
                "rms_N": self.baseline_rms(),
                "chi2_red": self.baseline_chi2_red(),
                "from_preset": self.baseline_from_preset,
                "params": Value::Object(self.baseline_params.iter().map(|(n, v)| (n.clone(), json!(v))).collect()),
            },
            "extended": {
                "id": ext.kind.id(),
                "rms_N": ext.rms(),
                "chi2_red": ext.chi2_red,
                "params": ext.params_json(),
                "stderr": ext.stderr_json(),
            },
            "mismatch": self.mismatch.iter().map(region).collect::<Vec<_>>(),
            "mismatch_after": self.mismatch_after.iter().map(region).collect::<Vec<_>>(),
            "hypotheses": self.hypotheses.iter().map(|h| json!({
                "id": h.kind.id(),
                "description": h.kind.description(),
                "rms_N": h.rms(),
                "chi2_red": h.chi2_red,
                "criterion": if h.bic.is_finite() { json!(h.bic) } else { Value::Null },
                "params": h.params_json(),
                "stderr": h.stderr_json(),
                "error": h.fit.as_ref().err(),
            })).collect::<Vec<_>>(),
            "notes": self.notes,
        })
    }
}

/// Builds the joint sample set of several recordings of one specimen. A
/// recording without a time column gets time from its `rate_mm_per_s`
/// (path length / rate), else the sample index.
pub fn samples_from(recordings: &[Recording]) -> Result<Samples, DiagnoseError> {
    let first = recordings.first().ok_or(DiagnoseError::NoRecordings)?;
    let geometry = Geometry::new(first.probe_radius_mm, first.clamp_radius_mm)?;
    let mut s =
        Samples { geometry, depth: vec![], force: vec![], time: vec![], cycle: vec![], phase: vec![], series: vec![] };
    for (i, r) in recordings.iter().enumerate() {
        if r.probe_radius_mm != first.probe_radius_mm || r.clamp_radius_mm != first.clamp_radius_mm {
            return Err(DiagnoseError::MixedRigs {
                index: i,
                a: r.probe_radius_mm,
                big_a: r.clamp_radius_mm,
                a0: first.probe_radius_mm,
                big_a0: first.clamp_radius_mm,
            });
        }
        let n = r.len();
        let time = match (&r.time_s, r.rate_mm_per_s) {
            (Some(t), _) => t.clone(),
            (None, Some(rate)) if rate > 0.0 => {
                let mut t = vec![0.0; n];
                for k in 1..n {
                    t[k] = t[k - 1] + (r.displacement_mm[k] - r.displacement_mm[k - 1]).abs() / rate;
                }
                t
            }
            _ => (0..n).map(|k| k as f64).collect(),
        };
        let phase = locate::phases(&r.displacement_mm);
        let cycle = r.cycle.clone().unwrap_or_else(|| locate::infer_cycles(&phase));
        let start = s.len();
        s.depth.extend_from_slice(&r.displacement_mm);
        s.force.extend_from_slice(&r.force_n);
        s.time.extend(time);
        s.cycle.extend(cycle);
        s.phase.extend(phase);
        s.series.push(start..s.len());
    }
    if s.len() < 30 {
        return Err(DiagnoseError::TooFewSamples(s.len()));
    }
    Ok(s)
}

/// Runs of one (recording, cycle, phase), as index lists in time order.
fn runs(s: &Samples) -> Vec<(usize, Vec<usize>)> {
    let mut out: Vec<(usize, Vec<usize>)> = vec![];
    for (ri, r) in s.series.iter().enumerate() {
        let mut cur: Vec<usize> = vec![];
        for i in r.clone() {
            if let Some(&last) = cur.last() {
                if s.phase[last] != s.phase[i] || s.cycle[last] != s.cycle[i] {
                    out.push((ri, std::mem::take(&mut cur)));
                }
            }
            cur.push(i);
        }
        if !cur.is_empty() {
            out.push((ri, cur));
        }
    }
    out
}

fn regions(s: &Samples, pred: &[f64], sigma: f64) -> Vec<Region> {
    let residual: Vec<f64> = s.force.iter().zip(pred).map(|(y, p)| y - p).collect();
    let rs = runs(s);
    let runs: Vec<Run> = rs.iter().map(|(r, idx)| Run { recording: *r, indices: idx }).collect();
    let mut v = locate::systematic_regions(&runs, &residual, &s.depth, &s.time, &s.cycle, &s.phase, sigma);
    v.truncate(12);
    v
}

/// Options of [`diagnose`].
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// Baseline from a preset (what the simulator would predict) instead of a fit.
    pub preset: Option<Preset>,
    /// Restrict the catalogue (e.g. for speed); `none` is always fitted.
    pub only: Option<Vec<Kind>>,
}

/// Fits one entry and scores it.
fn score(kind: Kind, s: &Samples, base: Option<[f64; 3]>, sigma: f64) -> Scored {
    let model = Candidate::new(kind, s, base);
    let x: Vec<f64> = (0..s.len()).map(|i| i as f64).collect();
    let n = s.len() as f64;
    match fit_model(&model, &x, &s.force, None) {
        Ok(fit) => {
            let prediction = model.predict_all(&fit.values).unwrap_or_default();
            let rss = fit.rms.powi(2) * n;
            let p = fit.values.len() as f64;
            let derived = model.derived(&fit.values);
            Scored {
                kind,
                bic: rss / (sigma * sigma) + p * n.ln(),
                chi2_red: rss / ((n - p) * sigma * sigma),
                rss,
                derived,
                fit: Ok(fit),
                prediction,
            }
        }
        Err(e) => Scored {
            kind,
            fit: Err(e.to_string()),
            derived: vec![],
            rss: f64::INFINITY,
            bic: f64::INFINITY,
            chi2_red: f64::INFINITY,
            prediction: vec![],
        },
    }
}

/// The whole pipeline on the recordings of one specimen. `progress` (if
/// any) advances once per fitted catalogue entry.
///
/// The stages:
/// 1. **Noise** ([`noise`]): the measurement noise `σ̂` from the data's own
///    short-scale scatter, without any model.
/// 2. **Baseline**: the elastic Fung–Demiray indentation model with a force
///    offset (seed 000, Section 4.2), from a preset or fitted.
/// 3. **Locate** ([`locate`]): runs of residual beyond `σ̂` by phase, cycle,
///    depth and time; and an unphysical baseline (the fitted offset making the
///    model *pull* on the probe at small depth, as the seed's cap1/cap2 fits do).
/// 4. **Name** ([`hypotheses`]): every catalogue entry is fitted by
///    Levenberg–Marquardt ([`crate::identify::fit::fit_model`]) and scored by the
///    Bayesian information criterion with the estimated noise,
///    `BIC = RSS/σ̂² + p ln n` (Schwarz 1978). The verdict is the lowest BIC if
///    it beats the baseline by [`DECISION_MARGIN`], else `none`; entries within
///    [`AMBIGUITY_MARGIN`] of the winner are reported as ambiguous with it,
///    with the measurement that would separate them.
/// 5. **Model/Show**: the chosen extension's parameters with standard errors,
///    before/after RMS and reduced χ², and the regions left after it.
pub fn diagnose(
    recordings: &[Recording],
    options: &Options,
    progress: Option<&dyn Progress>,
) -> Result<Diagnosis, DiagnoseError> {
    let s = samples_from(recordings)?;
    let run_id: Vec<usize> = s.series.iter().enumerate().flat_map(|(i, r)| std::iter::repeat_n(i, r.len())).collect();
    let sigma = noise::estimate(&s.force, &s.phase, &run_id).ok_or(DiagnoseError::NoNoise)?;
    let f_scale = s.force.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    // Noise-free (computed) curves: a floor keeps the criteria finite.
    let sigma = sigma.max(1e-7 * f_scale);
    if sigma <= 0.0 || sigma.is_nan() {
        return Err(DiagnoseError::NoNoise);
    }

    let none = score(Kind::None, &s, None, sigma);
    if let Some(p) = progress {
        p.advance(1);
    }
    let base_fit = none
        .fit
        .as_ref()
        .map_err(|e| DiagnoseError::Baseline(crate::identify::fit::FitError::NoConvergence(e.clone())))?;
    let base = [base_fit.values[0], base_fit.values[1], base_fit.values[2]];

    let kinds: Vec<Kind> = Kind::ALL
        .into_iter()
        .filter(|k| *k != Kind::None && k.applicable(&s))
        .filter(|k| options.only.as_ref().is_none_or(|o| o.contains(k)))
        .collect();
    let mut scored: Vec<Scored> = kinds
        .par_iter()
        .map(|&k| {
            let r = score(k, &s, Some(base), sigma);
            if let Some(p) = progress {
                p.advance(1);
            }
            r
        })
        .collect();
    scored.insert(0, none);

    let (baseline_prediction, baseline_params, from_preset): (Vec<f64>, Vec<(String, f64)>, bool) =
        match &options.preset {
            Some(p) => {
                if p.capsule.law != crate::mechanics::material::LawKind::FungDemiray {
                    return Err(DiagnoseError::PresetLaw(p.capsule.law));
                }
                let theta = [p.capsule.mu, p.capsule.gamma.unwrap_or(0.0), p.capsule.offset];
                let model = Candidate::new(Kind::None, &s, None);
                let pred = model.predict_all(&theta).map_err(DiagnoseError::Baseline)?;
                let names = hypotheses::param_names(Kind::None);
                (pred, names.into_iter().zip(theta).collect(), true)
            }
            None => {
                let f = scored[0].fit.as_ref().expect("checked above");
                (scored[0].prediction.clone(), f.names.iter().cloned().zip(f.values.iter().copied()).collect(), false)
            }
        };

    let (verdict, ambiguous_with) = decide(&scored);
    let mut notes = vec![];
    let mut mismatch = regions(&s, &baseline_prediction, sigma);
    if let Some(r) = unphysical_region(&s, &baseline_params, sigma)? {
        notes.push(format!(
            "the baseline is unphysical: with offset {:.4} N it predicts the probe pulling on the membrane (force down to {:.4} N) for depths below {:.2} mm; physical alternatives to a free offset: displacement_offset (misread contact point) and pretension, scored in the table",
            baseline_params[2].1, r.size_n, r.to_mm
        ));
        mismatch.insert(0, r);
        notes.push(physical_alternatives(&s, base, sigma));
    }
    if !ambiguous_with.is_empty() {
        let mut m = vec![verdict.telltale().to_string()];
        m.extend(ambiguous_with.iter().map(|k| k.telltale().to_string()));
        notes.push(format!(
            "ambiguous between {} and {}: the data cannot tell them apart; measurements that would: {}",
            verdict.id(),
            ambiguous_with.iter().map(|k| k.id()).collect::<Vec<_>>().join(", "),
            m.join("; ")
        ));
    }
    let chosen = scored.iter().find(|h| h.kind == verdict).expect("verdict is a scored entry");
    let mismatch_after = regions(&s, &chosen.prediction, sigma);
    Ok(Diagnosis {
        samples: s,
        noise_n: sigma,
        baseline_prediction,
        baseline_params,
        baseline_from_preset: from_preset,
        verdict,
        ambiguous_with,
        hypotheses: scored,
        mismatch,
        mismatch_after,
        notes,
    })
}

/// The verdict rule of the module doc.
pub fn decide(scored: &[Scored]) -> (Kind, Vec<Kind>) {
    let none = scored.iter().find(|h| h.kind == Kind::None).map(|h| h.bic).unwrap_or(f64::INFINITY);
    let Some(best) = scored.iter().filter(|h| h.bic.is_finite()).min_by(|a, b| a.bic.total_cmp(&b.bic)) else {
        return (Kind::None, vec![]);
    };
    if best.kind == Kind::None || none - best.bic < DECISION_MARGIN {
        return (Kind::None, vec![]);
    }
    let ambiguous = scored
        .iter()
        .filter(|h| h.kind != Kind::None && h.kind != best.kind && h.bic - best.bic < AMBIGUITY_MARGIN)
        .map(|h| h.kind)
        .collect();
    (best.kind, ambiguous)
}

/// The depth range where the baseline predicts a negative (pulling) force,
/// if the pull exceeds twice the noise.
fn unphysical_region(s: &Samples, params: &[(String, f64)], sigma: f64) -> Result<Option<Region>, DiagnoseError> {
    let (mu, gamma, eps) = (params[0].1, params[1].1, params[2].1);
    if eps >= -2.0 * sigma {
        return Ok(None);
    }
    let core = hypotheses::ElasticCore::new(s.geometry, s.max_depth());
    let u = core.unit(gamma, 1.0).map_err(DiagnoseError::Baseline)?;
    let dmax = s.max_depth();
    let mut crossing = None;
    for k in 1..=2000 {
        let d = dmax * k as f64 / 2000.0;
        if mu * u.eval(d).0 + eps >= 0.0 {
            crossing = Some(d);
            break;
        }
    }
    let to_mm = crossing.unwrap_or(dmax);
    // The first loading leg of the first recording, up to the crossing.
    let first = s.series[0].clone();
    let c0 = s.cycle[first.start];
    let inside: Vec<usize> = first
        .filter(|&i| s.phase[i] == Phase::Loading && s.cycle[i] == c0 && s.depth[i] > 0.0 && s.depth[i] < to_mm)
        .collect();
    let (t0, t1) =
        inside.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &i| (a.min(s.time[i]), b.max(s.time[i])));
    Ok(Some(Region {
        phase: "loading",
        from_mm: 0.0,
        to_mm,
        from_s: if t0.is_finite() { t0 } else { 0.0 },
        to_s: if t1.is_finite() { t1 } else { 0.0 },
        cycle: 1,
        size_n: eps,
        recording: 0,
        kind: "unphysical",
        samples: inside.len(),
    }))
}

/// The human-readable report.
pub fn text_report(d: &Diagnosis) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let ext = d.extended();
    let _ = writeln!(
        o,
        "{} samples in {} recording(s); noise σ̂ = {:.4e} N (model-free, from second differences)",
        d.samples.len(),
        d.samples.series.len(),
        d.noise_n
    );
    let _ = writeln!(
        o,
        "baseline ({}): {}; rms {:.4e} N, reduced χ² {:.2}",
        if d.baseline_from_preset { "preset" } else { "fitted" },
        d.baseline_params.iter().map(|(n, v)| format!("{n} = {v:.5}")).collect::<Vec<_>>().join(", "),
        d.baseline_rms(),
        d.baseline_chi2_red()
    );
    let _ = writeln!(o, "mismatch (data − baseline):");
    if d.mismatch.is_empty() {
        let _ = writeln!(o, "  none beyond the noise");
    }
    for r in &d.mismatch {
        let _ = writeln!(
            o,
            "  {:<10} {:<9} recording {} cycle {} d {:.2}–{:.2} mm, t {:.2}–{:.2} s: {:+.4e} N over {} samples",
            r.kind, r.phase, r.recording, r.cycle, r.from_mm, r.to_mm, r.from_s, r.to_s, r.size_n, r.samples
        );
    }
    let bic0 = d.scored(Kind::None).map(|h| h.bic).unwrap_or(f64::NAN);
    let _ =
        writeln!(o, "{:<24} {:>12} {:>10} {:>12} {:>10}  parameters", "hypothesis", "rms_N", "chi2_red", "BIC", "ΔBIC");
    for h in &d.hypotheses {
        let params = match &h.fit {
            Ok(f) => f
                .names
                .iter()
                .zip(&f.values)
                .zip(&f.stderr)
                .skip(3)
                .map(|((n, v), e)| format!("{n} = {v:.4} ± {e:.2e}"))
                .chain(h.derived.iter().map(|(n, v)| format!("{n} = {v:.4}")))
                .collect::<Vec<_>>()
                .join(", "),
            Err(e) => format!("fit failed: {e}"),
        };
        let _ = writeln!(
            o,
            "{:<24} {:>12.4e} {:>10.2} {:>12.1} {:>10.1}  {}",
            h.kind.id(),
            h.rms(),
            h.chi2_red,
            h.bic,
            h.bic - bic0,
            params
        );
    }
    let amb = if d.ambiguous_with.is_empty() {
        String::new()
    } else {
        format!(" (ambiguous with {})", d.ambiguous_with.iter().map(|k| k.id()).collect::<Vec<_>>().join(", "))
    };
    let _ = writeln!(o, "verdict: {}{} — {}", d.verdict.id(), amb, d.verdict.description());
    let _ = writeln!(
        o,
        "fit: rms {:.4e} → {:.4e} N, reduced χ² {:.2} → {:.2}",
        d.baseline_rms(),
        ext.rms(),
        d.baseline_chi2_red(),
        ext.chi2_red
    );
    if let Ok(f) = &ext.fit {
        for ((n, v), e) in f.names.iter().zip(&f.values).zip(&f.stderr) {
            let _ = writeln!(o, "  {n:>14} = {v:.6} ± {e:.2e}");
        }
    }
    let _ = writeln!(o, "regions left after the extension: {}", d.mismatch_after.len());
    for n in &d.notes {
        let _ = writeln!(o, "note: {n}");
    }
    o
}

/// The extended preset: the chosen entry's elastic parameters, plus its
/// extra physics (`[viscoelastic]`, `[preconditioning]`, or `[extension]`).
pub fn extended_preset(d: &Diagnosis, name: &str) -> Preset {
    let ext = d.extended();
    let p = |n: &str| ext.param(n).unwrap_or(f64::NAN);
    let mut preset =
        Preset::new(name, crate::mechanics::material::LawKind::FungDemiray, &[p("mu"), p("gamma")], p("offset_N"));
    match ext.kind {
        Kind::ViscoelasticRelaxation => {
            preset.viscoelastic = Some(crate::io::preset::Viscoelastic { g: vec![p("g")], tau_s: vec![p("tau_s")] })
        }
        Kind::Preconditioning => {
            preset.preconditioning =
                Some(crate::io::preset::Preconditioning { softening: p("s"), cycles_scale: p("c0") })
        }
        Kind::None => {}
        k => {
            let params = ext
                .fit
                .as_ref()
                .map(|f| f.names.iter().zip(&f.values).skip(3).map(|(n, v)| (n.clone(), *v)).collect())
                .unwrap_or_default();
            preset.extension = Some(crate::io::preset::Extension { effect: k.id().to_string(), params });
        }
    }
    preset
}

/// Fits the physical alternatives to a free negative offset with the offset
/// held at zero (the baseline itself, a misread contact point, a
/// pre-tensioned membrane) and says how close each comes.
fn physical_alternatives(s: &Samples, base: [f64; 3], sigma: f64) -> String {
    let x: Vec<f64> = (0..s.len()).map(|i| i as f64).collect();
    let n = s.len() as f64;
    let lines: Vec<String> = [Kind::None, Kind::DisplacementOffset, Kind::Pretension]
        .par_iter()
        .map(|&k| {
            let m = hypotheses::ZeroOffset(Candidate::new(k, s, Some(base)));
            match fit_model(&m, &x, &s.force, None) {
                Ok(f) => {
                    let extra: Vec<String> =
                        f.names.iter().zip(&f.values).skip(2).map(|(n, v)| format!("{n} = {v:.4}")).collect();
                    format!(
                        "{} with zero offset: rms {:.3e} N (reduced χ² {:.1}){}",
                        k.id(),
                        f.rms,
                        f.rms * f.rms * n / ((n - f.values.len() as f64) * sigma * sigma),
                        if extra.is_empty() { String::new() } else { format!(", {}", extra.join(", ")) }
                    )
                }
                Err(e) => format!("{} with zero offset: fit failed ({e})", k.id()),
            }
        })
        .collect();
    format!("physical alternatives to the free offset — {}", lines.join("; "))
}
