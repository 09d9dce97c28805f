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

/// A long ramp with one glitched sample (depth 0 in the middle: a dropped
/// encoder reading) reads as an unloading leg and a reload, so every
/// hypothesis, relaxation and reload ones included, is fitted to data no
/// model explains. Found by the fuzz campaign: 177,605 such rows took 83 s.
/// The diagnosis must still finish, with its work bounded by the search's
/// budget (counted in predicted samples, so the bound holds on any machine),
/// and say when the budget cut the search short.
#[test]
fn a_glitched_long_ramp_is_diagnosed_within_the_search_budget() {
    use keyhole::identify::diagnose::selection::SEARCH_BUDGET;
    // The fuzzer's base recording (`examples/fuzz_inputs.rs`): a 16 mm ramp
    // on the seed rig, no time column, a cubic-over-linear force that no
    // membrane law matches exactly, 1 mN of uniform noise; 50,000 rows.
    let n = 50_000;
    let depth: Vec<f64> = (1..=n).map(|i| 16.0 * i as f64 / n as f64).collect();
    let noise = |i: usize| (((i as f64) * 12.9898).sin() * 43_758.545).fract().abs();
    let force: Vec<f64> =
        depth.iter().enumerate().map(|(i, d)| 0.002 * d * d * d / (1.0 + 0.1 * d) + 1e-3 * noise(i)).collect();
    let mut depth = depth;
    depth[n / 3] = 0.0;
    let recordings = [Recording::new(2.25, 22.35, depth, force)];
    let unbounded = std::env::var("KEYHOLE_PRINT_WORK").is_ok();
    let options =
        diagnose::Options { search_budget: if unbounded { u64::MAX } else { SEARCH_BUDGET }, ..Default::default() };
    let d = diagnose::diagnose(&recordings, &options, None).unwrap();
    eprintln!("work {} ({} steps)", d.work, d.steps.len());
    // 1.03e8 samples predicted (4 steps); analysed as 4,000 means (the
    // limit before) it was 1.98e8, past the budget this bound asserts.
    assert!(d.work <= SEARCH_BUDGET, "{} samples predicted, budget {SEARCH_BUDGET}", d.work);
    assert!(d.extended().rms().is_finite());
    // A budget that is spent at once stops the search after its first
    // step, and the note says so.
    let tight = diagnose::Options { search_budget: 1, ..Default::default() };
    let d = diagnose::diagnose(&recordings, &tight, None).unwrap();
    // (Unbounded, this recording takes four steps: the first is the
    // verdict, the second spends the budget, and the search stops there.)
    assert_eq!(d.steps.len(), 2, "{} steps", d.steps.len());
    assert!(d.notes.iter().any(|n| n.contains("stopped after") && n.contains("budget")), "{:?}", d.notes);
}

/// A bulk-sphere curve (Hertz, d^1.5) recorded as a clamped-membrane test
/// is flagged in the diagnosis's notes with the geometry it resembles and
/// the power that shows it; a membrane curve under the same rig is not.
#[test]
fn a_recording_of_the_wrong_geometry_is_flagged() {
    use keyhole::mechanics::material::FungDemiray;
    use keyhole::mechanics::membrane::{IndentationSolver, SolverOptions};
    let noise = |i: usize| 2e-5 * (((i as f64) * 12.9898).sin() * 43_758.545).fract();
    let depth: Vec<f64> = (1..=200).map(|i| 0.05 * i as f64).collect();
    let hertz: Vec<f64> = depth.iter().enumerate().map(|(i, d)| 0.004 * d.powf(1.5) + noise(i)).collect();
    let d =
        diagnose::diagnose(&[Recording::new(2.25, 22.35, depth.clone(), hertz)], &diagnose::Options::default(), None)
            .unwrap();
    let note = d.notes.iter().find(|n| n.starts_with("geometry:")).unwrap_or_else(|| panic!("{:?}", d.notes));
    assert!(note.contains("as for bulk-sphere (power 1.5)") && note.contains("depth^1."), "{note}");
    let law = FungDemiray::new(0.2, 2.0).unwrap();
    let membrane: Vec<f64> = IndentationSolver::new(&law, Geometry::SEED_RIG, SolverOptions::default())
        .unwrap()
        .solve_curve(&depth)
        .unwrap()
        .iter()
        .enumerate()
        .map(|(i, s)| s.force + noise(i))
        .collect();
    let d = diagnose::diagnose(&[Recording::new(2.25, 22.35, depth, membrane)], &diagnose::Options::default(), None)
        .unwrap();
    assert!(!d.notes.iter().any(|n| n.starts_with("geometry:")), "{:?}", d.notes);
}
