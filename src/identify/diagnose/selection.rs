//! Which left-out physics the data support, and how much of it: every entry
//! fitted alone (and refitted from the elastic parameters of the entries
//! that beat it, so the true entry cannot be left in a worse valley than a
//! look-alike), then greedy forward selection of further entries with a
//! backward check after each addition. An entry earns its place only with
//! `ΔBIC > 10` ("very strong", Kass & Raftery 1995) and identified
//! parameters (finite standard errors, none on a bound); the search stops
//! when nothing earns its place (or at [`MAX_EFFECTS`] or its budget), not
//! at a reduced χ² "at the noise": within `1 + 3√(2/n)` lie `3√(2n)` units
//! of χ² (190 at n = 2,000), far more than an effect needs to earn
//! `ΔBIC > 10` (about 18), so a second effect beside one that already
//! reaches the noise was missed. Removing that stop took the blind
//! evaluation's compounds at 2,000 samples from 33 to 36 of 40 (seed 7)
//! and from 34 to 37 (seed 8); one single case of 80 gained a spurious
//! second effect (2026-12-17). The relaxation's number of
//! Prony terms is chosen the same way, one term at a time. This module owns
//! the scoring ([`Scored`], [`score`]) and the search ([`singles`],
//! [`forward`]).

use super::compose::Model;
use super::hypotheses::{prony_names, Kind, Samples, MAX_PRONY_TERMS};
use super::optimum::{fit, starts, Fitted};
use super::DECISION_MARGIN;
use rayon::prelude::*;

/// One fitted combination with its criteria.
#[derive(Debug, Clone)]
pub struct Scored {
    /// The single entry this row stands for (its first effect; `None` for the baseline).
    pub kind: Kind,
    /// Every effect of the combination, in composition order.
    pub effects: Vec<Kind>,
    pub terms: usize,
    pub fit: Result<Fitted, String>,
    /// Derived parameters (e.g. `softening_last`, `tau_s`, `g_total`).
    pub derived: Vec<(String, f64)>,
    pub rss: f64,
    pub bic: f64,
    pub chi2_red: f64,
    pub prediction: Vec<f64>,
    /// Samples predicted by every fit that led to this row (its starts,
    /// its iterations, its Prony terms tried): the work the search's budget
    /// counts.
    pub work: u64,
}

impl Scored {
    pub fn rms(&self) -> f64 {
        self.fit.as_ref().map(|f| f.rms).unwrap_or(f64::NAN)
    }
    pub fn n_params(&self) -> usize {
        self.fit.as_ref().map(|f| f.values.len()).unwrap_or(0)
    }
    /// Fitted and derived parameters by name.
    pub fn param(&self, name: &str) -> Option<f64> {
        let fit = self.fit.as_ref().ok()?;
        fit.value(name).or_else(|| self.derived.iter().find(|(n, _)| n == name).map(|(_, v)| *v))
    }
    /// Names of the parameters `kind` owns in this combination.
    pub fn owned(&self, kind: Kind, s: &Samples) -> Vec<String> {
        let m = Model::new(&self.effects, self.terms, s);
        m.params.iter().filter(|p| p.owner == kind).map(|p| p.name.clone()).collect()
    }
    /// Seeds for other fits: this fit's values by name.
    pub fn seed(&self) -> Option<Vec<(String, f64)>> {
        self.fit.as_ref().ok().map(|f| f.named())
    }
}

/// Derived parameters reported beside θ.
fn derived(m: &Model, theta: &[f64]) -> Vec<(String, f64)> {
    let mut v = vec![];
    let get = |n: &str| m.index(n).map(|i| theta[i]);
    if let (Some(s), Some(c0)) = (get("s"), get("c0")) {
        let c = m.samples.cycles() as f64;
        v.push(("softening_last".into(), s * (1.0 - (-(c - 1.0) / c0).exp())));
    }
    if let Some(d) = get("D_N_mm") {
        v.push(("k_plate_N_per_mm".into(), super::elastic::plate_stiffness(d, m.samples.geometry)));
    }
    if m.terms > 0 {
        let mut total = 0.0;
        for k in 0..m.terms {
            let (g, lt) = prony_names(k);
            total += get(g).unwrap_or(0.0);
            let name = if k == 0 { "tau_s".to_string() } else { format!("tau{}_s", k + 1) };
            v.push((name, 10f64.powf(get(lt).unwrap_or(0.0))));
        }
        v.push(("g_total".into(), total));
        v.push(("terms".into(), m.terms as f64));
    }
    if let Some(t0) = get("log10_t0_s") {
        v.push(("t0_s".into(), 10f64.powf(t0)));
    }
    if let Some(c) = get("c_mm_per_N").filter(|c| *c > 0.0) {
        v.push(("k_rig_N_per_mm".into(), 1.0 / c));
    }
    v
}

/// Fits one combination with `terms` Prony terms from `seeds` and scores it:
/// `BIC = RSS/σ² + p ln n` (Schwarz 1978).
pub fn score(effects: &[Kind], terms: usize, s: &Samples, seeds: &[Vec<(String, f64)>], sigma: f64) -> Scored {
    let model = Model::new(effects, terms, s);
    // Three starts for a single entry (its optimum is what the verdict
    // rests on), two for a combination seeded by fits already near it.
    let keep = if model.effects.len() <= 1 { 3 } else { 2 };
    let st = starts(&model, seeds, keep);
    let n = s.len() as f64;
    let kind = model.effects.first().copied().unwrap_or(Kind::None);
    let result = fit(&model, &st, sigma);
    let work = model.work();
    match result {
        Ok(f) => {
            let p = f.values.len() as f64;
            Scored {
                kind,
                effects: model.effects.clone(),
                terms: model.terms,
                derived: derived(&model, &f.values),
                rss: f.rss,
                bic: f.rss / (sigma * sigma) + p * n.ln(),
                chi2_red: f.rss / ((n - p) * sigma * sigma),
                prediction: f.prediction.clone(),
                fit: Ok(f),
                work,
            }
        }
        Err(e) => Scored {
            kind,
            effects: model.effects.clone(),
            terms: model.terms,
            fit: Err(e),
            derived: vec![],
            rss: f64::INFINITY,
            bic: f64::INFINITY,
            chi2_red: f64::INFINITY,
            prediction: vec![],
            work,
        },
    }
}

/// Whether a fit has reached the noise: reduced χ² within `1 + 3√(2/n)`.
pub fn at_noise(h: &Scored, n: usize) -> bool {
    h.chi2_red <= 1.0 + 3.0 * (2.0 / n as f64).sqrt()
}

/// Fits a combination; when it holds the Prony relaxation, adds terms one at
/// a time (each new time constant started at points spread over the
/// recording's time scales) while the term earns its place.
pub fn score_with_terms(effects: &[Kind], s: &Samples, seeds: &[Vec<(String, f64)>], sigma: f64) -> Scored {
    let first_terms = if effects.contains(&Kind::ViscoelasticRelaxation) { 1 } else { 0 };
    let mut best = score(effects, first_terms, s, seeds, sigma);
    if first_terms == 0 {
        return best;
    }
    while best.terms < MAX_PRONY_TERMS && !at_noise(&best, s.len()) {
        let Some(seed) = best.seed() else { break };
        let mut next_seeds = vec![seed.clone()];
        // The new term at each of five time scales, with a small weight.
        let model = Model::new(effects, best.terms + 1, s);
        let (g, lt) = prony_names(best.terms);
        if let Some(p) = model.params.iter().find(|p| p.name == lt) {
            let (a, b) = (p.lo + 0.5, p.hi - 1.0);
            next_seeds.clear();
            for i in 0..5 {
                let mut sd = seed.clone();
                sd.push((g.to_string(), 0.05));
                sd.push((lt.to_string(), a + (b - a) * i as f64 / 4.0));
                next_seeds.push(sd);
            }
        }
        let mut cand = score(effects, best.terms + 1, s, &next_seeds, sigma);
        let new_names = [g.to_string(), lt.to_string()];
        let ok = cand.fit.as_ref().is_ok_and(|f| f.identified(&new_names));
        if ok && best.bic - cand.bic > DECISION_MARGIN {
            cand.work += best.work;
            best = cand;
        } else {
            best.work += cand.work;
            break;
        }
    }
    best
}

/// Every applicable entry fitted alone from the baseline, then refitted from
/// the elastic parameters of the (up to two) entries that beat it.
pub fn singles(kinds: &[Kind], s: &Samples, base: &Scored, sigma: f64) -> Vec<Scored> {
    let base_seed = base.seed().unwrap_or_default();
    let first: Vec<Scored> =
        kinds.par_iter().map(|&k| score_with_terms(&[k], s, std::slice::from_ref(&base_seed), sigma)).collect();
    first
        .par_iter()
        .map(|h| {
            let mut better: Vec<&Scored> = first.iter().filter(|o| o.kind != h.kind && o.bic < h.bic).collect();
            better.sort_by(|a, b| a.bic.total_cmp(&b.bic));
            let seeds: Vec<Vec<(String, f64)>> = better
                .iter()
                .take(2)
                .filter_map(|o| o.seed())
                .map(|sd| sd.into_iter().take(3).collect())
                .chain(h.seed())
                .collect();
            if seeds.len() <= 1 {
                return h.clone();
            }
            let mut again = score_with_terms(&[h.kind], s, &seeds, sigma);
            let work = h.work + again.work;
            if again.bic < h.bic {
                again.work = work;
                again
            } else {
                Scored { work, ..h.clone() }
            }
        })
        .collect()
}

/// One step of the forward search.
#[derive(Debug, Clone)]
pub struct Step {
    pub added: Kind,
    /// Entries dropped by the backward check after this addition.
    pub removed: Vec<Kind>,
    pub delta_bic: f64,
    pub model: Scored,
}

/// Most effects in one model.
pub const MAX_EFFECTS: usize = 4;

/// Samples the forward search may predict before it stops adding effects
/// (the default of [`super::Options::search_budget`]): about 15 s on a
/// 2-core machine (2026). A clean recording's search spends a few percent
/// of it; a glitched or unexplainable one — every fit running to its
/// iteration limit at every step — would otherwise take minutes (83 s for
/// a 177,605-row ramp with one zero-depth sample, issue 14).
pub const SEARCH_BUDGET: u64 = 150_000_000;

/// The forward search's result: its steps, and whether it stopped because
/// its budget was spent (with more effects left to try).
#[derive(Debug, Clone)]
pub struct Search {
    pub steps: Vec<Step>,
    /// Samples predicted by the search's fits.
    pub work: u64,
    pub budget_spent: bool,
}

/// Greedy forward selection from the best single entry `first` (already
/// accepted by the caller), with a backward check after each addition. The
/// search starts no new step once it has predicted `budget` samples, so a
/// step in progress finishes and the result stays deterministic (work is
/// counted, not timed).
pub fn forward(first: &Scored, singles: &[Scored], s: &Samples, base: &Scored, sigma: f64, budget: u64) -> Search {
    let mut steps =
        vec![Step { added: first.kind, removed: vec![], delta_bic: base.bic - first.bic, model: first.clone() }];
    let mut current = first.clone();
    let mut dropped: Vec<Kind> = vec![];
    let mut work: u64 = 0;
    let mut budget_spent = false;
    while current.effects.len() < MAX_EFFECTS {
        if work >= budget {
            budget_spent = true;
            break;
        }
        let candidates: Vec<Kind> = singles
            .iter()
            .filter(|h| h.kind != Kind::None && h.bic.is_finite() && !dropped.contains(&h.kind))
            .filter(|h| !current.effects.iter().any(|e| e.excludes(h.kind)))
            .map(|h| h.kind)
            .collect();
        let cur_seed = current.seed().unwrap_or_default();
        let tried: Vec<(Kind, Scored)> = candidates
            .par_iter()
            .map(|&k| {
                let mut effects = current.effects.clone();
                effects.push(k);
                let mut seeds = vec![cur_seed.clone()];
                if let Some(single) = singles.iter().find(|h| h.kind == k).and_then(|h| h.seed()) {
                    let mut mixed = cur_seed.clone();
                    mixed.extend(single.iter().skip(3).cloned());
                    seeds.push(mixed);
                }
                (k, score_with_terms(&effects, s, &seeds, sigma))
            })
            .collect();
        work += tried.iter().map(|(_, h)| h.work).sum::<u64>();
        let Some((k, best)) = tried
            .into_iter()
            .filter(|(k, h)| h.fit.as_ref().is_ok_and(|f| f.identified(&h.owned(*k, s))))
            .min_by(|a, b| a.1.bic.total_cmp(&b.1.bic))
        else {
            break;
        };
        let gain = current.bic - best.bic;
        if gain <= DECISION_MARGIN {
            break;
        }
        let mut model = best;
        let mut removed = vec![];
        // Backward check: does an earlier effect still earn its place?
        if model.effects.len() == 2 {
            let e = model.effects.iter().copied().find(|x| *x != k).expect("two effects");
            if let Some(h) = singles.iter().find(|h| h.kind == k) {
                if h.bic - model.bic < DECISION_MARGIN {
                    removed.push(e);
                    model = h.clone();
                }
            }
        } else if model.effects.len() >= 3 {
            let seed = model.seed().unwrap_or_default();
            let drops: Vec<(Kind, Scored)> = model
                .effects
                .par_iter()
                .filter(|&&e| e != k)
                .map(|&e| {
                    let effects: Vec<Kind> = model.effects.iter().copied().filter(|x| *x != e).collect();
                    (e, score_with_terms(&effects, s, std::slice::from_ref(&seed), sigma))
                })
                .collect();
            work += drops.iter().map(|(_, h)| h.work).sum::<u64>();
            if let Some((e, h)) = drops.into_iter().min_by(|a, b| a.1.bic.total_cmp(&b.1.bic)) {
                if h.bic - model.bic < DECISION_MARGIN {
                    removed.push(e);
                    model = h;
                }
            }
        }
        dropped.extend(removed.iter().copied());
        steps.push(Step { added: k, removed, delta_bic: current.bic - model.bic, model: model.clone() });
        current = model;
    }
    Search { steps, work, budget_spent }
}
