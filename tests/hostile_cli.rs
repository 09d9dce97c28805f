//! The command line under hostile flags (issue 14): absurd sizes, NaN,
//! infinities and impossible depths are refused at once with a message
//! naming the flag, its value and the allowed range; output files are never
//! replaced or confused without `--force`. Each defect of the issue has its
//! regression test here; `every_flag_at_hostile_values` sweeps the number
//! flags of the solving commands.

mod common;
use common::*;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn stderr_text(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs `keyhole args` with a wall-clock limit: a run past it is a failure
/// ("runs that never end"), killed and reported.
fn bounded(args: &[&str], limit: Duration) -> (Output, Duration) {
    let started = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_keyhole"))
        .args(args)
        // No window: the simulator's flags are checked before it looks for a display.
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run keyhole");
    loop {
        if child.try_wait().expect("wait").is_some() {
            break;
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("keyhole {} ran past {limit:?}", args.join(" "));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    (child.wait_with_output().expect("output"), started.elapsed())
}

/// A refusal: exit 1 (ours) or 2 (clap), no panic, the message names `needle`.
fn refused(args: &[&str], needle: &str) -> String {
    let (o, _) = bounded(args, Duration::from_secs(60));
    let e = stderr_text(&o);
    let code = o.status.code();
    assert!(matches!(code, Some(1) | Some(2)), "keyhole {}: exit {code:?}\n{e}", args.join(" "));
    assert!(!e.contains("panicked"), "keyhole {}: {e}", args.join(" "));
    assert!(e.contains(needle), "keyhole {}: message does not name `{needle}`:\n{e}", args.join(" "));
    e
}

const U64_MAX: &str = "18446744073709551615";

#[test]
fn defect_1_absurd_sizes_are_refused_at_once() {
    let e = refused(&["shear", "--epsilon", "0.01", "--points", U64_MAX], "--points");
    assert!(e.contains("allowed range"), "{e}");
    refused(&["compress", "--step", "1e-300"], "--step");
    refused(&["compress", "--step", "1e-12"], "at most 10000 steps");
    refused(&["compress", "--step", "1e-6"], "at most 10000 steps");
    let mesh =
        ["indent", "--engine", "mesh", "--mu", "0.174839", "--gamma", "2.68764", "--max-depth", "4", "--step", "2"];
    for r in ["100000", U64_MAX, "0", "5"] {
        let mut a = mesh.to_vec();
        a.extend(["--resolution", r]);
        refused(&a, "--resolution");
    }
    refused(&["synth", "--effect", "none", "--samples", U64_MAX, "--out", "never.csv"], "--samples");
    let hold = ["indent", "--engine", "mesh", "--mu", "0.2", "--gamma", "2", "--max-depth", "4"];
    for (h, r, dt) in [("1e300", "1e300", "1"), ("1e6", "1e6", "1e-3"), ("NaN", "0.5", "0.05"), ("1", "0.5", "0")] {
        let mut a = hold.to_vec();
        a.extend(["--hold-s", h, "--ramp-s", r, "--dt", dt]);
        refused(&a, "--");
    }
}

#[test]
fn defect_9_nan_flags_are_refused_naming_the_flag() {
    refused(&["shear", "--epsilon", "0.01", "--psi", "NaN"], "--psi");
    refused(&["compress", "--young-mpa", "NaN", "--thickness-um", "2"], "--young-mpa");
    refused(&["indent", "--mu", "0.2", "--gamma", "2", "--max-depth", "4", "--offset", "NaN"], "--offset");
    refused(&["shear", "--epsilon", "0.01", "--points", "3"], "--points");
}

#[test]
fn defect_5_impossible_depths_name_the_geometry_limit() {
    let started = Instant::now();
    let e = refused(&["indent", "--mu", "0.2", "--gamma", "2", "--max-depth", "16000"], "deeper than this rig allows");
    assert!(e.contains("40.2 mm"), "{e}");
    // --max-depth 1e300 is blamed on --max-depth, not on --step.
    let e = refused(&["indent", "--mu", "0.2", "--gamma", "2", "--max-depth", "1e300"], "--max-depth");
    assert!(!e.contains("--step"), "{e}");
    // The library refuses a recording deeper than its rig at once, too.
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("deep.csv");
    let d: Vec<f64> = (1..=20).map(|i| i as f64 * 800.0).collect();
    let f: Vec<f64> = d.iter().map(|d| 1e-3 * d).collect();
    keyhole::io::recording::Recording::new(2.25, 22.35, d, f).write(&rec, false).unwrap();
    refused(&["fit", rec.to_str().unwrap()], "deeper than this rig allows");
    assert!(started.elapsed() < Duration::from_secs(30), "{:?}", started.elapsed());
}

#[test]
fn defect_7_a_narrow_annulus_is_a_geometry_error_not_the_law() {
    let e = refused(
        &[
            "indent",
            "--mu",
            "0.2",
            "--gamma",
            "2",
            "--probe-radius",
            "2.25",
            "--clamp-radius",
            "2.3",
            "--max-depth",
            "0.01",
        ],
        "A/a",
    );
    assert!(!e.contains("physical range"), "{e}");
}

#[test]
fn defect_8_file_safety() {
    let dir = tempfile::tempdir().unwrap();
    let base = ["indent", "--mu", "0.2", "--gamma", "2", "--max-depth", "2", "--step", "0.5"];
    // The same file for --out and --plot.
    let same = dir.path().join("same.png");
    let mut a = base.to_vec();
    a.extend(["--out", same.to_str().unwrap(), "--plot", same.to_str().unwrap()]);
    refused(&a, "name the same file");
    assert!(!same.exists());
    // A dangling symlink is refused without --force.
    #[cfg(unix)]
    {
        let link = dir.path().join("link.png");
        std::os::unix::fs::symlink(dir.path().join("nowhere.png"), &link).unwrap();
        let mut a = base.to_vec();
        a.extend(["--plot", link.to_str().unwrap()]);
        refused(&a, "--force");
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        let link = dir.path().join("link.toml");
        std::os::unix::fs::symlink(dir.path().join("nowhere.toml"), &link).unwrap();
        let rec = reference("cap1.csv");
        refused(&["fit", rec.to_str().unwrap(), "--preset-out", link.to_str().unwrap()], "--force");
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    }
    // A legal 240-character name works for --out.
    let long = dir.path().join(format!("{}.csv", "r".repeat(236)));
    let mut a = base.to_vec();
    a.extend(["--out", long.to_str().unwrap()]);
    let (o, _) = bounded(&a, Duration::from_secs(60));
    assert!(o.status.success(), "{}", stderr_text(&o));
    assert!(long.exists());
    // A write into a missing directory says "cannot write", once.
    let missing = dir.path().join("nodir/x.toml");
    let rec = reference("cap1.csv");
    let e = refused(&["fit", rec.to_str().unwrap(), "--preset-out", missing.to_str().unwrap()], "cannot write");
    assert!(!e.contains("cannot read"), "{e}");
    assert_eq!(e.matches("No such file").count(), 1, "{e}");
}

#[test]
fn defect_10_indent_uses_and_says_the_presets_offset() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("p.toml");
    keyhole::io::preset::Preset::new("p", keyhole::LawKind::FungDemiray, &[0.174839, 2.68764], -0.137631)
        .save(&p, false)
        .unwrap();
    let (o, _) = bounded(
        &["indent", "--preset", p.to_str().unwrap(), "--max-depth", "2", "--step", "1"],
        Duration::from_secs(60),
    );
    assert!(o.status.success(), "{}", stderr_text(&o));
    assert!(stdout(&o).contains("offset -0.137631 N"), "{}", stdout(&o));
    assert!(stderr_text(&o).contains("the preset's offset_N"), "{}", stderr_text(&o));
    // --offset still wins.
    let (o, _) = bounded(
        &["indent", "--preset", p.to_str().unwrap(), "--offset", "0", "--max-depth", "2", "--step", "1"],
        Duration::from_secs(60),
    );
    assert!(stdout(&o).contains("offset 0 N"), "{}", stdout(&o));
}

/// Runs `keyhole` with each of `flags` in turn set to each hostile value
/// (replacing the base's value, else added): a refusal naming the problem
/// (exit 1, ours, or 2, clap's), or a success whose output has no NaN/inf;
/// never a panic, an abort or a run past 60 s (debug build). Counts the
/// outcomes into `outcomes` and returns the longest run.
fn sweep(
    base: &[&str],
    flags: &[&str],
    extra: &dyn Fn(&str) -> Vec<String>,
    outcomes: &mut std::collections::BTreeMap<String, usize>,
) -> Duration {
    let hostile = ["0", "-1", "NaN", "inf", "-inf", "1e300", U64_MAX];
    let mut longest = Duration::ZERO;
    for flag in flags {
        for v in hostile {
            let mut args: Vec<String> = base.iter().map(|s| s.to_string()).collect();
            if let Some(i) = args.iter().position(|a| a == flag) {
                args[i + 1] = v.to_string();
            } else {
                args.extend([flag.to_string(), v.to_string()]);
            }
            args.extend(extra(flag));
            let a: Vec<&str> = args.iter().map(String::as_str).collect();
            let (o, took) = bounded(&a, Duration::from_secs(60));
            longest = longest.max(took);
            let (out, err) = (stdout(&o), stderr_text(&o));
            let code = o.status.code();
            assert!(!err.contains("panicked"), "{}: {err}", a.join(" "));
            match code {
                Some(0) => {
                    let lower = out.to_lowercase();
                    assert!(
                        !lower.contains("nan") && !lower.contains("inf") && !lower.contains("null"),
                        "{}: printed\n{out}",
                        a.join(" ")
                    );
                    *outcomes.entry("success".into()).or_default() += 1;
                }
                Some(1) | Some(2) => {
                    assert!(err.contains("error"), "{}: {err}", a.join(" "));
                    *outcomes.entry(format!("refused (exit {})", code.unwrap())).or_default() += 1;
                }
                other => panic!("{}: exit {other:?}\n{err}", a.join(" ")),
            }
        }
    }
    longest
}

/// Every number flag of `indent`, `compress` and `shear` at 0, negative,
/// NaN, ±∞, 1e300 and 2⁶⁴−1 (see [`sweep`]).
#[test]
fn every_flag_at_hostile_values() {
    let commands: [(&[&str], &[&str]); 3] = [
        (
            &["indent", "--mu", "0.2", "--gamma", "2", "--max-depth", "2", "--step", "1"],
            &["--mu", "--gamma", "--offset", "--probe-radius", "--clamp-radius", "--max-depth", "--step", "--rtol"],
        ),
        (
            &["compress", "--step", "0.1", "--max-approach", "0.45"],
            &[
                "--gamma",
                "--beta",
                "--prestretch",
                "--max-approach",
                "--min-approach",
                "--step",
                "--radius-um",
                "--young-mpa",
                "--thickness-um",
            ],
        ),
        (&["shear", "--epsilon", "0.01"], &["--epsilon", "--lambda", "--psi", "--points"]),
    ];
    let mut outcomes = std::collections::BTreeMap::<String, usize>::new();
    let mut longest = Duration::ZERO;
    for (base, flags) in commands {
        let extra = |flag: &str| {
            if flag == "--gamma" && base[0] == "compress" {
                vec!["--law".to_string(), "fung-demiray".to_string()]
            } else {
                vec![]
            }
        };
        longest = longest.max(sweep(base, flags, &extra, &mut outcomes));
    }
    eprintln!("flag sweep outcomes: {outcomes:?}; longest run {longest:?}");
}

/// The other commands' number flags at the same values: the mesh engine's
/// and the hold's of `indent`, `fit`'s, `import`'s geometry, `synth`'s,
/// `render`'s and the simulator's (checked before any window opens: the
/// sweep runs with no display, so a flag that passes its check ends in a
/// refusal for the missing display, never in a window).
#[test]
fn every_other_flag_at_hostile_values() {
    let dir = tempfile::tempdir().unwrap();
    let rec = reference("cap1.csv");
    let rec = rec.to_str().unwrap();
    let export = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/import/instron_bluehill_ramp_hold.csv");
    let out = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let (synth_out, import_out, render_out) = (out("s.csv"), out("i.csv"), out("r.png"));
    let mesh = ["indent", "--engine", "mesh", "--mu", "0.2", "--gamma", "2", "--max-depth", "2", "--step", "1"];
    let hold = [
        "indent",
        "--engine",
        "mesh",
        "--mu",
        "0.2",
        "--gamma",
        "2",
        "--max-depth",
        "2",
        "--step",
        "1",
        "--hold-s",
        "0.2",
        "--ramp-s",
        "0.2",
        "--dt",
        "0.1",
        "--resolution",
        "12",
    ];
    let commands: Vec<(Vec<&str>, Vec<&str>)> = vec![
        (mesh.to_vec(), vec!["--resolution"]),
        (hold.to_vec(), vec!["--hold-s", "--ramp-s", "--dt", "--cycle"]),
        (vec!["fit", rec, "--json"], vec!["--paper-subset", "--min-depth", "--rtol"]),
        (vec!["fit", rec, "--json", "--law", "mooney-rivlin"], vec!["--beta"]),
        (
            vec![
                "import",
                export,
                "--geometry",
                "indentation",
                "--probe-radius-mm",
                "2.25",
                "--clamp-radius-mm",
                "22.35",
                "--out",
                &import_out,
                "--force",
            ],
            vec!["--probe-radius-mm", "--clamp-radius-mm"],
        ),
        (
            vec![
                "import",
                export,
                "--geometry",
                "bulk-sphere",
                "--indenter-radius-mm",
                "2",
                "--out",
                &import_out,
                "--force",
            ],
            vec!["--indenter-radius-mm", "--specimen-thickness-mm"],
        ),
        (vec!["synth", "--samples", "50", "--out", &synth_out, "--force"], vec!["--seed", "--samples"]),
        (vec!["synth", "--evaluate", "1", "--samples", "60"], vec!["--evaluate", "--compound"]),
        (
            vec!["render", "--out", &render_out, "--force", "--width", "64", "--height", "48"],
            vec!["--width", "--height", "--probe-depth"],
        ),
        (
            vec!["--frames", "1", "--width", "64", "--height", "48"],
            vec!["--frames", "--width", "--height", "--engine-threads", "--attach-radius"],
        ),
        (vec!["--live-input", "--seconds", "1"], vec!["--seconds"]),
    ];
    let mut outcomes = std::collections::BTreeMap::<String, usize>::new();
    let mut longest = Duration::ZERO;
    for (base, flags) in &commands {
        let no_extra = |_: &str| vec![];
        longest = longest.max(sweep(base, flags, &no_extra, &mut outcomes));
    }
    eprintln!("flag sweep outcomes: {outcomes:?}; longest run {longest:?}");
}

/// A reader that goes away before the report (`keyhole fit … --json |
/// head -c0`) ends the run quietly with success, as ripgrep does: no
/// "failed printing to stdout" panic (`println!`'s behaviour on a broken
/// pipe, which `fit --json | head` hit).
#[test]
fn a_closed_stdout_ends_the_report_quietly() {
    let rec = reference("cap1.csv");
    let rec = rec.to_str().unwrap();
    let runs: [&[&str]; 4] = [
        &["fit", rec, "--json"],
        &["fit", rec],
        &["diagnose", rec, "--json"],
        &["indent", "--mu", "0.2", "--gamma", "2", "--max-depth", "2", "--step", "0.5"],
    ];
    for args in runs {
        let mut child = Command::new(env!("CARGO_BIN_EXE_keyhole"))
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("run keyhole");
        // Close the read end before keyhole writes its first line.
        drop(child.stdout.take());
        let o = child.wait_with_output().expect("output");
        let e = stderr_text(&o);
        assert!(!e.contains("panicked"), "keyhole {}: {e}", args.join(" "));
        assert_eq!(o.status.code(), Some(0), "keyhole {}: {e}", args.join(" "));
    }
}
