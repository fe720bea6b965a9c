//! The golden forces of the committed LIGGGHTS fixture: `espm-post fixtures/liggghts/plough_small
//! --method paper`
//! must give the ESPM force (F_x, F_y, F_n, F_t, eq. 5.8-5.11), the DEM mean force (F_x, F_y)
//! and the analytical predictors' F_x, F_y (McKyes, RFT)
//! recorded in `fixtures/liggghts/plough_small.golden.json` (beside the dump directory, not in
//! it, where the reader would list it as skipped), to a relative tolerance
//! [`RTOL`]. Only those numbers are compared, each read from `forces.json` by key, so that new
//! keys of the report do not break the test. A change of method that moves them on purpose is
//! blessed with `ESPM_BLESS=1 cargo test --release --test golden`, which rewrites the golden
//! file from the run (review its diff, and say in the commit why the numbers moved).

mod util;

use serde_json::{Value, json};
use std::path::Path;
use util::{espm_post, repo, text};

/// The relative tolerance of every number. The run is deterministic but for the order of
/// floating-point sums, which follows the thread count: over 1, 2, 3 and 8 threads
/// (`RAYON_NUM_THREADS`) the ESPM numbers spread by at most 2.7e-15 relative, and the DEM means
/// not at all. 1e-9 leaves six orders of magnitude for that and for another libm's last bits,
/// and still catches any change of convention or discretisation, which moves a force by 1e-4
/// or more.
const RTOL: f64 = 1e-9;

/// The compared numbers: their paths in `forces.json`, dot-separated.
const KEYS: [&str; 10] = [
    "espm.fx",
    "espm.fy",
    "espm.fn",
    "espm.ft",
    "dem.fx",
    "dem.fy",
    "predictors.mckyes.per_width.fx",
    "predictors.mckyes.per_width.fy",
    "predictors.rft.per_width.fx",
    "predictors.rft.per_width.fy",
];

/// The compared numbers of a `forces.json`, by path; a missing or non-numeric one is named.
fn numbers(forces: &Value, source: &str) -> Vec<(String, f64)> {
    KEYS.iter()
        .map(|path| {
            let v = forces
                .pointer(&format!("/{}", path.replace('.', "/")))
                .and_then(Value::as_f64)
                .unwrap_or_else(|| panic!("{source}: `{path}` is not a number"));
            (path.to_string(), v)
        })
        .collect()
}

/// The golden file's text for `numbers`: the same paths, nested.
fn golden_text(numbers: &[(String, f64)]) -> String {
    let mut root = json!({});
    for (path, v) in numbers {
        let mut node = &mut root;
        for key in path.split('.') {
            node = node
                .as_object_mut()
                .unwrap()
                .entry(key)
                .or_insert_with(|| json!({}));
        }
        *node = json!(v);
    }
    serde_json::to_string_pretty(&root).unwrap() + "\n"
}

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{}: {e} (bless with ESPM_BLESS=1)", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn the_liggghts_fixture_gives_the_golden_forces() {
    let dir = repo("fixtures/liggghts/plough_small");
    let out = tempfile::tempdir().unwrap();
    // `paper` by name: the method that never changes (the default is another preset).
    let o = espm_post(&[
        dir.to_str().unwrap(),
        "--method",
        "paper",
        "--out",
        out.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let have = numbers(&read_json(&out.path().join("forces.json")), "forces.json");
    let golden = repo("fixtures/liggghts/plough_small.golden.json");
    if std::env::var_os("ESPM_BLESS").is_some() {
        std::fs::write(&golden, golden_text(&have)).unwrap();
    }
    let want = numbers(&read_json(&golden), "plough_small.golden.json");
    let off: Vec<String> = have
        .iter()
        .zip(&want)
        .filter(|((_, h), (_, w))| (h - w).abs() > RTOL * w.abs())
        .map(|((name, h), (_, w))| {
            format!(
                "{name}: {h} (golden {w}, {:.1e} relative)",
                (h - w).abs() / w.abs()
            )
        })
        .collect();
    assert!(
        off.is_empty(),
        "forces differ from fixtures/liggghts/plough_small.golden.json beyond {RTOL:e} \
         relative (if on purpose: ESPM_BLESS=1 cargo test --release --test golden):\n{}",
        off.join("\n")
    );
}

/// δ = atan(F_T / −F_N) of a run's ESPM force.
fn delta_deg(forces: &Value) -> f64 {
    let e = &forces["espm"];
    (e["ft"].as_f64().unwrap() / -e["fn"].as_f64().unwrap())
        .atan()
        .to_degrees()
}

/// The method `no-slip-face` names itself and carries more friction on the face than `paper`
/// (docs/METHOD.md §4.10: the grains' slip on the face enters D), on the same dumps.
#[test]
fn no_slip_face_names_itself_and_raises_the_face_friction() {
    let dir = repo("fixtures/liggghts/plough_small");
    let run = |method: &str| {
        let out = tempfile::tempdir().unwrap();
        let o = espm_post(&[
            dir.to_str().unwrap(),
            "--out",
            out.path().to_str().unwrap(),
            "--method",
            method,
        ]);
        assert!(o.status.success(), "{}", text(&o));
        read_json(&out.path().join("forces.json"))
    };
    let (paper, no_slip) = (run("paper"), run("no-slip-face"));
    assert_eq!(no_slip["settings"]["method"], "no-slip-face");
    assert_eq!(paper["settings"]["method"], "paper");
    let (dp, dn) = (delta_deg(&paper), delta_deg(&no_slip));
    assert!(
        dn > dp + 5.0,
        "delta: paper {dp:.1} deg, no-slip-face {dn:.1} deg"
    );
    assert!(paper["settings"].get("options").is_none());
    assert_eq!(no_slip["settings"]["options"], json!(["no-slip-face"]));
}

/// The preset `robust` names itself and every option it bundles; an `--option` adds to a
/// method's, and moves the force only through that option.
#[test]
fn robust_and_options_are_named_in_the_settings() {
    let dir = repo("fixtures/liggghts/plough_small");
    let run = |args: &[&str]| {
        let out = tempfile::tempdir().unwrap();
        let mut all = vec![dir.to_str().unwrap(), "--out", out.path().to_str().unwrap()];
        all.extend_from_slice(args);
        let o = espm_post(&all);
        assert!(o.status.success(), "{}", text(&o));
        read_json(&out.path().join("forces.json"))
    };
    let robust = run(&["--method", "robust"]);
    assert_eq!(robust["settings"]["method"], "robust");
    let names: Vec<Value> = espm::scene::Method::ROBUST
        .iter()
        .map(|o| json!(o.name()))
        .collect();
    assert_eq!(robust["settings"]["options"], Value::Array(names));
    let paper = run(&["--method", "paper"]);
    let quantile = run(&["--method", "paper", "--option", "dmax-quantile"]);
    assert_eq!(quantile["settings"]["method"], "paper");
    assert_eq!(quantile["settings"]["options"], json!(["dmax-quantile"]));
    let (dp, dq) = (
        &paper["settings"]["dnorm_max"],
        &quantile["settings"]["dnorm_max"],
    );
    assert!(
        dq.as_f64() < dp.as_f64(),
        "|D|_max: paper {dp}, quantile {dq}"
    );
}
