//! A long-running fuzzer of keyhole's inputs (issue 14): mutates recordings,
//! testing-machine exports (the vendor fixtures of `tests/fixtures/import`),
//! presets and organ meshes for a given time and feeds them through the
//! readers and, when read, the fit and the diagnosis (recordings and
//! imported exports, as `fit --json` and `diagnose --json` do), the
//! indentation solver (presets) and the surface check and
//! tetrahedralisation (meshes). Every case is one outcome: read and solved
//! with finite numbers, refused with an error naming the file, or a defect —
//! a panic, a success carrying a non-finite or null number, or a case over
//! 30 s. Prints the counts per outcome and the first few defects; exits 1 if
//! there was any.
//!
//! `cargo run --release --example fuzz_inputs -- 3600` for an hour before a
//! release (`-- SECONDS [SEED]`; default 60 s).

use keyhole::engine::organ::{load_checked_surface, tetrahedralize};
use keyhole::identify::diagnose;
use keyhole::identify::fit::{fit_indentation, Subset};
use keyhole::io::import::{self, ImportOptions, Setup};
use keyhole::io::preset::Preset;
use keyhole::io::recording::Recording;
use keyhole::mechanics::membrane::{Geometry, IndentationSolver, SolverOptions};
use keyhole::LawKind;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::time::{Duration, Instant};

const SLOW: Duration = Duration::from_secs(30);

/// Values a hostile file puts in a number's place.
pub const EXTREMES: [&str; 16] = [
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
    "-1",
    "5e-324",
];

/// One random mutation of `text`.
fn random_mutation(text: &str, rng: &mut StdRng) -> String {
    mutate(text, rng.random_range(0..MUTATIONS), rng.random_range(0..=text.len()), rng.random::<u32>() as usize)
}

/// How many kinds of mutation [`mutate`] knows.
pub const MUTATIONS: u8 = 16;

/// One mutation of `text`: kind `kind` (modulo [`MUTATIONS`]) at byte `at`,
/// its choices (which extreme value, line, number, length) taken from
/// `pick`. Deterministic, so that the property tests
/// (`tests/hostile_readers.rs`) and this fuzzer share one vocabulary.
pub fn mutate(text: &str, kind: u8, at: usize, pick: usize) -> String {
    let boundary = |s: &str, mut i: usize| {
        i = i.min(s.len());
        while !s.is_char_boundary(i) {
            i -= 1;
        }
        i
    };
    let i = boundary(text, at % (text.len() + 1));
    let extreme = EXTREMES[pick % EXTREMES.len()];
    let lines: Vec<&str> = text.lines().collect();
    let line = lines.get(pick % lines.len().max(1)).copied().unwrap_or("");
    match kind % MUTATIONS {
        0 => text[..i].to_string(),
        1 => format!("{}{extreme}{}", &text[..i], &text[i..]),
        2 => text.replace('\n', "\r"),
        3 => text.replace('\n', "\r\n"),
        4 => format!("\u{feff}{text}"),
        5 => format!("{}\u{0}{}", &text[..i], &text[i..]),
        6 | 7 => {
            // Replace a number by an extreme value.
            let nums: Vec<(usize, usize)> = number_spans(text);
            match nums.get(pick.wrapping_mul(7) % nums.len().max(1)) {
                Some(&(a, b)) => format!("{}{extreme}{}", &text[..a], &text[b..]),
                None => text.to_string(),
            }
        }
        // Duplicate a line (metadata or a table header).
        8 => format!("{}\n{line}\n{}", &text[..i], &text[i..]),
        // A long cell, up to the issue's 100,000 characters.
        9 => format!("{}{}{}", &text[..i], "9".repeat(1 + pick.wrapping_mul(97) % 100_000), &text[i..]),
        // Misspell a key by dropping one character of it.
        10 => match line.find([' ', ':', '=']) {
            Some(end) if end > 1 => text.replacen(line, &format!("{}{}", &line[..end - 1], &line[end..]), 1),
            _ => text.to_string(),
        },
        11 => {
            let junk: String = (0..1 + pick % 200)
                .map(|k| char::from((pick.wrapping_mul(31).wrapping_add(k * 17) % 256) as u8))
                .collect();
            format!("{}{junk}{}", &text[..i], &text[i..])
        }
        12 => {
            // Swap two columns of every CSV row.
            text.lines()
                .map(|l| match l.split_once(',') {
                    Some((a, b)) if !l.starts_with('#') => format!("{b},{a}"),
                    _ => l.to_string(),
                })
                .collect::<Vec<_>>()
                .join("\n")
        }
        13 => {
            // Scale every number of the data by a huge or tiny factor.
            let k = if pick.is_multiple_of(2) { 1e300 } else { 1e-300 };
            let mut out = text.to_string();
            for (a, b) in number_spans(text).into_iter().rev() {
                if let Ok(v) = text[a..b].parse::<f64>() {
                    out.replace_range(a..b, &format!("{:e}", v * k));
                }
            }
            out
        }
        14 => text.repeat(2 + pick % 48),
        _ => lines.iter().rev().copied().collect::<Vec<_>>().join("\n"),
    }
}

/// Byte spans of the decimal numbers in `text`.
fn number_spans(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = vec![];
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() || (b[i] == b'-' && i + 1 < b.len() && b[i + 1].is_ascii_digit()) {
            let s = i;
            i += 1;
            while i < b.len() && (b[i].is_ascii_digit() || matches!(b[i], b'.' | b'e' | b'E' | b'-' | b'+')) {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

fn seed_recording(rng: &mut StdRng) -> String {
    let n = if rng.random_bool(0.02) { rng.random_range(10_000..200_000) } else { rng.random_range(3..40) };
    let d: Vec<f64> = (1..=n).map(|i| 16.0 * i as f64 / n as f64).collect();
    let f: Vec<f64> = d.iter().map(|d| 0.002 * d * d * d / (1.0 + 0.1 * d) + 1e-3 * rng.random::<f64>()).collect();
    let mut r = Recording::new(2.25, 22.35, d, f);
    r.set_meta("sample", "fuzz");
    let dir = tempfile_dir();
    let p = dir.join(format!("seed-{}.csv", rng.random::<u32>()));
    r.write(&p, true).expect("write seed");
    let t = std::fs::read_to_string(&p).expect("read seed");
    let _ = std::fs::remove_file(&p);
    t
}

/// The vendor fixtures (Instron Bluehill, ZwickRoell testXpert in German
/// and Latin-1, Mach-1, CellScale, a home-made TSV), from the formats'
/// documentation.
const EXPORTS: [&[u8]; 5] = [
    include_bytes!("../tests/fixtures/import/instron_bluehill_ramp_hold.csv"),
    include_bytes!("../tests/fixtures/import/zwick_testxpert_de.txt"),
    include_bytes!("../tests/fixtures/import/mach1_sphere.txt"),
    include_bytes!("../tests/fixtures/import/cellscale_microsquisher.csv"),
    include_bytes!("../tests/fixtures/import/generic_home_made.tsv"),
];

/// An export as text to mutate, and whether it is Latin-1 (each byte one
/// character) rather than UTF-8.
fn seed_export(rng: &mut StdRng) -> (String, bool) {
    let bytes = EXPORTS[rng.random_range(0..EXPORTS.len())];
    match std::str::from_utf8(bytes) {
        Ok(t) => (t.to_string(), false),
        Err(_) => (bytes.iter().map(|&b| char::from(b)).collect(), true),
    }
}

/// The mutated text back in its file's encoding (a character beyond
/// Latin-1 in a Latin-1 file is written as UTF-8: mixed encodings happen).
fn encode(text: &str, latin1: bool) -> Vec<u8> {
    if !latin1 {
        return text.as_bytes().to_vec();
    }
    let mut out = Vec::with_capacity(text.len());
    for c in text.chars() {
        match u8::try_from(u32::from(c)) {
            Ok(b) => out.push(b),
            Err(_) => out.extend(c.to_string().as_bytes()),
        }
    }
    out
}

fn seed_preset(rng: &mut StdRng) -> String {
    let mut p = Preset::new("fuzz", LawKind::FungDemiray, &[0.174839, 2.68764], -0.137631);
    if rng.random_bool(0.5) {
        p.viscoelastic = Some(keyhole::io::preset::Viscoelastic { g: vec![0.2], tau_s: vec![1.5] });
    }
    p.to_toml()
}

fn seed_mesh() -> String {
    let v = [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]];
    let f = [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];
    let mut s = String::new();
    for p in v {
        s += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for t in f {
        s += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s
}

fn tempfile_dir() -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("keyhole-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// The outcome of one case: its class, or a defect with its description.
enum Outcome {
    Ok(&'static str),
    Defect(String),
}

fn recording_case(text: &str) -> Outcome {
    let rec = match Recording::parse(text, "fuzz.csv") {
        Ok(r) => r,
        Err(e) => {
            let m = e.to_string();
            return if m.contains("fuzz.csv") && m.len() < 2000 {
                Outcome::Ok("recording refused by the reader")
            } else {
                Outcome::Defect(format!("reader message without the file or too long ({} chars)", m.len()))
            };
        }
    };
    analyse(&rec, "recording")
}

fn export_case(bytes: &[u8]) -> Outcome {
    let options = ImportOptions {
        format: import::Format::Auto,
        sheet: None,
        columns: Default::default(),
        invert: Default::default(),
        contact: Default::default(),
        decimal: None,
        setup: Setup::Indentation { probe_radius_mm: 2.25, clamp_radius_mm: 22.35 },
    };
    match import::import_bytes(bytes, "fuzz-export.csv", &options) {
        Ok(imported) => match imported.first() {
            Some(one) => analyse(&one.recording, "export"),
            None => Outcome::Defect("an import succeeded with no recording".into()),
        },
        Err(e) => {
            let m = e.to_string();
            if m.contains("fuzz-export.csv") && m.len() < 2000 {
                Outcome::Ok("export refused by the importer")
            } else {
                Outcome::Defect(format!("import message without the file or too long ({} chars): {m:.300}", m.len()))
            }
        }
    }
}

/// The fit and the diagnosis of a recording that was read, as `fit --json`
/// and `diagnose --json` run them: a success must carry finite numbers and
/// a stated reason for every undetermined uncertainty.
fn analyse(rec: &Recording, kind: &'static str) -> Outcome {
    let Ok(geometry) = Geometry::new(rec.probe_radius_mm, rec.clamp_radius_mm) else {
        return Outcome::Ok(if kind == "export" { "export refused: geometry" } else { "recording refused: geometry" });
    };
    let fit = fit_indentation(
        LawKind::FungDemiray,
        geometry,
        &rec.displacement_mm,
        &rec.force_n,
        Subset::All,
        SolverOptions::with_rtol(1e-8),
        None,
    );
    let fitted = match fit {
        Ok((r, _)) => {
            let determined = r.stderr.iter().zip(&r.names).all(|(s, n)| s.is_finite() || r.undetermined.contains(n));
            if !(r.values.iter().all(|v| v.is_finite()) && r.rms.is_finite() && determined) {
                return Outcome::Defect(format!(
                    "fit success with non-finite numbers: {:?} ± {:?}",
                    r.values, r.stderr
                ));
            }
            true
        }
        Err(_) => false,
    };
    let diagnosed = match diagnose::diagnose(std::slice::from_ref(rec), &diagnose::Options::default(), None) {
        Ok(d) => {
            let v = d.to_json();
            if let Some(bad) = bad_diagnosis_number(&v) {
                return Outcome::Defect(format!("diagnosis success with {bad}"));
            }
            true
        }
        Err(_) => false,
    };
    match (kind, fitted, diagnosed) {
        ("export", true, true) => Outcome::Ok("export imported, fitted and diagnosed, all numbers finite"),
        ("export", _, _) => Outcome::Ok("export imported, fit or diagnosis refused with a message"),
        (_, true, true) => Outcome::Ok("recording read, fitted and diagnosed, all numbers finite"),
        (_, true, false) => Outcome::Ok("recording read and fitted; diagnosis refused with a message"),
        (_, false, true) => Outcome::Ok("recording read and diagnosed; fit refused with a message"),
        _ => Outcome::Ok("recording read, fit and diagnosis refused with a message"),
    }
}

/// The first headline number of a `diagnose --json` report that is not a
/// finite number (a hypothesis that failed carries its error instead, and
/// an undetermined uncertainty is null with a note: those are allowed).
fn bad_diagnosis_number(v: &serde_json::Value) -> Option<String> {
    for path in ["/noise_N", "/baseline/rms_N", "/baseline/chi2_red", "/extended/rms_N", "/extended/chi2_red"] {
        if !v.pointer(path).is_some_and(|x| x.as_f64().is_some_and(f64::is_finite)) {
            return Some(format!("{path} = {:?}", v.pointer(path)));
        }
    }
    let params = v.pointer("/extended/params").and_then(|p| p.as_object())?;
    params.iter().find(|(_, x)| !x.as_f64().is_some_and(f64::is_finite)).map(|(n, x)| format!("extended {n} = {x}"))
}

fn preset_case(text: &str) -> Outcome {
    let p = match Preset::parse(text, Path::new("fuzz.toml")) {
        Ok(p) => p,
        Err(e) => {
            return if e.to_string().contains("fuzz.toml") {
                Outcome::Ok("preset refused by the reader")
            } else {
                Outcome::Defect(format!("preset message without the file: {e}"))
            }
        }
    };
    let Ok(law) = p.law() else { return Outcome::Defect("a validated preset has no law".into()) };
    match IndentationSolver::new(&law, Geometry::SEED_RIG, SolverOptions::default())
        .and_then(|s| s.solve_curve(&[2.0, 8.0, 16.0]))
    {
        Ok(sols) if sols.iter().all(|s| s.force.is_finite()) => Outcome::Ok("preset read and solved, finite"),
        Ok(sols) => Outcome::Defect(format!("preset solve gave non-finite forces {sols:?}")),
        Err(_) => Outcome::Ok("preset read, solve refused with a message"),
    }
}

fn mesh_case(text: &str, dir: &Path, k: usize) -> Outcome {
    let path = dir.join(format!("m{k}.obj"));
    if std::fs::write(&path, text).is_err() {
        return Outcome::Ok("mesh not written");
    }
    let out = match load_checked_surface(&path) {
        Ok((mesh, _)) => match tetrahedralize(&mesh, 0.25) {
            Ok(t) if t.vertices.iter().flatten().all(|c| c.is_finite()) => Outcome::Ok("mesh accepted and meshed"),
            Ok(_) => Outcome::Defect("tetrahedra with non-finite vertices".into()),
            Err(_) => Outcome::Ok("mesh accepted, tetrahedralisation refused"),
        },
        Err(e) if e.to_string().contains(&format!("m{k}.obj")) => Outcome::Ok("mesh refused naming the file"),
        Err(e) => Outcome::Defect(format!("mesh message without the file: {e}")),
    };
    let _ = std::fs::remove_file(&path);
    out
}

/// Counts per outcome of a run.
#[derive(Default)]
pub struct Campaign {
    pub counts: BTreeMap<String, usize>,
    pub defects: Vec<String>,
    pub cases: BTreeMap<&'static str, usize>,
}

/// Fuzzes for `budget` from `seed` (recordings, presets and meshes in turn).
pub fn campaign(budget: Duration, seed: u64) -> Campaign {
    let started = Instant::now();
    let mut rng = StdRng::seed_from_u64(seed);
    let dir = tempfile_dir();
    let mut c = Campaign::default();
    let mut k = 0usize;
    // Quiet panics: they are counted, not printed.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    while started.elapsed() < budget {
        let kind = ["recording", "preset", "recording", "export", "recording", "mesh", "recording", "preset"][k % 8];
        let (mut text, latin1) = match kind {
            "recording" => (seed_recording(&mut rng), false),
            "export" => seed_export(&mut rng),
            "preset" => (seed_preset(&mut rng), false),
            _ => (seed_mesh(), false),
        };
        for _ in 0..rng.random_range(1..4) {
            text = random_mutation(&text, &mut rng);
        }
        let t0 = Instant::now();
        let result = catch_unwind(AssertUnwindSafe(|| match kind {
            "recording" => recording_case(&text),
            "export" => export_case(&encode(&text, latin1)),
            "preset" => preset_case(&text),
            _ => mesh_case(&text, &dir, k),
        }));
        let took = t0.elapsed();
        let outcome = match result {
            Err(p) => Outcome::Defect(format!(
                "{kind} panic: {}",
                p.downcast_ref::<String>()
                    .cloned()
                    .or(p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default()
            )),
            Ok(_) if took > SLOW => Outcome::Defect(format!("{kind} case took {took:?}")),
            Ok(o) => o,
        };
        *c.cases.entry(kind).or_default() += 1;
        match outcome {
            Outcome::Ok(class) => *c.counts.entry(class.to_string()).or_default() += 1,
            Outcome::Defect(d) => {
                *c.counts.entry("DEFECT".into()).or_default() += 1;
                if c.defects.len() < 20 {
                    let excerpt: String = text.chars().take(200).collect();
                    // The whole input, to reproduce the defect with the CLI.
                    let kept = std::env::temp_dir().join(format!("keyhole-fuzz-defect-{seed}-{k}.txt"));
                    let saved = match std::fs::write(&kept, encode(&text, latin1)) {
                        Ok(()) => format!("saved as {}", kept.display()),
                        Err(e) => format!("not saved: {e}"),
                    };
                    c.defects.push(format!("{d}\n  input (first 200 chars; {saved}): {excerpt:?}"));
                }
            }
        }
        k += 1;
    }
    std::panic::set_hook(hook);
    let _ = std::fs::remove_dir_all(&dir);
    c
}

#[allow(dead_code)]
fn main() {
    let mut args = std::env::args().skip(1);
    let seconds: u64 = args.next().map(|s| s.parse().expect("SECONDS")).unwrap_or(60);
    let seed: u64 = args.next().map(|s| s.parse().expect("SEED")).unwrap_or(1);
    let c = campaign(Duration::from_secs(seconds), seed);
    println!("fuzzed {seconds} s from seed {seed}: cases {:?}", c.cases);
    for (class, n) in &c.counts {
        println!("{n:>8}  {class}");
    }
    for d in &c.defects {
        println!("defect: {d}");
    }
    if !c.defects.is_empty() {
        std::process::exit(1);
    }
}
