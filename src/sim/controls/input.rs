//! The plain-data input state the app fills from its window events each
//! frame: keys, mouse buttons, an optional gamepad.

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
    C,
    M,
}

impl Key {
    pub const ALL: [Key; 27] = [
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
        Key::C,
        Key::M,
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
            Key::C => "C",
            Key::M => "M",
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
