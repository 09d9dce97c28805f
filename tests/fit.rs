//! The offline fitter: parameter recovery on synthetic noisy recordings, on
//! the shared reference curves, and the paper's M-point subset protocol.

mod common;
use common::*;
use keyhole::identify::fit::{self, Subset};
use keyhole::io::recording::Recording;
use keyhole::mechanics::material::LawKind;
use keyhole::mechanics::membrane::{Geometry, SolverOptions};

fn fit_all(d: &[f64], f: &[f64], subset: Subset) -> fit::FitResult {
    fit::fit_indentation(LawKind::FungDemiray, Geometry::SEED_RIG, d, f, subset, SolverOptions::with_rtol(1e-8), None)
        .unwrap()
        .0
}

#[test]
fn recovers_parameters_from_noisy_synthetic_recordings() {
    // The paper's three samples and two more across the range.
    let cases = [
        (0.174839, 2.68764, -0.137631),
        (0.041384, 0.91093, -0.128896),
        (0.019192, 1.05071, -0.051323),
        (0.08, 1.8, 0.02),
        (0.03, 4.0, -0.05),
    ];
    for (seed, (mu, gamma, offset)) in cases.into_iter().enumerate() {
        let (d, f) = noisy_curve(mu, gamma, offset, 150, 0.005, seed as u64 + 1);
        let r = fit_all(&d, &f, Subset::All);
        let (m, g) = (r.value("mu").unwrap(), r.value("gamma").unwrap());
        eprintln!(
            "true ({mu}, {gamma}, {offset}) fitted ({m:.6}, {g:.5}, {:.5}) se ({:.2e}, {:.2e}) rms {:.2e}",
            r.values[2], r.stderr[0], r.stderr[1], r.rms
        );
        assert!(((m - mu) / mu).abs() < 0.02, "mu {m} vs {mu}");
        assert!(((g - gamma) / gamma).abs() < 0.02, "gamma {g} vs {gamma}");
        // The reported uncertainty is honest: truth inside a few standard errors.
        assert!((m - mu).abs() < 4.0 * r.stderr[0] && (g - gamma).abs() < 4.0 * r.stderr[1]);
        let fmax = f.iter().copied().fold(0.0, f64::max);
        assert!((r.rms / (0.005 * fmax) - 1.0).abs() < 0.25, "rms {} vs noise {}", r.rms, 0.005 * fmax);
        assert_eq!(r.n_points, 150);
        assert!(r.ci95[0].0 < m && m < r.ci95[0].1);
        assert!((r.correlation[0][0] - 1.0).abs() < 1e-9 && r.correlation[0][1].abs() <= 1.0 + 1e-9);
    }
}

#[test]
fn recovers_the_reference_curves_parameters() {
    for (name, mu, gamma, offset) in SAMPLES {
        let rec = Recording::read(&reference(&format!("{name}.csv"))).unwrap();
        let r = fit_all(&rec.displacement_mm, &rec.force_n, Subset::All);
        let (m, g, e) = (r.values[0], r.values[1], r.values[2]);
        assert!(((m - mu) / mu).abs() < 1e-3, "{name}: mu {m} vs {mu}");
        assert!(((g - gamma) / gamma).abs() < 1e-3, "{name}: gamma {g} vs {gamma}");
        assert!((e - offset).abs() < 1e-3 * offset.abs(), "{name}: offset {e} vs {offset}");
        assert!(r.rms < 1e-6, "{name}: rms {}", r.rms);
    }
}

#[test]
fn paper_subsets_give_nearly_the_same_parameters() {
    // As in Section 4.3: ~150 points, d >= 6 mm, M = 5, 10, 20, 40. In the
    // paper's table the largest changes across M are 6% in μ (cap3:
    // 0.018397–0.019563) and 10% in γ (cap2: 0.87328–0.97231).
    let (mu, gamma, offset) = (0.041384, 0.91093, -0.128896);
    let (d, f) = noisy_curve(mu, gamma, offset, 150, 0.005, 42);
    let mut fitted = vec![];
    for m in [5, 10, 20, 40] {
        let (r, used) = fit::fit_indentation(
            LawKind::FungDemiray,
            Geometry::SEED_RIG,
            &d,
            &f,
            Subset::Paper { m, min_depth: 6.0 },
            SolverOptions::with_rtol(1e-8),
            None,
        )
        .unwrap();
        assert_eq!(used.len(), m);
        assert!(used.iter().all(|&i| d[i] >= 6.0));
        assert_eq!(*used.last().unwrap(), d.len() - 1, "d_M = d_max");
        eprintln!("M = {m}: mu {:.6} gamma {:.5} eps {:.5}", r.values[0], r.values[1], r.values[2]);
        // Each subset's fit is consistent with the truth within its own uncertainty.
        assert!((r.values[0] - mu).abs() < 3.0 * r.stderr[0] && (r.values[1] - gamma).abs() < 3.0 * r.stderr[1]);
        fitted.push((r.values[0], r.values[1]));
    }
    let spread = |k: usize| {
        let v: Vec<f64> = fitted.iter().map(|p| if k == 0 { p.0 } else { p.1 }).collect();
        let (lo, hi) = (v.iter().copied().fold(f64::MAX, f64::min), v.iter().copied().fold(f64::MIN, f64::max));
        (hi - lo) / hi
    };
    assert!(spread(0) < 0.07, "mu spread {}", spread(0));
    assert!(spread(1) < 0.13, "gamma spread {}", spread(1));
}

#[test]
fn other_laws_fit_too() {
    // A neo-Hookean recording fitted with Mooney–Rivlin finds β ≈ 0, and
    // with neo-Hookean recovers μ exactly.
    let d: Vec<f64> = (1..=40).map(|i| i as f64 * 0.4).collect();
    let f = fit::indentation_curve(
        LawKind::NeoHookean,
        &[0.05],
        0.01,
        Geometry::SEED_RIG,
        &d,
        SolverOptions::with_rtol(1e-12),
    )
    .unwrap();
    let fit_with = |law| {
        fit::fit_indentation(law, Geometry::SEED_RIG, &d, &f, Subset::All, SolverOptions::with_rtol(1e-9), None)
            .unwrap()
            .0
    };
    let r = fit_with(LawKind::NeoHookean);
    assert_eq!(r.names, ["mu", "offset_N"]);
    assert!((r.values[0] - 0.05).abs() < 1e-6 && (r.values[1] - 0.01).abs() < 1e-6);
    let r = fit_with(LawKind::MooneyRivlin);
    assert_eq!(r.names, ["mu", "beta", "offset_N"]);
    assert!((r.values[0] - 0.05).abs() < 1e-4 && r.values[1] < 1e-3, "{:?}", r.values);
}

#[test]
fn too_few_points_is_an_error() {
    let e = fit::fit_indentation(
        LawKind::FungDemiray,
        Geometry::SEED_RIG,
        &[1.0, 2.0, 3.0],
        &[0.1, 0.2, 0.3],
        Subset::All,
        SolverOptions::default(),
        None,
    )
    .unwrap_err();
    assert!(e.to_string().contains("need more points"), "{e}");
    let e = fit::fit_indentation(
        LawKind::FungDemiray,
        Geometry::SEED_RIG,
        &[1.0, 2.0, 3.0, 4.0, 5.0],
        &[0.1; 5],
        Subset::Paper { m: 5, min_depth: 6.0 },
        SolverOptions::default(),
        None,
    )
    .unwrap_err();
    assert!(e.to_string().contains("6 mm"), "{e}");
}
