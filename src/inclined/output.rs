//! What the Appendix B check writes. Per θ, in `DIR/thetaNN/`: `inclined.csv` (z; ESPM's P
//! and τ; the DEM's, with their kinetic parts; ESPM/DEM − 1; (B 1); the DEM's weight W cos θ
//! and W sin θ; u and φ), `inclined.png` / `.svg` (P(z) and τ(z): ESPM, the DEM, (B 1); like
//! Fig. 25) and `inclined_profiles.png` / `.svg` (u and φ, like Fig. 24). In `DIR`:
//! `inclined.csv` and `inclined.md` (one row per θ), `inclined.json` (everything) and
//! `inclined_errors.png` / `.svg` (the relative error profiles at every θ).

use super::check::ThetaRun;
use super::compare::TOLERANCE;
use crate::plot::{Labels, Series, lines};
use crate::studies::table::{Cell, Table};
use std::path::{Path, PathBuf};

/// The directory of the run at `theta_deg` under `out`.
pub fn theta_dir(out: &Path, theta_deg: f64) -> PathBuf {
    out.join(format!("theta{theta_deg}"))
}

/// A finite value, or an empty cell.
fn finite(v: f64) -> Cell {
    Cell::from(v.is_finite().then_some(v))
}

/// The per-row table of one θ.
fn profile_table(r: &ThetaRun) -> Table {
    let mut t = Table::new(&[
        "z",
        "P_espm",
        "tau_espm",
        "P_dem",
        "tau_dem",
        "P_dem_kinetic",
        "tau_dem_kinetic",
        "P_error",
        "tau_error",
        "P_B1",
        "tau_B1",
        "P_weight",
        "tau_weight",
        "u",
        "phi",
    ]);
    let (c, e, d) = (&r.comparison, &r.espm, &r.dem);
    let theta = r.theta_deg.to_radians();
    for (row, &z) in c.z.iter().enumerate() {
        let Some(i) = e.z.iter().position(|v| *v == z) else {
            continue;
        };
        let j = (z / d.dz).round() as usize;
        t.push(vec![
            z.into(),
            finite(e.normal[i]),
            finite(e.shear[i]),
            d.normal[j].into(),
            d.shear[j].into(),
            d.normal_kinetic[j].into(),
            d.shear_kinetic[j].into(),
            finite(c.normal_error[row]),
            finite(c.shear_error[row]),
            e.normal_exact[i].into(),
            e.shear_exact[i].into(),
            (d.weight[j] * theta.cos()).into(),
            (d.weight[j] * theta.sin()).into(),
            finite(e.u[i]),
            e.solid_fraction[i].into(),
        ]);
    }
    t
}

/// The summary table, one row per θ.
pub fn summary_table(runs: &[ThetaRun]) -> Table {
    let mut t = Table::new(&[
        "theta_deg",
        "phi_deg",
        "grains",
        "h",
        "phi_b",
        "steady",
        "ke_drift",
        "halves_P",
        "halves_tau",
        "P_rms_error",
        "P_max_error",
        "tau_rms_error",
        "tau_max_error",
        "dem_tau_over_P",
        "tan_theta",
        "espm_tau_over_P",
        "dem_balance_P",
        "dem_balance_tau",
        "kinetic_share_P",
        "agree",
    ]);
    for r in runs {
        let b = &r.comparison.bulk;
        t.push(vec![
            r.theta_deg.into(),
            r.comparison.phi_deg.into(),
            r.grains.into(),
            r.espm.h.into(),
            r.espm.phi_b.into(),
            r.steadiness.steady.into(),
            r.steadiness.drift.into(),
            b.halves_normal.into(),
            b.halves_shear.into(),
            b.normal_rms.into(),
            b.normal_max.into(),
            b.shear_rms.into(),
            b.shear_max.into(),
            b.dem_ratio.into(),
            b.tan_theta.into(),
            r.comparison.espm_ratio.into(),
            b.balance_normal.into(),
            b.balance_shear.into(),
            b.kinetic_normal.into(),
            r.comparison.agrees().into(),
        ]);
    }
    t
}

fn series(label: &str, z: &[f64], y: &[f64], markers_only: bool) -> Series {
    Series {
        label: label.to_string(),
        points: z
            .iter()
            .zip(y)
            .filter(|(_, v)| v.is_finite())
            .map(|(z, v)| (*z, *v))
            .collect(),
        errors: None,
        markers_only,
    }
}

/// Writes one θ's table and plots into `dir`.
pub fn write_theta(dir: &Path, r: &ThetaRun) -> anyhow::Result<()> {
    profile_table(r).write_csv(&dir.join("inclined.csv"))?;
    let (c, e) = (&r.comparison, &r.espm);
    let labels = Labels {
        title: format!(
            "Inclined plane, θ = {}°: ESPM (φ = {:.2}°) against the DEM, h = {:.1}, φ_b = {:.3}",
            r.theta_deg, c.phi_deg, e.h, e.phi_b
        ),
        x: "z, height above the base (large grain diameters)".into(),
        y: "stress (ρ_p g d_large)".into(),
    };
    lines(
        &dir.join("inclined"),
        &labels,
        &[
            series("P, DEM (contacts + kinetic)", &c.z, &c.dem_normal, false),
            series("τ, DEM (contacts + kinetic)", &c.z, &c.dem_shear, false),
            series("P, ESPM", &c.z, &c.espm_normal, true),
            series("τ, ESPM", &c.z, &c.espm_shear, true),
            series("P = ρ g cos θ (h − z) (B 1)", &e.z, &e.normal_exact, false),
            series("τ = ρ g sin θ (h − z) (B 1)", &e.z, &e.shear_exact, false),
        ],
    )?;
    let labels = Labels {
        title: format!(
            "Inclined plane, θ = {}°: velocity and solid fraction profiles",
            r.theta_deg
        ),
        x: "z, height above the base (large grain diameters)".into(),
        y: "u (√(g d_large)); φ × 10".into(),
    };
    let phi10: Vec<f64> = e.solid_fraction.iter().map(|p| 10.0 * p).collect();
    lines(
        &dir.join("inclined_profiles"),
        &labels,
        &[
            series("u, down-slope velocity", &e.z, &e.u, false),
            series("φ × 10, solid fraction", &e.z, &phi10, true),
        ],
    )?;
    Ok(())
}

/// Writes the summary of every θ into `out`; `phi_source` says where φ came from.
pub fn write_summary(out: &Path, runs: &[ThetaRun], phi_source: &str) -> anyhow::Result<()> {
    let table = summary_table(runs);
    table.write_csv(&out.join("inclined.csv"))?;
    let md = format!(
        "# Inclined plane (App. B): ESPM against the DEM's own stresses\n\nφ: {phi_source}. \
         Errors are ESPM/DEM − 1 over 0.1 h ≤ z ≤ 0.9 h; ESPM agrees when the rms of both P \
         and τ is within {:.0}%.\n\n{}",
        100.0 * TOLERANCE,
        table.to_markdown()?
    );
    crate::util::fs::write_atomic(&out.join("inclined.md"), md.as_bytes())?;
    let json = serde_json::json!({ "phi_source": phi_source, "runs": runs });
    crate::util::fs::write_atomic(
        &out.join("inclined.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    let mut err = Vec::new();
    for r in runs {
        let c = &r.comparison;
        let bulk: Vec<usize> = (0..c.z.len())
            .filter(|&i| c.z[i] >= c.bulk.z_lo && c.z[i] <= c.bulk.z_hi)
            .collect();
        let pick =
            |v: &[f64]| -> (Vec<f64>, Vec<f64>) { bulk.iter().map(|&i| (c.z[i], v[i])).unzip() };
        let (z, p) = pick(&c.normal_error);
        err.push(series(&format!("P, θ = {}°", r.theta_deg), &z, &p, false));
        let (z, t) = pick(&c.shear_error);
        err.push(series(&format!("τ, θ = {}°", r.theta_deg), &z, &t, true));
    }
    let labels = Labels {
        title: format!(
            "Inclined plane: ESPM/DEM − 1 over the bulk, φ = {:.2}°",
            runs.first().map_or(f64::NAN, |r| r.comparison.phi_deg)
        ),
        x: "z, height above the base (large grain diameters)".into(),
        y: "relative error ESPM/DEM − 1".into(),
    };
    lines(&out.join("inclined_errors"), &labels, &err)?;
    Ok(())
}
