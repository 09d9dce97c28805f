//! `keyhole indent`: the probe-indentation curve of a membrane law, on the
//! axisymmetric reference solver or the finite-element engine (also a
//! ramp-and-hold trace), printed and optionally written and plotted.

use crate::args::{Contact, Engine, IndentArgs};
use crate::commands::shared::{check_distinct, check_writable};
use crate::progress::Bar;
use anyhow::{bail, Context, Result};
use keyhole::bounds;
use keyhole::io::plot::{self, ProfileCurve};
use keyhole::io::preset::Preset;
use keyhole::io::recording::Recording;
use keyhole::mechanics::material::{LawKind, MembraneLaw};
use keyhole::mechanics::membrane::{Geometry, IndentationSolver, SolverOptions};

fn law_params(law: LawKind, mu: f64, gamma: Option<f64>, beta: Option<f64>) -> Result<Vec<f64>> {
    Ok(match law {
        LawKind::FungDemiray => vec![mu, gamma.context("the fung-demiray law needs --gamma")?],
        LawKind::MooneyRivlin => vec![mu, beta.context("the mooney-rivlin law needs --beta")?],
        LawKind::NeoHookean => vec![mu],
    })
}

/// The depths of the curve: `--step`, `2 --step`, … up to `--max-depth`,
/// which must lie within the rig's limit ([`Geometry::max_depth`]) and give
/// at most [`bounds::MAX_CURVE_POINTS`] points.
fn depth_grid(max_depth: f64, step: f64, geometry: Geometry) -> Result<Vec<f64>> {
    bounds::positive("--max-depth (mm)", max_depth)?;
    geometry.check_depth(max_depth).context("--max-depth")?;
    bounds::positive("--step (mm)", step)?;
    let n = bounds::steps_at_most("--max-depth / --step", max_depth, step, bounds::MAX_CURVE_POINTS)?;
    let mut d: Vec<f64> = (1..=n).map(|i| i as f64 * step).collect();
    if d.last().is_none_or(|&l| (l - max_depth).abs() > 1e-9 * max_depth) {
        d.push(max_depth);
    }
    Ok(d)
}

/// Every number flag of `indent` against its range, before anything is
/// built or solved.
fn check_flags(a: &IndentArgs) -> Result<()> {
    for (flag, v) in [("--mu", a.mu), ("--gamma", a.gamma), ("--beta", a.beta), ("--offset (N)", a.offset)] {
        if let Some(v) = v {
            bounds::finite(flag, v)?;
        }
    }
    bounds::count_in_range("--resolution", a.resolution, bounds::PATCH_RESOLUTION_RANGE)?;
    bounds::count_in_range("--cycle", a.cycle, (1, 1_000_000))?;
    if let Some(hold_s) = a.hold_s {
        bounds::non_negative("--hold-s (s)", hold_s)?;
        bounds::positive("--ramp-s (s)", a.ramp_s)?;
        bounds::positive("--dt (s)", a.dt)?;
        bounds::steps_at_most("(--ramp-s + --hold-s) / --dt", a.ramp_s + hold_s, a.dt, bounds::MAX_TIME_STEPS)?;
    }
    Ok(())
}

pub fn run(a: IndentArgs) -> Result<()> {
    check_distinct(&[("--out", &a.out), ("--plot", &a.plot)])?;
    check_writable(&a.out, a.force)?;
    check_writable(&a.plot, a.force)?;
    check_flags(&a)?;
    let geometry = Geometry::new(a.rig.probe_radius, a.rig.clamp_radius)?;
    let depths = depth_grid(a.max_depth, a.step, geometry)?;
    let preset = a.preset.as_ref().map(|p| Preset::load(p)).transpose()?;
    let (kind, params) = match &preset {
        Some(preset) => (preset.capsule.law, preset.law_for_cycle(a.cycle)?.params()),
        None => (a.law, law_params(a.law, a.mu.context("--mu is required without --preset")?, a.gamma, a.beta)?),
    };
    // The force offset: --offset, else the preset's offset_N (the rig's
    // offset of the recording it was fitted to), else 0.
    let (offset, offset_from) = match (a.offset, &preset) {
        (Some(o), _) => (o, "--offset"),
        (None, Some(p)) => (p.capsule.offset, "the preset's offset_N"),
        (None, None) => (0.0, "no --offset"),
    };
    let a = IndentArgs { offset: Some(offset), ..a };
    if preset.is_some() {
        eprintln!("keyhole: force offset {offset} N ({offset_from})");
    }
    let law = kind.build(&params)?;
    let solver = IndentationSolver::new(&law, geometry, SolverOptions::with_rtol(a.rtol))?;
    if let Some(hold_s) = a.hold_s {
        if a.engine != Engine::Mesh || a.contact != Contact::Stuck {
            bail!("--hold-s needs --engine mesh with stuck contact");
        }
        return indent_hold(&a, kind, &params, preset.as_ref(), geometry, hold_s);
    }
    if a.engine == Engine::Mesh {
        return indent_mesh(&a, kind, &params, geometry, &depths);
    }
    let sols = solver.solve_curve(&depths)?;

    say!(
        "# {} law, params {:?}, offset {} N, a = {} mm, A = {} mm",
        law.name(),
        params,
        a.offset(),
        geometry.probe_radius,
        geometry.clamp_radius
    );
    say!(
        "{:>10} {:>16} {:>16} {:>14} {:>12} {:>12} {:>6}",
        "d_mm",
        "force_N",
        "membrane_N",
        "Lambda_N",
        "eta_probe",
        "lambda1",
        "newton"
    );
    for s in &sols {
        say!(
            "{:>10.4} {:>16.10} {:>16.10} {:>14.8} {:>12.8} {:>12.8} {:>6}",
            s.depth,
            s.force + a.offset(),
            s.force,
            s.lambda,
            s.eta_probe,
            s.lambda1_probe,
            s.newton_iterations
        );
    }
    write_recording(
        &a,
        geometry,
        sols.iter().map(|s| (s.depth, s.force)),
        None,
        kind,
        &params,
        format!("keyhole indent, axisymmetric shooting, rtol {}", a.rtol),
    )?;
    if let Some(p) = &a.plot {
        let curve: Vec<(f64, f64)> =
            std::iter::once((0.0, a.offset())).chain(sols.iter().map(|s| (s.depth, s.force + a.offset()))).collect();
        let radii = solver.uniform_radii(201);
        let mut profiles = vec![];
        for frac in [0.25, 0.5, 0.75, 1.0] {
            let target = frac * a.max_depth;
            let s = sols
                .iter()
                .min_by(|x, y| (x.depth - target).abs().total_cmp(&(y.depth - target).abs()))
                .expect("depths");
            if profiles.iter().any(|p: &ProfileCurve| p.depth == s.depth) {
                continue;
            }
            let pts = solver.profile(s, &radii)?;
            let mut points: Vec<(f64, f64)> = vec![(0.0, s.depth)];
            points.extend(pts.iter().map(|q| (q.r, q.z)));
            profiles.push(ProfileCurve { depth: s.depth, points });
        }
        let title = format!("{} indentation, {}", law.name(), fmt_params(kind, &params));
        plot::indentation_figure(p, a.force, &title, &curve, &profiles, geometry.probe_radius)?;
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}

fn fmt_params(kind: LawKind, params: &[f64]) -> String {
    kind.param_names().iter().zip(params).map(|(n, v)| format!("{n} = {v:.6}")).collect::<Vec<_>>().join(", ")
}

/// With `--out`: writes the curve `(depth, membrane force)` as a recording
/// (the offset added, `time_s` if given), described by its law, parameters
/// and `source`.
fn write_recording(
    a: &IndentArgs,
    geometry: Geometry,
    curve: impl Iterator<Item = (f64, f64)>,
    time_s: Option<Vec<f64>>,
    kind: LawKind,
    params: &[f64],
    source: String,
) -> Result<()> {
    let Some(out) = &a.out else { return Ok(()) };
    let (depth, force): (Vec<f64>, Vec<f64>) = curve.map(|(d, f)| (d, f + a.offset())).unzip();
    let mut rec = Recording::new(geometry.probe_radius, geometry.clamp_radius, depth, force);
    rec.time_s = time_s;
    rec.set_meta("sample", format!("keyhole indent ({kind})"));
    rec.set_meta("law", kind.id());
    for (n, v) in kind.param_names().iter().zip(params) {
        rec.set_meta(if *n == "mu" { "mu_N_per_mm" } else { n }, v.to_string());
    }
    rec.set_meta("offset_N", a.offset().to_string());
    rec.set_meta("source", source);
    rec.write(out, a.force)?;
    eprintln!("wrote {}", out.display());
    Ok(())
}

/// `keyhole indent --engine mesh --hold-s T`: ramp and hold on the engine,
/// the capsule relaxing by the preset's `[viscoelastic]` Prony series
/// (elastic without one); the trace is written with a `time_s` column.
fn indent_hold(
    a: &IndentArgs,
    kind: LawKind,
    params: &[f64],
    preset: Option<&Preset>,
    geometry: Geometry,
    hold_s: f64,
) -> Result<()> {
    use keyhole::engine::viscous::Prony;
    use keyhole::rigs::hold::HoldProtocol;
    if a.plot.is_some() {
        bail!("--plot is not available with --hold-s (write the trace with --out)");
    }
    let law = kind.build(params)?;
    let prony = match preset.and_then(|p| p.viscoelastic.as_ref()) {
        Some(v) => Prony::from_preset(v)?,
        None => Prony::new(vec![], vec![])?,
    };
    let protocol = HoldProtocol { depth: a.max_depth, ramp_s: a.ramp_s, hold_s, dt: a.dt };
    let steps = ((a.ramp_s / a.dt).round().max(1.0) + (hold_s / a.dt).round()) as u64;
    let bar = Bar::counter(false, steps, "{bar:30} {pos}/{len} time steps ({elapsed})", None);
    let run = keyhole::rigs::hold::indent_hold(&law, geometry, a.resolution, protocol, &prony, Some(&bar))?;
    bar.finish_and_clear();
    say!(
        "# mesh engine hold ({} nodes, {} triangles, stuck contact), {} law, params {:?}, offset {} N, Prony g {:?} tau_s {:?}, cycle {}",
        run.nodes, run.elements, kind, params, a.offset(), prony.g, prony.tau, a.cycle
    );
    say!("{:>10} {:>10} {:>16} {:>16}", "t_s", "d_mm", "force_N", "elastic_N");
    for s in &run.samples {
        say!("{:>10.4} {:>10.4} {:>16.10} {:>16.10}", s.time, s.depth, s.force + a.offset(), s.elastic_force);
    }
    write_recording(
        a,
        geometry,
        run.samples.iter().map(|s| (s.depth, s.force)),
        Some(run.samples.iter().map(|s| s.time).collect()),
        kind,
        params,
        format!(
            "keyhole indent --engine mesh --resolution {} --hold-s {hold_s} --ramp-s {} --dt {} --cycle {}",
            a.resolution, a.ramp_s, a.dt, a.cycle
        ),
    )?;
    Ok(())
}

/// `keyhole indent --engine mesh`: the clamped patch on the finite-element
/// engine, printed beside the axisymmetric reference.
fn indent_mesh(a: &IndentArgs, kind: LawKind, params: &[f64], geometry: Geometry, depths: &[f64]) -> Result<()> {
    let law = kind.build(params)?;
    let quarter: Vec<f64> = [0.25, 0.5, 0.75, 1.0]
        .iter()
        .map(|f| {
            let t = f * a.max_depth;
            *depths.iter().min_by(|x, y| (*x - t).abs().total_cmp(&(*y - t).abs())).expect("depths")
        })
        .collect();
    let bar = Bar::counter(false, depths.len() as u64, "{bar:30} {pos}/{len} depths ({elapsed})", None);
    let run = match a.contact {
        Contact::Stuck => {
            keyhole::rigs::patch::indent_stuck(&law, geometry, a.resolution, depths, &quarter, Some(&bar))?
        }
        Contact::Sliding => keyhole::rigs::patch::indent_sliding(&law, geometry, a.resolution, depths, Some(&bar))?,
    };
    bar.finish_and_clear();
    let contact = match a.contact {
        Contact::Stuck => "stuck",
        Contact::Sliding => "sliding",
    };
    let reference = IndentationSolver::new(&law, geometry, SolverOptions::default())?.solve_curve(depths)?;
    say!(
        "# mesh engine ({} nodes, {} triangles, {contact} contact), {} law, params {:?}, offset {} N",
        run.mesh.vertices.len(),
        run.mesh.triangles.len(),
        kind,
        params,
        a.offset()
    );
    say!(
        "{:>10} {:>16} {:>16} {:>16} {:>12} {:>6}",
        "d_mm",
        "force_N",
        "membrane_N",
        "axisym_N",
        "rel_error",
        "newton"
    );
    for (p, r) in run.points.iter().zip(&reference) {
        say!(
            "{:>10.4} {:>16.10} {:>16.10} {:>16.10} {:>12.3e} {:>6}",
            p.depth,
            p.force + a.offset(),
            p.force,
            r.force,
            (p.force - r.force) / r.force,
            p.newton_iterations
        );
    }
    write_recording(
        a,
        geometry,
        run.points.iter().map(|p| (p.depth, p.force)),
        None,
        kind,
        params,
        format!("keyhole indent --engine mesh --resolution {} ({contact} contact)", a.resolution),
    )?;
    if let Some(p) = &a.plot {
        let curve: Vec<(f64, f64)> = std::iter::once((0.0, a.offset()))
            .chain(run.points.iter().map(|s| (s.depth, s.force + a.offset())))
            .collect();
        let profiles: Vec<ProfileCurve> = run
            .profiles
            .iter()
            .map(|(d, pts)| ProfileCurve {
                depth: *d,
                points: std::iter::once((0.0, *d)).chain(pts.iter().copied()).collect(),
            })
            .collect();
        let title = format!("mesh engine, {} law, {}, resolution {}", kind, fmt_params(kind, params), a.resolution);
        plot::indentation_figure(p, a.force, &title, &curve, &profiles, geometry.probe_radius)?;
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}
