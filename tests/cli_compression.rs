//! `keyhole compress --out` and `keyhole fit --geometry compression`, end to
//! end: a curve written by the compression solver is a recording the fitter
//! reads back, recovering the wall's E h; and the independent reference
//! solver's curves, fitted through the command line, give back the E h they
//! were made with.

mod common;
use common::*;
use std::path::{Path, PathBuf};
use std::process::Output;

/// Liu's capsule (r0 = 32.5 µm, h = 2 µm, E = 2.69 MPa, Mooney–Rivlin
/// β = 0.1): E h = 5.38 N/m.
fn write_curve(path: &Path) -> Output {
    keyhole_line(
        "compress --law mooney-rivlin --beta 0.1 --min-approach 0.25 --max-approach 0.55 --step 0.05 --thickness-um 2 \
         --young-mpa 2.69 --out {}",
        &[path],
    )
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
    let o = keyhole_line(
        "fit {} --geometry compression --law mooney-rivlin --beta 0.1 --json --plot {} --preset-out {}",
        &[&rec_path, &png, &preset],
    );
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
}

/// Liu's capsule (r0 = 32.5 µm, E h = 5.38 N/m) as a recording made from
/// the independent reference solver's curve `file` (`y = F/(C1 h r0)` at
/// each approach α; `C1 h = E h/(6(1 + β))`), not by our solver.
fn reference_recording(dir: &Path, file: &str, beta: f64) -> std::path::PathBuf {
    let (r0, eh) = (0.0325, 5.38e-3);
    let c1h = eh / (6.0 * (1.0 + beta));
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/reference-compression").join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut out = String::from(
        "# keyhole-recording: 1\n# geometry: compression\n# capsule_radius_mm: 0.0325\n# prestretch: 1\n displacement_mm,force_N\n",
    );
    for line in text.lines().skip(1) {
        let cells: Vec<f64> = line.split(',').map(|c| c.parse().unwrap()).collect();
        out += &format!("{},{}\n", cells[0] * 2.0 * r0, cells[2] * c1h * r0);
    }
    let rec = dir.join(file);
    std::fs::write(&rec, out).unwrap();
    rec
}

/// Accuracy through the command line, not only plumbing: the reference
/// solver's curves (error ≤ 1e-6 relative, tabulated to 8 decimals, see its
/// README; our solver agrees with them to ~1e-8, `tests/compression.rs`)
/// fit back to the E h they were made with, to 1e-6, in the JSON and in
/// the text report (μ = E h/3 for neo-Hookean, E h/(3(1 + β)) for
/// Mooney–Rivlin).
#[test]
fn reference_curves_fit_to_the_modulus_they_were_made_with() {
    let dir = tempfile::tempdir().unwrap();
    let mr = reference_recording(dir.path(), "liu-mooney-rivlin-b0.1.csv", 0.1);
    let o = keyhole(&["fit", mr.to_str().unwrap(), "--law", "mooney-rivlin", "--beta", "0.1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let eh = report["Eh_N_per_m"].as_f64().unwrap();
    eprintln!("Mooney–Rivlin reference curve: E h = {eh} N/m (made with 5.38), {} points", report["n_points"]);
    assert!((eh / 5.38 - 1.0).abs() < 1e-6, "{report}");
    assert!((report["params"]["mu_N_per_m"].as_f64().unwrap() / (5.38 / 3.3) - 1.0).abs() < 1e-6, "{report}");

    let nh = reference_recording(dir.path(), "liu-neo-hookean.csv", 0.0);
    let o = keyhole(&["fit", nh.to_str().unwrap(), "--law", "neo-hookean"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    eprintln!("{text}");
    assert!(text.contains("compression: capsule r0 = 0.0325 mm"), "{text}");
    let number_after = |key: &str| -> f64 {
        let at = text.find(key).unwrap_or_else(|| panic!("no `{key}` in {text}")) + key.len();
        text[at..].split_whitespace().next().unwrap().parse().unwrap()
    };
    let (eh, mu) = (number_after("small-strain E h = "), number_after("modulus μ = "));
    assert!((eh / 5.38 - 1.0).abs() < 1e-6, "neo-Hookean E h {eh}: {text}");
    assert!((mu / (5.38 / 3.0) - 1.0).abs() < 1e-6, "neo-Hookean μ {mu}: {text}");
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
