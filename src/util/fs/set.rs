//! [`OutputSet`]: a run writes all its files into `OUT`, or leaves the previous set untouched.
//!
//! The files stay where users find them (`OUT/forces.json`, `OUT/fields.h5`,
//! `OUT/plots/...`). How:
//! 1. [`OutputSet::begin`] creates a private staging directory beside `OUT`,
//!    `.OUT.espm-stage-PID-N` (created exclusively, `flock`ed by its owner for its whole life).
//! 2. The run writes its files into it: [`OutputSet::write`] for bytes,
//!    [`OutputSet::write_stream`] for a writer that makes them in order (a [`StagedWriter`],
//!    e.g. [`crate::output::vti::write_vti_to`]), [`OutputSet::path`] for a writer that takes
//!    a path (e.g. [`crate::output::h5::write_h5`]), then [`OutputSet::seal`] of that path
//!    once the writer is done.
//! 3. Each file is synced (`fsync`) by a thread of its own as soon as it is complete, so the
//!    disk's work overlaps the rest of the run instead of waiting for the commit, and is
//!    hashed (SHA-256): a file written from bytes from those bytes while that sync runs, a
//!    streamed one as it is written, a sealed file read back while it syncs. A file written
//!    from bytes or streamed is handed to the disk a MiB at a time as it is written
//!    (`sync_file_range`), before its `fsync`.
//! 4. [`OutputSet::commit`] hashes and syncs any file of the stage that nobody sealed (e.g.
//!    plots written into [`OutputSet::dir`]), writes and syncs `manifest.json` (every file's
//!    name, size and SHA-256) and syncs every directory of the stage while the sealed files'
//!    syncs run on, waits for those, then swaps the stage and `OUT` in one atomic step
//!    (`renameat2(RENAME_EXCHANGE)`; where the file system lacks it, two renames whose gap
//!    the next run repairs), syncs the parent directory and removes the old set. Dropping an
//!    uncommitted set removes its stage.
//!
//! A file in `OUT` that the old set does not own (one not in its manifest, e.g. a user's notes)
//! is carried into the new set by a hard link before the swap, so it is never lost, even by a
//! crash; so are the user's subdirectories and symlinks (as links, never followed). A special
//! file there (a FIFO, a device) is refused. Temporary files of earlier writers
//! (`*.partial`, `.*.espm-tmp-*`) are not carried. When `OUT` has no manifest (a set written
//! before manifests), every file the new set does not replace is carried.
//!
//! Concurrency: the swap and the clean-up run under an exclusive `flock` on `.OUT.espm-lock`
//! beside `OUT` (a lock file that stays). Two runs into one `OUT` both finish; each swap is
//! whole, so `OUT` holds one whole set at every instant and the last commit wins.
//!
//! Crashes: after `kill -9` at any point `OUT` holds the old or the new set, whole. The dead
//! run's stage (its `flock` is gone with the process) is removed by the next
//! [`OutputSet::begin`] beside the same `OUT`; live stages of other runs are left alone.
//!
//! SHA-256 (the `sha2` crate, RustCrypto) rather than a CRC: `sha256sum` on any machine checks
//! the manifest by hand, and a collision cannot hide a mixed set. [`verify_set`] checks it.
//!
//! ```
//! use espm::util::fs::{OutputSet, verify_set};
//! # let tmp = tempfile::tempdir().unwrap();
//! # let out = tmp.path().join("OUT");
//! let set = OutputSet::begin(&out)?;
//! set.write("forces.json", b"{}\n")?;
//! set.write("plots/F.svg", b"<svg/>")?;
//! let p = set.path("velocity.csv")?; // e.g. for write_h5(&fields, &set.path("fields.h5")?)
//! std::fs::write(&p, "X,Y,vx,vy\n").unwrap();
//! set.seal(&p)?; // optional: hashed and synced now, in the background
//! let manifest = set.commit()?;
//! assert_eq!(manifest.files.len(), 3);
//! assert_eq!(verify_set(&out)?, manifest);
//! # Ok::<(), espm::util::fs::FsError>(())
//! ```
//!
//! How a pipeline run writes `OUT` (`espm-post DUMPDIR -o OUT`): every writer into the set,
//! then one commit; an error returns early, and the dropped set leaves `OUT` as it was.
//! ```
//! # use espm::output::{FieldSet, h5::write_h5, profile::write_profile, vti::write_vti};
//! # use espm::util::fs::OutputSet;
//! # use std::path::{Path, PathBuf};
//! fn write_outputs(fields: &FieldSet, forces: &str, out: &Path) -> anyhow::Result<Vec<PathBuf>> {
//!     let set = OutputSet::begin(out)?;
//!     let h5 = set.path("fields.h5")?;
//!     write_h5(fields, &h5)?;
//!     set.seal(&h5)?;
//!     write_vti(fields, &set.path("fields.vti")?)?;
//!     let profile = write_profile(fields, 9.0, set.dir())?;
//!     set.write("forces.json", forces.as_bytes())?;
//!     let written = vec![set.final_path(&profile), out.join("forces.json")];
//!     set.commit()?;
//!     Ok(written)
//! }
//! ```

use super::{
    FsError, climbs_out, io_err, kind_of, open_no_follow, starts_with, sync_dir, sync_file,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::{HashMap, HashSet};
use std::ffi::{OsStr, OsString};
use std::fs::{File, OpenOptions};
use std::io::{self, Read, Write};
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::thread::JoinHandle;

/// The manifest's name in `OUT`.
pub const MANIFEST: &str = "manifest.json";
/// The manifest's `format`.
const FORMAT: &str = "espm output set 1";

/// What a committed set holds.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    /// Every file of the set but the manifest, by name, in name order.
    pub files: Vec<ManifestEntry>,
}

/// One file of a set.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ManifestEntry {
    /// Relative to `OUT`, `/`-separated.
    pub name: String,
    /// Bytes.
    pub size: u64,
    /// SHA-256 of the contents, lower-case hex (as `sha256sum` prints it).
    pub sha256: String,
}

/// A set of output files being written; see the module documentation.
#[derive(Debug)]
pub struct OutputSet {
    out: PathBuf,
    stage: PathBuf,
    /// The `flock` that tells other runs this stage is alive.
    stage_lock: Option<File>,
    committed: bool,
    /// The files hashed so far, each synced by a thread of its own.
    sealed: Mutex<Vec<Sealed>>,
}

/// A file of the stage, hashed, and the thread that syncs it (`None`: synced already).
#[derive(Debug)]
struct Sealed {
    entry: ManifestEntry,
    thread: Option<SyncThread>,
}

/// A thread that `fsync`s one file.
type SyncThread = JoinHandle<Result<(), FsError>>;

/// Syncs `file` (at `path`) on a thread of its own, not on rayon's: it waits for the disk.
/// When no thread can be started it is synced here (`None`).
fn spawn_sync(file: File, path: &Path) -> Result<Option<SyncThread>, FsError> {
    let synced = path.to_path_buf();
    let thread = std::thread::Builder::new()
        .name("espm-sync".into())
        .spawn(move || file.sync_all().map_err(io_err(&synced, "syncing")));
    match thread {
        Ok(t) => Ok(Some(t)),
        // No thread to be had: synced here, through a descriptor of its own.
        Err(_) => sync_file(path).map(|()| None),
    }
}

/// Bytes [`OutputSet::write_parts`] writes at a time, each then handed to the disk at once
/// ([`start_writeback`]).
const WRITEBACK_STEP: usize = 1 << 20;

/// Starts writing `len` bytes of `file` from `offset` to the disk without waiting for them
/// (`sync_file_range(SYNC_FILE_RANGE_WRITE)`), so that the disk works while the rest of the
/// file is written and the `fsync` after finds less to do. Only a hint: that `fsync` reports
/// any error.
fn start_writeback(file: &File, offset: usize, len: usize) {
    #[cfg(target_os = "linux")]
    {
        use std::os::fd::AsRawFd;
        // SAFETY: a call on an open descriptor; it reads or writes no memory of ours.
        unsafe {
            libc::sync_file_range(
                file.as_raw_fd(),
                offset as libc::off64_t,
                len as libc::off64_t,
                libc::SYNC_FILE_RANGE_WRITE,
            );
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (file, offset, len);
}

/// Creates the staged file `path` exclusively, never through a link (the stage is private,
/// so it needs no temporary name).
fn create_staged(path: &Path) -> Result<File, FsError> {
    OpenOptions::new()
        .write(true)
        .create_new(true)
        .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
        .open(path)
        .map_err(io_err(path, "creating"))
}

/// A file of an output set being written in order by [`OutputSet::write_stream`]: what is
/// written goes to the file and to its SHA-256, and every MiB is handed to the disk
/// (`sync_file_range`) as soon as it is written.
pub struct StagedWriter {
    file: File,
    path: PathBuf,
    hasher: Sha256,
    size: usize,
    /// Bytes handed to the disk so far.
    pushed: usize,
}

impl StagedWriter {
    /// The file's path in the stage, for error messages.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Write for StagedWriter {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.file.write(buf)?;
        self.hasher.update(&buf[..n]);
        self.size += n;
        while self.size - self.pushed >= WRITEBACK_STEP {
            start_writeback(&self.file, self.pushed, WRITEBACK_STEP);
            self.pushed += WRITEBACK_STEP;
        }
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

/// Waits for the syncing threads; the first error of any.
fn join_syncs(
    threads: impl IntoIterator<Item = JoinHandle<Result<(), FsError>>>,
) -> Result<(), FsError> {
    let mut first_error = Ok(());
    for t in threads {
        let r = t
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        if first_error.is_ok() {
            first_error = r;
        }
    }
    first_error
}

/// The names beside `OUT`.
struct Beside {
    parent: PathBuf,
    name: OsString,
}

impl Beside {
    fn of(out: &Path) -> Result<Beside, FsError> {
        let name = out.file_name().ok_or_else(|| FsError::Refused {
            path: out.to_path_buf(),
            message: "cannot be an output directory: name a directory (e.g. `out`)".to_string(),
        })?;
        let parent = match out.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        Ok(Beside {
            parent,
            name: name.to_os_string(),
        })
    }

    /// `PARENT/.NAME<tag>`.
    fn path(&self, tag: &str) -> PathBuf {
        self.parent.join(self.hidden(tag))
    }

    fn hidden(&self, tag: &str) -> OsString {
        let mut s = OsString::from(".");
        s.push(&self.name);
        s.push(tag);
        s
    }

    /// Holds the lock of `OUT` until dropped.
    fn lock(&self) -> Result<File, FsError> {
        use std::os::unix::fs::OpenOptionsExt;
        let path = self.path(".espm-lock");
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
            .open(&path)
            .map_err(io_err(&path, "opening the lock file"))?;
        file.lock().map_err(io_err(&path, "locking"))?;
        Ok(file)
    }
}

impl OutputSet {
    /// Starts a set for `out` (created at [`commit`](Self::commit) when missing). Removes the
    /// stages of dead runs beside `out`. `out` must be missing or a directory (not a symlink).
    pub fn begin(out: &Path) -> Result<OutputSet, FsError> {
        let beside = Beside::of(out)?;
        std::fs::create_dir_all(&beside.parent)
            .map_err(io_err(&beside.parent, "creating the directory"))?;
        check_out(out)?;
        let _lock = beside.lock()?;
        repair(&beside, out)?;
        remove_dead_stages(&beside);
        let (stage, stage_lock) = create_stage(&beside)?;
        Ok(OutputSet {
            out: out.to_path_buf(),
            stage,
            stage_lock: Some(stage_lock),
            committed: false,
            sealed: Mutex::new(Vec::new()),
        })
    }

    /// The output directory the set will be swapped into.
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// The staging directory, for writers that take a directory (e.g.
    /// [`crate::output::profile::write_profile`]).
    pub fn dir(&self) -> &Path {
        &self.stage
    }

    /// Where the staged file `staged` (a path in [`dir`](Self::dir)) will be once the set is
    /// committed, for messages to the user; other paths are returned as they are.
    pub fn final_path(&self, staged: &Path) -> PathBuf {
        staged
            .strip_prefix(&self.stage)
            .map_or_else(|_| staged.to_path_buf(), |rel| self.out.join(rel))
    }

    /// Where the file `rel` (relative, `plots/F.png`) is written in the stage; its
    /// directories are created. `rel` may not climb out (`..`), be absolute, or be the
    /// manifest.
    pub fn path(&self, rel: impl AsRef<Path>) -> Result<PathBuf, FsError> {
        let rel = rel.as_ref();
        if rel.is_absolute() || climbs_out(rel) || rel.file_name().is_none() {
            return Err(FsError::Refused {
                path: rel.to_path_buf(),
                message: "is not a plain relative file name of the output set".to_string(),
            });
        }
        if rel == Path::new(MANIFEST) {
            return Err(FsError::Refused {
                path: rel.to_path_buf(),
                message: "is the set's own manifest".to_string(),
            });
        }
        let path = self.stage.join(rel);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(io_err(dir, "creating the directory"))?;
        }
        Ok(path)
    }

    /// Writes the file `rel` of the set (see [`path`](Self::path)); returns its path in the
    /// stage.
    pub fn write(&self, rel: impl AsRef<Path>, bytes: &[u8]) -> Result<PathBuf, FsError> {
        self.write_parts(rel, &[bytes])
    }

    /// [`write`](Self::write) of the concatenated `parts`. The file is created exclusively,
    /// never through a link; the stage is private, so it needs no temporary name. Once
    /// written it is synced in the background (see [`seal`](Self::seal)) and hashed from
    /// `parts` meanwhile, so that the hash overlaps the disk's work instead of delaying it.
    pub fn write_parts(&self, rel: impl AsRef<Path>, parts: &[&[u8]]) -> Result<PathBuf, FsError> {
        let rel = rel.as_ref();
        let path = self.path(rel)?;
        let mut file = create_staged(&path)?;
        let mut size = 0;
        for piece in parts.iter().flat_map(|p| p.chunks(WRITEBACK_STEP)) {
            file.write_all(piece).map_err(io_err(&path, "writing"))?;
            start_writeback(&file, size, piece.len());
            size += piece.len();
        }
        let thread = spawn_sync(file, &path)?;
        let mut hasher = Sha256::new();
        parts.iter().for_each(|p| hasher.update(p));
        let entry = ManifestEntry {
            name: rel_name(rel),
            size: parts.iter().map(|p| p.len() as u64).sum(),
            sha256: hex(&hasher.finalize()),
        };
        self.record(entry, thread);
        Ok(path)
    }

    /// Writes the file `rel` of the set (see [`path`](Self::path)) through `fill`, which
    /// writes its bytes in order into a [`StagedWriter`]: each write goes to the file and to
    /// the hash at once, and each MiB to the disk as soon as it is complete, so that the
    /// disk works while `fill` makes the rest (e.g. `fields.vti`, array by array). Then the
    /// file is synced in the background, as by [`write_parts`](Self::write_parts). Returns
    /// its path in the stage; on an error of `fill` the file stays in the stage, which the
    /// dropped set removes.
    pub fn write_stream<E: From<FsError>>(
        &self,
        rel: impl AsRef<Path>,
        fill: impl FnOnce(&mut StagedWriter) -> Result<(), E>,
    ) -> Result<PathBuf, E> {
        let rel = rel.as_ref();
        let path = self.path(rel)?;
        let file = create_staged(&path)?;
        let mut w = StagedWriter {
            file,
            path: path.clone(),
            hasher: Sha256::new(),
            size: 0,
            pushed: 0,
        };
        fill(&mut w)?;
        start_writeback(&w.file, w.pushed, w.size - w.pushed);
        let thread = spawn_sync(w.file, &path)?;
        let entry = ManifestEntry {
            name: rel_name(rel),
            size: w.size as u64,
            sha256: hex(&w.hasher.finalize()),
        };
        self.record(entry, thread);
        Ok(path)
    }

    /// Tells the set that the staged file `staged` (a path from [`path`](Self::path) or in
    /// [`dir`](Self::dir)) is complete: it is read back and hashed now, and synced in the
    /// background, so that [`commit`](Self::commit) finds it done. A file must not change
    /// once sealed (the commit refuses one whose size changed). Sealing is optional: the
    /// commit hashes and syncs every file nobody sealed.
    pub fn seal(&self, staged: &Path) -> Result<(), FsError> {
        let rel = staged
            .strip_prefix(&self.stage)
            .ok()
            .filter(|rel| !climbs_out(rel) && rel.file_name().is_some())
            .ok_or_else(|| FsError::Refused {
                path: staged.to_path_buf(),
                message: "is not a file of the output set's stage".to_string(),
            })?;
        let mut file = open_no_follow(staged)?;
        let for_sync = file.try_clone().map_err(io_err(staged, "opening"))?;
        // The disk writes the file while it is read back and hashed here.
        let thread = spawn_sync(for_sync, staged)?;
        let (size, sha256) = match hash(&mut file, staged) {
            Ok(hashed) => hashed,
            Err(e) => {
                let _ = join_syncs(thread);
                return Err(e);
            }
        };
        let entry = ManifestEntry {
            name: rel_name(rel),
            size,
            sha256,
        };
        self.record(entry, thread);
        Ok(())
    }

    /// Records a sealed file: its entry and the thread that syncs it.
    fn record(&self, entry: ManifestEntry, thread: Option<SyncThread>) {
        self.sealed
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(Sealed { entry, thread });
    }

    /// The sealed files' entries and the threads still syncing them.
    fn take_sealed(&mut self) -> Vec<Sealed> {
        std::mem::take(self.sealed.get_mut().unwrap_or_else(|e| e.into_inner()))
    }

    /// Syncs the set, writes its manifest and swaps it into `OUT` (see the module
    /// documentation). On an error `OUT` holds the old set and the stage is removed.
    pub fn commit(mut self) -> Result<Manifest, FsError> {
        let (known, threads): (HashMap<_, _>, Vec<_>) = self
            .take_sealed()
            .into_iter()
            .map(|s| ((s.entry.name.clone(), s.entry), s.thread))
            .unzip();
        // The manifest is written and synced, and the directories synced, while the sealed
        // files' syncs run on.
        let written = Manifest::of_dir(&self.stage, known).and_then(|(manifest, dirs)| {
            write_manifest(&self.stage.join(MANIFEST), &manifest)?;
            for d in &dirs {
                sync_dir(d)?;
            }
            Ok(manifest)
        });
        let synced = join_syncs(threads.into_iter().flatten());
        let manifest = written?;
        synced?;
        let beside = Beside::of(&self.out)?;
        let _lock = beside.lock()?;
        let old = if check_out(&self.out)? {
            carry_user_files(&self.out, &self.stage, &manifest)?;
            let perms = std::fs::metadata(&self.out)
                .map_err(io_err(&self.out, "inspecting"))?
                .permissions();
            std::fs::set_permissions(&self.stage, perms)
                .map_err(io_err(&self.stage, "setting permissions"))?;
            Some(swap(&self.stage, &self.out, &beside)?)
        } else {
            std::fs::rename(&self.stage, &self.out)
                .map_err(io_err(&self.out, "renaming the new set into place"))?;
            None
        };
        self.committed = true;
        sync_dir(&beside.parent)?;
        if let Some(old) = old {
            // The set is in place; an old set left by a failed removal goes with the next
            // begin's clean-up (nobody holds its lock).
            let _ = std::fs::remove_dir_all(old);
        }
        self.stage_lock = None;
        Ok(manifest)
    }
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        if !self.committed {
            // Their files go with the stage; their errors do not matter any more.
            let threads = self.take_sealed().into_iter().filter_map(|s| s.thread);
            let _ = join_syncs(threads);
            let _ = std::fs::remove_dir_all(&self.stage);
        }
    }
}

/// Whether `out` exists (as a directory); anything else at `out` is an error.
fn check_out(out: &Path) -> Result<bool, FsError> {
    match std::fs::symlink_metadata(out) {
        Ok(m) if m.is_dir() => Ok(true),
        Ok(m) => Err(FsError::Refused {
            path: out.to_path_buf(),
            message: format!(
                "is {}, not a directory: cannot hold an output set",
                kind_of(&m.file_type())
            ),
        }),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(io_err(out, "inspecting")(e)),
    }
}

/// Puts back an old set that a crash between the two renames of the fallback swap left
/// beside `OUT`, or removes it when the new set is in place.
fn repair(beside: &Beside, out: &Path) -> Result<(), FsError> {
    let prev = beside.path(".espm-prev");
    if std::fs::symlink_metadata(&prev).is_err() {
        return Ok(());
    }
    if check_out(out)? {
        std::fs::remove_dir_all(&prev).map_err(io_err(&prev, "removing the previous set"))
    } else {
        std::fs::rename(&prev, out).map_err(io_err(out, "restoring the previous set"))
    }
}

/// Removes the stages beside `OUT` whose owner is gone (their lock is free). Best effort: a
/// stage left behind takes only space, as its name is never reused by a live run.
fn remove_dead_stages(beside: &Beside) {
    let prefix = beside.hidden(".espm-stage-");
    let Ok(entries) = std::fs::read_dir(&beside.parent) else {
        return;
    };
    for entry in entries.flatten() {
        if !starts_with(&entry.file_name(), &prefix) {
            continue;
        }
        let path = entry.path();
        let Ok(dir) = open_dir(&path) else { continue };
        if dir.try_lock().is_ok() {
            let _ = std::fs::remove_dir_all(&path);
        }
    }
}

/// Opens a directory (not through a link) to lock it.
fn open_dir(path: &Path) -> io::Result<File> {
    use std::os::unix::fs::OpenOptionsExt;
    std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NOFOLLOW | libc::O_DIRECTORY | libc::O_CLOEXEC)
        .open(path)
}

/// A fresh stage beside `OUT`, created exclusively and locked.
fn create_stage(beside: &Beside) -> Result<(PathBuf, File), FsError> {
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    loop {
        let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let stage = beside.path(&format!(".espm-stage-{}-{n}", std::process::id()));
        match std::fs::create_dir(&stage) {
            Ok(()) => {}
            // A dead run's stage of the same id that is still there.
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists && n < 1 << 20 => continue,
            Err(e) => return Err(io_err(&stage, "creating the staging directory")(e)),
        }
        let dir = open_dir(&stage).map_err(io_err(&stage, "opening"))?;
        dir.try_lock().map_err(|e| FsError::Refused {
            path: stage.clone(),
            message: format!("cannot lock the new staging directory: {e}"),
        })?;
        return Ok((stage, dir));
    }
}

/// Swaps `stage` and `out` in one step; returns where the old set now is.
fn swap(stage: &Path, out: &Path, beside: &Beside) -> Result<PathBuf, FsError> {
    match exchange(stage, out) {
        Ok(()) => Ok(stage.to_path_buf()),
        Err(e) if matches!(e.raw_os_error(), Some(libc::EINVAL | libc::ENOSYS)) => {
            swap_by_renames(stage, out, beside)
        }
        Err(e) => Err(io_err(out, "exchanging it with the new set")(e)),
    }
}

/// `renameat2(stage, out, RENAME_EXCHANGE)`.
#[cfg(target_os = "linux")]
fn exchange(stage: &Path, out: &Path) -> io::Result<()> {
    use std::os::unix::ffi::OsStrExt;
    let c = |p: &Path| std::ffi::CString::new(p.as_os_str().as_bytes()).map_err(io::Error::other);
    let (a, b) = (c(stage)?, c(out)?);
    // SAFETY: both paths are NUL-terminated strings that outlive the call.
    let r = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            a.as_ptr(),
            libc::AT_FDCWD,
            b.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if r == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

#[cfg(not(target_os = "linux"))]
fn exchange(_: &Path, _: &Path) -> io::Result<()> {
    Err(io::Error::from_raw_os_error(libc::ENOSYS))
}

/// The swap where `RENAME_EXCHANGE` is missing: `out` to `.OUT.espm-prev`, then `stage` to
/// `out`. A crash between the two leaves no `OUT`; [`repair`] puts the old set back.
fn swap_by_renames(stage: &Path, out: &Path, beside: &Beside) -> Result<PathBuf, FsError> {
    let prev = beside.path(".espm-prev");
    std::fs::rename(out, &prev).map_err(io_err(out, "moving the old set aside"))?;
    if let Err(e) = std::fs::rename(stage, out) {
        let _ = std::fs::rename(&prev, out);
        return Err(io_err(out, "renaming the new set into place")(e));
    }
    Ok(prev)
}

/// Whether `name` is a temporary file of a writer (this one's or an earlier version's).
fn is_temporary(name: &OsStr) -> bool {
    let s = name.to_string_lossy();
    s.contains(".espm-tmp-") || s.ends_with(".partial") || s.contains(".partial.")
}

/// Links into `stage` every file of `out` that neither the old set (its manifest) nor the new
/// one owns.
fn carry_user_files(out: &Path, stage: &Path, new: &Manifest) -> Result<(), FsError> {
    let mut owned: HashSet<String> = read_manifest(out)
        .map(|m| m.files.into_iter().map(|f| f.name).collect())
        .unwrap_or_default();
    owned.extend(new.files.iter().map(|f| f.name.clone()));
    owned.insert(MANIFEST.to_string());
    carry(out, stage, "", &owned).map(|_| ())
}

/// Carries the user's entries of `out/rel` into `stage/rel`; returns how many it carried.
fn carry(out: &Path, stage: &Path, rel: &str, owned: &HashSet<String>) -> Result<usize, FsError> {
    let from_dir = out.join(rel);
    let entries = std::fs::read_dir(&from_dir).map_err(io_err(&from_dir, "listing"))?;
    let mut carried = 0;
    for entry in entries {
        let entry = entry.map_err(io_err(&from_dir, "listing"))?;
        let name = entry.file_name();
        let Some(name_str) = name.to_str() else {
            return Err(FsError::Refused {
                path: entry.path(),
                message: "is not a UTF-8 name: rename it to keep it in the output set".into(),
            });
        };
        let r = if rel.is_empty() {
            name_str.to_string()
        } else {
            format!("{rel}/{name_str}")
        };
        let (from, to) = (entry.path(), stage.join(&r));
        let kind = entry.file_type().map_err(io_err(&from, "inspecting"))?;
        if kind.is_dir() {
            carried += carry_dir(out, stage, &r, owned)?;
        } else if owned.contains(&r) || is_temporary(&name) {
            continue;
        } else if kind.is_file() {
            std::fs::hard_link(&from, &to).map_err(io_err(&to, "keeping the user's file"))?;
            carried += 1;
        } else if kind.is_symlink() {
            let target = std::fs::read_link(&from).map_err(io_err(&from, "reading the link"))?;
            std::os::unix::fs::symlink(target, &to)
                .map_err(io_err(&to, "keeping the user's link"))?;
            carried += 1;
        } else {
            return Err(FsError::NotRegular {
                path: from,
                kind: kind_of(&kind),
            });
        }
    }
    Ok(carried)
}

/// [`carry`] into a directory of the stage, created for it and removed again if it stays
/// empty.
fn carry_dir(
    out: &Path,
    stage: &Path,
    rel: &str,
    owned: &HashSet<String>,
) -> Result<usize, FsError> {
    let to = stage.join(rel);
    let created = match std::fs::symlink_metadata(&to) {
        Ok(m) if m.is_dir() => false,
        Ok(_) => {
            return Err(FsError::Refused {
                path: out.join(rel),
                message: "is a directory of files the new set does not own, where the set \
                          writes a file: move it away"
                    .to_string(),
            });
        }
        Err(_) => {
            std::fs::create_dir(&to).map_err(io_err(&to, "creating the directory"))?;
            true
        }
    };
    let carried = carry(out, stage, rel, owned)?;
    if created && carried == 0 {
        std::fs::remove_dir(&to).map_err(io_err(&to, "removing the empty directory"))?;
    }
    Ok(carried)
}

/// The manifest of `OUT`, if it has a readable one.
fn read_manifest(out: &Path) -> Option<Manifest> {
    let text = std::fs::read_to_string(out.join(MANIFEST)).ok()?;
    serde_json::from_str(&text).ok()
}

/// Checks that `out` holds one whole set: every file of its manifest, with the size and
/// SHA-256 the manifest gives. Returns the manifest.
pub fn verify_set(out: &Path) -> Result<Manifest, FsError> {
    let path = out.join(MANIFEST);
    let text = std::fs::read_to_string(&path).map_err(io_err(&path, "reading"))?;
    let manifest: Manifest = serde_json::from_str(&text).map_err(|e| FsError::Refused {
        path: path.clone(),
        message: format!("not a manifest of an output set: {e}"),
    })?;
    for f in &manifest.files {
        let file = out.join(&f.name);
        let (size, sha256) = hash_file(&file)?;
        if (size, sha256.as_str()) != (f.size, f.sha256.as_str()) {
            return Err(FsError::Refused {
                path: file,
                message: format!(
                    "{size} bytes, SHA-256 {sha256}; the manifest says {} bytes, {}: not the \
                     set the manifest describes",
                    f.size, f.sha256
                ),
            });
        }
    }
    Ok(manifest)
}

impl Manifest {
    /// The manifest of the files under `dir` (but a manifest there), and the directories
    /// there (to be synced once the manifest is in). A file in `known` is taken from it (its
    /// size checked); every other file is hashed and synced here. Anything but files and
    /// directories is refused.
    fn of_dir(
        dir: &Path,
        mut known: HashMap<String, ManifestEntry>,
    ) -> Result<(Manifest, Vec<PathBuf>), FsError> {
        let mut listed = Vec::new();
        let mut dirs = Vec::new();
        collect(dir, "", &mut listed, &mut dirs)?;
        let (known, unknown): (Vec<_>, Vec<_>) = listed
            .into_iter()
            .map(|(name, path)| (known.remove(&name), name, path))
            .partition(|(entry, _, _)| entry.is_some());
        // Hashed (and synced) in parallel: the reads and the fsyncs' waits overlap.
        let mut files = unknown
            .into_par_iter()
            .map(|(_, name, path)| {
                let (size, sha256) = hash_file(&path)?;
                Ok(ManifestEntry { name, size, sha256 })
            })
            .collect::<Result<Vec<_>, FsError>>()?;
        for (entry, _, path) in known {
            let entry = entry.expect("partitioned on is_some");
            let size = std::fs::symlink_metadata(&path)
                .map_err(io_err(&path, "inspecting"))?
                .len();
            if size != entry.size {
                return Err(FsError::Refused {
                    path,
                    message: format!(
                        "changed after it was sealed ({} bytes then, {size} now)",
                        entry.size
                    ),
                });
            }
            files.push(entry);
        }
        files.sort_by(|a, b| a.name.cmp(&b.name));
        let manifest = Manifest {
            format: FORMAT.to_string(),
            files,
        };
        Ok((manifest, dirs))
    }
}

/// Writes the manifest into the stage and syncs it. The stage is private, so the file is
/// created in place (exclusively, never through a link); a crash leaves it with the stage.
fn write_manifest(path: &Path, manifest: &Manifest) -> Result<(), FsError> {
    let text = serde_json::to_string_pretty(manifest).expect("a manifest serialises") + "\n";
    let mut file = OpenOptions::new()
        .write(true)
        .create_new(true)
        .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
        .open(path)
        .map_err(io_err(path, "creating"))?;
    file.write_all(text.as_bytes())
        .map_err(io_err(path, "writing"))?;
    file.sync_all().map_err(io_err(path, "syncing"))
}

/// A relative path as the manifest names it, `/`-separated.
fn rel_name(rel: &Path) -> String {
    rel.components()
        .filter_map(|c| match c {
            std::path::Component::Normal(n) => Some(n.to_string_lossy()),
            _ => None,
        })
        .collect::<Vec<_>>()
        .join("/")
}

/// Lower-case hex, as `sha256sum` prints a digest.
fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// Adds the files under `root/rel` to `files` (name relative to `root`, path) and the
/// directories to `dirs`.
fn collect(
    root: &Path,
    rel: &str,
    files: &mut Vec<(String, PathBuf)>,
    dirs: &mut Vec<PathBuf>,
) -> Result<(), FsError> {
    let dir = root.join(rel);
    let entries = std::fs::read_dir(&dir).map_err(io_err(&dir, "listing"))?;
    for entry in entries {
        let entry = entry.map_err(io_err(&dir, "listing"))?;
        let path = entry.path();
        let name = entry
            .file_name()
            .into_string()
            .map_err(|_| FsError::Refused {
                path: path.clone(),
                message: "is not a UTF-8 name".to_string(),
            })?;
        let r = if rel.is_empty() {
            name
        } else {
            format!("{rel}/{name}")
        };
        let kind = entry.file_type().map_err(io_err(&path, "inspecting"))?;
        if kind.is_dir() {
            collect(root, &r, files, dirs)?;
        } else if r != MANIFEST {
            files.push((r, path));
        }
    }
    dirs.push(dir);
    Ok(())
}

/// Size and SHA-256 of a regular file (never through a link); syncs it.
fn hash_file(path: &Path) -> Result<(u64, String), FsError> {
    let mut file = open_no_follow(path)?;
    let hashed = hash(&mut file, path)?;
    file.sync_all().map_err(io_err(path, "syncing"))?;
    Ok(hashed)
}

/// Size and SHA-256 of what is left to read of `file` (at `path`).
fn hash(file: &mut File, path: &Path) -> Result<(u64, String), FsError> {
    let mut hasher = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut size = 0u64;
    loop {
        let n = file.read(&mut buf).map_err(io_err(path, "reading"))?;
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
        size += n as u64;
    }
    Ok((size, hex(&hasher.finalize())))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::util::fs::tests::entries as names;

    /// A temporary directory whose `OUT` holds a committed set: `a.txt` with `text`.
    fn committed(text: &[u8]) -> (tempfile::TempDir, PathBuf) {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("OUT");
        let set = OutputSet::begin(&out).unwrap();
        set.write("a.txt", text).unwrap();
        set.commit().unwrap();
        (tmp, out)
    }

    #[test]
    fn a_set_replaces_the_old_one_and_keeps_the_users_files() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("OUT");
        let set = OutputSet::begin(&out).unwrap();
        set.write("a.txt", b"1").unwrap();
        set.write("plots/p.svg", b"1").unwrap();
        set.write("old_only.txt", b"1").unwrap();
        set.commit().unwrap();
        std::fs::write(out.join("notes.txt"), b"mine").unwrap();
        std::fs::write(out.join("plots/mine.png"), b"mine").unwrap();
        std::fs::write(out.join(".forces.json.partial"), b"legacy").unwrap();
        let set = OutputSet::begin(&out).unwrap();
        let staged = set.write("a.txt", b"2").unwrap();
        assert_eq!(set.final_path(&staged), out.join("a.txt"));
        let m = set.commit().unwrap();
        assert_eq!(
            names(&out),
            ["a.txt", "manifest.json", "notes.txt", "plots"]
        );
        assert_eq!(names(&out.join("plots")), ["mine.png"]);
        assert_eq!(std::fs::read(out.join("a.txt")).unwrap(), b"2");
        assert_eq!(verify_set(&out).unwrap(), m);
        assert_eq!(m.files.len(), 1);
        assert_eq!(
            names(tmp.path()),
            [".OUT.espm-lock", "OUT"],
            "no stage is left"
        );
    }

    #[test]
    fn a_dropped_set_leaves_the_old_one_and_no_stage() {
        let (tmp, out) = committed(b"old");
        let set = OutputSet::begin(&out).unwrap();
        set.write("a.txt", b"new").unwrap();
        drop(set);
        assert_eq!(std::fs::read(out.join("a.txt")).unwrap(), b"old");
        assert_eq!(names(tmp.path()), [".OUT.espm-lock", "OUT"]);
    }

    #[test]
    fn names_that_leave_the_set_are_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let set = OutputSet::begin(&tmp.path().join("OUT")).unwrap();
        for bad in ["../x", "/etc/x", "a/../../x", MANIFEST, ""] {
            assert!(set.path(bad).is_err(), "{bad}");
        }
        assert!(OutputSet::begin(Path::new("..")).is_err());
    }

    #[test]
    fn a_dead_runs_stage_is_removed_a_live_one_kept() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("OUT");
        let dead = tmp.path().join(".OUT.espm-stage-999999999-0");
        std::fs::create_dir(&dead).unwrap();
        std::fs::write(dead.join("half.h5"), b"x").unwrap();
        let live = OutputSet::begin(&out).unwrap();
        assert!(!dead.exists());
        let other = OutputSet::begin(&out).unwrap();
        assert!(live.dir().exists(), "a live stage is kept");
        drop(other);
        live.commit().unwrap();
    }

    #[test]
    fn the_fallback_swap_is_repaired_after_a_crash_between_its_renames() {
        let (tmp, out) = committed(b"old");
        let beside = Beside::of(&out).unwrap();
        // The crash: the first rename of the fallback done, the second not.
        std::fs::rename(&out, beside.path(".espm-prev")).unwrap();
        let set = OutputSet::begin(&out).unwrap();
        assert_eq!(std::fs::read(out.join("a.txt")).unwrap(), b"old");
        set.write("a.txt", b"new").unwrap();
        let stage = set.dir().to_path_buf();
        let old = swap_by_renames(&stage, &out, &beside).unwrap();
        assert_eq!(std::fs::read(out.join("a.txt")).unwrap(), b"new");
        assert_eq!(old, beside.path(".espm-prev"));
        drop(set);
        OutputSet::begin(&out).unwrap();
        assert_eq!(names(tmp.path()), [".OUT.espm-lock", "OUT"]);
    }

    #[test]
    fn a_sealed_file_is_in_the_manifest_and_must_not_change_after() {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("OUT");
        let set = OutputSet::begin(&out).unwrap();
        let p = set.path("sub/by_path.txt").unwrap();
        std::fs::write(&p, b"abc").unwrap();
        set.seal(&p).unwrap();
        assert!(set.seal(&tmp.path().join("elsewhere")).is_err());
        std::fs::write(tmp.path().join("outside"), b"abc").unwrap();
        assert!(set.seal(&set.dir().join("../outside")).is_err());
        let m = set.commit().unwrap();
        assert_eq!(m.files.len(), 1);
        assert_eq!(m.files[0].name, "sub/by_path.txt");
        assert_eq!(m.files[0].size, 3);
        assert_eq!(verify_set(&out).unwrap(), m);

        let set = OutputSet::begin(&out).unwrap();
        let p = set.write("a.txt", b"abc").unwrap();
        std::fs::OpenOptions::new()
            .append(true)
            .open(&p)
            .unwrap()
            .write_all(b"d")
            .unwrap();
        let e = set.commit().unwrap_err();
        assert!(e.to_string().contains("changed after it was sealed"), "{e}");
        assert_eq!(verify_set(&out).unwrap(), m, "the old set is kept");
    }

    #[test]
    fn a_corrupted_file_fails_verification() {
        let (_tmp, out) = committed(b"abc");
        let m = verify_set(&out).unwrap();
        // sha256sum of "abc".
        assert_eq!(
            m.files[0].sha256,
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        std::fs::write(out.join("a.txt"), b"abd").unwrap();
        let e = verify_set(&out).unwrap_err();
        assert!(e.to_string().contains("a.txt"), "{e}");
    }
}
