//! `keyhole render`: the default scene drawn offscreen through wgpu.
//!
//! Needs a GPU adapter; on a machine without one (no Vulkan/GL driver at
//! all) the tests print why and pass, unless `KEYHOLE_REQUIRE_GPU=1` (set by
//! `.ci/run`, which installs a software driver) makes that a failure.
#![cfg(feature = "gui")]

use keyhole::render::offscreen::{render_default_scene, RenderRequest, Rendered};
use keyhole::render::{Gpu, Shading};
use std::process::Command;

fn gpu_available() -> bool {
    match Gpu::headless() {
        Ok(_) => true,
        Err(e) => {
            if std::env::var("KEYHOLE_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("KEYHOLE_REQUIRE_GPU=1 but: {e}");
            }
            eprintln!("skipping: {e}");
            false
        }
    }
}

fn render(probe_depth: f64, tension: bool, shading: Shading) -> Rendered {
    let req = RenderRequest { width: 320, height: 180, probe_depth, tension, shading, ..Default::default() };
    render_default_scene(&req).unwrap()
}

/// Fraction of pixels of each mask colour: (organ, instruments, cavity, background).
fn fractions(img: &image::RgbaImage) -> [f64; 4] {
    let mut n = [0usize; 4];
    for p in img.pixels() {
        let [r, g, b, _] = p.0;
        let k = if r > 128 && g < 64 && b < 64 {
            0
        } else if g > 128 && r < 64 && b < 64 {
            1
        } else if b > 128 && r < 64 && g < 64 {
            2
        } else {
            3
        };
        n[k] += 1;
    }
    let total = (img.width() * img.height()) as f64;
    n.map(|c| c as f64 / total)
}

fn mean_abs_difference(a: &image::RgbaImage, b: &image::RgbaImage) -> f64 {
    let sum: u64 = a.as_raw().iter().zip(b.as_raw()).map(|(x, y)| (*x as i64 - *y as i64).unsigned_abs()).sum();
    sum as f64 / a.as_raw().len() as f64
}

/// The lit image is not blank, and the mask pass shows the organ filling a
/// good part of the view, the instruments a visible but smaller part, the
/// cavity around them — as a laparoscopic view of the spleen should.
#[test]
fn default_scene_shows_organ_and_instruments_in_plausible_proportions() {
    if !gpu_available() {
        return;
    }
    let lit = render(-5.0, false, Shading::Lit);
    let lum: Vec<f64> =
        lit.image.pixels().map(|p| 0.2126 * p.0[0] as f64 + 0.7152 * p.0[1] as f64 + 0.0722 * p.0[2] as f64).collect();
    let mean = lum.iter().sum::<f64>() / lum.len() as f64;
    let var = lum.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / lum.len() as f64;
    eprintln!("lit image on {}: mean luminance {mean:.1}, std {:.1}", lit.adapter, var.sqrt());
    assert!(mean > 10.0 && var.sqrt() > 10.0, "the image is blank or flat");
    // The organ reads as red tissue: in organ pixels red dominates.
    let mask = render(-5.0, false, Shading::Mask);
    let [organ, tools, cavity, background] = fractions(&mask.image);
    eprintln!("mask: organ {organ:.3}, instruments {tools:.3}, cavity {cavity:.3}, background {background:.3}");
    assert!((0.15..0.8).contains(&organ), "organ covers {organ}");
    assert!((0.005..0.2).contains(&tools), "instruments cover {tools}");
    assert!(tools < organ);
    assert!(cavity > 0.05, "cavity covers {cavity}");
    let (mut red, mut n) = (0.0, 0);
    for (m, l) in mask.image.pixels().zip(lit.image.pixels()) {
        if m.0[0] > 128 && m.0[1] < 64 {
            red += l.0[0] as f64 - l.0[2] as f64;
            n += 1;
        }
    }
    assert!(red / n as f64 > 10.0, "organ pixels are not reddish: mean R-B {}", red / n as f64);
}

/// Pressing the probe 6 mm in deforms the capsule and changes the picture;
/// the tension colours differ from the tissue colours, and more tension
/// shows where the probe presses.
#[test]
fn indented_and_tension_coloured_scenes_render_differently() {
    if !gpu_available() {
        return;
    }
    let rest = render(-5.0, false, Shading::Lit);
    let pressed = render(6.0, false, Shading::Lit);
    let d = mean_abs_difference(&rest.image, &pressed.image);
    eprintln!("probe force at 6 mm: {:.3} N; rest vs indented: mean |difference| {d:.2}", pressed.probe_force.length());
    assert!(pressed.probe_force.length() > 0.05, "the probe did not press");
    assert!(rest.probe_force.length() < 1e-9);
    assert!(d > 0.5, "indenting changed only {d} grey levels on average");
    let coloured = render(6.0, true, Shading::Lit);
    let d = mean_abs_difference(&pressed.image, &coloured.image);
    eprintln!("normal vs tension-coloured: {d:.2}; max tension ratio {:.3}", coloured.max_tension_ratio);
    assert!(d > 2.0, "tension colouring changed only {d} grey levels");
    assert!(coloured.max_tension_ratio > rest.max_tension_ratio);
}

fn keyhole() -> Command {
    Command::new(env!("CARGO_BIN_EXE_keyhole"))
}

/// The command writes a PNG of the requested size, refuses to overwrite it
/// without --force, and rejects a nonsensical probe depth by name.
#[test]
fn render_command_writes_png_and_guards_the_file() {
    if !gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("view.png");
    let run = |extra: &[&str]| {
        let size: &[&str] = if extra.contains(&"--width") { &[] } else { &["--width", "160", "--height", "120"] };
        keyhole().args(["render", "--out", out.to_str().unwrap()]).args(size).args(extra).output().unwrap()
    };
    let o = run(&[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (160, 120));
    let o = run(&[]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    let o = run(&["--force", "--tension", "--probe-depth", "3"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run(&["--force", "--probe-depth", "500"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--probe-depth"), "{err}");
    let o = run(&["--force", "--width", "0"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--width") && err.contains("16 to 8192"), "{err}");
}

/// With every backend switched off (`WGPU_BACKEND` set but empty) there is
/// no adapter: the command fails with a clear message, not a panic.
#[test]
fn no_adapter_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("none.png");
    let o = keyhole().env("WGPU_BACKEND", "").args(["render", "--out", out.to_str().unwrap()]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("no GPU adapter"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists());
}

/// Without a display the simulator refuses in one line that says what to
/// do, before any window or GPU is touched.
#[test]
fn no_display_is_a_clear_error() {
    let o = keyhole()
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .args(["--frames", "3"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("no display: set DISPLAY or WAYLAND_DISPLAY, or use `keyhole render`"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
}

/// With `XDG_RUNTIME_DIR` unset (as under CI and in containers) the drivers'
/// "XDG_RUNTIME_DIR is invalid or not set" warning is not printed: keyhole
/// points it at a private directory of its own first.
#[test]
fn no_runtime_dir_warning() {
    if !gpu_available() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("small.png");
    let o = keyhole()
        .env_remove("XDG_RUNTIME_DIR")
        .args(["render", "--width", "64", "--height", "36", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains("XDG_RUNTIME_DIR"), "{err}");
}
