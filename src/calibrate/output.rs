//! The files of a calibration: `calibrate.csv` and `calibrate.md` (one row per confining
//! pressure: peak and critical state), `calibrate.json` (everything, histories included),
//! `history.csv` (every test's history) and the plots: the stress ratio t/s and τ/σ_n against
//! the shear strain (`stress_strain`), the solid fraction against strain (`dilatancy`), and the
//! Mohr–Coulomb envelope (`envelope`).

use super::Calibration;
use crate::plot::{self, Labels, Series};
use crate::studies::table::{Cell, Table};
use crate::util::fs::write_atomic;
use std::path::{Path, PathBuf};

/// The per-pressure table.
pub fn table(cal: &Calibration) -> Table {
    let mut t = Table::new(&[
        "sigma_n",
        "grains",
        "inertial",
        "peak_phi_deg",
        "peak_tau_over_sigma",
        "cs_phi_deg",
        "cs_phi_stderr_deg",
        "cs_tau_over_sigma",
        "cs_sigma_yx_over_sigma",
        "cs_wall_tau_over_sigma",
        "cs_s",
        "cs_t",
        "cs_solid_fraction",
    ]);
    for r in &cal.tests {
        let c = &r.critical;
        t.push(vec![
            r.run.pressure.into(),
            r.run.grains.into(),
            c.inertial.into(),
            r.peak.map(|p| p.phi_deg).into(),
            r.peak.map(|p| p.shear_ratio).into(),
            c.phi_deg.into(),
            c.phi_stderr_deg.into(),
            c.shear_ratio.into(),
            c.vertical_ratio.into(),
            c.wall_ratio.into(),
            c.s.into(),
            c.t.into(),
            c.solid_fraction.into(),
        ]);
    }
    t
}

/// The summary lines (the envelopes and the φ used), as markdown.
pub fn summary(cal: &Calibration) -> String {
    let env = |name: &str, e: &super::Envelope| {
        format!(
            "- {name}: φ = {:.2} ± {:.2}°, cohesion c = {:.4} ± {:.4} ({} pressures)\n",
            e.phi_deg, e.phi_stderr_deg, e.cohesion, e.cohesion_stderr, e.circles
        )
    };
    let mut s =
        String::from("Mohr–Coulomb envelopes t = s sin φ + c cos φ over the pressures:\n\n");
    s.push_str(&env("critical state", &cal.critical));
    if let Some(p) = &cal.peak {
        s.push_str(&env("peak", p));
    }
    s.push_str(&format!(
        "\nphi_deg = {:.2}: eq. 5.3's φ whose isochoric stress ratio k/√2 is sin φ_cs \
         (the critical state: what a flowing region is in)\n",
        cal.phi_deg
    ));
    if let Some(r) = &cal.repose {
        s.push_str(&format!(
            "\nangle of repose (collapsed column, a line fitted to the surface): {:.2} ± {:.2}° \
             ({} surface points)\n",
            r.angle_deg, r.angle_stderr_deg, r.points
        ));
    }
    s
}

/// Every test's history as CSV.
fn history(cal: &Calibration) -> Table {
    let mut t = Table::new(&[
        "sigma_n",
        "strain",
        "sigma_xx",
        "sigma_xy",
        "sigma_yx",
        "sigma_yy",
        "wall_xy",
        "wall_yy",
        "height",
        "solid_fraction",
        "t_over_s",
    ]);
    for r in &cal.tests {
        for h in &r.run.history {
            let s = h.stress();
            let row: Vec<Cell> = vec![
                r.run.pressure.into(),
                h.strain.into(),
                s.xx.into(),
                s.xy.into(),
                s.yx.into(),
                s.yy.into(),
                h.wall_xy.into(),
                h.wall_yy.into(),
                h.height.into(),
                h.solid_fraction.into(),
                s.sin_phi().into(),
            ];
            t.push(row);
        }
    }
    t
}

/// Writes the calibration's files into `dir` (created). Returns the paths written.
pub fn write(dir: &Path, title: &str, cal: &Calibration) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut out = Vec::new();
    let t = table(cal);
    let csv = dir.join("calibrate.csv");
    t.write_csv(&csv)?;
    out.push(csv);
    let md = dir.join("calibrate.md");
    let text = format!("# {title}\n\n{}\n{}", t.to_markdown()?, summary(cal));
    write_atomic(&md, text.as_bytes())?;
    out.push(md);
    let json = dir.join("calibrate.json");
    write_atomic(&json, serde_json::to_string_pretty(cal)?.as_bytes())?;
    out.push(json);
    let hist = dir.join("history.csv");
    history(cal).write_csv(&hist)?;
    out.push(hist);
    out.extend(plots(dir, title, cal)?);
    Ok(out)
}

fn series(cal: &Calibration, f: &dyn Fn(&super::shear::ShearSample) -> f64) -> Vec<Series> {
    cal.tests
        .iter()
        .map(|r| {
            let points = r.run.history.iter().map(|h| (h.strain, f(h))).collect();
            Series::line(format!("σ_n = {}", r.run.pressure), points)
        })
        .collect()
}

fn plots(dir: &Path, title: &str, cal: &Calibration) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    // A line chart `DIR/NAME.{png,svg}`: the title after the calibration's, the axes' labels.
    let mut chart = |name: &str, what: &str, (x, y): (&str, &str), series: &[Series]| {
        let labels = Labels {
            title: format!("{title}: {what}"),
            x: x.into(),
            y: y.into(),
        };
        plot::lines(&dir.join(name), &labels, series).map(|files| out.extend(files))
    };
    let mut ratio = series(cal, &|h| h.stress().sin_phi());
    ratio.extend(
        series(cal, &|h| h.stress().shear_ratio())
            .into_iter()
            .map(|mut s| {
                s.label = format!("τ/σ_n, {}", s.label);
                s.markers_only = true;
                s
            }),
    );
    chart(
        "stress_strain",
        "stress ratio (lines t/s = sin φ_mob, dots τ/σ_n)",
        ("shear strain γ", "stress ratio"),
        &ratio,
    )?;
    chart(
        "dilatancy",
        "solid fraction",
        ("shear strain γ", "solid fraction"),
        &series(cal, &|h| h.solid_fraction),
    )?;
    let points: Vec<(f64, f64)> = cal
        .tests
        .iter()
        .map(|r| (r.critical.s, r.critical.t))
        .collect();
    let smax = points.iter().map(|p| p.0).fold(0.0, f64::max) * 1.1;
    let (sin, c) = (
        cal.critical.phi_deg.to_radians().sin(),
        cal.critical.cohesion,
    );
    let cos = cal.critical.phi_deg.to_radians().cos();
    let mut env = vec![
        Series {
            label: "critical state (s, t)".into(),
            points,
            errors: Some(
                cal.tests
                    .iter()
                    .map(|r| r.critical.s * r.critical.phi_stderr_deg.to_radians())
                    .collect(),
            ),
            markers_only: true,
        },
        Series::line(
            format!("fit: φ_cs = {:.2}°, c = {:.3}", cal.critical.phi_deg, c),
            vec![(0.0, c * cos), (smax, c * cos + smax * sin)],
        ),
    ];
    if let Some(p) = &cal.peak {
        let pts: Vec<(f64, f64)> = cal
            .tests
            .iter()
            .filter_map(|r| r.peak.map(|q| (q.s, q.t)))
            .collect();
        let (ps, pc) = (
            p.phi_deg.to_radians().sin(),
            p.cohesion * p.phi_deg.to_radians().cos(),
        );
        env.push(Series {
            label: "peak (s, t)".into(),
            points: pts,
            errors: None,
            markers_only: true,
        });
        env.push(Series::line(
            format!("fit: φ_peak = {:.2}°", p.phi_deg),
            vec![(0.0, pc), (smax, pc + smax * ps)],
        ));
    }
    chart(
        "envelope",
        "Mohr–Coulomb envelope",
        ("s = −(σxx + σyy)/2", "t (radius of Mohr's circle)"),
        &env,
    )?;
    Ok(out)
}
