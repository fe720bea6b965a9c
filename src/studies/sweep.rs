//! `sweep`: forces against the ploughing speed (paper Fig. 17, ψ of Fig. 18). One built-in
//! DEM run per speed (`runs/vcV/`, same travel, the dump interval scaled so that v_c Δt_dump
//! stays the base scene's; the settled bed is shared), the ESPM pipeline with developing
//! windows on each (`runs/vcV/espm/`), and the direct DEM force over the same windows.
//!
//! Outputs in OUT: `sweep.csv` (one row per speed: ESPM and DEM F_x, F_y, F_N, F_T, each the
//! mean over time windows with their standard deviation as `_spread`; ψ and δ of eq. 6.1 and
//! the ESPM forces with φ = ψ and φ = δ, left empty where that angle exceeds 42.2° (k > √2:
//! the rheology turns tensile and the pressure ODE singular), the number of the kinetics'
//! warnings with φ = δ; the run's CPU seconds),
//! `sweep.md`, and
//! `sweep.png`/`.svg` (F_x and F_y against v_c, error bars the spread over windows, with
//! v_c = √(2gH) marked, §6.1.1). [`slope_change`] measures the slope of a force below and
//! above that speed.

use super::post::{self, Averaging, Forces};
use super::psi::{PsiVariant, psi_variants};
use super::runs::{RunRecord, announce, ensure_run, run_dir};
use super::table::{Cell, Table};
use super::variant::{Variant, vary};
use super::{StudyError, short};
use crate::dem::RunOptions;
use crate::kinetics::rheology::phi_tensile_deg;
use crate::plot::{Labels, Series, lines};
use crate::scene::Scene;
use crate::util::fs::write_atomic;
use std::path::PathBuf;

/// A validated sweep.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    pub scene: Scene,
    pub speeds: Vec<f64>,
    pub out: PathBuf,
    pub opts: RunOptions,
    pub avg: Averaging,
}

/// One speed of the sweep.
#[derive(Debug, Clone)]
pub struct SweepRow {
    pub speed: f64,
    pub run: RunRecord,
    pub post_cpu: f64,
    /// The direct DEM force, kept when the kinetics refuse the scene's φ at this speed.
    pub dem: Option<Forces>,
    /// φ of the scene, ψ and δ (eq. 6.1) with their forces; the first is the plain run. When
    /// the kinetics refuse the scene's φ, that one alone, without forces, with the reason.
    pub variants: Vec<PsiVariant>,
}

impl SweepRow {
    /// ESPM's forces at the scene's φ, `None` where the kinetics refused them.
    pub fn espm(&self) -> Option<&Forces> {
        PsiVariant::base_forces(&self.variants).map(|f| &f.espm)
    }
}

/// What a sweep wrote.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub rows: Vec<SweepRow>,
    pub table: Table,
    /// √(2gH), where §6.1.1 expects the forces' slope to change.
    pub v_star: f64,
    pub outputs: Vec<PathBuf>,
}

/// Runs the sweep.
pub fn sweep(plan: &SweepPlan) -> anyhow::Result<Sweep> {
    if plan.speeds.len() < 2 {
        return Err(StudyError::TooFew {
            what: "--speeds".into(),
            min: 2,
            got: plan.speeds.len(),
        }
        .into());
    }
    let mut speeds = plan.speeds.clone();
    speeds.sort_by(f64::total_cmp);
    speeds.dedup();
    let mut rows = Vec::new();
    for (k, &v) in speeds.iter().enumerate() {
        let label = format!("vc{}", short(v));
        let scene = vary(&plan.scene, &Variant::speed(v), &label)?;
        announce(&plan.opts, k, speeds.len(), &format!("v_c = {}", short(v)));
        let dir = run_dir(&plan.out, &label);
        let run = ensure_run(&label, &scene, &dir, &plan.opts)?;
        let dump = post::open(&dir, &scene, scene.espm.grid, &plan.avg)?;
        let dem = post::ForceSummary::dem_of(&dump, scene.plough.angle_deg);
        // A speed whose kinetics diverge keeps its DEM force and says why ESPM has none.
        let (variants, solve_cpu) = match post::solve(&dump, &scene) {
            Ok((solved, forces)) => {
                solved.write(&dir.join("espm"), &scene)?;
                (psi_variants(&dump, &scene, &forces)?, solved.cost.cpu)
            }
            Err(e) => {
                let phi = scene.espm.phi_deg;
                let why = format!(
                    "v_c = {}: kinetics with φ = {phi}° refused: {e:#}",
                    short(v)
                );
                (vec![PsiVariant::refused("phi", phi, why)], 0.0)
            }
        };
        rows.push(SweepRow {
            speed: v,
            run,
            post_cpu: dump.cost.cpu + solve_cpu,
            dem,
            variants,
        });
    }
    let v_star = (2.0 * plan.scene.gravity * plan.scene.plough.depth).sqrt();
    let table = sweep_table(&rows, v_star);
    let mut outputs = vec![plan.out.join("sweep.csv"), plan.out.join("sweep.md")];
    table.write_csv(&outputs[0])?;
    let md = format!(
        "# Sweep over v_c\n\n√(2gH) = {v_star:.3}. Forces per unit width of the grains on the \
         plough; `_spread`: standard deviation over the time windows. `espm_psi_*` is empty \
         where ψ exceeds {:.1}° (k > √2).\n\n{}\n{}",
        phi_tensile_deg(),
        table.to_markdown()?,
        slopes_text(&rows, v_star)
    );
    write_atomic(&outputs[1], md.as_bytes())?;
    outputs.extend(plot(&plan.out, &plan.scene, &rows, v_star)?);
    Ok(Sweep {
        rows,
        table,
        v_star,
        outputs,
    })
}

/// The columns before the forces.
const RUN_COLUMNS: &[&str] = &[
    "v_c",
    "v_c_over_sqrt_2gH",
    "grains",
    "frames",
    "windows",
    "bed_settled",
    "dem_cpu_s",
    "post_cpu_s",
];

/// The columns after the forces.
const VARIANT_COLUMNS: &[&str] = &[
    "psi_deg",
    "espm_psi_fx",
    "espm_psi_fy",
    "delta_deg",
    "espm_delta_fx",
    "espm_delta_fy",
    "delta_warnings",
];

/// `sweep.csv`'s table.
pub fn sweep_table(rows: &[SweepRow], v_star: f64) -> Table {
    let mut header: Vec<String> = RUN_COLUMNS.iter().map(|c| c.to_string()).collect();
    header.extend(Forces::columns("espm"));
    header.extend(Forces::columns("dem"));
    header.extend(VARIANT_COLUMNS.iter().map(|c| c.to_string()));
    let mut t = Table {
        header,
        rows: Vec::new(),
    };
    for r in rows {
        let base = PsiVariant::base_forces(&r.variants);
        let (e, d) = (r.espm(), r.dem.as_ref());
        let var = |name: &str| r.variants.iter().find(|v| v.name == name);
        let phi = |name: &str| Cell::from(var(name).map(|v| v.phi_deg));
        // beyond φ = 42.2° (k > √2) the rheology is tensile and (5.6) singular: no force
        let valid = |name: &str| var(name).filter(|v| v.phi_deg < phi_tensile_deg());
        let fx = |name: &str| {
            Cell::from(
                valid(name)
                    .and_then(|v| v.forces.as_ref())
                    .map(|f| f.espm.fx.mean),
            )
        };
        let fy = |name: &str| {
            Cell::from(
                valid(name)
                    .and_then(|v| v.forces.as_ref())
                    .map(|f| f.espm.fy.mean),
            )
        };
        let mut row = vec![
            r.speed.into(),
            (r.speed / v_star).into(),
            r.run.grains.into(),
            r.run.frames.into(),
            Cell::from(base.map(|b| b.windows)),
            r.run.settled.into(),
            r.run.cost.cpu.into(),
            r.post_cpu.into(),
        ];
        row.extend(Forces::cells(e));
        row.extend(Forces::cells(d));
        row.extend([
            phi("psi"),
            fx("psi"),
            fy("psi"),
            phi("delta"),
            fx("delta"),
            fy("delta"),
            Cell::from(var("delta").map(|v| v.warnings.len())),
        ]);
        t.push(row);
    }
    t
}

/// Least-squares slopes of a force against v_c below and at-or-above `v_star` (`None` where
/// fewer than two speeds lie on a side).
pub fn slope_change(points: &[(f64, f64)], v_star: f64) -> (Option<f64>, Option<f64>) {
    let fit = |side: Vec<(f64, f64)>| {
        if side.len() < 2 {
            return None;
        }
        let n = side.len() as f64;
        let (mx, my) = side
            .iter()
            .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
        let sxx: f64 = side.iter().map(|p| (p.0 - mx).powi(2)).sum();
        let sxy: f64 = side.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        (sxx > 0.0).then(|| sxy / sxx)
    };
    let below = points.iter().copied().filter(|p| p.0 <= v_star).collect();
    let above = points.iter().copied().filter(|p| p.0 >= v_star).collect();
    (fit(below), fit(above))
}

/// One force of a sweep's row, when there.
type ForcePick = fn(&SweepRow) -> Option<f64>;

/// The slopes below and above √(2gH) of each force, as text for `sweep.md`.
fn slopes_text(rows: &[SweepRow], v_star: f64) -> String {
    let mut s = String::from(
        "| force | slope for v_c ≤ √(2gH) | slope for v_c ≥ √(2gH) |\n|---|---|---|\n",
    );
    let series: [(&str, ForcePick); 4] = [
        ("ESPM F_x", |r| r.espm().map(|f| f.fx.mean)),
        ("ESPM F_y", |r| r.espm().map(|f| f.fy.mean)),
        ("DEM F_x", |r| r.dem.map(|d| d.fx.mean)),
        ("DEM F_y", |r| r.dem.map(|d| d.fy.mean)),
    ];
    let fmt = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.3}"));
    for (name, pick) in series {
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|r| pick(r).map(|y| (r.speed, y)))
            .collect();
        let (lo, hi) = slope_change(&pts, v_star);
        s.push_str(&format!("| {name} | {} | {} |\n", fmt(lo), fmt(hi)));
    }
    s
}

/// `sweep.png` and `sweep.svg`.
fn plot(
    out: &std::path::Path,
    scene: &Scene,
    rows: &[SweepRow],
    v_star: f64,
) -> anyhow::Result<Vec<PathBuf>> {
    let mut series = Vec::new();
    let mut add = |label: &str, g: &dyn Fn(&SweepRow) -> Option<super::post::Stat>| {
        let pts: Vec<(f64, super::post::Stat)> = rows
            .iter()
            .filter_map(|r| g(r).map(|s| (r.speed, s)))
            .collect();
        if !pts.is_empty() {
            series.push(Series {
                label: label.to_string(),
                points: pts.iter().map(|(v, s)| (*v, s.mean)).collect(),
                errors: Some(pts.iter().map(|(_, s)| s.spread).collect()),
                markers_only: false,
            });
        }
    };
    add("ESPM F_x", &|r| r.espm().map(|f| f.fx));
    add("ESPM F_y", &|r| r.espm().map(|f| f.fy));
    add("DEM F_x", &|r| r.dem.map(|d| d.fx));
    add("DEM F_y", &|r| r.dem.map(|d| d.fy));
    let (lo, hi) = series
        .iter()
        .flat_map(|s| {
            s.points
                .iter()
                .zip(s.errors.iter().flatten())
                .flat_map(|(p, e)| [p.1 - e, p.1 + e])
        })
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(y), b.max(y))
        });
    series.push(Series {
        label: format!("v_c = √(2gH) = {v_star:.2}"),
        points: vec![(v_star, lo), (v_star, hi)],
        errors: None,
        markers_only: false,
    });
    let units = units_of(scene);
    let labels = Labels {
        title: format!(
            "Plough force against speed (α = {}°, H = {}, φ = {}°, μ = {})",
            scene.plough.angle_deg, scene.plough.depth, scene.espm.phi_deg, scene.grains.friction
        ),
        x: format!("ploughing speed v_c ({})", units.speed),
        y: format!(
            "force per unit width ({}) ± spread over windows",
            units.force
        ),
    };
    lines(&out.join("sweep"), &labels, &series)
}

/// Unit names of a scene's quantities.
pub struct Units {
    pub speed: &'static str,
    pub force: &'static str,
    pub length: &'static str,
    pub rate: &'static str,
}

/// The units of the scene (nondimensional: g = 1, lengths in the paper's units).
pub fn units_of(scene: &Scene) -> Units {
    match scene.units {
        crate::scene::Units::Si => Units {
            speed: "m/s",
            force: "N/m",
            length: "m",
            rate: "1/s",
        },
        _ => Units {
            speed: "LJ units, g = 1",
            force: "LJ units",
            length: "LJ units",
            rate: "LJ units",
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slopes_either_side_of_the_knee() {
        // F = −v below 5, −v − 3(v − 5) above
        let pts: Vec<(f64, f64)> = [1.0, 2.0, 5.0, 10.0, 20.0]
            .iter()
            .map(|&v| (v, if v <= 5.0 { -v } else { -v - 3.0 * (v - 5.0) }))
            .collect();
        let (lo, hi) = slope_change(&pts, 5.0);
        assert!((lo.unwrap() + 1.0).abs() < 1e-12);
        assert!((hi.unwrap() + 4.0).abs() < 1e-12);
        assert_eq!(slope_change(&pts[..1], 5.0), (None, None));
    }
}
