//! `espm-post spline` on CSVs made from R reference cases (`fixtures/smooth_spline/`): the
//! printed predictions and derivatives agree with R's to 1e-8·max(1, |R|), in input order.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn case(name: &str) -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/smooth_spline")
        .join(name);
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn numbers(case: &Value, key: &str) -> Vec<f64> {
    case[key]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

/// Writes the case's x, y (and w) as a CSV in `dir`.
fn write_csv(dir: &Path, case: &Value) -> PathBuf {
    let (x, y) = (numbers(case, "x"), numbers(case, "y"));
    let w = case["w"].is_array().then(|| numbers(case, "w"));
    let mut text = String::from(if w.is_some() { "x,y,w\n" } else { "x,y\n" });
    for i in 0..x.len() {
        text += &format!("{:?},{:?}", x[i], y[i]);
        if let Some(w) = &w {
            text += &format!(",{:?}", w[i]);
        }
        text += "\n";
    }
    let path = dir.join("points.csv");
    std::fs::write(&path, text).unwrap();
    path
}

fn espm_post(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_espm-post"))
        .args(args)
        .output()
        .unwrap()
}

/// Runs the binary on a reference case and compares every printed row with R.
fn check(name: &str, extra: &[&str]) {
    let case = case(name);
    let dir = tempfile::tempdir().unwrap();
    let csv = write_csv(dir.path(), &case);
    let spar = case["spar"].as_f64().unwrap().to_string();
    let mut args = vec!["spline", "--spar", &spar, "--deriv"];
    args.extend_from_slice(extra);
    args.push(csv.to_str().unwrap());
    let out = espm_post(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    let mut lines = stdout.lines();
    assert_eq!(lines.next(), Some("x,fit,deriv1"));
    let (x, fit, d1) = (
        numbers(&case, "x"),
        numbers(&case, "pred_at_x"),
        numbers(&case, "deriv1_at_x"),
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), x.len());
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row[0], x[i], "{name} row {i}: x echoed exactly");
        for (ours, r) in [(row[1], fit[i]), (row[2], d1[i])] {
            assert!(
                (ours - r).abs() <= 1e-8 * r.abs().max(1.0),
                "{name} row {i}: {ours} vs R {r}"
            );
        }
    }
}

#[test]
fn weighted_case_matches_r() {
    check("p13_n49_weights_spar0.6.json", &[]);
}

#[test]
fn unsorted_and_duplicated_x_come_back_in_input_order() {
    check("p16_n49_unsorted_spar0.6.json", &[]);
    check("p15_n51_dupx_spar0.6.json", &[]);
}

#[test]
fn all_knots_matches_r() {
    check("p10_n401_grid_allknots_spar0.6.json", &["--all-knots"]);
}

#[test]
fn bad_csv_names_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.csv");
    std::fs::write(&path, "x,y\n1,2\n2,3\n3,oops\n").unwrap();
    let out = espm_post(&["spline", "--spar", "0.6", path.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.csv") && err.contains("line 4") && err.contains("oops"),
        "{err}"
    );
}
