//! Mismatch diagnosis: where a recording and the elastic simulation differ,
//! which left-out physics explains it — one effect or several at once — and
//! how much of the mismatch remains. This module owns the pipeline behind
//! `keyhole diagnose` ([`diagnose`]); its stages live in [`noise`],
//! [`binning`] (long recordings as means, within the time limit),
//! [`locate`], [`hypotheses`] (the catalogue), [`rate`] (the ramp rate of
//! each recording), [`compose`] (the forward model of a combination), [`optimum`] (each fit to its optimum), [`selection`]
//! (which effects earn their place) and [`report`] (text, JSON, the extended
//! preset). It must not read or write files, print, or draw.

pub mod binning;
pub mod compose;
pub mod elastic;
pub mod hypotheses;
pub mod locate;
pub mod noise;
pub mod optimum;
pub mod rate;
pub mod relaxation;
pub mod report;
pub mod selection;

pub use report::{extended_preset, text_report};
pub use selection::{Scored, Step};

use crate::io::preset::Preset;
use crate::io::recording::{Recording, Rig};
use crate::mechanics::membrane::Geometry;
use crate::progress::Progress;
use compose::Model;
use hypotheses::{Kind, Samples};
use locate::{Region, Run};

/// BIC advantage an extension needs to be accepted (the verdict, and each
/// further effect). `ΔBIC > 10` is "very strong" evidence (Kass & Raftery 1995).
pub const DECISION_MARGIN: f64 = 10.0;
/// Entries within this BIC of the winner are reported as ambiguous with it
/// (`ΔBIC < 6`: not "strong" evidence either way).
pub const AMBIGUITY_MARGIN: f64 = 6.0;
/// Forces (N) the diagnosis works with: the largest |force| of a recording
/// must lie in this range (a load cell reads mN to kN).
pub const FORCE_RANGE_N: (f64, f64) = (1e-9, 1e5);

#[derive(Debug, thiserror::Error)]
pub enum DiagnoseError {
    #[error("no recordings given")]
    NoRecordings,
    #[error("recording {index} has rig a = {a} mm, A = {big_a} mm but the first has a = {a0} mm, A = {big_a0} mm: recordings analysed jointly must come from one rig and sample")]
    MixedRigs { index: usize, a: f64, big_a: f64, a0: f64, big_a0: f64 },
    #[error("recording {index} has a different geometry (membrane or bulk, indenter, radius, thickness, base) from the first: recordings analysed jointly must come from one rig and sample")]
    MixedGeometry { index: usize },
    #[error("a preset baseline is a membrane law; a bulk recording's baseline is fitted (leave out --preset)")]
    PresetOnBulk,
    #[error("recording {index} is a parallel-plate compression of a capsule (`# geometry: compression`); diagnose supports probe indentation of a clamped membrane (`probe_radius_mm`, `clamp_radius_mm`) only — fit a compression recording with `keyhole fit`")]
    Compression { index: usize },
    #[error("{0} samples are too few to estimate the noise and test the catalogue (need at least 30)")]
    TooFewSamples(usize),
    #[error("the largest |force| is {max_n:e} N; diagnose works with forces whose largest magnitude lies between {lo:e} and {hi:e} N (check the unit of the force column)")]
    ForceScale { max_n: f64, lo: f64, hi: f64 },
    #[error("the noise cannot be estimated: the force is constant or the samples are too few within each phase")]
    NoNoise,
    #[error("the preset's law is {0}; the diagnosis baseline is the Fung–Demiray law")]
    PresetLaw(crate::mechanics::material::LawKind),
    #[error("the baseline fit failed: {0}")]
    Baseline(String),
    #[error(transparent)]
    Solve(#[from] crate::mechanics::membrane::SolveError),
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
    /// The first effect accepted (`none` when nothing earns its place).
    pub verdict: Kind,
    pub ambiguous_with: Vec<Kind>,
    /// Every single entry, in catalogue order (inapplicable entries left out).
    pub hypotheses: Vec<Scored>,
    /// The forward search, one step per accepted effect.
    pub steps: Vec<Step>,
    /// Samples predicted by every fit of the diagnosis (the singles and
    /// the search): its cost, bounded by the search's budget.
    pub work: u64,
    pub mismatch: Vec<Region>,
    /// Regions still beyond 4 standard errors after the final model.
    pub mismatch_after: Vec<Region>,
    /// Text notes: the unphysical baseline, the separating measurement, what
    /// is undetermined, and what the catalogue does not explain.
    pub notes: Vec<String>,
}

impl Diagnosis {
    pub fn scored(&self, kind: Kind) -> Option<&Scored> {
        self.hypotheses.iter().find(|h| h.kind == kind)
    }
    /// The final model (the baseline fit when the verdict is `none`).
    pub fn extended(&self) -> &Scored {
        match self.steps.last() {
            Some(s) => &s.model,
            None => self.scored(Kind::None).expect("the none entry is always fitted"),
        }
    }
    /// The effects of the final model, in the order they were added.
    pub fn effects(&self) -> Vec<Kind> {
        let fin = &self.extended().effects;
        let mut out: Vec<Kind> = vec![];
        for s in &self.steps {
            if fin.contains(&s.added) && !out.contains(&s.added) {
                out.push(s.added);
            }
        }
        out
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
    /// Final rms over the estimated noise.
    pub fn residual_over_noise(&self) -> f64 {
        self.extended().rms() / self.noise_n
    }
}

/// Builds the joint sample set of several recordings of one specimen. A
/// recording without a time column gets time from its `rate_mm_per_s`
/// (path length / rate), else the sample index (and then no known ramp
/// rate). Each recording's ramp rate is its depth/time slope
/// ([`rate::ramp_rate`]).
pub fn samples_from(recordings: &[Recording]) -> Result<Samples, DiagnoseError> {
    let first = recordings.first().ok_or(DiagnoseError::NoRecordings)?;
    if let Some(index) = recordings.iter().position(|r| matches!(r.rig, Rig::Compression { .. })) {
        return Err(DiagnoseError::Compression { index });
    }
    let bulk = match first.rig {
        Rig::Bulk(b) => Some(crate::identify::bulk_fit::geometry_of(&b)),
        _ => None,
    };
    let geometry = match bulk {
        Some(_) => Geometry::SEED_RIG,
        None => Geometry::new(first.probe_radius_mm, first.clamp_radius_mm)?,
    };
    let mut s = Samples::empty(geometry, bulk);
    for (i, r) in recordings.iter().enumerate() {
        if r.rig != first.rig {
            return Err(DiagnoseError::MixedGeometry { index: i });
        }
        if bulk.is_none() && (r.probe_radius_mm != first.probe_radius_mm || r.clamp_radius_mm != first.clamp_radius_mm)
        {
            return Err(DiagnoseError::MixedRigs {
                index: i,
                a: r.probe_radius_mm,
                big_a: r.clamp_radius_mm,
                a0: first.probe_radius_mm,
                big_a0: first.clamp_radius_mm,
            });
        }
        let n = r.len();
        let timed = r.time_s.is_some() || r.rate_mm_per_s.is_some_and(|v| v > 0.0);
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
        s.rates.push(rate::ramp_rate(&r.displacement_mm, &time, &phase, timed));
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
    if pred.len() != s.len() {
        return vec![];
    }
    let residual: Vec<f64> = s.force.iter().zip(pred).map(|(y, p)| y - p).collect();
    let rs = runs(s);
    let runs: Vec<Run> = rs.iter().map(|(r, idx)| Run { recording: *r, indices: idx }).collect();
    let mut v = locate::systematic_regions(&runs, &residual, &s.depth, &s.time, &s.cycle, &s.phase, sigma);
    v.truncate(12);
    v
}

/// Options of [`diagnose`].
#[derive(Debug, Clone)]
pub struct Options {
    /// Baseline from a preset (what the simulator would predict) instead of a fit.
    pub preset: Option<Preset>,
    /// Restrict the catalogue (e.g. for speed); `none` is always fitted.
    pub only: Option<Vec<Kind>>,
    /// Samples the forward search may predict before it stops adding
    /// effects ([`selection::SEARCH_BUDGET`] by default).
    pub search_budget: u64,
}

impl Default for Options {
    fn default() -> Self {
        Options { preset: None, only: None, search_budget: selection::SEARCH_BUDGET }
    }
}

/// The baseline fitted from a grid of `γ` (μ and ε solved linearly per value).
fn baseline(s: &Samples, sigma: f64) -> Scored {
    // A bulk core does not depend on γ (held at 0): one seed.
    let gammas: &[f64] =
        if s.bulk.is_some() { &[0.0] } else { &[0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.5, 8.0, 10.0] };
    let seeds: Vec<Vec<(String, f64)>> = gammas
        .iter()
        .map(|&g| vec![("mu".to_string(), 1.0), ("gamma".to_string(), g), ("offset_N".to_string(), 0.0)])
        .collect();
    selection::score(&[], 0, s, &seeds, sigma)
}

/// The whole pipeline on the recordings of one specimen. `progress` (if
/// any) advances once per fitted single entry and once per search step.
///
/// The stages:
/// 1. **Noise** ([`noise`]): the measurement noise `σ̂` from the data's own
///    short-scale scatter, without any model.
/// 2. **Baseline**: the elastic Fung–Demiray indentation model with a force
///    offset (seed 000, Section 4.2), from a preset or fitted.
/// 3. **Locate** ([`locate`]): runs of residual beyond `σ̂` by phase, cycle,
///    depth and time; and an unphysical baseline (the fitted offset making the
///    model *pull* on the probe at small depth, as the seed's cap1/cap2 fits do).
/// 4. **Name** ([`selection`]): every catalogue entry is fitted to its
///    optimum ([`optimum`]) and scored by the Bayesian information criterion
///    with the estimated noise, `BIC = RSS/σ̂² + p ln n` (Schwarz 1978). The
///    verdict is the lowest BIC if it beats the baseline by
///    [`DECISION_MARGIN`] with identified parameters, else `none`; entries
///    within [`AMBIGUITY_MARGIN`] of the winner are reported as ambiguous.
/// 5. **Combine** ([`selection::forward`]): further effects are added while
///    each earns its place, composed in the physical order ([`compose`]).
/// 6. **Model/Show**: the final model's parameters with standard errors,
///    before/after RMS and reduced χ², the regions left after it, and a
///    plain statement when the residual is still far above the noise.
pub fn diagnose(
    recordings: &[Recording],
    options: &Options,
    progress: Option<&dyn Progress>,
) -> Result<Diagnosis, DiagnoseError> {
    let s = samples_from(recordings)?;
    let f_scale = s.force.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(FORCE_RANGE_N.0..=FORCE_RANGE_N.1).contains(&f_scale) {
        return Err(DiagnoseError::ForceScale { max_n: f_scale, lo: FORCE_RANGE_N.0, hi: FORCE_RANGE_N.1 });
    }
    let run_id: Vec<usize> = s.series.iter().enumerate().flat_map(|(i, r)| std::iter::repeat_n(i, r.len())).collect();
    let sigma = noise::estimate(&s.force, &s.phase, &run_id).ok_or(DiagnoseError::NoNoise)?;
    // Noise-free (computed) curves: a floor keeps the criteria finite.
    let sigma = sigma.max(1e-7 * f_scale);
    if !(sigma > 0.0 && sigma.is_finite()) {
        return Err(DiagnoseError::NoNoise);
    }
    let (s, sigma, binned) = match binning::bin(&s, binning::MAX_DIAGNOSIS_SAMPLES) {
        Some((b, k)) => {
            let note = format!(
                "{} samples analysed as {} means of up to {k} consecutive samples within each phase and cycle (the analysis is bounded at about {} samples); the noise {sigma:.4e} N was estimated on the full data, each mean's is σ/√{k}",
                s.len(),
                b.len(),
                binning::MAX_DIAGNOSIS_SAMPLES
            );
            (b, sigma / (k as f64).sqrt(), Some(note))
        }
        None => (s, sigma, None),
    };
    let tick = || {
        if let Some(p) = progress {
            p.advance(1);
        }
    };

    let none = baseline(&s, sigma);
    tick();
    if let Err(e) = &none.fit {
        return Err(DiagnoseError::Baseline(e.clone()));
    }
    let kinds: Vec<Kind> = Kind::ALL
        .into_iter()
        .filter(|k| *k != Kind::None && k.applicable(&s))
        .filter(|k| options.only.as_ref().is_none_or(|o| o.contains(k)))
        .collect();
    let mut scored = selection::singles(&kinds, &s, &none, sigma);
    for _ in &kinds {
        tick();
    }
    scored.insert(0, none.clone());

    let (baseline_prediction, baseline_params, from_preset): (Vec<f64>, Vec<(String, f64)>, bool) =
        match &options.preset {
            Some(_) if s.bulk.is_some() => return Err(DiagnoseError::PresetOnBulk),
            Some(p) => {
                if p.capsule.law != crate::mechanics::material::LawKind::FungDemiray {
                    return Err(DiagnoseError::PresetLaw(p.capsule.law));
                }
                let theta = [p.capsule.mu, p.capsule.gamma.unwrap_or(0.0), p.capsule.offset];
                let model = Model::new(&[], 0, &s);
                let pred = model.predict_all(&theta).map_err(|e| DiagnoseError::Baseline(e.to_string()))?;
                let names = hypotheses::param_names(Kind::None);
                (pred, names.into_iter().zip(theta).collect(), true)
            }
            None => {
                let f = none.fit.as_ref().expect("checked above");
                (none.prediction.clone(), f.named(), false)
            }
        };

    let (verdict, ambiguous_with) = decide(&scored, &s);
    let search = match scored.iter().find(|h| h.kind == verdict && verdict != Kind::None) {
        Some(first) => selection::forward(first, &scored, &s, &none, sigma, options.search_budget),
        None => selection::Search { steps: vec![], work: 0, budget_spent: false },
    };
    tick();
    let steps = search.steps;
    let work = search.work + scored.iter().map(|h| h.work).sum::<u64>();
    let verdict = steps.first().map(|st| st.added).unwrap_or(Kind::None);
    let mut notes: Vec<String> = binned.into_iter().collect();
    if options.only.as_ref().is_none_or(|o| o.contains(&Kind::RateDependence)) {
        notes.extend(rate::not_applicable(&s.rates));
    }
    for (i, r) in recordings.iter().enumerate() {
        if let Some(m) = crate::identify::geometry::mismatch(r) {
            let which = if recordings.len() > 1 { format!("recording {}: ", i + 1) } else { String::new() };
            notes.push(format!("{which}{m}"));
        }
    }
    if search.budget_spent {
        notes.push(format!(
            "the search for further effects stopped after {} step(s): it had predicted {} samples, its budget of {} (about 15 s on a 2-core machine); every fit of this recording works hard — a glitch in the data, or an effect outside the catalogue — so the effects listed are those found within the budget, not necessarily all",
            steps.len(),
            search.work,
            options.search_budget
        ));
    }
    let mut mismatch = regions(&s, &baseline_prediction, sigma);
    if let Some(r) = report::unphysical_region(&s, &baseline_params, sigma) {
        let (what, alternatives) = if s.bulk.is_some() {
            ("specimen", "displacement_offset (misread contact point)")
        } else {
            (
                "membrane",
                "displacement_offset (misread contact point), pretension and slack_membrane (no force until taut)",
            )
        };
        notes.push(format!(
            "the baseline is unphysical: with offset {:.4} N it predicts the probe pulling on the {what} (force down to {:.4} N) for depths below {:.2} mm; physical alternatives to a free offset: {alternatives}, scored in the table",
            baseline_params[2].1, r.size_n, r.to_mm
        ));
        mismatch.insert(0, r);
        notes.push(report::physical_alternatives(&s, &none, sigma));
    }
    if !s.depth_varies() {
        notes.push(
            "the depth never changes: the recording cannot determine μ, γ and the offset separately, so their uncertainties are reported as undetermined (null)"
                .into(),
        );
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
    let mut d = Diagnosis {
        samples: s,
        noise_n: sigma,
        baseline_prediction,
        baseline_params,
        baseline_from_preset: from_preset,
        verdict,
        ambiguous_with,
        hypotheses: scored,
        steps,
        work,
        mismatch,
        mismatch_after: vec![],
        notes,
    };
    d.mismatch_after = regions(&d.samples, &d.extended().prediction, sigma);
    if let Some(note) = report::unexplained_note(&d) {
        d.notes.push(note);
    }
    if let Some(b) = d.samples.bulk {
        name_bulk_modulus(&mut d);
        d.notes.insert(
            0,
            format!(
                "bulk indentation: the elastic core is {} (`keyhole fit`'s model), linear in Young's modulus E_MPa; gamma does not enter it and is held at 0; the membrane-only entries (pretension, bending_stiffness) are not tried",
                crate::mechanics::bulk::model_name(&b)
            ),
        );
    }
    Ok(d)
}

/// A bulk diagnosis's modulus is Young's modulus in MPa: the parameter the
/// membrane calls `mu` is named `E_MPa` in everything reported.
fn name_bulk_modulus(d: &mut Diagnosis) {
    let rename = |names: &mut Vec<String>| {
        for n in names.iter_mut().filter(|n| *n == "mu") {
            *n = "E_MPa".to_string();
        }
    };
    for (n, _) in d.baseline_params.iter_mut().filter(|(n, _)| n == "mu") {
        *n = "E_MPa".to_string();
    }
    for h in d.hypotheses.iter_mut().chain(d.steps.iter_mut().map(|st| &mut st.model)) {
        if let Ok(f) = &mut h.fit {
            rename(&mut f.names);
        }
    }
}

/// The verdict rule of the module doc: the lowest BIC among the single
/// entries whose own parameters are identified, if it beats the baseline by
/// [`DECISION_MARGIN`].
pub fn decide(scored: &[Scored], s: &Samples) -> (Kind, Vec<Kind>) {
    let none = scored.iter().find(|h| h.kind == Kind::None).map(|h| h.bic).unwrap_or(f64::INFINITY);
    let identified =
        |h: &&Scored| h.kind == Kind::None || h.fit.as_ref().is_ok_and(|f| f.identified(&h.owned(h.kind, s)));
    let Some(best) =
        scored.iter().filter(|h| h.bic.is_finite()).filter(identified).min_by(|a, b| a.bic.total_cmp(&b.bic))
    else {
        return (Kind::None, vec![]);
    };
    if best.kind == Kind::None || none - best.bic < DECISION_MARGIN {
        return (Kind::None, vec![]);
    }
    let ambiguous = scored
        .iter()
        .filter(|h| h.kind != Kind::None && h.kind != best.kind && h.bic - best.bic < AMBIGUITY_MARGIN)
        .filter(|h| !h.kind.excludes(best.kind))
        .map(|h| h.kind)
        .collect();
    (best.kind, ambiguous)
}
