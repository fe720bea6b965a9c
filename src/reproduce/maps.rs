//! Figs. 5, 6, 13 (V, D and dilatation maps) and 16 (the DEM's pressure, eq. 5.7, against
//! ESPM's, eq. 5.6), on the base run's steady window as one time window.
//!
//! The maps are the pipeline's (`pipeline::plots::field_maps`); the rows measure what the
//! paper says of them, each with the criterion set before the run:
//! - Fig. 5: the bed far ahead comes at −v_c in the plough frame (median V_x / v_c over
//!   X ∈ [2H, 3H], 0 ≤ Y ≤ H/2 within 5 % of −1), and grains rise along the face (mean V_y > 0
//!   over the flowing nodes);
//! - Fig. 6: high strain rates near the tip (|D|_max of the bed below H_bed within H/2 of the
//!   tip);
//! - Fig. 13: volume preserved in the bulk (median |tr D| / |D| over the flowing nodes below
//!   0.2) and the largest dilatation at the tip (max |tr D| below H_bed within H/2 of it);
//! - Fig. 16: a high-pressure region at the tip in both fields: the mean pressure within H/4
//!   of the tip at least twice the mean over the bed (0 ≤ Y ≤ H_bed) outside it.
//!
//! Outputs: `DIR/fig05-06-13/plots/*.png` and `fields.csv` (X, Y, V, D, |D|, tr D per valid
//! node); `DIR/fig16/fig16_dem.png`, `fig16_espm.png` and `fig16.csv` (X, Y, both pressures).

use super::{Ctx, Row, Verdict, num};
use crate::kinematics::Kinematics;
use crate::kinetics::yield_region::material;
use crate::kinetics::{Face, KineticsResult};
use crate::plot::{FieldMap, Labels, field_map};
use crate::studies::post;
use crate::studies::table::{Cell, Table};
use crate::util::stats::median;
use std::path::Path;

/// The base run's steady window, solved: its kinematics and kinetics.
fn solved(
    ctx: &Ctx,
) -> anyhow::Result<(
    crate::pipeline::Solved,
    std::rc::Rc<crate::pipeline::BinnedRun>,
)> {
    let run = ctx.open(&ctx.base, false)?;
    let (s, _) = post::solve(&run, &ctx.base)?;
    Ok((s, run))
}

/// Distance of node `k` from the tip.
fn from_tip(kin: &Kinematics, k: usize) -> f64 {
    let (ix, iy) = kin.grid.coords(k);
    kin.grid.x(ix).hypot(kin.grid.y(iy))
}

/// The node of the largest `f(k)` among `keep`.
fn argmax(n: usize, keep: impl Fn(usize) -> bool, f: impl Fn(usize) -> f64) -> Option<usize> {
    (0..n)
        .filter(|&k| keep(k) && f(k).is_finite())
        .max_by(|&a, &b| f(a).total_cmp(&f(b)))
}

/// Runs Figs. 5, 6 and 13.
pub fn run_maps(ctx: &Ctx, dir: &Path) -> anyhow::Result<Vec<Row>> {
    let scene = &ctx.base;
    let (solved, _) = solved(ctx)?;
    crate::pipeline::plots::field_maps(dir, &solved.result, scene)?;
    let (kin, k) = (&solved.result.kinematics[0], &solved.result.kinetics[0]);
    write_fields(&dir.join("fields.csv"), kin)?;
    let g = kin.grid;
    let h_cut = scene.plough.depth;
    let bed = material(kin, &Face::new(scene.plough.angle_deg), &k.surface);
    let y_of = |n: usize| g.y(g.coords(n).1);
    let x_of = |n: usize| g.x(g.coords(n).0);
    let below = |n: usize| bed[n] && y_of(n) <= k.surface.h_bed;
    let far: Vec<f64> = (0..g.len())
        .filter(|&n| bed[n] && (2.0 * h_cut..=3.0 * h_cut).contains(&x_of(n)))
        .filter(|&n| (0.0..=0.5 * h_cut).contains(&y_of(n)))
        .map(|n| kin.vx[n] / scene.plough.speed)
        .collect();
    let far_vx = median(far).unwrap_or(f64::NAN);
    let flowing: Vec<usize> = (0..g.len()).filter(|&n| k.flowing[n]).collect();
    let rise = flowing.iter().map(|&n| kin.vy[n]).sum::<f64>() / flowing.len().max(1) as f64;
    let d_at = argmax(g.len(), below, |n| kin.dnorm[n]);
    let dil_at = argmax(g.len(), below, |n| kin.dilatation[n].abs());
    let ratio = median(
        flowing
            .iter()
            .filter(|&&n| kin.dnorm[n] > 0.0)
            .map(|&n| kin.dilatation[n].abs() / kin.dnorm[n])
            .collect(),
    )
    .unwrap_or(f64::NAN);
    let at = |n: Option<usize>| {
        n.map_or("—".to_string(), |n| {
            format!(
                "({}, {}), {} from the tip",
                num(x_of(n)),
                num(y_of(n)),
                num(from_tip(kin, n))
            )
        })
    };
    let near = |n: Option<usize>| n.is_some_and(|n| from_tip(kin, n) <= 0.5 * h_cut);
    let how = format!(
        "built-in DEM, scene `{}`, steady window as one time window; maps in fig05-06-13/plots/",
        if ctx.quick { "quick" } else { "paper" }
    );
    let ok5 = (far_vx + 1.0).abs() < 0.05 && rise > 0.0;
    let ok13 = ratio < 0.2 && near(dil_at);
    Ok(vec![
        Row {
            figure: "5".into(),
            statement: "V in the plough frame: the bed ahead comes at −v_c; grains rise along \
                        the face (maps, Fig. 5)"
                .into(),
            ours: format!(
                "far-field V_x / v_c = {}; mean V_y over the flowing region {}",
                num(far_vx),
                num(rise)
            ),
            how: format!(
                "{how}; median over X in [2H, 3H], 0 ≤ Y ≤ H/2; within 5 % of −1 and V_y > 0"
            ),
            verdict: Verdict::of(ok5, false),
            reason: if ok5 {
                String::new()
            } else {
                format!(
                    "the bed 2H–3H ahead already moves with the plough at {} v_c (lab frame): the \
                     disturbance reaches beyond 2H{}",
                    num(1.0 + far_vx),
                    if rise > 0.0 {
                        ""
                    } else {
                        "; and no rise along the face"
                    }
                )
            },
        },
        Row {
            figure: "6".into(),
            statement: "high strain rates near the plough's tip (Fig. 6)".into(),
            ours: format!("|D|_max below H_bed at {}", at(d_at)),
            how: format!("{how}; within H/2 of the tip"),
            verdict: Verdict::of(near(d_at), false),
            reason: if near(d_at) {
                String::new()
            } else {
                "the largest |D| lies farther than H/2 from the tip".into()
            },
        },
        Row {
            figure: "13".into(),
            statement: "volume preserved in the bulk; the largest dilatation at the tip (Fig. 13)"
                .into(),
            ours: format!(
                "median |tr D| / |D| over the flowing nodes {}; max |tr D| below H_bed at {}",
                num(ratio),
                at(dil_at)
            ),
            how: format!("{how}; ratio below 0.2 and the max within H/2 of the tip"),
            verdict: Verdict::of(ok13, ratio < 0.2 || near(dil_at)),
            reason: if ok13 {
                String::new()
            } else {
                format!(
                    "{}{}",
                    if ratio < 0.2 {
                        ""
                    } else {
                        "the flowing bulk dilates (|tr D| not small against |D|); "
                    },
                    if near(dil_at) {
                        ""
                    } else {
                        "the largest dilatation is not at the tip"
                    }
                )
            },
        },
    ])
}

/// `fields.csv`: the valid nodes' V, D, |D| and tr D.
fn write_fields(path: &Path, kin: &Kinematics) -> anyhow::Result<()> {
    let g = kin.grid;
    let mut t = Table::new(&[
        "X",
        "Y",
        "vx",
        "vy",
        "dxx",
        "dyy",
        "dxy",
        "dnorm",
        "dilatation",
    ]);
    for n in (0..g.len()).filter(|&n| kin.valid[n]) {
        let (ix, iy) = g.coords(n);
        t.push(
            [
                g.x(ix),
                g.y(iy),
                kin.vx[n],
                kin.vy[n],
                kin.dxx[n],
                kin.dyy[n],
                kin.dxy[n],
                kin.dnorm[n],
                kin.dilatation[n],
            ]
            .map(Cell::from)
            .to_vec(),
        );
    }
    t.write_csv(path)
}

/// The mean of `p` within H/4 of the tip over the mean over the rest of the bed below
/// H_bed (Y ≥ 0).
fn tip_ratio(kin: &Kinematics, k: &KineticsResult, bed: &[bool], p: &[f64], h_cut: f64) -> f64 {
    let g = kin.grid;
    let (mut near, mut rest) = (Vec::new(), Vec::new());
    for n in (0..g.len()).filter(|&n| bed[n] && p[n].is_finite()) {
        let y = g.y(g.coords(n).1);
        if from_tip(kin, n) <= 0.25 * h_cut {
            near.push(p[n]);
        } else if (0.0..=k.surface.h_bed).contains(&y) {
            rest.push(p[n]);
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    mean(&near) / mean(&rest)
}

/// Runs Fig. 16.
pub fn run_pressure(ctx: &Ctx, dir: &Path) -> anyhow::Result<Vec<Row>> {
    let scene = &ctx.base;
    let (solved, run) = solved(ctx)?;
    let (kin, k) = (&solved.result.kinematics[0], &solved.result.kinetics[0]);
    let w = &run.collected.field.windows[0];
    let dem = w
        .dem_pressure
        .as_ref()
        .ok_or_else(|| anyhow::anyhow!("the dumps carry no `pressure` column (eq. 5.7)"))?;
    let g = kin.grid;
    let bed = material(kin, &Face::new(scene.plough.angle_deg), &k.surface);
    let dem_valid: Vec<bool> = (0..g.len()).map(|n| bed[n] && dem[n].is_finite()).collect();
    let espm_valid: Vec<bool> = k.pressure.iter().map(|p| p.is_finite()).collect();
    let mut t = Table::new(&["X", "Y", "p_dem", "p_espm"]);
    for n in (0..g.len()).filter(|&n| dem_valid[n] || espm_valid[n]) {
        let (ix, iy) = g.coords(n);
        t.push(vec![
            g.x(ix).into(),
            g.y(iy).into(),
            Cell::from(dem_valid[n].then_some(dem[n])),
            Cell::from(espm_valid[n].then_some(k.pressure[n])),
        ]);
    }
    t.write_csv(&dir.join("fig16.csv"))?;
    let axis = |a: &str| format!("{a} from the tip (d.u.)");
    for (name, title, values, valid) in [
        (
            "fig16_dem",
            "DEM pressure per grain, eq. 5.7 (Fig. 16a)",
            dem,
            &dem_valid,
        ),
        (
            "fig16_espm",
            "ESPM pressure p, eq. 5.6 (Fig. 16b)",
            &k.pressure,
            &espm_valid,
        ),
    ] {
        field_map(
            &dir.join(name),
            &FieldMap {
                grid: &g,
                values,
                valid,
                labels: Labels {
                    title: title.into(),
                    x: axis("X"),
                    y: axis("Y"),
                },
                bar: "p, a stress (LJ stress units)".into(),
                plough: Some((scene.plough.angle_deg, k.force.y_top)),
                overlays: Vec::new(),
            },
        )?;
    }
    let h_cut = scene.plough.depth;
    let dem_ratio = tip_ratio(kin, k, &dem_valid, dem, h_cut);
    let espm_ratio = tip_ratio(kin, k, &espm_valid, &k.pressure, h_cut);
    let ok = dem_ratio >= 2.0 && espm_ratio >= 2.0;
    let either = dem_ratio >= 2.0 || espm_ratio >= 2.0;
    let boundary = k
        .dem_pressure
        .as_deref()
        .and_then(|p| boundary_row(k, p, scene.gravity));
    Ok(std::iter::once(Row {
        figure: "16".into(),
        statement: "a high-pressure region develops near the tip, in the DEM's (5.7) and in \
                    ESPM's (5.6) pressure"
            .into(),
        ours: format!(
            "mean p within H/4 of the tip over the bed's mean elsewhere: DEM {}, ESPM {}",
            num(dem_ratio),
            num(espm_ratio)
        ),
        how: format!(
            "built-in DEM (`pressure` column, binned as dem_pressure), scene `{}`, steady window; \
             ratio ≥ 2 in both reproduced; fig16/fig16.csv",
            if ctx.quick { "quick" } else { "paper" }
        ),
        verdict: Verdict::of(ok, either),
        reason: if ok {
            String::new()
        } else {
            format!(
                "{} shows no pressure at the tip above twice the bed's",
                if dem_ratio < 2.0 && espm_ratio < 2.0 {
                    "neither"
                } else if dem_ratio < 2.0 {
                    "the DEM"
                } else {
                    "ESPM"
                }
            )
        },
    })
    .chain(boundary)
    .collect())
}

/// The DEM's continuum pressure over ρg(Y_s − Y) at X_b, the last node of each integrated run
/// of three nodes or more in 0 ≤ Y ≤ H_bed: where the ODE (5.6) starts lithostatic (§5.2.1).
fn boundary_ratios(k: &KineticsResult, dem: &[f64], gravity: f64) -> Vec<f64> {
    let g = k.grid;
    (0..g.ny)
        .filter(|&iy| (0.0..=k.surface.h_bed).contains(&g.y(iy)))
        .filter_map(|iy| {
            let run: Vec<usize> = (0..g.nx)
                .filter(|&ix| k.integrated[g.index(ix, iy)])
                .collect();
            let &ix = run.last().filter(|_| run.len() >= 3)?;
            let depth = k.surface.over(&g, ix, iy)? - g.y(iy);
            let p = dem[g.index(ix, iy)];
            (depth > 0.0 && p.is_finite()).then(|| p / (k.rho * gravity * depth))
        })
        .collect()
}

/// The row of §5.2.1's lithostatic rigid region, where the DEM's pressure is known.
fn boundary_row(k: &KineticsResult, dem: &[f64], gravity: f64) -> Option<Row> {
    let ratios = boundary_ratios(k, dem, gravity);
    let (lo, hi) = ratios
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &r| {
            (a.min(r), b.max(r))
        });
    let m = median(ratios)?;
    let off = (m - 1.0).abs();
    Some(Row {
        figure: "16".into(),
        statement: "the pressure in the rigid region is lithostatic (§5.2.1: where the ODE \
                    (5.6) starts, at the yield boundary X_b)"
            .into(),
        ours: format!(
            "the DEM's pressure as a continuum stress at X_b over ρg(Y_s − Y): median {} \
             (range {}–{})",
            num(m),
            num(lo),
            num(hi)
        ),
        how: "the same solve; dem_pressure (solid fraction × the grains' mean p_i, eq. 5.7) at \
              the last node of each row's integrated run of three nodes or more, 0 ≤ Y ≤ H_bed; \
              within 20% of 1 reproduced, within 50% partly"
            .into(),
        verdict: Verdict::of(off <= 0.2, off <= 0.5),
        reason: if off <= 0.2 {
            String::new()
        } else {
            "the bed ahead of the flowing wedge carries the plough's push without flowing \
             (|D| below β|D|_max): at low speed it sits at the rheology's passive limit, \
             p (1 − k/√2) = ρg(Y_s − Y), and the plough slows it, whose momentum flux loads \
             X_b at speed (docs/validation/NOTES.md 19–29)"
                .into()
        },
    })
}
