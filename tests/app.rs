//! The simulator window under a virtual X server: `keyhole --frames N` runs
//! the scripted exercise (probe presses, grasper lifts a fold) and exits
//! cleanly with the metrics written; `keyhole --live-input` takes real X key
//! and pointer events (sent through XTest) to the instruments and the physics.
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

/// One simulator window at a time: on a software rasteriser two windows
/// (and their physics threads) would share the CPU, and the live-input run
/// needs its physics to keep some pace with the wall clock.
static ONE_WINDOW: std::sync::Mutex<()> = std::sync::Mutex::new(());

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

/// The simulator binary with its window on the Xvfb display `x` (and on no
/// Wayland compositor the test's environment may name).
fn simulator_on(x: &Xvfb) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_keyhole"));
    c.env("DISPLAY", &x.display).env_remove("WAYLAND_DISPLAY");
    c
}

#[test]
fn scripted_window_run_exits_cleanly_with_metrics() {
    let _one = ONE_WINDOW.lock().unwrap_or_else(|e| e.into_inner());
    let Some(x) = display() else { return };
    let dir = tempfile::tempdir().unwrap();
    let metrics = dir.path().join("metrics.json");
    let out = simulator_on(&x)
        .args(["--frames", "60", "--width", "480", "--height", "300", "--metrics-out"])
        .arg(&metrics)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    eprintln!("{err}");
    assert!(out.status.success(), "the simulator failed: {err}");
    assert!(err.contains("frame time") && err.contains("real-time factor"), "{err}");
    let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&metrics).unwrap()).unwrap();
    assert_eq!(m["frames"], 60);
    assert!(m["physics_steps"].as_u64().unwrap() > 0, "the physics never stepped: {m}");
    assert!(m["frame_ms_mean"].as_f64().unwrap() > 0.0);
    // The frame budget accounts for every frame, at scales and rates it allows.
    let budget = m["budget"].as_array().unwrap();
    assert_eq!(budget.iter().map(|b| b["frames"].as_u64().unwrap()).sum::<u64>(), 60, "{m}");
    for b in budget {
        let (scale, hz) = (b["render_scale"].as_f64().unwrap(), b["frame_rate_cap_hz"].as_f64().unwrap());
        assert!((0.25..=1.0).contains(&scale) && (20.0..=60.0).contains(&hz), "{b}");
    }
    let probe = &m["metrics"]["instruments"][0];
    assert_eq!(probe["name"], "probe");
    assert!(probe["path_length_mm"].as_f64().unwrap() > 1.0, "the scripted probe did not move: {m}");
    assert!(m["metrics"]["elapsed_s"].as_f64().unwrap() > 0.0);
    // The script's grasper closes on the capsule with the probe withdrawn
    // and lifts a fold: it takes hold and feels the tissue's pull (9 points
    // and about 2-5 N here). However loaded the machine, the physics steps
    // each frame's targets at least `MIN_STEPS_PER_FRAME` times before the
    // next (`ui::exercise::Pacer`), so the jaws close where the script puts
    // them and the grasp is checked on every run.
    assert!(
        m["physics_steps"].as_u64().unwrap() >= 59 * keyhole::ui::exercise::MIN_STEPS_PER_FRAME,
        "the frames did not wait for the physics: {m}"
    );
    assert!(m["grasper_held_max"].as_u64().unwrap() > 0, "the scripted grasper never took hold: {m}");
    // A scripted run plays at the configured step however slow the machine
    // (its frames wait for the physics; the step ladder is for live runs).
    let steps = m["physics_steps_ms"].as_array().unwrap();
    assert!(steps.iter().all(|s| s[0].as_f64() == Some(2.0)), "a scripted run lengthened its step: {m}");
    let grasper = &m["metrics"]["instruments"][1];
    assert!(grasper["max_force_n"].as_f64().unwrap() > 0.5, "the scripted grasper lifted nothing: {m}");
    // A second run refuses to overwrite the metrics without --force.
    let again = simulator_on(&x).args(["--frames", "2", "--metrics-out"]).arg(&metrics).output().unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
}

/// Synthetic input on an X display through the XTest extension: what a
/// user's keyboard and mouse send, as far as the window can tell.
struct Driver {
    conn: x11rb::rust_connection::RustConnection,
    root: u32,
    /// Keysyms of each keycode, `per` columns per keycode from `min_keycode`.
    keysyms: Vec<u32>,
    per: usize,
    min_keycode: u8,
}

/// X keysyms (Latin-1 keysyms are their characters' codes).
const XK_SPACE: u32 = 0x20;
const XK_2: u32 = 0x32;
const XK_F: u32 = 0x66;
const XK_R: u32 = 0x72;

impl Driver {
    fn connect(display: &str) -> Driver {
        use x11rb::connection::Connection;
        use x11rb::protocol::xproto::ConnectionExt;
        use x11rb::protocol::xtest::ConnectionExt as _;
        let (conn, screen) = x11rb::connect(Some(display)).expect("connect to Xvfb");
        let setup = conn.setup();
        let root = setup.roots[screen].root;
        let (min_keycode, max_keycode) = (setup.min_keycode, setup.max_keycode);
        let map = conn.get_keyboard_mapping(min_keycode, max_keycode - min_keycode + 1).unwrap().reply().unwrap();
        let v = conn.xtest_get_version(2, 2).unwrap().reply().expect("the display has the XTest extension");
        eprintln!("XTest {}.{}", v.major_version, v.minor_version);
        Driver { conn, root, keysyms: map.keysyms, per: map.keysyms_per_keycode as usize, min_keycode }
    }

    /// The keycode that types `keysym` unshifted (its first column).
    fn keycode(&self, keysym: u32) -> u8 {
        let i = self
            .keysyms
            .chunks(self.per)
            .position(|syms| syms[0] == keysym)
            .unwrap_or_else(|| panic!("no keycode for keysym {keysym:#x} in the display's keyboard map"));
        self.min_keycode + i as u8
    }

    fn fake(&self, kind: u8, detail: u8, x: i16, y: i16) {
        use x11rb::connection::Connection;
        use x11rb::protocol::xtest::ConnectionExt;
        self.conn.xtest_fake_input(kind, detail, x11rb::CURRENT_TIME, self.root, x, y, 0).unwrap();
        self.conn.flush().unwrap();
    }

    fn key(&self, keysym: u32, down: bool) {
        use x11rb::protocol::xproto::{KEY_PRESS_EVENT, KEY_RELEASE_EVENT};
        self.fake(if down { KEY_PRESS_EVENT } else { KEY_RELEASE_EVENT }, self.keycode(keysym), 0, 0);
    }

    /// Holds a key for `seconds`.
    fn hold(&self, keysym: u32, seconds: f64) {
        self.key(keysym, true);
        sleep(seconds);
        self.key(keysym, false);
    }

    /// A short press (toggles act on the press).
    fn tap(&self, keysym: u32) {
        self.hold(keysym, 0.08);
    }

    /// Moves the pointer to `(x, y)` on the root window.
    fn move_to(&self, x: i32, y: i32) {
        self.fake(x11rb::protocol::xproto::MOTION_NOTIFY_EVENT, 0, x as i16, y as i16);
    }

    fn button(&self, button: u8, down: bool) {
        use x11rb::protocol::xproto::{BUTTON_PRESS_EVENT, BUTTON_RELEASE_EVENT};
        self.fake(if down { BUTTON_PRESS_EVENT } else { BUTTON_RELEASE_EVENT }, button, 0, 0);
    }

    /// The viewable top-level window of process `pid` (its `_NET_WM_PID`)
    /// whose title names keyhole, as `(window, x, y, width, height)` on the root.
    fn simulator_window(&self, pid: u32) -> Option<(u32, i32, i32, i32, i32)> {
        use x11rb::protocol::xproto::{AtomEnum, ConnectionExt, MapState};
        let atom = |name: &[u8]| self.conn.intern_atom(false, name).ok()?.reply().ok().map(|r| r.atom);
        let (net_wm_name, net_wm_pid) = (atom(b"_NET_WM_NAME")?, atom(b"_NET_WM_PID")?);
        for w in self.conn.query_tree(self.root).ok()?.reply().ok()?.children {
            let Ok(Ok(a)) = self.conn.get_window_attributes(w).map(|c| c.reply()) else { continue };
            if a.map_state != MapState::VIEWABLE {
                continue;
            }
            let property =
                |p: u32| self.conn.get_property(false, w, p, AtomEnum::ANY, 0, 256).ok().and_then(|c| c.reply().ok());
            let ours = property(net_wm_pid).and_then(|r| r.value32().and_then(|mut v| v.next())) == Some(pid);
            let named = property(net_wm_name).is_some_and(|r| String::from_utf8_lossy(&r.value).contains("keyhole"));
            if !(ours && named) {
                continue;
            }
            let g = self.conn.get_geometry(w).ok()?.reply().ok()?;
            let at = self.conn.translate_coordinates(w, self.root, 0, 0).ok()?.reply().ok()?;
            return Some((w, at.dst_x.into(), at.dst_y.into(), g.width.into(), g.height.into()));
        }
        None
    }

    /// Asks window `w` to close, as a window manager's close button does
    /// (a `WM_DELETE_WINDOW` client message; no window manager runs on Xvfb).
    fn close(&self, w: u32) {
        use x11rb::connection::Connection;
        use x11rb::protocol::xproto::{ClientMessageEvent, ConnectionExt, EventMask};
        let atom = |name: &[u8]| self.conn.intern_atom(false, name).unwrap().reply().unwrap().atom;
        let (protocols, delete) = (atom(b"WM_PROTOCOLS"), atom(b"WM_DELETE_WINDOW"));
        let message = ClientMessageEvent::new(32, w, protocols, [delete, x11rb::CURRENT_TIME, 0, 0, 0]);
        self.conn.send_event(false, w, EventMask::NO_EVENT, message).unwrap();
        self.conn.flush().unwrap();
    }

    /// Gives the window the keyboard focus (no window manager runs on Xvfb).
    fn focus(&self, w: u32) {
        use x11rb::connection::Connection;
        use x11rb::protocol::xproto::{ConnectionExt, InputFocus};
        self.conn.set_input_focus(InputFocus::POINTER_ROOT, w, x11rb::CURRENT_TIME).unwrap();
        self.conn.flush().unwrap();
    }
}

/// A child process killed on drop (a failing test leaves no simulator running).
struct Running(Child);

impl Drop for Running {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

fn vec3(v: &serde_json::Value) -> [f64; 3] {
    serde_json::from_value(v.clone()).unwrap_or_else(|e| panic!("not a 3-vector: {v}: {e}"))
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `[x, y, width, height]` (window pixels) from the first-frame line's
/// "3D view at x X y Y size W H px".
fn view_rect(line: &str) -> [i32; 4] {
    let after = line.split("3D view at ").nth(1).unwrap_or_else(|| panic!("no 3D view in: {line}"));
    let numbers: Vec<i32> = after.split_whitespace().take(7).filter_map(|w| w.parse().ok()).collect();
    numbers.try_into().unwrap_or_else(|n| panic!("no x, y, width, height in `{line}`: {n:?}"))
}

fn sleep(seconds: f64) {
    std::thread::sleep(Duration::from_secs_f64(seconds));
}

/// The physics' clock of a bounded live run and where its controls have put
/// the instruments, read from its stderr reports ("live input: frame F,
/// physics at T s, step N, insertion P G mm, grasper holds H", one a frame): the test waits on them
/// instead of the wall clock, so every phase of the input gets the
/// simulated time and the motion it would get in real time, however slowly
/// a loaded machine runs the physics and draws the frames (the controls
/// move an instrument by its rate times the frame interval, clamped at
/// 0.25 s, so a key held for a wall-clock time moves it less when frames
/// are slower than that).
struct PhysicsClock {
    lines: std::sync::mpsc::Receiver<String>,
    /// Frames shown.
    frame: u64,
    time: f64,
    /// Insertion of the probe and of the grasper (mm).
    insertion: [f64; 2],
    held: u64,
}

/// How long a phase may wait for the simulator's reports.
const PHASE_LIMIT: Duration = Duration::from_secs(120);

impl PhysicsClock {
    fn read(&mut self, line: &str) {
        let Some(rest) = line.strip_prefix("live input: frame ") else { return };
        let words: Vec<&str> = rest.split([' ', ',']).filter(|w| !w.is_empty()).collect();
        let after = |key: &str, k: usize| {
            let i = words.iter().position(|w| *w == key)?;
            words.get(i + k).and_then(|w| w.parse::<f64>().ok())
        };
        if let (Some(f), Some(t), Some(p), Some(g), Some(h)) = (
            words.first().and_then(|w| w.parse().ok()),
            after("at", 1),
            after("insertion", 1),
            after("insertion", 2),
            words.last().and_then(|w| w.parse().ok()),
        ) {
            (self.frame, self.time, self.insertion, self.held) = (f, t, [p, g], h);
        }
    }

    /// Reads reports until `done` holds (at most [`PHASE_LIMIT`]).
    fn wait_for(&mut self, what: &str, done: impl Fn(&PhysicsClock) -> bool) {
        while let Ok(line) = self.lines.try_recv() {
            self.read(&line);
        }
        let started = Instant::now();
        while !done(self) {
            match self.lines.recv_timeout(PHASE_LIMIT.saturating_sub(started.elapsed())) {
                Ok(line) => self.read(&line),
                Err(e) => panic!(
                    "{what}: not reached within {PHASE_LIMIT:?} (physics at {:.3} s, insertions {:?} mm): {e}",
                    self.time, self.insertion
                ),
            }
        }
    }

    /// Waits until the physics has run `seconds` of simulated time past
    /// its last report.
    fn settle(&mut self, seconds: f64) {
        while let Ok(line) = self.lines.try_recv() {
            self.read(&line);
        }
        let until = self.time + seconds;
        self.wait_for(&format!("{seconds} s of physics"), |c| c.time >= until);
    }

    /// Waits until `n` more frames have been shown (input sent before it
    /// has been seen by a frame: a drag spans frames however slow they are).
    fn frames(&mut self, n: u64) {
        while let Ok(line) = self.lines.try_recv() {
            self.read(&line);
        }
        let until = self.frame + n;
        self.wait_for(&format!("{n} frames"), |c| c.frame >= until);
    }

    /// Holds `key` until instrument `which`'s insertion has changed by
    /// `mm` (negative: withdrawn) from its last report.
    fn hold_until_moved(&mut self, drive: &Driver, key: u32, which: usize, mm: f64) {
        while let Ok(line) = self.lines.try_recv() {
            self.read(&line);
        }
        let from = self.insertion[which];
        drive.key(key, true);
        self.wait_for(&format!("instrument {which} moved {mm} mm"), |c| {
            (c.insertion[which] - from) * mm.signum() >= mm.abs()
        });
        drive.key(key, false);
    }
}

/// The simulator window under live input: real X key and pointer events
/// (XTest) press the probe into the spleen and have the grasper take hold
/// of the capsule and lift it; the metrics the run writes must show it, and
/// show nothing moved that the input did not touch.
#[test]
fn live_input_window_run_steers_the_instruments() {
    use std::io::BufRead;
    let _one = ONE_WINDOW.lock().unwrap_or_else(|e| e.into_inner());
    let Some(x) = display() else { return };
    let dir = tempfile::tempdir().unwrap();
    let metrics = dir.path().join("metrics.json");
    // The test closes the window when its input is done (about 6 s of
    // simulated time; at a tenth of real time a minute of wall clock);
    // `--seconds` only bounds a run whose close went astray.
    let seconds = 600.0;
    let mut child = Running(
        simulator_on(&x)
            // The lattice spleen (297 capsule nodes): this test is about
            // steering, and the lattice's faster physics keeps the run short
            // (the graded product mesh runs at a fraction of real time on a
            // loaded 2-core machine, issue 17; the clock would wait for it).
            .args(["--live-input", "--seconds", &seconds.to_string(), "--width", "960", "--height", "540"])
            .args(["--mesh", "lattice"])
            .arg("--metrics-out")
            .arg(&metrics)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    // Its stderr, line by line; the first frame is the signal to start.
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    let stderr = child.0.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut all = String::new();
        for line in std::io::BufReader::new(stderr).lines().map_while(Result::ok) {
            all.push_str(&line);
            all.push('\n');
            let _ = tx.send(line);
        }
        all
    });
    let started = Instant::now();
    let drive = Driver::connect(&x.display);
    // The physics' clock, from the reports that follow the first frame.
    let mut clock = PhysicsClock { lines: rx, frame: 0, time: 0.0, insertion: [0.0; 2], held: 0 };
    let (win, wx, wy, ww, wh) = loop {
        if let Some(w) = drive.simulator_window(child.0.id()) {
            break w;
        }
        if let Ok(Some(status)) = child.0.try_wait() {
            panic!("the simulator exited ({status}) before its window was mapped: {}", reader.join().unwrap());
        }
        assert!(started.elapsed() < Duration::from_secs(60), "no simulator window was mapped within 60 s");
        sleep(0.1);
    };
    eprintln!("window {win:#x} at ({wx}, {wy}), {ww}x{wh}");
    // The first frame says where the panels leave the 3D view.
    let view = loop {
        match clock.lines.recv_timeout(Duration::from_secs(60)) {
            Ok(line) if line.starts_with("live input: first frame") => break view_rect(&line),
            Ok(_) => {}
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                panic!("the simulator showed no first frame within 60 s")
            }
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                let _ = child.0.wait();
                panic!("the simulator exited before its first frame: {}", reader.join().unwrap());
            }
        }
    };
    // The pointer in the middle of the 3D view, the keyboard focus on the window.
    assert!(view[2] > 100 && view[3] > 100, "the 3D view is too small to point into: {view:?}");
    let (cx, cy) = (wx + view[0] + view[2] / 2, wy + view[1] + view[3] / 2);
    drive.move_to(cx, cy);
    drive.focus(win);
    let t0 = Instant::now();

    // A key is held until the controls report the instrument moved the
    // distance wanted (the release comes up to a frame late: at most
    // 7.5 mm more, 30 mm/s times the 0.25 s clamp of a frame's dt). The
    // depths below hold over that spread.
    //
    // The probe (active at the start, tip 15 mm short of the organ's top):
    // R inserts it 25 mm at 30 mm/s, 10 mm into the capsule (5-20 mm;
    // 12 mm in, 3 mm short, it touches nothing); held; F takes it out.
    clock.settle(0.5);
    clock.hold_until_moved(&drive, XK_R, 0, 25.0);
    clock.settle(1.0);
    clock.hold_until_moved(&drive, XK_F, 0, -25.0);
    // The grasper: 2 selects it, Space opens the jaws, R inserts it 21 mm,
    // 6 mm past the organ's top (0-15 mm; it takes hold from 4 mm short),
    // Space closes the jaws on the capsule, a left drag down on the view
    // moves the handle down and so the tip up, lifting what it holds.
    //
    // Each phase waits for its simulated time, so the tip has arrived and
    // the tissue settled where it would have in real time before the next.
    clock.settle(1.0);
    drive.tap(XK_2);
    drive.tap(XK_SPACE);
    clock.settle(0.6);
    clock.hold_until_moved(&drive, XK_R, 1, 21.0);
    clock.settle(1.0);
    drive.tap(XK_SPACE);
    clock.settle(1.0);
    let held_before_lift = clock.held;
    drive.button(1, true);
    clock.frames(2);
    for step in 1..=10 {
        drive.move_to(cx, cy + 4 * step);
        clock.frames(1);
    }
    clock.frames(1);
    drive.button(1, false);
    clock.settle(1.0);
    eprintln!(
        "input sent in {:.1} s of wall clock, {:.2} s of physics; the grasper held {held_before_lift} nodes before the lift",
        t0.elapsed().as_secs_f64(),
        clock.time
    );
    drive.close(win);
    let closed = Instant::now();

    let status = loop {
        if let Some(status) = child.0.try_wait().unwrap() {
            break status;
        }
        assert!(closed.elapsed() < Duration::from_secs(60), "the simulator did not close when asked");
        sleep(0.1);
    };
    let err = reader.join().unwrap();
    eprintln!("{err}");
    assert!(status.success(), "the simulator failed: {err}");
    let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&metrics).unwrap()).unwrap();
    eprintln!("{}", serde_json::to_string_pretty(&m).unwrap());
    assert_eq!(m["input"], "live");
    let (probe, grasper) = (&m["metrics"]["instruments"][0], &m["metrics"]["instruments"][1]);
    assert_eq!(probe["name"], "probe");
    assert_eq!(grasper["name"], "grasper");
    let num = |v: &serde_json::Value| v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"));
    // The probe went in and out (2 × 25 mm or a little more) and pressed on the organ.
    assert!(num(&probe["path_length_mm"]) > 30.0, "the probe did not move: {m}");
    assert!(num(&probe["max_force_n"]) > 0.2, "the probe never pressed on the organ: {m}");
    // The grasper went in, closed on the capsule and lifted it.
    assert!(num(&grasper["path_length_mm"]) > 15.0, "the grasper did not move: {m}");
    assert!(num(&grasper["max_force_n"]) > 0.2, "the grasper never touched the organ: {m}");
    // The jaws closed on the capsule and caught nodes (1-3 at a fair pace
    // with node contact; the lattice's triangle points give more to catch):
    // the clock above gave them the simulated time of a real-time run, so
    // this holds however loaded the machine is.
    assert!(held_before_lift > 0, "the grasper held nothing when the lift began: {m}");
    assert!(m["grasper_held_max"].as_u64().unwrap() > 0, "the grasper never took hold: {m}");
    let (start, end) = (&m["controls_start"], &m["controls_end"]);
    assert_eq!(start["active"], 0);
    assert_eq!(end["active"], 1, "2 did not select the grasper: {m}");
    let (g0, g1) = (&start["instruments"][1], &end["instruments"][1]);
    let turned = dot(vec3(&g0["direction"]), vec3(&g1["direction"])).clamp(-1.0, 1.0).acos().to_degrees();
    assert!(turned > 1.0, "the left drag did not turn the grasper's shaft: {m}");
    // The drag (40 px down, 0.15 mm of handle a pixel) took the tip about
    // 6 mm up the screen from where R alone would have put it.
    let (tip0, d0, tip1) = (vec3(&g0["tip_mm"]), vec3(&g0["direction"]), vec3(&g1["tip_mm"]));
    let shift = num(&g1["insertion_mm"]) - num(&g0["insertion_mm"]);
    let lateral = [0, 1, 2].map(|i| tip1[i] - tip0[i] - d0[i] * shift);
    let (up, view) = (vec3(&start["camera_up"]), vec3(&start["camera_view"]));
    let right =
        [view[1] * up[2] - view[2] * up[1], view[2] * up[0] - view[0] * up[2], view[0] * up[1] - view[1] * up[0]];
    assert!((3.0..10.0).contains(&dot(lateral, up)), "the grasper's tip did not go up the screen: {lateral:?}, {m}");
    assert!(dot(lateral, right).abs() < 1.5, "the grasper's tip went sideways: {lateral:?}, {m}");
    assert!(num(&g1["jaw_rad"]) < 0.05, "the grasper's jaws are not closed: {m}");
    // What the input did not touch did not move: the laparoscope (no arrow
    // keys, right or middle drag, wheel), the probe's shaft direction (no
    // A/D/W/S while it was active) and both rolls (no Q/E).
    for k in ["camera_eye_mm", "camera_view", "camera_up", "camera_optics_deg"] {
        assert_eq!(start[k], end[k], "the laparoscope moved ({k}): {m}");
    }
    let (p0, p1) = (&start["instruments"][0], &end["instruments"][0]);
    assert_eq!(p0["direction"], p1["direction"], "the probe's shaft turned: {m}");
    for (a, b) in [(p0, p1), (g0, g1)] {
        assert_eq!(a["roll_rad"], b["roll_rad"], "an instrument rolled: {m}");
    }
}
