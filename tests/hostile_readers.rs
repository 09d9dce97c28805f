//! Property tests of the file readers under hostile input (issue 14): the
//! recording reader and the preset reader take mutated files — truncated,
//! junk inserted, cells replaced by extreme or non-finite numbers, CR-only
//! and CRLF line ends, a BOM, NUL bytes, duplicated metadata, misspelt keys
//! — and must return either a valid value (every number finite) or an error
//! that names the file, is one bounded message and never panics. The case
//! budget is fixed (64 per property) so `cargo test` stays fast.

use keyhole::io::preset::Preset;
use keyhole::io::recording::Recording;
use keyhole::LawKind;
use proptest::prelude::*;
use std::path::Path;

// The fuzzer's mutations, shared (one vocabulary for both).
#[path = "../examples/fuzz_inputs.rs"]
#[allow(dead_code)]
mod fuzz_inputs;
use fuzz_inputs::{mutate, MUTATIONS};

fn config() -> ProptestConfig {
    ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() }
}

/// A valid indentation recording: 12 rows of a rising curve.
fn recording_text() -> String {
    let d: Vec<f64> = (1..=12).map(|i| i as f64).collect();
    let f: Vec<f64> = d.iter().map(|d| 0.01 * d * d).collect();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("r.csv");
    let mut r = Recording::new(2.25, 22.35, d, f);
    r.set_meta("sample", "hostile");
    r.write(&p, false).unwrap();
    std::fs::read_to_string(&p).unwrap()
}

fn preset_text() -> String {
    let mut p = Preset::new("hostile", LawKind::FungDemiray, &[0.174839, 2.68764], -0.137631);
    p.viscoelastic = Some(keyhole::io::preset::Viscoelastic { g: vec![0.2], tau_s: vec![1.5] });
    p.to_toml()
}

fn check_recording(text: &str) {
    match Recording::parse(text, "hostile.csv") {
        Ok(r) => {
            assert!(r.displacement_mm.len() >= 3);
            assert!(r.displacement_mm.iter().chain(&r.force_n).all(|v| v.is_finite()));
            assert!(r.probe_radius_mm.is_finite() && r.clamp_radius_mm.is_finite());
        }
        Err(e) => {
            let m = e.to_string();
            assert!(m.contains("hostile.csv"), "{m}");
            assert!(m.len() < 1000, "the message echoes too much ({} chars): {}", m.len(), &m[..300]);
        }
    }
}

fn check_preset(text: &str) {
    match Preset::parse(text, Path::new("hostile.toml")) {
        Ok(p) => {
            p.validate(Path::new("hostile.toml")).unwrap();
            assert!(p.capsule.mu.is_finite() && p.capsule.offset.is_finite());
            assert!(p.law().unwrap().params().iter().all(|v| v.is_finite()));
        }
        Err(e) => {
            let m = e.to_string();
            assert!(m.contains("hostile.toml"), "{m}");
        }
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn recordings_are_read_or_refused_with_the_file_named(kind in 0u8..MUTATIONS, at in 0usize..2000, pick in 0usize..1000) {
        check_recording(&mutate(&recording_text(), kind, at, pick));
    }

    #[test]
    fn twice_mutated_recordings_too(k1 in 0u8..MUTATIONS, k2 in 0u8..MUTATIONS, at in 0usize..2000, pick in 0usize..1000) {
        let once = mutate(&recording_text(), k1, at, pick);
        check_recording(&mutate(&once, k2, at / 2, pick / 3));
    }

    #[test]
    fn presets_are_read_or_refused_with_the_file_named(kind in 0u8..MUTATIONS, at in 0usize..2000, pick in 0usize..1000) {
        check_preset(&mutate(&preset_text(), kind, at, pick));
    }

    #[test]
    fn arbitrary_bytes_never_panic_either_reader(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let text = String::from_utf8_lossy(&bytes);
        check_recording(&text);
        check_preset(&text);
    }
}

/// The CR-only file and the 100,000-character cell of the issue: the error
/// quotes a bounded excerpt, not the whole file or cell (defect 7).
#[test]
fn errors_quote_a_bounded_excerpt() {
    let text = recording_text();
    let cr = text.replace('\n', "\r");
    let e = Recording::parse(&cr, "cr.csv").unwrap_err().to_string();
    assert!(e.len() < 400 && !e.contains('\r'), "{e:?}");
    let huge = text.replacen("1,0.01", &format!("1,{}", "7".repeat(50_000) + "x"), 1);
    assert_ne!(huge, text);
    let e = Recording::parse(&huge, "huge.csv").unwrap_err().to_string();
    assert!(e.len() < 400 && e.contains("characters)"), "{} chars: {}", e.len(), &e[..e.len().min(300)]);
}

/// The misspellings of the issue: an error naming the key, file, line and
/// the nearest valid key (defect 4).
#[test]
fn misspelt_preset_keys_are_errors() {
    let text = preset_text();
    for (bad, good) in [
        ("[viscoelastic]", "[viscoelastc]"),
        ("gamma = 2.68764", "gama = 40"),
        ("mu_N_per_mm = 0.174839", "mu_n_per_mm = 99"),
    ] {
        let mutated = text.replacen(bad, good, 1);
        assert_ne!(mutated, text, "{bad}");
        let e = Preset::parse(&mutated, Path::new("typo.toml")).unwrap_err().to_string();
        assert!(e.contains("typo.toml") && e.contains("line") && e.contains("did you mean"), "{e}");
    }
}
