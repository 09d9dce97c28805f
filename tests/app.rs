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
    n: u32,
    display: String,
}

/// The pid in display `n`'s lock file, if there is one.
fn lock_pid(n: u32) -> Option<u32> {
    std::fs::read_to_string(format!("/tmp/.X{n}-lock")).ok()?.trim().parse().ok()
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        // Killed, the server leaves its lock and socket behind: remove them
        // (while the lock is still ours) so the display number is free again.
        if lock_pid(self.n) == Some(self.child.id()) {
            let _ = std::fs::remove_file(format!("/tmp/.X11-unix/X{}", self.n));
            let _ = std::fs::remove_file(format!("/tmp/.X{}-lock", self.n));
        }
    }
}

fn start_xvfb() -> Option<Xvfb> {
    for n in 90..110 {
        // A lock naming a live process: the display is taken. A stale one
        // (its server killed) the new server replaces.
        if lock_pid(n).is_some_and(|pid| std::path::Path::new(&format!("/proc/{pid}")).exists()) {
            continue;
        }
        let display = format!(":{n}");
        let child = Command::new("Xvfb")
            .args([display.as_str(), "-screen", "0", "1280x800x24", "-nolisten", "tcp"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .ok()?;
        let mut x = Xvfb { child, n, display };
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(10) {
            // Ours once its lock names it and its socket takes connections
            // (tests run in parallel: another test's server may have taken
            // the number first, and then ours exits).
            if lock_pid(n) == Some(x.child.id())
                && std::os::unix::net::UnixStream::connect(format!("/tmp/.X11-unix/X{n}")).is_ok()
            {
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

/// A running Xvfb, or `None` after [`skip`] said why there is none.
fn display() -> Option<Xvfb> {
    if Command::new("Xvfb").arg("-help").stdout(Stdio::null()).stderr(Stdio::null()).status().is_err() {
        skip("Xvfb is not installed");
        return None;
    }
    if let Err(e) = keyhole::render::Gpu::headless() {
        skip(&format!("no GPU adapter: {e}"));
        return None;
    }
    let x = start_xvfb();
    if x.is_none() {
        skip("Xvfb did not start");
    }
    x
}

#[test]
fn scripted_window_run_exits_cleanly_with_metrics() {
    let Some(x) = display() else { return };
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
