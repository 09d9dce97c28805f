//! The window's gamepad input, read once per frame.
//!
//! This room owns the gamepad backend and nothing of the controls: what each
//! button does is [`crate::sim::controls`]' binding table. With the cargo feature
//! `gamepad` the backend is gilrs (`gilrs_pad.rs`: evdev through libudev on
//! Linux, so building it needs `libudev-dev` and `pkg-config`); without it
//! (the default, so that a fresh machine builds with nothing but a Rust
//! toolchain) the reader reports no pad once and the simulator runs on
//! keyboard and mouse. Either way the window sees the same
//! [`GamepadReader`], [`PadFrame`] and [`PadNotice`].

use crate::sim::controls::Gamepad;
use std::fmt;

#[cfg(feature = "gamepad")]
mod gilrs_pad;
#[cfg(feature = "gamepad")]
pub use gilrs_pad::{pad_button, to_gamepad, GamepadReader, RawPad};

#[cfg(not(feature = "gamepad"))]
mod absent;
#[cfg(not(feature = "gamepad"))]
pub use absent::GamepadReader;

/// Something the window should tell the user about the pads (one line each).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PadNotice {
    Connected(String),
    Disconnected(String),
    /// gilrs did not start: the simulator runs without a gamepad.
    Unavailable(String),
}

impl fmt::Display for PadNotice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PadNotice::Connected(name) => write!(f, "gamepad connected: {name}"),
            PadNotice::Disconnected(name) => write!(f, "gamepad disconnected: {name}"),
            PadNotice::Unavailable(why) => write!(f, "no gamepad input ({why}); keyboard and mouse only"),
        }
    }
}

/// One frame's gamepad reading.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PadFrame {
    /// The pad last used (or the first connected), `None` without one.
    pub pad: Option<Gamepad>,
    /// Connections, disconnections and start-up failures since the last frame.
    pub notices: Vec<PadNotice>,
}

impl Default for GamepadReader {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn notices_are_one_line_each() {
        assert_eq!(PadNotice::Connected("Pad 1".into()).to_string(), "gamepad connected: Pad 1");
        assert_eq!(PadNotice::Disconnected("Pad 1".into()).to_string(), "gamepad disconnected: Pad 1");
        let u = PadNotice::Unavailable("no udev".into()).to_string();
        assert!(u.contains("no udev") && !u.contains('\n'), "{u}");
    }

    #[test]
    fn the_reader_starts_with_or_without_a_pad() {
        // Whatever this machine and build have (usually no pad, maybe no
        // udev, maybe no gamepad feature), the reader starts and polls
        // without panicking; without a backend it reports no pad and says
        // why once.
        let mut r = GamepadReader::new();
        let first = r.poll();
        eprintln!("gamepad backend started: {}; {:?}", r.is_available(), first.notices);
        if !r.is_available() {
            assert_eq!(first.pad, None);
            assert!(matches!(first.notices.as_slice(), [PadNotice::Unavailable(_)]), "{:?}", first.notices);
            assert_eq!(r.poll(), PadFrame::default());
        }
        for _ in 0..3 {
            r.poll();
        }
    }
}
