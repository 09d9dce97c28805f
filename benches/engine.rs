//! Speed of the tissue engine:
//! * one backward-Euler step of the default spleen scene (surface-graded
//!   mesh, dt = 2 ms, ball probe in contact with friction, converged to
//!   1e-6 N) at three capsule resolutions, with the element loops on one
//!   thread and on two (`tissue::workers`);
//! * the quasi-static clamped-patch indentation;
//! * side by side, 20 steps of the stepped clamped-patch indentation
//!   (neo-Hookean, dt = 1 ms) on keyhole and on rapier3d's FEM soft bodies
//!   at about the same node count.
//!
//! Run with `cargo bench --bench engine`; `examples/engine_figures` prints
//! the same figures with iteration counts, time breakdown and accuracy.

use criterion::{criterion_group, criterion_main, Criterion};
use keyhole::engine::interior::Demiray3d;
use keyhole::engine::solver::NewtonOptions;
use keyhole::mechanics::material::{FungDemiray, NeoHookean};
use keyhole::mechanics::membrane::Geometry;
use keyhole::rigs::patch::{indent_stepped, indent_stuck, Ramp};
use keyhole::rigs::rapier_patch::indent_rapier;
use keyhole::sim::spleen::{Attachment, OrganBody, OscillatingProbe};
use std::time::Duration;

fn spleen_step(c: &mut Criterion) {
    let capsule = FungDemiray::new(0.174839, 2.68764).unwrap();
    let interior = Demiray3d::spleen_default();
    let attachment = Attachment::default();
    let mut group = c.benchmark_group("spleen_step_dt2ms");
    group.measurement_time(Duration::from_secs(6));
    for (frequency, threads) in [(8, 1), (10, 1), (12, 1), (8, 2), (10, 2), (12, 2)] {
        keyhole::engine::workers::set_threads(threads);
        let organ = OrganBody::graded_spleen(frequency, attachment).unwrap();
        let mut scene = OscillatingProbe::new(&organ, &capsule, interior, attachment).unwrap();
        let opts = NewtonOptions { force_tol: 1e-6, max_iterations: 30 };
        let name = format!(
            "graded_f{frequency}_{}tets_{}capsule_vertices_{threads}thread{}",
            organ.tets.tets.len(),
            organ.surface_nodes.len(),
            if threads > 1 { "s" } else { "" }
        );
        group.bench_function(name, |b| b.iter(|| scene.step(opts).unwrap()));
    }
    keyhole::engine::workers::set_threads(1);
    group.finish();
}

fn patch(c: &mut Criterion) {
    let law = FungDemiray::new(0.041384, 0.91093).unwrap();
    let depths: Vec<f64> = (1..=32).map(|i| 0.5 * i as f64).collect();
    let mut group = c.benchmark_group("patch_indentation_32_depths");
    group.sample_size(10);
    for resolution in [24, 40, 64] {
        group.bench_function(format!("resolution_{resolution}"), |b| {
            b.iter(|| indent_stuck(&law, Geometry::SEED_RIG, resolution, &depths, &[], None).unwrap())
        });
    }
    group.finish();
}

/// 20 steps of the stepped ramp (to 0.8 mm) on each engine, equal node
/// counts (keyhole's membrane annulus at 24 has 240 nodes, rapier's
/// two-layer annulus at 17 has 272).
fn patch_side_by_side(c: &mut Criterion) {
    let mu = 0.05;
    let law = NeoHookean::new(mu).unwrap();
    let ramp = Ramp { dt: 0.001, steps: 20, max_depth: 0.8, sample_depths: vec![] };
    let mut group = c.benchmark_group("stepped_patch_20_steps");
    group.sample_size(10);
    group.bench_function("keyhole_membrane_24", |b| {
        b.iter(|| indent_stepped(&law, Geometry::SEED_RIG, 24, &ramp, 1e-6).unwrap())
    });
    group.bench_function("rapier_fem_layer_17", |b| {
        b.iter(|| indent_rapier(mu, Geometry::SEED_RIG, 17, 0.5, &ramp, ramp.steps))
    });
    group.finish();
}

criterion_group!(benches, spleen_step, patch, patch_side_by_side);
criterion_main!(benches);
