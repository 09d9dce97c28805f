//! Speed of the tissue engine: one backward-Euler step of the bundled spleen
//! (dt = 2 ms, ball probe in contact, converged to 1e-6 N) at three lattice
//! spacings, and the quasi-static clamped-patch indentation. Run with
//! `cargo bench --bench engine`; `examples/engine_figures` prints the same
//! figures with iteration counts and accuracy.

use criterion::{criterion_group, criterion_main, Criterion};
use glam::DVec3;
use keyhole::instrument::{instrument_set, Instrument, TipShape, TrocarPose};
use keyhole::material::FungDemiray;
use keyhole::membrane::Geometry;
use keyhole::scene::patch::indent_stuck;
use keyhole::scene::spleen::{self, Attachment, Organ};
use keyhole::tissue::interior::Demiray3d;
use keyhole::tissue::solver::NewtonOptions;
use std::time::Duration;

fn spleen_step(c: &mut Criterion) {
    let capsule = FungDemiray::new(0.174839, 2.68764).unwrap();
    let interior = Demiray3d::spleen_default();
    let attachment = Attachment::default();
    let mut group = c.benchmark_group("spleen_step_dt2ms");
    group.measurement_time(Duration::from_secs(6));
    for spacing in [10.0, 8.0, 6.0] {
        let organ = Organ::bundled_spleen(5, spacing, attachment).unwrap();
        let rest = organ.tets.vertices.clone();
        let top = organ.top_node_near(0.0, 0.0, spacing).unwrap();
        let p = DVec3::from_array(rest[top]);
        let probe_at =
            |depth: f64| Instrument { shape: TipShape::BallProbe { radius: 10.0 }, pose: TrocarPose::above(p, depth) };
        let set = instrument_set(vec![probe_at(2.0)]);
        let k = spleen::contact_stiffness(&capsule);
        let mut sys = spleen::system(&organ, &capsule, interior, attachment, set.clone(), k, None, vec![]).unwrap();
        let mut x = rest.clone();
        sys.equilibrate(&mut x, NewtonOptions { force_tol: 1e-6, max_iterations: 100 }).unwrap();
        let mut v = vec![[0.0; 3]; x.len()];
        let opts = NewtonOptions { force_tol: 1e-6, max_iterations: 30 };
        let mut t = 0.0;
        let name = format!("{spacing}mm_{}tets_{}capsule_vertices", organ.tets.tets.len(), organ.surface_nodes.len());
        group.bench_function(name, |b| {
            b.iter(|| {
                t += 0.002;
                *set.write().unwrap() = vec![probe_at(2.0 + 1.5 * (2.0 * std::f64::consts::PI * t).sin())];
                sys.step(&mut x, &mut v, &organ.mass, 0.002, [0.0; 3], 5.0, opts).unwrap()
            })
        });
    }
    group.finish();
}

fn patch(c: &mut Criterion) {
    let law = FungDemiray::new(0.041384, 0.91093).unwrap();
    let depths: Vec<f64> = (1..=32).map(|i| 0.5 * i as f64).collect();
    let mut group = c.benchmark_group("patch_indentation_32_depths");
    group.sample_size(10);
    for resolution in [24, 40, 64] {
        group.bench_function(format!("resolution_{resolution}"), |b| {
            b.iter(|| indent_stuck(&law, Geometry::SEED_RIG, resolution, &depths, &[]).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, spleen_step, patch);
criterion_main!(benches);
