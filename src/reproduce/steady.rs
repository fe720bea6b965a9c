//! Fig. 2: the velocity V along y = 9 (0.9 H above the tip) at five instants of the steady
//! window (the tip from x = 50 to 130), their mean and spread. Each instant is a time window
//! of 15 large diameters of travel (paper §4.1); five are taken evenly from those of the
//! steady window. Steadiness is measured by the spread ratio of each component: the rms over
//! X of the standard deviation between instants, over the rms of the mean speed |V| along the
//! line. Criterion (set before the run): below 0.1 reproduced, below 0.2 partly.
//!
//! Outputs in `DIR/fig02/`: `fig02.csv` (X; V_x and V_y at each instant; their means and
//! spreads), `fig02_vx.png`, `fig02_vy.png`.

use super::{Ctx, Row, Verdict, num};
use crate::plot::{Labels, Series, lines};
use crate::studies::post;
use crate::studies::table::{Cell, Table};
use crate::util::stats::mean_sd;
use std::path::Path;

/// Up to five evenly spaced indices of `n`.
pub fn five(n: usize) -> Vec<usize> {
    let k = n.min(5);
    let mut v: Vec<usize> = (0..k)
        .map(|i| {
            if k == 1 {
                0
            } else {
                (i * (n - 1) + (k - 1) / 2) / (k - 1)
            }
        })
        .collect();
    v.dedup();
    v
}

/// rms of the standard deviation over rms of the mean speed (see the module documentation).
pub fn spread_ratio(sd: &[f64], speed: &[f64]) -> f64 {
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt();
    rms(sd) / rms(speed)
}

/// V_x (`c` = 0) or V_y of a window.
fn component(kin: &crate::kinematics::Kinematics, c: usize) -> &[f64] {
    if c == 0 { &kin.vx } else { &kin.vy }
}

/// Runs Fig. 2.
pub fn run(ctx: &Ctx, dir: &Path) -> anyhow::Result<Vec<Row>> {
    let scene = &ctx.base;
    let run = ctx.open(scene, true)?;
    let (solved, _) = post::solve(&run, scene)?;
    let kins = &solved.result.kinematics;
    anyhow::ensure!(
        kins.len() >= 2,
        "the steady window holds {} time window of 15 large diameters: no spread",
        kins.len()
    );
    let picks = five(kins.len());
    let g = kins[0].grid;
    let y_line = 0.9 * scene.plough.depth;
    let iy = g
        .row_of(y_line)
        .ok_or_else(|| anyhow::anyhow!("Y = {y_line} is not on the grid"))?;
    let nodes: Vec<usize> = (0..g.nx)
        .map(|ix| g.index(ix, iy))
        .filter(|&k| picks.iter().all(|&w| kins[w].valid[k]))
        .collect();
    anyhow::ensure!(
        nodes.len() >= 3,
        "fewer than 3 valid nodes along Y = {y_line}"
    );
    let x0 = crate::dem::plough::start_x(scene);
    let tips: Vec<f64> = picks
        .iter()
        .map(|&w| x0 + scene.plough.speed * kins[w].t)
        .collect();
    let mut header = vec!["X".to_string()];
    for c in ["vx", "vy"] {
        for t in &tips {
            header.push(format!("{c}_tip{:.0}", t));
        }
        header.push(format!("{c}_mean"));
        header.push(format!("{c}_spread"));
    }
    let names: Vec<&str> = header.iter().map(String::as_str).collect();
    let mut table = Table::new(&names);
    let (mut sd, mut speed) = ([Vec::new(), Vec::new()], Vec::new());
    let mut means = [Vec::new(), Vec::new()];
    for &k in &nodes {
        let mut row = vec![Cell::from(g.x(k % g.nx))];
        let mut m = [0.0; 2];
        for c in 0..2 {
            let v: Vec<f64> = picks.iter().map(|&w| component(&kins[w], c)[k]).collect();
            let (mean, spread) = mean_sd(&v);
            row.extend(v.iter().map(|&x| Cell::from(x)));
            row.push(mean.into());
            row.push(spread.into());
            sd[c].push(spread);
            means[c].push(mean);
            m[c] = mean;
        }
        speed.push(m[0].hypot(m[1]));
        table.push(row);
    }
    table.write_csv(&dir.join("fig02.csv"))?;
    let xs: Vec<f64> = nodes.iter().map(|&k| g.x(k % g.nx)).collect();
    for (c, name) in ["vx", "vy"].iter().enumerate() {
        let mut series: Vec<Series> = picks
            .iter()
            .zip(&tips)
            .map(|(&w, t)| {
                let points = nodes
                    .iter()
                    .map(|&k| (g.x(k % g.nx), component(&kins[w], c)[k]))
                    .collect();
                Series::line(format!("tip at x = {t:.0}"), points)
            })
            .collect();
        series.push(Series::mean_spread(
            xs.iter().copied().zip(means[c].iter().copied()).collect(),
            sd[c].clone(),
        ));
        let sym = ["V_x", "V_y"][c];
        let labels = Labels {
            title: format!(
                "{sym} along Y = {y_line} at {} instants (Fig. 2)",
                picks.len()
            ),
            x: "X, distance from the tip (d.u.)".into(),
            y: format!("{sym} (d.u./t.u.), plough frame"),
        };
        lines(&dir.join(format!("fig02_{name}")), &labels, &series)?;
    }
    let ratios = [spread_ratio(&sd[0], &speed), spread_ratio(&sd[1], &speed)];
    let worst = ratios[0].max(ratios[1]);
    let verdict = Verdict::of(worst < 0.1, worst < 0.2);
    let reason = match verdict {
        Verdict::Reproduced => String::new(),
        _ => format!(
            "the instants differ by {} of the mean speed along the line",
            num(worst)
        ),
    };
    let window = crate::dem::demo::window_line(scene).unwrap_or_default();
    Ok(vec![Row {
        figure: "2".into(),
        statement: "steady flow while the tip moves from x = 50 to 130 (V along y = 9 at five \
                    instants overlaps)"
            .into(),
        ours: format!(
            "spread ratio V_x {}, V_y {} ({} instants, tip at x = {})",
            num(ratios[0]),
            num(ratios[1]),
            picks.len(),
            tips.iter()
                .map(|t| format!("{t:.0}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        how: format!(
            "built-in DEM, scene `{}`; {window}; windows of 15 large diameters; Y = {y_line}, {} \
             nodes; ratio = rms_X(sd over instants) / rms_X(|mean V|); < 0.1 reproduced, < 0.2 \
             partly",
            if ctx.quick { "quick" } else { "paper" },
            nodes.len()
        ),
        verdict,
        reason,
    }])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn five_instants_are_spread_over_the_windows() {
        assert_eq!(five(8), vec![0, 2, 4, 5, 7]);
        assert_eq!(five(5), vec![0, 1, 2, 3, 4]);
        assert_eq!(five(2), vec![0, 1]);
        assert_eq!(five(1), vec![0]);
    }

    #[test]
    fn the_spread_ratio_is_relative_to_the_speed() {
        assert!((spread_ratio(&[1.0, 1.0], &[10.0, 10.0]) - 0.1).abs() < 1e-12);
    }
}
