//! What the diagnosis tells its reader: the JSON document (every number
//! finite or `null`), the text report (each search step, what remains, and a
//! plain statement when the final model still misses the data by far), the
//! extended preset, and the notes on an unphysical baseline and on what the
//! catalogue leaves unexplained. This module owns the wording; it fits only
//! the physical alternatives to a free offset.

use super::compose::Model;
use super::elastic::ElasticCore;
use super::hypotheses::{Kind, Samples};
use super::locate::{Phase, Region};
use super::optimum::{fit, starts};
use super::selection::{at_noise, Scored};
use super::Diagnosis;
use crate::io::preset::Preset;
use rayon::prelude::*;
use serde_json::{json, Map, Value};

/// A number, or `null` when it is not finite (JSON has no NaN or infinity).
fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// Replaces every non-finite number in a JSON tree by `null`.
pub fn sanitise(v: &mut Value) {
    match v {
        Value::Number(n) if n.as_f64().is_some_and(|x| !x.is_finite()) => *v = Value::Null,
        Value::Array(a) => a.iter_mut().for_each(sanitise),
        Value::Object(o) => o.values_mut().for_each(sanitise),
        _ => {}
    }
}

/// Whether parameter `name` is shown for these samples: not γ, which a
/// bulk core does not use (it is held at 0).
fn shown(s: &Samples, name: &str) -> bool {
    !(s.bulk.is_some() && name == "gamma")
}

fn params_json(h: &Scored, s: &Samples) -> Value {
    let mut m = Map::new();
    if let Ok(f) = &h.fit {
        for (n, v) in f.names.iter().zip(&f.values).filter(|(n, _)| shown(s, n)) {
            m.insert(n.clone(), num(*v));
        }
    }
    for (n, v) in &h.derived {
        m.insert(n.clone(), num(*v));
    }
    Value::Object(m)
}

fn stderr_json(h: &Scored, s: &Samples) -> Value {
    let mut m = Map::new();
    if let Ok(f) = &h.fit {
        for (n, v) in f.names.iter().zip(&f.stderr).filter(|(n, _)| shown(s, n)) {
            m.insert(n.clone(), v.map_or(Value::Null, num));
        }
    }
    Value::Object(m)
}

/// Only the parameters `kind` owns in `h`.
fn owned_json(h: &Scored, kind: Kind, s: &Samples) -> (Value, Value) {
    let names = h.owned(kind, s);
    let (mut p, mut e) = (Map::new(), Map::new());
    if let Ok(f) = &h.fit {
        for n in &names {
            p.insert(n.clone(), f.value(n).map_or(Value::Null, num));
            e.insert(n.clone(), f.error(n).map_or(Value::Null, num));
        }
    }
    if kind == Kind::ViscoelasticRelaxation {
        for (n, v) in h.derived.iter().filter(|(n, _)| n.starts_with("tau") || n == "g_total" || n == "terms") {
            p.insert(n.clone(), num(*v));
        }
    }
    (Value::Object(p), Value::Object(e))
}

impl Diagnosis {
    /// The report as JSON, in the shape the CLI documents.
    pub fn to_json(&self) -> Value {
        let ext = self.extended();
        let region = |r: &Region| serde_json::to_value(r).expect("regions serialise");
        let effects: Vec<Value> = self
            .effects()
            .iter()
            .map(|&k| {
                let (params, stderr) = owned_json(ext, k, &self.samples);
                let delta = self.steps.iter().find(|s| s.added == k).map_or(f64::NAN, |s| s.delta_bic);
                json!({"id": k.id(), "params": params, "stderr": stderr, "delta_bic": num(delta)})
            })
            .collect();
        let mut v = json!({
            "verdict": self.verdict.id(),
            "ambiguous_with": self.ambiguous_with.iter().map(|k| k.id()).collect::<Vec<_>>(),
            "noise_N": num(self.noise_n),
            "n_samples": self.samples.len(),
            "ramp_rates_mm_per_s": self.samples.rates.iter().map(|r| r.map_or(Value::Null, num)).collect::<Vec<_>>(),
            "baseline": {
                "rms_N": num(self.baseline_rms()),
                "chi2_red": num(self.baseline_chi2_red()),
                "from_preset": self.baseline_from_preset,
                "params": Value::Object(
                    self.baseline_params
                        .iter()
                        .filter(|(n, _)| shown(&self.samples, n))
                        .map(|(n, v)| (n.clone(), num(*v)))
                        .collect()
                ),
            },
            "extended": {
                "id": ext.kind.id(),
                "effects": ext.effects.iter().map(|k| k.id()).collect::<Vec<_>>(),
                "rms_N": num(ext.rms()),
                "chi2_red": num(ext.chi2_red),
                "params": params_json(ext, &self.samples),
                "stderr": stderr_json(ext, &self.samples),
            },
            "effects": effects,
            "steps": self.steps.iter().map(|s| json!({
                "added": s.added.id(),
                "removed": s.removed.iter().map(|k| k.id()).collect::<Vec<_>>(),
                "delta_bic": num(s.delta_bic),
                "rms_N": num(s.model.rms()),
                "chi2_red": num(s.model.chi2_red),
            })).collect::<Vec<_>>(),
            "residual_over_noise": num(self.residual_over_noise()),
            "mismatch": self.mismatch.iter().map(region).collect::<Vec<_>>(),
            "mismatch_after": self.mismatch_after.iter().map(region).collect::<Vec<_>>(),
            "unexplained": self.mismatch_after.iter().map(region).collect::<Vec<_>>(),
            "hypotheses": self.hypotheses.iter().map(|h| json!({
                "id": h.kind.id(),
                "description": h.kind.describe(&self.samples),
                "rms_N": num(h.rms()),
                "chi2_red": num(h.chi2_red),
                "criterion": num(h.bic),
                "params": params_json(h, &self.samples),
                "stderr": stderr_json(h, &self.samples),
                "on_bound": h.fit.as_ref().map(|f| f.on_bound.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>()).unwrap_or_default(),
                "error": h.fit.as_ref().err(),
            })).collect::<Vec<_>>(),
            "notes": self.notes,
        });
        sanitise(&mut v);
        v
    }
}

fn fmt_params(h: &Scored, skip_base: bool) -> String {
    match &h.fit {
        Ok(f) => f
            .names
            .iter()
            .zip(&f.values)
            .zip(&f.stderr)
            .skip(if skip_base { 3 } else { 0 })
            .map(|((n, v), e)| match e {
                Some(e) => format!("{n} = {v:.4} ± {e:.2e}"),
                None => format!("{n} = {v:.4} (undetermined)"),
            })
            .chain(h.derived.iter().filter(|(n, _)| n != "terms").map(|(n, v)| format!("{n} = {v:.4}")))
            .collect::<Vec<_>>()
            .join(", "),
        Err(e) => format!("fit failed: {e}"),
    }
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
    if d.samples.series.len() > 1 {
        let rates: Vec<String> =
            d.samples.rates.iter().map(|r| r.map_or("unknown".to_string(), |v| format!("{v:.4}"))).collect();
        let _ = writeln!(
            o,
            "ramp rates (depth/time slope): {} mm/s; rate_dependence's reference is the first",
            rates.join(", ")
        );
    }
    let _ = writeln!(
        o,
        "baseline ({}): {}; rms {:.4e} N, reduced χ² {:.2}",
        if d.baseline_from_preset { "preset" } else { "fitted" },
        d.baseline_params
            .iter()
            .filter(|(n, _)| shown(&d.samples, n))
            .map(|(n, v)| format!("{n} = {v:.5}"))
            .collect::<Vec<_>>()
            .join(", "),
        d.baseline_rms(),
        d.baseline_chi2_red()
    );
    let _ = writeln!(o, "mismatch (data − baseline):");
    if d.mismatch.is_empty() {
        let _ = writeln!(o, "  none beyond the noise");
    }
    for r in &d.mismatch {
        let _ = writeln!(o, "  {}", region_line(r));
    }
    let bic0 = d.scored(Kind::None).map(|h| h.bic).unwrap_or(f64::NAN);
    let _ = writeln!(o, "single entries, each fitted to its optimum:");
    let _ =
        writeln!(o, "{:<24} {:>12} {:>10} {:>12} {:>10}  parameters", "hypothesis", "rms_N", "chi2_red", "BIC", "ΔBIC");
    for h in &d.hypotheses {
        let bound: Vec<&str> = h
            .fit
            .as_ref()
            .map(|f| f.on_bound.iter().filter(|(_, phys)| !phys).map(|(n, _)| n.as_str()).collect())
            .unwrap_or_default();
        let _ = writeln!(
            o,
            "{:<24} {:>12.4e} {:>10.2} {:>12.1} {:>10.1}  {}{}",
            h.kind.id(),
            h.rms(),
            h.chi2_red,
            h.bic,
            h.bic - bic0,
            fmt_params(h, true),
            if bound.is_empty() { String::new() } else { format!(" [on a bound: {}]", bound.join(", ")) }
        );
    }
    let amb = if d.ambiguous_with.is_empty() {
        String::new()
    } else {
        format!(" (ambiguous with {})", d.ambiguous_with.iter().map(|k| k.id()).collect::<Vec<_>>().join(", "))
    };
    let _ = writeln!(o, "verdict: {}{} — {}", d.verdict.id(), amb, d.verdict.describe(&d.samples));
    if !d.steps.is_empty() {
        let _ = writeln!(o, "effects added one at a time (each must earn ΔBIC > {}):", super::DECISION_MARGIN);
        for (i, s) in d.steps.iter().enumerate() {
            let dropped = if s.removed.is_empty() {
                String::new()
            } else {
                format!(", dropping {}", s.removed.iter().map(|k| k.id()).collect::<Vec<_>>().join(", "))
            };
            let _ = writeln!(
                o,
                "  {}. + {}{}: ΔBIC {:.1}, rms {:.4e} N, reduced χ² {:.2}",
                i + 1,
                s.added.id(),
                dropped,
                s.delta_bic,
                s.model.rms(),
                s.model.chi2_red
            );
        }
    }
    let _ = writeln!(
        o,
        "final model [{}]: rms {:.4e} → {:.4e} N, reduced χ² {:.2} → {:.2} ({:.2}× the noise)",
        if ext.effects.is_empty() {
            "baseline".to_string()
        } else {
            ext.effects.iter().map(|k| k.id()).collect::<Vec<_>>().join(" + ")
        },
        d.baseline_rms(),
        ext.rms(),
        d.baseline_chi2_red(),
        ext.chi2_red,
        d.residual_over_noise()
    );
    if let Ok(f) = &ext.fit {
        for ((n, v), e) in f.names.iter().zip(&f.values).zip(&f.stderr).filter(|((n, _), _)| shown(&d.samples, n)) {
            match e {
                Some(e) => {
                    let _ = writeln!(o, "  {n:>14} = {v:.6} ± {e:.2e}");
                }
                None => {
                    let _ = writeln!(o, "  {n:>14} = {v:.6} (uncertainty undetermined)");
                }
            }
        }
    }
    let _ = writeln!(o, "regions left after the final model: {}", d.mismatch_after.len());
    for r in d.mismatch_after.iter().take(6) {
        let _ = writeln!(o, "  {}", region_line(r));
    }
    for n in &d.notes {
        let _ = writeln!(o, "note: {n}");
    }
    o
}

fn region_line(r: &Region) -> String {
    format!(
        "{:<10} {:<9} recording {} cycle {} d {:.2}–{:.2} mm, t {:.2}–{:.2} s: {:+.4e} N over {} samples",
        r.kind, r.phase, r.recording, r.cycle, r.from_mm, r.to_mm, r.from_s, r.to_s, r.size_n, r.samples
    )
}

/// The plain statement when the final model is still far from the noise
/// (reduced χ² beyond `1 + 3√(2/n)` and rms above 1.5 σ̂).
pub fn unexplained_note(d: &Diagnosis) -> Option<String> {
    let ext = d.extended();
    if at_noise(ext, d.samples.len()) || d.residual_over_noise() < 1.5 {
        return None;
    }
    let mut phases: Vec<&str> = d.mismatch_after.iter().map(|r| r.phase).collect();
    phases.sort();
    phases.dedup();
    let where_ = if phases.is_empty() { "the recording as a whole".to_string() } else { phases.join(", ") + " phases" };
    Some(format!(
        "the model still misses {:.1}× the noise in {where_} (reduced χ² {:.1}); something not in the catalogue is at work, so the verdict is the best available description, not a settled answer",
        d.residual_over_noise(),
        ext.chi2_red
    ))
}

/// The extended preset: the final model's elastic parameters, plus its
/// extra physics (`[viscoelastic]`, `[preconditioning]`, `[extension]`).
pub fn extended_preset(d: &Diagnosis, name: &str) -> Preset {
    let ext = d.extended();
    let p = |n: &str| ext.param(n).unwrap_or(f64::NAN);
    let mut preset =
        Preset::new(name, crate::mechanics::material::LawKind::FungDemiray, &[p("mu"), p("gamma")], p("offset_N"));
    let mut other: Vec<(String, f64)> = vec![];
    for &k in &ext.effects {
        match k {
            Kind::ViscoelasticRelaxation => {
                let (mut g, mut tau) = (vec![], vec![]);
                for j in 0..ext.terms {
                    let (gn, tn) = super::hypotheses::prony_names(j);
                    g.push(p(gn));
                    tau.push(10f64.powf(p(tn)));
                }
                preset.viscoelastic = Some(crate::io::preset::Viscoelastic { g, tau_s: tau });
            }
            Kind::Preconditioning => {
                preset.preconditioning =
                    Some(crate::io::preset::Preconditioning { softening: p("s"), cycles_scale: p("c0") })
            }
            Kind::None => {}
            k => {
                for n in ext.owned(k, &d.samples) {
                    other.push((n.clone(), p(&n)));
                }
            }
        }
    }
    let rest: Vec<Kind> = ext
        .effects
        .iter()
        .copied()
        .filter(|k| !matches!(k, Kind::ViscoelasticRelaxation | Kind::Preconditioning))
        .collect();
    if !rest.is_empty() {
        let effect = rest.iter().map(|k| k.id()).collect::<Vec<_>>().join("+");
        preset.extension = Some(crate::io::preset::Extension { effect, params: other.into_iter().collect() });
    }
    preset
}

/// The depth range where the baseline predicts a negative (pulling) force,
/// if the pull exceeds twice the noise.
pub fn unphysical_region(s: &Samples, params: &[(String, f64)], sigma: f64) -> Option<Region> {
    let (mu, gamma, eps) = (params[0].1, params[1].1, params[2].1);
    if eps >= -2.0 * sigma {
        return None;
    }
    let core = ElasticCore::of(s);
    let u = core.unit(gamma, 1.0).ok()?;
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
    Some(Region {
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
    })
}

/// Fits the physical alternatives to a free negative offset with the offset
/// held at zero (the baseline itself, a misread contact point, a
/// pre-tensioned membrane, a slack one that carries nothing until taut) and
/// says how close each comes.
pub fn physical_alternatives(s: &Samples, base: &Scored, sigma: f64) -> String {
    let n = s.len() as f64;
    let seed = base.seed().unwrap_or_default();
    let kinds: &[Kind] = if s.bulk.is_some() {
        &[Kind::None, Kind::DisplacementOffset]
    } else {
        &[Kind::None, Kind::DisplacementOffset, Kind::Pretension, Kind::SlackMembrane]
    };
    let lines: Vec<String> = kinds
        .par_iter()
        .map(|&k| {
            let m = Model::new(&[k], 0, s).fix_offset_zero();
            let st = starts(&m, std::slice::from_ref(&seed), 3);
            match fit(&m, &st, sigma) {
                Ok(f) => {
                    let extra: Vec<String> =
                        f.names.iter().zip(&f.values).skip(3).map(|(n, v)| format!("{n} = {v:.4}")).collect();
                    format!(
                        "{} with zero offset: rms {:.3e} N (reduced χ² {:.1}){}",
                        k.id(),
                        f.rms,
                        f.rss / ((n - f.values.len() as f64 + 1.0) * sigma * sigma),
                        if extra.is_empty() { String::new() } else { format!(", {}", extra.join(", ")) }
                    )
                }
                Err(e) => format!("{} with zero offset: fit failed ({e})", k.id()),
            }
        })
        .collect();
    format!("physical alternatives to the free offset — {}", lines.join("; "))
}
