//! Input mapping of the interactive simulator: plain-data input state
//! (keys, mouse, optional gamepad) to instrument and laparoscope commands.
//!
//! This module owns the trainee's controls and nothing of the window: the
//! app translates its events (winit keys, mouse, gilrs gamepad) into an
//! [`InputState`] each frame, calls [`Controls::update`], and sends the
//! resulting poses to the physics thread and the camera to the renderer.
//!
//! * Each of the two instrument **handles** moves through its trocar port,
//!   the fulcrum: the handle outside the body moves one way and the tip
//!   inside moves the other way, by the lever ratio insertion/handle length
//!   ([`Handle::move_handle`], built on [`TrocarPose::from_handle`]). Insert /
//!   retract, roll and the grasper's jaw act on the same handle. Limits: the
//!   insertion range, the jaw range and the largest angle of the shaft from
//!   the port axis (the abdominal wall stops the trocar tilting further).
//! * The **laparoscope** is a camera through its own port: pan pivots the
//!   scope about its port, rotate rolls it about its shaft (with 30° optics
//!   this sweeps the view around the shaft, the classic angled-scope
//!   manoeuvre), zoom inserts or withdraws it; the optics toggle between 0°
//!   and 30°.
//! * The **binding table** is data ([`bindings`]), shown by the help overlay
//!   and checked by the tests to be complete and unambiguous.

mod binding;
mod handle;
mod input;
mod laparoscope;

#[cfg(test)]
mod tests;

pub use binding::{bindings, help_lines, Action, Binding, Trigger};
pub use handle::{Handle, PortLimits, DEFAULT_LEVER};
pub use input::{Gamepad, InputState, Key, KeySet, MouseButton, PadAxis, PadButton};
pub use laparoscope::{Laparoscope, Optics};

use crate::sim::instrument::{InstrumentRole, PerInstrument, TrocarPose, INSTRUMENTS};
use glam::DVec3;

/// Speeds of the controls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rates {
    /// Handle speed on the keys / full stick (mm/s).
    pub handle_mm_per_s: f64,
    /// Handle motion per mouse pixel (mm).
    pub handle_mm_per_pixel: f64,
    pub insert_mm_per_s: f64,
    pub roll_rad_per_s: f64,
    /// Jaw opening/closing speed (rad/s).
    pub jaw_rad_per_s: f64,
    pub pan_rad_per_s: f64,
    pub pan_rad_per_pixel: f64,
    pub rotate_rad_per_s: f64,
    pub rotate_rad_per_pixel: f64,
    pub zoom_mm_per_s: f64,
    pub zoom_mm_per_notch: f64,
}

impl Default for Rates {
    fn default() -> Self {
        Self {
            handle_mm_per_s: 40.0,
            handle_mm_per_pixel: 0.15,
            insert_mm_per_s: 30.0,
            roll_rad_per_s: 1.5,
            jaw_rad_per_s: 2.0,
            pan_rad_per_s: 0.5,
            pan_rad_per_pixel: 0.003,
            rotate_rad_per_s: 1.0,
            rotate_rad_per_pixel: 0.005,
            zoom_mm_per_s: 40.0,
            zoom_mm_per_notch: 5.0,
        }
    }
}

/// Toggles and one-shot commands that happened this frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Events {
    pub toggle_help: bool,
    pub toggle_pause: bool,
    pub toggle_tension_colours: bool,
    pub toggle_clinician_drawer: bool,
    pub toggle_trainee_drawer: bool,
    pub reset: bool,
    /// The active instrument changed this frame.
    pub switched: bool,
    /// The jaw target of the active instrument flipped this frame.
    pub jaw_toggled: bool,
}

/// The controls' output for one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Target poses of the instruments, by role (probe left, grasper right).
    pub poses: PerInstrument<TrocarPose>,
    /// The instrument the trainee's input steers.
    pub active: InstrumentRole,
    pub camera: Laparoscope,
    pub events: Events,
}

/// The trainee's controls: two handles, the scope, the active instrument.
#[derive(Debug, Clone, PartialEq)]
pub struct Controls {
    /// One handle per [`crate::sim::instrument::InstrumentRole`].
    pub handles: PerInstrument<Handle>,
    pub camera: Laparoscope,
    /// The instrument the trainee's input steers.
    pub active: InstrumentRole,
    pub rates: Rates,
    /// Jaw opening each handle is moving towards (rad).
    pub jaw_target: PerInstrument<f64>,
}

impl Controls {
    pub fn new(handles: PerInstrument<Handle>, camera: Laparoscope) -> Self {
        Self { handles, camera, active: InstrumentRole::Probe, rates: Rates::default(), jaw_target: [0.0; INSTRUMENTS] }
    }

    /// The standard layout around `target` (e.g. the top of the organ): the
    /// scope's port above it, the two instrument ports left (the probe, no
    /// jaws) and right (the grasper) of it (a triangulated set-up), each
    /// shaft aimed at the target with the tip `standoff` mm short of it.
    pub fn around(target: DVec3, standoff: f64) -> Self {
        let limits = PortLimits::default();
        let port = |offset: DVec3| {
            let pivot = target + offset;
            let dist = offset.length();
            Handle::aimed(pivot, target, (dist - standoff).max(limits.insertion.0), limits)
                .expect("ports are away from the target")
        };
        let mut left = port(DVec3::new(-90.0, -60.0, 120.0));
        // The left instrument is the probe: it has no jaws.
        left.limits.jaw = (0.0, 0.0);
        left.jaw = 0.0;
        let right = port(DVec3::new(90.0, -60.0, 120.0));
        let scope_port = target + DVec3::new(0.0, -110.0, 140.0);
        let camera = Laparoscope::aimed(scope_port, target, 0.6 * (scope_port - target).length())
            .expect("scope port is away from the target");
        Self::new([left, right], camera)
    }

    /// The current frame without any input.
    pub fn frame(&self) -> Frame {
        Frame {
            poses: self.handles.each_ref().map(Handle::pose),
            active: self.active,
            camera: self.camera,
            events: Events::default(),
        }
    }

    /// Applies one frame of input over `dt` seconds. Handle motions are in
    /// the camera's screen plane (right, up), so "handle right" is right on
    /// screen and the tip is seen to go left.
    pub fn update(&mut self, input: &InputState, dt: f64) -> Frame {
        let dt = if dt.is_finite() { dt.clamp(0.0, 0.25) } else { 0.0 };
        let r = self.rates;
        let held = |k| input.held.contains(k);
        let pressed = |k| input.pressed.contains(k);
        let pad = input.gamepad.as_ref();
        let pad_held = |b| pad.is_some_and(|p| p.held.contains(&b));
        let pad_pressed = |b| pad.is_some_and(|p| p.pressed.contains(&b));
        let axis = |k_pos, k_neg| f64::from(u8::from(held(k_pos))) - f64::from(u8::from(held(k_neg)));
        let mut events = Events::default();

        // Active instrument.
        if pressed(Key::Tab) || pad_pressed(PadButton::North) {
            self.active = InstrumentRole::ALL[(self.active.index() + 1) % INSTRUMENTS];
            events.switched = true;
        }
        for (k, i) in [(Key::Digit1, InstrumentRole::Probe), (Key::Digit2, InstrumentRole::Grasper)] {
            if pressed(k) && self.active != i {
                self.active = i;
                events.switched = true;
            }
        }

        // Handle motion in the screen plane.
        let (right, up) = (self.camera.right(), self.camera.up());
        let mut sx = axis(Key::D, Key::A);
        let mut sy = axis(Key::W, Key::S);
        if let Some(p) = pad {
            sx += deadzone(p.left_stick[0]);
            sy += deadzone(p.left_stick[1]);
        }
        let mut delta = (right * sx + up * sy) * r.handle_mm_per_s * dt;
        if input.mouse_left {
            delta += (right * input.mouse_delta[0] - up * input.mouse_delta[1]) * r.handle_mm_per_pixel;
        }
        let mut insert = axis(Key::R, Key::F);
        let mut roll = axis(Key::E, Key::Q);
        if let Some(p) = pad {
            insert += trigger_rest(p.right_trigger) - trigger_rest(p.left_trigger);
        }
        roll += f64::from(u8::from(pad_held(PadButton::RightBumper)))
            - f64::from(u8::from(pad_held(PadButton::LeftBumper)));
        if pressed(Key::Space) || pad_pressed(PadButton::South) {
            let lim = self.handles[self.active].limits.jaw;
            let t = &mut self.jaw_target[self.active];
            *t = if *t > lim.0 { lim.0 } else { lim.1 };
            events.jaw_toggled = true;
        }
        let h = &mut self.handles[self.active];
        if delta != DVec3::ZERO {
            h.move_handle(delta);
        }
        h.insert(insert * r.insert_mm_per_s * dt);
        h.roll_by(roll * r.roll_rad_per_s * dt);
        for (h, &target) in self.handles.iter_mut().zip(&self.jaw_target) {
            let step = r.jaw_rad_per_s * dt;
            h.set_jaw(h.jaw + (target - h.jaw).clamp(-step, step));
        }

        // Laparoscope.
        let c = &mut self.camera;
        let mut yaw = axis(Key::Right, Key::Left) * r.pan_rad_per_s * dt;
        let mut pitch = axis(Key::Up, Key::Down) * r.pan_rad_per_s * dt;
        if input.mouse_right {
            yaw += input.mouse_delta[0] * r.pan_rad_per_pixel;
            pitch -= input.mouse_delta[1] * r.pan_rad_per_pixel;
        }
        if let Some(p) = pad {
            yaw += deadzone(p.right_stick[0]) * r.pan_rad_per_s * dt;
            pitch += deadzone(p.right_stick[1]) * r.pan_rad_per_s * dt;
        }
        if yaw != 0.0 || pitch != 0.0 {
            c.pan(yaw, pitch);
        }
        let mut rotate = axis(Key::X, Key::Z) * r.rotate_rad_per_s * dt;
        if input.mouse_middle {
            rotate += input.mouse_delta[0] * r.rotate_rad_per_pixel;
        }
        c.rotate(rotate);
        let mut zoom = axis(Key::PageUp, Key::PageDown);
        zoom += f64::from(u8::from(pad_held(PadButton::DPadUp))) - f64::from(u8::from(pad_held(PadButton::DPadDown)));
        c.zoom(zoom * r.zoom_mm_per_s * dt + input.wheel * r.zoom_mm_per_notch);
        if pressed(Key::O) || pad_pressed(PadButton::West) {
            c.optics = c.optics.toggled();
        }

        events.toggle_help = pressed(Key::H) || pad_pressed(PadButton::Select);
        events.toggle_pause = pressed(Key::P) || pad_pressed(PadButton::Start);
        events.toggle_tension_colours = pressed(Key::T) || pad_pressed(PadButton::East);
        events.toggle_clinician_drawer = pressed(Key::C);
        events.toggle_trainee_drawer = pressed(Key::M);
        events.reset = pressed(Key::Backspace);
        Frame { events, ..self.frame() }
    }
}

/// Stick values below 0.15 are treated as rest (sticks rarely centre exactly).
fn deadzone(v: f64) -> f64 {
    if !v.is_finite() || v.abs() < 0.15 {
        0.0
    } else {
        v.clamp(-1.0, 1.0)
    }
}

/// Trigger values below 0.05 are treated as released (an analogue trigger
/// at rest may read slightly above zero); the rest is clamped to [0, 1].
fn trigger_rest(v: f64) -> f64 {
    if !v.is_finite() || v < 0.05 {
        0.0
    } else {
        v.min(1.0)
    }
}
