use super::*;
use std::collections::HashSet;

fn controls() -> Controls {
    Controls::around(DVec3::new(0.0, 0.0, 30.0), 20.0)
}

fn keys(k: &[Key]) -> KeySet {
    k.iter().copied().collect()
}

#[test]
fn fulcrum_inverts_handle_motion_on_screen() {
    let mut c = controls();
    let before = c.handles[0];
    let right = c.camera.right();
    let f = c.update(&InputState { held: keys(&[Key::D]), ..Default::default() }, 0.1);
    let handle_moved = c.handles[0].handle_point() - before.handle_point();
    let tip_moved = f.poses[0].tip() - before.pose().tip();
    assert!(handle_moved.dot(right) > 0.0, "handle goes right");
    assert!(tip_moved.dot(right) < 0.0, "tip goes left");
    // The lever ratio: |tip motion| / |handle motion| = insertion / lever.
    let ratio = tip_moved.length() / handle_moved.length();
    assert!((ratio - before.insertion / before.lever).abs() < 0.02 * ratio, "{ratio}");
    // The port is a fixed point and the insertion is kept.
    assert_eq!(f.poses[0].pivot, before.pivot);
    assert!(((f.poses[0].tip() - before.pivot).length() - before.insertion).abs() < 1e-9);
    // The mouse does the same with a left drag (screen y down = handle down = tip up).
    let mut c = controls();
    let up = c.camera.up();
    let f = c.update(&InputState { mouse_left: true, mouse_delta: [0.0, 20.0], ..Default::default() }, 0.016);
    assert!((f.poses[0].tip() - before.pose().tip()).dot(up) > 0.0);
    // The other instrument did not move.
    assert_eq!(f.poses[1], controls().handles[1].pose());
}

#[test]
fn limits_hold_however_long_the_input() {
    let mut c = controls();
    let all = InputState { held: keys(&[Key::D, Key::W, Key::R, Key::E]), ..Default::default() };
    for _ in 0..2000 {
        c.update(&all, 0.05);
    }
    let h = c.handles[0];
    assert_eq!(h.insertion, h.limits.insertion.1);
    let angle = h.direction.dot(h.axis).clamp(-1.0, 1.0).acos();
    assert!(angle <= h.limits.max_angle + 1e-9, "{angle}");
    assert!(angle > h.limits.max_angle - 1e-3, "the handle reached the rim: {angle}");
    assert!(h.roll.abs() <= std::f64::consts::PI);
    for _ in 0..2000 {
        c.update(&InputState { held: keys(&[Key::F]), ..Default::default() }, 0.05);
    }
    assert_eq!(c.handles[0].insertion, c.handles[0].limits.insertion.0);
    // Jaw: the probe has none; the grasper's, toggled open, rises at its
    // rate to the upper limit, then back.
    let space = InputState { pressed: keys(&[Key::Space]), ..Default::default() };
    c.update(&space, 0.1);
    assert_eq!(c.handles[0].jaw, 0.0);
    c.update(&InputState { pressed: keys(&[Key::Digit2]), ..Default::default() }, 0.0);
    let f = c.update(&space, 0.1);
    assert!(f.events.jaw_toggled);
    assert!((c.handles[1].jaw - 0.2).abs() < 1e-12);
    for _ in 0..100 {
        c.update(&InputState::default(), 0.1);
    }
    assert_eq!(c.handles[1].jaw, c.handles[1].limits.jaw.1);
    c.update(&space, 0.1);
    for _ in 0..100 {
        c.update(&InputState::default(), 0.1);
    }
    assert_eq!(c.handles[1].jaw, 0.0);
    // Garbage time steps do nothing.
    let before = c.clone();
    c.update(&all, f64::NAN);
    assert_eq!(c.handles, before.handles);
}

#[test]
fn switching_and_toggles() {
    let mut c = controls();
    let f = c.update(&InputState { pressed: keys(&[Key::Tab]), ..Default::default() }, 0.01);
    assert_eq!(f.active, InstrumentRole::Grasper);
    assert!(f.events.switched);
    let f = c.update(&InputState { pressed: keys(&[Key::Digit2]), ..Default::default() }, 0.01);
    assert!(!f.events.switched && f.active == InstrumentRole::Grasper);
    let f = c.update(
        &InputState { pressed: keys(&[Key::Digit1, Key::H, Key::P, Key::T, Key::O]), ..Default::default() },
        0.01,
    );
    assert_eq!(f.active, InstrumentRole::Probe);
    assert!(f.events.toggle_help && f.events.toggle_pause && f.events.toggle_tension_colours);
    assert_eq!(f.camera.optics, Optics::Thirty);
    // Holding a toggle key does not repeat it.
    let f = c.update(&InputState { held: keys(&[Key::H, Key::O]), ..Default::default() }, 0.01);
    assert!(!f.events.toggle_help);
    assert_eq!(f.camera.optics, Optics::Thirty);
    // Gamepad: the left stick moves the active handle, the deadzone holds.
    let before = c.handles[0];
    let pad = |x: f64| InputState {
        gamepad: Some(Gamepad { left_stick: [x, 0.0], ..Default::default() }),
        ..Default::default()
    };
    c.update(&pad(0.1), 0.1);
    assert_eq!(c.handles[0], before);
    c.update(&pad(1.0), 0.1);
    assert!((c.handles[0].handle_point() - before.handle_point()).dot(c.camera.right()) > 1.0);
}

#[test]
fn gamepad_bindings_act_and_triggers_rest() {
    // Every pad button and axis the table names changes something.
    for b in bindings() {
        let mut pad = Gamepad::default();
        match b.trigger {
            Trigger::PadHeld(p) | Trigger::PadPressed(p) => {
                pad.held.push(p);
                pad.pressed.push(p);
            }
            Trigger::PadAxis(PadAxis::LeftStick) => pad.left_stick = [0.8, 0.5],
            Trigger::PadAxis(PadAxis::RightStick) => pad.right_stick = [0.8, 0.5],
            Trigger::PadAxis(PadAxis::LeftTrigger) => pad.left_trigger = 0.7,
            Trigger::PadAxis(PadAxis::RightTrigger) => pad.right_trigger = 0.7,
            _ => continue,
        }
        let mut c = controls();
        c.active = InstrumentRole::Grasper;
        c.handles[1].insertion = 100.0;
        c.camera.insertion = 100.0;
        let before = c.clone();
        let f = c.update(&InputState { gamepad: Some(pad), ..Default::default() }, 0.1);
        assert!(c != before || f.events != Events::default(), "{:?} does nothing", b.trigger);
    }
    // A trigger resting slightly above zero does not creep the instrument
    // in; a pulled one inserts in proportion, clamped at 1.
    let insertion = |t: f64| {
        let mut c = controls();
        c.handles[0].insertion = 100.0;
        let pad = Gamepad { right_trigger: t, ..Default::default() };
        c.update(&InputState { gamepad: Some(pad), ..Default::default() }, 0.1);
        c.handles[0].insertion - 100.0
    };
    assert_eq!(insertion(0.03), 0.0);
    assert_eq!(insertion(f64::NAN), 0.0);
    let (half, full) = (insertion(0.5), insertion(1.0));
    assert!(half > 0.0 && (full - 2.0 * half).abs() < 1e-9, "{half} {full}");
    assert_eq!(insertion(3.0), full);
    // The help overlay names the pad inputs.
    let help = help_lines();
    assert!(help.iter().any(|(k, what)| k.contains("gamepad South (A)") && what.contains("grasper")));
    assert!(help.iter().any(|(k, what)| k.contains("gamepad left stick") && what.contains("handle")));
}

#[test]
fn laparoscope_optics_and_limits() {
    let mut c = controls().camera;
    let d0 = c.view_direction();
    assert!((d0 - c.direction).length() < 1e-12, "0° optics look along the shaft");
    c.optics = Optics::Thirty;
    let d30 = c.view_direction();
    assert!((d30.dot(c.direction) - 30f64.to_radians().cos()).abs() < 1e-12);
    // Rolling a 30° scope sweeps its view around the shaft; the shaft stays.
    let shaft = c.direction;
    c.rotate(std::f64::consts::PI);
    assert_eq!(c.direction, shaft);
    assert!((c.view_direction().dot(shaft) - 30f64.to_radians().cos()).abs() < 1e-12);
    assert!((c.view_direction() - d30).length() > 0.9);
    // Camera frame is orthonormal.
    for v in [c.up(), c.right(), c.view_direction()] {
        assert!((v.length() - 1.0).abs() < 1e-12);
    }
    assert!(c.up().dot(c.view_direction()).abs() < 1e-12 && c.right().dot(c.up()).abs() < 1e-12);
    // Pan stays in the port's cone, zoom in the insertion range.
    for _ in 0..1000 {
        c.pan(0.05, 0.02);
        c.zoom(10.0);
    }
    assert!(c.direction.dot(c.axis).acos() <= c.limits.max_angle + 1e-9);
    assert_eq!(c.insertion, c.limits.insertion.1);
    let eye = c.eye();
    assert!(((eye - c.pivot).length() - c.insertion).abs() < 1e-9);
}

#[test]
fn bindings_are_complete_and_unambiguous() {
    let table = bindings();
    for a in Action::ALL {
        assert!(table.iter().any(|b| b.action == a), "{a:?} has no binding");
    }
    let mut inputs = HashSet::new();
    for b in &table {
        assert!(inputs.insert(b.trigger.input()), "{:?} is bound twice", b.trigger.input());
    }
    // Motions act while held, toggles once per press.
    for b in &table {
        let toggle = matches!(
            b.action,
            Action::ToggleJaw
                | Action::SwitchInstrument
                | Action::SelectLeftInstrument
                | Action::SelectRightInstrument
                | Action::ToggleOptics
                | Action::ToggleHelp
                | Action::TogglePause
                | Action::ToggleTensionColours
                | Action::ToggleClinicianDrawer
                | Action::ToggleTraineeDrawer
                | Action::Reset
        );
        let pressed = matches!(b.trigger, Trigger::KeyPressed(_) | Trigger::PadPressed(_));
        assert_eq!(toggle, pressed, "{b:?}");
    }
    // Every key the table names is a key the update reads: pressing each
    // changes something.
    for b in table.iter().filter(|b| matches!(b.trigger, Trigger::KeyHeld(_) | Trigger::KeyPressed(_))) {
        let (Trigger::KeyHeld(k) | Trigger::KeyPressed(k)) = b.trigger else { unreachable!() };
        let mut c = controls();
        if k == Key::Digit1 {
            c.active = InstrumentRole::Grasper;
        }
        c.handles[0].insertion = 100.0;
        c.camera.insertion = 100.0;
        let before = c.clone();
        let input = InputState { held: keys(&[k]), pressed: keys(&[k]), ..Default::default() };
        let f = c.update(&input, 0.1);
        assert!(c != before || f.events != Events::default(), "{k:?} does nothing");
    }
    let help = help_lines();
    assert_eq!(help.len(), Action::ALL.len());
    assert!(help.iter().any(|(keys, what)| keys.contains("Space") && what.contains("grasper")));
    assert_eq!(Key::ALL.len(), Key::ALL.iter().collect::<HashSet<_>>().len());
}
