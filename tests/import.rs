//! `keyhole import` and reading machine exports directly: each vendor
//! fixture (tests/fixtures/import/, written by make_fixtures.py there; the
//! Zwick workbook is built here with rust_xlsxwriter) imports to the
//! expected recording, every tolerance quirk has a test, bad input is
//! refused with file, line and column, and `fit`/`diagnose` on an export
//! equal `fit`/`diagnose` on its imported recording.

mod common;

use common::{keyhole, stderr, stdout};
use keyhole::io::import::{
    self, units, ColumnChoice, ColumnRef, Contact, ImportError, ImportOptions, Invert, Setup, SheetChoice,
};
use keyhole::io::recording::{Base, BulkRig, BulkShape, Recording, Rig};
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/import").join(name)
}

fn sphere(radius: f64, thickness: f64) -> Setup {
    Setup::Bulk(BulkRig {
        shape: BulkShape::Sphere,
        indenter_radius_mm: radius,
        specimen_thickness_mm: Some(thickness),
        base: Base::Bonded,
    })
}

fn options(setup: Setup) -> ImportOptions {
    ImportOptions {
        format: import::Format::Auto,
        sheet: None,
        columns: ColumnChoice::default(),
        invert: Invert::Auto,
        contact: Contact::Auto,
        decimal: None,
        setup,
    }
}

fn one(bytes: &[u8], name: &str, o: &ImportOptions) -> Recording {
    let mut v = import::import_bytes(bytes, name, o).unwrap_or_else(|e| panic!("{name}: {e}"));
    assert_eq!(v.len(), 1);
    v.remove(0).recording
}

fn read(name: &str) -> Vec<u8> {
    std::fs::read(fixture(name)).unwrap()
}

fn err(bytes: &[u8], name: &str, o: &ImportOptions) -> String {
    match import::import_bytes(bytes, name, o) {
        Ok(_) => panic!("{name}: expected an error"),
        Err(e) => e.to_string(),
    }
}

fn meta<'a>(r: &'a Recording, key: &str) -> &'a str {
    r.meta(key).unwrap_or_else(|| panic!("no `# {key}` in {:?}", r.metadata))
}

// ---------------------------------------------------------------- Instron

#[test]
fn instron_bluehill_imports_values_units_sign_and_contact() {
    let o = options(sphere(2.5, 10.0));
    let r = one(&read("instron_bluehill_ramp_hold.csv"), "instron.csv", &o);
    assert!(meta(&r, "source_format").starts_with("instron-bluehill-csv"));
    assert!(meta(&r, "sign").contains("both negated"), "{}", meta(&r, "sign"));
    // True contact at extension 0 (the generator's approach is 0.5 mm long,
    // 0.025 mm a sample). A sphere's force rises as d^1.5, so a threshold
    // finds contact late, by up to the depth where the Hertz force of the
    // generator (E 0.004 MPa, R 2.5 mm) reaches 5 noise s.d. (0.5 mN
    // uniform noise: s.d. 0.29 mN): (1.44e-3/0.0112)^(2/3) = 0.25 mm; it
    // said 0.075 ± 0.125. The fitted onset is within its uncertainty and
    // one row of the truth.
    let shift: f64 = meta(&r, "contact_shift_mm").parse().unwrap();
    let unc: f64 = meta(&r, "contact_uncertainty_mm").parse().unwrap();
    assert!(shift.abs() <= unc && shift.abs() <= 0.025 + 1e-9 && unc < 0.05, "contact {shift} ± {unc}");
    assert!(meta(&r, "contact_method").contains("refined by fitting"), "{}", meta(&r, "contact_method"));
    assert!(r.displacement_mm[0].abs() < 1e-12, "depth starts at contact");
    // Thousands separators inside quotes: "1,004.00000" s.
    let t = r.time_s.as_ref().unwrap();
    let i = t.iter().position(|&x| x == 1004.0).expect("time 1,004.00000 read as 1004");
    let tare: f64 = r.meta("force_tare_N").map_or(0.0, |v| v.parse().unwrap());
    assert!((r.force_n[i] - (0.02641 - tare)).abs() < 1e-12, "{} vs {}", r.force_n[i], 0.02641 - tare);
    assert!((r.displacement_mm[i] - (1.5 - shift)).abs() < 1e-12);
    // Vendor metadata understood.
    assert_eq!(r.sample.as_deref(), Some("liver-slab-07"));
    assert_eq!(r.rate_mm_per_s, Some(0.5), "30 mm/min");
    assert_eq!(meta(&r, "machine"), "5944 Single Column");
    assert!(
        meta(&r, "source_columns").contains("column 3 `Load` [N, from units row] x -1"),
        "{}",
        meta(&r, "source_columns")
    );
    assert!(matches!(r.rig, Rig::Bulk(_)));
}

#[test]
fn line_ends_and_a_bom_do_not_change_the_recording() {
    let o = options(sphere(2.5, 10.0));
    let crlf = read("instron_bluehill_ramp_hold.csv");
    let text = String::from_utf8(crlf.clone()).unwrap();
    let lf = text.replace("\r\n", "\n");
    let cr = text.replace("\r\n", "\r");
    let bom = format!("\u{feff}{lf}");
    let base = one(&crlf, "x.csv", &o);
    for variant in [lf, cr, bom] {
        let r = one(variant.as_bytes(), "x.csv", &o);
        assert_eq!(r.displacement_mm, base.displacement_mm);
        assert_eq!(r.force_n, base.force_n);
        assert_eq!(r.time_s, base.time_s);
    }
}

#[test]
fn a_repeated_header_block_is_skipped() {
    let o = options(sphere(2.5, 10.0));
    let text = String::from_utf8(read("instron_bluehill_ramp_hold.csv")).unwrap();
    let lines: Vec<&str> = text.split("\r\n").collect();
    let mut repeated: Vec<&str> = lines[..40].to_vec();
    repeated.extend(["\"Time\",\"Extension\",\"Load\"", "\"(s)\",\"(mm)\",\"(N)\""]);
    repeated.extend(&lines[40..]);
    let a = one(text.as_bytes(), "a.csv", &o);
    let b = one(repeated.join("\r\n").as_bytes(), "b.csv", &o);
    assert_eq!(a.force_n, b.force_n);
    assert!(meta(&b, "source_reading").contains("1 repeated header block(s) skipped"));
}

#[test]
fn time_going_back_is_refused_with_its_line() {
    let o = options(sphere(2.5, 10.0));
    let text = String::from_utf8(read("instron_bluehill_ramp_hold.csv")).unwrap();
    let bad = text.replacen("\"0.15000\",", "\"0.01000\",", 1);
    let e = err(bad.as_bytes(), "bad.csv", &o);
    // Header at line 8, units 9, data from line 10: the fourth sample is line 13.
    assert!(e.contains("bad.csv:13") && e.contains("time goes back") && e.contains("`Time`"), "{e}");
}

#[test]
fn a_bad_cell_is_named_by_file_line_and_column() {
    let o = options(sphere(2.5, 10.0));
    let text = String::from_utf8(read("instron_bluehill_ramp_hold.csv")).unwrap();
    let bad = text.replacen("\"0.00019\"", "\"0.0x19\"", 1);
    let e = err(bad.as_bytes(), "bad.csv", &o);
    assert!(e.contains("bad.csv:12") && e.contains("column 3 `Load`") && e.contains("`0.0x19`"), "{e}");
    // A 100,000-character cell (and header) is quoted cut, with its length:
    // the fuzz campaign found the importer echoing such cells whole.
    let long = format!("0.0x{}", "9".repeat(100_000));
    let e = err(text.replacen("\"0.00019\"", &format!("\"{long}\""), 1).as_bytes(), "bad.csv", &o);
    assert!(e.len() < 400 && e.contains("(100004 characters)"), "{} characters: {:.300}", e.len(), e);
    let e = err(text.replacen("\"Load\"", &format!("\"L{}\"", "o".repeat(100_000)), 1).as_bytes(), "bad.csv", &o);
    assert!(e.len() < 1000 && e.contains("characters)"), "{} characters: {:.300}", e.len(), e);
}

#[test]
fn an_unknown_unit_is_refused_naming_it_and_the_flag() {
    let o = options(sphere(2.5, 10.0));
    let text = String::from_utf8(read("instron_bluehill_ramp_hold.csv")).unwrap();
    let bad = text.replacen("\"(N)\"", "\"(stone)\"", 1);
    let e = err(bad.as_bytes(), "bad.csv", &o);
    assert!(e.contains("unknown unit `stone`") && e.contains("--units") && e.contains("`Load`"), "{e}");
    // ... and --units overrides it.
    let mut o2 = o.clone();
    o2.columns.units = Some(units::parse_units_flag("s,mm,N").unwrap());
    let r = one(bad.as_bytes(), "bad.csv", &o2);
    assert!(meta(&r, "source_columns").contains("from --units"));
}

// ---------------------------------------------------------------- Zwick

#[test]
fn zwick_text_export_with_decimal_commas_semicolons_and_latin1() {
    let o = options(Setup::Bulk(BulkRig {
        shape: BulkShape::Punch,
        indenter_radius_mm: 1.0,
        specimen_thickness_mm: None,
        base: Base::Bonded,
    }));
    let bytes = read("zwick_testxpert_de.txt");
    assert!(std::str::from_utf8(&bytes).is_err(), "the fixture is Latin-1, as testXpert writes on Windows");
    let r = one(&bytes, "zwick.txt", &o);
    assert!(meta(&r, "source_format").starts_with("zwick-testxpert"));
    let reading = meta(&r, "source_reading");
    assert!(
        reading.contains("Latin-1") && reading.contains("delimiter `;`") && reading.contains("decimal comma"),
        "{reading}"
    );
    assert!(reading.contains("1 repeated header block(s) skipped"), "{reading}");
    assert!(meta(&r, "source_columns").contains("`Prüfzeit`"), "{}", meta(&r, "source_columns"));
    assert_eq!(r.sample.as_deref(), Some("S-3"));
    assert_eq!(meta(&r, "machine"), "Z005");
    assert!((r.rate_mm_per_s.unwrap() - 10.0 / 60.0).abs() < 1e-12);
    // 240 rows, the approach (d < 0) dropped: contact near d = 0.
    let shift: f64 = meta(&r, "contact_shift_mm").parse().unwrap();
    assert!(shift.abs() < 0.05, "{shift}");
    // Decimal commas: the last row's force 8/3 * 0.05 * 1.19375 mm ≈ 0.159 N.
    let last = *r.force_n.last().unwrap();
    assert!((last - 8.0 / 3.0 * 0.05 * (-0.3 + 239.0 * 1.5 / 240.0)).abs() < 3e-3, "{last}");
}

/// A testXpert-like workbook: one sheet per specimen (German and French
/// headers with a units row), and a results sheet without a data table.
fn zwick_workbook(dir: &Path) -> PathBuf {
    use rust_xlsxwriter::Workbook;
    let mut book = Workbook::new();
    let results = book.add_worksheet().set_name("Ergebnisse").unwrap();
    results.write_string(0, 0, "Probe").unwrap();
    results.write_string(0, 1, "Fmax").unwrap();
    results.write_string(1, 0, "Probe 1").unwrap();
    for (name, headers) in [
        ("Probe 1", ["Prüfzeit", "Standardkraft", "Dehnung"]),
        ("Éprouvette 2", ["Temps d'essai", "Force standard", "Allongement"]),
    ] {
        let sheet = book.add_worksheet().set_name(name).unwrap();
        for (c, h) in headers.iter().enumerate() {
            sheet.write_string(0, c as u16, *h).unwrap();
        }
        for (c, u) in ["s", "N", "mm"].iter().enumerate() {
            sheet.write_string(1, c as u16, *u).unwrap();
        }
        let scale = if name == "Probe 1" { 1.0 } else { 2.0 };
        for i in 0..80u32 {
            let d = -0.2 + f64::from(i) * 0.01;
            let f = if d > 0.0 { scale * 0.1 * d } else { 0.0 } + 1e-5 * f64::from(i % 3);
            sheet.write_number(i + 2, 0, f64::from(i) * 0.1).unwrap();
            sheet.write_number(i + 2, 1, f).unwrap();
            sheet.write_number(i + 2, 2, d).unwrap();
        }
    }
    let path = dir.join("zwick.xlsx");
    book.save(&path).unwrap();
    path
}

fn punch() -> Setup {
    Setup::Bulk(BulkRig {
        shape: BulkShape::Punch,
        indenter_radius_mm: 1.0,
        specimen_thickness_mm: None,
        base: Base::Bonded,
    })
}

#[test]
fn zwick_xlsx_sheets_by_name_number_and_all() {
    let dir = tempfile::tempdir().unwrap();
    let path = zwick_workbook(dir.path());
    let mut o = options(punch());
    let e = import::import_file(&path, &o).unwrap_err().to_string();
    assert!(e.contains("2 sheets with data") && e.contains("Probe 1") && e.contains("--sheet"), "{e}");
    o.sheet = Some(SheetChoice::parse("Probe 1"));
    let de = import::import_file(&path, &o).unwrap().remove(0);
    assert!(meta(&de.recording, "source_format").contains("sheet `Probe 1`"));
    assert!(meta(&de.recording, "source_columns").contains("`Standardkraft`"));
    o.sheet = Some(SheetChoice::parse("3"));
    let fr = import::import_file(&path, &o).unwrap().remove(0);
    assert!(
        meta(&fr.recording, "source_columns").contains("`Allongement`"),
        "{}",
        meta(&fr.recording, "source_columns")
    );
    // The French specimen is twice as stiff.
    let ratio = fr.recording.force_n.last().unwrap() / de.recording.force_n.last().unwrap();
    assert!((ratio - 2.0).abs() < 1e-3, "{ratio}");
    o.sheet = Some(SheetChoice::All);
    assert_eq!(import::import_file(&path, &o).unwrap().len(), 2);
    o.sheet = Some(SheetChoice::parse("Probe 9"));
    let e = import::import_file(&path, &o).unwrap_err().to_string();
    assert!(e.contains("no such sheet") && e.contains("Ergebnisse"), "{e}");
}

// ---------------------------------------------------------------- Mach-1, CellScale

#[test]
fn mach1_tagged_blocks_in_gram_force() {
    let o = options(sphere(1.5, 6.0));
    let r = one(&read("mach1_sphere.txt"), "mach1.txt", &o);
    assert!(meta(&r, "source_format").starts_with("mach1-text"));
    let cols = meta(&r, "source_columns");
    assert!(cols.contains("`Fz, gf` [gf, from header] x 0.00980665 x -1"), "{cols}");
    assert!(cols.contains("`Position (z), mm`"), "{cols}");
    assert!(meta(&r, "source_reading").contains("1 repeated header block(s) skipped"));
    assert!(meta(&r, "vendor_mach_1_file__mechanical_tester").contains("v500css"));
    // Contact at z = 4.2 mm (the generator's surface). A threshold finds it
    // late by up to the depth where its Hertz force (0.0218 d^1.5 N)
    // reaches 5 noise s.d. (0.05 gf uniform: s.d. 2.8e-4 N), 0.16 mm; it
    // said 4.29 ± 0.065. The fitted onset is within its uncertainty and
    // 0.03 mm (six rows) of the truth.
    let shift: f64 = meta(&r, "contact_shift_mm").parse().unwrap();
    let unc: f64 = meta(&r, "contact_uncertainty_mm").parse().unwrap();
    assert!((shift - 4.2).abs() <= unc && (shift - 4.2).abs() <= 0.03 + 1e-9 && unc < 0.06, "{shift} ± {unc}");
    assert_eq!(
        r.len(),
        190 - r.meta("approach_rows_dropped").map_or(0, |v| v.split(' ').next().unwrap().parse::<usize>().unwrap())
    );
}

#[test]
fn cellscale_micrometres_and_micronewtons() {
    let o = options(sphere(0.2, 2.0));
    let r = one(&read("cellscale_microsquisher.csv"), "cs.csv", &o);
    assert!(meta(&r, "source_format").starts_with("cellscale-csv"));
    let cols = meta(&r, "source_columns");
    assert!(cols.contains("`Displacement_um` [µm, from header] x 0.001"), "{cols}");
    assert!(cols.contains("`Force_uN` [µN, from header] x 0.000001"), "{cols}");
    assert_eq!(r.sample, None, "`Sample Size (um)` is not a specimen name");
    assert_eq!(meta(&r, "vendor_test_name"), "gel-bead-compression");
    let d_max = r.displacement_mm.iter().copied().fold(0.0, f64::max);
    assert!((d_max - 0.179).abs() < 0.01, "{d_max}");
}

// ---------------------------------------------------------------- generic

fn membrane() -> Setup {
    Setup::Indentation { probe_radius_mm: 2.25, clamp_radius_mm: 22.35 }
}

#[test]
fn generic_tsv_with_column_flags_units_bom_cr_and_trailing_tabs() {
    let mut o = options(membrane());
    let bytes = read("generic_home_made.tsv");
    let e = err(&bytes, "g.tsv", &o);
    assert!(e.contains("no displacement column recognised") && e.contains("--displacement-column"), "{e}");
    o.columns.displacement = Some(ColumnRef::parse("z"));
    o.columns.force = Some(ColumnRef::parse("F"));
    let e = err(&bytes, "g.tsv", &o);
    assert!(e.contains("states no unit") && e.contains("--units"), "{e}");
    o.columns = ColumnChoice {
        time: Some(ColumnRef::parse("1")),
        displacement: Some(ColumnRef::parse("z")),
        force: Some(ColumnRef::parse("F")),
        units: Some(units::parse_units_flag("ms,um,mN").unwrap()),
    };
    let r = one(&bytes, "g.tsv", &o);
    assert!(meta(&r, "source_reading").contains("delimiter tab"));
    let t = r.time_s.as_ref().unwrap();
    assert!((t[1] - t[0] - 0.1).abs() < 1e-12, "ms → s");
    let d_max = r.displacement_mm.iter().copied().fold(0.0, f64::max);
    assert!((d_max - (5.66 - meta(&r, "contact_shift_mm").parse::<f64>().unwrap())).abs() < 1e-9);
    o.columns.force = Some(ColumnRef::parse("9"));
    let e = err(&bytes, "g.tsv", &o);
    assert!(e.contains("--force-column 9") && e.contains("4 columns"), "{e}");
}

#[test]
fn contact_and_invert_flags_do_what_they_say() {
    let bytes = read("instron_bluehill_ramp_hold.csv");
    let mut o = options(sphere(2.5, 10.0));
    o.contact = Contact::None;
    o.invert = Invert::No;
    let raw = one(&bytes, "x.csv", &o);
    assert!(raw.force_n.iter().copied().fold(0.0, f64::min) < -0.02, "signs as exported");
    assert!((raw.displacement_mm[0] - 0.5).abs() < 1e-12);
    o.invert = Invert::Yes;
    o.contact = Contact::At(-0.1);
    let r = one(&bytes, "x.csv", &o);
    assert!((r.displacement_mm[0] - 0.0).abs() < 1e-9, "first row at or past -0.1 mm, shifted to 0");
    assert_eq!(meta(&r, "contact_shift_mm"), "-0.1");
}

// ---------------------------------------------------------------- command line

fn run_ok(args: &[&str]) -> String {
    let o = keyhole(args);
    assert!(o.status.success(), "keyhole {args:?}: {}", stderr(&o));
    stdout(&o)
}

/// The JSON report without what may differ between the two routes.
fn report(args: &[&str]) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(&run_ok(args)).unwrap();
    for key in ["seconds", "recording", "recordings"] {
        v.as_object_mut().unwrap().remove(key);
    }
    v
}

const BULK_FIXTURES: [(&str, &[&str]); 4] = [
    (
        "instron_bluehill_ramp_hold.csv",
        &["--geometry", "bulk-sphere", "--indenter-radius-mm", "2.5", "--specimen-thickness-mm", "10"],
    ),
    ("mach1_sphere.txt", &["--geometry", "bulk-sphere", "--indenter-radius-mm", "1.5", "--specimen-thickness-mm", "6"]),
    (
        "cellscale_microsquisher.csv",
        &["--geometry", "bulk-sphere", "--indenter-radius-mm", "0.2", "--specimen-thickness-mm", "2"],
    ),
    ("zwick_testxpert_de.txt", &["--geometry", "bulk-punch", "--indenter-radius-mm", "1"]),
];

#[test]
fn fit_and_diagnose_on_each_export_equal_fit_and_diagnose_on_its_imported_recording() {
    let dir = tempfile::tempdir().unwrap();
    for (name, geometry) in BULK_FIXTURES {
        let export = fixture(name);
        let out = dir.path().join(format!("{name}.rec.csv"));
        let mut args = vec!["import", export.to_str().unwrap(), "--out", out.to_str().unwrap()];
        args.extend(geometry);
        run_ok(&args);
        for cmd in ["fit", "diagnose"] {
            let mut direct = vec![cmd, export.to_str().unwrap(), "--json"];
            direct.extend(geometry);
            let a = report(&direct);
            let b = report(&[cmd, out.to_str().unwrap(), "--json"]);
            assert_eq!(a, b, "{cmd} {name}");
            let e = if cmd == "fit" { &a["params"]["E_MPa"] } else { &a["extended"]["params"]["E_MPa"] };
            assert!(e.as_f64().unwrap() > 0.0, "{cmd} {name}: {a}");
        }
    }
}

#[test]
fn fit_and_diagnose_on_a_membrane_export_equal_the_imported_recording() {
    let dir = tempfile::tempdir().unwrap();
    let export = fixture("generic_home_made.tsv");
    let out = dir.path().join("g.csv");
    let flags = [
        "--geometry",
        "indentation",
        "--probe-radius-mm",
        "2.25",
        "--clamp-radius-mm",
        "22.35",
        "--units",
        "ms,um,mN",
        "--time-column",
        "t",
        "--displacement-column",
        "z",
        "--force-column",
        "F",
    ];
    let mut args = vec!["import", export.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend(flags);
    run_ok(&args);
    for cmd in ["fit", "diagnose"] {
        let mut direct = vec![cmd, export.to_str().unwrap(), "--json"];
        direct.extend(flags);
        assert_eq!(report(&direct), report(&[cmd, out.to_str().unwrap(), "--json"]), "{cmd}");
    }
}

#[test]
fn import_refuses_to_overwrite_without_force_and_needs_the_geometry() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.csv");
    std::fs::write(&out, "mine").unwrap();
    let export = fixture("mach1_sphere.txt");
    let geometry = ["--geometry", "bulk-sphere", "--indenter-radius-mm", "1.5"];
    let mut args = vec!["import", export.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend(geometry);
    let o = keyhole(&args);
    assert!(!o.status.success() && stderr(&o).contains("refusing to overwrite"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "mine");
    args.push("--force");
    run_ok(&args);
    assert!(Recording::read(&out).is_ok());
    let o = keyhole(&["import", export.to_str().unwrap(), "--out", dir.path().join("s.csv").to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("--geometry"), "{}", stderr(&o));
    // fit on an export without geometry says how to read it.
    let o = keyhole(&["fit", export.to_str().unwrap()]);
    assert!(!o.status.success() && stderr(&o).contains("keyhole import"), "{}", stderr(&o));
}

#[test]
fn import_errors_are_import_errors_not_panics() {
    let o = options(membrane());
    for bytes in [&b""[..], b"\x00\x01\x02", b"a,b\nc,d\n", b"PK\x03\x04garbage"] {
        let r = import::import_bytes(bytes, "junk", &o);
        assert!(matches!(r, Err(ImportError::Unreadable { .. } | ImportError::NoColumn { .. })), "{r:?}");
    }
}

// ---------------------------------------------------------------- bulk recordings

#[test]
fn a_bulk_recording_round_trips_and_bad_bulk_metadata_is_refused() {
    let rig = BulkRig {
        shape: BulkShape::Punch,
        indenter_radius_mm: 1.5,
        specimen_thickness_mm: Some(4.0),
        base: Base::Sliding,
    };
    let rec = Recording::new_bulk(rig, vec![0.0, 0.1, 0.2], vec![0.0, 0.01, 0.02]);
    let text = rec.to_csv_string();
    assert!(
        text.contains(
            "# geometry: bulk-punch\n# indenter_radius_mm: 1.5\n# specimen_thickness_mm: 4\n# base: sliding\n"
        ),
        "{text}"
    );
    let back = Recording::parse(&text, "r.csv").unwrap();
    assert_eq!(back.rig, Rig::Bulk(rig));
    let bad = text.replace("base: sliding", "base: glued");
    let e = Recording::parse(&bad, "r.csv").unwrap_err().to_string();
    assert!(e.contains("r.csv:5") && e.contains("unknown base `glued`") && e.contains("bonded, sliding"), "{e}");
    let bad = text.replace("# indenter_radius_mm: 1.5\n", "");
    let e = Recording::parse(&bad, "r.csv").unwrap_err().to_string();
    assert!(e.contains("indenter_radius_mm"), "{e}");
    let bad = text.replace("specimen_thickness_mm: 4", "specimen_thickness_mm: -4");
    assert!(Recording::parse(&bad, "r.csv").is_err());
    let half = text.replace("# specimen_thickness_mm: 4\n", "");
    let back = Recording::parse(&half, "r.csv").unwrap();
    assert!(matches!(back.rig, Rig::Bulk(BulkRig { specimen_thickness_mm: None, .. })));
}

#[test]
fn a_bulk_sphere_recording_fits_back_to_its_modulus_through_the_command_line() {
    use keyhole::mechanics::bulk::{self, Base as MBase, BulkGeometry, Indenter};
    let dir = tempfile::tempdir().unwrap();
    for (base, mbase) in [(Base::Bonded, MBase::Bonded), (Base::Sliding, MBase::Sliding)] {
        let g = BulkGeometry { indenter: Indenter::Sphere, radius_mm: 2.0, thickness_mm: Some(4.0), base: mbase };
        let d: Vec<f64> = (0..=120).map(|i| 1.2 * f64::from(i) / 120.0).collect();
        let f: Vec<f64> = d
            .iter()
            .enumerate()
            .map(|(i, &x)| bulk::force(&g, 0.015, x) + 1e-5 * ((i * 37 % 11) as f64 / 5.0 - 1.0))
            .collect();
        let rig = BulkRig { shape: BulkShape::Sphere, indenter_radius_mm: 2.0, specimen_thickness_mm: Some(4.0), base };
        let path = dir.path().join(format!("{}.csv", base.id()));
        Recording::new_bulk(rig, d, f).write(&path, false).unwrap();
        let v = report(&["fit", path.to_str().unwrap(), "--json"]);
        let e = v["params"]["E_MPa"].as_f64().unwrap();
        assert!((e / 0.015 - 1.0).abs() < 0.02, "{base:?}: {v}");
        assert!((v["small_depth_power"].as_f64().unwrap() - 1.5).abs() < 0.15, "{v}");
    }
}

#[test]
fn the_thickness_corrected_sphere_tends_to_hertz_as_depth_over_radius_vanishes() {
    use keyhole::mechanics::bulk::{self, hertz_sphere, Base as MBase, BulkGeometry, Indenter};
    for base in [MBase::Bonded, MBase::Sliding] {
        let g = BulkGeometry { indenter: Indenter::Sphere, radius_mm: 2.0, thickness_mm: Some(5.0), base };
        let mut last = f64::INFINITY;
        for d_over_r in [1e-2, 1e-3, 1e-4, 1e-5] {
            let d = d_over_r * 2.0;
            let ratio = bulk::force_small_strain(&g, 0.01, d) / hertz_sphere(0.01, 2.0, d);
            assert!(ratio >= 1.0 && ratio - 1.0 < last, "{base:?}: the correction must fall with d/R");
            last = ratio - 1.0;
        }
        assert!(last < 0.01, "{base:?}: within 1 % of Hertz at d/R = 1e-5: {last}");
    }
}
