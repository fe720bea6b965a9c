//! `reproduce --quick`: every figure of the registry writes its plot, its CSV of finite
//! numbers and its rows, and `README.md` holds the table with a row per figure and the
//! costs. Values are not checked (the quick scene is not the paper's scale).

use espm::dem::RunOptions;
use espm::reproduce::{FIGURES, Plan, Row, Verdict, reproduce};
use std::path::{Path, PathBuf};

fn out_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("reproduce-quick");
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Every number of a CSV's body is finite, and it has at least one row.
fn assert_finite_csv(path: &Path) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap_or_default();
    let mut rows = 0;
    for line in lines {
        rows += 1;
        for cell in line.split(',') {
            if let Ok(v) = cell.parse::<f64>() {
                assert!(
                    v.is_finite(),
                    "{}: {cell} in `{line}` ({header})",
                    path.display()
                );
            }
        }
    }
    assert!(rows > 0, "{}: no rows", path.display());
}

#[test]
fn the_quick_set_writes_every_figure_and_the_table() {
    let out = out_dir();
    let plan = Plan {
        figures: Vec::new(),
        out: out.clone(),
        quick: true,
        opts: RunOptions::default(),
    };
    let done = reproduce(&plan).unwrap();
    assert_eq!(done.outcomes.len(), FIGURES.len());
    for (o, fig) in done.outcomes.iter().zip(FIGURES) {
        assert!(!o.rows.is_empty(), "{}", fig.id);
        for r in &o.rows {
            assert!(
                r.verdict != Verdict::NotYetRun || !r.reason.starts_with("failed"),
                "figure {}: {}",
                fig.id,
                r.reason
            );
            assert!(
                !r.ours.contains("NaN") && !r.ours.contains("inf"),
                "{}: {}",
                fig.id,
                r.ours
            );
        }
        let csvs: Vec<&String> = o.files.iter().filter(|f| f.ends_with(".csv")).collect();
        let pngs = o.files.iter().filter(|f| f.ends_with(".png")).count();
        assert!(
            !csvs.is_empty() && pngs > 0,
            "figure {}: {:?}",
            fig.id,
            o.files
        );
        for f in csvs {
            assert_finite_csv(&out.join(f));
        }
        assert!(o.cost.wall > 0.0 && o.cost.cpu.is_finite());
        assert!(out.join(fig.dir).join("outcome.json").exists());
    }
    let readme = std::fs::read_to_string(&done.readme).unwrap();
    assert!(readme.contains("| fig. | paper's statement | ours | how measured | verdict |"));
    for r in done.outcomes.iter().flat_map(|o| &o.rows) {
        assert!(
            readme.contains(&format!("\n| {} |", r.figure)),
            "no row for {}",
            r.figure
        );
    }
    // App. B is a check of its own now (ESPM against the DEM's stresses), with a verdict
    let app_b = readme
        .lines()
        .find(|l| l.starts_with("| B |"))
        .expect("an App. B row");
    let verdict = app_b
        .trim_end_matches('|')
        .rsplit('|')
        .next()
        .unwrap()
        .trim();
    assert!(
        ["reproduced", "partly", "not reproduced"]
            .iter()
            .any(|v| verdict.starts_with(v)),
        "{app_b}"
    );
    assert!(readme.contains("This invocation: CPU"));
    assert!(out.join("runs.md").exists());
    // The built-in DEM writes the grains' pressure, so Fig. 16 also checks §5.2.1's
    // lithostatic rigid region at X_b, with a number.
    let fig16: Vec<&Row> = done
        .outcomes
        .iter()
        .flat_map(|o| &o.rows)
        .filter(|r| r.figure == "16")
        .collect();
    let rigid = fig16
        .iter()
        .find(|r| r.statement.contains("rigid region is lithostatic"))
        .expect("Fig. 16's row of the rigid region");
    let median: f64 = rigid
        .ours
        .split("median ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(median.is_finite() && median > 0.0, "{}", rigid.ours);
}

#[test]
fn an_unknown_figure_is_an_error_naming_it() {
    let plan = Plan {
        figures: vec!["99".into()],
        out: Path::new(env!("CARGO_TARGET_TMPDIR")).join("reproduce-bad"),
        quick: true,
        opts: RunOptions::default(),
    };
    let e = reproduce(&plan).unwrap_err().to_string();
    assert!(e.contains("`99`") && e.contains("14"), "{e}");
}
