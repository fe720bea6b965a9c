//! The validation plots: per engine and μ, F_x and F_y against v_c with every predictor (the
//! first seed; the DEM total with its standard error), and ESPM (φ measured, every method)
//! against the DEM total with the 1:1 line. A line reaching past ten times the DEM total's
//! largest |F| is left off the plot against v_c and named in its title (it is in the CSV).
//! PNG only (the SVG copies are removed).

use super::measure::{Kind, Line, phi_word};
use super::table::Row;
use crate::plot::{Labels, Series, lines};
use crate::studies::short;
use std::path::{Path, PathBuf};

/// A line's name in a legend: predictor and φ's source for ESPM.
fn legend(l: &Line) -> String {
    match (l.kind == Kind::Espm, l.phi_from) {
        (true, Some(f)) => format!("{} (φ {})", l.predictor, phi_word(f)),
        _ => l.predictor.clone(),
    }
}

/// Writes `stem.png` (dropping the SVG) and returns it.
fn png(stem: &Path, labels: &Labels, series: &[Series]) -> anyhow::Result<PathBuf> {
    for f in lines(stem, labels, series)? {
        if f.extension().is_some_and(|x| x == "svg") {
            std::fs::remove_file(&f)?;
        }
    }
    Ok(stem.with_extension("png"))
}

/// Every plot of `rows` into `dir`.
pub fn write(dir: &Path, rows: &[Row]) -> anyhow::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let mut groups: Vec<(&'static str, f64)> = Vec::new();
    for r in rows {
        let g = (r.result.case.engine.name(), r.result.case.mu);
        if !groups.contains(&g) {
            groups.push(g);
        }
    }
    for (engine, mu) in groups {
        let first: Vec<&Row> = rows
            .iter()
            .filter(|r| r.result.case.engine.name() == engine && r.result.case.mu == mu)
            .filter(|r| r.result.case.seed == 1)
            .collect();
        for (c, name) in [(0, "F_x"), (1, "F_y")] {
            // no dot in the stem: the plot's extension replaces what follows one
            let mu_name = short(mu).replace('.', "p");
            let stem = dir.join(format!("{}_vc_{engine}_mu{mu_name}", ["fx", "fy"][c]));
            let (series, off) = on_scale(against_speed(&first, c));
            let off = if off.is_empty() {
                String::new()
            } else {
                format!("; off scale, in the CSV: {}", off.join(", "))
            };
            let labels = Labels {
                title: format!("{name} against v_c ({engine}, μ = {}{off})", short(mu)),
                x: "ploughing speed v_c (LJ units)".into(),
                y: format!("{name} per unit width (LJ units)"),
            };
            out.push(png(&stem, &labels, &series)?);
        }
    }
    let labels = Labels {
        title: "ESPM (φ measured) against the direct DEM total".into(),
        x: "DEM force per unit width (LJ units)".into(),
        y: "ESPM force per unit width (LJ units)".into(),
    };
    out.push(png(&dir.join("espm_vs_dem"), &labels, &espm_vs_dem(rows))?);
    Ok(out)
}

/// How far beyond the DEM total's largest |F| a series may reach and stay on the plot.
const OFF_SCALE: f64 = 10.0;

/// The series within [`OFF_SCALE`] times the DEM total's largest |F|, and the names of those
/// left out (a diverging solve would flatten every other line).
fn on_scale(series: Vec<Series>) -> (Vec<Series>, Vec<String>) {
    let largest = |s: &Series| s.points.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
    let Some(dem) = series.iter().find(|s| s.label == "DEM total").map(largest) else {
        return (series, Vec::new());
    };
    let (keep, off): (Vec<Series>, Vec<Series>) = series
        .into_iter()
        .partition(|s| largest(s) <= OFF_SCALE * dem);
    (keep, off.into_iter().map(|s| s.label).collect())
}

/// One series per predictor: component `c` against v_c, sorted by speed.
fn against_speed(rows: &[&Row], c: usize) -> Vec<Series> {
    let mut series: Vec<Series> = Vec::new();
    for r in rows {
        let l = r.line;
        let (Some(fx), Some(fy)) = (l.fx, l.fy) else {
            continue;
        };
        let v = [fx, fy][c];
        let e = [l.fx_stderr, l.fy_stderr][c];
        let name = legend(l);
        let s = match series.iter_mut().find(|s| s.label == name) {
            Some(s) => s,
            None => {
                series.push(Series {
                    label: name,
                    points: Vec::new(),
                    errors: e.map(|_| Vec::new()),
                    markers_only: false,
                });
                series.last_mut().expect("just pushed")
            }
        };
        s.points.push((r.result.case.vc, v));
        if let (Some(errs), Some(e)) = (s.errors.as_mut(), e) {
            errs.push(e);
        }
    }
    for s in &mut series {
        let mut both: Vec<((f64, f64), f64)> = s
            .points
            .iter()
            .enumerate()
            .map(|(k, p)| (*p, s.errors.as_ref().map_or(0.0, |e| e[k])))
            .collect();
        both.sort_by(|a, b| a.0.0.total_cmp(&b.0.0));
        s.points = both.iter().map(|b| b.0).collect();
        if s.errors.is_some() {
            s.errors = Some(both.iter().map(|b| b.1).collect());
        }
    }
    series
}

/// Per ESPM method (φ measured), F_x and F_y against the DEM total's; and the 1:1 line.
fn espm_vs_dem(rows: &[Row]) -> Vec<Series> {
    let mut series: Vec<Series> = Vec::new();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for r in rows.iter().filter(|r| r.targeted()) {
        let dem = r
            .result
            .lines
            .iter()
            .find(|l| l.kind == Kind::Dem && l.predictor == "DEM total");
        let (Some(d), Some(fx), Some(fy)) = (dem, r.line.fx, r.line.fy) else {
            continue;
        };
        let (Some(dx), Some(dy)) = (d.fx, d.fy) else {
            continue;
        };
        for (name, p) in [("F_x", (dx, fx)), ("F_y", (dy, fy))] {
            let label = format!("{} {name}", r.line.predictor);
            lo = lo.min(p.0.min(p.1));
            hi = hi.max(p.0.max(p.1));
            match series.iter_mut().find(|s| s.label == label) {
                Some(s) => s.points.push(p),
                None => series.push(Series {
                    label,
                    points: vec![p],
                    errors: None,
                    markers_only: true,
                }),
            }
        }
    }
    if lo.is_finite() {
        series.push(Series {
            label: "1:1".into(),
            points: vec![(lo, lo), (hi, hi)],
            errors: None,
            markers_only: false,
        });
    }
    series
}
