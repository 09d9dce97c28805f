//! The window, its event loop and the per-frame work: input to instrument
//! commands (keyboard, mouse and a gamepad if one is connected), the latest
//! physics snapshot to geometry, the scene (filling the window) and the egui
//! overlay and drawers drawn into the swap chain, at the render scale and
//! frame rate the frame budget allows; and a patient's organ loaded from the
//! clinician's drawer, which restarts the physics on it.

use super::budget::FrameBudget;
use super::exercise;
use super::gamepad::GamepadReader;
use super::organ_form::OrganRequest;
use super::overlay::Status;
use super::panels::Panels;
use crate::io::preset::Preset;
use crate::render::camera::View;
use crate::render::mesh::InstrumentLook;
use crate::render::scene::{self, Layout};
use crate::render::{DrawOptions, FrameGeometry, Gpu, RenderError, Renderer};
use crate::sim::controls::{Controls, InputState, Key, KeySet};
use crate::sim::instrument::{InstrumentRole, PerInstrument};
use crate::sim::runtime::{Command, Runtime, RuntimeError, SceneConfig, SurfaceMesh};
use crate::sim::spleen::SceneError;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

/// How to run the simulator.
#[derive(Debug, Clone)]
pub struct AppOptions {
    /// Run for this many frames, then exit: the scripted exercise, or the
    /// trainee's input with [`AppOptions::live_input`].
    pub frames: Option<u64>,
    /// Run for this many seconds of wall clock (from the first frame), then
    /// exit; with `frames` too, whichever comes first.
    pub seconds: Option<f64>,
    /// In a run bounded by `frames` or `seconds`, steer by the live input
    /// (keyboard, mouse, gamepad) instead of the script; such a run reports
    /// each frame on stderr (frame, physics time, insertions, grasp) for
    /// whoever drives it.
    pub live_input: bool,
    /// Lower the render scale and frame rate while the physics is behind
    /// real time ([`super::budget`]); off: full resolution at up to 60 Hz.
    pub frame_budget: bool,
    /// Let the physics lengthen its time step while it cannot keep real
    /// time ([`crate::sim::runtime::StepLadder`]); off: the configured
    /// step only, however far behind.
    pub step_ladder: bool,
    /// Where to write the exercise metrics (JSON) at the end.
    pub metrics_out: Option<PathBuf>,
    /// Overwrite an existing metrics file.
    pub force: bool,
    pub preset: Option<Preset>,
    /// The file the preset came from (to find its source recording).
    pub preset_file: Option<PathBuf>,
    pub width: u32,
    pub height: u32,
    /// The organ (default: the bundled spleen, surface-graded).
    pub organ: crate::sim::organ_source::OrganSource,
    /// Attachment radius round the hilum (mm); `None`: the default.
    pub attach_radius: Option<f64>,
}

impl AppOptions {
    /// The run ends by itself, after `frames` or `seconds`.
    pub fn bounded(&self) -> bool {
        self.frames.is_some() || self.seconds.is_some()
    }
}

impl Default for AppOptions {
    fn default() -> Self {
        Self {
            frames: None,
            seconds: None,
            live_input: false,
            frame_budget: true,
            step_ladder: true,
            metrics_out: None,
            force: false,
            preset: None,
            preset_file: None,
            width: 1280,
            height: 720,
            organ: Default::default(),
            attach_radius: None,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum AppError {
    #[error("cannot open a window: {0} (is DISPLAY or WAYLAND_DISPLAY set?)")]
    Window(String),
    #[error("{}", crate::render::environment::NO_DISPLAY)]
    NoDisplay,
    #[error("cannot draw into the window: {0}")]
    Surface(String),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error("the physics: {0}")]
    Physics(String),
    #[error("{0}")]
    Metrics(String),
    #[error("{0}")]
    Options(String),
}

/// Wall time (s) over which [`RunSummary::real_time_factor_settled`] is taken.
pub const SETTLED_WINDOW_S: f64 = 10.0;

/// Figures of a finished run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunSummary {
    pub frames: u64,
    pub width: u32,
    pub height: u32,
    pub adapter: String,
    pub wall_s: f64,
    /// Mean and 95th percentile interval between presented frames (ms),
    /// the first 10 frames (pipeline warm-up) left out.
    pub frame_ms_mean: f64,
    pub frame_ms_p95: f64,
    pub physics_steps: u64,
    pub sim_time_s: f64,
    /// Simulated time over wall time while rendering.
    pub real_time_factor: f64,
    /// The same over the last [`SETTLED_WINDOW_S`] of the run (after the
    /// frame budget and the step ladder have settled); `None` for a run
    /// shorter than half of that.
    pub real_time_factor_settled: Option<f64>,
    /// Frames during which the physics was behind real time.
    pub behind_frames: u64,
    /// Frames drawn at each physics time step (ms, frames), shortest
    /// first: the step ladder lengthens the step while the machine cannot
    /// keep real time at the configured one (`sim::runtime::StepLadder`).
    pub physics_steps_ms: Vec<(f64, u64)>,
    /// Frames drawn at each render scale and frame-rate cap the frame
    /// budget chose (see `ui::budget`).
    pub budget: Vec<BudgetShare>,
    /// What steered the instruments: `"script"` or `"live"` (the trainee's input).
    pub input: &'static str,
    /// The most capsule surface points held in the grasper's jaws at any frame.
    pub grasper_held_max: usize,
    /// The trainee's controls at the start and at the end (a scripted run
    /// leaves them untouched: the script sets the poses directly).
    pub controls_start: ControlsState,
    pub controls_end: ControlsState,
    /// The exercise metrics at the end.
    pub metrics: crate::sim::metrics::Report,
}

/// Frames drawn at one render scale and frame-rate cap, as written in
/// [`RunSummary`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BudgetShare {
    pub render_scale: f32,
    pub frame_rate_cap_hz: f64,
    pub frames: u64,
}

/// The trainee's controls at one moment, as written in [`RunSummary`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ControlsState {
    /// The active instrument (0 probe, 1 grasper).
    pub active: usize,
    /// Target poses of the probe and the grasper.
    pub instruments: PerInstrument<PoseState>,
    /// The laparoscope's lens position (mm), view direction and up vector.
    pub camera_eye_mm: [f64; 3],
    pub camera_view: [f64; 3],
    pub camera_up: [f64; 3],
    /// Optics angle (degrees: 0 or 30).
    pub camera_optics_deg: f64,
}

/// One instrument's target pose, as written in [`ControlsState`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PoseState {
    pub tip_mm: [f64; 3],
    /// Shaft direction into the body (unit).
    pub direction: [f64; 3],
    pub insertion_mm: f64,
    pub roll_rad: f64,
    pub jaw_rad: f64,
}

impl ControlsState {
    pub fn of(c: &Controls) -> Self {
        let pose = |role: InstrumentRole| {
            let p = c.handles[role].pose();
            PoseState {
                tip_mm: p.tip().to_array(),
                direction: p.direction.to_array(),
                insertion_mm: p.insertion,
                roll_rad: p.roll,
                jaw_rad: p.jaw,
            }
        };
        let cam = &c.camera;
        ControlsState {
            active: c.active.index(),
            instruments: InstrumentRole::ALL.map(pose),
            camera_eye_mm: cam.eye().to_array(),
            camera_view: cam.view_direction().to_array(),
            camera_up: cam.up().to_array(),
            camera_optics_deg: cam.optics.angle().to_degrees(),
        }
    }
}

/// Opens the simulator window and runs it until closed (or for the given
/// frames or seconds).
pub fn run(opts: AppOptions) -> Result<RunSummary, AppError> {
    if let Some(s) = opts.seconds {
        if !(s > 0.0 && s.is_finite()) {
            return Err(AppError::Options(format!("the run's length must be a positive number of seconds, got {s}")));
        }
    }
    if let Some(p) = &opts.metrics_out {
        if p.exists() && !opts.force {
            return Err(AppError::Metrics(format!("{} exists; pass --force to overwrite it", p.display())));
        }
    }
    crate::render::environment::require_display().map_err(|_| AppError::NoDisplay)?;
    super::budget::share_cores_with_the_physics();
    let event_loop = EventLoop::new().map_err(|e| AppError::Window(e.to_string()))?;
    let mut app = App { opts, running: None, error: None, summary: None };
    event_loop.run_app(&mut app).map_err(|e| AppError::Window(e.to_string()))?;
    if let Some(e) = app.error {
        return Err(e);
    }
    let summary = app.summary.ok_or_else(|| AppError::Window("the window closed before the first frame".into()))?;
    if let Some(p) = &app.opts.metrics_out {
        let json = serde_json::to_string_pretty(&summary).map_err(|e| AppError::Metrics(e.to_string()))?;
        crate::io::preset::write_new_file(p, json.as_bytes(), app.opts.force)
            .map_err(|e| AppError::Metrics(e.message(p)))?;
    }
    Ok(summary)
}

struct App {
    opts: AppOptions,
    running: Option<Running>,
    error: Option<AppError>,
    summary: Option<RunSummary>,
}

struct Running {
    window: Arc<Window>,
    gpu: Gpu,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    renderer: Renderer,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    runtime: Runtime,
    mesh: Arc<SurfaceMesh>,
    looks: PerInstrument<InstrumentLook>,
    layout: Layout,
    controls: Controls,
    panels: Panels,
    input: InputState,
    /// The gamepad, read each frame (no pad: `None` in the input).
    pad: GamepadReader,
    paused: bool,
    frames: u64,
    started: Instant,
    last_frame: Instant,
    intervals: Vec<f64>,
    behind_frames: u64,
    /// Frames seen at each physics step (µs → frames).
    step_frames: std::collections::BTreeMap<u64, u64>,
    /// What the physics was last told about lengthening its step (the
    /// frame budget gives way first: `FrameBudget::exhausted`).
    longer_steps_allowed: Option<bool>,
    /// Simulated time and wall clock when the first step was seen.
    first_step: Option<(f64, Instant)>,
    /// `(wall instant, simulated time)` of the frames of the last
    /// [`SETTLED_WINDOW_S`] (the summary's settled real-time factor).
    recent: std::collections::VecDeque<(Instant, f64)>,
    /// When the first frame started (a run of `seconds` counts from it).
    first_frame: Option<Instant>,
    /// The scripted exercise's pacer, if this is a scripted run.
    scripted: Option<exercise::Pacer>,
    /// The run ends after a number of frames or seconds (no vsync; an engine
    /// failure ends it with an error).
    bounded: bool,
    grasper_held_max: usize,
    controls_start: ControlsState,
    cursor: Option<[f64; 2]>,
    /// Probe tip radius and hilum attachment radius (mm), for the exported trace.
    probe_radius: f64,
    support_radius: f64,
    /// The render scale and frame-rate cap the physics can afford.
    budget: FrameBudget,
    /// The scene the physics runs (kept to load another organ into it).
    scene: SceneConfig,
}

/// The simulator's key for a winit key code.
fn key(code: KeyCode) -> Option<Key> {
    Some(match code {
        KeyCode::KeyW => Key::W,
        KeyCode::KeyA => Key::A,
        KeyCode::KeyS => Key::S,
        KeyCode::KeyD => Key::D,
        KeyCode::KeyQ => Key::Q,
        KeyCode::KeyE => Key::E,
        KeyCode::KeyR => Key::R,
        KeyCode::KeyF => Key::F,
        KeyCode::Space => Key::Space,
        KeyCode::Tab => Key::Tab,
        KeyCode::Digit1 => Key::Digit1,
        KeyCode::Digit2 => Key::Digit2,
        KeyCode::KeyO => Key::O,
        KeyCode::KeyH => Key::H,
        KeyCode::KeyP => Key::P,
        KeyCode::KeyT => Key::T,
        KeyCode::Backspace => Key::Backspace,
        KeyCode::ArrowUp => Key::Up,
        KeyCode::ArrowDown => Key::Down,
        KeyCode::ArrowLeft => Key::Left,
        KeyCode::ArrowRight => Key::Right,
        KeyCode::PageUp => Key::PageUp,
        KeyCode::PageDown => Key::PageDown,
        KeyCode::KeyZ => Key::Z,
        KeyCode::KeyX => Key::X,
        KeyCode::KeyC => Key::C,
        KeyCode::KeyM => Key::M,
        _ => return None,
    })
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.running.is_some() {
            return;
        }
        match Running::new(event_loop, &self.opts) {
            Ok(r) => self.running = Some(r),
            Err(e) => {
                self.error = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(r) = self.running.as_mut() else { return };
        let consumed = r.egui_state.on_window_event(&r.window, &event).consumed;
        match event {
            WindowEvent::CloseRequested => {
                self.summary = Some(r.summary());
                event_loop.exit();
            }
            WindowEvent::Resized(size) => r.resize(size.width, size.height),
            WindowEvent::RedrawRequested => match r.frame() {
                Ok(()) => {
                    let seconds = r.first_frame.map_or(0.0, |t| t.elapsed().as_secs_f64());
                    if self.opts.frames.is_some_and(|n| r.frames >= n)
                        || self.opts.seconds.is_some_and(|s| seconds >= s)
                    {
                        self.summary = Some(r.summary());
                        event_loop.exit();
                    }
                }
                Err(e) => {
                    self.summary = Some(r.summary());
                    self.error = Some(e);
                    event_loop.exit();
                }
            },
            WindowEvent::KeyboardInput { event, .. } => {
                if let PhysicalKey::Code(code) = event.physical_key {
                    if let Some(k) = key(code) {
                        if event.state == ElementState::Released {
                            r.input.held.remove(k);
                        } else if !consumed {
                            if !event.repeat {
                                r.input.pressed.insert(k);
                            }
                            r.input.held.insert(k);
                        }
                    }
                }
            }
            WindowEvent::MouseInput { state, button, .. } => {
                // Presses over a panel belong to egui; releases always count.
                let down = state == ElementState::Pressed && !consumed;
                match button {
                    MouseButton::Left => r.input.mouse_left = down,
                    MouseButton::Right => r.input.mouse_right = down,
                    MouseButton::Middle => r.input.mouse_middle = down,
                    _ => {}
                }
            }
            WindowEvent::CursorMoved { position, .. } => {
                let p = [position.x, position.y];
                if let Some(last) = r.cursor {
                    r.input.mouse_delta[0] += p[0] - last[0];
                    r.input.mouse_delta[1] += p[1] - last[1];
                }
                r.cursor = Some(p);
            }
            WindowEvent::MouseWheel { delta, .. } if !consumed => {
                r.input.wheel += match delta {
                    MouseScrollDelta::LineDelta(_, y) => y as f64,
                    MouseScrollDelta::PixelDelta(p) => p.y / 40.0,
                };
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        if let Some(r) = &self.running {
            // No frame before the frame budget's interval is up: the CPU it
            // would take belongs to the physics.
            let due = r.last_frame + Duration::from_secs_f64(r.budget.min_interval());
            if Instant::now() >= due {
                r.window.request_redraw();
                event_loop.set_control_flow(ControlFlow::Poll);
            } else {
                event_loop.set_control_flow(ControlFlow::WaitUntil(due));
            }
        }
    }
}

impl Running {
    fn new(event_loop: &ActiveEventLoop, opts: &AppOptions) -> Result<Running, AppError> {
        let attrs = Window::default_attributes()
            .with_title("keyhole — laparoscopic simulator")
            .with_inner_size(winit::dpi::PhysicalSize::new(opts.width, opts.height));
        let window = Arc::new(event_loop.create_window(attrs).map_err(|e| AppError::Window(e.to_string()))?);
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(Box::new(
            event_loop.owned_display_handle(),
        )));
        let surface = instance.create_surface(window.clone()).map_err(|e| AppError::Surface(e.to_string()))?;
        let gpu = Gpu::with_instance(instance, Some(&surface))?;
        let size = window.inner_size();
        let caps = surface.get_capabilities(&gpu.adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| f.is_srgb())
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| AppError::Surface("the surface offers no colour format".into()))?;
        // A bounded run measures frame time: do not wait for vertical sync.
        let bounded = opts.bounded();
        let present_mode = if bounded { wgpu::PresentMode::AutoNoVsync } else { wgpu::PresentMode::AutoVsync };
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            color_space: wgpu::SurfaceColorSpace::Auto,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps.alpha_modes.first().copied().unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
        };
        surface.configure(&gpu.device, &config);

        let mut config_scene = SceneConfig {
            preset: opts.preset.clone().unwrap_or_else(crate::io::preset::bundled::default_preset),
            organ: opts.organ.clone(),
            ..SceneConfig::default()
        };
        if !opts.step_ladder {
            config_scene.max_dt = config_scene.dt;
        }
        if let Some(r) = opts.attach_radius {
            config_scene.attachment.radius = r;
        }
        let organ = config_scene.build_organ()?;
        let layout = Layout::around(&organ);
        let looks = scene::looks(&config_scene);
        let probe_radius = config_scene.probe.size();
        let support_radius = config_scene.attachment.radius;
        let renderer = Renderer::new(&gpu.device, format, gpu.msaa_samples(format), &scene::cavity(&organ));
        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(gpu.device.limits().max_texture_dimension_2d as usize),
        );
        let egui_renderer = egui_wgpu::Renderer::new(&gpu.device, format, Default::default());
        let runtime = Runtime::start_with_organ(config_scene.clone(), organ)
            .map_err(|e: RuntimeError| AppError::Physics(e.to_string()))?;
        // The view gives way first: no longer physics steps until the frame
        // budget is spent; and never in a scripted run, whose frames wait for
        // its steps (`exercise::Pacer`) so that it plays the same anywhere.
        let budget = if opts.frame_budget { FrameBudget::new() } else { FrameBudget::fixed() };
        let scripted = opts.frames.is_some() && !opts.live_input;
        let budget_exhausted = budget.exhausted() && !scripted;
        runtime.send(Command::AllowLongerSteps(budget_exhausted)).map_err(|e| AppError::Physics(e.to_string()))?;
        let mesh = runtime.surface();
        let now = Instant::now();
        Ok(Running {
            controls_start: ControlsState::of(&layout.controls),
            controls: layout.controls.clone(),
            window,
            gpu,
            surface,
            config,
            renderer,
            egui_ctx,
            egui_state,
            egui_renderer,
            runtime,
            mesh,
            looks,
            layout,
            panels: Panels::new(opts.preset_file.clone()),
            input: InputState::default(),
            pad: GamepadReader::new(),
            paused: false,
            frames: 0,
            started: now,
            last_frame: now,
            intervals: vec![],
            behind_frames: 0,
            step_frames: Default::default(),
            longer_steps_allowed: Some(budget_exhausted),
            first_step: None,
            recent: Default::default(),
            scripted: opts.frames.filter(|_| !opts.live_input).map(exercise::Pacer::new),
            bounded,
            grasper_held_max: 0,
            first_frame: None,
            cursor: None,
            probe_radius,
            support_radius,
            budget,
            scene: config_scene,
        })
    }

    /// Replaces the organ by the one the clinician asked for: meshed and
    /// checked as `keyhole --organ` does, with the current preset, and the
    /// physics restarted on it. On an error the running scene is kept.
    fn load_organ(&mut self, request: OrganRequest, preset: &crate::io::preset::Preset) -> Result<String, String> {
        let file = request.source.file.clone().unwrap_or_default();
        let (scene, organ) = request.scene(&self.scene, preset)?;
        let tets = organ.tets.tets.len();
        let layout = Layout::around(&organ);
        let renderer = Renderer::new(
            &self.gpu.device,
            self.config.format,
            self.gpu.msaa_samples(self.config.format),
            &scene::cavity(&organ),
        );
        let runtime = Runtime::start_with_organ(scene.clone(), organ).map_err(|e| e.to_string())?;
        let allow = self.budget.exhausted() && self.scripted.is_none();
        runtime.send(Command::AllowLongerSteps(allow)).map_err(|e| e.to_string())?;
        self.longer_steps_allowed = Some(allow);
        self.runtime = runtime;
        self.mesh = self.runtime.surface();
        self.looks = scene::looks(&scene);
        self.probe_radius = scene.probe.size();
        self.support_radius = scene.attachment.radius;
        self.controls = layout.controls.clone();
        self.layout = layout;
        self.renderer = renderer;
        self.scene = scene;
        self.panels.forget_history();
        Ok(format!("loaded {}: {} capsule nodes, {tets} tetrahedra", file.display(), self.mesh.rest.len()))
    }

    fn resize(&mut self, w: u32, h: u32) {
        if w > 0 && h > 0 {
            self.config.width = w;
            self.config.height = h;
            self.surface.configure(&self.gpu.device, &self.config);
        }
    }

    fn send(&self, c: Command) -> Result<(), AppError> {
        self.runtime.send(c).map_err(|e| AppError::Physics(e.to_string()))
    }

    /// This frame's instrument targets and camera: the script's in a
    /// scripted run, else the trainee's input through the controls.
    fn steer(&mut self, dt: f64) -> Result<View, AppError> {
        // The pad is read in scripted runs too (its events drained, its
        // notices printed); only the trainee's runs act on it.
        let pad = self.pad.poll();
        for n in &pad.notices {
            eprintln!("{n}");
        }
        self.input.gamepad = pad.pad;
        let input = std::mem::take(&mut self.input);
        // Held keys and buttons carry over to the next frame; one-shot input
        // does not, and the gamepad is read afresh each frame.
        self.input = InputState {
            held: input.held,
            pressed: KeySet::default(),
            mouse_left: input.mouse_left,
            mouse_right: input.mouse_right,
            mouse_middle: input.mouse_middle,
            ..InputState::default()
        };
        if let Some(pacer) = &mut self.scripted {
            pacer.send(&self.runtime, &self.layout, self.frames).map_err(AppError::Physics)?;
            return Ok(View::from(&self.controls.camera));
        }
        let f = self.controls.update(&input, dt);
        let e = f.events;
        if e.toggle_help {
            self.panels.help = !self.panels.help;
        }
        if e.toggle_tension_colours {
            self.panels.tension_view = !self.panels.tension_view;
        }
        if e.toggle_clinician_drawer {
            self.panels.clinician_open = !self.panels.clinician_open;
        }
        if e.toggle_trainee_drawer {
            self.panels.trainee_open = !self.panels.trainee_open;
        }
        if e.toggle_pause {
            self.paused = !self.paused;
            self.send(Command::Pause(self.paused))?;
        }
        if e.reset {
            self.controls = self.layout.controls.clone();
            self.send(Command::Reset)?;
        } else {
            self.send(Command::SetPoses(f.poses))?;
        }
        Ok(View::from(&self.controls.camera))
    }

    fn frame(&mut self) -> Result<(), AppError> {
        let now = Instant::now();
        self.first_frame.get_or_insert(now);
        let dt = (now - self.last_frame).as_secs_f64();
        if self.frames > 0 {
            self.intervals.push(dt);
        }
        self.last_frame = now;
        let view = self.steer(dt)?;
        let snap = self.runtime.snapshot();
        if let Some(e) = &snap.error {
            // A bounded (scripted or measured) run must not hide an engine
            // failure; a trainee sees it in the panel.
            if self.bounded {
                return Err(AppError::Physics(e.clone()));
            }
        }
        if snap.behind_real_time {
            self.behind_frames += 1;
        }
        *self.step_frames.entry((snap.dt * 1e6).round() as u64).or_default() += 1;
        let running = !snap.paused && snap.error.is_none() && snap.step > 0;
        self.budget.set_physics_stretched(snap.step_lengthened());
        self.budget.frame(self.started.elapsed().as_secs_f64(), snap.real_time_factor, running);
        // The physics lengthens its step only once the view cannot be coarsened further.
        let allow = self.budget.exhausted() && self.scripted.is_none();
        if self.longer_steps_allowed != Some(allow) && self.runtime.send(Command::AllowLongerSteps(allow)).is_ok() {
            self.longer_steps_allowed = Some(allow);
        }
        let held = snap.instruments[InstrumentRole::Grasper].held;
        self.grasper_held_max = self.grasper_held_max.max(held);
        if self.reports_to_a_driver() && self.frames > 0 {
            // A driver of a bounded live run (the XTest window test) paces
            // its input by the physics' own clock and by where the controls
            // have put the instruments, so that each phase gets the same
            // simulated time and motion however loaded the machine is.
            let [probe, grasper] = self.controls.handles.each_ref().map(|h| h.insertion);
            eprintln!(
                "live input: frame {}, physics at {:.3} s, step {}, insertion {probe:.2} {grasper:.2} mm, grasper holds {held}",
                self.frames, snap.time, snap.step
            );
        }
        if snap.step > 0 {
            let now = Instant::now();
            self.recent.push_back((now, snap.time));
            while self.recent.len() > 2 && now.duration_since(self.recent[1].0).as_secs_f64() > SETTLED_WINDOW_S {
                self.recent.pop_front();
            }
        }
        if self.first_step.is_none() && snap.step > 0 {
            self.first_step = Some((snap.time, Instant::now()));
        }
        self.panels.record(&snap, &self.layout);
        for c in self.panels.take_commands() {
            self.send(c)?;
        }

        let surface_texture = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t) | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => return Ok(()),
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.gpu.device, &self.config);
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Validation => {
                return Err(AppError::Surface("validation error acquiring the frame".into()))
            }
        };
        let target = surface_texture.texture.create_view(&Default::default());
        let size = (self.config.width, self.config.height);
        let tension = self.panels.tension_view.then_some(snap.tension_ratio.as_slice());
        let tools = InstrumentRole::ALL.map(|r| (snap.instruments[r].pose, self.looks[r]));
        let geometry: FrameGeometry =
            scene::frame(&snap.positions, &self.mesh.rest, &self.mesh.triangles, tension, &tools);
        let options = DrawOptions { render_scale: self.budget.render_scale(), ..DrawOptions::SCOPE };
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        self.renderer.draw(&self.gpu.device, &self.gpu.queue, &mut encoder, &target, size, &geometry, &view, &options);

        // egui on top of the scene.
        let raw = self.egui_state.take_egui_input(&self.window);
        let status = Status {
            active: self.controls.active,
            optics: self.controls.camera.optics,
            frame_ms: 1000.0 * dt,
            render_scale: options.render_scale,
            frame_rate_cap: self.budget.frame_rate(),
            scripted: self.scripted.is_some(),
        };
        // The 3-D view is the whole window; the overlay and drawers lie on it.
        let mut view = egui::Rect::NOTHING;
        let full = self.egui_ctx.run_ui(raw, |ui| {
            view = ui.max_rect();
            self.panels.show(ui, &snap, &status)
        });
        self.egui_state.handle_platform_output(&self.window, full.platform_output);
        if let Some(export) = self.panels.export.take() {
            self.panels.message = match self.runtime.exercise(std::time::Duration::from_secs(2)) {
                Ok(ex) => export.write(&ex, self.probe_radius, self.support_radius),
                Err(e) => e.to_string(),
            };
        }
        let jobs = self.egui_ctx.tessellate(full.shapes, full.pixels_per_point);
        // Every texture delta must be applied (egui checks that none is dropped).
        let mut textures = full.textures_delta;
        for (id, deltas) in textures.set.drain() {
            for delta in &deltas {
                self.egui_renderer.update_texture(&self.gpu.device, &self.gpu.queue, id, delta);
            }
        }
        let screen =
            egui_wgpu::ScreenDescriptor { size_in_pixels: [size.0, size.1], pixels_per_point: full.pixels_per_point };
        let extra = self.egui_renderer.update_buffers(&self.gpu.device, &self.gpu.queue, &mut encoder, &jobs, &screen);
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("egui"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &target,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime();
            self.egui_renderer.render(&mut pass, &jobs, &screen);
        }
        for id in textures.free.drain() {
            self.egui_renderer.free_texture(&id);
        }
        self.gpu.queue.submit(extra.into_iter().chain([encoder.finish()]));
        self.gpu.queue.present(surface_texture);
        self.frames += 1;
        if let Some(request) = self.panels.organ_request.take() {
            self.panels.message = match self.load_organ(request, &snap.preset) {
                Ok(m) | Err(m) => m,
            };
        }
        if self.frames == 1 && self.reports_to_a_driver() {
            // What a driver of a bounded live run (the XTest window test)
            // waits for, with where to point in the window.
            let px = |v: f32| (v * full.pixels_per_point).round() as i64;
            eprintln!(
                "live input: first frame shown, 3D view at x {} y {} size {} {} px, steering by keyboard, mouse and gamepad",
                px(view.min.x),
                px(view.min.y),
                px(view.width()),
                px(view.height())
            );
        }
        Ok(())
    }

    /// A bounded live run reports on stderr what a driver of its input
    /// (the XTest window test) waits on: its first frame, then one line a
    /// frame.
    fn reports_to_a_driver(&self) -> bool {
        self.bounded && self.scripted.is_none()
    }

    fn summary(&self) -> RunSummary {
        let mut iv: Vec<f64> = self.intervals.iter().skip(10).copied().collect();
        if iv.is_empty() {
            iv = self.intervals.clone();
        }
        iv.sort_by(f64::total_cmp);
        let mean = if iv.is_empty() { 0.0 } else { iv.iter().sum::<f64>() / iv.len() as f64 };
        let p95 = iv.get(((iv.len() as f64 * 0.95) as usize).min(iv.len().saturating_sub(1))).copied().unwrap_or(0.0);
        let snap = self.runtime.snapshot();
        let rtf = match self.first_step {
            Some((t0, w0)) if w0.elapsed().as_secs_f64() > 0.0 => (snap.time - t0) / w0.elapsed().as_secs_f64(),
            _ => 0.0,
        };
        let settled = match (self.recent.front(), self.recent.back()) {
            (Some(a), Some(b)) if b.0.duration_since(a.0).as_secs_f64() >= 0.5 * SETTLED_WINDOW_S => {
                Some((b.1 - a.1) / b.0.duration_since(a.0).as_secs_f64())
            }
            _ => None,
        };
        RunSummary {
            real_time_factor_settled: settled,
            frames: self.frames,
            width: self.config.width,
            height: self.config.height,
            adapter: self.gpu.describe(),
            wall_s: self.started.elapsed().as_secs_f64(),
            frame_ms_mean: 1000.0 * mean,
            frame_ms_p95: 1000.0 * p95,
            physics_steps: snap.step,
            sim_time_s: snap.time,
            real_time_factor: rtf,
            behind_frames: self.behind_frames,
            physics_steps_ms: self.step_frames.iter().map(|(us, n)| (*us as f64 / 1e3, *n)).collect(),
            budget: self
                .budget
                .histogram()
                .into_iter()
                .map(|(render_scale, frame_rate_cap_hz, frames)| BudgetShare {
                    render_scale,
                    frame_rate_cap_hz,
                    frames,
                })
                .collect(),
            input: if self.scripted.is_some() { "script" } else { "live" },
            grasper_held_max: self.grasper_held_max,
            controls_start: self.controls_start.clone(),
            controls_end: ControlsState::of(&self.controls),
            metrics: snap.metrics.clone(),
        }
    }
}
