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

/// Values a hostile file puts in a number's place.
const EXTREMES: [&str; 14] = [
    "NaN",
    "inf",
    "-inf",
    "1e300",
    "-1e300",
    "1e-300",
    "0",
    "-0",
    "18446744073709551615",
    "",
    "1e",
    "0x10",
    "1,5",
    "\u{0}",
];

/// One mutation of `text`, chosen by `kind` with parameters `at` and `pick`.
fn mutate(text: &str, kind: u8, at: usize, pick: usize) -> String {
    let bytes = text.as_bytes();
    let at = at % (bytes.len() + 1);
    let cut = |s: &str, i: usize| {
        let mut i = i.min(s.len());
        while !s.is_char_boundary(i) {
            i -= 1;
        }
        i
    };
    let i = cut(text, at);
    match kind % 12 {
        0 => text[..i].to_string(),
        1 => format!("{}{}{}", &text[..i], EXTREMES[pick % EXTREMES.len()], &text[i..]),
        2 => text.replace('\n', "\r"),
        3 => text.replace('\n', "\r\n"),
        4 => format!("\u{feff}{text}"),
        5 => format!("{}\u{0}{}", &text[..i], &text[i..]),
        6 => {
            // Replace the n-th number by an extreme value.
            let mut out = String::new();
            let mut n = 0;
            for (k, tok) in text.split_inclusive([',', '\n', ' ', '=']).enumerate() {
                let core = tok.trim_end_matches([',', '\n', ' ', '=']);
                if core.parse::<f64>().is_ok() && k % 7 == pick % 7 && n == 0 {
                    out.push_str(&tok.replacen(core, EXTREMES[pick % EXTREMES.len()], 1));
                    n += 1;
                } else {
                    out.push_str(tok);
                }
            }
            out
        }
        7 => {
            // Duplicate a line (metadata or a table header).
            let lines: Vec<&str> = text.lines().collect();
            let l = lines[pick % lines.len()];
            format!("{}\n{l}\n{}", &text[..i], &text[i..])
        }
        8 => format!("{}{}{}", &text[..i], "x".repeat(100_000), &text[i..]),
        9 => {
            // Misspell a key by dropping one character of it.
            let lines: Vec<&str> = text.lines().collect();
            let l = lines[pick % lines.len()];
            match l.find([' ', ':', '=']) {
                Some(end) if end > 1 => text.replacen(l, &format!("{}{}", &l[..end - 1], &l[end..]), 1),
                _ => text.to_string(),
            }
        }
        10 => {
            let junk: String = (0..64).map(|k| char::from(((pick * 31 + k * 17) % 256) as u8)).collect();
            format!("{}{junk}{}", &text[..i], &text[i..])
        }
        _ => text.repeat(2),
    }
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
    fn recordings_are_read_or_refused_with_the_file_named(kind in 0u8..12, at in 0usize..2000, pick in 0usize..1000) {
        check_recording(&mutate(&recording_text(), kind, at, pick));
    }

    #[test]
    fn twice_mutated_recordings_too(k1 in 0u8..12, k2 in 0u8..12, at in 0usize..2000, pick in 0usize..1000) {
        let once = mutate(&recording_text(), k1, at, pick);
        check_recording(&mutate(&once, k2, at / 2, pick / 3));
    }

    #[test]
    fn presets_are_read_or_refused_with_the_file_named(kind in 0u8..12, at in 0usize..2000, pick in 0usize..1000) {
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
