//! `keyhole compress --out` and `keyhole fit --geometry compression`, end to
//! end: a curve written by the compression solver is a recording the fitter
//! reads back, recovering the wall's E h.

mod common;
use common::*;
use std::path::Path;
use std::process::Output;

/// Liu's capsule (r0 = 32.5 µm, h = 2 µm, E = 2.69 MPa, Mooney–Rivlin
/// β = 0.1): E h = 5.38 N/m.
fn write_curve(path: &Path) -> Output {
    keyhole(&[
        "compress",
        "--law",
        "mooney-rivlin",
        "--beta",
        "0.1",
        "--min-approach",
        "0.25",
        "--max-approach",
        "0.55",
        "--step",
        "0.05",
        "--thickness-um",
        "2",
        "--young-mpa",
        "2.69",
        "--out",
        path.to_str().unwrap(),
    ])
}

#[test]
fn compression_recording_fits_back_to_its_modulus() {
    let dir = tempfile::tempdir().unwrap();
    let rec_path = dir.path().join("liu.csv");
    let o = write_curve(&rec_path);
    assert!(o.status.success(), "{}", stderr(&o));
    let rec = keyhole::io::recording::Recording::read(&rec_path).unwrap();
    assert_eq!(rec.len(), 7);
    assert!(matches!(rec.rig, keyhole::io::recording::Rig::Compression { prestretch, .. } if prestretch == 1.0));
    // Not again without --force.
    let again = write_curve(&rec_path);
    assert!(!again.status.success());
    assert!(stderr(&again).contains("--force"), "{}", stderr(&again));

    let png = dir.path().join("fit.png");
    let preset = dir.path().join("liu.toml");
    let o = keyhole(&[
        "fit",
        rec_path.to_str().unwrap(),
        "--geometry",
        "compression",
        "--law",
        "mooney-rivlin",
        "--beta",
        "0.1",
        "--json",
        "--plot",
        png.to_str().unwrap(),
        "--preset-out",
        preset.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let eh = report["Eh_N_per_m"].as_f64().unwrap();
    eprintln!("fitted E h = {eh} N/m (true 5.38), offset {}", report["params"]["offset_N"]);
    assert!((eh / 5.38 - 1.0).abs() < 1e-5, "{report}");
    assert_eq!(report["geometry"], "compression");
    assert_eq!(report["n_points"], 7);
    assert!(report["stderr"]["mu_N_per_m"].as_f64().is_some());
    assert!(is_png(&png));
    let p = keyhole::io::preset::Preset::load(&preset).unwrap();
    // μ = E h/(3(1 + β)) in N/mm.
    assert!((p.capsule.mu / (5.38e-3 / 3.3) - 1.0).abs() < 1e-5, "{}", p.capsule.mu);
    assert_eq!(p.capsule.beta, Some(0.1));

    // Text report: the same modulus, and β fitted when not held.
    let o = keyhole(&["fit", rec_path.to_str().unwrap(), "--law", "neo-hookean"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("compression: capsule r0 = 0.0325 mm") && text.contains("E h ="), "{text}");
}

#[test]
fn fit_geometry_mismatches_and_bad_options_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let rec_path = dir.path().join("liu.csv");
    assert!(write_curve(&rec_path).status.success());
    let o = keyhole(&["fit", rec_path.to_str().unwrap(), "--geometry", "indentation"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("geometry: compression"), "{}", stderr(&o));
    let cap1 = reference("cap1.csv");
    let o = keyhole(&["fit", cap1.to_str().unwrap(), "--geometry", "compression"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("indentation recording"), "{}", stderr(&o));
    let o = keyhole(&["fit", cap1.to_str().unwrap(), "--beta", "0.1"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("compression fits only"), "{}", stderr(&o));
    let o = keyhole(&["fit", rec_path.to_str().unwrap(), "--law", "mooney-rivlin", "--gamma", "1"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("goes with --law"), "{}", stderr(&o));
    // Every point below the approach limit: nothing to fit.
    let o = keyhole(&["fit", rec_path.to_str().unwrap(), "--law", "neo-hookean", "--min-approach", "0.9"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("only 0 points"), "{}", stderr(&o));
    // --out needs the dimensional inputs.
    let o = keyhole(&["compress", "--out", dir.path().join("x.csv").to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--young-mpa"), "{}", stderr(&o));
}
