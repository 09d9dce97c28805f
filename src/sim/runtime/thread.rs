//! [`Runtime`]: a [`Physics`] stepped on its own thread against the wall
//! clock, taking commands and publishing snapshots without waiting.

use super::{Command, Pacing, Physics, RuntimeError, SceneConfig, SceneInfo, Snapshot, StepLadder, SurfaceMesh};
use crate::sim::metrics::{Exercise, Thresholds};
use crate::sim::spleen::OrganBody;
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The latest snapshot, shared between the physics (writer, `try_lock`
/// only) and the UI (reader, holds the lock only to clone the `Arc`).
type Slot = Arc<Mutex<Arc<Snapshot>>>;

/// Real-time factor over a sliding window of wall-clock time.
struct RateMeter {
    window: std::collections::VecDeque<(Instant, f64)>,
    span: Duration,
}

impl RateMeter {
    fn new() -> Self {
        Self { window: Default::default(), span: Duration::from_millis(500) }
    }
    fn clear(&mut self) {
        self.window.clear();
    }
    fn push(&mut self, now: Instant, sim_time: f64) {
        self.window.push_back((now, sim_time));
        while self.window.len() > 2 && now.duration_since(self.window[1].0) > self.span {
            self.window.pop_front();
        }
    }
    /// `(factor, whether the window is long enough to judge)`.
    fn factor(&self) -> (f64, bool) {
        match (self.window.front(), self.window.back()) {
            (Some(a), Some(b)) if b.0 > a.0 => {
                let wall = b.0.duration_since(a.0).as_secs_f64();
                ((b.1 - a.1) / wall, wall >= 0.2)
            }
            _ => (0.0, false),
        }
    }
}

/// The physics thread: a [`Physics`] stepped on its own thread.
pub struct Runtime {
    commands: mpsc::Sender<Command>,
    slot: Slot,
    surface: Arc<SurfaceMesh>,
    info: SceneInfo,
    thread: Option<std::thread::JoinHandle<Exercise>>,
}

impl Runtime {
    /// Builds the scene on a new thread and starts stepping it (paced by
    /// `config.pacing`). Returns once the scene is built, or with the
    /// error that stopped it being built.
    pub fn start(config: SceneConfig) -> Result<Self, RuntimeError> {
        Self::spawn(config, None)
    }

    /// [`Runtime::start`] on an organ already built by
    /// [`SceneConfig::build_organ`] from this `config` (the window meshes it
    /// once, for its layout and the physics both).
    pub fn start_with_organ(config: SceneConfig, organ: OrganBody) -> Result<Self, RuntimeError> {
        Self::spawn(config, Some(organ))
    }

    fn spawn(config: SceneConfig, organ: Option<OrganBody>) -> Result<Self, RuntimeError> {
        let (tx, rx) = mpsc::channel::<Command>();
        let (ready_tx, ready_rx) = mpsc::channel::<Result<(Slot, SurfaceMesh, SceneInfo), RuntimeError>>();
        let thread = std::thread::Builder::new()
            .name("keyhole-physics".into())
            .spawn(move || {
                let law = match Physics::law_for(&config) {
                    Ok(l) => l,
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return Exercise::new(&[], Thresholds::default()).expect("default thresholds are valid");
                    }
                };
                let pacing = (config.pacing, config.max_catch_up.max(1), config.max_dt);
                let built = match organ {
                    Some(o) => Physics::with_organ(&law, config, o),
                    None => Physics::new(&law, config),
                };
                let physics = match built {
                    Ok(p) => p,
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return Exercise::new(&[], Thresholds::default()).expect("default thresholds are valid");
                    }
                };
                let slot: Slot = Arc::new(Mutex::new(Arc::new(physics.snapshot(0.0, false, false))));
                let _ = ready_tx.send(Ok((slot.clone(), physics.surface().clone(), physics.info())));
                run_loop(physics, rx, slot, pacing)
            })
            .map_err(|e| RuntimeError::BadCommand(format!("cannot start the physics thread: {e}")))?;
        match ready_rx.recv() {
            Ok(Ok((slot, surface, info))) => {
                Ok(Self { commands: tx, slot, surface: Arc::new(surface), info, thread: Some(thread) })
            }
            Ok(Err(e)) => {
                let _ = thread.join();
                Err(e)
            }
            Err(_) => Err(match thread.join() {
                Err(p) => RuntimeError::Panicked(panic_message(&p)),
                Ok(_) => RuntimeError::Stopped,
            }),
        }
    }

    /// Sends a command; it takes effect before the next step.
    pub fn send(&self, command: Command) -> Result<(), RuntimeError> {
        self.commands.send(command).map_err(|_| RuntimeError::Stopped)
    }

    /// The latest published state.
    pub fn snapshot(&self) -> Arc<Snapshot> {
        self.slot.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// The capsule's render mesh (fixed for the scene's life).
    pub fn surface(&self) -> Arc<SurfaceMesh> {
        self.surface.clone()
    }

    /// What the scene is made of (fixed for its life).
    pub fn info(&self) -> &SceneInfo {
        &self.info
    }

    /// A copy of the exercise so far (waits for the physics to answer,
    /// at most `timeout`).
    pub fn exercise(&self, timeout: Duration) -> Result<Exercise, RuntimeError> {
        let (tx, rx) = mpsc::channel();
        self.send(Command::Exercise(tx))?;
        rx.recv_timeout(timeout).map_err(|_| RuntimeError::Stopped)
    }

    /// Stops the thread and joins it; returns the exercise as it ended.
    pub fn shutdown(mut self) -> Result<Exercise, RuntimeError> {
        self.stop()
    }

    fn stop(&mut self) -> Result<Exercise, RuntimeError> {
        let _ = self.commands.send(Command::Shutdown);
        match self.thread.take() {
            Some(t) => t.join().map_err(|p| RuntimeError::Panicked(panic_message(&p))),
            None => Err(RuntimeError::Stopped),
        }
    }
}

impl Drop for Runtime {
    fn drop(&mut self) {
        if self.thread.is_some() {
            let _ = self.stop();
        }
    }
}

fn panic_message(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// The next command if one is waiting; a vanished sender reads as Shutdown.
fn receive(rx: &mpsc::Receiver<Command>) -> Option<Command> {
    match rx.try_recv() {
        Ok(c) => Some(c),
        Err(mpsc::TryRecvError::Empty) => None,
        Err(mpsc::TryRecvError::Disconnected) => Some(Command::Shutdown),
    }
}

/// The thread's loop: commands, then as many steps as the wall clock owes
/// (at most the catch-up limit), publish, sleep until the next step is due.
fn run_loop(
    mut physics: Physics,
    rx: mpsc::Receiver<Command>,
    slot: Slot,
    (pacing, catch_up, max_dt): (Pacing, usize, f64),
) -> Exercise {
    let mut dt = physics.dt();
    let mut ladder = StepLadder::new(dt, if pacing == Pacing::RealTime { max_dt } else { dt });
    let mut paused = false;
    let mut owed = 0.0f64;
    let mut last = Instant::now();
    let mut meter = RateMeter::new();
    let mut dropped_at: Option<Instant> = None;
    let mut pending: Option<Arc<Snapshot>> = None;
    let publish = |snap: Arc<Snapshot>, pending: &mut Option<Arc<Snapshot>>| match slot.try_lock() {
        Ok(mut g) => {
            *g = snap;
            *pending = None;
        }
        Err(_) => *pending = Some(snap),
    };
    loop {
        let idle = paused || pacing == Pacing::Manual;
        // Commands: block briefly when there is nothing to step.
        let wait = if idle { Duration::from_millis(20) } else { Duration::from_secs_f64(((1.0 - owed) * dt).max(0.0)) };
        let mut next = if pending.is_none() && !wait.is_zero() {
            match rx.recv_timeout(wait) {
                Ok(c) => Some(c),
                Err(mpsc::RecvTimeoutError::Timeout) => None,
                // The UI is gone without saying goodbye.
                Err(mpsc::RecvTimeoutError::Disconnected) => return physics.exercise.clone(),
            }
        } else {
            receive(&rx)
        };
        let mut changed = false;
        while let Some(cmd) = next {
            changed = true;
            match cmd {
                Command::Shutdown => return physics.exercise.clone(),
                Command::AllowLongerSteps(allowed) => ladder.allow_rising(allowed),
                Command::Pause(p) => {
                    paused = p;
                    if !p {
                        physics.error = None;
                    }
                    meter.clear();
                    ladder.restart_window();
                    owed = 0.0;
                    last = Instant::now();
                }
                cmd => {
                    if let Err(e) = physics.apply(cmd) {
                        paused |= matches!(e, RuntimeError::Engine(_));
                        physics.error = Some(e.to_string());
                    }
                }
            }
            next = receive(&rx);
        }
        let now = Instant::now();
        if !idle {
            let wall = now.duration_since(last).as_secs_f64();
            owed += wall / dt;
            if owed > catch_up as f64 {
                owed = catch_up as f64;
                dropped_at = Some(now);
            }
            let (mut busy, mut simulated) = (0.0, 0.0);
            while owed >= 1.0 {
                owed -= 1.0;
                let started = Instant::now();
                if physics.step().is_err() {
                    paused = true;
                    owed = 0.0;
                    break;
                }
                busy += started.elapsed().as_secs_f64();
                simulated += dt;
                meter.push(Instant::now(), physics.time());
                changed = true;
            }
            // Too slow (or fast again) at this step: the ladder's next rung.
            if let Some(next) = ladder.account(wall, busy, simulated) {
                match physics.set_dt(next) {
                    Ok(()) => {
                        owed *= dt / next;
                        dt = next;
                    }
                    Err(e) => physics.error = Some(format!("time step {next} s refused: {e}")),
                }
            }
        }
        last = now;
        if changed || pending.is_some() {
            let (rtf, judged) = if idle { (0.0, false) } else { meter.factor() };
            let recently_dropped = dropped_at.is_some_and(|t| now.duration_since(t) < Duration::from_millis(500));
            let behind = !idle && (recently_dropped || (judged && rtf < 0.95));
            let snap = match pending.take() {
                Some(p) if !changed => p,
                _ => Arc::new(physics.snapshot(rtf, behind, paused)),
            };
            publish(snap, &mut pending);
        }
    }
}
