//! R's own `smooth.spline` numbers (`fixtures/smooth_spline/p*.json`, made by R 4.2.2; schema
//! in its README) against `espm::smooth::SmoothingSpline`. Tolerance: |Δ| ≤ 1e-8·max(1, |R|)
//! for spar ≤ 1, 1e-6 above (those fits are ill-conditioned). Run with `--nocapture` to see the
//! worst agreement per case.

use std::path::{Path, PathBuf};

use espm::smooth::SmoothingSpline;
use serde_json::Value;

fn cases() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/smooth_spline");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("fixtures/smooth_spline")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    files
}

fn numbers(case: &Value, key: &str) -> Vec<f64> {
    match &case[key] {
        Value::Array(v) => v.iter().map(|x| x.as_f64().expect(key)).collect(),
        v => vec![v.as_f64().unwrap_or_else(|| panic!("{key}: not a number"))],
    }
}

/// Largest |ours − R| / max(1, |R|) over a quantity.
fn worst(ours: &[f64], theirs: &[f64], what: &str) -> f64 {
    assert_eq!(ours.len(), theirs.len(), "{what}: length");
    ours.iter()
        .zip(theirs)
        .map(|(a, b)| (a - b).abs() / b.abs().max(1.0))
        .fold(0.0, f64::max)
}

#[test]
fn every_r_reference_case_agrees() {
    let files = cases();
    assert!(
        files.len() >= 16,
        "expected the 16 reference cases, found {}",
        files.len()
    );
    for path in files {
        let case: Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let name = case["name"].as_str().unwrap();
        let (x, y) = (numbers(&case, "x"), numbers(&case, "y"));
        let w = case["w"].is_array().then(|| numbers(&case, "w"));
        let spar = case["spar"].as_f64().unwrap();
        let all_knots = case["all_knots"].as_bool().unwrap();
        let fit = SmoothingSpline::fit(&x, &y, w.as_deref(), spar, all_knots).unwrap();
        let at = |xs: &[f64], d| xs.iter().map(|&x| fit.predict(x, d)).collect::<Vec<_>>();
        let x_eval = numbers(&case, "x_eval");
        let checks = [
            ("ux", fit.ux().to_vec()),
            ("fitted", fit.fitted().to_vec()),
            ("pred_at_x", at(&x, 0)),
            ("deriv1_at_x", at(&x, 1)),
            ("deriv2_at_x", at(&x, 2)),
            ("pred_at_x_eval", at(&x_eval, 0)),
            ("deriv1_at_x_eval", at(&x_eval, 1)),
            ("lambda", vec![fit.lambda()]),
            ("ratio", vec![fit.ratio()]),
            ("knot", fit.knots().to_vec()),
            ("coef", fit.coef().to_vec()),
            ("lev", fit.leverages().to_vec()),
            ("df", vec![fit.df()]),
        ];
        let tol = if spar <= 1.0 { 1e-8 } else { 1e-6 };
        let mut report = Vec::new();
        let mut overall: f64 = 0.0;
        for (key, ours) in &checks {
            let e = worst(ours, &numbers(&case, key), key);
            assert!(e <= tol, "{name}: {key} off by {e:.3e} (tolerance {tol:e})");
            overall = overall.max(e);
            report.push(format!("{key} {e:.1e}"));
        }
        assert_eq!(
            fit.knots().len(),
            case["nk"].as_u64().unwrap() as usize + 4,
            "{name}: nk"
        );
        println!("{name}: worst {overall:.2e} ({})", report.join(", "));
    }
}
