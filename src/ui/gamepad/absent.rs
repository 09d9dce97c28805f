//! The reader of a build without the `gamepad` feature: no backend, one
//! notice saying how to get one, and no pad ever.

use super::{PadFrame, PadNotice};

/// Why there is no gamepad in this build, shown once in the window's log.
pub const NOT_BUILT: &str = "this build has no gamepad backend: rebuild with `cargo run --release --features gamepad` \
                             (Linux: needs the `libudev-dev` and `pkg-config` packages to build)";

/// A reader with no backend: its first poll says why, later polls are empty.
pub struct GamepadReader {
    pending: Vec<PadNotice>,
}

impl GamepadReader {
    /// The reader; it never fails.
    pub fn new() -> Self {
        Self { pending: vec![PadNotice::Unavailable(NOT_BUILT.into())] }
    }

    /// Always false: no pad can be read in this build.
    pub fn is_available(&self) -> bool {
        false
    }

    /// No pad; the first call carries the one notice.
    pub fn poll(&mut self) -> PadFrame {
        PadFrame { pad: None, notices: std::mem::take(&mut self.pending) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn says_how_to_get_a_gamepad_once() {
        assert!(NOT_BUILT.contains("--features gamepad") && NOT_BUILT.contains("libudev-dev"));
        let mut r = GamepadReader::new();
        assert_eq!(r.poll(), PadFrame { pad: None, notices: vec![PadNotice::Unavailable(NOT_BUILT.into())] });
        assert_eq!(r.poll(), PadFrame::default(), "said once");
    }
}
