//! Writing files so that nothing is half written, nothing is written through a link, and an
//! output directory holds one whole set of files.
//!
//! - [`write_atomic`] (and [`write_atomic_parts`]): one file from bytes, the writer of every
//!   small output (JSON, CSV, SVG, dumps, decks, bed files).
//! - [`write_with`]: one file written by a library that opens it by name itself (libhdf5,
//!   plotters' PNG encoder).
//! - [`create_file`]: a file streamed while it grows (an engine's screen log); not atomic.
//! - [`OutputSet`]: all files of a run, swapped into the output directory in one step.
//!
//! Rules every writer here keeps:
//! - **Never through a link.** A temporary file is created exclusively
//!   (`O_CREAT | O_EXCL | O_NOFOLLOW`) under a fresh name `.NAME.espm-tmp-PID-N` beside its
//!   target, so a symlink planted at that name is refused, never followed. A library that opens
//!   files by name writes into a fresh private directory (created exclusively) instead.
//! - **Only regular files are replaced.** A target that is a symlink, a directory, a device
//!   node, a FIFO or a socket is an error naming the path ([`FsError::NotRegular`]); nothing
//!   is written.
//! - **Every error is checked.** Each write, the `fsync` of the file before it is renamed over
//!   the target, the rename, and the `fsync` of the directory after. On an error the temporary
//!   file is removed and an earlier file of the target's name is left as it was.
//!
//! A `kill -9` between creating a temporary file and its rename leaves a hidden
//! `.NAME.espm-tmp-PID-N` beside the target. No reader picks it up (it is hidden and named
//! apart) and no later writer trips on it (names are fresh); inside an [`OutputSet`] it goes
//! with the staging directory, which the next run removes.

use std::ffi::{OsStr, OsString};
use std::fs::{File, OpenOptions};
use std::io::{self, Write};
use std::os::unix::ffi::OsStrExt;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

mod set;
pub use set::{MANIFEST, Manifest, ManifestEntry, OutputSet, StagedWriter, verify_set};

/// What went wrong writing a file, and where.
#[derive(Debug, thiserror::Error)]
pub enum FsError {
    #[error("{path}: {op}: {source}")]
    Io {
        path: PathBuf,
        /// What was being done, e.g. "writing", "syncing".
        op: &'static str,
        source: io::Error,
    },
    #[error("{path}: is {kind}, not a regular file: refusing to replace it (move it away first)")]
    NotRegular { path: PathBuf, kind: &'static str },
    #[error("{path}: {message}")]
    Refused { path: PathBuf, message: String },
}

/// The [`FsError::Io`] of doing `op` on `path`.
pub(crate) fn io_err(path: &Path, op: &'static str) -> impl FnOnce(io::Error) -> FsError {
    let path = path.to_path_buf();
    move |source| FsError::Io { path, op, source }
}

/// Writes `bytes` to `path` atomically: a fresh temporary file beside it (created exclusively,
/// never through a link), `fsync`, rename over `path`, `fsync` of the directory. The
/// directory is created when missing. A `path` that exists and is not a regular file is
/// refused.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FsError> {
    write_atomic_parts(path, &[bytes])
}

/// [`write_atomic`] of the concatenated `parts` (no copy into one buffer).
pub fn write_atomic_parts(path: &Path, parts: &[&[u8]]) -> Result<(), FsError> {
    let (dir, name) = split(path)?;
    std::fs::create_dir_all(dir).map_err(io_err(dir, "creating the directory"))?;
    check_target(path)?;
    let (tmp, file) = create_temp(dir, name)?;
    let result = fill(file, parts, &tmp).and_then(|()| publish(&tmp, path, dir));
    if result.is_err() {
        // The first error is the one to report; the temporary file may already be gone.
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes `path` atomically through `write`, which is handed a fresh path in a private
/// directory beside `path` (created exclusively, so nothing can be planted at that path) and
/// creates the file there by name, e.g. with libhdf5. Then as [`write_atomic`]: `fsync`,
/// rename, `fsync` of the directory; the private directory is removed in every case.
pub fn write_with<E: From<FsError>>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let (dir, name) = split(path)?;
    std::fs::create_dir_all(dir).map_err(io_err(dir, "creating the directory"))?;
    check_target(path)?;
    let private = create_temp_dir(dir, name)?;
    let tmp = private.join(name);
    let result = write(&tmp).and_then(|()| {
        sync_file(&tmp)?;
        publish(&tmp, path, dir)?;
        Ok(())
    });
    // Empty after a publish; holds the partial file after a failure.
    let _ = std::fs::remove_dir_all(&private);
    result
}

/// Creates (or truncates) `path` for writing as it grows, e.g. a log. Never through a link:
/// a symlink, device node, directory or FIFO at `path` is refused.
pub fn create_file(path: &Path) -> Result<File, FsError> {
    let (dir, _) = split(path)?;
    std::fs::create_dir_all(dir).map_err(io_err(dir, "creating the directory"))?;
    check_target(path)?;
    // O_NONBLOCK: a FIFO swapped in after the check must not block the open; it has no
    // effect on a regular file.
    let file = OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC | libc::O_NONBLOCK)
        .open(path)
        .map_err(io_err(path, "creating"))?;
    let meta = file.metadata().map_err(io_err(path, "inspecting"))?;
    if !meta.is_file() {
        return Err(FsError::NotRegular {
            path: path.to_path_buf(),
            kind: kind_of(&meta.file_type()),
        });
    }
    Ok(file)
}

/// Whether a regular file is at `path` (`Ok(false)`: nothing is there); anything else there
/// is an error naming it.
pub fn check_target(path: &Path) -> Result<bool, FsError> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_file() => Ok(true),
        Ok(m) => Err(FsError::NotRegular {
            path: path.to_path_buf(),
            kind: kind_of(&m.file_type()),
        }),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(io_err(path, "inspecting")(e)),
    }
}

/// Whether a path climbs out of the directory it is read from (holds a `..` component).
pub fn climbs_out(path: &Path) -> bool {
    path.components().any(|c| c == Component::ParentDir)
}

/// `fsync` of a directory, so that a rename in it survives a crash.
pub(crate) fn sync_dir(dir: &Path) -> Result<(), FsError> {
    File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(io_err(dir, "syncing the directory"))
}

/// `fsync` of the regular file at `path` (opened without following a link).
pub(crate) fn sync_file(path: &Path) -> Result<(), FsError> {
    let file = open_no_follow(path)?;
    file.sync_all().map_err(io_err(path, "syncing"))
}

/// Opens `path` for reading; a symlink or anything but a regular file is refused.
pub(crate) fn open_no_follow(path: &Path) -> Result<File, FsError> {
    let file = OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC | libc::O_NONBLOCK)
        .open(path)
        .map_err(|e| match e.raw_os_error() {
            Some(libc::ELOOP) => FsError::NotRegular {
                path: path.to_path_buf(),
                kind: "a symbolic link",
            },
            _ => io_err(path, "opening")(e),
        })?;
    let meta = file.metadata().map_err(io_err(path, "inspecting"))?;
    if meta.is_file() {
        Ok(file)
    } else {
        Err(FsError::NotRegular {
            path: path.to_path_buf(),
            kind: kind_of(&meta.file_type()),
        })
    }
}

/// What a file type is, in words.
pub(crate) fn kind_of(t: &std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if t.is_symlink() {
        "a symbolic link"
    } else if t.is_dir() {
        "a directory"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_socket() {
        "a socket"
    } else {
        "a special file"
    }
}

/// The directory and file name of `path` ("." when it has no directory part).
fn split(path: &Path) -> Result<(&Path, &OsStr), FsError> {
    let name = path.file_name().ok_or_else(|| FsError::Refused {
        path: path.to_path_buf(),
        message: "names no file".to_string(),
    })?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    Ok((dir, name))
}

/// Writes every part, then `fsync`: a full disk shows at one of the two.
fn fill(mut file: File, parts: &[&[u8]], tmp: &Path) -> Result<(), FsError> {
    for p in parts {
        file.write_all(p).map_err(io_err(tmp, "writing"))?;
    }
    file.sync_all().map_err(io_err(tmp, "syncing"))
}

/// Renames the synced `tmp` over `path` (still a regular file or nothing) and syncs `dir`.
fn publish(tmp: &Path, path: &Path, dir: &Path) -> Result<(), FsError> {
    check_target(path)?;
    std::fs::rename(tmp, path).map_err(io_err(path, "renaming the new file into place"))?;
    sync_dir(dir)
}

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A fresh hidden name beside `name`: `.NAME.espm-tmp-PID-N`.
fn temp_name(name: &OsStr) -> OsString {
    let mut s = OsString::from(".");
    s.push(name);
    s.push(format!(
        ".espm-tmp-{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    s
}

/// How many fresh names are tried before giving up (a name is taken only by a file of an
/// earlier process of the same id).
const TRIES: usize = 64;

/// Creates a fresh temporary file in `dir` exclusively, never through a link.
fn create_temp(dir: &Path, name: &OsStr) -> Result<(PathBuf, File), FsError> {
    let mut last = None;
    for _ in 0..TRIES {
        let tmp = dir.join(temp_name(name));
        let opened = OpenOptions::new()
            .write(true)
            .create_new(true)
            .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
            .open(&tmp);
        match opened {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last = Some((tmp, e)),
            Err(e) => return Err(io_err(&tmp, "creating a temporary file")(e)),
        }
    }
    let (tmp, e) = last.expect("TRIES > 0");
    Err(io_err(&tmp, "creating a temporary file")(e))
}

/// Creates a fresh private directory in `dir` exclusively (mode 0700).
fn create_temp_dir(dir: &Path, name: &OsStr) -> Result<PathBuf, FsError> {
    use std::os::unix::fs::DirBuilderExt;
    let mut last = None;
    for _ in 0..TRIES {
        let tmp = dir.join(temp_name(name));
        match std::fs::DirBuilder::new().mode(0o700).create(&tmp) {
            Ok(()) => return Ok(tmp),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last = Some((tmp, e)),
            Err(e) => return Err(io_err(&tmp, "creating a temporary directory")(e)),
        }
    }
    let (tmp, e) = last.expect("TRIES > 0");
    Err(io_err(&tmp, "creating a temporary directory")(e))
}

/// Whether a directory entry's name starts with `prefix`.
fn starts_with(name: &OsStr, prefix: &OsStr) -> bool {
    name.as_bytes().starts_with(prefix.as_bytes())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::os::unix::fs::symlink;

    /// The names in `dir`, sorted.
    pub(crate) fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn writes_replaces_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("sub/a.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic_parts(&p, &[b"tw", b"o"]).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(entries(&dir.path().join("sub")), ["a.txt"]);
    }

    #[test]
    fn a_symlink_at_the_target_is_refused_and_not_followed() {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim");
        std::fs::write(&victim, b"keep").unwrap();
        let p = dir.path().join("a.txt");
        symlink(&victim, &p).unwrap();
        let e = write_atomic(&p, b"x").unwrap_err();
        assert!(e.to_string().contains("a symbolic link"), "{e}");
        assert!(e.to_string().contains("a.txt"), "{e}");
        let e = create_file(&p).unwrap_err();
        assert!(matches!(e, FsError::NotRegular { .. }), "{e}");
        let e = write_with(&p, |t: &Path| {
            std::fs::write(t, b"x").map_err(io_err(t, "w"))
        });
        assert!(e.is_err());
        assert_eq!(std::fs::read(&victim).unwrap(), b"keep");
        assert!(
            std::fs::symlink_metadata(&p)
                .unwrap()
                .file_type()
                .is_symlink()
        );
    }

    #[test]
    fn a_directory_or_fifo_at_the_target_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().join("d");
        std::fs::create_dir(&d).unwrap();
        let e = write_atomic(&d, b"x").unwrap_err();
        assert!(e.to_string().contains("is a directory"), "{e}");
        let fifo = dir.path().join("f");
        let c = std::ffi::CString::new(fifo.as_os_str().as_bytes()).unwrap();
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = write_atomic(&fifo, b"x").unwrap_err();
        assert!(e.to_string().contains("a FIFO"), "{e}");
        assert!(create_file(&fifo).is_err());
        assert_eq!(entries(dir.path()), ["d", "f"]);
    }

    #[test]
    fn a_failed_library_write_leaves_the_earlier_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f.h5");
        write_atomic(&p, b"old").unwrap();
        let e = write_with(&p, |t: &Path| {
            std::fs::write(t, b"half").unwrap();
            Err(FsError::Refused {
                path: t.to_path_buf(),
                message: "injected".into(),
            })
        });
        assert!(e.is_err());
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(entries(dir.path()), ["f.h5"]);
        write_with(&p, |t: &Path| {
            std::fs::write(t, b"new").map_err(io_err(t, "w"))
        })
        .unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
        assert_eq!(entries(dir.path()), ["f.h5"]);
    }

    #[test]
    fn a_planted_temporary_name_is_skipped_not_followed() {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim");
        std::fs::write(&victim, b"keep").unwrap();
        // Plant links at the next names this process will use.
        let next = COUNTER.load(Ordering::Relaxed);
        for k in next..next + 8 {
            let name = format!(".a.txt.espm-tmp-{}-{k}", std::process::id());
            symlink(&victim, dir.path().join(name)).unwrap();
        }
        write_atomic(&dir.path().join("a.txt"), b"new").unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"keep");
        assert_eq!(std::fs::read(dir.path().join("a.txt")).unwrap(), b"new");
    }

    #[test]
    fn climbing_paths_are_told_apart() {
        assert!(climbs_out(Path::new("../../X")));
        assert!(climbs_out(Path::new("beds/../../X")));
        assert!(!climbs_out(Path::new("beds/x")));
        assert!(!climbs_out(Path::new("/var/cache/beds")));
    }
}
