//! `validate --quick`: the table's structure (the CSV's columns, a row per predictor and run,
//! the README's sections), finite numbers, and the numbers tied to the `forces.json` they name.
//! Values are not checked against the DEM (the quick scene is not the paper's scale).

use espm::scene::Method;
use espm::validation::table::COLUMNS;
use std::path::{Path, PathBuf};
use std::process::Command;

fn espm_post() -> Command {
    Command::new(env!("CARGO_BIN_EXE_espm-post"))
}

fn out_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The CSV as header and rows of cells.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

/// A number of `forces.json` at a path of keys.
fn json_number(v: &serde_json::Value, keys: &[&str]) -> f64 {
    keys.iter()
        .fold(v, |v, k| &v[*k])
        .as_f64()
        .unwrap_or_else(|| panic!("no number at {keys:?}"))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

#[test]
fn the_quick_table_has_every_predictor_tied_to_forces_json() {
    let out = out_dir("validate-quick");
    let o = espm_post()
        .args(["validate", "--quick", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (header, rows) = read_csv(&out.join("validation.csv"));
    assert_eq!(header, COLUMNS);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    // per run: every method with φ measured, `paper` with the paper's φ, McKyes, RFT, DEM
    // total, front, front above the tip, back
    let per_run = <Method as clap::ValueEnum>::value_variants().len() + 1 + 2 + 4;
    let runs = ["vc10_d1_seed1", "vc20_d1_seed1", "vc10_d1_seed2"];
    assert_eq!(rows.len(), runs.len() * per_run, "{rows:?}");
    for r in &rows {
        assert_eq!(r.len(), header.len(), "{r:?}");
        assert!(r[col("error")].is_empty(), "{r:?}");
        for (cell, name) in r.iter().zip(&header) {
            if let Ok(v) = cell.parse::<f64>() {
                assert!(v.is_finite(), "{name} = {cell} in {r:?}");
            }
        }
        for name in ["fx", "fy", "cpu_s"] {
            assert!(r[col(name)].parse::<f64>().is_ok(), "{name} in {r:?}");
        }
        // δ of every force but a zero one (a side of the blade no grain touched)
        let zero = r[col("fx")] == "0" && r[col("fy")] == "0";
        assert_eq!(r[col("delta_deg")].parse::<f64>().is_ok(), !zero, "{r:?}");
    }
    assert!(runs.iter().all(|n| rows.iter().any(|r| r[0].contains(n))));
    // the v_c = 10 rows have two seeds and a spread; v_c = 20 one
    for r in &rows {
        let two = r[col("vc")] == "10";
        assert_eq!(r[col("seeds")], if two { "2" } else { "1" }, "{r:?}");
        assert_eq!(r[col("seed_sd_fx")].is_empty(), !two, "{r:?}");
    }
    // the targets apply to the ESPM lines with φ measured, and they carry the knob's figure
    for r in &rows {
        let targeted = r[col("predictor")].starts_with("ESPM") && r[col("phi_from")] == "measured";
        assert_eq!(!r[col("dem_target")].is_empty(), targeted, "{r:?}");
        if r[col("predictor")].starts_with("ESPM") {
            assert!(
                r[col("largest_knob_change_percent")].parse::<f64>().is_ok(),
                "{r:?}"
            );
        }
    }
    // one run's numbers are those of its forces.json
    let run = &rows[0][0];
    let of = |pred: &str, from: &str| {
        rows.iter()
            .find(|r| &r[0] == run && r[col("predictor")] == pred && r[col("phi_from")] == from)
            .unwrap_or_else(|| panic!("{pred} {from}"))
    };
    let num = |r: &Vec<String>, c: &str| r[col(c)].parse::<f64>().unwrap();
    let espm = of("ESPM paper", "measured");
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join(&espm[col("forces_json")])).unwrap(),
    )
    .unwrap();
    assert!(close(num(espm, "fx"), json_number(&json, &["espm", "fx"])));
    assert!(close(num(espm, "fy"), json_number(&json, &["espm", "fy"])));
    assert!(close(
        num(espm, "phi_deg"),
        json_number(&json, &["settings", "phi_deg"])
    ));
    let mckyes = of("McKyes", "measured");
    assert!(close(
        num(mckyes, "fx"),
        json_number(&json, &["predictors", "mckyes", "per_width", "fx"])
    ));
    let rft = of("RFT", "measured");
    assert!(close(
        num(rft, "fy"),
        json_number(&json, &["predictors", "rft", "per_width", "fy"])
    ));
    let dem = of("DEM total", "");
    assert!(close(num(dem, "fx"), json_number(&json, &["dem", "fx"])));
    assert!(close(
        num(dem, "fy_stderr"),
        json_number(&json, &["dem", "fy_stderr"])
    ));
    let front = of("DEM front", "");
    assert!(close(
        num(front, "fx"),
        json_number(&json, &["dem", "front", "fx"])
    ));
    let back = of("DEM back", "");
    assert!(close(
        num(back, "fy"),
        json_number(&json, &["dem", "back", "fy"])
    ));
    // the ESPM line's deviation from the DEM is its own numbers'
    let dev = 100.0 * (num(espm, "fx") - num(dem, "fx")) / num(dem, "fx");
    assert!((num(espm, "fx_vs_dem_percent") - dev).abs() < 1e-9 * dev.abs().max(1.0));
    // the sensitivity variants are in forces.json
    assert!(
        json["sensitivity"]
            .as_array()
            .is_some_and(|v| !v.is_empty())
    );

    let readme = std::fs::read_to_string(out.join("README.md")).unwrap();
    for section in [
        "## Targets",
        "## The table",
        "## φ measured",
        "## Left out",
        "## Commands",
    ] {
        assert!(readme.contains(section), "{section}\n{readme}");
    }
    assert!(
        readme.contains("every run of the plan was measured"),
        "{readme}"
    );
    assert!(readme.contains("espm-post validate --quick"), "{readme}");
    let table_rows = readme
        .lines()
        .filter(|l| l.starts_with("| μ 0.3, v_c"))
        .count();
    assert_eq!(table_rows, rows.len());
    for png in [
        "fx_vc_builtin_mu0p3.png",
        "fy_vc_builtin_mu0p3.png",
        "espm_vs_dem.png",
    ] {
        assert!(out.join(png).is_file(), "{png}");
        assert!(readme.contains(png), "{png}");
    }

    // --table-only writes the same table again from the runs' case.json, measuring nothing
    let csv = std::fs::read_to_string(out.join("validation.csv")).unwrap();
    std::fs::remove_file(out.join("validation.csv")).unwrap();
    let o = espm_post()
        .args(["validate", "--quick", "--table-only", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .lines()
            .all(|l| !l.starts_with('['))
    );
    assert_eq!(
        std::fs::read_to_string(out.join("validation.csv")).unwrap(),
        csv
    );
    assert_eq!(
        std::fs::read_to_string(out.join("README.md")).unwrap(),
        readme
    );
}

#[test]
fn filters_that_leave_no_run_are_refused() {
    let out = out_dir("validate-none");
    let o = espm_post()
        .args(["validate", "--quick", "--speeds", "3", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--speeds") && err.contains("no run"), "{err}");
    assert!(!out.exists());
}
