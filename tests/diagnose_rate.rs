//! `rate_dependence` across two recordings of one sample: a pair generated
//! blind by the independent generator with a power-law rate sensitivity
//! (m = 0.1, rates 10× apart) is named `rate_dependence` with m recovered
//! within its standard error band; the same pair with m = 0 raises no
//! alarm; one recording alone says why the entry is not tried. Library
//! calls only (no binary), so it builds without the CLI feature.

use keyhole::identify::diagnose::{self, hypotheses::Kind};
use keyhole::identify::synth::{self, Overrides, Protocol};
use keyhole::io::recording::Recording;

const SAMPLES: usize = 400;

/// A blind two-rate case (the analysis sees only the CSV text).
fn pair(effects: &[Kind], m: f64, seed: u64) -> (synth::Case, diagnose::Diagnosis) {
    let fixed = Overrides { protocol: Some(Protocol::TwoRates(10)), rate_exponent: Some(m) };
    let case = synth::generate_with(effects, seed, SAMPLES, &fixed).expect("generated");
    assert_eq!(case.recordings.len(), 2);
    let blind: Vec<Recording> = case
        .recordings
        .iter()
        .enumerate()
        .map(|(i, r)| Recording::parse(&r.to_csv_string(), &format!("pair-{i}.csv")).unwrap())
        .collect();
    let d = diagnose::diagnose(&blind, &diagnose::Options::default(), None).expect("diagnosed");
    (case, d)
}

#[test]
fn a_rate_dependent_pair_is_named_with_its_exponent() {
    let mut failures = vec![];
    for seed in [1u64, 2, 3] {
        let (case, d) = pair(&[Kind::RateDependence], 0.1, seed);
        let h = d.extended();
        let (m, se) = match &h.fit {
            Ok(f) => (f.value("rate_exponent"), f.error("rate_exponent")),
            Err(_) => (None, None),
        };
        println!(
            "seed {seed}: rates {:?} verdict {} effects {:?} m {m:?} ± {se:?} rms/σ {:.3}",
            d.samples.rates,
            d.verdict.id(),
            d.effects().iter().map(|k| k.id()).collect::<Vec<_>>(),
            h.rms() / case.truth.noise_n
        );
        let ok = d.verdict == Kind::RateDependence
            && matches!((m, se), (Some(m), Some(se)) if (m - 0.1).abs() <= 3.0 * se && se < 0.05)
            && h.rms() <= 1.3 * case.truth.noise_n;
        if !ok {
            failures.push(seed);
        }
        // The JSON names it among the effects with its exponent.
        let j = d.to_json();
        let effects = j["effects"].as_array().unwrap();
        assert!(
            effects.iter().any(|e| e["id"] == "rate_dependence" && e["params"]["rate_exponent"].is_number()),
            "{j}"
        );
    }
    assert!(failures.is_empty(), "seeds {failures:?}");
}

#[test]
fn a_rate_independent_pair_raises_no_alarm() {
    for seed in [1u64, 2, 3] {
        let (_, d) = pair(&[], 0.0, seed);
        println!("seed {seed}: verdict {} effects {:?}", d.verdict.id(), d.effects());
        assert!(d.scored(Kind::RateDependence).is_some(), "the entry is tried on two rates");
        assert_eq!(d.verdict, Kind::None, "seed {seed}");
        assert!(!d.effects().contains(&Kind::RateDependence), "seed {seed}");
    }
}

#[test]
fn one_recording_cannot_show_rate_dependence_and_says_why() {
    let fixed = Overrides { protocol: Some(Protocol::TwoRates(10)), rate_exponent: Some(0.1) };
    let case = synth::generate_with(&[Kind::RateDependence], 4, SAMPLES, &fixed).unwrap();
    let d = diagnose::diagnose(&case.recordings[..1], &diagnose::Options::default(), None).unwrap();
    assert!(d.scored(Kind::RateDependence).is_none());
    let note = d.notes.iter().find(|n| n.contains("rate_dependence is not tried")).expect("a note says why");
    assert!(note.contains("one recording"), "{note}");
    // Two recordings at one rate: too close to separate m from μ.
    let same = synth::generate_with(
        &[],
        4,
        SAMPLES,
        &Overrides { protocol: Some(Protocol::TwoRates(1)), ..Default::default() },
    )
    .unwrap();
    let d = diagnose::diagnose(&same.recordings, &diagnose::Options::default(), None).unwrap();
    assert!(d.scored(Kind::RateDependence).is_none());
    assert!(d.notes.iter().any(|n| n.contains("differ by less")), "{:?}", d.notes);
}

/// Rate dependence beside a kinematic effect (the evaluation's rate pairs):
/// a misread contact point or a compliant rig on a 10× rate pair, both named.
#[test]
fn rate_dependence_combines_with_a_kinematic_effect() {
    for (other, seed) in [(Kind::DisplacementOffset, 1u64), (Kind::InstrumentCompliance, 2)] {
        let (case, d) = pair(&[other, Kind::RateDependence], 0.1, seed);
        let mut named = d.effects();
        named.sort();
        println!("{} + rate_dependence: {:?} rms/σ {:.3}", other.id(), named, d.extended().rms() / case.truth.noise_n);
        let mut truth = case.truth.effects.clone();
        truth.sort();
        assert_eq!(named, truth, "{}", other.id());
    }
}

#[test]
fn an_impossible_rate_exponent_is_refused_by_name() {
    for m in [f64::NAN, -0.1, 1.5] {
        let fixed = Overrides { protocol: None, rate_exponent: Some(m) };
        let e = synth::generate_with(&[Kind::RateDependence], 1, 400, &fixed).unwrap_err();
        assert!(e.to_string().contains("rate exponent"), "{e}");
    }
}

/// Relaxation with bending on two rates (8×), a case of the seed-7
/// evaluation: `rate_dependence` is added first, and the relaxation must
/// still be able to join it (when the two excluded each other the final
/// model stopped at 13× the noise); the backward check then drops the rate
/// dependence.
#[test]
fn a_relaxation_read_first_as_rate_dependence_is_still_found() {
    let effects = [Kind::BendingStiffness, Kind::ViscoelasticRelaxation];
    let r = synth::run_case(&effects, 7000072, 2000).unwrap();
    let mut named = r.named.clone();
    named.sort();
    println!("named {named:?}, rms/σ {:.3}", r.extended_rms / r.truth.noise_n);
    let mut want = effects.to_vec();
    want.sort();
    assert_eq!(named, want);
    assert!(r.rms_ok());
}
