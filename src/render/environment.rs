//! What the machine must offer at run time before a window or a GPU is
//! touched: a display for the window, and a private runtime directory for
//! the graphics drivers.
//!
//! Nothing here is needed at build time (winit, wgpu, X11, Wayland, EGL and
//! Vulkan are all loaded at run time); this room turns their absence into
//! one clear line instead of a driver's warning or a panic deep in winit.

use std::path::{Path, PathBuf};

/// The message for a machine with no display to open a window on.
pub const NO_DISPLAY: &str = "no display: set DISPLAY or WAYLAND_DISPLAY, or use `keyhole render` for an image";

/// Whether a display server is named in the environment (Linux and the
/// BSDs; other platforms always have one).
pub fn display_available() -> bool {
    if cfg!(any(target_os = "windows", target_os = "macos", target_os = "ios", target_os = "android")) {
        return true;
    }
    let set = |name: &str| std::env::var_os(name).is_some_and(|v| !v.is_empty());
    set("DISPLAY") || set("WAYLAND_DISPLAY") || set("WAYLAND_SOCKET")
}

/// Checks for a display; the error is [`NO_DISPLAY`].
pub fn require_display() -> Result<(), &'static str> {
    if display_available() {
        Ok(())
    } else {
        Err(NO_DISPLAY)
    }
}

/// Makes sure `XDG_RUNTIME_DIR` names a directory only this user can use.
///
/// Mesa's drivers (lavapipe and llvmpipe included) and the Wayland client
/// print "XDG_RUNTIME_DIR is invalid or not set" on every start when it is
/// missing, as it is under `su`, in containers and on CI. A desktop session
/// sets it; when it is unset or unusable this points it at
/// `$TMPDIR/keyhole-runtime-<uid>` (created 0700), which silences the
/// warning and changes nothing else (no Wayland compositor can live in a
/// directory that did not exist). Returns the directory it set, if any.
///
/// Call it at the start of the process, before any thread is spawned
/// (it sets an environment variable).
pub fn prepare_runtime_dir() -> Option<PathBuf> {
    if std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| usable_runtime_dir(Path::new(&d))) {
        return None;
    }
    if !cfg!(unix) {
        return None;
    }
    let dir = std::env::temp_dir().join(format!("keyhole-runtime-{}", user_id()?));
    private_dir(&dir).ok()?;
    std::env::set_var("XDG_RUNTIME_DIR", &dir);
    Some(dir)
}

/// A runtime directory the drivers accept: a directory of this user's, mode 0700.
#[cfg(unix)]
fn usable_runtime_dir(dir: &Path) -> bool {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    match (std::fs::symlink_metadata(dir), user_id()) {
        (Ok(m), Some(uid)) => m.is_dir() && m.uid() == uid && m.permissions().mode() & 0o777 == 0o700,
        _ => false,
    }
}

#[cfg(not(unix))]
fn usable_runtime_dir(dir: &Path) -> bool {
    dir.is_dir()
}

/// This process's user id (from `/proc/self`, Linux; `None` elsewhere).
#[cfg(unix)]
fn user_id() -> Option<u32> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata("/proc/self").ok().map(|m| m.uid())
}

#[cfg(not(unix))]
fn user_id() -> Option<u32> {
    None
}

/// Creates `dir` (if missing) as this user's, mode 0700; refuses a path that
/// exists as anything else (a symlink or another user's directory).
#[cfg(unix)]
fn private_dir(dir: &Path) -> std::io::Result<()> {
    use std::os::unix::fs::{DirBuilderExt, PermissionsExt};
    match std::fs::DirBuilder::new().mode(0o700).create(dir) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => return Err(e),
    }
    if !usable_runtime_dir(dir) {
        // Ours but with a wider mode (e.g. a umask applied): narrow it; anything
        // else (not a directory, not ours) is left alone.
        let m = std::fs::symlink_metadata(dir)?;
        if m.is_dir() && !m.file_type().is_symlink() {
            std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o700))?;
        }
        if !usable_runtime_dir(dir) {
            return Err(std::io::Error::other("not a private directory of this user"));
        }
    }
    Ok(())
}

#[cfg(not(unix))]
fn private_dir(dir: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    #[test]
    fn a_runtime_dir_is_private_and_ours() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("rt");
        private_dir(&dir).unwrap();
        assert!(usable_runtime_dir(&dir));
        // A widened mode is narrowed again.
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
        assert!(!usable_runtime_dir(&dir));
        private_dir(&dir).unwrap();
        assert!(usable_runtime_dir(&dir));
        // A file, or a symlink to our directory, is not a runtime dir.
        let file = tmp.path().join("f");
        std::fs::write(&file, b"x").unwrap();
        assert!(!usable_runtime_dir(&file) && private_dir(&file).is_err());
        let link = tmp.path().join("l");
        std::os::unix::fs::symlink(&dir, &link).unwrap();
        assert!(!usable_runtime_dir(&link) && private_dir(&link).is_err());
        assert!(!usable_runtime_dir(&tmp.path().join("missing")));
    }

    #[test]
    fn no_display_says_what_to_do() {
        assert!(NO_DISPLAY.contains("DISPLAY") && NO_DISPLAY.contains("WAYLAND_DISPLAY"));
        assert!(NO_DISPLAY.contains("keyhole render"));
    }
}
