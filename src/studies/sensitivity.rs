//! `sensitivity`: how much the strain rates D depend on one grain or run parameter (paper
//! §4.3, Figs. 10–12): inter-grain friction μ (`mu`), a scale of the grain diameters (`d`, the
//! ratio of sizes kept, see `variant`) or the ploughing speed (`vc`). One built-in DEM run
//! per value (`runs/LABEL/`), the pipeline with developing windows, and the last time window
//! of each (the same plough travel in every run) compared on the grid their windows share.
//!
//! For `vc` the strain rates are compared as D / v_c (a kinematically controlled flow has
//! D ∝ v_c; the columns say so). e_rel (eq. 4.5) of each component is taken along the line
//! Y = `line_y` (default 0.9 H, the paper's y = 9 at H = 10, snapped to the nearest grid row)
//! from the face to X = `line_x_max` (default 2H)
//! and over the whole shared grid, at the nodes valid in every run.
//!
//! Outputs in OUT: `sensitivity_line.csv` (X; mean and spread — the standard deviation over
//! runs — of D_xx, D_xy, D_yy; each run's values), `sensitivity_erel.csv` (per run, e_rel of
//! each component along the line and over the grid, with the node counts),
//! `sensitivity_dxx|dxy|dyy.png/.svg` (each run's profile and the mean ± spread) and
//! `sensitivity_erel.png/.svg`.

use super::post::{self, Averaging, Stat};
use super::runs::{announce, ensure_run, run_dir};
use super::sweep::units_of;
use super::table::Table;
use super::variant::{Variant, vary};
use super::{StudyError, short};
use crate::dem::RunOptions;
use crate::kinematics::Kinematics;
use crate::output::compare::e_rel;
use crate::plot::{Labels, Series, lines};
use crate::scene::Scene;
use anyhow::Context;
use std::path::PathBuf;

/// The parameter a sensitivity study moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// Inter-grain friction μ.
    Mu,
    /// Scale of the grain diameters.
    D,
    /// Ploughing speed v_c.
    Vc,
}

impl Axis {
    /// `mu`, `d` or `vc`.
    pub fn name(self) -> &'static str {
        match self {
            Axis::Mu => "mu",
            Axis::D => "d",
            Axis::Vc => "vc",
        }
    }

    /// The parameter's symbol in plots.
    fn symbol(self) -> &'static str {
        match self {
            Axis::Mu => "μ",
            Axis::D => "d scale",
            Axis::Vc => "v_c",
        }
    }

    /// The scene's move to `v` along this axis.
    pub fn variant(self, v: f64) -> Variant {
        let mut var = Variant::default();
        match self {
            Axis::Mu => var.friction = Some(v),
            Axis::D => var.diameter_scale = v,
            Axis::Vc => var.speed = Some(v),
        }
        var
    }
}

/// Parses `mu=0.1,0.3` into the axis and its values.
pub fn parse_vary(text: &str) -> Result<(Axis, Vec<f64>), StudyError> {
    let (name, list) = text
        .split_once('=')
        .ok_or_else(|| StudyError::Vary(text.to_string()))?;
    let axis = match name.trim() {
        "mu" => Axis::Mu,
        "d" => Axis::D,
        "vc" => Axis::Vc,
        _ => return Err(StudyError::Vary(text.to_string())),
    };
    let values = super::parse_list("--vary", list)?;
    Ok((axis, values))
}

/// A validated sensitivity study.
#[derive(Debug, Clone)]
pub struct SensitivityPlan {
    pub scene: Scene,
    pub axis: Axis,
    pub values: Vec<f64>,
    pub line_y: Option<f64>,
    /// The line ends at X = `line_x_max` (default 2H: the plough's deformation zone; far
    /// ahead D is small and e_rel there measures noise).
    pub line_x_max: Option<f64>,
    pub out: PathBuf,
    pub opts: RunOptions,
    pub avg: Averaging,
}

/// D of one run on the shared grid (row-major, `None` where invalid).
#[derive(Debug, Clone)]
pub struct RunStrain {
    pub label: String,
    pub value: f64,
    pub dxx: Vec<Option<f64>>,
    pub dxy: Vec<Option<f64>>,
    pub dyy: Vec<Option<f64>>,
}

/// The grid shared by every run: index ranges (i, j) of nodes at (i h, j h).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shared {
    pub h: f64,
    pub i: (i64, i64),
    pub j: (i64, i64),
}

impl Shared {
    /// The number of columns.
    pub fn nx(&self) -> usize {
        (self.i.1 - self.i.0 + 1).max(0) as usize
    }
    fn ny(&self) -> usize {
        (self.j.1 - self.j.0 + 1).max(0) as usize
    }
    fn len(&self) -> usize {
        self.nx() * self.ny()
    }
}

/// The nodes common to the grids of `kins` (all of one spacing).
pub fn shared_grid(kins: &[&Kinematics]) -> Option<Shared> {
    let h = kins.first()?.grid.h;
    let span = |k: &Kinematics| {
        let g = k.grid;
        (g.i0, g.i0 + g.nx as i64 - 1, g.j0, g.j0 + g.ny as i64 - 1)
    };
    let s = kins
        .iter()
        .map(|k| span(k))
        .fold((i64::MIN, i64::MAX, i64::MIN, i64::MAX), |a, b| {
            (a.0.max(b.0), a.1.min(b.1), a.2.max(b.2), a.3.min(b.3))
        });
    (s.0 <= s.1 && s.2 <= s.3 && kins.iter().all(|k| k.grid.h == h)).then_some(Shared {
        h,
        i: (s.0, s.1),
        j: (s.2, s.3),
    })
}

/// The components of D of `kin` on the shared grid, divided by `scale`.
pub fn on_shared(kin: &Kinematics, s: &Shared, scale: f64) -> [Vec<Option<f64>>; 3] {
    let g = kin.grid;
    let pick = |f: &[f64]| {
        (s.j.0..=s.j.1)
            .flat_map(|j| (s.i.0..=s.i.1).map(move |i| (i, j)))
            .map(|(i, j)| {
                let k = g.index((i - g.i0) as usize, (j - g.j0) as usize);
                (kin.valid[k] && f[k].is_finite()).then(|| f[k] / scale)
            })
            .collect()
    };
    [pick(&kin.dxx), pick(&kin.dxy), pick(&kin.dyy)]
}

/// e_rel (4.5) of each run at the `nodes` valid in every run; with the node count.
pub fn e_rel_at(fields: &[&[Option<f64>]], nodes: &[usize]) -> (usize, Vec<Option<f64>>) {
    let shared: Vec<usize> = nodes
        .iter()
        .copied()
        .filter(|&k| fields.iter().all(|f| f[k].is_some()))
        .collect();
    if shared.is_empty() {
        return (0, vec![None; fields.len()]);
    }
    let runs: Vec<Vec<f64>> = fields
        .iter()
        .map(|f| shared.iter().map(|&k| f[k].unwrap_or_default()).collect())
        .collect();
    let slices: Vec<&[f64]> = runs.iter().map(Vec::as_slice).collect();
    (shared.len(), e_rel(&slices))
}

/// What a sensitivity study wrote.
#[derive(Debug, Clone)]
pub struct Sensitivity {
    pub runs: Vec<RunStrain>,
    pub grid: Shared,
    pub line_y: f64,
    pub line: Table,
    pub erel: Table,
    pub outputs: Vec<PathBuf>,
}

/// Runs the study.
pub fn sensitivity(plan: &SensitivityPlan) -> anyhow::Result<Sensitivity> {
    let mut values = plan.values.clone();
    values.sort_by(f64::total_cmp);
    values.dedup();
    if values.len() < 2 {
        return Err(StudyError::TooFew {
            what: "--vary".into(),
            min: 2,
            got: values.len(),
        }
        .into());
    }
    let mut kins = Vec::new();
    for (k, &v) in values.iter().enumerate() {
        let label = format!("{}{}", plan.axis.name(), short(v));
        let scene = vary(&plan.scene, &plan.axis.variant(v), &label)?;
        announce(&plan.opts, k, values.len(), &label);
        let dir = run_dir(&plan.out, &label);
        ensure_run(&label, &scene, &dir, &plan.opts)?;
        let dump = post::open(&dir, &scene, plan.scene.espm.grid, &plan.avg)?;
        let (solved, _) = post::solve(&dump, &scene)?;
        solved.write(&dir.join("espm"), &scene)?;
        let kin = solved
            .result
            .kinematics
            .last()
            .cloned()
            .context("no time window")?;
        let scale = if plan.axis == Axis::Vc { v } else { 1.0 };
        kins.push((label, v, kin, scale));
    }
    let refs: Vec<&Kinematics> = kins.iter().map(|k| &k.2).collect();
    let grid = shared_grid(&refs).context("the runs' grids share no node")?;
    let runs: Vec<RunStrain> = kins
        .iter()
        .map(|(label, v, kin, scale)| {
            let [dxx, dxy, dyy] = on_shared(kin, &grid, *scale);
            RunStrain {
                label: label.clone(),
                value: *v,
                dxx,
                dxy,
                dyy,
            }
        })
        .collect();
    let want = plan.line_y.unwrap_or(0.9 * plan.scene.plough.depth);
    let j = ((want / grid.h).round() as i64).clamp(grid.j.0, grid.j.1);
    let line_y = j as f64 * grid.h;
    let x_max = plan.line_x_max.unwrap_or(2.0 * plan.scene.plough.depth);
    let line_nodes: Vec<usize> = (0..grid.nx())
        .filter(|&ix| (grid.i.0 + ix as i64) as f64 * grid.h <= x_max)
        .map(|ix| (j - grid.j.0) as usize * grid.nx() + ix)
        .collect();
    let per = if plan.axis == Axis::Vc {
        "_over_vc"
    } else {
        ""
    };
    let line = line_table(&runs, &grid, &line_nodes, per);
    let erel = erel_table(plan.axis, &runs, &grid, &line_nodes);
    std::fs::create_dir_all(&plan.out)?;
    let mut outputs = vec![
        plan.out.join("sensitivity_line.csv"),
        plan.out.join("sensitivity_erel.csv"),
    ];
    line.write_csv(&outputs[0])?;
    erel.write_csv(&outputs[1])?;
    outputs.extend(plots(plan, &line, &erel, &runs, line_y, per)?);
    Ok(Sensitivity {
        runs,
        grid,
        line_y,
        line,
        erel,
        outputs,
    })
}

const COMPONENTS: [&str; 3] = ["dxx", "dxy", "dyy"];

fn component(r: &RunStrain, c: usize) -> &[Option<f64>] {
    [&r.dxx, &r.dxy, &r.dyy][c]
}

/// `sensitivity_line.csv`: the nodes of the line valid in every run.
fn line_table(runs: &[RunStrain], grid: &Shared, nodes: &[usize], per: &str) -> Table {
    let mut header = vec!["X".to_string()];
    for c in COMPONENTS {
        header.push(format!("mean_{c}{per}"));
        header.push(format!("spread_{c}{per}"));
    }
    for r in runs {
        for c in COMPONENTS {
            header.push(format!("{c}{per}_{}", r.label));
        }
    }
    let names: Vec<&str> = header.iter().map(String::as_str).collect();
    let mut t = Table::new(&names);
    for &k in nodes {
        let all: Option<Vec<[f64; 3]>> = runs
            .iter()
            .map(|r| Some([r.dxx[k]?, r.dxy[k]?, r.dyy[k]?]))
            .collect();
        let Some(all) = all else { continue };
        let x = (grid.i.0 + (k % grid.nx()) as i64) as f64 * grid.h;
        let mut row = vec![x.into()];
        for c in 0..3 {
            let s = Stat::of(&all.iter().map(|v| v[c]).collect::<Vec<_>>());
            row.push(s.mean.into());
            row.push(s.spread.into());
        }
        for v in &all {
            row.extend(v.iter().map(|&d| d.into()));
        }
        t.push(row);
    }
    t
}

/// `sensitivity_erel.csv`.
fn erel_table(axis: Axis, runs: &[RunStrain], grid: &Shared, line: &[usize]) -> Table {
    let all: Vec<usize> = (0..grid.len()).collect();
    let mut header = vec!["run".to_string(), axis.name().to_string()];
    for c in COMPONENTS {
        header.push(format!("line_erel_{c}"));
    }
    for c in COMPONENTS {
        header.push(format!("grid_erel_{c}"));
    }
    header.extend(["line_nodes".into(), "grid_nodes".into()]);
    let names: Vec<&str> = header.iter().map(String::as_str).collect();
    let mut t = Table::new(&names);
    let per_component = |nodes: &[usize]| -> Vec<(usize, Vec<Option<f64>>)> {
        (0..3)
            .map(|c| {
                let f: Vec<&[Option<f64>]> = runs.iter().map(|r| component(r, c)).collect();
                e_rel_at(&f, nodes)
            })
            .collect()
    };
    let (on_line, on_grid) = (per_component(line), per_component(&all));
    for (i, r) in runs.iter().enumerate() {
        let mut row = vec![r.label.as_str().into(), r.value.into()];
        row.extend(on_line.iter().map(|(_, e)| e[i].into()));
        row.extend(on_grid.iter().map(|(_, e)| e[i].into()));
        row.push(on_line[0].0.into());
        row.push(on_grid[0].0.into());
        t.push(row);
    }
    t
}

fn plots(
    plan: &SensitivityPlan,
    line: &Table,
    erel: &Table,
    runs: &[RunStrain],
    line_y: f64,
    per: &str,
) -> anyhow::Result<Vec<PathBuf>> {
    let units = units_of(&plan.scene);
    let xs: Vec<f64> = line
        .column("X")
        .unwrap_or_default()
        .into_iter()
        .flatten()
        .collect();
    let col = |name: &str| -> Vec<f64> {
        line.column(name)
            .unwrap_or_default()
            .into_iter()
            .flatten()
            .collect()
    };
    let what = if per.is_empty() {
        format!("({})", units.rate)
    } else {
        format!("/ v_c (1/{})", units.length)
    };
    let mut out = Vec::new();
    for (c, name) in COMPONENTS.iter().enumerate() {
        let along = |column: String| xs.iter().copied().zip(col(&column)).collect();
        let mut series: Vec<Series> = runs
            .iter()
            .map(|r| Series::line(r.label.clone(), along(format!("{name}{per}_{}", r.label))))
            .collect();
        series.push(Series::mean_spread(
            along(format!("mean_{name}{per}")),
            col(&format!("spread_{name}{per}")),
        ));
        let sym = ["D_xx", "D_xy", "D_yy"][c];
        let labels = Labels {
            title: format!(
                "{sym} along Y = {line_y} for several {} (last window)",
                plan.axis.symbol()
            ),
            x: format!("X, distance ahead of the tip ({})", units.length),
            y: format!("{sym} {what}"),
        };
        out.extend(lines(
            &plan.out.join(format!("sensitivity_{name}")),
            &labels,
            &series,
        )?);
    }
    let vals: Vec<f64> = erel
        .column(plan.axis.name())
        .unwrap_or_default()
        .into_iter()
        .flatten()
        .collect();
    let series: Vec<Series> = COMPONENTS
        .iter()
        .map(|c| {
            let e = erel.column(&format!("line_erel_{c}")).unwrap_or_default();
            let points = vals
                .iter()
                .zip(e)
                .filter_map(|(v, e)| e.map(|e| (*v, e)))
                .collect();
            Series::line(format!("e_rel of D_{} along Y = {line_y}", &c[1..]), points)
        })
        .collect();
    let labels = Labels {
        title: format!(
            "Relative deviation from the mean over runs (eq. 4.5), {}",
            plan.axis.symbol()
        ),
        x: format!("{} ({})", plan.axis.symbol(), axis_unit(plan.axis, &units)),
        y: "e_rel (dimensionless)".into(),
    };
    out.extend(lines(&plan.out.join("sensitivity_erel"), &labels, &series)?);
    Ok(out)
}

fn axis_unit(axis: Axis, units: &super::sweep::Units) -> String {
    match axis {
        Axis::Mu => "inter-grain friction, dimensionless".into(),
        Axis::D => "diameter scale, dimensionless".into(),
        Axis::Vc => format!("ploughing speed, {}", units.speed),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vary_specs_parse_and_bad_ones_are_named() {
        let (a, v) = parse_vary("mu=0.1,0.3").unwrap();
        assert_eq!((a, v), (Axis::Mu, vec![0.1, 0.3]));
        assert_eq!(parse_vary("vc=2,5").unwrap().0, Axis::Vc);
        for bad in ["mu", "nu=1,2"] {
            assert!(parse_vary(bad).unwrap_err().to_string().contains(bad));
        }
        assert!(parse_vary("d=1,x").unwrap_err().to_string().contains("1,x"));
    }

    #[test]
    fn e_rel_uses_only_nodes_valid_in_every_run() {
        let a = [Some(1.0), Some(2.0), None];
        let b = [Some(1.5), Some(1.0), Some(7.0)];
        let (n, e) = e_rel_at(&[&a, &b], &[0, 1, 2]);
        assert_eq!(n, 2);
        let want = (1.25f64 / (2.5f64.powi(2) + 9.0)).sqrt();
        assert!((e[0].unwrap() - want).abs() < 1e-15);
    }
}
