//! The gilrs backend (feature `gamepad`): gilrs' standard layout mapped onto
//! [`crate::sim::controls::Gamepad`], read once per frame.
//!
//! It has two parts:
//!
//! * a pure mapping, [`pad_button`] and [`to_gamepad`], from gilrs' plain-data
//!   [`Button`] / [`Axis`] values (a [`RawPad`]) to the controls' state:
//!   sticks in [−1, 1] with x right and y up positive (gilrs already turns
//!   evdev's downward y up), triggers in [0, 1], held buttons (down now) and
//!   pressed buttons (went down since the last frame). It needs no device and
//!   is what the tests check;
//! * [`GamepadReader`], which owns [`gilrs::Gilrs`], drains its events each
//!   frame and gives the state of one pad (the one last used), or `None` when
//!   no pad is connected or gilrs could not start (no udev, no permission on
//!   `/dev/input`, a container): the simulator then runs on keyboard and
//!   mouse alone, with one line on stderr saying why.
//!
//! Deadzones: gilrs' default filters apply each device's stick deadzone, and
//! the controls apply their own (sticks below 0.15, triggers below 0.05 read
//! as rest), so this module passes values through, only clamped.

use super::{PadFrame, PadNotice};
use crate::sim::controls::{Gamepad, PadButton};
use gilrs::{Axis, Button, EventType, GamepadId, Gilrs};

/// The gilrs buttons the simulator reads, each with its controls button.
const BUTTONS: [(Button, PadButton); 10] = [
    (Button::South, PadButton::South),
    (Button::East, PadButton::East),
    (Button::West, PadButton::West),
    (Button::North, PadButton::North),
    // gilrs calls the bumpers (shoulder buttons) LeftTrigger / RightTrigger
    // and the analogue triggers LeftTrigger2 / RightTrigger2.
    (Button::LeftTrigger, PadButton::LeftBumper),
    (Button::RightTrigger, PadButton::RightBumper),
    (Button::Start, PadButton::Start),
    (Button::Select, PadButton::Select),
    (Button::DPadUp, PadButton::DPadUp),
    (Button::DPadDown, PadButton::DPadDown),
];

/// The controls button for a gilrs button, if the simulator binds it.
pub fn pad_button(b: Button) -> Option<PadButton> {
    BUTTONS.iter().find(|(g, _)| *g == b).map(|&(_, p)| p)
}

/// One pad's raw state in gilrs' terms, plain data (no device needed).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RawPad {
    /// Buttons down now.
    pub held: Vec<Button>,
    /// Buttons that went down since the last frame (from the events, so a
    /// press released within the frame still counts).
    pub went_down: Vec<Button>,
    /// Axis values (sticks in [−1, 1], y up positive); a missing axis is 0.
    pub axes: Vec<(Axis, f32)>,
    /// Analogue button values in [0, 1], for the triggers `LeftTrigger2` /
    /// `RightTrigger2`; a trigger without a value reads 1 while held.
    pub values: Vec<(Button, f32)>,
}

/// The controls' gamepad state for a raw pad.
pub fn to_gamepad(raw: &RawPad) -> Gamepad {
    let finite = |v: f32| if v.is_finite() { f64::from(v) } else { 0.0 };
    let axis = |a: Axis| raw.axes.iter().rev().find(|(x, _)| *x == a).map_or(0.0, |&(_, v)| finite(v).clamp(-1.0, 1.0));
    let trigger = |b: Button| {
        let v = match raw.values.iter().rev().find(|(x, _)| *x == b) {
            Some(&(_, v)) => finite(v),
            None => f64::from(u8::from(raw.held.contains(&b))),
        };
        v.clamp(0.0, 1.0)
    };
    let buttons = |list: &[Button]| {
        let mut out: Vec<PadButton> = Vec::new();
        for p in list.iter().filter_map(|&b| pad_button(b)) {
            if !out.contains(&p) {
                out.push(p);
            }
        }
        out
    };
    Gamepad {
        left_stick: [axis(Axis::LeftStickX), axis(Axis::LeftStickY)],
        right_stick: [axis(Axis::RightStickX), axis(Axis::RightStickY)],
        left_trigger: trigger(Button::LeftTrigger2),
        right_trigger: trigger(Button::RightTrigger2),
        pressed: buttons(&raw.went_down),
        held: buttons(&raw.held),
    }
}

/// Owns the gilrs context; [`poll`](Self::poll) once per frame.
pub struct GamepadReader {
    gilrs: Option<Gilrs>,
    /// The pad whose state is reported.
    active: Option<GamepadId>,
    /// Notices from start-up, handed out by the first poll.
    pending: Vec<PadNotice>,
}

impl GamepadReader {
    /// Starts gilrs. It never fails: without gilrs the reader reports no pad
    /// and its first poll carries a [`PadNotice::Unavailable`].
    pub fn new() -> Self {
        // gilrs has an `unimplemented!()` on an unexpected platform error: a
        // gamepad is optional, so a panic there must not stop the simulator.
        Self::from_start(std::panic::catch_unwind(Gilrs::new))
    }

    /// The reader for gilrs' start-up result (a panic caught as `Err`).
    fn from_start(started: std::thread::Result<Result<Gilrs, gilrs::Error>>) -> Self {
        let (gilrs, pending) = match started {
            Ok(Ok(g)) => {
                // Pads plugged in before the start send no Connected event.
                let notices = g.gamepads().map(|(_, p)| PadNotice::Connected(p.name().to_owned())).collect();
                (Some(g), notices)
            }
            Ok(Err(gilrs::Error::NotImplemented(_))) => {
                (None, vec![PadNotice::Unavailable("gilrs does not support this platform".into())])
            }
            Ok(Err(e)) => (None, vec![PadNotice::Unavailable(e.to_string())]),
            Err(_) => (None, vec![PadNotice::Unavailable("gilrs failed to start".into())]),
        };
        Self { gilrs, active: None, pending }
    }

    /// Whether gilrs started (pads can be connected and read).
    pub fn is_available(&self) -> bool {
        self.gilrs.is_some()
    }

    /// Drains gilrs' events and reads the active pad's state.
    pub fn poll(&mut self) -> PadFrame {
        let mut notices = std::mem::take(&mut self.pending);
        let Some(g) = self.gilrs.as_mut() else { return PadFrame { pad: None, notices } };
        let mut went_down: Vec<(GamepadId, Button)> = Vec::new();
        while let Some(ev) = g.next_event() {
            let id = ev.id;
            match ev.event {
                EventType::Connected => {
                    notices.push(PadNotice::Connected(g.gamepad(id).name().to_owned()));
                }
                EventType::Disconnected => {
                    notices.push(PadNotice::Disconnected(g.gamepad(id).name().to_owned()));
                    if self.active == Some(id) {
                        self.active = None;
                    }
                }
                EventType::ButtonPressed(b, _) => {
                    went_down.push((id, b));
                    self.active = Some(id);
                }
                // A stick or trigger pushed well away from rest makes its pad
                // the active one too (noise near rest does not).
                EventType::AxisChanged(_, v, _) | EventType::ButtonChanged(_, v, _) if v.abs() > 0.5 => {
                    self.active = Some(id);
                }
                _ => {}
            }
        }
        if self.active.is_none_or(|id| g.connected_gamepad(id).is_none()) {
            self.active = g.gamepads().next().map(|(id, _)| id);
        }
        let pad = self.active.and_then(|id| g.connected_gamepad(id)).map(|p| {
            let raw = RawPad {
                held: BUTTONS.iter().map(|&(b, _)| b).filter(|&b| p.is_pressed(b)).collect(),
                went_down: went_down.iter().filter(|(i, _)| *i == p.id()).map(|&(_, b)| b).collect(),
                axes: [Axis::LeftStickX, Axis::LeftStickY, Axis::RightStickX, Axis::RightStickY]
                    .into_iter()
                    .map(|a| (a, p.value(a)))
                    .collect(),
                values: [Button::LeftTrigger2, Button::RightTrigger2]
                    .into_iter()
                    .filter_map(|b| p.button_data(b).map(|d| (b, d.value())))
                    .collect(),
            };
            to_gamepad(&raw)
        });
        PadFrame { pad, notices }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::controls::{bindings, Trigger};

    #[test]
    fn buttons_map_to_the_standard_layout() {
        assert_eq!(pad_button(Button::South), Some(PadButton::South));
        assert_eq!(pad_button(Button::North), Some(PadButton::North));
        assert_eq!(pad_button(Button::LeftTrigger), Some(PadButton::LeftBumper));
        assert_eq!(pad_button(Button::RightTrigger), Some(PadButton::RightBumper));
        assert_eq!(pad_button(Button::Select), Some(PadButton::Select));
        assert_eq!(pad_button(Button::DPadDown), Some(PadButton::DPadDown));
        // The analogue triggers are axes of the controls, not buttons.
        for b in [Button::LeftTrigger2, Button::RightTrigger2, Button::Mode, Button::DPadLeft, Button::Unknown] {
            assert_eq!(pad_button(b), None, "{b:?}");
        }
        // Every pad button the binding table names is reachable from gilrs,
        // by exactly one gilrs button.
        for b in bindings() {
            if let Trigger::PadHeld(p) | Trigger::PadPressed(p) = b.trigger {
                assert_eq!(BUTTONS.iter().filter(|(_, q)| *q == p).count(), 1, "{p:?}");
            }
        }
    }

    #[test]
    fn pressed_is_this_frame_held_is_down_now() {
        let raw = RawPad {
            // South held from an earlier frame; East tapped and released
            // within this frame; West went down now and is held.
            held: vec![Button::South, Button::West, Button::Mode],
            went_down: vec![Button::East, Button::West, Button::West, Button::Mode],
            ..Default::default()
        };
        let g = to_gamepad(&raw);
        assert_eq!(g.held, vec![PadButton::South, PadButton::West]);
        assert_eq!(g.pressed, vec![PadButton::East, PadButton::West]);
        assert_eq!(to_gamepad(&RawPad::default()), Gamepad::default());
    }

    #[test]
    fn axes_and_triggers_keep_their_ranges() {
        let raw = RawPad {
            axes: vec![
                (Axis::LeftStickX, 0.5),
                (Axis::LeftStickY, 1.7),
                (Axis::RightStickX, f32::NAN),
                (Axis::RightStickY, -0.25),
                (Axis::LeftZ, 0.9),
            ],
            values: vec![(Button::LeftTrigger2, 0.3), (Button::RightTrigger2, -0.2)],
            ..Default::default()
        };
        let g = to_gamepad(&raw);
        assert_eq!(g.left_stick, [0.5, 1.0], "y up positive, clamped");
        assert_eq!(g.right_stick, [0.0, -0.25], "garbage reads as rest");
        assert!((g.left_trigger - 0.3).abs() < 1e-7);
        assert_eq!(g.right_trigger, 0.0);
        // A digital trigger (no analogue value) reads 1 while held.
        let g = to_gamepad(&RawPad { held: vec![Button::RightTrigger2], ..Default::default() });
        assert_eq!((g.left_trigger, g.right_trigger), (0.0, 1.0));
        assert!(g.held.is_empty(), "triggers are axes, not buttons");
    }

    #[test]
    fn the_mapped_pad_drives_the_controls() {
        use crate::sim::controls::{Controls, InputState};
        let mut c = Controls::around(glam::DVec3::new(0.0, 0.0, 30.0), 20.0);
        c.handles[0].insertion = 100.0;
        let before = c.clone();
        // Stick up: the handle goes up on screen; right trigger inserts;
        // South toggles the (probe's, jawless) jaws: an event.
        let raw = RawPad {
            held: vec![Button::South],
            went_down: vec![Button::South],
            axes: vec![(Axis::LeftStickY, 1.0)],
            values: vec![(Button::RightTrigger2, 1.0)],
        };
        let f = c.update(&InputState { gamepad: Some(to_gamepad(&raw)), ..Default::default() }, 0.1);
        let up = before.camera.up();
        assert!((c.handles[0].handle_point() - before.handles[0].handle_point()).dot(up) > 1.0);
        assert!(c.handles[0].insertion > 100.0);
        assert!(f.events.jaw_toggled);
        // A stick resting inside the controls' deadzone moves nothing.
        let mut c = before.clone();
        let raw = RawPad { axes: vec![(Axis::LeftStickX, 0.1), (Axis::RightStickY, -0.1)], ..Default::default() };
        c.update(&InputState { gamepad: Some(to_gamepad(&raw)), ..Default::default() }, 0.1);
        assert_eq!(c, before);
    }

    #[test]
    fn a_failed_start_is_one_notice_and_no_pad() {
        let failures: [std::thread::Result<Result<Gilrs, gilrs::Error>>; 2] =
            [Ok(Err(gilrs::Error::Other("Failed to create udev context".into()))), Err(Box::new("a panic in gilrs"))];
        for started in failures {
            let mut r = GamepadReader::from_start(started);
            assert!(!r.is_available());
            let first = r.poll();
            assert_eq!(first.pad, None);
            let [PadNotice::Unavailable(why)] = first.notices.as_slice() else { panic!("{:?}", first.notices) };
            assert!(!why.is_empty());
            assert_eq!(r.poll(), PadFrame::default(), "said once");
        }
    }
}
