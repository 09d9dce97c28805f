//! Speed targets of the mechanics core (issue: one force–displacement curve
//! of 40 depths, 6–16 mm, at 1e-6 relative accuracy in ≤ 5 ms; a full fit of
//! a 150-point recording in ≤ 1 s). Run with `cargo bench --bench mechanics`.
//! Besides criterion's timings, each benchmark prints the accuracy it reached
//! so that speed and accuracy are read together.

use criterion::{criterion_group, criterion_main, Criterion};
use keyhole::identify::fit::{self, Subset};
use keyhole::mechanics::material::{FungDemiray, LawKind};
use keyhole::mechanics::membrane::{Geometry, IndentationSolver, SolverOptions};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use std::hint::black_box;
use std::time::Duration;

const SAMPLES: [(&str, f64, f64, f64); 3] = [
    ("cap1", 0.174839, 2.68764, -0.137631),
    ("cap2", 0.041384, 0.91093, -0.128896),
    ("cap3", 0.019192, 1.05071, -0.051323),
];

/// The tolerance used for the "1e-6 relative accuracy" target: chosen so the
/// measured worst error over the curve is below 1e-6 (printed below).
const CURVE_RTOL: f64 = 1e-8;

fn depths_6_16() -> Vec<f64> {
    (0..40).map(|i| 6.0 + 10.0 * i as f64 / 39.0).collect()
}

fn curve(c: &mut Criterion) {
    let d = depths_6_16();
    let mut group = c.benchmark_group("indentation_curve_40_depths_6_16mm");
    for (name, mu, gamma, _) in SAMPLES {
        let law = FungDemiray::new(mu, gamma).unwrap();
        let fast = IndentationSolver::new(&law, Geometry::SEED_RIG, SolverOptions::with_rtol(CURVE_RTOL)).unwrap();
        let exact = IndentationSolver::new(&law, Geometry::SEED_RIG, SolverOptions::with_rtol(1e-12)).unwrap();
        let f = fast.solve_curve(&d).unwrap();
        let e = exact.solve_curve(&d).unwrap();
        let worst = f.iter().zip(&e).map(|(a, b)| ((a.force - b.force) / b.force).abs()).fold(0.0, f64::max);
        println!(
            "{name}: rtol {CURVE_RTOL:e}, worst relative force error over the 40 depths {worst:.2e} (target 1e-6)"
        );
        group.bench_function(name, |b| b.iter(|| fast.solve_curve(black_box(&d)).unwrap()));
    }
    group.finish();
}

fn fit_150(c: &mut Criterion) {
    let mut group = c.benchmark_group("fit_150_point_recording");
    group.sample_size(10).measurement_time(Duration::from_secs(8));
    for (k, (name, mu, gamma, offset)) in SAMPLES.into_iter().enumerate() {
        let d: Vec<f64> = (1..=150).map(|i| 16.0 * i as f64 / 150.0).collect();
        let clean = fit::indentation_curve(
            LawKind::FungDemiray,
            &[mu, gamma],
            offset,
            Geometry::SEED_RIG,
            &d,
            SolverOptions::with_rtol(1e-12),
        )
        .unwrap();
        let fmax = clean.iter().copied().fold(0.0, f64::max);
        let mut rng = rand::rngs::StdRng::seed_from_u64(k as u64 + 7);
        let noise = Normal::new(0.0, 0.005 * fmax).unwrap();
        let f: Vec<f64> = clean.iter().map(|v| v + noise.sample(&mut rng)).collect();
        let run = || {
            fit::fit_indentation(
                LawKind::FungDemiray,
                Geometry::SEED_RIG,
                &d,
                &f,
                Subset::All,
                SolverOptions::with_rtol(1e-8),
                None,
            )
            .unwrap()
        };
        let (r, _) = run();
        println!(
            "{name}: fitted mu {:.6} (true {mu}), gamma {:.5} (true {gamma}), {} LM evaluations",
            r.values[0], r.values[1], r.evaluations
        );
        group.bench_function(name, |b| b.iter(|| black_box(run())));
    }
    group.finish();
}

criterion_group!(benches, curve, fit_150);
criterion_main!(benches);
