//! Prints the real-time engine's figures:
//! 1. steps per second of the spleen scene (dt = 2 ms, a ball probe
//!    oscillating in contact) at three capsule resolutions of the default
//!    surface-graded mesh, with the element loops on one thread and on two
//!    (`tissue::workers`), and the uniform lattice for comparison, with the
//!    per-step convergence reached and where a step's time goes (contact
//!    with friction, coefficient 0.2), and the two HuBMAP reference spleens
//!    loaded and meshed as `keyhole --organ` does;
//! 2. the accuracy of the clamped-patch indentation against the
//!    axisymmetric solver at three mesh resolutions;
//! 3. keyhole and rapier3d's own FEM soft bodies side by side on the same
//!    stepped clamped-patch indentation (neo-Hookean in both).
//!
//! Run: `cargo run --release --example engine_figures` (add `quick` as an
//! argument to skip the slow rows, `default` to step only the default
//! spleen scene, `organs` for the default and the two reference spleens only, e.g. under a profiler; `contact=triangles` for contact on
//! points inside the capsule triangles too, `contact=edges` on the capsule
//! edge midpoints, the simulator's choice; `reuse=plain` to step without
//! the contact-aware factor reuse, `engine::solver`'s low-rank correction).

use keyhole::engine::factor::FactorKind;
use keyhole::engine::interior::Demiray3d;
use keyhole::engine::solver::NewtonOptions;
use keyhole::mechanics::material::{FungDemiray, NeoHookean};
use keyhole::mechanics::membrane::{Geometry, IndentationSolver, SolverOptions};
use keyhole::rigs::patch::{indent_stepped, indent_stuck, Ramp, SteppedRun};
use keyhole::rigs::rapier_patch::indent_rapier;
use keyhole::sim::organ_source::OrganSource;
use keyhole::sim::spleen::{Attachment, ContactSampling, OrganBody, OscillatingProbe};
use std::time::Instant;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// CPU time (s) this thread has used, from /proc (Linux; 10 ms ticks, so
/// only for runs of seconds). On the shared 2-core machine other jobs keep
/// the load far above 2, and wall-clock time then mostly measures waiting
/// for a core; the engine's step is single-threaded, so its CPU time is what
/// the step costs on a core of its own.
fn thread_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    let after = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = after.split_whitespace().collect();
    // Fields 14 and 15 of stat(5) (utime, stime) are 12 and 13 after the name.
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn spleen_row(label: &str, organ: &OrganBody, steps: usize) -> Res<()> {
    let capsule = FungDemiray::new(0.174839, 2.68764)?;
    let opts = NewtonOptions { force_tol: tolerance(), max_iterations: 30 };
    let mut scene = OscillatingProbe::new(organ, &capsule, Demiray3d::spleen_default(), Attachment::default())?;
    if let Some(kind) = factor_kind() {
        scene.system.set_factor_kind(kind);
    }
    // `reuse=plain`: no low-rank correction of reused factors for contact
    // changes (the engine before contact-aware reuse), for comparison.
    if std::env::args().any(|a| a == "reuse=plain") {
        scene.system.set_low_rank_correction(false);
    }
    let (mut iterations, mut worst) = (0usize, 0.0f64);
    let factorisations = scene.system.factorisations();
    scene.system.reset_timings();
    let started = Instant::now();
    let cpu_started = thread_cpu_seconds();
    for _ in 0..steps {
        let r = scene.step(opts)?;
        iterations += r.iterations;
        worst = worst.max(r.residual);
    }
    let elapsed = started.elapsed().as_secs_f64();
    let cpu = match (cpu_started, thread_cpu_seconds()) {
        (Some(a), Some(b)) if b > a => steps as f64 / (b - a),
        _ => f64::NAN,
    };
    let sys = &scene.system;
    let x = &scene.x;
    let tm = sys.timings();
    let per = |d: std::time::Duration| 1e3 * d.as_secs_f64() / steps as f64;
    let contacts = scene.contacts();
    println!(
        "{:>12} {:>6} {:>6} {:>6} {:>8.1} {:>8.1} {:>6.2} {:>6.3} {:>9.1e} {:>4} | {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>6.3} {:>5.1} {:>6.3} {:>5.1}",
        label,
        x.len(),
        organ.surface_nodes.len(),
        organ.tets.tets.len(),
        steps as f64 / elapsed,
        cpu,
        iterations as f64 / steps as f64,
        (sys.factorisations() - factorisations) as f64 / steps as f64,
        worst,
        contacts,
        1e3 * elapsed / steps as f64,
        per(tm.hessian),
        per(tm.factorise),
        per(tm.solve),
        per(tm.evaluate),
        tm.evaluations as f64 / steps as f64,
        per(tm.low_rank),
        if tm.corrected_solves > 0 { tm.correction_rank as f64 / tm.corrected_solves as f64 } else { 0.0 },
    );
    if let (true, Some((nnz, supernodal))) = (label == "default", sys.factor_size()) {
        println!(
            "{:>12} Cholesky factor: {} dofs, {} stored entries, {}",
            "",
            3 * x.len(),
            nnz,
            if supernodal { "supernodal" } else { "simplicial" }
        );
    }
    Ok(())
}

/// `factor=simplicial|supernodal` on the command line forces the Cholesky layout.
fn factor_kind() -> Option<FactorKind> {
    std::env::args().find_map(|a| match a.strip_prefix("factor=")? {
        "simplicial" => Some(FactorKind::Simplicial),
        "supernodal" => Some(FactorKind::Supernodal),
        _ => None,
    })
}

/// `contact=triangles` on the command line samples instrument contact inside
/// the capsule triangles too (`ContactSampling::Triangles`, the simulator's
/// choice); nodes only by default.
fn sampling() -> ContactSampling {
    if std::env::args().any(|a| a == "contact=triangles") {
        ContactSampling::Triangles
    } else if std::env::args().any(|a| a == "contact=edges") {
        ContactSampling::Edges
    } else {
        ContactSampling::Nodes
    }
}

/// The per-step force tolerance (N): `tol=…` on the command line, 1e-6 by default.
fn tolerance() -> f64 {
    std::env::args().find_map(|a| a.strip_prefix("tol=").and_then(|v| v.parse().ok())).unwrap_or(1e-6)
}

fn worst_error(samples: &[(f64, f64)], reference: &[(f64, f64)]) -> f64 {
    samples
        .iter()
        .filter(|(d, _)| *d >= 6.0 - 1e-9)
        .map(|&(d, f)| {
            let r = reference.iter().find(|(rd, _)| (rd - d).abs() < 1e-9).map(|p| p.1).unwrap_or(f64::NAN);
            ((f - r) / r).abs()
        })
        .fold(0.0, f64::max)
}

fn stepped_row(engine: &str, run: &SteppedRun, reference: &[(f64, f64)]) {
    let at = |d: f64| run.samples.iter().find(|s| (s.0 - d).abs() < 1e-9).map(|s| s.1).unwrap_or(f64::NAN);
    println!(
        "{:>22} {:>6} {:>6} {:>9.1} {:>10} {:>9.4} {:>9.4} {:>9.4}",
        engine,
        run.nodes,
        run.elements,
        run.steps_per_second(),
        if run.samples.is_empty() {
            format!("({} st)", run.steps)
        } else {
            format!("{:.3e}", worst_error(&run.samples, reference))
        },
        at(6.0),
        at(10.0),
        at(16.0),
    );
}

fn main() -> Res<()> {
    let quick = std::env::args().any(|a| a == "quick");
    if let Some(n) = std::env::args().find_map(|a| a.strip_prefix("threads=").and_then(|v| v.parse().ok())) {
        keyhole::engine::workers::set_threads(n);
    }
    let attachment = Attachment::default();
    println!(
        "1. spleen scene, dt = 2 ms, ball probe (r = 10 mm) oscillating 2 ± 1.5 mm at 1 Hz, Newton to {:.0e} N \
         (max free nodal force)",
        tolerance()
    );
    println!(
        "{:>12} {:>6} {:>6} {:>6} {:>8} {:>8} {:>6} {:>6} {:>9} {:>4} | {:>6} {:>6} {:>6} {:>6} {:>6} {:>5} {:>6} {:>5}",
        "mesh",
        "nodes",
        "caps_v",
        "tets",
        "steps/s",
        "cpu_st/s",
        "newt",
        "fact",
        "max_res_N",
        "cont",
        "ms/st",
        "hess",
        "fact",
        "solve",
        "eval",
        "evals",
        "lowrk",
        "rank"
    );
    println!(
        "   (steps/s: wall clock; cpu_st/s: per CPU second of the stepping thread (with 2 threads the helper's \
         time is not counted); ms/st and breakdown: wall; lowrk: the low-rank contact correction of reused \
         factors, rank: its mean rank where applied)"
    );
    let steps = if quick { 200 } else { 1000 };
    if std::env::args().any(|a| a == "default") {
        // Only the default scene, for profiling.
        let organ = OrganBody::default_spleen(attachment)?.with_contact_sampling(sampling());
        return spleen_row("default", &organ, 5 * steps);
    }
    let organs_only = std::env::args().any(|a| a == "organs");
    if organs_only {
        let organ = OrganBody::default_spleen(attachment)?.with_contact_sampling(sampling());
        spleen_row("default", &organ, steps)?;
    }
    let chosen = keyhole::engine::workers::threads();
    for threads in if organs_only { vec![] } else { vec![1, 2] } {
        keyhole::engine::workers::set_threads(threads);
        for f in [8, 10, 12] {
            let organ = OrganBody::graded_spleen(f, attachment)?.with_contact_sampling(sampling());
            spleen_row(&format!("f={f} {threads}thr"), &organ, steps)?;
        }
    }
    keyhole::engine::workers::set_threads(chosen);
    // A patient's organ: the HuBMAP reference spleens (../shared/assets/spleen/),
    // loaded and meshed as `keyhole --organ FILE` does (surface-graded), beside the default.
    for file in ["male-closed.obj", "female-closed.obj"] {
        let path = std::path::Path::new("../shared/assets/spleen").join(file);
        if !path.exists() {
            println!("{:>12} ({} not found: skipped)", file, path.display());
            continue;
        }
        let source = OrganSource { file: Some(path), ..OrganSource::default() };
        let organ = source.build(4, 8.0, attachment)?.with_contact_sampling(sampling());
        spleen_row(file.trim_end_matches("-closed.obj"), &organ, steps)?;
    }
    if organs_only {
        return Ok(());
    }
    if !quick {
        for spacing in [8.0, 6.0] {
            let organ = OrganBody::bundled_spleen(5, spacing, attachment)?.with_contact_sampling(sampling());
            spleen_row(&format!("lattice {spacing}mm"), &organ, steps / 2)?;
        }
    }

    println!();
    println!("2. clamped-patch indentation (stuck contact, quasi-static) vs the axisymmetric solver, d = 0.5 … 16 mm");
    println!("{:>10} {:>7} {:>16} {:>12}", "resolution", "nodes", "worst_err_6-16mm", "solve_s");
    let law = FungDemiray::new(0.041384, 0.91093)?;
    let depths: Vec<f64> = (1..=32).map(|i| 0.5 * i as f64).collect();
    let reference = IndentationSolver::new(&law, Geometry::SEED_RIG, SolverOptions::default())?.solve_curve(&depths)?;
    for resolution in [24, 40, 64] {
        let started = Instant::now();
        let run = indent_stuck(&law, Geometry::SEED_RIG, resolution, &depths, &[], None)?;
        let secs = started.elapsed().as_secs_f64();
        let worst = run
            .points
            .iter()
            .zip(&reference)
            .filter(|(p, _)| p.depth >= 6.0)
            .map(|(p, r)| ((p.force - r.force) / r.force).abs())
            .fold(0.0, f64::max);
        println!("{:>10} {:>7} {:>16.3e} {:>12.3}", resolution, run.mesh.vertices.len(), worst, secs);
    }

    println!();
    let mu = 0.05;
    let nh = NeoHookean::new(mu)?;
    let ramp = Ramp { dt: 0.001, steps: 400, max_depth: 16.0, sample_depths: (6..=16).map(f64::from).collect() };
    println!(
        "3. stepped clamped-patch indentation, neo-Hookean mu = {mu} N/mm, stuck probe, ramp 0 → 16 mm in {} steps of \
         dt = {} ms; force error vs the axisymmetric solver over d = 6 … 16 mm",
        ramp.steps,
        1e3 * ramp.dt
    );
    let reference: Vec<(f64, f64)> = IndentationSolver::new(&nh, Geometry::SEED_RIG, SolverOptions::default())?
        .solve_curve(&ramp.sample_depths)?
        .iter()
        .map(|s| (s.depth, s.force))
        .collect();
    println!(
        "{:>22} {:>6} {:>6} {:>9} {:>10} {:>9} {:>9} {:>9}",
        "engine", "nodes", "elems", "steps/s", "worst_err", "F(6)_N", "F(10)_N", "F(16)_N"
    );
    println!(
        "{:>22} {:>6} {:>6} {:>9} {:>10} {:>9.4} {:>9.4} {:>9.4}",
        "axisymmetric", "", "", "", "", reference[0].1, reference[4].1, reference[10].1
    );
    // Equal node counts: keyhole's membrane annulus at n against rapier's
    // two-layer annulus at about n / √2.
    // rapier's finer layer steps too slowly for the whole ramp here: its
    // speed is taken over the first steps only (no force error then).
    for (k_res, r_res, r_steps) in [(24, 17, ramp.steps), (40, 28, if quick { 10 } else { 40 })] {
        let run = indent_stepped(&nh, Geometry::SEED_RIG, k_res, &ramp, 1e-6)?;
        stepped_row(&format!("keyhole membrane {k_res}"), &run, &reference);
        let run = indent_rapier(mu, Geometry::SEED_RIG, r_res, 0.5, &ramp, r_steps);
        stepped_row(&format!("rapier FEM layer {r_res}"), &run, &reference);
    }
    Ok(())
}
