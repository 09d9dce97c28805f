//! Unit tests of the recording format: reading, validating and writing.

use super::*;
use std::fs;
use std::path::Path;

const HEAD: &str = "# keyhole-recording: 1\n# probe_radius_mm: 2.25\n# clamp_radius_mm: 22.35\n";

/// A valid recording text with the given header and rows after `HEAD`.
fn text_with(header: &str, rows: &[&str]) -> String {
    format!("{HEAD}{header}\n{}\n", rows.join("\n"))
}

fn parse_err(text: &str) -> RecordingError {
    Recording::parse(text, "t.csv").expect_err("expected a parse error")
}

fn three_rows() -> [&'static str; 3] {
    ["0.0,0.0", "0.5,0.1", "1.0,0.3"]
}

#[test]
fn parses_metadata_in_order_with_unknown_keys_and_comments() {
    let text = "# keyhole-recording: 1\n# a plain comment\n# sample: cap2\n\
                # probe_radius_mm: 2.25\n# clamp_radius_mm: 22.35\n# rate_mm_per_s: 1.0\n\
                # model: w = mu: x\n#\ndisplacement_mm,force_N\n0,0\n1,1\n2,4\n";
    let rec = Recording::parse(text, "t.csv").unwrap();
    let keys: Vec<&str> = rec.metadata.iter().map(|(k, _)| k.as_str()).collect();
    assert_eq!(keys, ["keyhole-recording", "sample", "probe_radius_mm", "clamp_radius_mm", "rate_mm_per_s", "model"]);
    assert_eq!(rec.meta("model"), Some("w = mu: x"));
    assert_eq!(rec.sample.as_deref(), Some("cap2"));
    assert_eq!(rec.rate_mm_per_s, Some(1.0));
    assert_eq!((rec.probe_radius_mm, rec.clamp_radius_mm), (2.25, 22.35));
    assert_eq!(rec.force_n, [0.0, 1.0, 4.0]);
    assert!(rec.warnings.is_empty());
}

#[test]
fn metadata_keys_are_trimmed_and_case_insensitive() {
    let text = "#  Keyhole-Recording : 1\n# PROBE_RADIUS_MM:2\n# Clamp_Radius_mm: 20\n\
                displacement_mm,force_N\n0,0\n1,1\n2,4\n";
    let rec = Recording::parse(text, "t.csv").unwrap();
    assert_eq!(rec.probe_radius_mm, 2.0);
    assert_eq!(rec.meta("probe_radius_mm"), Some("2"));
    assert_eq!(rec.metadata[1].0, "PROBE_RADIUS_MM", "original key kept");
}

#[test]
fn missing_required_key_is_an_error() {
    for key in [KEY_VERSION, KEY_PROBE, KEY_CLAMP] {
        let head: String = HEAD.lines().filter(|l| !l.contains(key)).map(|l| format!("{l}\n")).collect();
        let text = format!("{head}displacement_mm,force_N\n0,0\n1,1\n2,2\n");
        match parse_err(&text) {
            RecordingError::MissingKey { key: k, .. } => assert_eq!(k, key),
            other => panic!("{key}: {other}"),
        }
    }
}

#[test]
fn missing_required_column_is_an_error() {
    let err = parse_err(&text_with("time_s,force_N", &three_rows()));
    assert!(matches!(&err, RecordingError::MissingColumn { column, line: 4, .. } if column == "displacement_mm"));
    assert!(err.to_string().starts_with("t.csv:4: missing required column `displacement_mm`"));
    let err = parse_err(&text_with("displacement_mm,time_s", &three_rows()));
    assert!(matches!(&err, RecordingError::MissingColumn { column, .. } if column == "force_N"));
}

#[test]
fn non_numeric_cell_names_file_line_and_column() {
    let err = parse_err(&text_with("displacement_mm,force_N", &["0,0", "1,abc", "2,2"]));
    assert!(matches!(err, RecordingError::NotNumeric { line: 6, .. }));
    assert_eq!(err.to_string(), "t.csv:6: column `force_N`: not a number: `abc`");
    let err = parse_err(&text_with("displacement_mm,force_N", &["0,0", ",1", "2,2"]));
    assert!(matches!(err, RecordingError::NotNumeric { .. }), "empty cell");
}

#[test]
fn nan_and_infinite_values_are_errors() {
    for bad in ["nan", "NaN", "inf", "-inf", "infinity", "1e999"] {
        let err = parse_err(&text_with("displacement_mm,force_N", &["0,0", &format!("{bad},1"), "2,2"]));
        assert!(matches!(err, RecordingError::NotFinite { line: 6, .. }), "{bad}: {err}");
        assert!(err.to_string().contains("column `displacement_mm`"));
    }
    let text = HEAD.replace("2.25", "nan") + "displacement_mm,force_N\n0,0\n1,1\n2,2\n";
    assert!(matches!(parse_err(&text), RecordingError::NotFinite { line: 2, .. }));
}

#[test]
fn negative_or_zero_radius_is_an_error() {
    for bad in ["-2.25", "0", "-0"] {
        let text = HEAD.replace("2.25", bad) + "displacement_mm,force_N\n0,0\n1,1\n2,2\n";
        let err = parse_err(&text);
        assert!(matches!(&err, RecordingError::NegativeRadius { line: 2, key, .. } if key == KEY_PROBE), "{bad}");
    }
    let text = HEAD.replace("22.35", "-1") + "displacement_mm,force_N\n0,0\n1,1\n2,2\n";
    assert!(matches!(parse_err(&text), RecordingError::NegativeRadius { line: 3, .. }));
}

#[test]
fn probe_must_be_smaller_than_clamp() {
    for clamp in ["2.25", "1"] {
        let text = HEAD.replace("22.35", clamp) + "displacement_mm,force_N\n0,0\n1,1\n2,2\n";
        let err = parse_err(&text);
        assert!(matches!(err, RecordingError::ProbeNotSmallerThanClamp { .. }), "{clamp}: {err}");
        assert!(err.to_string().starts_with("t.csv:2:"));
    }
}

#[test]
fn decreasing_time_is_an_error_but_holds_are_fine() {
    let rec = Recording::parse(
        &text_with("time_s,displacement_mm,force_N", &["0,0,0", "1,1,1", "1,1,0.9", "2,0,0"]),
        "t.csv",
    )
    .unwrap();
    assert_eq!(rec.time_s, Some(vec![0.0, 1.0, 1.0, 2.0]));
    let err = parse_err(&text_with("time_s,displacement_mm,force_N", &["0,0,0", "1,1,1", "0.5,1,1"]));
    assert!(matches!(err, RecordingError::DecreasingTime { line: 7, .. }), "{err}");
    assert!(err.to_string().contains("column `time_s`"));
}

#[test]
fn fewer_than_three_rows_is_an_error() {
    let err = parse_err(&text_with("displacement_mm,force_N", &["0,0", "1,1"]));
    assert!(matches!(err, RecordingError::TooFewRows { rows: 2, .. }));
    let err = parse_err(&format!("{HEAD}displacement_mm,force_N\n"));
    assert!(matches!(err, RecordingError::TooFewRows { rows: 0, .. }));
    assert_eq!(Recording::parse(&text_with("displacement_mm,force_N", &three_rows()), "t.csv").unwrap().len(), 3);
}

#[test]
fn unknown_columns_are_ignored_with_a_warning() {
    let rec =
        Recording::parse(&text_with("displacement_mm,strain,force_N", &["0,9,0", "1,9,1", "2,x,4"]), "t.csv").unwrap();
    assert_eq!(rec.force_n, [0.0, 1.0, 4.0]);
    assert_eq!(rec.warnings.len(), 1);
    assert!(rec.warnings[0].contains("`strain`"), "{:?}", rec.warnings);
    assert!(rec.warnings[0].starts_with("t.csv:4:"));
}

#[test]
fn column_order_is_free() {
    let rec = Recording::parse(
        &text_with("cycle,force_N,time_s,displacement_mm", &["1,0.0,0,0", "1,0.5,1,1", "2,0.2,2,0.5"]),
        "t.csv",
    )
    .unwrap();
    assert_eq!(rec.displacement_mm, [0.0, 1.0, 0.5]);
    assert_eq!(rec.force_n, [0.0, 0.5, 0.2]);
    assert_eq!(rec.time_s, Some(vec![0.0, 1.0, 2.0]));
    assert_eq!(rec.cycle, Some(vec![1, 1, 2]));
}

#[test]
fn header_matching_ignores_case_and_spaces_and_accepts_aliases() {
    for header in [
        " DISPLACEMENT_MM , Force_n ",
        "Extension (mm),Load (N)",
        "displacement (mm),force (N)",
        "\"Extension (mm)\",\"LOAD (N)\"",
    ] {
        let rec =
            Recording::parse(&text_with(header, &three_rows()), "t.csv").unwrap_or_else(|e| panic!("{header}: {e}"));
        assert_eq!(rec.force_n, [0.0, 0.1, 0.3], "{header}");
        assert!(rec.warnings.is_empty(), "{header}");
    }
    for header in ["Time (s),Extension (mm),Load (N)", "time (s),displacement_mm,force_N"] {
        let rec = Recording::parse(&text_with(header, &["0,0,0", "1,1,1", "2,2,2"]), "t.csv").unwrap();
        assert_eq!(rec.time_s, Some(vec![0.0, 1.0, 2.0]), "{header}");
    }
}

#[test]
fn duplicate_column_is_an_error() {
    let err = parse_err(&text_with("displacement_mm,force_N,Load (N)", &["0,0,0", "1,1,1", "2,2,2"]));
    assert!(matches!(err, RecordingError::DuplicateColumn { .. }), "{err}");
}

#[test]
fn cycle_must_be_an_integer_from_one() {
    for bad in ["0", "-1", "1.5", "abc", ""] {
        let err = parse_err(&text_with("displacement_mm,force_N,cycle", &["0,0,1", &format!("1,1,{bad}"), "2,2,2"]));
        assert!(matches!(err, RecordingError::BadCycle { line: 6, .. }), "{bad}: {err}");
        assert!(err.to_string().contains("column `cycle`"));
    }
}

#[test]
fn blank_lines_after_header_are_skipped_and_lines_stay_true() {
    let text = format!("{HEAD}displacement_mm,force_N\n\n0,0\n   \n1,1\n\n2,2\n\n");
    assert_eq!(Recording::parse(&text, "t.csv").unwrap().len(), 3);
    // Line 9 is `1,x`: header on 4, then blank, `0,0`, spaces, blank.
    let text = format!("{HEAD}displacement_mm,force_N\n\n0,0\n   \n\n1,x\n");
    assert_eq!(parse_err(&text).to_string(), "t.csv:9: column `force_N`: not a number: `x`");
    let text = format!("{HEAD}displacement_mm,force_N\n0,0\n# a comment\n1,1\n2,x\n");
    assert!(parse_err(&text).to_string().starts_with("t.csv:8:"));
}

#[test]
fn wrong_cell_count_is_a_bad_row() {
    let err = parse_err(&text_with("displacement_mm,force_N", &["0,0", "1,1,1", "2,2"]));
    assert!(matches!(err, RecordingError::BadRow { line: 6, expected: 2, found: 3, .. }), "{err}");
    let err = parse_err(&text_with("displacement_mm,force_N", &["0,0", "1", "2,2"]));
    assert!(matches!(err, RecordingError::BadRow { found: 1, .. }), "{err}");
}

#[test]
fn other_versions_are_unsupported() {
    let err = parse_err(&(HEAD.replace("recording: 1", "recording: 2") + "displacement_mm,force_N\n0,0\n1,1\n2,2\n"));
    assert!(matches!(&err, RecordingError::UnsupportedVersion { line: 1, version, .. } if version == "2"));
}

#[test]
fn profiles_and_empty_files_are_not_recordings() {
    let profile = "# keyhole-profile: 1\n# probe_radius_mm: 2.25\nR_mm,r_mm\n1,2\n";
    let err = parse_err(profile);
    assert!(matches!(err, RecordingError::NotARecording { .. }));
    assert!(err.to_string().contains("profile"), "{err}");
    for empty in ["", "  \n\n", "\u{feff}"] {
        assert!(matches!(parse_err(empty), RecordingError::NotARecording { .. }), "{empty:?}");
    }
    assert!(matches!(parse_err(HEAD), RecordingError::NotARecording { .. }), "no header");
}

#[test]
fn crlf_line_endings_and_byte_order_mark_are_accepted() {
    let text =
        format!("\u{feff}{}", text_with("displacement_mm,force_N", &["0,0", "1,1", "2,x"]).replace('\n', "\r\n"));
    assert!(parse_err(&text).to_string().starts_with("t.csv:7: column `force_N`"));
    let ok = text.replace('x', "2");
    assert_eq!(Recording::parse(&ok, "t.csv").unwrap().force_n, [0.0, 1.0, 2.0]);
}

#[test]
fn bad_optional_rate_is_an_error() {
    let text = format!("{HEAD}# rate_mm_per_s: fast\ndisplacement_mm,force_N\n0,0\n1,1\n2,2\n");
    assert_eq!(parse_err(&text).to_string(), "t.csv:4: key `rate_mm_per_s`: not a number: `fast`");
}

#[test]
fn garbage_never_panics() {
    let garbage = [
        "\0\0\0",
        ",,,,\n,,,\n",
        "#\n#:\n# :\n:::",
        "\"unterminated\n",
        "# keyhole-recording: 1\n# probe_radius_mm: 1\n# clamp_radius_mm: 2\n\"a\nb\",\"c\n1,2\n",
        "# keyhole-recording: 1\n# probe_radius_mm: 1\n# clamp_radius_mm: 2\ndisplacement_mm,force_N\n\"1\n2\",3\n4,5\n6,7\n",
        "\u{feff}\u{feff}# keyhole-recording: 1",
        "displacement_mm,force_N\n1,2\n3,4\n5,6\n",
        "# keyhole-recording: 1\n# probe_radius_mm: 1e400\n# clamp_radius_mm: 2\n",
        "ÿÿÿ\r\r\r",
    ];
    for text in garbage {
        let result = std::panic::catch_unwind(|| Recording::parse(text, "g.csv"));
        let result = result.unwrap_or_else(|_| panic!("panicked on {text:?}"));
        let err = result.expect_err(text);
        assert!(err.to_string().starts_with("g.csv"), "{err}");
    }
}

fn full_recording() -> Recording {
    let mut rec = Recording::new(2.25, 22.35, vec![0.0, 0.1, 1e-300, 1.0 / 3.0], vec![-0.0, 5e20, 0.2, 7.0]);
    rec.time_s = Some(vec![0.0, 0.05, 0.05, 1.0]);
    rec.cycle = Some(vec![1, 1, 2, 2]);
    rec.set_meta("sample", "cap2");
    rec.set_meta("rate_mm_per_s", "2");
    rec.set_meta("operator", "a: b");
    rec
}

#[test]
fn round_trip_keeps_data_and_metadata() {
    let plain = Recording::new(2.25, 22.35, vec![0.5, 1.0, 1.5], vec![0.1, 0.2, 0.3]);
    assert_eq!(Recording::parse(&plain.to_csv_string(), "p.csv").unwrap(), plain);
    let rec = full_recording();
    let back = Recording::parse(&rec.to_csv_string(), "r.csv").unwrap();
    assert_eq!(back, rec);
    assert_eq!(back.displacement_mm[2].to_bits(), 1e-300f64.to_bits());
    assert!(back.force_n[0].is_sign_negative());
}

#[test]
fn writer_puts_typed_keys_first_then_the_rest() {
    let mut rec = full_recording();
    rec.metadata.insert(0, ("note".into(), "first in vec".into()));
    rec.probe_radius_mm = 3.0; // fields win over stale metadata strings
    let text = rec.to_csv_string();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        &lines[..8],
        [
            "# keyhole-recording: 1",
            "# probe_radius_mm: 3",
            "# clamp_radius_mm: 22.35",
            "# sample: cap2",
            "# rate_mm_per_s: 2",
            "# note: first in vec",
            "# operator: a: b",
            "time_s,displacement_mm,force_N,cycle",
        ]
    );
    assert_eq!(lines[9], "0.05,0.1,5e20,1");
}

#[test]
fn set_meta_replaces_or_appends_and_syncs_fields() {
    let mut rec = Recording::new(1.0, 10.0, vec![], vec![]);
    assert!(rec.is_empty());
    rec.set_meta("Probe_Radius_mm", "1.5");
    assert_eq!(rec.probe_radius_mm, 1.5);
    assert_eq!(rec.meta("probe_radius_mm"), Some("1.5"));
    assert_eq!(rec.metadata.len(), 3, "replaced, not appended");
    rec.set_meta("lab", "x");
    assert_eq!(rec.meta("LAB"), Some("x"));
    assert_eq!(rec.metadata.len(), 4);
    assert_eq!(rec.meta("absent"), None);
}

#[test]
fn write_refuses_to_overwrite_and_leaves_no_temp_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.csv");
    let rec = full_recording();
    rec.write(&path, false).unwrap();
    assert_eq!(Recording::read(&path).unwrap(), rec);
    let err = rec.write(&path, false).unwrap_err();
    assert!(matches!(err, RecordingError::WouldOverwrite { .. }));
    assert!(err.to_string().contains("out.csv"));
    let mut changed = rec.clone();
    changed.force_n[3] = 8.0;
    changed.write(&path, true).unwrap();
    assert_eq!(Recording::read(&path).unwrap().force_n[3], 8.0);
    let names: Vec<_> = fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, ["out.csv"]);
}

#[test]
fn write_refuses_what_the_reader_would_reject() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.csv");
    let short = Recording::new(1.0, 10.0, vec![0.0, 1.0], vec![0.0, 1.0]);
    assert!(matches!(short.write(&path, false), Err(RecordingError::TooFewRows { .. })));
    let mut ragged = Recording::new(1.0, 10.0, vec![0.0, 1.0, 2.0], vec![0.0, 1.0]);
    assert!(matches!(ragged.write(&path, false), Err(RecordingError::ColumnLengthMismatch { .. })));
    ragged.force_n = vec![0.0, f64::NAN, 1.0];
    assert!(matches!(ragged.write(&path, false), Err(RecordingError::NotFinite { .. })));
    assert!(!path.exists());
}

#[test]
fn read_missing_file_names_the_path() {
    let err = Recording::read(Path::new("no/such/file.csv")).unwrap_err();
    assert!(matches!(err, RecordingError::Io { .. }));
    assert!(err.to_string().starts_with("no/such/file.csv: "), "{err}");
}

#[test]
fn reads_reference_cap1() {
    let rec = Recording::read(Path::new("../shared/data/reference-indentation/cap1.csv")).unwrap();
    assert_eq!(rec.len(), 32);
    assert_eq!(rec.displacement_mm[0], 0.5);
    assert_eq!(rec.meta("mu_N_per_mm"), Some("0.174839"));
    assert_eq!(rec.sample.as_deref(), Some("cap1"));
    assert_eq!(rec.time_s, None);
    assert!(rec.warnings.is_empty());
}

#[test]
fn reference_profile_is_not_a_recording() {
    let err = Recording::read(Path::new("../shared/data/reference-indentation/cap1-profile-d6.csv")).unwrap_err();
    assert!(matches!(err, RecordingError::NotARecording { .. }), "{err}");
    assert!(err.to_string().contains("cap1-profile-d6.csv"));
    assert!(err.to_string().contains("profile"));
}

const COMPRESSION_HEAD: &str = "# keyhole-recording: 1\n# geometry: compression\n# capsule_radius_mm: 0.0325\n";

#[test]
fn compression_recording_reads_without_probe_and_clamp() {
    let text =
        format!("{COMPRESSION_HEAD}# prestretch: 1.05\ndisplacement_mm,force_N\n0.01,1e-4\n0.02,3e-4\n0.03,7e-4\n");
    let rec = Recording::parse(&text, "c.csv").unwrap();
    assert_eq!(rec.rig, Rig::Compression { capsule_radius_mm: 0.0325, prestretch: 1.05 });
    let alpha = rec.approach().unwrap();
    assert!((alpha[1] - 0.02 / (2.0 * 0.0325 * 1.05)).abs() < 1e-15);
    assert!(rec.warnings.is_empty());
    // Prestretch defaults to 1; `indentation` is the shared format.
    let plain = format!("{COMPRESSION_HEAD}displacement_mm,force_N\n0.01,1\n0.02,2\n0.03,3\n");
    assert_eq!(
        Recording::parse(&plain, "c.csv").unwrap().rig,
        Rig::Compression { capsule_radius_mm: 0.0325, prestretch: 1.0 }
    );
    let ind = format!("# geometry: Indentation\n{}", text_with("displacement_mm,force_N", &three_rows()));
    assert_eq!(Recording::parse(&ind, "i.csv").unwrap().rig, Rig::Indentation);
    assert_eq!(Recording::parse(&ind, "i.csv").unwrap().approach(), None);
}

#[test]
fn compression_recording_bad_input_is_named() {
    let rows = "displacement_mm,force_N\n0.01,1\n0.02,2\n0.03,3\n";
    let e = parse_err(&format!("# keyhole-recording: 1\n# geometry: tension\n{rows}"));
    assert!(matches!(e, RecordingError::UnknownGeometry { line: 2, .. }), "{e}");
    assert!(e.to_string().contains("t.csv:2") && e.to_string().contains("tension"), "{e}");
    let e = parse_err(&format!("# keyhole-recording: 1\n# geometry: compression\n{rows}"));
    assert!(matches!(&e, RecordingError::MissingKey { key, .. } if key == "capsule_radius_mm"), "{e}");
    let e = parse_err(&format!("# keyhole-recording: 1\n# geometry: compression\n# capsule_radius_mm: -1\n{rows}"));
    assert!(matches!(e, RecordingError::NegativeRadius { line: 3, .. }), "{e}");
    let e = parse_err(&format!("{COMPRESSION_HEAD}# prestretch: 0.9\n{rows}"));
    assert!(matches!(e, RecordingError::BadPrestretch { line: 4, .. }), "{e}");
    let e = parse_err(&format!("{COMPRESSION_HEAD}# prestretch: lots\n{rows}"));
    assert!(matches!(e, RecordingError::NotNumeric { line: 4, .. }), "{e}");
    // An approach of a whole diameter (0.065 mm) or more is impossible.
    let e = parse_err(&format!("{COMPRESSION_HEAD}displacement_mm,force_N\n0.01,1\n0.065,2\n0.03,3\n"));
    assert!(matches!(e, RecordingError::ApproachBeyondDiameter { line: 6, .. }), "{e}");
    assert!(e.to_string().contains("diameter"), "{e}");
    // The shared format's rules still hold in a compression recording.
    let e = parse_err(&format!("{COMPRESSION_HEAD}displacement_mm,force_N\n0.01,1\n0.02,nan\n0.03,3\n"));
    assert!(matches!(e, RecordingError::NotFinite { line: 6, .. }), "{e}");
    let e = parse_err(&format!("{COMPRESSION_HEAD}force_N\n1\n2\n3\n"));
    assert!(matches!(e, RecordingError::MissingColumn { .. }), "{e}");
    // Probe and clamp keys do not apply: kept, warned about.
    let rec = Recording::parse(&format!("{COMPRESSION_HEAD}# probe_radius_mm: 2\n{rows}"), "t.csv").unwrap();
    assert_eq!(rec.warnings.len(), 1);
    assert!(rec.warnings[0].contains("probe_radius_mm"), "{:?}", rec.warnings);
}

#[test]
fn compression_recording_round_trips() {
    let mut rec = Recording::new_compression(0.0325, 1.02, vec![0.0, 0.01, 0.03], vec![0.0, 1e-4, 9e-4]);
    rec.set_meta("sample", "liu");
    rec.set_meta("prestretch", "1.03");
    assert_eq!(rec.rig, Rig::Compression { capsule_radius_mm: 0.0325, prestretch: 1.03 });
    let text = rec.to_csv_string();
    assert!(
        text.starts_with(
            "# keyhole-recording: 1\n# geometry: compression\n# capsule_radius_mm: 0.0325\n# prestretch: 1.03\n"
        ),
        "{text}"
    );
    assert!(!text.contains("probe_radius_mm"));
    assert_eq!(Recording::parse(&text, "c.csv").unwrap(), rec);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("c.csv");
    rec.write(&path, false).unwrap();
    assert!(matches!(rec.write(&path, false), Err(RecordingError::WouldOverwrite { .. })));
}
