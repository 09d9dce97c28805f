//! Atomic file writes: the one way keyhole puts a file in front of a user.
//!
//! The bytes go to a fresh temporary file with a short random name in the
//! target's own directory (so a rename never crosses file systems and a
//! legal long target name still leaves room for it), which is flushed to
//! disk and then committed: with `overwrite` renamed over the target, without
//! it hard-linked to the target name, which fails when anything is there (a
//! dangling symlink included), so there is no check-then-rename race. The
//! directory is then flushed too. Readers never see half a file, a failure
//! never leaves the temporary file behind, and an existing file is replaced
//! only when the caller asks.

use rand::Rng as _;
use std::fs::{self, File, OpenOptions};
use std::io::{self, Write as _};
use std::path::{Path, PathBuf};

/// Failure of an atomic write: the target exists and `overwrite` was not
/// given, or the file system refused (the caller names the file).
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("the file exists")]
    Exists,
    #[error("{0}")]
    Io(io::Error),
}

impl WriteError {
    /// The one-line message for a failed write of `path`, naming the file
    /// and, for an existing one, the flag that allows replacing it.
    pub fn message(&self, path: &Path) -> String {
        match self {
            WriteError::Exists => format!("{} exists; pass --force to overwrite it", path.display()),
            WriteError::Io(e) => format!("{}: cannot write: {e}", path.display()),
        }
    }
}

/// Writes `bytes` to `path` atomically, refusing to replace an existing file
/// (or symlink) unless `overwrite`.
pub fn write_new_file(path: &Path, bytes: &[u8], overwrite: bool) -> Result<(), WriteError> {
    refuse_existing(path, overwrite)?;
    let (pending, mut file) = PendingFile::create(path, ".tmp").map_err(WriteError::Io)?;
    file.write_all(bytes).map_err(WriteError::Io)?;
    drop(file);
    pending.commit(overwrite)
}

/// An early, cheap refusal before any work is done (the commit refuses again
/// without a race). `symlink_metadata` also sees a dangling symlink.
pub(crate) fn refuse_existing(path: &Path, overwrite: bool) -> Result<(), WriteError> {
    if !overwrite && fs::symlink_metadata(path).is_ok() {
        return Err(WriteError::Exists);
    }
    Ok(())
}

/// Length of the random part of a temporary name (62^10 names).
const RANDOM_CHARS: usize = 10;

/// A temporary file beside its target, removed on drop unless committed.
pub(crate) struct PendingFile {
    temp: PathBuf,
    target: PathBuf,
    /// The temporary name is gone (renamed or unlinked after the link), so
    /// drop must not remove a namesake another writer may have created since.
    renamed: bool,
}

impl PendingFile {
    /// Creates a fresh temporary file `.keyhole-<random><suffix>` in the
    /// directory of `target` (`suffix` keeps an extension a writer needs,
    /// e.g. `.png`); never opens a file that already exists.
    pub(crate) fn create(target: &Path, suffix: &str) -> io::Result<(PendingFile, File)> {
        let dir = target.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        let mut rng = rand::rng();
        loop {
            let random: String =
                (&mut rng).sample_iter(rand::distr::Alphanumeric).take(RANDOM_CHARS).map(char::from).collect();
            let temp = dir.join(format!(".keyhole-{random}{suffix}"));
            match OpenOptions::new().write(true).create_new(true).open(&temp) {
                Ok(file) => return Ok((PendingFile { temp, target: target.to_path_buf(), renamed: false }, file)),
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(e),
            }
        }
    }

    /// The temporary file's path, for writers that need a path (plotters).
    pub(crate) fn path(&self) -> &Path {
        &self.temp
    }

    /// Flushes the temporary file, moves it to the target name (refusing an
    /// existing target unless `overwrite`) and flushes the directory.
    pub(crate) fn commit(mut self, overwrite: bool) -> Result<(), WriteError> {
        OpenOptions::new().write(true).open(&self.temp).and_then(|f| f.sync_all()).map_err(WriteError::Io)?;
        if overwrite {
            self.rename()?;
        } else {
            match fs::hard_link(&self.temp, &self.target) {
                Ok(()) => {
                    // The target holds the data now; drop the temporary name
                    // before the directory is flushed (best effort: a stray
                    // second name of the written file is only untidy).
                    let _ = fs::remove_file(&self.temp);
                    self.renamed = true;
                }
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => return Err(WriteError::Exists),
                // A file system without hard links: the best it allows.
                Err(e) if matches!(e.kind(), io::ErrorKind::Unsupported | io::ErrorKind::PermissionDenied) => {
                    refuse_existing(&self.target, false)?;
                    self.rename()?;
                }
                Err(e) => return Err(WriteError::Io(e)),
            }
        }
        sync_dir(&self.target).map_err(WriteError::Io)
    }

    fn rename(&mut self) -> Result<(), WriteError> {
        fs::rename(&self.temp, &self.target).map_err(WriteError::Io)?;
        self.renamed = true;
        Ok(())
    }
}

impl Drop for PendingFile {
    fn drop(&mut self) {
        // After a failure a stray file is only untidy, so this is best effort.
        if !self.renamed {
            let _ = fs::remove_file(&self.temp);
        }
    }
}

/// Flushes the directory entry of `path` (unix; elsewhere a rename is as
/// durable as the platform makes it).
fn sync_dir(path: &Path) -> io::Result<()> {
    #[cfg(unix)]
    {
        let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
        File::open(dir)?.sync_all()
    }
    #[cfg(not(unix))]
    {
        let _ = path;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names_in(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> =
            fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        names
    }

    #[test]
    fn never_clobbers_without_overwrite() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        write_new_file(&path, b"first", false).unwrap();
        assert!(matches!(write_new_file(&path, b"second", false), Err(WriteError::Exists)));
        assert_eq!(fs::read(&path).unwrap(), b"first");
        write_new_file(&path, b"third", true).unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"third");
        assert_eq!(names_in(dir.path()), ["a.txt"]);
    }

    #[test]
    fn commit_refuses_a_target_that_appeared_meanwhile() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        let (pending, mut file) = PendingFile::create(&path, ".tmp").unwrap();
        file.write_all(b"mine").unwrap();
        drop(file);
        fs::write(&path, b"theirs").unwrap();
        assert!(matches!(pending.commit(false), Err(WriteError::Exists)));
        assert_eq!(fs::read(&path).unwrap(), b"theirs");
        assert_eq!(names_in(dir.path()), ["a.txt"]);
    }

    #[cfg(unix)]
    #[test]
    fn dangling_symlink_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("link.txt");
        std::os::unix::fs::symlink(dir.path().join("nowhere"), &path).unwrap();
        assert!(matches!(write_new_file(&path, b"x", false), Err(WriteError::Exists)));
        let (pending, _) = PendingFile::create(&path, ".tmp").unwrap();
        assert!(matches!(pending.commit(false), Err(WriteError::Exists)));
        assert!(fs::symlink_metadata(&path).unwrap().file_type().is_symlink());
        assert!(!dir.path().join("nowhere").exists());
        assert_eq!(names_in(dir.path()), ["link.txt"]);
    }

    #[test]
    fn concurrent_writers_in_one_directory_do_not_collide() {
        let dir = tempfile::tempdir().unwrap();
        std::thread::scope(|s| {
            for k in 0..8 {
                let path = dir.path().join(format!("f{k}.png"));
                s.spawn(move || {
                    for round in 0..20 {
                        let (pending, mut file) = PendingFile::create(&path, ".png").unwrap();
                        file.write_all(format!("{k}:{round}").as_bytes()).unwrap();
                        drop(file);
                        pending.commit(true).unwrap();
                    }
                });
            }
        });
        for k in 0..8 {
            assert_eq!(fs::read_to_string(dir.path().join(format!("f{k}.png"))).unwrap(), format!("{k}:19"));
        }
        assert_eq!(names_in(dir.path()).len(), 8);
    }

    #[test]
    fn temp_file_is_removed_on_failure() {
        let dir = tempfile::tempdir().unwrap();
        // The target is a directory: the rename fails after the temp file was written.
        let path = dir.path().join("sub");
        fs::create_dir(&path).unwrap();
        fs::write(path.join("inside"), b"x").unwrap();
        assert!(matches!(write_new_file(&path, b"data", true), Err(WriteError::Io(_))));
        assert_eq!(names_in(dir.path()), ["sub"]);
        // A pending file dropped uncommitted leaves nothing either.
        let (pending, _) = PendingFile::create(&dir.path().join("b.txt"), ".tmp").unwrap();
        assert!(pending.path().exists());
        drop(pending);
        assert_eq!(names_in(dir.path()), ["sub"]);
        // A missing directory fails before any file exists.
        let e = write_new_file(&dir.path().join("missing/c.txt"), b"x", false).unwrap_err();
        assert!(matches!(e, WriteError::Io(ref io) if io.kind() == io::ErrorKind::NotFound), "{e}");
    }

    #[test]
    fn a_240_character_name_works() {
        let dir = tempfile::tempdir().unwrap();
        let name = format!("{}.toml", "n".repeat(235));
        assert_eq!(name.len(), 240);
        let path = dir.path().join(&name);
        write_new_file(&path, b"long", false).unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"long");
        assert_eq!(names_in(dir.path()), [name]);
    }
}
