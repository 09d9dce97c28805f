//! `keyhole diagnose` on bulk indentation (issue 15 § 2: `fit` and
//! `diagnose` serve the thick-specimen test): the elastic core is the bulk
//! model of `keyhole fit`, linear in Young's modulus, and the catalogue's
//! entries that apply to a specimen (relaxation, contact offset, rig
//! compliance, preconditioning, damage, drift) are tried on it.
//!
//! The curves here are made independently of the diagnosis's own
//! composition: the relaxation is a direct hereditary integral (a sum over
//! every earlier step of the elastic force), not the recursive update the
//! diagnosis uses; the contact offset is a shifted depth axis.

mod common;

use keyhole::identify::diagnose::{diagnose, hypotheses::Kind, Options};
use keyhole::io::recording::{Base, BulkRig, BulkShape, Recording};
use keyhole::mechanics::bulk::{self, Base as MBase, BulkGeometry, Indenter};

const E: f64 = 0.012;
const R: f64 = 1.5;
const H: f64 = 6.0;

fn geometry() -> BulkGeometry {
    BulkGeometry { indenter: Indenter::Sphere, radius_mm: R, thickness_mm: Some(H), base: MBase::Bonded }
}

/// Ramp to 0.6 mm in 6 s, hold 24 s, unload in 6 s; 0.1 s sampling.
fn protocol() -> (Vec<f64>, Vec<f64>) {
    let t: Vec<f64> = (0..=360).map(|k| 0.1 * f64::from(k)).collect();
    let d = t
        .iter()
        .map(|&t| {
            if t <= 6.0 {
                0.1 * t
            } else if t <= 30.0 {
                0.6
            } else {
                0.6 - 0.1 * (t - 30.0)
            }
        })
        .collect();
    (t, d)
}

/// Deterministic noise, roughly Gaussian (sum of four uniforms), of rms `sigma`.
fn noise(n: usize, sigma: f64) -> Vec<f64> {
    let mut state: u64 = 0x2545_F491_4F6C_DD1D;
    let mut uniform = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    (0..n).map(|_| sigma * (uniform() + uniform() + uniform() + uniform()) * 3f64.sqrt()).collect()
}

fn recording(t: Vec<f64>, d: Vec<f64>, f: Vec<f64>) -> Recording {
    let rig =
        BulkRig { shape: BulkShape::Sphere, indenter_radius_mm: R, specimen_thickness_mm: Some(H), base: Base::Bonded };
    let mut rec = Recording::new_bulk(rig, d, f);
    rec.time_s = Some(t);
    rec
}

fn peak() -> f64 {
    bulk::force(&geometry(), E, 0.6)
}

#[test]
fn an_elastic_bulk_curve_is_diagnosed_elastic_with_its_modulus() {
    let (t, d) = protocol();
    let n = noise(t.len(), 3e-3 * peak());
    let f: Vec<f64> = d.iter().zip(&n).map(|(&x, e)| bulk::force(&geometry(), E, x) + e).collect();
    let diag = diagnose(&[recording(t, d, f)], &Options::default(), None).unwrap();
    assert_eq!(diag.verdict, Kind::None, "{}", keyhole::identify::diagnose::report::text_report(&diag));
    let e = diag.extended().param("E_MPa").expect("the modulus is named E_MPa");
    assert!((e / E - 1.0).abs() < 0.01, "E = {e}");
    assert!(diag.notes.iter().any(|n| n.contains("bulk indentation")), "{:?}", diag.notes);
    // The membrane-only entries are not tried on a specimen.
    assert!(diag.scored(Kind::Pretension).is_none() && diag.scored(Kind::BendingStiffness).is_none());
}

#[test]
fn a_relaxing_bulk_curve_is_diagnosed_as_relaxation_with_its_time_constant() {
    let (t, d) = protocol();
    let (g, tau) = (0.3, 4.0);
    let fe: Vec<f64> = d.iter().map(|&x| bulk::force(&geometry(), E, x)).collect();
    // F(t_i) = Σ_j G(t_i − t_j) (Fe_j − Fe_{j−1}), G(s) = 1 − g (1 − e^{−s/τ}),
    // with each increment at the middle of its interval.
    let f_true: Vec<f64> = (0..t.len())
        .map(|i| {
            (1..=i)
                .map(|j| {
                    let s = t[i] - 0.5 * (t[j] + t[j - 1]);
                    (1.0 - g * (1.0 - (-s / tau).exp())) * (fe[j] - fe[j - 1])
                })
                .sum()
        })
        .collect();
    let n = noise(t.len(), 3e-3 * peak());
    let f: Vec<f64> = f_true.iter().zip(&n).map(|(a, b)| a + b).collect();
    let diag = diagnose(&[recording(t, d, f)], &Options::default(), None).unwrap();
    let report = keyhole::identify::diagnose::report::text_report(&diag);
    assert_eq!(diag.verdict, Kind::ViscoelasticRelaxation, "{report}");
    assert!(diag.effects().len() <= 2, "{report}");
    let ext = diag.extended();
    let e = ext.param("E_MPa").unwrap();
    assert!((e / E - 1.0).abs() < 0.05, "E = {e}: {report}");
    // One Prony term, as made: its weight and time constant.
    assert_eq!(ext.terms, 1, "{report}");
    let (fitted_g, fitted_tau) = (ext.param("g").unwrap(), ext.param("tau_s").unwrap());
    println!("g = {fitted_g:.4}, τ = {fitted_tau:.3} s, E = {e:.6} MPa");
    assert!((fitted_g - g).abs() < 0.03, "g = {fitted_g}: {report}");
    assert!((fitted_tau / tau - 1.0).abs() < 0.3, "τ = {fitted_tau}: {report}");
}

/// Two recordings of one specimen, the second 10× faster and stiffer by
/// 10^m (m = 0.08): `rate_dependence` applies to a specimen too, and is
/// named with its exponent; the same pair without the factor is `none`.
#[test]
fn a_rate_dependent_bulk_pair_is_named_with_its_exponent() {
    let (t, d) = protocol();
    let m = 0.08;
    let n = noise(2 * t.len(), 3e-3 * peak());
    let fe: Vec<f64> = d.iter().map(|&x| bulk::force(&geometry(), E, x)).collect();
    let fast_t: Vec<f64> = t.iter().map(|s| s / 10.0).collect();
    let pair = |factor: f64| {
        let slow: Vec<f64> = fe.iter().zip(&n[..t.len()]).map(|(f, e)| f + e).collect();
        let fast: Vec<f64> = fe.iter().zip(&n[t.len()..]).map(|(f, e)| factor * f + e).collect();
        [recording(t.clone(), d.clone(), slow), recording(fast_t.clone(), d.clone(), fast)]
    };
    let diag = diagnose(&pair(10f64.powf(m)), &Options::default(), None).unwrap();
    let report = keyhole::identify::diagnose::report::text_report(&diag);
    assert_eq!(diag.verdict, Kind::RateDependence, "{report}");
    let ext = diag.extended();
    let (fitted, se) = (ext.param("rate_exponent").unwrap(), ext.fit.as_ref().unwrap().error("rate_exponent").unwrap());
    println!("m = {fitted:.5} ± {se:.5}");
    assert!((fitted - m).abs() <= 3.0 * se.max(1e-4) && se < 0.01, "m = {fitted} ± {se}: {report}");
    let e = ext.param("E_MPa").unwrap();
    assert!((e / E - 1.0).abs() < 0.01, "E = {e}: {report}");
    let plain = diagnose(&pair(1.0), &Options::default(), None).unwrap();
    assert_eq!(plain.verdict, Kind::None, "{}", keyhole::identify::diagnose::report::text_report(&plain));
}

#[test]
fn a_misread_contact_point_on_a_bulk_curve_is_named() {
    let (t, d_true) = protocol();
    let delta = 0.05;
    let d: Vec<f64> = d_true.iter().map(|x| x + delta).collect();
    let n = noise(t.len(), 3e-3 * peak());
    let f: Vec<f64> = d_true.iter().zip(&n).map(|(&x, e)| bulk::force(&geometry(), E, x) + e).collect();
    let diag = diagnose(&[recording(t, d, f)], &Options::default(), None).unwrap();
    let report = keyhole::identify::diagnose::report::text_report(&diag);
    assert_eq!(diag.verdict, Kind::DisplacementOffset, "{report}");
    let fitted = diag.extended().param("delta_mm").unwrap();
    assert!((fitted - delta).abs() < 0.01, "δ = {fitted}: {report}");
}

#[test]
fn diagnose_on_a_bulk_export_equals_diagnose_on_its_imported_recording() {
    let dir = tempfile::tempdir().unwrap();
    let export = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/import/mach1_sphere.txt");
    let flags = ["--geometry", "bulk-sphere", "--indenter-radius-mm", "1.5", "--specimen-thickness-mm", "6"];
    let out = dir.path().join("m.csv");
    let mut args = vec!["import", export.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend(flags);
    assert!(common::keyhole(&args).status.success());
    let report = |args: &[&str]| {
        let o = common::keyhole(args);
        assert!(o.status.success(), "{}", common::stderr(&o));
        let mut v: serde_json::Value = serde_json::from_str(&common::stdout(&o)).unwrap();
        for key in ["seconds", "recording", "recordings"] {
            v.as_object_mut().unwrap().remove(key);
        }
        v
    };
    let mut direct = vec!["diagnose", export.to_str().unwrap(), "--json"];
    direct.extend(flags);
    let a = report(&direct);
    assert_eq!(a, report(&["diagnose", out.to_str().unwrap(), "--json"]));
    assert!(a["extended"]["params"]["E_MPa"].as_f64().is_some_and(|e| e > 0.0), "{a}");
    // A preset is a membrane law: a bulk diagnosis refuses to write one.
    let o = common::keyhole(&[
        "diagnose",
        out.to_str().unwrap(),
        "--preset-out",
        dir.path().join("p.toml").to_str().unwrap(),
    ]);
    assert!(!o.status.success() && common::stderr(&o).contains("--preset-out"), "{}", common::stderr(&o));
}
