//! The method at its extremes, on the committed LIGGGHTS fixture: φ near and past the
//! singular 42.2° of (5.6) (40°, 42°, 44°), h = 0.25 and 1, spar none and 1.2, for both
//! methods. Each run either reports a finite force, with a warning that names the size of the
//! pressure's step-doubling error wherever it is 5% or more, or is refused with a non-zero exit
//! and a message that says why, leaving no `forces.json` behind. Never a panic, never a
//! non-finite number.
//!
//! The speed extremes (v_c = 0.1 and 20) need DEM runs of their own; they are not covered
//! here.

mod util;

use serde_json::Value;
use util::{espm_post, repo, text};

/// How one extreme run ended.
enum Outcome {
    Force {
        warnings: Vec<String>,
        /// `settings.step_error`: the pressure's step-doubling error, relative.
        step_error: f64,
    },
    Refused {
        message: String,
    },
}

fn run(args: &[&str]) -> Outcome {
    let out = tempfile::tempdir().unwrap();
    let dir = repo("fixtures/liggghts/plough_small");
    let mut all = vec![dir.to_str().unwrap(), "--out", out.path().to_str().unwrap()];
    all.extend_from_slice(args);
    let o = espm_post(&all);
    let said = text(&o);
    assert!(!said.contains("panicked"), "{args:?} panicked:\n{said}");
    let forces = out.path().join("forces.json");
    if !o.status.success() {
        assert!(!forces.exists(), "{args:?}: refused but wrote forces.json");
        return Outcome::Refused { message: said };
    }
    let json: Value = serde_json::from_str(&std::fs::read_to_string(&forces).unwrap()).unwrap();
    for key in ["fx", "fy", "fn", "ft"] {
        let v = json["espm"][key].as_f64();
        assert!(
            v.is_some_and(f64::is_finite),
            "{args:?}: espm.{key} = {v:?}"
        );
    }
    let warnings = json["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap().to_string())
        .collect();
    let step_error = json["settings"]["step_error"].as_f64().unwrap();
    Outcome::Force {
        warnings,
        step_error,
    }
}

/// The step-doubling error the warnings name, in percent (0 when none is named).
fn step_error_percent(warnings: &[String]) -> f64 {
    warnings
        .iter()
        .filter(|w| w.contains("step doubling"))
        .filter_map(|w| {
            let at = w.find("reaches ")? + "reaches ".len();
            w[at..].split('%').next()?.trim().parse::<f64>().ok()
        })
        .fold(0.0, f64::max)
}

/// A run with a force must say how uncertain its pressure is when that is 5% or more; a
/// refused one must give its reason.
fn check(args: &[&str], reason: &str) {
    for method in ["paper", "no-slip-face", "robust"] {
        let mut all = args.to_vec();
        all.extend_from_slice(&["--method", method]);
        match run(&all) {
            Outcome::Force {
                warnings,
                step_error,
            } => {
                if step_error >= 0.05 {
                    let named = step_error_percent(&warnings);
                    assert!(
                        (named - 100.0 * step_error).abs() < 0.1,
                        "{all:?}: step-doubling error {step_error}, warned {named}%: {warnings:?}"
                    );
                }
            }
            Outcome::Refused { message } => {
                assert!(
                    message.contains(reason),
                    "{all:?}: refused without `{reason}`:\n{message}"
                );
            }
        }
    }
}

#[test]
fn phi_near_and_past_the_singular_angle() {
    for phi in ["40", "42", "44"] {
        check(&["--phi", phi], "diverges");
    }
}

/// φ = 40° is a regime where (5.6) is near-singular: the run must warn of it.
#[test]
fn phi_40_warns_that_the_pressure_equation_is_near_singular() {
    match run(&["--phi", "40"]) {
        Outcome::Force { warnings, .. } => {
            assert!(
                warnings.iter().any(|w| w.contains("near-singular")),
                "{warnings:?}"
            );
            assert!(step_error_percent(&warnings) >= 5.0, "{warnings:?}");
        }
        Outcome::Refused { message } => assert!(message.contains("diverges"), "{message}"),
    }
}

#[test]
fn finest_and_coarsest_grids() {
    for h in ["0.25", "1"] {
        check(&["--grid", h], "grid");
    }
}

#[test]
fn no_smoothing_and_the_stiffest_spline() {
    for spar in ["none", "1.2"] {
        check(&["--spar", spar], "spar");
    }
}
