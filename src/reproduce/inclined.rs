//! App. B: steady flow down an inclined plane (`inclined::check`): the built-in DEM at θ = 20°,
//! 22° and 24° (the embedded incline scene), ESPM with φ from `calibrate` on the incline's
//! grains (fixed independently of θ), against the DEM's own layered stresses. `--quick`: θ =
//! 22° on the small incline (`dem::small_incline_scene`) with the quick calibration, kept in
//! `DIR/beds`. Criteria (set before the run): φ_b within 0.02 of 0.76 at every θ reproduced,
//! within 0.05 partly; ESPM's P and τ within `compare::TOLERANCE` (rms over 0.1 h ≤ z ≤ 0.9 h)
//! of the DEM's at every θ reproduced, P alone partly.
//!
//! Outputs in `DIR/appB/`: those of `inclined::output` (per θ in `thetaNN/`, the dumps
//! removed; the summary `inclined.csv`, `inclined.md`, `inclined_errors.png`).

use super::{Ctx, Row, Verdict, num};
use crate::dem::{RunOptions, incline_scene, small_incline_scene};
use crate::inclined::check::{ThetaRun, resolve_phi, run_theta};
use crate::inclined::compare::TOLERANCE;
use crate::inclined::output::{theta_dir, write_summary, write_theta};
use anyhow::Context;
use std::path::Path;

/// The paper's bulk solid fraction (App. B, and Silbert et al. 2001's).
const PAPER_PHI_B: f64 = 0.76;

/// Runs App. B.
pub fn run(ctx: &Ctx, dir: &Path) -> anyhow::Result<Vec<Row>> {
    let (mut scene, thetas) = if ctx.quick {
        let mut s = small_incline_scene();
        s.dem.bed_cache = ctx.out.join("beds").to_string_lossy().to_string();
        (s, vec![22.0])
    } else {
        (incline_scene(), vec![20.0, 22.0, 24.0])
    };
    let phi_source = resolve_phi(&mut scene, ctx.quick)?;
    let mut runs = Vec::new();
    for &theta in &thetas {
        let tdir = theta_dir(dir, theta);
        let r = run_theta(&scene, theta, &tdir, &RunOptions::default())?;
        write_theta(&tdir, &r)?;
        let dumps = tdir.join("dumps");
        std::fs::remove_dir_all(&dumps).with_context(|| format!("removing {}", dumps.display()))?;
        runs.push(r);
    }
    write_summary(dir, &runs, &phi_source)?;
    let how = format!(
        "built-in DEM, embedded incline scene{} (x periodic over {}, h ≈ {}, rough base), θ = {}; \
         steady by the kinetic energy's window drift; the dumped period binned in the lab frame; \
         ESPM with φ = {:.2}° ({phi_source}); appB/inclined.csv",
        if ctx.quick {
            ", cut down (--quick)"
        } else {
            ""
        },
        scene.dem.bed_length,
        scene.dem.bed_height,
        list(&runs, |r| format!("{}°", r.theta_deg)),
        scene.espm.phi_deg
    );
    Ok(vec![phi_b_row(&runs, &how), stress_row(&runs, &how)])
}

/// `f` of every run, comma-separated.
fn list(runs: &[ThetaRun], f: impl Fn(&ThetaRun) -> String) -> String {
    runs.iter().map(f).collect::<Vec<_>>().join(", ")
}

/// The flows' steadiness, for the rows' reasons.
fn unsteady(runs: &[ThetaRun]) -> String {
    let bad: Vec<String> = runs
        .iter()
        .filter(|r| !r.steadiness.steady)
        .map(|r| format!("θ = {}° not steady", r.theta_deg))
        .collect();
    bad.join("; ")
}

fn phi_b_row(runs: &[ThetaRun], how: &str) -> Row {
    let off = |r: &ThetaRun| (r.espm.phi_b - PAPER_PHI_B).abs();
    let ok = runs.iter().all(|r| off(r) <= 0.02);
    let partly = runs.iter().all(|r| off(r) <= 0.05);
    Row {
        figure: "B".into(),
        statement: "the bulk volume fraction φ_b ≈ 0.76 (App. B, with Silbert et al. 2001)".into(),
        ours: list(runs, |r| {
            format!("θ = {}°: φ_b = {}", r.theta_deg, num(r.espm.phi_b))
        }),
        how: format!(
            "{how}; φ_b the mean solid fraction over the middle 60% of the depth; within 0.02 \
             reproduced, 0.05 partly"
        ),
        verdict: Verdict::of(ok, partly),
        reason: if ok {
            unsteady(runs)
        } else {
            join(&[
                format!(
                    "ours packs at {} (grains of four sizes 1–0.9–0.8–0.7, Silbert et al.'s L2 \
                     set in 2D; the paper does not give its size ratio); the cause is not isolated",
                    list(runs, |r| num(r.espm.phi_b))
                ),
                unsteady(runs),
            ])
        },
    }
}

/// The non-empty parts, joined by "; ".
fn join(parts: &[String]) -> String {
    parts
        .iter()
        .filter(|p| !p.is_empty())
        .cloned()
        .collect::<Vec<_>>()
        .join("; ")
}

fn stress_row(runs: &[ThetaRun], how: &str) -> Row {
    let ok = runs.iter().all(|r| r.comparison.agrees());
    let partly = runs
        .iter()
        .all(|r| r.comparison.bulk.normal_rms <= TOLERANCE);
    let ratio = runs.first().map_or(f64::NAN, |r| r.comparison.espm_ratio);
    Row {
        figure: "B".into(),
        statement: "ESPM's normal and shear stress agree quantitatively with the direct DEM's \
                    (Fig. 25)"
            .into(),
        ours: list(runs, |r| {
            let b = &r.comparison.bulk;
            format!(
                "θ = {}°: ESPM/DEM − 1 rms P {}, τ {} (DEM τ/P {})",
                r.theta_deg,
                num(b.normal_rms),
                num(b.shear_rms),
                num(b.dem_ratio)
            )
        }),
        how: format!(
            "{how}; the DEM's stresses per layer of the ESPM grid from the contact forces \
             (Love–Weber, branch shared among the layers it crosses) plus the kinetic part, \
             time-averaged over the dumped period; rms over 0.1 h ≤ z ≤ 0.9 h within {} \
             reproduced (P and τ), P alone partly",
            num(TOLERANCE)
        ),
        verdict: Verdict::of(ok, partly),
        reason: if ok {
            unsteady(runs)
        } else if partly {
            join(&[
                format!(
                    "ESPM's τ/P is k/√2 = {} at every θ (φ fixed by the grains' critical state \
                     in calibrate's slow shear, I = 0.01; --quick 0.02), while the steady flow's own momentum balance makes the DEM's \
                     τ/P = tan θ ({}): the rate-independent rheology (5.1–5.3) cannot follow the \
                     grains' rate dependence",
                    num(ratio),
                    list(runs, |r| num(r.comparison.bulk.tan_theta))
                ),
                unsteady(runs),
            ])
        } else {
            join(&[
                "ESPM's P misses the DEM's beyond the tolerance; the cause is not isolated".into(),
                unsteady(runs),
            ])
        },
    }
}
