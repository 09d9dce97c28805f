//! `keyhole diagnose`: where recordings depart from the elastic model, the
//! left-out physics that explains it, as text or JSON, with optional figure
//! and extended preset.

use crate::args::DiagnoseArgs;
use crate::commands::shared::check_writable;
use crate::progress::Bar;
use anyhow::{Context, Result};
use keyhole::io::plot;
use keyhole::io::preset::Preset;
use std::path::Path;

pub fn run(a: DiagnoseArgs) -> Result<()> {
    use keyhole::identify::diagnose::{self, hypotheses::Kind};
    check_writable(&a.plot, a.force)?;
    check_writable(&a.preset_out, a.force)?;
    let mut recs = vec![];
    for p in &a.recordings {
        let r = crate::commands::input::load(p, a.geometry, &a.export)?;
        for w in &r.warnings {
            eprintln!("keyhole: warning: {w}");
        }
        crate::commands::input::check_for_diagnose(p, &r, a.preset_out.is_some())?;
        recs.push(r);
    }
    let preset = a.preset.as_ref().map(|p| Preset::load(p)).transpose()?;
    let bar = Bar::counter(
        a.json,
        Kind::ALL.len() as u64,
        "{bar:30} {pos}/{len} hypotheses fitted ({elapsed})",
        Some(std::time::Duration::from_millis(200)),
    );
    let started = std::time::Instant::now();
    let d = diagnose::diagnose(&recs, &diagnose::Options { preset, ..Default::default() }, Some(&bar)).with_context(
        || {
            format!(
                "diagnosing {}",
                a.recordings.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
            )
        },
    )?;
    bar.finish_and_clear();
    if a.json {
        let mut v = d.to_json();
        v["seconds"] = serde_json::json!(started.elapsed().as_secs_f64());
        say!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        say_raw!("{}", diagnose::text_report(&d));
        say!("analysed in {:.2} s", started.elapsed().as_secs_f64());
    }
    if let Some(p) = &a.plot {
        diagnosis_plot(&d, p, a.force)?;
        if !a.json {
            eprintln!("wrote {}", p.display());
        }
    }
    if let Some(p) = &a.preset_out {
        let name = recs[0].sample.clone().unwrap_or_else(|| {
            a.recordings[0].file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
        });
        let preset = diagnose::extended_preset(&d, &name);
        preset.validate(p)?;
        preset.save(p, a.force)?;
        if !a.json {
            eprintln!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// Time axis running on across recordings (a 5 % gap between them).
fn cumulative_time(d: &keyhole::identify::diagnose::Diagnosis) -> Vec<f64> {
    let s = &d.samples;
    let mut t = vec![0.0; s.len()];
    let mut shift = 0.0;
    for r in &s.series {
        let (t0, t1) = (s.time[r.start], s.time[r.end - 1]);
        for i in r.clone() {
            t[i] = s.time[i] - t0 + shift;
        }
        shift += (t1 - t0) * 1.05 + 1e-9;
    }
    t
}

fn diagnosis_plot(d: &keyhole::identify::diagnose::Diagnosis, path: &Path, force: bool) -> Result<()> {
    let t = cumulative_time(d);
    let s = &d.samples;
    let ext = d.extended();
    let zip = |v: &[f64]| -> Vec<(f64, f64)> { t.iter().copied().zip(v.iter().copied()).collect() };
    let segments = |v: &[f64]| -> Vec<Vec<(f64, f64)>> {
        s.series.iter().map(|r| r.clone().map(|i| (t[i], v[i])).collect()).collect()
    };
    let before: Vec<f64> = s.force.iter().zip(&d.baseline_prediction).map(|(y, p)| y - p).collect();
    let after: Vec<f64> = s.force.iter().zip(&ext.prediction).map(|(y, p)| y - p).collect();
    let regions: Vec<(f64, f64)> = d
        .mismatch
        .iter()
        .map(|r| {
            let range = &s.series[r.recording];
            let shift = t[range.start] - s.time[range.start];
            (r.from_s + shift, r.to_s + shift)
        })
        .collect();
    let title = format!(
        "diagnosis: {} (rms {:.2e} → {:.2e} N, noise {:.2e} N)",
        d.verdict.id(),
        d.baseline_rms(),
        ext.rms(),
        d.noise_n
    );
    plot::diagnosis_figure(
        path,
        force,
        &plot::DiagnosisFigure {
            title,
            data: &zip(&s.force),
            baseline: &segments(&d.baseline_prediction),
            extended: &segments(&ext.prediction),
            extended_label: format!("extended ({})", ext.kind.id()),
            residual_before: &zip(&before),
            residual_after: &zip(&after),
            regions: &regions,
        },
    )?;
    Ok(())
}
