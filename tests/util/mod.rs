//! Shared helpers of the integration tests: the `espm-post` command and temporary dirs.
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

/// Runs `espm-post` with `args`.
pub fn espm_post(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_espm-post"))
        .args(args)
        .output()
        .expect("espm-post runs")
}

/// Stdout and stderr of a run, for assertion messages.
pub fn text(o: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The path of a file in the repository.
pub fn repo(rel: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}
