//! Hostile recordings given to `diagnose` (issue 14, the diagnosis side): a
//! depth that never changes gives undetermined (null) uncertainties and a
//! note, never a standard error of 0; forces of absurd magnitude are refused
//! by name; a compression recording is refused with what is supported; and
//! the JSON never holds NaN or infinity. No binary needed: library calls only.

use keyhole::identify::diagnose;
use keyhole::io::recording::Recording;
use keyhole::mechanics::membrane::Geometry;

fn constant_depth(n: usize) -> Recording {
    let depth = vec![5.0; n];
    let force: Vec<f64> = (0..n).map(|i| 0.5 + 0.003 * ((i * 7919 % 13) as f64 - 6.0)).collect();
    let mut r = Recording::new(Geometry::SEED_RIG.probe_radius, Geometry::SEED_RIG.clamp_radius, depth, force);
    r.time_s = Some((0..n).map(|i| i as f64 * 0.1).collect());
    r
}

#[test]
fn constant_depth_gives_null_uncertainty_not_zero() {
    let d = diagnose::diagnose(&[constant_depth(40)], &diagnose::Options::default(), None).unwrap();
    let v = d.to_json();
    let se = &v["extended"]["stderr"];
    for name in ["mu", "gamma", "offset_N"] {
        assert!(se[name].is_null() || se[name].as_f64().unwrap() > 0.0, "{name}: {se}");
    }
    assert!(se["mu"].is_null(), "{se}");
    assert!(d.notes.iter().any(|n| n.contains("depth never changes")), "{:?}", d.notes);
    assert!(!serde_json::to_string(&v).unwrap().contains("NaN"));
}

#[test]
fn tiny_and_huge_forces_are_refused_by_name() {
    let case = keyhole::identify::synth::generate(keyhole::identify::diagnose::hypotheses::Kind::None, 5, 200).unwrap();
    for scale in [1e-300, 1e300] {
        let mut r = case.recordings[0].clone();
        r.force_n.iter_mut().for_each(|f| *f *= scale);
        let e = diagnose::diagnose(&[r], &diagnose::Options::default(), None).unwrap_err().to_string();
        assert!(e.contains("largest |force|") && e.contains("between"), "{e}");
    }
}

#[test]
fn compression_recording_says_what_is_supported() {
    let mut r = Recording::new(0.0, 0.0, (0..40).map(|i| i as f64 * 0.1).collect(), vec![0.1; 40]);
    r.rig = keyhole::io::recording::Rig::Compression { capsule_radius_mm: 1.0, prestretch: 1.0 };
    let e = diagnose::diagnose(&[r], &diagnose::Options::default(), None).unwrap_err().to_string();
    assert!(e.contains("compression") && e.contains("probe indentation") && !e.contains("radius 0 mm"), "{e}");
}

/// A long recording (40,000 samples, a few minutes at 100 Hz) is analysed
/// as bounded means, said in a note, and still named right: 150,000
/// samples took 209 s before the diagnosis binned them (issue 14's 30 s).
#[test]
fn a_long_recording_is_binned_and_still_named_right() {
    use keyhole::identify::diagnose::binning::MAX_DIAGNOSIS_SAMPLES;
    use keyhole::identify::diagnose::hypotheses::Kind;
    let case = keyhole::identify::synth::generate(Kind::ViscoelasticRelaxation, 3, 40_000).unwrap();
    assert_eq!(case.recordings.iter().map(|r| r.len()).sum::<usize>(), 40_000);
    let d = diagnose::diagnose(&case.recordings, &diagnose::Options::default(), None).unwrap();
    assert!(d.samples.len() <= MAX_DIAGNOSIS_SAMPLES + 50, "{} means", d.samples.len());
    assert!(d.samples.len() >= MAX_DIAGNOSIS_SAMPLES / 2, "{} means", d.samples.len());
    assert!(d.notes.iter().any(|n| n.starts_with("40000 samples analysed as")), "{:?}", d.notes);
    assert_eq!(d.verdict, Kind::ViscoelasticRelaxation, "{:?}", d.notes);
    // The noise of a mean is the samples' over √k: the full-data estimate
    // is the synthetic noise to 10 %.
    let k = 40_000usize.div_ceil(MAX_DIAGNOSIS_SAMPLES) as f64;
    let full = d.noise_n * k.sqrt();
    assert!((full / case.truth.noise_n - 1.0).abs() < 0.1, "σ̂ {full} vs {}", case.truth.noise_n);
}
