//! The blind evaluation of the diagnosis on generated cases: single effects
//! cycling through the catalogue and compound cases (two effects at once,
//! from [`COMPOUND_PAIRS`]), each analysed from its CSV text only, with
//! single and compound accuracy reported separately. This module owns the
//! scoring of outcomes and the evaluation report.

use super::{generate_effects, Case, Truth};
use crate::identify::diagnose::hypotheses::Kind;
use crate::identify::diagnose::{self, Diagnosis};
use crate::io::recording::Recording;
use crate::progress::Progress;
use rayon::prelude::*;

/// The two-effect cases of the evaluation, in composition order.
pub const COMPOUND_PAIRS: [(Kind, Kind); 14] = [
    (Kind::DisplacementOffset, Kind::ViscoelasticRelaxation),
    (Kind::Preconditioning, Kind::ViscoelasticRelaxation),
    (Kind::Pretension, Kind::ViscoelasticRelaxation),
    (Kind::InstrumentCompliance, Kind::Preconditioning),
    (Kind::InstrumentCompliance, Kind::ViscoelasticRelaxation),
    (Kind::ViscoelasticRelaxation, Kind::LoadCellDrift),
    (Kind::DisplacementOffset, Kind::Preconditioning),
    (Kind::BendingStiffness, Kind::ViscoelasticRelaxation),
    (Kind::Damage, Kind::ViscoelasticRelaxation),
    (Kind::InstrumentCompliance, Kind::LoadCellDrift),
    (Kind::DisplacementOffset, Kind::RateDependence),
    (Kind::InstrumentCompliance, Kind::RateDependence),
    (Kind::SlackMembrane, Kind::ViscoelasticRelaxation),
    (Kind::Preconditioning, Kind::SlackMembrane),
];

/// One evaluated case.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub seed: u64,
    pub truth: Truth,
    pub verdict: Kind,
    /// Every effect of the final model.
    pub named: Vec<Kind>,
    pub ambiguous_with: Vec<Kind>,
    pub extended_rms: f64,
    pub recovered: Option<f64>,
    pub seconds: f64,
}

impl Outcome {
    pub fn compound(&self) -> bool {
        self.truth.effects.len() > 1
    }
    /// Single case: the verdict is the hidden effect; compound: the final
    /// model holds exactly the hidden effects.
    pub fn verdict_right(&self) -> bool {
        if self.compound() {
            let mut a = self.named.clone();
            let mut b = self.truth.effects.clone();
            a.sort();
            b.sort();
            a == b
        } else {
            self.verdict == self.truth.effect && (self.named.len() <= 1 || self.truth.effect == Kind::None)
        }
    }
    pub fn rms_ok(&self) -> bool {
        self.extended_rms <= 1.3 * self.truth.noise_n
    }
    /// Main parameter within 20 % (vacuously true for `none` and compounds).
    pub fn main_ok(&self) -> bool {
        if self.compound() {
            return true;
        }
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

/// Generates a case blind: the analysis sees only the CSV text.
pub fn run_case(effects: &[Kind], seed: u64, samples: usize) -> Result<Outcome, String> {
    let case = generate_effects(effects, seed, samples).map_err(|e| e.to_string())?;
    run_generated(case, seed)
}

/// Analyses a generated case blind (from its CSV text only).
pub fn run_generated(case: Case, seed: u64) -> Result<Outcome, String> {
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
    let t = &case.truth;
    let recovered = t.effect.main_param().and_then(|p| {
        if d.verdict == t.effect {
            ext.param(p).or_else(|| d.scored(t.effect).and_then(|h| h.param(p)))
        } else {
            None
        }
    });
    Ok(Outcome {
        seed,
        verdict: d.verdict,
        named: d.effects(),
        ambiguous_with: d.ambiguous_with.clone(),
        extended_rms: ext.rms(),
        recovered,
        truth: case.truth,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// The blind evaluation: `singles` cases cycling through the catalogue
/// (`none` included) and `compounds` cases cycling through
/// [`COMPOUND_PAIRS`], all from `seed`.
pub fn evaluate(
    singles: usize,
    compounds: usize,
    seed: u64,
    samples: usize,
    progress: Option<&dyn Progress>,
) -> Result<Evaluation, String> {
    let mut plan: Vec<Vec<Kind>> = (0..singles).map(|i| vec![Kind::ALL[i % Kind::ALL.len()]]).collect();
    plan.extend((0..compounds).map(|i| {
        let (a, b) = COMPOUND_PAIRS[i % COMPOUND_PAIRS.len()];
        vec![a, b]
    }));
    let outcomes: Result<Vec<Outcome>, String> = plan
        .par_iter()
        .enumerate()
        .map(|(i, effects)| {
            let r = run_case(effects, seed.wrapping_mul(1_000_003).wrapping_add(i as u64), samples);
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

/// Counts of one class of cases.
#[derive(Debug, Clone, Copy, Default)]
pub struct Tally {
    pub cases: usize,
    pub right: usize,
    pub rms_ok: usize,
    pub main_off: usize,
}

impl Tally {
    pub fn right_fraction(&self) -> f64 {
        self.right as f64 / self.cases.max(1) as f64
    }
    pub fn rms_fraction(&self) -> f64 {
        self.rms_ok as f64 / self.cases.max(1) as f64
    }
}

impl Evaluation {
    pub fn tally(&self, compound: bool) -> Tally {
        let mut t = Tally::default();
        for o in self.outcomes.iter().filter(|o| o.compound() == compound) {
            t.cases += 1;
            t.right += o.verdict_right() as usize;
            t.rms_ok += o.rms_ok() as usize;
            t.main_off += (o.verdict_right() && !o.main_ok()) as usize;
        }
        t
    }
    /// Single-effect cases named right (`none` included).
    pub fn right_fraction(&self) -> f64 {
        self.tally(false).right_fraction()
    }
    pub fn false_effects_on_none(&self) -> usize {
        self.outcomes.iter().filter(|o| o.truth.effect == Kind::None && o.verdict != Kind::None).count()
    }
    pub fn rms_failures(&self) -> usize {
        self.outcomes.iter().filter(|o| !o.rms_ok()).count()
    }
    pub fn main_failures(&self) -> usize {
        self.tally(false).main_off
    }
    /// The acceptance criteria: single ≥ 95 % right; compound ≥ 90 %
    /// with the full set named; no false alarm on `none`; final rms within
    /// 1.3 × the true noise in ≥ 90 % of the cases.
    pub fn meets_criteria(&self) -> bool {
        let (s, c) = (self.tally(false), self.tally(true));
        let all_rms = (s.rms_ok + c.rms_ok) as f64 / (s.cases + c.cases).max(1) as f64;
        s.right_fraction() >= 0.95
            && (c.cases == 0 || c.right_fraction() >= 0.9)
            && self.false_effects_on_none() == 0
            && all_rms >= 0.9
    }

    /// Confusion matrix of the single cases, the compound table, and the criteria.
    pub fn report(&self) -> String {
        use std::fmt::Write;
        let mut o = String::new();
        let short = |k: Kind| -> String { k.id().chars().take(8).collect() };
        let _ = write!(o, "{:<24}", "truth \\ verdict");
        for k in Kind::ALL {
            let _ = write!(o, "{:>9}", short(k));
        }
        let _ = writeln!(o);
        for t in Kind::ALL {
            let _ = write!(o, "{:<24}", t.id());
            for v in Kind::ALL {
                let n = self.outcomes.iter().filter(|c| !c.compound() && c.truth.effect == t && c.verdict == v).count();
                let _ = write!(o, "{:>9}", n);
            }
            let _ = writeln!(o);
        }
        let (s, c) = (self.tally(false), self.tally(true));
        // One line per kind of case: how often it was named right, against
        // the target, and how often the final fit reached the noise.
        let line = |what: &str, target: u32, t: &Tally| {
            format!(
                "{what} {} / {} ({:.1} %, target ≥ {target} %); final rms ≤ 1.3 σ in {} / {}",
                t.right,
                t.cases,
                100.0 * t.right_fraction(),
                t.rms_ok,
                t.cases
            )
        };
        let _ = writeln!(o, "{}; main parameter off by > 20 %: {}", line("single: named right", 95, &s), s.main_off);
        let _ = writeln!(o, "{}", line("compound: full set named", 90, &c));
        let all = (s.rms_ok + c.rms_ok) as f64 / (s.cases + c.cases).max(1) as f64;
        let _ = writeln!(o, "final rms ≤ 1.3 × true noise: {:.1} % of all cases (target ≥ 90 %)", 100.0 * all);
        let _ = writeln!(o, "false effects on none cases: {} (target 0)", self.false_effects_on_none());
        let worst = self.outcomes.iter().map(|o| o.extended_rms / o.truth.noise_n).fold(0.0, f64::max);
        let _ = writeln!(o, "largest final rms / true noise: {worst:.3}");
        let secs: Vec<f64> = self.outcomes.iter().map(|o| o.seconds).collect();
        let _ = writeln!(
            o,
            "analysis time per case: mean {:.2} s, max {:.2} s",
            secs.iter().sum::<f64>() / secs.len().max(1) as f64,
            secs.iter().copied().fold(0.0, f64::max)
        );
        let ids = |v: &[Kind]| v.iter().map(|k| k.id()).collect::<Vec<_>>().join("+");
        for c in self.outcomes.iter().filter(|c| !c.passes()) {
            let _ = writeln!(
                o,
                "  failed: seed {} {} ({}) → {} rms/σ {:.3}, main {:?} vs {:?}",
                c.seed,
                if c.truth.effects.is_empty() { "none".to_string() } else { ids(&c.truth.effects) },
                c.truth.protocol.name(),
                if c.named.is_empty() { "none".to_string() } else { ids(&c.named) },
                c.extended_rms / c.truth.noise_n,
                c.recovered,
                c.truth.main
            );
        }
        let _ = writeln!(o, "criteria met: {}", if self.meets_criteria() { "yes" } else { "no" });
        o
    }
}
