//! `keyhole compress`: a liquid-filled capsule squeezed between parallel
//! plates (Liu, Williams & Briscoe), in dimensionless and dimensional units.

use crate::args::CompressArgs;
use crate::commands::shared::{check_distinct, check_writable};
use crate::progress::Bar;
use anyhow::{bail, Context, Result};
use keyhole::bounds;
use keyhole::io::plot::{self, ProfileCurve};
use keyhole::io::recording::Recording;
use keyhole::mechanics::material::LawKind;

pub fn run(a: CompressArgs) -> Result<()> {
    use keyhole::mechanics::membrane::compression::{
        modulus_for_young, CompressionOptions, CompressionSolver, RestCapsule,
    };
    check_writable(&a.plot, a.force)?;
    check_distinct(&[("--out", &a.out), ("--plot", &a.plot)])?;
    check_writable(&a.out, a.force)?;
    let shape: Vec<f64> = match a.law {
        LawKind::FungDemiray => vec![a.gamma.context("the fung-demiray law needs --gamma")?],
        LawKind::MooneyRivlin => vec![a.beta],
        LawKind::NeoHookean => vec![],
    };
    let mut unit = vec![1.0];
    unit.extend_from_slice(&shape);
    let law = a.law.build(&unit)?;
    if !(a.min_approach > 0.0 && a.max_approach < 1.0 && a.min_approach <= a.max_approach && a.step > 0.0) {
        bail!("approaches must satisfy 0 < --min-approach <= --max-approach < 1 and --step > 0");
    }
    bounds::positive("--step", a.step)?;
    let n = bounds::steps_at_most(
        "(--max-approach − --min-approach) / --step",
        a.max_approach - a.min_approach + 1e-9 * a.step,
        a.step,
        bounds::MAX_CURVE_POINTS,
    )?;
    // Dimensional inputs: from a nanometre-thin, kPa-soft wall to a
    // centimetre-thick, TPa-stiff one, so every printed number stays finite.
    bounds::in_range("--radius-um", a.radius_um, (1e-3, 1e6))?;
    for (flag, v, range) in [("--young-mpa", a.young_mpa, (1e-6, 1e6)), ("--thickness-um", a.thickness_um, (1e-3, 1e4))]
    {
        if let Some(v) = v {
            bounds::in_range(flag, v, range)?;
        }
    }
    let r0 = a.radius_um * 1e-6;
    let capsule = RestCapsule::new(r0, a.prestretch)?;
    let solver = CompressionSolver::new(&law, capsule, CompressionOptions::default())?;
    let mut alphas: Vec<f64> = (0..=n).map(|i| a.min_approach + i as f64 * a.step).collect();
    if alphas.last().is_some_and(|&l| (l - a.max_approach).abs() > 1e-9) {
        alphas.push(a.max_approach);
    }
    let bar = Bar::counter(false, alphas.len() as u64, "{bar:30} {pos}/{len} approaches ({elapsed})", None);
    let sols = solver.solve_curve_with(&alphas, Some(&bar))?;
    bar.finish_and_clear();
    let mu = match (a.young_mpa, a.thickness_um) {
        (Some(e), Some(h)) => Some(modulus_for_young(a.law, &shape, e * 1e6, h * 1e-6)?),
        (None, None) => None,
        _ => bail!("dimensional output needs both --young-mpa and --thickness-um"),
    };
    if a.out.is_some() && mu.is_none() {
        bail!("--out writes forces in newtons: it needs --young-mpa and --thickness-um");
    }
    say!(
        "# {} law (shape {:?}), λs = {}, dimensionless: force F/(μ r0), pressure P r0/μ, tensions T/μ",
        a.law,
        shape,
        a.prestretch
    );
    say!(
        "{:>7} {:>12} {:>10} {:>12} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "alpha",
        "F/(mu r0)",
        "y_Liu",
        "P r0/mu",
        "Gamma_deg",
        "rho_c/r0",
        "rho_eq/r0",
        "T1_eq/mu",
        "T2_eq/mu"
    );
    for s in &sols {
        say!(
            "{:>7.3} {:>12.6} {:>10.5} {:>12.6} {:>10.3} {:>10.5} {:>10.5} {:>10.5} {:>10.5}",
            s.alpha,
            s.force,
            s.liu_force(),
            s.pressure,
            s.contact_angle.to_degrees(),
            s.contact_radius,
            s.lateral_extension,
            s.equator_t1,
            s.equator_t2
        );
    }
    if let Some(mu) = mu {
        say!("# dimensional, μ = {mu:.4} N/m (from E h), r0 = {} µm", a.radius_um);
        say!("{:>7} {:>12} {:>12} {:>12} {:>12}", "alpha", "force_mN", "pressure_kPa", "T2_eq_N/cm", "contact_um");
        for s in &sols {
            say!(
                "{:>7.3} {:>12.5} {:>12.4} {:>12.5} {:>12.3}",
                s.alpha,
                s.force_newton(mu, r0) * 1e3,
                s.pressure_pascal(mu, r0) / 1e3,
                s.equator_t2 * mu / 100.0,
                s.contact_radius_m(r0) * 1e6
            );
        }
    }
    if let (Some(path), Some(mu)) = (&a.out, mu) {
        let r0_mm = a.radius_um * 1e-3;
        let approach: Vec<f64> = sols.iter().map(|s| 2.0 * r0_mm * a.prestretch * s.alpha).collect();
        let force: Vec<f64> = sols.iter().map(|s| s.force_newton(mu, r0)).collect();
        let mut rec = Recording::new_compression(r0_mm, a.prestretch, approach, force);
        rec.set_meta(
            "source",
            format!("keyhole compress, {} law, E = {:?} MPa, h = {:?} µm", a.law, a.young_mpa, a.thickness_um),
        );
        rec.write(path, a.force)?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(p) = &a.plot {
        let curve: Vec<(f64, f64)> = sols.iter().map(|s| (s.alpha, s.force)).collect();
        let mut profiles = vec![];
        for frac in [0.0, 0.5, 1.0] {
            let s = &sols[((sols.len() - 1) as f64 * frac).round() as usize];
            let pts = solver.profile(s, 10, 60)?;
            profiles.push(ProfileCurve { depth: s.alpha, points: pts.iter().map(|q| (q.rho, q.eta)).collect() });
        }
        let title = format!("capsule between plates, {} law, λs = {}", a.law, a.prestretch);
        plot::compression_figure(p, a.force, &title, &curve, &profiles)?;
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}
