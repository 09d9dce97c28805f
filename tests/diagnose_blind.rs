//! The seeded blind set: the analysis sees only CSV text written by the
//! independent generator; one single case per catalogue entry and four
//! compound cases. Library calls only (no binary), so it builds without the
//! CLI feature.

use keyhole::identify::diagnose::hypotheses::Kind;
use keyhole::identify::synth;

/// Samples per blind case in the suite (the README's evaluation uses 2,000).
const SUITE_SAMPLES: usize = 400;

/// One case per catalogue entry (including `none`) and four compound
/// cases, blind, with the criteria (the full evaluation, 40 + 40
/// cases of 2,000 samples, is in the README).
#[test]
fn blind_set_names_every_hidden_effect() {
    let ev = synth::evaluate(Kind::ALL.len(), 4, 2026, SUITE_SAMPLES, None).expect("evaluation runs");
    let report = ev.report();
    println!("{report}");
    let (single, compound) = (ev.tally(false), ev.tally(true));
    assert!(single.right_fraction() >= 0.9, "{report}");
    assert!(compound.right_fraction() >= 0.75, "{report}");
    assert_eq!(ev.false_effects_on_none(), 0, "{report}");
    assert!(ev.rms_failures() <= 1, "{report}");
    // The main parameter is checked loosely: at 400 samples a compliance on a
    // staircase trades against γ (seed 2026006086: c 0.51 vs 0.30 mm/N with
    // the right verdict at the noise); the README's 2,000-sample run reports it.
    assert!(ev.main_failures() <= 1, "{report}");
    for k in Kind::ALL {
        assert_eq!(ev.outcomes.iter().filter(|o| !o.compound() && o.truth.effect == k).count(), 1, "{k:?}");
    }
}

/// The generator's curve solve at tolerance 1e-11 failed on these cases of
/// the 44 + 48 evaluation at seed 7 (shooting did not converge near 1 mm);
/// its retry at rounded depths generates them.
#[test]
fn the_generator_survives_a_failed_continuation() {
    for (kind, seed) in [(Kind::Preconditioning, 7000035), (Kind::RateDependence, 7000064)] {
        let case = synth::generate(kind, seed, 2000).unwrap_or_else(|e| panic!("{kind:?} seed {seed}: {e}"));
        assert!(case.recordings.iter().all(|r| r.force_n.iter().all(|f| f.is_finite())));
    }
}
