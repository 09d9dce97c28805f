//! The binding table: which input triggers which action, as data the help
//! overlay shows and the tests check.

use super::{Key, MouseButton, PadAxis, PadButton};

/// What a binding does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Action {
    /// Move the active handle (the tip moves the opposite way).
    HandleLeft,
    HandleRight,
    HandleUp,
    HandleDown,
    /// Move the active handle with the mouse or stick.
    HandleMove,
    Insert,
    Retract,
    RollLeft,
    RollRight,
    /// Open or close the grasper's jaws.
    ToggleJaw,
    /// Switch the active instrument.
    SwitchInstrument,
    SelectLeftInstrument,
    SelectRightInstrument,
    /// Pivot the laparoscope about its port.
    CameraPan,
    CameraPanLeft,
    CameraPanRight,
    CameraPanUp,
    CameraPanDown,
    /// Roll the laparoscope about its shaft.
    CameraRotate,
    CameraRotateLeft,
    CameraRotateRight,
    /// Insert (zoom in) or withdraw (zoom out) the laparoscope.
    CameraZoom,
    CameraZoomIn,
    CameraZoomOut,
    ToggleOptics,
    ToggleHelp,
    TogglePause,
    ToggleTensionColours,
    /// Open or close the clinician's drawer (presets, organ, law edits).
    ToggleClinicianDrawer,
    /// Open or close the trainee's drawer (force plots, metrics, export).
    ToggleTraineeDrawer,
    Reset,
}

impl Action {
    pub const ALL: [Action; 31] = [
        Action::HandleLeft,
        Action::HandleRight,
        Action::HandleUp,
        Action::HandleDown,
        Action::HandleMove,
        Action::Insert,
        Action::Retract,
        Action::RollLeft,
        Action::RollRight,
        Action::ToggleJaw,
        Action::SwitchInstrument,
        Action::SelectLeftInstrument,
        Action::SelectRightInstrument,
        Action::CameraPan,
        Action::CameraPanLeft,
        Action::CameraPanRight,
        Action::CameraPanUp,
        Action::CameraPanDown,
        Action::CameraRotate,
        Action::CameraRotateLeft,
        Action::CameraRotateRight,
        Action::CameraZoom,
        Action::CameraZoomIn,
        Action::CameraZoomOut,
        Action::ToggleOptics,
        Action::ToggleHelp,
        Action::TogglePause,
        Action::ToggleTensionColours,
        Action::ToggleClinicianDrawer,
        Action::ToggleTraineeDrawer,
        Action::Reset,
    ];

    /// Text for the help overlay.
    pub fn describe(self) -> &'static str {
        match self {
            Action::HandleLeft => "move handle left (tip goes right)",
            Action::HandleRight => "move handle right (tip goes left)",
            Action::HandleUp => "move handle up (tip goes down)",
            Action::HandleDown => "move handle down (tip goes up)",
            Action::HandleMove => "move handle through the port",
            Action::Insert => "insert instrument",
            Action::Retract => "retract instrument",
            Action::RollLeft => "roll instrument left",
            Action::RollRight => "roll instrument right",
            Action::ToggleJaw => "open / close grasper jaws",
            Action::SwitchInstrument => "switch active instrument",
            Action::SelectLeftInstrument => "select left instrument (probe)",
            Action::SelectRightInstrument => "select right instrument (grasper)",
            Action::CameraPan => "pan laparoscope about its port",
            Action::CameraPanLeft => "pan laparoscope left",
            Action::CameraPanRight => "pan laparoscope right",
            Action::CameraPanUp => "pan laparoscope up",
            Action::CameraPanDown => "pan laparoscope down",
            Action::CameraRotate => "rotate laparoscope about its shaft",
            Action::CameraRotateLeft => "rotate laparoscope left",
            Action::CameraRotateRight => "rotate laparoscope right",
            Action::CameraZoom => "zoom (insert / withdraw laparoscope)",
            Action::CameraZoomIn => "zoom in",
            Action::CameraZoomOut => "zoom out",
            Action::ToggleOptics => "toggle 0° / 30° optics",
            Action::ToggleHelp => "show / hide this help",
            Action::TogglePause => "pause / resume physics",
            Action::ToggleTensionColours => "colour capsule by tension",
            Action::ToggleClinicianDrawer => "open / close the clinician drawer (tissue, organ)",
            Action::ToggleTraineeDrawer => "open / close the trainee drawer (plots, metrics, export)",
            Action::Reset => "reset the scene",
        }
    }
}

/// What triggers a binding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Trigger {
    /// Acts while held (motions).
    KeyHeld(Key),
    /// Acts once when pressed (toggles).
    KeyPressed(Key),
    /// Mouse motion while the button is held.
    MouseDrag(MouseButton),
    Wheel,
    PadAxis(PadAxis),
    PadHeld(PadButton),
    PadPressed(PadButton),
}

impl Trigger {
    /// The physical input, whatever the mode (held/pressed): two bindings on
    /// one physical input would be ambiguous.
    pub fn input(self) -> Trigger {
        match self {
            Trigger::KeyPressed(k) => Trigger::KeyHeld(k),
            Trigger::PadPressed(b) => Trigger::PadHeld(b),
            t => t,
        }
    }

    /// Label for the help overlay.
    pub fn label(self) -> String {
        match self {
            Trigger::KeyHeld(k) | Trigger::KeyPressed(k) => k.label().into(),
            Trigger::MouseDrag(b) => format!("{b:?} mouse drag"),
            Trigger::Wheel => "mouse wheel".into(),
            Trigger::PadAxis(a) => format!("gamepad {}", a.label()),
            Trigger::PadHeld(b) | Trigger::PadPressed(b) => format!("gamepad {}", b.label()),
        }
    }
}

/// One row of the binding table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Binding {
    pub trigger: Trigger,
    pub action: Action,
}

/// The binding table (keyboard, mouse, gamepad), in help-overlay order.
pub fn bindings() -> Vec<Binding> {
    use Action as A;
    use Trigger as T;
    let b = |trigger, action| Binding { trigger, action };
    vec![
        b(T::KeyHeld(Key::A), A::HandleLeft),
        b(T::KeyHeld(Key::D), A::HandleRight),
        b(T::KeyHeld(Key::W), A::HandleUp),
        b(T::KeyHeld(Key::S), A::HandleDown),
        b(T::MouseDrag(MouseButton::Left), A::HandleMove),
        b(T::PadAxis(PadAxis::LeftStick), A::HandleMove),
        b(T::KeyHeld(Key::R), A::Insert),
        b(T::PadAxis(PadAxis::RightTrigger), A::Insert),
        b(T::KeyHeld(Key::F), A::Retract),
        b(T::PadAxis(PadAxis::LeftTrigger), A::Retract),
        b(T::KeyHeld(Key::Q), A::RollLeft),
        b(T::PadHeld(PadButton::LeftBumper), A::RollLeft),
        b(T::KeyHeld(Key::E), A::RollRight),
        b(T::PadHeld(PadButton::RightBumper), A::RollRight),
        b(T::KeyPressed(Key::Space), A::ToggleJaw),
        b(T::PadPressed(PadButton::South), A::ToggleJaw),
        b(T::KeyPressed(Key::Tab), A::SwitchInstrument),
        b(T::PadPressed(PadButton::North), A::SwitchInstrument),
        b(T::KeyPressed(Key::Digit1), A::SelectLeftInstrument),
        b(T::KeyPressed(Key::Digit2), A::SelectRightInstrument),
        b(T::MouseDrag(MouseButton::Right), A::CameraPan),
        b(T::PadAxis(PadAxis::RightStick), A::CameraPan),
        b(T::KeyHeld(Key::Left), A::CameraPanLeft),
        b(T::KeyHeld(Key::Right), A::CameraPanRight),
        b(T::KeyHeld(Key::Up), A::CameraPanUp),
        b(T::KeyHeld(Key::Down), A::CameraPanDown),
        b(T::MouseDrag(MouseButton::Middle), A::CameraRotate),
        b(T::KeyHeld(Key::Z), A::CameraRotateLeft),
        b(T::KeyHeld(Key::X), A::CameraRotateRight),
        b(T::Wheel, A::CameraZoom),
        b(T::KeyHeld(Key::PageUp), A::CameraZoomIn),
        b(T::PadHeld(PadButton::DPadUp), A::CameraZoomIn),
        b(T::KeyHeld(Key::PageDown), A::CameraZoomOut),
        b(T::PadHeld(PadButton::DPadDown), A::CameraZoomOut),
        b(T::KeyPressed(Key::O), A::ToggleOptics),
        b(T::PadPressed(PadButton::West), A::ToggleOptics),
        b(T::KeyPressed(Key::H), A::ToggleHelp),
        b(T::PadPressed(PadButton::Select), A::ToggleHelp),
        b(T::KeyPressed(Key::P), A::TogglePause),
        b(T::PadPressed(PadButton::Start), A::TogglePause),
        b(T::KeyPressed(Key::T), A::ToggleTensionColours),
        b(T::PadPressed(PadButton::East), A::ToggleTensionColours),
        b(T::KeyPressed(Key::C), A::ToggleClinicianDrawer),
        b(T::KeyPressed(Key::M), A::ToggleTraineeDrawer),
        b(T::KeyPressed(Key::Backspace), A::Reset),
    ]
}

/// The help overlay's lines: `(inputs, description)` per action.
pub fn help_lines() -> Vec<(String, &'static str)> {
    let table = bindings();
    Action::ALL
        .iter()
        .map(|&a| {
            let inputs: Vec<String> = table.iter().filter(|b| b.action == a).map(|b| b.trigger.label()).collect();
            (inputs.join(" / "), a.describe())
        })
        .collect()
}
