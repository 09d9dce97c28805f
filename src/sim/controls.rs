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

use crate::sim::instrument::TrocarPose;
use glam::DVec3;

/// Keyboard keys the simulator binds (the app maps its key codes onto these).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Key {
    W,
    A,
    S,
    D,
    Q,
    E,
    R,
    F,
    Space,
    Tab,
    Digit1,
    Digit2,
    O,
    H,
    P,
    T,
    Backspace,
    Up,
    Down,
    Left,
    Right,
    PageUp,
    PageDown,
    Z,
    X,
}

impl Key {
    pub const ALL: [Key; 25] = [
        Key::W,
        Key::A,
        Key::S,
        Key::D,
        Key::Q,
        Key::E,
        Key::R,
        Key::F,
        Key::Space,
        Key::Tab,
        Key::Digit1,
        Key::Digit2,
        Key::O,
        Key::H,
        Key::P,
        Key::T,
        Key::Backspace,
        Key::Up,
        Key::Down,
        Key::Left,
        Key::Right,
        Key::PageUp,
        Key::PageDown,
        Key::Z,
        Key::X,
    ];

    /// The key's label for the help overlay.
    pub fn label(self) -> &'static str {
        match self {
            Key::W => "W",
            Key::A => "A",
            Key::S => "S",
            Key::D => "D",
            Key::Q => "Q",
            Key::E => "E",
            Key::R => "R",
            Key::F => "F",
            Key::Space => "Space",
            Key::Tab => "Tab",
            Key::Digit1 => "1",
            Key::Digit2 => "2",
            Key::O => "O",
            Key::H => "H",
            Key::P => "P",
            Key::T => "T",
            Key::Backspace => "Backspace",
            Key::Up => "Up",
            Key::Down => "Down",
            Key::Left => "Left",
            Key::Right => "Right",
            Key::PageUp => "PageUp",
            Key::PageDown => "PageDown",
            Key::Z => "Z",
            Key::X => "X",
        }
    }
}

/// A set of keys (a bit set over [`Key`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct KeySet(u32);

impl KeySet {
    pub fn insert(&mut self, k: Key) {
        self.0 |= 1 << k as u32;
    }
    pub fn remove(&mut self, k: Key) {
        self.0 &= !(1 << k as u32);
    }
    pub fn contains(&self, k: Key) -> bool {
        self.0 & (1 << k as u32) != 0
    }
    pub fn is_empty(&self) -> bool {
        self.0 == 0
    }
    pub fn iter(&self) -> impl Iterator<Item = Key> + '_ {
        Key::ALL.into_iter().filter(|k| self.contains(*k))
    }
}

impl FromIterator<Key> for KeySet {
    fn from_iter<I: IntoIterator<Item = Key>>(iter: I) -> Self {
        let mut s = KeySet::default();
        iter.into_iter().for_each(|k| s.insert(k));
        s
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MouseButton {
    Left,
    Right,
    Middle,
}

/// Gamepad buttons (standard layout; the app maps gilrs buttons onto these).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PadButton {
    South,
    East,
    West,
    North,
    LeftBumper,
    RightBumper,
    Start,
    Select,
    DPadUp,
    DPadDown,
}

impl PadButton {
    /// The button's label for the help overlay (position in the standard
    /// layout, with the Xbox-style name: pads print different symbols).
    pub fn label(self) -> &'static str {
        match self {
            PadButton::South => "South (A)",
            PadButton::East => "East (B)",
            PadButton::West => "West (X)",
            PadButton::North => "North (Y)",
            PadButton::LeftBumper => "left bumper",
            PadButton::RightBumper => "right bumper",
            PadButton::Start => "Start",
            PadButton::Select => "Select (Back)",
            PadButton::DPadUp => "D-pad up",
            PadButton::DPadDown => "D-pad down",
        }
    }
}

/// Gamepad axes, each in [−1, 1] (triggers in [0, 1]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PadAxis {
    LeftStick,
    RightStick,
    LeftTrigger,
    RightTrigger,
}

impl PadAxis {
    /// The axis's label for the help overlay.
    pub fn label(self) -> &'static str {
        match self {
            PadAxis::LeftStick => "left stick",
            PadAxis::RightStick => "right stick",
            PadAxis::LeftTrigger => "left trigger",
            PadAxis::RightTrigger => "right trigger",
        }
    }
}

/// A gamepad's state this frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Gamepad {
    /// `[x, y]`, right and up positive.
    pub left_stick: [f64; 2],
    pub right_stick: [f64; 2],
    pub left_trigger: f64,
    pub right_trigger: f64,
    /// Buttons that went down this frame.
    pub pressed: Vec<PadButton>,
    /// Buttons held.
    pub held: Vec<PadButton>,
}

/// Everything the controls read in one frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct InputState {
    /// Keys held down.
    pub held: KeySet,
    /// Keys that went down this frame (toggles act on these).
    pub pressed: KeySet,
    /// Mouse motion this frame (pixels, x right, y down).
    pub mouse_delta: [f64; 2],
    /// Wheel motion this frame (notches, positive away from the user).
    pub wheel: f64,
    pub mouse_left: bool,
    pub mouse_right: bool,
    pub mouse_middle: bool,
    pub gamepad: Option<Gamepad>,
}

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
    Reset,
}

impl Action {
    pub const ALL: [Action; 29] = [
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

/// How far a handle may move through its port.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PortLimits {
    /// Insertion depth range, port to tip (mm).
    pub insertion: (f64, f64),
    /// Jaw opening range (rad).
    pub jaw: (f64, f64),
    /// Largest angle between the shaft and the port axis (rad).
    pub max_angle: f64,
}

impl Default for PortLimits {
    fn default() -> Self {
        Self { insertion: (10.0, 300.0), jaw: (0.0, 1.0), max_angle: 60f64.to_radians() }
    }
}

/// Shaft length between handle and port (mm): about half of a standard
/// 330 mm laparoscopic instrument is outside the abdominal wall.
pub const DEFAULT_LEVER: f64 = 150.0;

/// An instrument handle outside the body, its shaft through a trocar port.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Handle {
    /// The port (fulcrum), world mm.
    pub pivot: DVec3,
    /// The port's axis into the body (unit): the neutral shaft direction.
    pub axis: DVec3,
    /// Current shaft direction into the body (unit).
    pub direction: DVec3,
    pub insertion: f64,
    pub roll: f64,
    pub jaw: f64,
    /// Length of shaft between the handle and the port (mm): the lever arm
    /// outside. The tip moves `insertion / lever` times the handle motion.
    pub lever: f64,
    pub limits: PortLimits,
}

impl Handle {
    /// A handle whose shaft points from `pivot` at `target`, the tip
    /// `insertion` mm inside. Its port axis is that direction.
    pub fn aimed(pivot: DVec3, target: DVec3, insertion: f64, limits: PortLimits) -> Option<Self> {
        let axis = (target - pivot).try_normalize()?;
        let mut h = Self { pivot, axis, direction: axis, insertion, roll: 0.0, jaw: 0.0, lever: DEFAULT_LEVER, limits };
        h.clamp();
        Some(h)
    }

    /// A handle holding `pose`, its port axis the pose's shaft direction.
    pub fn from_pose(pose: &TrocarPose, limits: PortLimits) -> Self {
        let mut h = Self {
            pivot: pose.pivot,
            axis: pose.direction,
            direction: pose.direction,
            insertion: pose.insertion,
            roll: pose.roll,
            jaw: pose.jaw,
            lever: DEFAULT_LEVER,
            limits,
        };
        h.clamp();
        h
    }

    pub fn pose(&self) -> TrocarPose {
        TrocarPose {
            pivot: self.pivot,
            direction: self.direction,
            insertion: self.insertion,
            roll: self.roll,
            jaw: self.jaw,
        }
    }

    /// Where the handle is (outside the body).
    pub fn handle_point(&self) -> DVec3 {
        self.pivot - self.direction * self.lever
    }

    /// Moves the handle by `delta` (mm; its component along the shaft is
    /// ignored — that is insertion) and pivots the shaft through the port:
    /// the tip moves opposite (fulcrum inversion). The shaft stays within
    /// `max_angle` of the port axis.
    pub fn move_handle(&mut self, delta: DVec3) {
        let lateral = delta - self.direction * delta.dot(self.direction);
        let handle = self.handle_point() + lateral;
        if let Some(p) = TrocarPose::from_handle(self.pivot, handle, self.insertion, self.roll, self.jaw) {
            self.direction = p.direction;
        }
        self.clamp();
    }

    pub fn insert(&mut self, mm: f64) {
        self.insertion += mm;
        self.clamp();
    }

    pub fn roll_by(&mut self, rad: f64) {
        if rad == 0.0 {
            return;
        }
        // Keep roll in (−π, π] so it never grows without bound.
        self.roll = (self.roll + rad + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    }

    pub fn set_jaw(&mut self, rad: f64) {
        self.jaw = rad;
        self.clamp();
    }

    /// Enforces the limits.
    fn clamp(&mut self) {
        let l = self.limits;
        self.insertion = self.insertion.clamp(l.insertion.0, l.insertion.1);
        self.jaw = self.jaw.clamp(l.jaw.0, l.jaw.1);
        self.direction = clamp_to_cone(self.direction, self.axis, l.max_angle);
    }
}

/// `direction` if within `max_angle` of `axis`, else the nearest direction
/// on the cone's rim.
fn clamp_to_cone(direction: DVec3, axis: DVec3, max_angle: f64) -> DVec3 {
    let cos = direction.dot(axis).clamp(-1.0, 1.0);
    if cos.acos() <= max_angle {
        return direction;
    }
    let side = (direction - axis * cos).try_normalize().unwrap_or_else(|| axis.any_orthonormal_vector());
    axis * max_angle.cos() + side * max_angle.sin()
}

/// Laparoscope optics: the angle between the shaft and the view direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Optics {
    Zero,
    Thirty,
}

impl Optics {
    pub fn angle(self) -> f64 {
        match self {
            Optics::Zero => 0.0,
            Optics::Thirty => 30f64.to_radians(),
        }
    }
    pub fn toggled(self) -> Self {
        match self {
            Optics::Zero => Optics::Thirty,
            Optics::Thirty => Optics::Zero,
        }
    }
}

/// The laparoscope: a camera on a shaft through its own port.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Laparoscope {
    pub pivot: DVec3,
    pub axis: DVec3,
    pub direction: DVec3,
    pub insertion: f64,
    pub roll: f64,
    pub optics: Optics,
    /// Vertical field of view (rad); laparoscopes see about 70°.
    pub fov_y: f64,
    pub limits: PortLimits,
}

impl Laparoscope {
    /// A scope through `pivot` looking at `target`, its lens `insertion` mm in.
    pub fn aimed(pivot: DVec3, target: DVec3, insertion: f64) -> Option<Self> {
        let axis = (target - pivot).try_normalize()?;
        let limits = PortLimits { insertion: (5.0, 250.0), jaw: (0.0, 0.0), max_angle: 50f64.to_radians() };
        Some(Self {
            pivot,
            axis,
            direction: axis,
            insertion: insertion.clamp(limits.insertion.0, limits.insertion.1),
            roll: 0.0,
            optics: Optics::Zero,
            fov_y: 70f64.to_radians(),
            limits,
        })
    }

    /// The lens (camera position).
    pub fn eye(&self) -> DVec3 {
        self.pivot + self.direction * self.insertion
    }

    /// The shaft frame: `(right, up)` perpendicular to the shaft, rolled by
    /// `roll`; at roll 0, up is the world +z projected off the shaft.
    fn shaft_frame(&self) -> (DVec3, DVec3) {
        let d = self.direction;
        let up0 = (DVec3::Z - d * d.z).try_normalize().unwrap_or_else(|| d.any_orthonormal_vector());
        let right0 = d.cross(up0);
        let (s, c) = self.roll.sin_cos();
        (right0 * c + up0 * s, up0 * c - right0 * s)
    }

    /// Where the camera looks: the shaft direction tilted by the optics
    /// angle towards the scope's "down" (an angled scope looks obliquely
    /// down off its axis when held with the light post up).
    pub fn view_direction(&self) -> DVec3 {
        let (_, up) = self.shaft_frame();
        let a = self.optics.angle();
        (self.direction * a.cos() - up * a.sin()).normalize()
    }

    /// Camera up vector (perpendicular to the view direction).
    pub fn up(&self) -> DVec3 {
        let (right, _) = self.shaft_frame();
        right.cross(self.view_direction()).normalize()
    }

    pub fn right(&self) -> DVec3 {
        self.view_direction().cross(self.up()).normalize()
    }

    /// Pivots the scope about its port: `yaw` turns the view right, `pitch`
    /// up (rad), within the port's cone.
    pub fn pan(&mut self, yaw: f64, pitch: f64) {
        let (right, up) = self.shaft_frame();
        let d = (self.direction + right * yaw.tan() + up * pitch.tan()).normalize();
        self.direction = clamp_to_cone(d, self.axis, self.limits.max_angle);
    }

    pub fn rotate(&mut self, rad: f64) {
        if rad == 0.0 {
            return;
        }
        self.roll = (self.roll + rad + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    }

    pub fn zoom(&mut self, mm: f64) {
        self.insertion = (self.insertion + mm).clamp(self.limits.insertion.0, self.limits.insertion.1);
    }
}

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
    pub reset: bool,
    /// The active instrument changed this frame.
    pub switched: bool,
    /// The jaw target of the active instrument flipped this frame.
    pub jaw_toggled: bool,
}

/// The controls' output for one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Target poses of the two instruments (left, right).
    pub poses: [TrocarPose; 2],
    pub active: usize,
    pub camera: Laparoscope,
    pub events: Events,
}

/// The trainee's controls: two handles, the scope, the active instrument.
#[derive(Debug, Clone, PartialEq)]
pub struct Controls {
    pub handles: [Handle; 2],
    pub camera: Laparoscope,
    pub active: usize,
    pub rates: Rates,
    /// Jaw opening each handle is moving towards (rad).
    pub jaw_target: [f64; 2],
}

impl Controls {
    pub fn new(handles: [Handle; 2], camera: Laparoscope) -> Self {
        Self { handles, camera, active: 0, rates: Rates::default(), jaw_target: [0.0; 2] }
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
            poses: [self.handles[0].pose(), self.handles[1].pose()],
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
            self.active = 1 - self.active;
            events.switched = true;
        }
        for (k, i) in [(Key::Digit1, 0), (Key::Digit2, 1)] {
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

#[cfg(test)]
mod tests {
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
        assert_eq!(f.active, 1);
        assert!(f.events.switched);
        let f = c.update(&InputState { pressed: keys(&[Key::Digit2]), ..Default::default() }, 0.01);
        assert!(!f.events.switched && f.active == 1);
        let f = c.update(
            &InputState { pressed: keys(&[Key::Digit1, Key::H, Key::P, Key::T, Key::O]), ..Default::default() },
            0.01,
        );
        assert_eq!(f.active, 0);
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
            c.active = 1;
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
                c.active = 1;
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
}
