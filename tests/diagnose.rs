//! Mismatch diagnosis as a whole capability: the seeded blind set (the
//! analysis sees only CSV text written by the generator), the `--json`
//! shape of `keyhole diagnose`, the unphysical offset of the seed's cap1
//! fit, and the extended preset.

mod common;
use common::keyhole;
use keyhole::identify::diagnose::{self, hypotheses::Kind};
use keyhole::identify::synth;
use keyhole::io::recording::Recording;

#[test]
fn synth_then_diagnose_json_has_the_documented_shape() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("case.csv");
    let png = dir.path().join("case.png");
    let toml = dir.path().join("case.toml");
    let s = |p: &std::path::Path| p.display().to_string();
    let o = keyhole(&[
        "synth",
        "--effect",
        "viscoelastic_relaxation",
        "--seed",
        "3",
        "--samples",
        "400",
        "--out",
        &s(&csv),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("case.truth.json")).unwrap()).unwrap();
    let files: Vec<String> =
        truth["recordings"].as_array().unwrap().iter().map(|v| v.as_str().unwrap().to_string()).collect();
    // The recordings themselves do not name the hidden effect.
    for f in &files {
        assert!(!std::fs::read_to_string(f).unwrap().contains("viscoelastic"));
    }
    let mut args = vec!["diagnose".to_string()];
    args.extend(files.iter().cloned());
    args.extend(["--json", "--plot", &s(&png), "--preset-out", &s(&toml)].map(String::from));
    let argv: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    let o = keyhole(&argv);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout is JSON");
    assert_eq!(v["verdict"], "viscoelastic_relaxation", "{v:#}");
    assert!(v["ambiguous_with"].is_array());
    assert!(v["noise_N"].as_f64().unwrap() > 0.0);
    assert!(v["baseline"]["rms_N"].as_f64().is_some() && v["baseline"]["params"]["mu"].is_number());
    assert_eq!(v["extended"]["id"], "viscoelastic_relaxation");
    assert!(v["extended"]["rms_N"].as_f64().unwrap() < v["baseline"]["rms_N"].as_f64().unwrap());
    assert!(v["extended"]["params"]["g"].is_number());
    let m = v["mismatch"].as_array().unwrap();
    assert!(!m.is_empty());
    for r in m {
        for key in ["phase", "from_mm", "to_mm", "from_s", "to_s", "cycle", "size_N"] {
            assert!(!r[key].is_null(), "mismatch entry lacks {key}: {r}");
        }
    }
    // A relaxation shows on the hold (or the unloading leg).
    assert!(m.iter().any(|r| r["phase"] != "loading"), "{m:?}");
    let ids: Vec<&str> = v["hypotheses"].as_array().unwrap().iter().map(|h| h["id"].as_str().unwrap()).collect();
    assert!(ids.contains(&"none") && ids.contains(&"viscoelastic_relaxation"));
    for h in v["hypotheses"].as_array().unwrap() {
        assert!(h["rms_N"].is_number() && h["criterion"].is_number() && h["params"].is_object(), "{h}");
    }
    // Plot and extended preset written; the preset carries [viscoelastic] and loads.
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    let p = keyhole::io::preset::Preset::load(&toml).expect("extended preset loads");
    assert!(p.viscoelastic.is_some());
    // Never overwrite without --force.
    let o = keyhole(&argv);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
}

/// The seed's cap1 and cap2 fits (ε ≈ −0.13 N) make the elastic model pull
/// on the probe at small depth (cap2: below about 6 mm): the diagnosis
/// reports it as a located mismatch ending where the curve crosses zero.
#[test]
fn seed_offsets_are_reported_as_unphysical() {
    for (name, zero_between) in [("cap1.csv", (3.5, 4.0)), ("cap2.csv", (6.0, 6.5))] {
        let rec = Recording::read(&common::reference(name)).unwrap();
        let d = diagnose::diagnose(&[rec], &diagnose::Options::default(), None).unwrap();
        let r = d.mismatch.iter().find(|r| r.kind == "unphysical").expect("an unphysical region");
        assert!(r.size_n < -0.1, "{name}: {r:?}");
        // The recording's own force changes sign between these depths.
        assert!(r.to_mm > zero_between.0 && r.to_mm < zero_between.1, "{name}: {r:?}");
        assert!(d.notes.iter().any(|n| n.contains("pulling")), "{name}");
    }
}

#[test]
fn bad_input_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let o = keyhole(&["synth", "--effect", "gremlins", "--out", &dir.path().join("x.csv").display().to_string()]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("gremlins") && e.contains("viscoelastic_relaxation"), "{e}");
    let o = keyhole(&["diagnose", &dir.path().join("missing.csv").display().to_string()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.csv"));
}

/// `--preset`: the baseline is what the preset predicts (the simulator's
/// view), the hypotheses are still fitted; a non-Fung–Demiray preset is refused.
#[test]
fn preset_baseline_is_the_simulators_prediction() {
    use keyhole::io::preset::Preset;
    use keyhole::mechanics::material::LawKind;
    let case = synth::generate(Kind::None, 21, 300).unwrap();
    let t = &case.truth;
    let good = Preset::new("truth", LawKind::FungDemiray, &[t.mu, t.gamma], t.offset_n);
    let opts = diagnose::Options { preset: Some(good), ..Default::default() };
    let d = diagnose::diagnose(&case.recordings, &opts, None).unwrap();
    assert!(d.baseline_from_preset);
    assert_eq!(d.verdict, Kind::None);
    // The true parameters explain the data to the noise.
    assert!(d.baseline_rms() < 1.3 * t.noise_n, "{} vs {}", d.baseline_rms(), t.noise_n);
    // A stiffer preset than the tissue: the mismatch is located on loading.
    let stiff = Preset::new("stiff", LawKind::FungDemiray, &[1.2 * t.mu, t.gamma], t.offset_n);
    let d =
        diagnose::diagnose(&case.recordings, &diagnose::Options { preset: Some(stiff), ..Default::default() }, None)
            .unwrap();
    assert!(d.mismatch.iter().any(|r| r.size_n < 0.0 && r.to_mm > 5.0), "{:?}", d.mismatch);
    let mr = Preset::new("mr", LawKind::MooneyRivlin, &[t.mu, 0.1], 0.0);
    let e = diagnose::diagnose(&case.recordings, &diagnose::Options { preset: Some(mr), ..Default::default() }, None)
        .unwrap_err();
    assert!(e.to_string().contains("Fung"), "{e}");
}

/// A rate pair on the command line: `synth --effect rate_dependence` writes
/// two recordings 10× apart in rate; `diagnose A B` names the rate
/// dependence and reports both rates, and one of them alone says why the
/// entry is not tried (a note, not an error).
#[test]
fn a_rate_pair_on_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("pair.csv");
    let s = |p: &std::path::Path| p.display().to_string();
    let o = keyhole(&["synth", "--effect", "rate_dependence", "--seed", "5", "--samples", "400", "--out", &s(&csv)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (a, b) = (s(&dir.path().join("pair-1.csv")), s(&dir.path().join("pair-2.csv")));
    let truth: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("pair.truth.json")).unwrap()).unwrap();
    let m_true = truth["params"]["rate_exponent"].as_f64().unwrap();
    let o = keyhole(&["diagnose", &a, &b, "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["verdict"], "rate_dependence", "{v:#}");
    let rates: Vec<f64> = v["ramp_rates_mm_per_s"].as_array().unwrap().iter().map(|r| r.as_f64().unwrap()).collect();
    assert!((rates[1] / rates[0] - 10.0).abs() < 1e-6, "{rates:?}");
    let e = &v["effects"][0];
    let (m, se) = (e["params"]["rate_exponent"].as_f64().unwrap(), e["stderr"]["rate_exponent"].as_f64().unwrap());
    assert!((m - m_true).abs() <= 3.0 * se, "m {m} ± {se} vs {m_true}");
    let o = keyhole(&["diagnose", &a]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("rate_dependence is not tried: one recording"), "{text}");
}
