//! The bulk-indentation model against the engine (issue 15 § 2): a rigid
//! sphere pressed into a neo-Hookean, nearly incompressible specimen on the
//! axisymmetric ring mesh of `keyhole::rigs::bulk`.
//!
//! - On a thick specimen (h = 20 R, 32 elements per radius) the engine
//!   approaches Hertz as the depth falls: 5.0 % below it at d/R = 0.2,
//!   2.0 % at 0.05; the model the fitter uses is Hertz to 1 % at
//!   d/R ≤ 1e-3.
//! - At d/R = 0.3 and 0.6 on a specimen of thickness 5 R (a geometry the
//!   large-deformation table was not made from; 16 elements per radius)
//!   the small-strain model overestimates the engine's force by 8.2 % and
//!   15.8 %; the model the fitter uses, by 0.7 % and 1.9 %.
//! - An engine curve, written as a recording, fits back to its modulus
//!   within 2 % through `keyhole fit`.
//!
//! 16 elements per radius are within 0.3 % of the converged force at
//! d/R ≥ 0.1; the refinement study, to 64 per radius, is `cargo run
//! --release --no-default-features --example bulk_engine`.

mod common;

use keyhole::io::recording::{Base, BulkRig, BulkShape, Recording};
use keyhole::mechanics::bulk::{self, hertz_sphere, Base as MBase, BulkGeometry, Indenter};
use keyhole::rigs::bulk::{BulkIndentation, BulkPoint, BulkRigOptions};
use std::sync::OnceLock;

const MU: f64 = 1.0e-3;

fn sphere(h: f64) -> BulkGeometry {
    BulkGeometry { indenter: Indenter::Sphere, radius_mm: 1.0, thickness_mm: Some(h), base: MBase::Bonded }
}

/// The engine on h = 5 R, bonded, from d/R = 0.025 to 0.6 in steps of 0.025.
fn five_radii() -> &'static Vec<BulkPoint> {
    static RUN: OnceLock<Vec<BulkPoint>> = OnceLock::new();
    RUN.get_or_init(|| {
        let mut rig = BulkIndentation::new(BulkRigOptions::sphere(1.0, 5.0, MBase::Bonded, MU, 16).unwrap()).unwrap();
        let depths: Vec<f64> = (1..=24).map(|k| 0.025 * f64::from(k)).collect();
        rig.indent(&depths, 0.025).unwrap()
    })
}

fn at(points: &[BulkPoint], d: f64) -> BulkPoint {
    *points.iter().find(|p| (p.depth_mm - d).abs() < 1e-9).expect("depth in the run")
}

#[test]
fn the_engine_tends_to_hertz_as_the_depth_falls_on_a_thick_specimen() {
    // h = 20 R; the uniform mesh covers the contact to d/R = 0.2 only.
    let mut o = BulkRigOptions::sphere(1.0, 20.0, MBase::Bonded, MU, 32).unwrap();
    o.fine_extent_mm = 0.6;
    let mut rig = BulkIndentation::new(o).unwrap();
    let points = rig.indent(&[0.05, 0.1, 0.2], 0.025).unwrap();
    let mut last = 0.0;
    for p in points.iter().rev() {
        let small = bulk::force_small_strain(&sphere(20.0), 3.0 * MU, p.depth_mm);
        let off = p.force_n / small - 1.0;
        println!(
            "d/R {:.2}: engine {:.4e} N, Hertz × thickness {small:.4e} N, {:+.2} %",
            p.depth_mm,
            p.force_n,
            100.0 * off
        );
        assert!(off < 0.0 && off.abs() < 0.06, "d/R {}: {off}", p.depth_mm);
        if last != 0.0 {
            assert!(off.abs() < last, "the gap to Hertz must shrink with depth: {off} after {last}");
        }
        last = off.abs();
        // The base carries the load: the solve is in equilibrium.
        assert!((p.base_reaction_n - p.force_n).abs() < 1e-3 * p.force_n, "{p:?}");
    }
    assert!(last < 0.03, "d/R 0.05: {last} off Hertz");
    // The model the fitter uses is Hertz in the limit.
    for d_over_r in [1e-3, 1e-4] {
        let g = BulkGeometry { thickness_mm: None, ..sphere(1.0) };
        let ratio = bulk::force(&g, 3.0 * MU, d_over_r) / hertz_sphere(3.0 * MU, 1.0, d_over_r);
        assert!((ratio - 1.0).abs() < 0.01, "d/R {d_over_r}: {ratio}");
    }
}

#[test]
fn the_model_agrees_with_the_engine_at_d_over_r_0_3_and_0_6() {
    let g = sphere(5.0);
    for (d, small_over) in [(0.3, (0.05, 0.11)), (0.6, (0.12, 0.20))] {
        let p = at(five_radii(), d);
        let small = bulk::force_small_strain(&g, 3.0 * MU, d);
        let model = bulk::force(&g, 3.0 * MU, d);
        let (es, em) = (small / p.force_n - 1.0, model / p.force_n - 1.0);
        println!("d/R {d}: engine {:.4e} N, small-strain {:+.2} %, model {:+.2} %", p.force_n, 100.0 * es, 100.0 * em);
        assert!(es > small_over.0 && es < small_over.1, "d/R {d}: small-strain off by {es}");
        assert!(em.abs() < 0.025, "d/R {d}: the model is {em} off the engine");
    }
}

#[test]
fn refining_the_mesh_changes_the_force_little() {
    let mut coarse = BulkIndentation::new(BulkRigOptions::sphere(1.0, 5.0, MBase::Bonded, MU, 8).unwrap()).unwrap();
    let c = coarse.indent(&[0.3, 0.6], 0.025).unwrap();
    for (k, d) in [0.3, 0.6].into_iter().enumerate() {
        let fine = at(five_radii(), d).force_n;
        let change = c[k].force_n / fine - 1.0;
        assert!(change.abs() < 0.01, "d/R {d}: 8 → 16 per radius changes the force by {change}");
    }
}

#[test]
fn an_engine_curve_fits_back_to_its_modulus_through_the_command_line() {
    let points = five_radii();
    let mut d = vec![0.0];
    let mut f = vec![0.0];
    for (i, p) in points.iter().enumerate() {
        d.push(p.depth_mm);
        // Load-cell noise of 0.2 % of the peak, deterministic.
        f.push(p.force_n + 5e-6 * (((i * 37) % 11) as f64 / 5.0 - 1.0));
    }
    let rig = BulkRig {
        shape: BulkShape::Sphere,
        indenter_radius_mm: 1.0,
        specimen_thickness_mm: Some(5.0),
        base: Base::Bonded,
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("engine.csv");
    Recording::new_bulk(rig, d.clone(), f.clone()).write(&path, false).unwrap();
    let out = common::keyhole(&["fit", path.to_str().unwrap(), "--json"]);
    assert!(out.status.success(), "{}", common::stderr(&out));
    let v: serde_json::Value = serde_json::from_str(&common::stdout(&out)).unwrap();
    let e = v["params"]["E_MPa"].as_f64().unwrap();
    assert!((e / (3.0 * MU) - 1.0).abs() < 0.02, "E = {e} MPa, engine 3 μ = {}: {v}", 3.0 * MU);
    // The small-strain model alone misses by more than the 2 % asked.
    let x: Vec<f64> = d.iter().map(|&di| bulk::force_small_strain(&sphere(5.0), 1.0, di)).collect();
    let sxy: f64 = x.iter().zip(&f).map(|(a, b)| a * b).sum();
    let sxx: f64 = x.iter().map(|a| a * a).sum();
    let e_small = sxy / sxx;
    println!("E fitted {e:.5e} MPa, small-strain alone {e_small:.5e} MPa, engine {:.5e} MPa", 3.0 * MU);
    assert!(e_small / (3.0 * MU) - 1.0 < -0.02, "small-strain fit {e_small}");
}
