//! The method `paper` (docs/METHOD.md §4.4–4.9) against an independent implementation,
//! `tests/independent/espm_paper.py` (Python and numpy, written from the design,
//! docs/METHOD.md without the Rust code). Each run is post-processed by `espm-post` twice, with
//! the default spar (the Python script takes the smoothed velocities from `fields.h5`) and with
//! `--spar none` (it starts from `velocity.csv`'s binned velocities), and F_x, F_y, F_N, F_T and
//! |D|_max are compared.
//!
//! Tolerance: relative 1e-9 (F_x, F_y, F_N, F_T, |D|_max and Y_top). The two implementations
//! run the same algorithms on the same doubles; where they make the same choices they agree
//! to 1e-15 on every run here (summation order and libm's exp are the only differences), and
//! the smallest real difference of choice found moves F_x by 2.5e-4, so 1e-9 separates the
//! two by orders of magnitude on either side.
//!
//! Needs `/usr/bin/python3` with numpy and h5py. Without them the tests skip with a message,
//! except when `CI` is set, where they fail.

mod util;

use serde_json::Value;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use util::{espm_post, repo, text};

const PYTHON: &str = "/usr/bin/python3";
const TOLERANCE: f64 = 1e-9;

/// Whether the Python side can run; panics under CI when it cannot.
fn python_ready() -> bool {
    let ok = Command::new(PYTHON)
        .args(["-c", "import numpy, h5py, tomllib"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but {PYTHON} lacks numpy, h5py or tomllib"
        );
        eprintln!("SKIPPED: {PYTHON} lacks numpy, h5py or tomllib (Python >= 3.11)");
    }
    ok
}

fn read_json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// `espm-post DUMPS --method paper --out OUT [--spar none]`, then the Python script on OUT;
/// both JSONs.
fn both(dumps: &Path, scene: &Path, out: &Path, spar_none: bool) -> (Value, Value) {
    let mut args = vec![
        dumps.to_str().unwrap(),
        "--method",
        "paper",
        "--scene",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    if spar_none {
        args.extend(["--spar", "none"]);
    }
    let o = espm_post(&args);
    assert!(o.status.success(), "{}", text(&o));
    let rust = read_json(&out.join("forces.json"));
    let mut extra = vec![
        "--dumps".into(),
        dumps.as_os_str().to_owned(),
        "--espm-post".into(),
        env!("CARGO_BIN_EXE_espm-post").into(),
    ];
    if spar_none {
        extra.push("--raw".into());
    }
    (rust, python(out, scene, &extra))
}

/// The Python script on an output directory; its JSON.
fn python(out: &Path, scene: &Path, extra: &[OsString]) -> Value {
    let o = Command::new(PYTHON)
        .arg(repo("tests/independent/espm_paper.py"))
        .arg(out)
        .arg(scene)
        .args(extra)
        .output()
        .expect("python runs");
    assert!(o.status.success(), "{}", text(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// Relative differences of F_x, F_y, F_N, F_T and |D|_max, printed; each must be within
/// [`TOLERANCE`] of the larger magnitude. Returns the failures.
fn compare(label: &str, rust: &Value, py: &Value) -> Vec<String> {
    let pairs = [
        ("fx", &rust["espm"]["fx"], &py["fx"]),
        ("fy", &rust["espm"]["fy"], &py["fy"]),
        ("fn", &rust["espm"]["fn"], &py["fn"]),
        ("ft", &rust["espm"]["ft"], &py["ft"]),
        (
            "dnorm_max",
            &rust["settings"]["dnorm_max"],
            &py["dnorm_max"],
        ),
        ("y_top", &rust["settings"]["y_top"], &py["y_top"]),
    ];
    let mut bad = Vec::new();
    for (name, r, p) in pairs {
        let (r, p) = (r.as_f64().unwrap(), p.as_f64().unwrap());
        let rel = (r - p).abs() / r.abs().max(p.abs()).max(f64::MIN_POSITIVE);
        eprintln!("{label} {name}: rust {r:.12e} python {p:.12e} rel {rel:.2e}");
        if rel > TOLERANCE {
            bad.push(format!(
                "{label} {name}: rust {r} python {p} (rel {rel:.2e})"
            ));
        }
    }
    bad
}

/// Both spar settings on one run; panics with every disagreement.
fn check_run(label: &str, dumps: &Path, scene: &Path) {
    let tmp = tempfile::tempdir().unwrap();
    let mut bad = Vec::new();
    for spar_none in [false, true] {
        let out = tmp.path().join(if spar_none { "none" } else { "spar" });
        let (rust, py) = both(dumps, scene, &out, spar_none);
        let what = if spar_none {
            "spar none"
        } else {
            "default spar"
        };
        bad.extend(compare(&format!("{label}, {what}"), &rust, &py));
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn paper_method_agrees_with_the_independent_implementation_on_the_liggghts_fixture() {
    if !python_ready() {
        return;
    }
    let dir = repo("fixtures/liggghts/plough_small");
    check_run("plough_small", &dir, &dir.join("scene.toml"));
}

/// The fixture's scene with h = 1, φ = 40° (A = k²/2 − 1 = −0.11, near-singular and changing
/// sign on the runs) and β = 0.1, written under `dir`.
fn variant_scene(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(repo("fixtures/liggghts/plough_small/scene.toml")).unwrap();
    let text = text
        .replace("grid = 0.5", "grid = 1.0")
        .replace("beta = 0.05", "beta = 0.1")
        .replace("phi_deg = 25.0", "phi_deg = 40.0");
    assert!(text.contains("grid = 1.0") && text.contains("phi_deg = 40.0"));
    let path = dir.join("variant.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// A small built-in DEM run (the scene of tests/dem.rs, its bed cached under the target's
/// temporary directory), simulated once for the tests of this file: (scene, dumps).
fn builtin_run() -> &'static (PathBuf, PathBuf) {
    static RUN: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    RUN.get_or_init(|| {
        let root = Path::new(env!("CARGO_TARGET_TMPDIR")).join("independent");
        let dir = root.join("dem");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let scene = dir.join("scene.toml");
        std::fs::write(
            &scene,
            format!(
                "[plough]\ndepth = 2.0\n[dem]\nbed_length = 20.0\nbed_height = 3.5\n\
                 settle_time = 3.0\ntravel = 3.0\nblade_height = 3.0\ndump_every = 500\n\
                 bed_cache = \"{}\"\n",
                root.join("beds").display()
            ),
        )
        .unwrap();
        let dumps = dir.join("dumps");
        let o = espm_post(&[
            "simulate",
            scene.to_str().unwrap(),
            "-o",
            dumps.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        (scene, dumps)
    })
}

// On the next two runs the free surface of the columns X < 0 decides Y_top. docs/METHOD.md §4.7 read
// literally (with §4.2: the rows Y ≤ 0 are ahead of the face whatever X), the scan of such a
// column would go on below the blade into the rows Y ≤ 0 and interpolate across it (Y_top
// 2.087 against 2.384 on the built-in run). METHOD §4.7 settles it: the heap's scan stops at
// the blade, and the rows Y ≤ 0 behind the tip have the furrow's own surface.

#[test]
fn paper_method_agrees_with_the_independent_implementation_on_a_builtin_dem_run() {
    if !python_ready() {
        return;
    }
    let (scene, dumps) = builtin_run();
    check_run("built-in DEM", dumps, scene);
}

#[test]
fn paper_method_agrees_with_the_independent_implementation_at_h_1_phi_40_beta_0_1() {
    if !python_ready() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let dir = repo("fixtures/liggghts/plough_small");
    check_run("plough_small variant", &dir, &variant_scene(tmp.path()));
}

/// A field (`espm-post field`, spar none) whose largest |D| is at a node of the tip's row
/// above its column's free surface: behind the blade (X < −0.5) only a furrow of grains below
/// Y = −0.75 (solid fraction 0.8, then 0.05 in the rows Y = −0.5 and 0), and one loose grain
/// at (X, Y) = (−3, 0) moving 3 faster than its neighbours. The bed ahead is a smooth flow
/// under a flat surface at Y = 4.
fn loose_grain_field(path: &Path) {
    let (h, alpha) = (0.5_f64, 50f64.to_radians());
    let mut csv = String::from("X,Y,vx,vy,count,solid_fraction\n");
    for i in -8..=20 {
        for j in -4..=10 {
            let (x, y) = (i as f64 * h, j as f64 * h);
            let behind = y > 0.0 && x < -y / alpha.tan();
            let sf = match (x >= -0.5, y) {
                (true, y) if y <= 4.0 => 0.8,
                (false, y) if y <= -1.0 => 0.8,
                (false, y) if y <= 0.0 => 0.05,
                _ => continue,
            };
            if behind {
                continue;
            }
            let decay = (-x / 3.0).exp();
            let spike = if (i, j) == (-6, 0) { 3.0 } else { 0.0 };
            let vx = -1.0 + 0.2 * decay * (1.0 + 0.1 * y) + spike;
            let vy = 0.1 * decay;
            csv.push_str(&format!("{x:?},{y:?},{vx:?},{vy:?},10,{sf:?}\n"));
        }
    }
    std::fs::write(path, csv).unwrap();
}

/// The material nodes over which |D|_max is taken are "the valid nodes ahead of the face and
/// below the free surface" (docs/METHOD.md §4.6), also in the rows Y ≤ 0: the loose grain above the
/// furrow is left out. (espm-post took every valid node with Y ≤ 0 until this check found it:
/// |D|_max 6.34 against 0.106, F_x −3.79 against −6.36.)
#[test]
fn dnorm_max_leaves_out_a_loose_grain_above_the_furrow_behind_the_tip() {
    if !python_ready() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let (field, scene, out) = (
        tmp.path().join("field.csv"),
        tmp.path().join("scene.toml"),
        tmp.path().join("out"),
    );
    loose_grain_field(&field);
    std::fs::write(
        &scene,
        "[plough]\ndepth = 4.0\nspeed = 1.0\n[espm]\nspar = \"none\"\ndensity = 1.0\nmethod = \"paper\"\n",
    )
    .unwrap();
    let o = espm_post(&[
        "field",
        field.to_str().unwrap(),
        "--scene",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::copy(&field, out.join("velocity.csv")).unwrap();
    let rust = read_json(&out.join("forces.json"));
    // For a field: the blade's top is H (§4.9), and the far columns are those of the field.
    let extra = ["--raw", "--i-far", "20", "--blade-top", "4.0"].map(OsString::from);
    let py = python(&out, &scene, &extra);
    let bad = compare("loose grain above the furrow", &rust, &py);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}
