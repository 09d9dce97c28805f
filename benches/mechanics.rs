//! Speed targets of the mechanics core (issue: one force–displacement curve
//! of 40 depths, 6–16 mm, at 1e-6 relative accuracy in ≤ 5 ms; a full fit of
//! a 150-point recording in ≤ 1 s). Run with `cargo bench --bench mechanics`.
//! Besides criterion's timings, each benchmark prints the accuracy it reached
//! so that speed and accuracy are read together.

use criterion::{criterion_group, criterion_main, Criterion};
use keyhole::identify::fit::{self, Subset};
use keyhole::mechanics::material::{FungDemiray, LawKind};
use keyhole::mechanics::membrane::{Geometry, IndentationSolver, SolverOptions};
use std::hint::black_box;
use std::time::Duration;

/// The integration tests' helpers: the seed's samples and the noisy curve.
#[path = "../tests/common/mod.rs"]
mod common;
use common::SAMPLES;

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
        let (d, f) = common::noisy_curve(mu, gamma, offset, 150, 0.005, k as u64 + 7);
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
