//! Figs. 15 (β), 10–12 (D along y = 9 against μ, d and v_c) and 7 (rotation), by the studies
//! (`studies::knobs`, `studies::sensitivity`) on runs of the store, every run's whole steady
//! window averaged as one time window.
//!
//! e_rel (eq. 4.5) of run i along the line, for component c: √(Σ (D̄ − D_i)² / Σ D̄²) over the
//! line's nodes valid in every run (D̄ the mean over the runs). Where a component's mean along
//! the line is near zero (rms of D̄_c below 0.2 of the rms of |D̄|, the norm of the mean
//! tensor), that ratio is not defined in practice; e_rel is then also given normalised by
//! |D̄|: √(Σ (D̄_c − D_c,i)² / Σ |D̄|²), which is defined wherever the bed deforms. The line
//! is the studies': Y = 0.9 H from the face to X = 2H. The noise floor is the same scene with
//! another seed (`dem.seed` = 2), compared by the same measure.
//!
//! Criteria, set before the runs: Fig. 10, e_rel ≤ 0.2 (normal) and ≤ 0.3 (shear) for
//! μ ≤ 0.5; Figs. 11, 12: D differs when e_rel exceeds twice the noise floor; Fig. 7: no
//! significant effect when e_rel of D_xx and D_yy stays within twice the noise floor; Fig. 15:
//! |F_x(0.1) / F_x(0.05) − 1| ≤ 0.1 is the plateau (≤ 0.25 partly).

use super::runs::Store;
use super::scenes::{with_mu, with_speed};
use super::{Ctx, Row, Verdict, num};
use crate::kinematics::Kinematics;
use crate::plot::{Labels, Series, lines};
use crate::scene::Scene;
use crate::studies::knobs::{Knob, KnobPlan, knob_study};
use crate::studies::post;
use crate::studies::sensitivity::{
    Axis, RunStrain, SensitivityPlan, Shared, e_rel_at, on_shared, sensitivity, shared_grid,
};
use crate::studies::short;
use crate::studies::table::{Cell, Table};
use crate::studies::variant::vary;
use std::path::Path;

const COMPONENTS: [&str; 3] = ["D_xx", "D_yy", "D_xy"];

/// The scene's name in the rows.
fn scene_name(ctx: &Ctx) -> &'static str {
    if ctx.quick { "quick" } else { "paper" }
}

/// Runs Fig. 15.
pub fn run_beta(ctx: &Ctx, dir: &Path) -> anyhow::Result<Vec<Row>> {
    let scene = with_speed(&ctx.base, 5.0)?;
    let record = ctx.store.ensure(&scene)?;
    let study = knob_study(&KnobPlan {
        dir: record.dir.clone(),
        scene: scene.clone(),
        knob: Knob::Beta,
        values: ctx.lists.beta.clone(),
        avg: Ctx::averaging(false),
        out: dir.to_path_buf(),
    })?;
    let fx = |b: f64| {
        study
            .values
            .iter()
            .position(|v| (v - b).abs() < 1e-12)
            .map(|k| study.forces[k].espm.fx.mean)
    };
    let (lo, hi) = (fx(0.05), fx(0.1));
    let change = match (lo, hi) {
        (Some(a), Some(b)) => b / a - 1.0,
        _ => anyhow::bail!("β = 0.05 and 0.1 must be among the values"),
    };
    let ends = |a: f64, b: f64| fx(a).zip(fx(b)).map(|(x, y)| y / x - 1.0);
    let first = ctx.lists.beta[0];
    let last = *ctx.lists.beta.last().unwrap_or(&0.2);
    let verdict = Verdict::of(change.abs() <= 0.1, change.abs() <= 0.25);
    Ok(vec![Row {
        figure: "15".into(),
        statement: "F_x is insensitive to β between 0.05 and 0.1 at v_c = 5; it rises below 0.05 \
                    and falls fast above 0.1"
            .into(),
        ours: format!(
            "F_x(0.1) / F_x(0.05) − 1 = {}; F_x(0.05) / F_x({}) − 1 = {}; F_x({}) / F_x(0.1) − 1 \
             = {}",
            num(change),
            short(first),
            ends(first, 0.05).map_or("—".into(), num),
            short(last),
            ends(0.1, last).map_or("—".into(), num)
        ),
        how: format!(
            "built-in DEM at v_c = 5, scene `{}`, steady window; `studies::knobs` over β = {}; \
             plateau if |change| ≤ 0.1 (≤ 0.25 partly); fig15/study_beta.csv",
            scene_name(ctx),
            ctx.lists
                .beta
                .iter()
                .map(|b| short(*b))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        verdict: verdict.clone(),
        reason: if verdict == Verdict::Reproduced {
            String::new()
        } else {
            flattest(&study.values, &study.forces).map_or(String::new(), |(a, b, c)| {
                format!(
                    "F_x moves by {} from β = 0.05 to 0.1; its flattest step is from β = {} to \
                         {} ({}); the cause is not isolated",
                    num(change),
                    short(a),
                    short(b),
                    num(c)
                )
            })
        },
    }])
}

/// The consecutive pair of β with the smallest relative change of F_x: (β₁, β₂, change).
fn flattest(
    values: &[f64],
    forces: &[crate::studies::post::ForceSummary],
) -> Option<(f64, f64, f64)> {
    (1..values.len())
        .map(|k| {
            let c = forces[k].espm.fx.mean / forces[k - 1].espm.fx.mean - 1.0;
            (values[k - 1], values[k], c)
        })
        .min_by(|a, b| a.2.abs().total_cmp(&b.2.abs()))
}

/// A sensitivity study on the store's runs: the links made, then `studies::sensitivity`.
fn strain_study(
    store: &Store,
    dir: &Path,
    base: &Scene,
    axis: Axis,
    values: &[f64],
) -> anyhow::Result<crate::studies::sensitivity::Sensitivity> {
    for &v in values {
        let label = format!("{}{}", axis.name(), short(v));
        let scene = vary(base, &axis.variant(v), &label)?;
        store.link(dir, &label, &scene)?;
    }
    sensitivity(&SensitivityPlan {
        scene: base.clone(),
        axis,
        values: values.to_vec(),
        line_y: None,
        line_x_max: None,
        out: dir.to_path_buf(),
        opts: Default::default(),
        avg: Ctx::averaging(false),
    })
}

/// The line's nodes on the shared grid: row Y ≈ `line_y`, X ≤ `x_max`.
fn line_nodes(grid: &Shared, line_y: f64, x_max: f64) -> Vec<usize> {
    let nx = grid.nx();
    let j = ((line_y / grid.h).round() as i64).clamp(grid.j.0, grid.j.1);
    (0..nx)
        .filter(|&ix| (grid.i.0 + ix as i64) as f64 * grid.h <= x_max)
        .map(|ix| (j - grid.j.0) as usize * nx + ix)
        .collect()
}

/// e_rel of each component for each run, eq. 4.5 and normalised by |D̄|, along `nodes`.
#[derive(Debug, Clone)]
pub struct Erel {
    /// Per component, per run.
    pub plain: [Vec<Option<f64>>; 3],
    pub by_norm: [Vec<f64>; 3],
    /// Per component: its mean along the line is near zero (see the module documentation).
    pub near_zero: [bool; 3],
    pub nodes: usize,
}

/// The measures of the module documentation.
pub fn erel(runs: &[&RunStrain], nodes: &[usize]) -> Erel {
    let comp =
        |r: &RunStrain, c: usize| -> Vec<Option<f64>> { [&r.dxx, &r.dyy, &r.dxy][c].clone() };
    let shared: Vec<usize> = nodes
        .iter()
        .copied()
        .filter(|&k| runs.iter().all(|r| (0..3).all(|c| comp(r, c)[k].is_some())))
        .collect();
    let n = runs.len() as f64;
    let mean = |c: usize, k: usize| {
        runs.iter()
            .map(|r| comp(r, c)[k].unwrap_or(0.0))
            .sum::<f64>()
            / n
    };
    let norm2: f64 = shared
        .iter()
        .map(|&k| mean(0, k).powi(2) + mean(1, k).powi(2) + 2.0 * mean(2, k).powi(2))
        .sum();
    let plain = [0, 1, 2].map(|c| {
        let f: Vec<Vec<Option<f64>>> = runs.iter().map(|r| comp(r, c)).collect();
        let refs: Vec<&[Option<f64>]> = f.iter().map(Vec::as_slice).collect();
        e_rel_at(&refs, &shared).1
    });
    let by_norm = [0, 1, 2].map(|c| {
        runs.iter()
            .map(|r| {
                let d: f64 = shared
                    .iter()
                    .map(|&k| (comp(r, c)[k].unwrap_or(0.0) - mean(c, k)).powi(2))
                    .sum();
                (d / norm2).sqrt()
            })
            .collect()
    });
    let near_zero = [0, 1, 2].map(|c| {
        let m2: f64 = shared.iter().map(|&k| mean(c, k).powi(2)).sum();
        m2 < 0.04 * norm2
    });
    Erel {
        plain,
        by_norm,
        near_zero,
        nodes: shared.len(),
    }
}

impl Erel {
    /// The largest e_rel over runs of component `c`, by the defined measure.
    pub fn worst(&self, c: usize) -> f64 {
        if self.near_zero[c] {
            self.by_norm[c].iter().copied().fold(0.0, f64::max)
        } else {
            self.plain[c].iter().flatten().copied().fold(0.0, f64::max)
        }
    }

    /// `D_xx 0.12, D_yy 0.3, D_xy 0.5 (by |D̄|: mean near 0)`.
    pub fn text(&self) -> String {
        (0..3)
            .map(|c| {
                format!(
                    "{} {}{}",
                    COMPONENTS[c],
                    num(self.worst(c)),
                    if self.near_zero[c] {
                        " (by |D̄|: mean near 0)"
                    } else {
                        ""
                    }
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// D of two runs (steady window) on their shared grid, as the studies compare them.
fn pair(ctx: &Ctx, a: &Scene, b: &Scene) -> anyhow::Result<(Shared, [RunStrain; 2])> {
    let kin = |s: &Scene| -> anyhow::Result<Kinematics> {
        let run = ctx.open(s, false)?;
        let (solved, _) = post::solve(&run, s)?;
        Ok(solved.result.kinematics[0].clone())
    };
    let (ka, kb) = (kin(a)?, kin(b)?);
    let grid = shared_grid(&[&ka, &kb]).ok_or_else(|| anyhow::anyhow!("no shared node"))?;
    let strain = |k: &Kinematics, label: &str| {
        let [dxx, dxy, dyy] = on_shared(k, &grid, 1.0);
        RunStrain {
            label: label.into(),
            value: 0.0,
            dxx,
            dxy,
            dyy,
        }
    };
    Ok((grid, [strain(&ka, "a"), strain(&kb, "b")]))
}

/// The noise floor of `base`: e_rel between seeds 1 and 2 along the line.
fn noise_floor(ctx: &Ctx, base: &Scene) -> anyhow::Result<Erel> {
    let mut other = base.clone();
    other.dem.seed = base.dem.seed + 1;
    let (grid, runs) = pair(ctx, base, &other)?;
    let h_cut = base.plough.depth;
    let nodes = line_nodes(&grid, 0.9 * h_cut, 2.0 * h_cut);
    Ok(erel(&[&runs[0], &runs[1]], &nodes))
}

/// `erel.csv`: per run, e_rel by both measures.
fn write_erel(path: &Path, labels: &[String], e: &Erel) -> anyhow::Result<()> {
    let mut t = Table::new(&[
        "run",
        "erel_dxx",
        "erel_dyy",
        "erel_dxy",
        "erel_dxx_by_norm",
        "erel_dyy_by_norm",
        "erel_dxy_by_norm",
        "line_nodes",
    ]);
    for (i, l) in labels.iter().enumerate() {
        let mut row = vec![Cell::from(l.as_str())];
        row.extend((0..3).map(|c| Cell::from(e.plain[c][i])));
        row.extend((0..3).map(|c| Cell::from(e.by_norm[c][i])));
        row.push(e.nodes.into());
        t.push(row);
    }
    t.write_csv(path)
}

/// A sensitivity figure: the study, e_rel over `members` (and over all), the noise floor.
struct Strain {
    study: crate::studies::sensitivity::Sensitivity,
    all: Erel,
    members: Erel,
    floor: Erel,
}

fn strain_figure(
    ctx: &Ctx,
    dir: &Path,
    base: &Scene,
    axis: Axis,
    values: &[f64],
    member: impl Fn(f64) -> bool,
) -> anyhow::Result<Strain> {
    let study = strain_study(&ctx.store, dir, base, axis, values)?;
    let h_cut = base.plough.depth;
    let nodes = line_nodes(&study.grid, study.line_y, 2.0 * h_cut);
    let all_runs: Vec<&RunStrain> = study.runs.iter().collect();
    let some: Vec<&RunStrain> = study.runs.iter().filter(|r| member(r.value)).collect();
    let labels = |rs: &[&RunStrain]| rs.iter().map(|r| r.label.clone()).collect::<Vec<_>>();
    let all = erel(&all_runs, &nodes);
    let members = erel(&some, &nodes);
    write_erel(&dir.join("erel_all.csv"), &labels(&all_runs), &all)?;
    write_erel(&dir.join("erel_members.csv"), &labels(&some), &members)?;
    let floor = noise_floor(ctx, base)?;
    write_erel(
        &dir.join("noise_floor.csv"),
        &["seed1".into(), "seed2".into()],
        &floor,
    )?;
    Ok(Strain {
        study,
        all,
        members,
        floor,
    })
}

fn list(values: &[f64]) -> String {
    values
        .iter()
        .map(|v| short(*v))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Runs Fig. 10.
pub fn run_mu(ctx: &Ctx, dir: &Path) -> anyhow::Result<Vec<Row>> {
    let values = &ctx.lists.mu;
    let s = strain_figure(ctx, dir, &ctx.base, Axis::Mu, values, |mu| mu <= 0.5)?;
    let ok = s.members.worst(0) <= 0.2 && s.members.worst(1) <= 0.2 && s.members.worst(2) <= 0.3;
    let how = format!(
        "built-in DEM at v_c = 10, scene `{}`, μ = {}; each run's steady window; Y = {} to X = \
         2H; e_rel (4.5), max over runs; noise floor = seed 2 (fig10/noise_floor.csv)",
        scene_name(ctx),
        list(values),
        num(s.study.line_y)
    );
    let mut rows = vec![Row {
        figure: "10".into(),
        statement: "normal strain rates within 20 % of their mean, shear within 30 %, for μ \
                    from 0.1 to 0.5"
            .into(),
        ours: format!(
            "μ ≤ 0.5: {}; noise floor {}",
            s.members.text(),
            s.floor.text()
        ),
        how: how.clone(),
        verdict: Verdict::of(ok, false),
        reason: if ok {
            String::new()
        } else {
            format!(
                "the spread between μ exceeds the paper's bounds{}",
                if (0..3).any(|c| s.members.worst(c) <= 2.0 * s.floor.worst(c)) {
                    "; some components are within twice the seed-to-seed noise floor, so the \
                     line is noise-limited there"
                } else {
                    ""
                }
            )
        },
    }];
    if values.iter().any(|&m| m > 0.5) {
        rows.push(Row {
            figure: "10".into(),
            statement: "μ = 1 reported apart (Fig. 10 spans 0.1–1)".into(),
            ours: format!("all μ including 1: {}", s.all.text()),
            how,
            verdict: Verdict::Partly,
            reason: "the paper gives no bound with μ = 1; ours is reported for comparison".into(),
        });
    }
    Ok(rows)
}

/// Runs Fig. 11: the change from d = 1 to 0.67 (the two largest scales) against the
/// saturation below (every scale ≤ 1, d ≤ 0.67), each against the seed-to-seed floor.
pub fn run_d(ctx: &Ctx, dir: &Path) -> anyhow::Result<Vec<Row>> {
    let values = &ctx.lists.d_scale;
    // Scales of d ≤ 0.67 (the saturation's) and of d ≥ 0.67 (the change's).
    let fine_scale: fn(f64) -> bool = |v| v <= 1.0 + 1e-9;
    let coarse_scale: fn(f64) -> bool = |v| v >= 1.0 - 1e-9;
    let s = strain_figure(ctx, dir, &ctx.base, Axis::D, values, fine_scale)?;
    let d0 = ctx.base.large_diameter();
    let above = |e: &Erel| {
        (0..3)
            .filter(|&c| e.worst(c) > 2.0 * s.floor.worst(c))
            .count()
    };
    // The change from d = 1 to 0.67: the runs at scale 1 and above.
    let coarse: Vec<&RunStrain> = s
        .study
        .runs
        .iter()
        .filter(|r| coarse_scale(r.value))
        .collect();
    let nodes = line_nodes(&s.study.grid, s.study.line_y, 2.0 * ctx.base.plough.depth);
    let change = erel(&coarse, &nodes);
    let fine = values.iter().filter(|&&v| fine_scale(v)).count();
    let (changed, saturated) = (above(&change), fine >= 2 && above(&s.members) == 0);
    let grains: Vec<String> = s.study.runs.iter().map(|r| r.label.clone()).collect();
    let ds = |keep: fn(f64) -> bool| {
        let d: Vec<String> = values
            .iter()
            .filter(|&&v| keep(v))
            .map(|v| num(v * d0))
            .collect();
        d.join(", ")
    };
    let saturation = if fine >= 2 {
        format!(
            "; d = {} (saturation): {}, {} of 3 above twice the floor",
            ds(fine_scale),
            s.members.text(),
            above(&s.members)
        )
    } else {
        String::new()
    };
    let (verdict, reason) = match (changed > 0, fine >= 2, saturated) {
        (true, true, true) => (Verdict::Reproduced, String::new()),
        (true, true, false) => (
            Verdict::Partly,
            "the larger d changes D beyond the noise floor, but D still changes below d = 0.67"
                .to_string(),
        ),
        (true, false, _) => (
            Verdict::Partly,
            "the larger d changes D beyond the noise floor; the saturation below is not tested"
                .to_string(),
        ),
        (false, ..) => (
            Verdict::NotReproduced,
            "the larger d does not change D beyond the seed-to-seed noise floor".to_string(),
        ),
    };
    Ok(vec![Row {
        figure: "11".into(),
        statement:
            "D changes drastically from d = 1 to 0.67 and saturates below (0.5, 0.25; 4 000 \
                    to 64 000 grains)"
                .into(),
        ours: format!(
            "d = {} (the change): {}, {changed} of 3 components above twice the floor{saturation}; \
             noise floor {}",
            ds(coarse_scale),
            change.text(),
            s.floor.text(),
        ),
        how: format!(
            "built-in DEM at v_c = 10, scene `{}`, runs {}; diameters scaled (ratio kept, dt ∝ d \
             below 1); e_rel (4.5) along Y = {} to X = 2H, max over runs",
            scene_name(ctx),
            grains.join(", "),
            num(s.study.line_y)
        ),
        verdict,
        reason,
    }])
}

/// Fig. 12's reach: the fraction of the line's largest |D| below which the bed counts as
/// undeformed, set before the runs.
const REACH_FRACTION: f64 = 0.1;

/// How far ahead the deformation reaches along the line `nodes` (ordered by X): the largest X
/// where |D| = √(D_xx² + D_yy² + 2D_xy²) is at least [`REACH_FRACTION`] of the line's largest.
fn reach(grid: &Shared, run: &RunStrain, nodes: &[usize]) -> Option<f64> {
    let nx = grid.nx();
    let norm = |k: usize| -> Option<f64> {
        let (xx, yy, xy) = (run.dxx[k]?, run.dyy[k]?, run.dxy[k]?);
        Some((xx * xx + yy * yy + 2.0 * xy * xy).sqrt())
    };
    let peak = nodes.iter().filter_map(|&k| norm(k)).fold(0.0, f64::max);
    nodes
        .iter()
        .filter(|&&k| norm(k).is_some_and(|d| peak > 0.0 && d >= REACH_FRACTION * peak))
        .map(|&k| (grid.i.0 + (k % nx) as i64) as f64 * grid.h)
        .reduce(f64::max)
}

/// Fig. 12's second claim: at low speed the deformation reaches farther ahead. Reproduced
/// when the reach along the line at the lowest speed exceeds that at the highest by at least
/// two grid steps; partly when by less.
fn reach_row(s: &crate::studies::sensitivity::Sensitivity, ctx: &Ctx) -> Row {
    let nodes = line_nodes(&s.grid, s.line_y, f64::INFINITY);
    let mut reaches: Vec<(f64, Option<f64>)> = s
        .runs
        .iter()
        .map(|r| (r.value, reach(&s.grid, r, &nodes)))
        .collect();
    reaches.sort_by(|a, b| a.0.total_cmp(&b.0));
    let text = reaches
        .iter()
        .map(|(v, x)| format!("v_c {}: X = {}", short(*v), x.map_or("—".into(), num)))
        .collect::<Vec<_>>()
        .join(", ");
    let ends = (
        reaches.first().and_then(|r| r.1),
        reaches.last().and_then(|r| r.1),
    );
    let (verdict, reason) = match ends {
        (Some(slow), Some(fast)) if slow - fast >= 2.0 * s.grid.h => {
            (Verdict::Reproduced, String::new())
        }
        (Some(slow), Some(fast)) if slow > fast => (
            Verdict::Partly,
            format!(
                "the reach grows at low speed by {}, under two grid steps",
                num(slow - fast)
            ),
        ),
        (Some(_), Some(_)) => (
            Verdict::NotReproduced,
            "the deformation does not reach farther at the lowest speed than at the highest".into(),
        ),
        _ => (
            Verdict::NotYetRun,
            "a run has no strain rate on the line".into(),
        ),
    };
    Row {
        figure: "12".into(),
        statement: "at low speed the deformation reaches farther ahead of the plough (Fig. 12)"
            .into(),
        ours: format!("reach along Y = {}: {text}", num(s.line_y)),
        how: format!(
            "the runs of the row above, scene `{}`; reach = the largest X along the line where \
             |D| is at least {REACH_FRACTION} of the line's largest; the lowest speed's reach \
             beyond the highest's by two grid steps (2h = {}) reproduced, set before the runs",
            scene_name(ctx),
            num(2.0 * s.grid.h)
        ),
        verdict,
        reason,
    }
}

/// Runs Fig. 12 (at μ = 0.5, the paper's; the quick set at its base μ).
pub fn run_vc(ctx: &Ctx, dir: &Path) -> anyhow::Result<Vec<Row>> {
    let mu = ctx.lists.mu_fig7_12;
    let base = with_mu(&ctx.base, mu)?;
    let values = &ctx.lists.vc;
    let s = strain_figure(ctx, dir, &base, Axis::Vc, values, |_| true)?;
    let diffs = (0..3)
        .filter(|&c| s.all.worst(c) > 2.0 * s.floor.worst(c))
        .count();
    let reach = reach_row(&s.study, ctx);
    Ok(vec![
        Row {
            figure: "12".into(),
            statement: "strain rates change with ploughing speed (v_c 0.1–10)".into(),
            ours: format!(
                "v_c = {}, D / v_c: {}; noise floor (μ = {}, D) {}; {} of 3 components above twice \
             the floor",
                list(values),
                s.all.text(),
                short(mu),
                s.floor.text(),
                diffs
            ),
            how: format!(
                "built-in DEM at μ = {}, scene `{}`; D / v_c compared (`studies::sensitivity`); \
             e_rel (4.5) along Y = {}",
                short(mu),
                scene_name(ctx),
                num(s.study.line_y)
            ),
            verdict: if diffs > 0 {
                Verdict::Partly
            } else {
                Verdict::NotReproduced
            },
            reason: format!(
                "over v_c = {} D / v_c {}; v_c below {} is not in the lists",
                list(values),
                if diffs > 0 {
                    "does change beyond the noise floor"
                } else {
                    "does not change beyond the noise floor"
                },
                values.first().map_or("—".into(), |v| short(*v))
            ),
        },
        reach,
    ])
}

/// Runs Fig. 7 (μ = 0.5, v_c = 10, as the paper; the quick set at its base μ).
pub fn run_rotation(ctx: &Ctx, dir: &Path) -> anyhow::Result<Vec<Row>> {
    let mu = ctx.lists.mu_fig7_12;
    let off = with_mu(&ctx.base, mu)?;
    let mut on = off.clone();
    on.grains.rotation = true;
    let (grid, runs) = pair(ctx, &off, &on)?;
    let h_cut = off.plough.depth;
    let line_y = 0.9 * h_cut;
    let nodes = line_nodes(&grid, line_y, 2.0 * h_cut);
    let e = erel(&[&runs[0], &runs[1]], &nodes);
    write_erel(
        &dir.join("erel.csv"),
        &["no rotation".into(), "rotation".into()],
        &e,
    )?;
    profiles(dir, &grid, &runs, &nodes, line_y)?;
    let floor = noise_floor(ctx, &off)?;
    let ok = (0..2).all(|c| e.worst(c) <= 2.0 * floor.worst(c));
    Ok(vec![Row {
        figure: "7".into(),
        statement: "restricting grain rotation has no significant effect on D along y = 9, except \
                    D_xy near the plough"
            .into(),
        ours: format!(
            "rotation on vs off: {}; noise floor {}",
            e.text(),
            floor.text()
        ),
        how: format!(
            "built-in DEM at μ = {}, v_c = 10, scene `{}`, `grains.rotation` on and off; e_rel \
             (4.5) along Y = {}; no effect if D_xx and D_yy within twice the seed noise floor",
            short(mu),
            scene_name(ctx),
            num(line_y)
        ),
        verdict: Verdict::of(ok, false),
        reason: if ok {
            String::new()
        } else {
            "rotation changes the normal strain rates by more than twice the seed-to-seed noise"
                .into()
        },
    }])
}

/// `fig07.csv` and `fig07_*.png`: each component along the line, rotation off and on.
fn profiles(
    dir: &Path,
    grid: &Shared,
    runs: &[RunStrain; 2],
    nodes: &[usize],
    line_y: f64,
) -> anyhow::Result<()> {
    let nx = grid.nx();
    let x = |k: usize| (grid.i.0 + (k % nx) as i64) as f64 * grid.h;
    let comp = |r: &RunStrain, c: usize| [&r.dxx, &r.dyy, &r.dxy][c].clone();
    let mut t = Table::new(&[
        "X", "dxx_off", "dyy_off", "dxy_off", "dxx_on", "dyy_on", "dxy_on",
    ]);
    for &k in nodes {
        let vals: Vec<Option<f64>> = runs
            .iter()
            .flat_map(|r| (0..3).map(move |c| comp(r, c)[k]))
            .collect();
        if vals.iter().any(Option::is_none) {
            continue;
        }
        let mut row = vec![Cell::from(x(k))];
        row.extend(vals.into_iter().map(Cell::from));
        t.push(row);
    }
    t.write_csv(&dir.join("fig07.csv"))?;
    for (c, name) in ["dxx", "dyy", "dxy"].iter().enumerate() {
        let series: Vec<Series> = runs
            .iter()
            .zip(["no rotation", "rotation"])
            .map(|(r, label)| {
                let points = nodes
                    .iter()
                    .filter_map(|&k| comp(r, c)[k].map(|v| (x(k), v)))
                    .collect();
                Series::line(label.into(), points)
            })
            .collect();
        let labels = Labels {
            title: format!(
                "{} along Y = {line_y}, rotation on and off (Fig. 7)",
                COMPONENTS[c]
            ),
            x: "X, distance ahead of the tip (d.u.)".into(),
            y: format!("{} (1/t.u.)", COMPONENTS[c]),
        };
        lines(&dir.join(format!("fig07_{name}")), &labels, &series)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strain(dxx: &[f64], dyy: &[f64], dxy: &[f64]) -> RunStrain {
        let o = |v: &[f64]| v.iter().map(|&x| Some(x)).collect();
        RunStrain {
            label: String::new(),
            value: 0.0,
            dxx: o(dxx),
            dyy: o(dyy),
            dxy: o(dxy),
        }
    }

    #[test]
    fn a_component_with_a_zero_mean_is_normalised_by_the_tensor() {
        let a = strain(&[1.0, 1.0], &[-1.0, -1.0], &[0.1, -0.1]);
        let b = strain(&[1.0, 1.0], &[-1.0, -1.0], &[-0.1, 0.1]);
        let e = erel(&[&a, &b], &[0, 1]);
        assert!(e.near_zero[2] && !e.near_zero[0]);
        // D̄_xy = 0: eq. 4.5 undefined; by |D̄|² = 2 per node: √(2 · 0.01 / 4)
        assert_eq!(e.plain[2], vec![None, None]);
        assert!((e.by_norm[2][0] - (0.02f64 / 4.0).sqrt()).abs() < 1e-12);
        assert_eq!(e.worst(0), 0.0);
        assert!((e.worst(2) - (0.005f64).sqrt()).abs() < 1e-12);
    }

    /// |D| = e^{−X} along a line of 12 nodes from X = −1 (h = 0.5), D_yy and D_xy zero but
    /// one node without strain rates: the reach is the last node with e^{−X} ≥ 0.1 of the
    /// peak e^{1}, X ≤ ln 10 − 1 = 1.30, so X = 1.
    #[test]
    fn the_reach_is_the_farthest_node_above_a_tenth_of_the_peak() {
        let grid = Shared {
            h: 0.5,
            i: (-2, 9),
            j: (0, 0),
        };
        let xs: Vec<f64> = (-2..=9).map(|i| i as f64 * 0.5).collect();
        let dxx: Vec<f64> = xs.iter().map(|x| (-x).exp()).collect();
        let zero = vec![0.0; xs.len()];
        let mut run = strain(&dxx, &zero, &zero);
        run.dxx[5] = None;
        let nodes: Vec<usize> = (0..xs.len()).collect();
        assert_eq!(reach(&grid, &run, &nodes), Some(1.0));
        let flat = strain(&zero, &zero, &zero);
        assert_eq!(reach(&grid, &flat, &nodes), None);
    }
}
