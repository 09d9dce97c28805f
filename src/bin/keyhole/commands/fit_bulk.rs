//! `keyhole fit` on a bulk-indentation recording (`# geometry:
//! bulk-sphere|bulk-punch`): Young's modulus and a force offset by the
//! bulk model (small strain with the finite-thickness correction, and the
//! large-deformation factor for a sphere; [`keyhole::identify::bulk_fit`]),
//! as text or JSON, with optional figure.

use crate::args::FitArgs;
use anyhow::{bail, Context, Result};
use keyhole::identify::bulk_fit::{self, geometry_of};
use keyhole::io::plot::{self, FitFigure};
use keyhole::io::recording::{Recording, Rig};
use keyhole::mechanics::bulk;

pub fn run(a: &FitArgs, rec: &Recording) -> Result<()> {
    let Rig::Bulk(rig) = rec.rig else { bail!("not a bulk recording") };
    if a.preset_out.is_some() {
        bail!("--preset-out: a bulk modulus has no membrane preset; fit a membrane recording for a preset");
    }
    if a.paper_subset.is_some() || a.beta.is_some() || a.gamma.is_some() || a.min_approach.is_some() {
        bail!("--paper-subset, --beta, --gamma and --min-approach do not apply to a bulk recording");
    }
    let g = geometry_of(&rig);
    let started = std::time::Instant::now();
    let fit = bulk_fit::fit_bulk(&g, &rec.displacement_mm, &rec.force_n)
        .with_context(|| format!("fitting {}", a.recording.display()))?;
    let elapsed = started.elapsed().as_secs_f64();
    for w in &fit.warnings {
        eprintln!("keyhole: warning: {w}");
    }
    let power = bulk_fit::small_depth_power(&rec.displacement_mm, &rec.force_n, 0.3);
    if a.json {
        let v = serde_json::json!({
            "recording": a.recording.display().to_string(),
            "geometry": rig.shape.id(),
            "indenter_radius_mm": rig.indenter_radius_mm,
            "specimen_thickness_mm": rig.specimen_thickness_mm,
            "base": rig.base.id(),
            "model": bulk::model_name(&g),
            "params": {"E_MPa": fit.e_mpa, "offset_N": fit.offset_n},
            "stderr": {"E_MPa": fit.e_stderr_mpa, "offset_N": fit.offset_stderr_n},
            "rms_N": fit.rms_n,
            "n_points": fit.n_points,
            "chi_max": fit.chi_max,
            "small_depth_power": power,
            "seconds": elapsed,
        });
        say!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        say!(
            "{}: {} (R = {} mm, {}, {} base) fitted to {} loading points in {:.3} s",
            a.recording.display(),
            rig.shape.id(),
            rig.indenter_radius_mm,
            rig.specimen_thickness_mm.map_or("half-space".to_string(), |h| format!("h = {h} mm")),
            rig.base.id(),
            fit.n_points,
            elapsed
        );
        say!("model: {}", bulk::model_name(&g));
        say!("{:>10} {:>14} {:>12}", "parameter", "value", "std. error");
        say!("{:>10} {:>14.6} {:>12.2e}", "E_MPa", fit.e_mpa, fit.e_stderr_mpa);
        say!("{:>10} {:>14.6} {:>12.2e}", "offset_N", fit.offset_n, fit.offset_stderr_n);
        say!("rms residual {:.4e} N; largest thickness ratio chi {:.3}", fit.rms_n, fit.chi_max);
        if let Some(p) = power {
            say!("force ~ depth^{p:.2} at small depth (sphere 1.5, punch 1, membrane 3)");
        }
    }
    if let Some(path) = &a.plot {
        let data: Vec<(f64, f64)> = rec.displacement_mm.iter().copied().zip(rec.force_n.iter().copied()).collect();
        let used: Vec<(f64, f64)> = fit.used.iter().map(|&i| data[i]).collect();
        let d_max = used.iter().map(|p| p.0).fold(0.0, f64::max);
        let model: Vec<(f64, f64)> = (0..=200)
            .map(|i| d_max * i as f64 / 200.0)
            .map(|d| (d, bulk::force(&g, fit.e_mpa, d) + fit.offset_n))
            .collect();
        let residuals: Vec<(f64, f64)> =
            used.iter().map(|&(d, f)| (d, f - bulk::force(&g, fit.e_mpa, d) - fit.offset_n)).collect();
        let title = format!(
            "{}: {} fit, E = {:.5} MPa, rms {:.3e} N",
            rec.sample.clone().unwrap_or_else(|| a.recording.display().to_string()),
            rig.shape.id(),
            fit.e_mpa,
            fit.rms_n
        );
        plot::fit_figure(
            path,
            a.force,
            &FitFigure { title, data: &data, used: &used, model: &model, residuals: &residuals },
        )?;
        if !a.json {
            eprintln!("wrote {}", path.display());
        }
    }
    Ok(())
}
