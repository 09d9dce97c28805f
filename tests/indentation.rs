//! The probe-indentation solver against the independent reference solver
//! (`../shared/data/reference-indentation/`), under tolerance refinement and
//! in its analytic limits.

mod common;
use common::*;
use keyhole::mechanics::material::{FungDemiray, LawKind, MooneyRivlin, NeoHookean};
use keyhole::mechanics::membrane::{Geometry, IndentationSolver, SolveError, SolverOptions};

fn fd(mu: f64, gamma: f64) -> FungDemiray {
    FungDemiray::new(mu, gamma).unwrap()
}

#[test]
fn membrane_force_matches_reference_curves_at_every_depth_from_2mm() {
    for (name, mu, gamma, offset) in SAMPLES {
        let (meta, header, rows) = read_table(&reference(&format!("{name}.csv")));
        assert_eq!(header, ["displacement_mm", "force_N"]);
        assert_eq!(meta_f64(&meta, "offset_N"), offset);
        let law = fd(mu, gamma);
        let solver = IndentationSolver::new(&law, Geometry::SEED_RIG, SolverOptions::default()).unwrap();
        let depths: Vec<f64> = rows.iter().map(|r| r[0]).collect();
        let sols = solver.solve_curve(&depths).unwrap();
        let mut worst: f64 = 0.0;
        for (row, s) in rows.iter().zip(&sols) {
            let reference = row[1] - offset;
            let rel = (s.force - reference).abs() / reference.abs();
            if row[0] >= 2.0 {
                worst = worst.max(rel);
            }
            // Issue requirement is 1e-4; the solver does far better at its default tolerance.
            assert!(row[0] < 2.0 || rel < 1e-7, "{name} d = {}: {} vs {} (rel {rel:e})", row[0], s.force, reference);
        }
        eprintln!("{name}: worst relative error for d >= 2 mm: {worst:.2e}");
    }
}

#[test]
fn speed_setting_still_meets_the_1e4_requirement() {
    for (name, mu, gamma, offset) in SAMPLES {
        let (_, _, rows) = read_table(&reference(&format!("{name}.csv")));
        let law = fd(mu, gamma);
        let solver = IndentationSolver::new(&law, Geometry::SEED_RIG, SolverOptions::with_rtol(1e-6)).unwrap();
        let depths: Vec<f64> = rows.iter().map(|r| r[0]).filter(|&d| d >= 2.0).collect();
        for (d, s) in depths.iter().zip(solver.solve_curve(&depths).unwrap()) {
            let reference = rows.iter().find(|r| r[0] == *d).unwrap()[1] - offset;
            assert!((s.force - reference).abs() < 1e-4 * reference, "{name} d = {d}");
        }
    }
}

#[test]
fn profiles_match_reference_profiles() {
    for (name, mu, gamma, _) in SAMPLES {
        for d in [6, 10, 14] {
            let (meta, header, rows) = read_table(&reference(&format!("{name}-profile-d{d}.csv")));
            assert_eq!(header[0], "R_mm");
            let law = fd(mu, gamma);
            let solver = IndentationSolver::new(&law, Geometry::SEED_RIG, SolverOptions::default()).unwrap();
            let sol = solver.solve(d as f64).unwrap();
            assert!((sol.lambda - meta_f64(&meta, "Lambda_N")).abs() < 1e-8 * sol.lambda.abs());
            assert!((sol.eta_probe - meta_f64(&meta, "eta_at_probe_rad")).abs() < 1e-8);
            assert!((sol.lambda1_probe - meta_f64(&meta, "lambda1_at_probe")).abs() < 1e-8);
            let radii: Vec<f64> = rows.iter().map(|r| r[0]).collect();
            let prof = solver.profile(&sol, &radii).unwrap();
            // Tolerance relative to each column's magnitude over the profile.
            let scale: Vec<f64> = (0..7).map(|k| rows.iter().map(|r| r[k].abs()).fold(0.0, f64::max)).collect();
            for (row, p) in rows.iter().zip(&prof) {
                let got = [p.big_r, p.r, p.z, p.lambda1, p.lambda2, p.t1, p.t2];
                for k in 0..7 {
                    let tol = 1e-7 * scale[k];
                    assert!(
                        (got[k] - row[k]).abs() < tol,
                        "{name} d={d} R={} column {}: {} vs {}",
                        row[0],
                        header[k],
                        got[k],
                        row[k]
                    );
                }
            }
            // Boundary conditions (4.2)-(4.3) hold at the ends.
            let (first, last) = (prof[0], prof[prof.len() - 1]);
            assert!((first.r - 2.25).abs() < 1e-12 && (first.z - d as f64).abs() < 1e-12);
            assert!((last.r - 22.35).abs() < 1e-6 && last.z.abs() < 1e-6, "{last:?}");
        }
    }
}

#[test]
fn force_converges_as_the_tolerance_tightens() {
    let (name, mu, gamma, offset) = SAMPLES[1];
    let (_, _, rows) = read_table(&reference(&format!("{name}.csv")));
    let depths = [2.0, 6.0, 10.0, 14.0, 16.0];
    let reference: Vec<f64> = depths.iter().map(|d| rows.iter().find(|r| r[0] == *d).unwrap()[1] - offset).collect();
    let law = fd(mu, gamma);
    let mut errors = vec![];
    for rtol in [1e-4, 1e-6, 1e-8, 1e-10] {
        let solver = IndentationSolver::new(&law, Geometry::SEED_RIG, SolverOptions::with_rtol(rtol)).unwrap();
        let sols = solver.solve_curve(&depths).unwrap();
        let err = sols.iter().zip(&reference).map(|(s, r)| ((s.force - r) / r).abs()).fold(0.0, f64::max);
        eprintln!("rtol {rtol:e}: max relative force error {err:.3e}");
        errors.push(err);
    }
    for w in errors.windows(2) {
        assert!(w[1] < w[0] || w[1] < 1e-10, "error does not shrink with tolerance: {errors:?}");
    }
    assert!(errors[3] < 1e-8, "{errors:?}");
}

#[test]
fn small_depth_is_the_foppl_limit_f_proportional_to_d_cubed() {
    for (_, mu, gamma, _) in SAMPLES {
        let law = fd(mu, gamma);
        let solver = IndentationSolver::new(&law, Geometry::SEED_RIG, SolverOptions::default()).unwrap();
        let d = [0.005, 0.01, 0.02];
        let f: Vec<f64> = solver.solve_curve(&d).unwrap().iter().map(|s| s.force).collect();
        for k in 0..2 {
            let exponent = (f[k + 1] / f[k]).ln() / (d[k + 1] / d[k]).ln();
            assert!((exponent - 3.0).abs() < 1e-4, "exponent {exponent}");
        }
        // The reference solver's limit f/(μd³) → 0.01525762, the same for every γ.
        let c = f[0] / (mu * d[0].powi(3));
        assert!((c - 0.01525762).abs() < 2e-7, "f/(mu d^3) = {c}");
    }
}

#[test]
fn small_gamma_is_neo_hookean_and_other_laws_match_reference_energy_method() {
    let g = Geometry::SEED_RIG;
    let o = SolverOptions::default();
    let depths = [2.0, 6.0, 10.0, 14.0];
    let nh = NeoHookean::new(0.04).unwrap();
    let f_nh = IndentationSolver::new(&nh, g, o).unwrap().solve_curve(&depths).unwrap();
    let f_fd = IndentationSolver::new(&fd(0.04, 1e-6), g, o).unwrap().solve_curve(&depths).unwrap();
    for (a, b) in f_nh.iter().zip(&f_fd) {
        // Relative difference ∝ γ (reference: 4e-7 at γ = 1e-6, d = 14).
        assert!(((a.force - b.force) / a.force).abs() < 1e-6);
    }
    // Reference solver, section D of verification.txt (C1 = 0.02 → μ = 0.04).
    let nh_ref = [4.803686698851e-03, 1.144756323493e-01, 4.230972337703e-01, 8.722406084099e-01];
    let mr_ref = [5.762952717682e-03, 1.370881574703e-01, 5.054446474572e-01, 1.039949628074e+00];
    let mr = MooneyRivlin::new(0.04, 0.2).unwrap();
    let f_mr = IndentationSolver::new(&mr, g, o).unwrap().solve_curve(&depths).unwrap();
    for k in 0..4 {
        assert!(((f_nh[k].force - nh_ref[k]) / nh_ref[k]).abs() < 1e-8, "neo-Hookean d={}", depths[k]);
        assert!(((f_mr[k].force - mr_ref[k]) / mr_ref[k]).abs() < 1e-8, "Mooney-Rivlin d={}", depths[k]);
    }
    // Every law of the trait works through the enum too.
    for kind in [LawKind::FungDemiray, LawKind::MooneyRivlin, LawKind::NeoHookean] {
        let p: Vec<f64> = match kind {
            LawKind::NeoHookean => vec![0.04],
            _ => vec![0.04, 0.5],
        };
        let law = kind.build(&p).unwrap();
        let s = IndentationSolver::new(&law, g, o).unwrap().solve(12.0).unwrap();
        assert!(s.force > 0.0 && s.force.is_finite());
    }
}

#[test]
fn depth_order_and_repeats_do_not_change_results() {
    let law = fd(0.041384, 0.91093);
    let solver = IndentationSolver::new(&law, Geometry::SEED_RIG, SolverOptions::default()).unwrap();
    let a = solver.solve_curve(&[14.0, 3.0, 8.0, 3.0, 0.0, -1.0]).unwrap();
    let b = solver.solve_curve(&[3.0, 8.0, 14.0]).unwrap();
    assert!((a[0].force - b[2].force).abs() < 1e-9 * b[2].force);
    assert!((a[1].force - b[0].force).abs() < 1e-9 * b[0].force);
    assert_eq!(a[1].force, a[3].force);
    assert_eq!(a[4].force, 0.0);
    assert_eq!(a[5].force, 0.0);
    // Other rigs work too.
    let small = IndentationSolver::new(&law, Geometry::new(1.0, 10.0).unwrap(), SolverOptions::default()).unwrap();
    assert!(small.solve(5.0).unwrap().force > 0.0);
}

#[test]
fn bad_input_gives_named_errors_not_panics() {
    let law = fd(0.1, 1.0);
    assert!(matches!(Geometry::new(22.35, 2.25), Err(SolveError::InvalidGeometry { .. })));
    assert!(matches!(Geometry::new(-1.0, 2.25), Err(SolveError::InvalidGeometry { .. })));
    assert!(matches!(
        IndentationSolver::new(&law, Geometry::SEED_RIG, SolverOptions::with_rtol(0.0)),
        Err(SolveError::InvalidTolerance { .. })
    ));
    let solver = IndentationSolver::new(&law, Geometry::SEED_RIG, SolverOptions::default()).unwrap();
    assert!(matches!(solver.solve(f64::NAN), Err(SolveError::InvalidDepth { .. })));
    // An absurdly stiffening law overflows: a clear error, not inf or NaN.
    let wild = fd(0.1, 3000.0);
    let solver = IndentationSolver::new(&wild, Geometry::SEED_RIG, SolverOptions::default()).unwrap();
    // The named error: the law's overflow, or the shooting giving up, at a
    // depth on the way to 16 mm (here: no convergence near 13 mm).
    match solver.solve(16.0) {
        Err(e @ (SolveError::NoConvergence { depth, .. } | SolveError::Material { depth, .. })) => {
            let msg = e.to_string();
            assert!(depth > 0.0 && depth <= 16.0, "{msg}");
            assert!(msg.contains("depth") && (msg.contains("overflows") || msg.contains("converge")), "{msg}");
        }
        Err(e) => panic!("γ = 3000 at 16 mm: the wrong error: {e:?}"),
        Ok(s) => panic!("γ = 3000 at 16 mm solved to force {} N instead of naming the overflow", s.force),
    }
}
