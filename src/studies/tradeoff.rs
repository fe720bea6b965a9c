//! `tradeoff`: what accuracy a run buys with how much computing. The scene is run at several
//! coarsenesses, each one step away from the finest run (the reference):
//!
//! - grain diameter scale s (`--scales`, default 1.5, 1.25, 1; the smallest is the
//!   reference): grain count ∝ 1/s², dt ∝ s below 1 (see `variant`);
//! - travel (`--travels`, fractions of `dem.travel`, default 0.5): a shorter run, fewer and
//!   less developed time windows;
//! - frames (`--frames`, factors on the travel per dump frame, default 2): fewer velocity
//!   samples per window (v_c Δt_dump must stay below d);
//! - grid (`--grids`, default 1.0): the reference run's dumps on a coarser grid (no new DEM
//!   run; its DEM cost is the reference's).
//!
//! Every run is post-processed with each ESPM method (`scene::Method`: `paper` and the named
//! presets) on the same binned dumps, so the trade is measured for each method alike.
//!
//! Cost: process CPU seconds (all threads; `cpu`), split into settling the bed (each bed is
//! settled once per study, in `OUT/beds`, so every row's settling cost is measured and not
//! hidden by an earlier cache), ploughing, and post-processing (reading, binning, smoothing,
//! kinetics). Error: the deviation of the force from the reference's, |F − F_ref| / |F_ref|
//! with F = (F_x, F_y) the mean over time windows, for ESPM and for the direct DEM force; and
//! each run's own noise, the spread over its windows relative to |F|.
//!
//! Besides the vector deviation, each method's F_x and F_y are compared one by one with the
//! reference's (`<method>_dev_fx`, `_dev_fy`), and with the same run's direct DEM force
//! (`<method>_vs_dem`, the vector deviation).
//!
//! Outputs in OUT: `tradeoff.csv`, `tradeoff.md` (the table and the answer: the cheapest run
//! whose F_x and F_y are both within 10% of the reference's, for each ESPM method and for
//! DEM), `tradeoff.png`/`.svg` (error against CPU seconds).

use super::cpu::Cost;
use super::post::{self, Averaging, ForceSummary};
use super::runs::{RunRecord, announce, ensure_run, run_dir};
use super::table::{Cell, Table};
use super::variant::{Variant, vary};
use super::{StudyError, short};
use crate::dem::RunOptions;
use crate::dem::bed::bed_key;
use crate::plot::{Labels, scatter};
use crate::scene::{Method, Scene};
use crate::util::fs::write_atomic;
use clap::ValueEnum;
use std::collections::HashMap;
use std::path::PathBuf;

/// A validated trade-off study.
#[derive(Debug, Clone)]
pub struct TradeoffPlan {
    pub scene: Scene,
    pub scales: Vec<f64>,
    pub travels: Vec<f64>,
    pub frames: Vec<f64>,
    pub grids: Vec<f64>,
    pub out: PathBuf,
    pub opts: RunOptions,
    pub avg: Averaging,
}

/// One coarseness: a DEM variant and the grid it is post-processed on.
#[derive(Debug, Clone, PartialEq)]
pub struct Coarse {
    pub label: String,
    pub variant: Variant,
    pub grid: f64,
    /// The run whose dumps are reused (grid variants), by index.
    pub dumps_of: Option<usize>,
}

/// The runs of a plan, the reference first.
pub fn coarse_set(plan: &TradeoffPlan) -> Result<Vec<Coarse>, StudyError> {
    let fine = plan.scales.iter().cloned().fold(f64::INFINITY, f64::min);
    if !fine.is_finite() {
        return Err(StudyError::TooFew {
            what: "--scales".into(),
            min: 1,
            got: 0,
        });
    }
    let h = plan.scene.espm.grid;
    let base = Variant {
        diameter_scale: fine,
        ..Variant::default()
    };
    // A DEM variant, post-processed on the scene's grid from its own dumps.
    let run = |label: String, variant: Variant| Coarse {
        label,
        variant,
        grid: h,
        dumps_of: None,
    };
    let mut set = vec![run(format!("finest (d x{})", short(fine)), base)];
    let mut scales = plan.scales.clone();
    scales.sort_by(|a, b| b.total_cmp(a));
    scales.dedup();
    for &s in scales.iter().filter(|&&s| s != fine) {
        let variant = Variant {
            diameter_scale: s,
            ..base
        };
        set.push(run(format!("d x{}", short(s)), variant));
    }
    for &t in &plan.travels {
        let variant = Variant {
            travel: Some(plan.scene.dem.travel * t),
            ..base
        };
        set.push(run(format!("travel x{}", short(t)), variant));
    }
    for &f in &plan.frames {
        let variant = Variant {
            frame_factor: f,
            ..base
        };
        set.push(run(format!("frames /{}", short(f)), variant));
    }
    for &g in plan.grids.iter().filter(|&&g| g != h) {
        set.push(Coarse {
            label: format!("grid h={}", short(g)),
            variant: base,
            grid: g,
            dumps_of: Some(0),
        });
    }
    Ok(set)
}

/// One row of the trade-off.
#[derive(Debug, Clone)]
pub struct TradeRow {
    pub coarse: Coarse,
    /// The plough's travel in this run.
    pub travel: f64,
    pub run: RunRecord,
    /// CPU seconds of settling this run's bed (measured in the run that settled it).
    pub settle_cpu: f64,
    /// CPU seconds of ploughing (0 for a grid variant: the dumps are the reference's).
    pub plough_cpu: f64,
    pub post: Cost,
    pub forces: ForceSummary,
    /// The ESPM force of every method on this run's binned dumps, in `Method` order.
    pub methods: Vec<(Method, super::post::Forces)>,
}

impl TradeRow {
    /// Settling + ploughing + post-processing, CPU seconds; a grid variant pays its dumps'.
    pub fn total_cpu(&self, rows: &[TradeRow]) -> f64 {
        let dumps = self
            .coarse
            .dumps_of
            .map_or(self.plough_cpu + self.settle_cpu, |k| {
                rows[k].plough_cpu + rows[k].settle_cpu
            });
        dumps + self.post.cpu
    }
}

/// What a trade-off study wrote.
#[derive(Debug, Clone)]
pub struct Tradeoff {
    pub rows: Vec<TradeRow>,
    pub table: Table,
    pub answer: String,
    pub outputs: Vec<PathBuf>,
}

/// Runs the study.
pub fn tradeoff(plan: &TradeoffPlan) -> anyhow::Result<Tradeoff> {
    let set = coarse_set(plan)?;
    let mut base = plan.scene.clone();
    let mut beds = plan.out.join("beds");
    if crate::util::fs::climbs_out(&beds) {
        // A relative bed_cache may not climb (dem.bed_cache); the study's own -o may.
        beds = std::path::absolute(beds)?;
    }
    base.dem.bed_cache = beds.display().to_string();
    let mut rows: Vec<TradeRow> = Vec::new();
    let mut settled: HashMap<String, f64> = HashMap::new();
    for (k, c) in set.iter().enumerate() {
        let tag = format!("run{k}");
        let scene = vary(&base, &c.variant, &c.label)?;
        let mut post_scene = scene.clone();
        post_scene.espm.grid = c.grid;
        post_scene
            .validate()
            .map_err(|(key, msg)| anyhow::anyhow!("{}: key `{key}`: {msg}", c.label))?;
        announce(&plan.opts, k, set.len(), &c.label);
        let dir = run_dir(&plan.out, &c.dumps_of.map_or(tag, |p| format!("run{p}")));
        let run = match c.dumps_of {
            Some(p) => rows[p].run.clone(),
            None => ensure_run(&c.label, &scene, &dir, &plan.opts)?,
        };
        let key = bed_key(&scene);
        if run.settled && c.dumps_of.is_none() {
            settled.insert(key.clone(), run.settle_cpu);
        }
        let dump = post::open(&dir, &post_scene, c.grid, &plan.avg)?;
        let (solved, forces) = post::solve(&dump, &post_scene)?;
        let methods = each_method(&dump, &post_scene)?;
        let plough_cpu = if c.dumps_of.is_some() {
            0.0
        } else {
            run.cost.cpu - run.settle_cpu
        };
        rows.push(TradeRow {
            coarse: c.clone(),
            travel: scene.dem.travel,
            settle_cpu: settled.get(&key).copied().unwrap_or(0.0),
            plough_cpu,
            post: Cost {
                cpu: dump.cost.cpu + solved.cost.cpu,
                wall: dump.cost.wall + solved.cost.wall,
            },
            run,
            forces,
            methods,
        });
    }
    let table = trade_table(&rows);
    let answer = answer(&rows, 0.10);
    std::fs::create_dir_all(&plan.out)?;
    let mut outputs = vec![plan.out.join("tradeoff.csv"), plan.out.join("tradeoff.md")];
    table.write_csv(&outputs[0])?;
    let md = format!(
        "# Cost against accuracy\n\nReference: {}\n\n{}\n{answer}\n",
        rows[0].coarse.label,
        table.to_markdown()?
    );
    write_atomic(&outputs[1], md.as_bytes())?;
    outputs.extend(plot(plan, &rows)?);
    Ok(Tradeoff {
        rows,
        table,
        answer,
        outputs,
    })
}

/// The ESPM force of `run` with each method.
fn each_method(
    run: &crate::pipeline::BinnedRun,
    scene: &Scene,
) -> anyhow::Result<Vec<(Method, super::post::Forces)>> {
    Method::value_variants()
        .iter()
        .map(|&m| {
            let mut s = scene.clone();
            s.espm.method = m;
            Ok((m, post::solve(run, &s)?.1.espm))
        })
        .collect()
}

/// The larger of |a_x − b_x| / |b_x| and |a_y − b_y| / |b_y| (`None` when a component of b
/// vanishes): F_x and F_y each within it.
pub fn component_deviation(a: [f64; 2], b: [f64; 2]) -> Option<f64> {
    let (dx, dy) = component_deviations(a, b);
    Some(dx?.max(dy?))
}

/// |a − b| / |b| for force vectors (`None` when b vanishes).
pub fn deviation(a: [f64; 2], b: [f64; 2]) -> Option<f64> {
    let nb = b[0].hypot(b[1]);
    (nb > 0.0).then(|| (a[0] - b[0]).hypot(a[1] - b[1]) / nb)
}

/// The spread over windows relative to the force.
fn noise(f: &super::post::Forces) -> Option<f64> {
    let n = f.fx.mean.hypot(f.fy.mean);
    (n > 0.0).then(|| f.fx.spread.hypot(f.fy.spread) / n)
}

/// Deviations of ESPM and DEM from the reference (row 0).
fn deviations(r: &TradeRow, reference: &TradeRow) -> (Option<f64>, Option<f64>) {
    let espm = deviation(r.forces.espm.vector(), reference.forces.espm.vector());
    let dem = match (r.forces.dem, reference.forces.dem) {
        (Some(a), Some(b)) => deviation(a.vector(), b.vector()),
        _ => None,
    };
    (espm, dem)
}

/// `tradeoff.csv`'s table.
pub fn trade_table(rows: &[TradeRow]) -> Table {
    let mut t = Table::new(&[
        "run",
        "diameter_scale",
        "travel",
        "frame_factor",
        "grid",
        "grains",
        "frames",
        "windows",
        "settle_cpu_s",
        "plough_cpu_s",
        "post_cpu_s",
        "total_cpu_s",
        "espm_fx",
        "espm_fy",
        "espm_dev",
        "espm_noise",
        "dem_fx",
        "dem_fy",
        "dem_dev",
        "dem_noise",
        "dem_dev_fxfy",
    ]);
    for (m, _) in rows.first().map_or(&[][..], |r| &r.methods[..]) {
        let per = ["fx", "fy", "dev_fx", "dev_fy", "vs_dem"];
        t.header.extend(per.map(|c| format!("{}_{c}", m.name())));
    }
    for r in rows {
        let (de, dd) = deviations(r, &rows[0]);
        let v = &r.coarse.variant;
        let dem = r.forces.dem;
        let mut row = vec![
            Cell::from(r.coarse.label.as_str()),
            v.diameter_scale.into(),
            r.travel.into(),
            v.frame_factor.into(),
            r.coarse.grid.into(),
            r.run.grains.into(),
            r.run.frames.into(),
            r.forces.windows.into(),
            r.settle_cpu.into(),
            r.plough_cpu.into(),
            r.post.cpu.into(),
            r.total_cpu(rows).into(),
            r.forces.espm.fx.mean.into(),
            r.forces.espm.fy.mean.into(),
            de.into(),
            noise(&r.forces.espm).into(),
            dem.map(|d| d.fx.mean).into(),
            dem.map(|d| d.fy.mean).into(),
            dd.into(),
            dem.as_ref().and_then(noise).into(),
            dem_component_deviation(r, &rows[0]).into(),
        ];
        for (k, (_, f)) in r.methods.iter().enumerate() {
            let v = f.vector();
            let at = |rk: &TradeRow| component_deviations(v, rk.methods[k].1.vector());
            let (dx, dy) = at(&rows[0]);
            let vs_dem = dem.and_then(|d| deviation(v, d.vector()));
            row.extend([
                v[0].into(),
                v[1].into(),
                dx.into(),
                dy.into(),
                vs_dem.into(),
            ]);
        }
        t.push(row);
    }
    t
}

/// |ΔF_x| / |F_x| and |ΔF_y| / |F_y| of `a` against `b` (`None` where b's vanishes).
fn component_deviations(a: [f64; 2], b: [f64; 2]) -> (Option<f64>, Option<f64>) {
    let rel = |k: usize| (b[k] != 0.0).then(|| (a[k] - b[k]).abs() / b[k].abs());
    (rel(0), rel(1))
}

/// [`component_deviation`] of the direct DEM force from the reference's.
fn dem_component_deviation(r: &TradeRow, reference: &TradeRow) -> Option<f64> {
    component_deviation(r.forces.dem?.vector(), reference.forces.dem?.vector())
}

/// How far a row's force is from the reference's, F_x and F_y taken one by one: each ESPM
/// method's (by index into `methods`), or the direct DEM's.
#[derive(Debug, Clone, Copy)]
enum Measure {
    Espm(usize),
    Dem,
}

impl Measure {
    /// Every measure of these rows: each method, then the DEM.
    fn all(rows: &[TradeRow]) -> Vec<Measure> {
        let methods = rows.first().map_or(0, |r| r.methods.len());
        (0..methods)
            .map(Measure::Espm)
            .chain([Measure::Dem])
            .collect()
    }

    fn name(self, rows: &[TradeRow]) -> String {
        match self {
            Measure::Espm(k) => format!("ESPM `{}`", rows[0].methods[k].0.name()),
            Measure::Dem => "DEM".into(),
        }
    }

    /// The deviation of `r` from the reference; `None` for a grid variant's DEM force, which
    /// is the reference's by construction.
    fn of(self, r: &TradeRow, rows: &[TradeRow]) -> Option<f64> {
        match self {
            Measure::Espm(k) => {
                component_deviation(r.methods[k].1.vector(), rows[0].methods[k].1.vector())
            }
            Measure::Dem if r.coarse.dumps_of.is_some() => None,
            Measure::Dem => dem_component_deviation(r, &rows[0]),
        }
    }
}

/// The cheapest run whose F_x and F_y are both within `tol` of the reference's, for each ESPM
/// method and for DEM, in words, one line each.
pub fn answer(rows: &[TradeRow], tol: f64) -> String {
    let reference = rows[0].total_cpu(rows);
    let line = |m: Measure| {
        let pick = rows
            .iter()
            .skip(1)
            .filter(|r| m.of(r, rows).is_some_and(|d| d <= tol))
            .min_by(|a, b| a.total_cpu(rows).total_cmp(&b.total_cpu(rows)));
        match pick {
            Some(r) => format!(
                "- {}: `{}` gives F_x and F_y within {:.0}% of the reference at {:.1} CPU s \
                 ({:.0}% of the reference's {:.1} s, {:.1}x cheaper).",
                m.name(rows),
                r.coarse.label,
                tol * 100.0,
                r.total_cpu(rows),
                100.0 * r.total_cpu(rows) / reference.max(1e-12),
                reference,
                reference / r.total_cpu(rows).max(1e-12),
            ),
            None => format!(
                "- {}: no coarser run gives F_x and F_y within {:.0}% of the reference \
                 ({reference:.1} CPU s).",
                m.name(rows),
                tol * 100.0
            ),
        }
    };
    let lines: Vec<String> = Measure::all(rows).into_iter().map(line).collect();
    format!(
        "Cheapest run within {:.0}% of the finest force (F_x and F_y each):\n\n{}\n\nNoise of \
         the reference (spread over its windows / |F|): ESPM {}, DEM {}; deviations below it \
         are not resolved.\n",
        tol * 100.0,
        lines.join("\n"),
        pct(noise(&rows[0].forces.espm)),
        pct(rows[0].forces.dem.as_ref().and_then(noise)),
    )
}

fn pct(v: Option<f64>) -> String {
    v.map_or("–".into(), |v| format!("{:.0}%", 100.0 * v))
}

fn plot(plan: &TradeoffPlan, rows: &[TradeRow]) -> anyhow::Result<Vec<PathBuf>> {
    let series: Vec<_> = Measure::all(rows)
        .into_iter()
        .map(|m| {
            let pts = rows
                .iter()
                .filter_map(|r| {
                    let e = m.of(r, rows)?;
                    Some((r.total_cpu(rows), 100.0 * e, r.coarse.label.clone()))
                })
                .collect();
            (m.name(rows).replace('`', ""), pts)
        })
        .collect();
    let labels = Labels {
        title: format!(
            "Cost against the force's deviation from the finest run (v_c = {})",
            plan.scene.plough.speed
        ),
        x: "CPU time (s, all threads: settling + ploughing + post-processing)".into(),
        y: "max(|ΔF_x| / |F_x|, |ΔF_y| / |F_y|) from the finest run (%)".into(),
    };
    scatter(&plan.out.join("tradeoff"), &labels, &series)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_set_starts_with_the_finest_and_reuses_its_dumps_for_the_grid() {
        let plan = TradeoffPlan {
            scene: crate::scene::Scene::default(),
            scales: vec![1.5, 1.0, 1.25],
            travels: vec![0.5],
            frames: vec![2.0],
            grids: vec![1.0, 0.5],
            out: "x".into(),
            opts: RunOptions::default(),
            avg: Averaging::default(),
        };
        let set = coarse_set(&plan).unwrap();
        let labels: Vec<&str> = set.iter().map(|c| c.label.as_str()).collect();
        assert_eq!(
            labels,
            [
                "finest (d x1)",
                "d x1.5",
                "d x1.25",
                "travel x0.5",
                "frames /2",
                "grid h=1"
            ]
        );
        assert_eq!(set[3].variant.travel, Some(20.0));
        assert_eq!(set[5].dumps_of, Some(0));
    }

    #[test]
    fn deviation_of_force_vectors() {
        assert_eq!(deviation([3.0, 4.0], [3.0, 4.0]), Some(0.0));
        assert!((deviation([3.0, 5.0], [3.0, 4.0]).unwrap() - 0.2).abs() < 1e-15);
        assert_eq!(deviation([1.0, 1.0], [0.0, 0.0]), None);
    }
}
