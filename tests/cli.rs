//! The `keyhole` command line, end to end, on the shared reference recordings.

mod common;
use common::*;

#[test]
fn indent_prints_table_and_writes_recording_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("curve.csv");
    let png = dir.path().join("curve.png");
    let o = keyhole_line(
        "indent --mu 0.174839 --gamma 2.68764 --offset -0.137631 --probe-radius 2.25 --clamp-radius 22.35 \
         --max-depth 16 --step 0.5 --out {} --plot {}",
        &[&csv, &png],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let table = stdout(&o);
    let row10 = table.lines().find(|l| l.trim_start().starts_with("10.0000")).expect("row at 10 mm");
    let force: f64 = row10.split_whitespace().nth(1).unwrap().parse().unwrap();
    assert!((force - (2.216104756 - 0.137631)).abs() < 1e-8, "{row10}");
    assert!(is_png(&png));
    // The written recording is the reference curve again, and `fit` reads it.
    let rec = keyhole::io::recording::Recording::read(&csv).unwrap();
    let (_, _, reference) = read_table(&reference("cap1.csv"));
    assert_eq!(rec.len(), reference.len());
    for (i, row) in reference.iter().enumerate() {
        assert!((rec.displacement_mm[i] - row[0]).abs() < 1e-12);
        assert!((rec.force_n[i] - row[1]).abs() < 1e-8 * row[1].abs().max(1.0), "d = {}", row[0]);
    }
    // Nothing is overwritten without asking.
    let before = std::fs::read(&csv).unwrap();
    let o = keyhole(&["indent", "--mu", "0.1", "--gamma", "1", "--max-depth", "5", "--out", csv.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("exists; pass --force"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&csv).unwrap(), before);
}

#[test]
fn indent_other_laws_and_bad_flags() {
    let o = keyhole_line("indent --law mooney-rivlin --mu 0.04 --beta 0.2 --max-depth 14 --step 2", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let row = stdout(&o).lines().find(|l| l.trim_start().starts_with("14.0000")).unwrap().to_string();
    let f: f64 = row.split_whitespace().nth(2).unwrap().parse().unwrap();
    assert!((f - 1.039949628074).abs() < 1e-8, "{row}");
    let o = keyhole(&["indent", "--law", "mooney-rivlin", "--mu", "0.04", "--max-depth", "14"]);
    assert!(!o.status.success() && stderr(&o).contains("--beta"));
    let o = keyhole(&["indent", "--mu", "-1", "--gamma", "1", "--max-depth", "14"]);
    assert!(!o.status.success() && stderr(&o).contains("mu"), "{}", stderr(&o));
    let o = keyhole(&["indent", "--mu", "0.1", "--gamma", "1", "--max-depth", "14", "--probe-radius", "30"]);
    assert!(!o.status.success() && stderr(&o).contains("probe radius"), "{}", stderr(&o));
}

#[test]
fn fit_json_plot_and_preset_on_reference_recordings() {
    let dir = tempfile::tempdir().unwrap();
    for (name, mu, gamma, offset) in SAMPLES {
        let png = dir.path().join(format!("{name}.png"));
        let toml = dir.path().join(format!("{name}.toml"));
        let path = reference(&format!("{name}.csv"));
        let o = keyhole_line("fit {} --json --plot {} --preset-out {}", &[&path, &png, &toml]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("JSON on stdout");
        assert_eq!(v["law"], "fung-demiray");
        assert_eq!(v["n_points"], 32);
        let p = &v["params"];
        assert!(((p["mu"].as_f64().unwrap() - mu) / mu).abs() < 1e-4);
        assert!(((p["gamma"].as_f64().unwrap() - gamma) / gamma).abs() < 1e-4);
        assert!((p["offset_N"].as_f64().unwrap() - offset).abs() < 1e-5);
        for k in ["mu", "gamma", "offset_N"] {
            assert!(v["stderr"][k].as_f64().unwrap() >= 0.0);
        }
        assert!(v["rms_N"].as_f64().unwrap() < 1e-6);
        assert!(is_png(&png));
        let preset = keyhole::io::preset::Preset::load(&toml).unwrap();
        assert!(((preset.capsule.mu - mu) / mu).abs() < 1e-4);
        assert_eq!(preset.source.unwrap().sample.as_deref(), Some(name));
    }
}

#[test]
fn fit_paper_subset_and_text_report() {
    let path = reference("cap3.csv");
    let o = keyhole(&["fit", path.to_str().unwrap(), "--paper-subset", "10"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains("fitted to 10 points") && out.contains("95% interval") && out.contains("correlation"),
        "{out}"
    );
}

#[test]
fn fit_rejects_bad_recordings_with_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "# keyhole-recording: 1\n# probe_radius_mm: 2.25\n# clamp_radius_mm: 22.35\ndisplacement_mm,force_N\n1,0.1\n2,abc\n3,0.3\n").unwrap();
    let o = keyhole(&["fit", bad.to_str().unwrap()]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("bad.csv") && e.contains(":6") && e.contains("force_N"), "{e}");
    assert!(!e.contains("panicked"));
    let o = keyhole(&["fit", reference("cap1-profile-d6.csv").to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("profile"), "{}", stderr(&o));
    let o = keyhole(&["fit", "/nonexistent/x.csv"]);
    assert!(!o.status.success() && stderr(&o).contains("/nonexistent/x.csv"));
}

#[test]
fn mesh_engine_recording_fits_back_to_the_preset() {
    let dir = tempfile::tempdir().unwrap();
    let toml = dir.path().join("cap2.toml");
    let csv = dir.path().join("mesh.csv");
    let o = keyhole(&["fit", reference("cap2.csv").to_str().unwrap(), "--preset-out", toml.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = keyhole_line(
        "indent --engine mesh --preset {} --contact stuck --resolution 64 --max-depth 16 --step 0.5 --out {}",
        &[&toml, &csv],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("mesh engine"));
    let o = keyhole(&["fit", csv.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let (mu, gamma) = (v["params"]["mu"].as_f64().unwrap(), v["params"]["gamma"].as_f64().unwrap());
    assert!(((mu - 0.041384) / 0.041384).abs() < 0.05, "mu {mu}");
    assert!(((gamma - 0.91093) / 0.91093).abs() < 0.05, "gamma {gamma}");
    // A contact model the engine does not have is refused by name.
    let o = keyhole_line("indent --engine mesh --mu 0.1 --gamma 1 --contact glued --max-depth 3", &[]);
    assert!(!o.status.success() && stderr(&o).contains("possible values"));
}

#[test]
fn compress_and_shear_commands() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("c.png");
    let o = keyhole_line(
        "compress --min-approach 0.25 --max-approach 0.4 --step 0.05 --thickness-um 2 --young-mpa 2.69 --plot {}",
        &[&png],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let row = out.lines().find(|l| l.trim_start().starts_with("0.400")).expect("row at 40 %");
    let rho: f64 = row.split_whitespace().nth(6).unwrap().parse().unwrap();
    assert!((rho - 1.12952).abs() < 1e-4, "{row}");
    assert!(out.contains("dimensional") && is_png(&png));
    let o = keyhole(&["compress", "--max-approach", "1.2"]);
    assert!(!o.status.success() && stderr(&o).contains("approach"));
    let o = keyhole(&["shear", "--epsilon", "0.005", "--lambda", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let line = stdout(&o).lines().find(|l| l.starts_with("Taylor deformation")).unwrap().to_string();
    let d: f64 = line.split_whitespace().nth(4).unwrap().parse().unwrap();
    assert!((d / (25.0 * 0.005 / 4.0) - 1.0).abs() < 0.01, "{line}");
    let o = keyhole(&["shear", "--epsilon", "0.5"]);
    assert!(!o.status.success() && stderr(&o).contains("small-deformation"));
}

/// `indent --engine mesh --hold-s`: a preset's `[viscoelastic]` relaxes the
/// engine's probe force during the hold, and the trace is a recording with
/// `time_s`.
#[test]
fn mesh_engine_hold_honours_the_presets_relaxation() {
    let dir = tempfile::tempdir().unwrap();
    let toml = dir.path().join("visco.toml");
    let csv = dir.path().join("hold.csv");
    let mut p =
        keyhole::io::preset::Preset::new("visco", keyhole::mechanics::material::LawKind::FungDemiray, &[0.2, 2.0], 0.0);
    p.viscoelastic = Some(keyhole::io::preset::Viscoelastic { g: vec![0.3], tau_s: vec![1.0] });
    p.save(&toml, false).unwrap();
    let args = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = [
            "indent",
            "--engine",
            "mesh",
            "--preset",
            toml.to_str().unwrap(),
            "--resolution",
            "16",
            "--max-depth",
            "4",
            "--hold-s",
            "3",
            "--ramp-s",
            "0.1",
            "--dt",
            "0.05",
        ]
        .map(String::from)
        .to_vec();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let run = |a: Vec<String>| keyhole(&a.iter().map(|s| s.as_str()).collect::<Vec<_>>());
    let o = run(args(&["--out", csv.to_str().unwrap()]));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("mesh engine hold"));
    let rec = keyhole::io::recording::Recording::read(&csv).unwrap();
    let t = rec.time_s.as_ref().expect("time_s column");
    assert_eq!(t.len(), 1 + 2 + 60);
    let f = &rec.force_n;
    let (peak, end) = (f[2], *f.last().unwrap());
    // G(t) with g = 0.3, τ = 1 s, the 0.1 s ramp's history centred at 0.05 s.
    let g = |t: f64| 1.0 - 0.3 * (1.0 - (-t).exp());
    let want = g(3.05) / g(0.05);
    assert!((end / peak - want).abs() < 0.01 * want, "relaxed to {} of the peak, QLV {want}", end / peak);
    // Never overwrites; a hold needs the mesh engine.
    let o = run(args(&["--out", csv.to_str().unwrap()]));
    assert!(!o.status.success() && stderr(&o).contains("--force"));
    let o = keyhole(&["indent", "--mu", "0.1", "--gamma", "1", "--max-depth", "3", "--hold-s", "1"]);
    assert!(!o.status.success() && stderr(&o).contains("--engine mesh"), "{}", stderr(&o));
}

/// `fit` on a membrane-rig recording whose force rises as a sphere's
/// (d^1.5 at small depth) warns that the geometry looks wrong, naming the
/// geometry the curve resembles; on a membrane curve it does not.
#[test]
fn fit_warns_when_the_curve_contradicts_the_geometry() {
    let dir = tempfile::tempdir().unwrap();
    let hertz = dir.path().join("hertz.csv");
    let depth: Vec<f64> = (1..=100).map(|i| 0.1 * i as f64).collect();
    let force: Vec<f64> = depth.iter().map(|d| 0.004 * d.powf(1.5)).collect();
    keyhole::io::recording::Recording::new(2.25, 22.35, depth, force).write(&hertz, false).unwrap();
    let o = keyhole(&["fit", hertz.to_str().unwrap()]);
    assert!(stderr(&o).contains("warning") && stderr(&o).contains("bulk-sphere"), "{}", stderr(&o));
    let o = keyhole(&["fit", reference("cap1.csv").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("geometry:"), "{}", stderr(&o));
}
