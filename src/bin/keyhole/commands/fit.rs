//! `keyhole fit`: a membrane law and force offset fitted to an indentation
//! or compression recording, reported as text or JSON, with optional figure
//! and tissue preset.

use crate::args::{FitArgs, FitGeometry};
use crate::commands::shared::{check_distinct, check_writable};
use crate::progress::Bar;
use anyhow::{bail, Context, Result};
use keyhole::identify::fit::{self, FitResult, Subset};
use keyhole::io::plot::{self, FitFigure};
use keyhole::io::preset::Preset;
use keyhole::io::recording::{Recording, Rig};
use keyhole::mechanics::material::LawKind;
use keyhole::mechanics::membrane::{Geometry, SolverOptions};
use std::path::Path;

pub fn run(a: FitArgs) -> Result<()> {
    check_distinct(&[
        ("the recording", &Some(a.recording.clone())),
        ("--plot", &a.plot),
        ("--preset-out", &a.preset_out),
    ])?;
    check_writable(&a.plot, a.force)?;
    check_writable(&a.preset_out, a.force)?;
    let rec = crate::commands::input::load(&a.recording, a.geometry, &a.export)?;
    crate::commands::input::warn_geometry(&a.recording, &rec);
    for w in &rec.warnings {
        eprintln!("keyhole: warning: {w}");
    }
    if let Rig::Bulk(_) = rec.rig {
        return crate::commands::fit_bulk::run(&a, &rec);
    }
    let is_compression = matches!(rec.rig, Rig::Compression { .. });
    match (a.geometry, is_compression) {
        (Some(FitGeometry::Compression), false) => bail!(
            "{}: --geometry compression, but the recording is an indentation recording (it has no `# geometry: compression` line)",
            a.recording.display()
        ),
        (Some(FitGeometry::Indentation), true) => bail!(
            "{}: --geometry indentation, but the recording says `# geometry: compression`",
            a.recording.display()
        ),
        (_, true) => return fit_compression(a, rec),
        (_, false) => {}
    }
    if a.beta.is_some() || a.gamma.is_some() || a.min_approach.is_some() {
        bail!("--beta, --gamma and --min-approach apply to compression fits only");
    }
    let geometry = Geometry::new(rec.probe_radius_mm, rec.clamp_radius_mm)?;
    let subset = match a.paper_subset {
        Some(m) => Subset::Paper { m, min_depth: a.min_depth },
        None => Subset::All,
    };
    let bar = Bar::spinner(a.json, "fitting");
    let started = std::time::Instant::now();
    let (res, used) = fit::fit_indentation(
        a.law,
        geometry,
        &rec.displacement_mm,
        &rec.force_n,
        subset,
        SolverOptions::with_rtol(a.rtol),
        Some(&bar),
    )
    .with_context(|| format!("fitting {}", a.recording.display()))?;
    bar.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();
    let n_law = a.law.param_names().len();

    if a.json {
        say!("{}", serde_json::to_string_pretty(&json_report(a.law, &res, &a.recording, elapsed))?);
    } else {
        print_report(a.law, &res, &a.recording, elapsed);
    }
    if let Some(p) = &a.plot {
        let data: Vec<(f64, f64)> = rec.displacement_mm.iter().copied().zip(rec.force_n.iter().copied()).collect();
        let pts: Vec<(f64, f64)> = used.iter().map(|&i| data[i]).collect();
        let d_max = rec.displacement_mm.iter().copied().fold(0.0, f64::max);
        let grid: Vec<f64> = (0..=200).map(|i| d_max * i as f64 / 200.0).collect();
        let model = fit::indentation_curve(
            a.law,
            &res.values[..n_law],
            res.values[n_law],
            geometry,
            &grid,
            SolverOptions::with_rtol(a.rtol),
        )?;
        let model: Vec<(f64, f64)> = grid.iter().copied().zip(model).collect();
        write_fit_figure(&a, p, &rec, &res, "fit", &data, &pts, &model)?;
    }
    if let Some(p) = &a.preset_out {
        let name = preset_name(&a, &rec);
        let mut preset = Preset::new(&name, a.law, &res.values[..n_law], res.values[n_law]);
        // Standard errors only when the data determine every parameter.
        preset.capsule.stderr = res.undetermined.is_empty().then(|| keyhole::io::preset::Uncertainty {
            mu: res.stderr[0],
            gamma: (a.law == LawKind::FungDemiray).then(|| res.stderr[1]),
            beta: (a.law == LawKind::MooneyRivlin).then(|| res.stderr[1]),
            offset: res.stderr[n_law],
        });
        preset.source = Some(keyhole::io::preset::Source {
            recording: a.recording.display().to_string(),
            sample: rec.sample.clone(),
            n_points: Some(res.n_points),
            rms: Some(res.rms),
            probe_radius_mm: Some(geometry.probe_radius),
            clamp_radius_mm: Some(geometry.clamp_radius),
        });
        preset.validate(p)?;
        preset.save(p, a.force)?;
        if !a.json {
            eprintln!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// `keyhole fit` on a compression recording: the modulus (and unless held,
/// the law's shape parameter) and a force offset, by the compression forward
/// model of seed 001 ([`keyhole::mechanics::membrane::compression::CompressionModel`]).
fn fit_compression(a: FitArgs, rec: Recording) -> Result<()> {
    use keyhole::mechanics::membrane::compression::{
        young_thickness_per_modulus, CompressionModel, CompressionOptions, RestCapsule,
    };
    let Rig::Compression { capsule_radius_mm, prestretch } = rec.rig else { unreachable!("compression recording") };
    if a.paper_subset.is_some() {
        bail!("--paper-subset is the indentation paper's rule; it does not apply to a compression recording");
    }
    let fixed: Option<Vec<f64>> = match (a.law, a.beta, a.gamma) {
        (LawKind::MooneyRivlin, Some(b), None) => Some(vec![b]),
        (LawKind::FungDemiray, None, Some(g)) => Some(vec![g]),
        (_, None, None) => None,
        (LawKind::NeoHookean, _, _) => bail!("the neo-hookean law has no shape parameter to hold (--beta/--gamma)"),
        _ => bail!("--beta goes with --law mooney-rivlin, --gamma with --law fung-demiray"),
    };
    if let Some(shape) = &fixed {
        let mut p = vec![1.0];
        p.extend_from_slice(shape);
        a.law.build(&p).with_context(|| format!("the held shape parameter {shape:?}"))?;
    }
    let min_alpha = a.min_approach.unwrap_or(if prestretch < 1.02 { 0.22 } else { 0.005 });
    if !(min_alpha > 0.0 && min_alpha < 1.0) {
        bail!("--min-approach must lie strictly between 0 and 1, got {min_alpha}");
    }
    let alpha = rec.approach().expect("compression recording");
    let used: Vec<usize> = (0..alpha.len()).filter(|&i| alpha[i] >= min_alpha).collect();
    if used.len() < 4 {
        bail!(
            "{}: only {} points at approach α >= {min_alpha} (α = displacement/(2 r0 λs)); the fit needs at least 4",
            a.recording.display(),
            used.len()
        );
    }
    let x: Vec<f64> = used.iter().map(|&i| alpha[i]).collect();
    let y: Vec<f64> = used.iter().map(|&i| rec.force_n[i]).collect();
    let capsule = RestCapsule::new(capsule_radius_mm * 1e-3, prestretch)?;
    let mut model = CompressionModel::new(a.law, capsule, CompressionOptions::with_rtol(a.rtol.clamp(1e-13, 1e-12)));
    if let Some(shape) = &fixed {
        model = model.fix_shape(shape);
    }
    let bar = Bar::spinner(a.json, "fitting");
    let started = std::time::Instant::now();
    let res =
        fit::fit_model(&model, &x, &y, Some(&bar)).with_context(|| format!("fitting {}", a.recording.display()))?;
    bar.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();
    let mu = res.values[0];
    let shape: Vec<f64> = match &fixed {
        Some(s) => s.clone(),
        None => res.values[1..1 + a.law.shape_names().len()].to_vec(),
    };
    let offset = res.value("offset_N").unwrap_or(0.0);
    let mut unit = vec![1.0];
    unit.extend_from_slice(&shape);
    let eh_per_mu = young_thickness_per_modulus(&a.law.build(&unit)?)?;
    if a.json {
        let mut report = json_report(a.law, &res, &a.recording, elapsed);
        report["geometry"] = serde_json::json!("compression");
        report["capsule_radius_mm"] = serde_json::json!(capsule_radius_mm);
        report["prestretch"] = serde_json::json!(prestretch);
        report["min_approach"] = serde_json::json!(min_alpha);
        report["held_shape"] = serde_json::json!(fixed);
        report["Eh_N_per_m"] = serde_json::json!(finite_or_null(mu * eh_per_mu));
        report["Eh_stderr_N_per_m"] = serde_json::json!(finite_or_null(res.stderr[0] * eh_per_mu));
        say!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        say!(
            "compression: capsule r0 = {capsule_radius_mm} mm, λs = {prestretch}, {} of {} points at α >= {min_alpha}{}",
            used.len(),
            alpha.len(),
            fixed.as_ref().map(|s| format!(", shape held at {s:?}")).unwrap_or_default()
        );
        print_report(a.law, &res, &a.recording, elapsed);
        say!(
            "modulus μ = {mu:.6} N/m (C1 h = μ/2 = {:.6} N/m), small-strain E h = {:.6} ± {:.2e} N/m",
            mu / 2.0,
            mu * eh_per_mu,
            res.stderr[0] * eh_per_mu
        );
    }
    if let Some(p) = &a.plot {
        let data: Vec<(f64, f64)> = rec.displacement_mm.iter().copied().zip(rec.force_n.iter().copied()).collect();
        let pts: Vec<(f64, f64)> = used.iter().map(|&i| data[i]).collect();
        let (lo, hi) = x.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
        let grid: Vec<f64> = (0..=100).map(|i| lo + (hi - lo) * i as f64 / 100.0).collect();
        let unit_curve = model.unit_curve(&shape, &grid)?;
        let to_mm = 2.0 * capsule_radius_mm * prestretch;
        let curve: Vec<(f64, f64)> = grid.iter().zip(&unit_curve).map(|(g, f)| (g * to_mm, mu * f + offset)).collect();
        write_fit_figure(&a, p, &rec, &res, "fit between plates", &data, &pts, &curve)?;
    }
    if let Some(p) = &a.preset_out {
        let name = preset_name(&a, &rec);
        // Presets hold μ in N/mm (engine units).
        let mut params = vec![mu * 1e-3];
        params.extend_from_slice(&shape);
        let mut preset = Preset::new(&name, a.law, &params, offset);
        let shape_err = |k: LawKind| (a.law == k).then(|| if fixed.is_some() { 0.0 } else { res.stderr[1] });
        preset.capsule.stderr = res.undetermined.is_empty().then(|| keyhole::io::preset::Uncertainty {
            mu: res.stderr[0] * 1e-3,
            gamma: shape_err(LawKind::FungDemiray),
            beta: shape_err(LawKind::MooneyRivlin),
            offset: res.error("offset_N").unwrap_or(0.0),
        });
        preset.source = Some(keyhole::io::preset::Source {
            recording: a.recording.display().to_string(),
            sample: rec.sample.clone(),
            n_points: Some(res.n_points),
            rms: Some(res.rms),
            probe_radius_mm: None,
            clamp_radius_mm: None,
        });
        preset.validate(p)?;
        preset.save(p, a.force)?;
        if !a.json {
            eprintln!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// The name of a preset fitted to `rec`: its sample, else the file's stem.
fn preset_name(a: &FitArgs, rec: &Recording) -> String {
    rec.sample
        .clone()
        .unwrap_or_else(|| a.recording.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default())
}

/// The fit figure of `keyhole fit` (indentation or compression): the
/// recording, the points used, the fitted `model` curve and the residuals,
/// titled with the sample, the law (`what`: "fit", "fit between plates")
/// and the fitted parameters.
#[allow(clippy::too_many_arguments)]
fn write_fit_figure(
    a: &FitArgs,
    path: &Path,
    rec: &Recording,
    res: &FitResult,
    what: &str,
    data: &[(f64, f64)],
    used: &[(f64, f64)],
    model: &[(f64, f64)],
) -> Result<()> {
    let residuals: Vec<(f64, f64)> = used.iter().zip(&res.residuals).map(|(p, r)| (p.0, *r)).collect();
    let title = format!(
        "{}: {} {what}, {}, rms {:.3e} N",
        rec.sample.clone().unwrap_or_else(|| a.recording.display().to_string()),
        a.law,
        res.names.iter().zip(&res.values).map(|(n, v)| format!("{n} = {v:.5}")).collect::<Vec<_>>().join(", "),
        res.rms
    );
    plot::fit_figure(path, a.force, &FitFigure { title, data, used, model, residuals: &residuals })?;
    if !a.json {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

fn json_report(law: LawKind, res: &FitResult, recording: &Path, elapsed: f64) -> serde_json::Value {
    let obj = |vals: &[f64]| {
        serde_json::Value::Object(
            res.names.iter().cloned().zip(vals.iter().map(|&v| serde_json::json!(finite_or_null(v)))).collect(),
        )
    };
    let ci: serde_json::Map<String, serde_json::Value> = res
        .names
        .iter()
        .cloned()
        .zip(res.ci95.iter().map(|(a, b)| serde_json::json!([finite_or_null(*a), finite_or_null(*b)])))
        .collect();
    serde_json::json!({
        "recording": recording.display().to_string(),
        "law": law.id(),
        "params": obj(&res.values),
        "stderr": obj(&res.stderr),
        "ci95": ci,
        "correlation": {"names": res.names, "matrix": res.correlation.iter().map(|r| r.iter().map(|v| finite_or_null(*v)).collect::<Vec<_>>()).collect::<Vec<_>>()},
        "rms_N": finite_or_null(res.rms),
        "n_points": res.n_points,
        "undetermined": res.undetermined,
        "notes": res.notes,
        "model_evaluations": res.evaluations,
        "seconds": elapsed,
    })
}

fn finite_or_null(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

fn print_report(law: LawKind, res: &FitResult, recording: &Path, elapsed: f64) {
    say!("{}: {} law fitted to {} points in {:.2} s", recording.display(), law, res.n_points, elapsed);
    say!("{:>10} {:>14} {:>12} {:>28}", "parameter", "value", "std. error", "95% interval");
    for i in 0..res.names.len() {
        if res.stderr[i].is_finite() {
            say!(
                "{:>10} {:>14.6} {:>12.2e} [{:>12.6}, {:>12.6}]",
                res.names[i],
                res.values[i],
                res.stderr[i],
                res.ci95[i].0,
                res.ci95[i].1
            );
        } else {
            say!("{:>10} {:>14.6} {:>12} {:>28}", res.names[i], res.values[i], "undetermined", "-");
        }
    }
    say!("correlation:");
    for (i, row) in res.correlation.iter().enumerate() {
        let cells: Vec<String> =
            row.iter().map(|v| if v.is_finite() { format!("{v:>8.4}") } else { format!("{:>8}", "-") }).collect();
        say!("{:>10} {}", res.names[i], cells.join(" "));
    }
    say!("rms residual {:.4e} N", res.rms);
    for n in &res.notes {
        say!("note: {n}");
    }
}
