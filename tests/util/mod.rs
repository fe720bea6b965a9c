//! Shared helpers of the integration tests: the `espm-post` command and temporary dirs.
#![allow(dead_code)]

use espm::dump::{Boundary, SimBox};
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

/// A 2D slab box from `lo` to `hi` in x, y, one unit thick in z: walls in x, a fixed floor,
/// `top` above, periodic in z (as LIGGGHTS and LAMMPS write a 2D plough run).
pub fn box_2d(lo: [f64; 2], hi: [f64; 2], top: Boundary) -> SimBox {
    SimBox {
        lo: [lo[0], lo[1], -0.5],
        hi: [hi[0], hi[1], 0.5],
        tilt: None,
        boundary: [
            (Boundary::Fixed, Boundary::Fixed),
            (Boundary::Fixed, top),
            (Boundary::Periodic, Boundary::Periodic),
        ],
    }
}

/// The Debian package that provides each external tool a test may need.
const PACKAGES: [(&str, &str); 9] = [
    ("liggghts", "liggghts"),
    ("lmp", "lammps"),
    ("mpirun", "openmpi-bin"),
    ("h5dump", "hdf5-tools"),
    ("pvpython", "python3-paraview"),
    ("xvfb-run", "xvfb"),
    ("xauth", "xauth"),
    ("h5py", "python3-h5py"),
    ("xarray", "python3-xarray python3-h5netcdf"),
];

/// Debian's own Python, the one `python3-h5py` installs into (a `python3` earlier on PATH,
/// such as pyenv's, may lack h5py).
pub const DEBIAN_PYTHON: &str = "/usr/bin/python3";

/// Whether the environment variable `CI` is set (to anything but empty, `0` or `false`).
pub fn under_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "0" && v != "false")
}

/// Whether the program `tool` is on PATH. When it is not, prints that the calling test is
/// skipped, naming the tool and its Debian package, and returns false; under CI it panics
/// instead, so that a run missing a tool fails rather than passing by skipping.
pub fn require_tool(tool: &str) -> bool {
    let present = std::env::var_os("PATH")
        .is_some_and(|paths| std::env::split_paths(&paths).any(|dir| dir.join(tool).is_file()));
    require(tool, present, &format!("`{tool}` is not on PATH"))
}

/// Whether Debian's Python ([`DEBIAN_PYTHON`]) imports h5py; otherwise as [`require_tool`].
pub fn require_h5py() -> bool {
    require_python("h5py", "import h5py")
}

/// Whether Debian's Python imports xarray with its HDF5 engine (h5netcdf) and pandas;
/// otherwise as [`require_tool`].
pub fn require_xarray() -> bool {
    require_python("xarray", "import xarray, h5netcdf, pandas")
}

/// Whether Debian's Python runs `imports`; otherwise the skip (or CI's failure) for `what`.
fn require_python(what: &str, imports: &str) -> bool {
    let present = Command::new(DEBIAN_PYTHON)
        .args(["-c", imports])
        .output()
        .is_ok_and(|o| o.status.success());
    require(
        what,
        present,
        &format!("{DEBIAN_PYTHON} cannot run `{imports}`"),
    )
}

/// `present`, or the skip message (a panic under CI) for `what`, which is missing because of
/// `why`.
fn require(what: &str, present: bool, why: &str) -> bool {
    if present {
        return true;
    }
    let (_, package) = PACKAGES
        .iter()
        .find(|(t, _)| *t == what)
        .unwrap_or_else(|| panic!("`{what}` has no package in tests/util PACKAGES"));
    let thread = std::thread::current();
    let test = thread.name().unwrap_or("this test");
    let message = format!("{test}: {why} (apt-get install -y {package})");
    assert!(!under_ci(), "CI is set, so a missing tool fails: {message}");
    eprintln!("SKIPPED {message}");
    false
}
