//! Writing outputs so that nothing is half written: a temporary name in the same directory,
//! then a rename over the final name (atomic on one file system).

use anyhow::Context;
use std::path::{Path, PathBuf};

/// The temporary name `path` is written under before the rename.
pub fn partial_name(path: &Path) -> PathBuf {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
    dir.join(format!(".{name}.partial"))
}

/// Writes `bytes` to `path` through a temporary name, then renames it, so that a failed run
/// never leaves a half-written file or clobbers an earlier one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let tmp = partial_name(path);
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))
}
