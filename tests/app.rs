//! The simulator window under a virtual X server: `keyhole --frames N` runs
//! the scripted exercise (probe presses, grasper lifts a fold) and exits
//! cleanly with the metrics written.
//!
//! Needs `Xvfb` and a GPU adapter (lavapipe is enough). Without them the
//! test prints why and passes, unless `KEYHOLE_REQUIRE_DISPLAY=1` (set by
//! `.ci/run`, which installs them) makes that a failure.
#![cfg(feature = "gui")]

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn required() -> bool {
    std::env::var("KEYHOLE_REQUIRE_DISPLAY").is_ok_and(|v| v == "1")
}

fn skip(why: &str) {
    assert!(!required(), "KEYHOLE_REQUIRE_DISPLAY=1 but {why}");
    eprintln!("skipping: {why}");
}

/// An Xvfb server on a free display number, killed on drop.
struct Xvfb {
    child: Child,
    display: String,
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn start_xvfb() -> Option<Xvfb> {
    for n in 90..110 {
        if std::path::Path::new(&format!("/tmp/.X11-unix/X{n}")).exists()
            || std::path::Path::new(&format!("/tmp/.X{n}-lock")).exists()
        {
            continue;
        }
        let display = format!(":{n}");
        let child = Command::new("Xvfb")
            .args([display.as_str(), "-screen", "0", "1280x800x24", "-nolisten", "tcp"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .ok()?;
        let mut x = Xvfb { child, display };
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(10) {
            if std::path::Path::new(&format!("/tmp/.X11-unix/X{n}")).exists() {
                return Some(x);
            }
            if let Ok(Some(_)) = x.child.try_wait() {
                break;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        drop(x);
    }
    None
}

#[test]
fn scripted_window_run_exits_cleanly_with_metrics() {
    if Command::new("Xvfb").arg("-help").stdout(Stdio::null()).stderr(Stdio::null()).status().is_err() {
        return skip("Xvfb is not installed");
    }
    if let Err(e) = keyhole::render::Gpu::headless() {
        return skip(&format!("no GPU adapter: {e}"));
    }
    let Some(x) = start_xvfb() else { return skip("Xvfb did not start") };
    let dir = tempfile::tempdir().unwrap();
    let metrics = dir.path().join("metrics.json");
    let out = Command::new(env!("CARGO_BIN_EXE_keyhole"))
        .env("DISPLAY", &x.display)
        .env_remove("WAYLAND_DISPLAY")
        .args(["--frames", "30", "--width", "480", "--height", "300", "--metrics-out"])
        .arg(&metrics)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    eprintln!("{err}");
    assert!(out.status.success(), "the simulator failed: {err}");
    assert!(err.contains("frame time") && err.contains("real-time factor"), "{err}");
    let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&metrics).unwrap()).unwrap();
    assert_eq!(m["frames"], 30);
    assert!(m["physics_steps"].as_u64().unwrap() > 0, "the physics never stepped: {m}");
    assert!(m["frame_ms_mean"].as_f64().unwrap() > 0.0);
    let probe = &m["metrics"]["instruments"][0];
    assert_eq!(probe["name"], "probe");
    assert!(probe["path_length_mm"].as_f64().unwrap() > 1.0, "the scripted probe did not move: {m}");
    assert!(m["metrics"]["elapsed_s"].as_f64().unwrap() > 0.0);
    // A second run refuses to overwrite the metrics without --force.
    let again = Command::new(env!("CARGO_BIN_EXE_keyhole"))
        .env("DISPLAY", &x.display)
        .args(["--frames", "2", "--metrics-out"])
        .arg(&metrics)
        .output()
        .unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
}
