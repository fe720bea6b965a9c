//! `velocity.csv`: the binned field before any smoothing (issue 2; DESIGN §4.2).
//!
//! Header `X,Y,vx,vy,count,solid_fraction`; one row per occupied node, masked nodes left out;
//! `count` is the number of pooled samples. Nodes behind the face are kept.

use crate::grid::{Grid, Window};
use std::fmt::Write as _;

/// The CSV text of one window.
pub fn render(grid: &Grid, w: &Window) -> String {
    let mut out = String::from("X,Y,vx,vy,count,solid_fraction\n");
    for k in 0..grid.len() {
        if !w.occupied(k) {
            continue;
        }
        let (ix, iy) = grid.coords(k);
        writeln!(
            out,
            "{},{},{},{},{},{}",
            grid.x(ix),
            grid.y(iy),
            w.vx[k],
            w.vy[k],
            w.count[k],
            w.solid_fraction[k]
        )
        .expect("writing to a String");
    }
    out
}

/// Pools windows into one (sample-weighted means), for the steady view of a developing run.
pub fn pooled(windows: &[Window]) -> Window {
    let first = &windows[0];
    let n = first.count.len();
    let mut w = Window {
        t_start: first.t_start,
        t_end: windows.last().map_or(first.t_end, |l| l.t_end),
        t_mid: 0.0,
        samples_in_time: windows.iter().map(|w| w.samples_in_time).sum(),
        vx: vec![f64::NAN; n],
        vy: vec![f64::NAN; n],
        count: vec![0; n],
        solid_fraction: vec![0.0; n],
        column_presence: vec![0; first.column_presence.len()],
        dem_pressure: None,
    };
    w.t_mid = 0.5 * (w.t_start + w.t_end);
    let total = w.samples_in_time.max(1) as f64;
    for k in 0..n {
        let (mut sx, mut sy) = (0.0, 0.0);
        for win in windows.iter().filter(|win| win.count[k] > 0) {
            w.count[k] += win.count[k];
            sx += win.vx[k] * win.count[k] as f64;
            sy += win.vy[k] * win.count[k] as f64;
        }
        for win in windows {
            w.solid_fraction[k] += win.solid_fraction[k] * win.samples_in_time as f64 / total;
        }
        if w.count[k] > 0 {
            w.vx[k] = sx / w.count[k] as f64;
            w.vy[k] = sy / w.count[k] as f64;
        }
    }
    for (c, slot) in w.column_presence.iter_mut().enumerate() {
        *slot = windows.iter().map(|win| win.column_presence[c]).sum();
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masked_nodes_are_left_out() {
        let grid = Grid {
            h: 0.5,
            i0: -1,
            j0: 2,
            nx: 2,
            ny: 1,
        };
        let w = Window {
            t_start: 0.0,
            t_end: 1.0,
            t_mid: 0.5,
            samples_in_time: 2,
            vx: vec![1.5, f64::NAN],
            vy: vec![-0.25, f64::NAN],
            count: vec![3, 0],
            solid_fraction: vec![0.75, 0.0],
            column_presence: vec![2, 0],
            dem_pressure: None,
        };
        assert_eq!(
            render(&grid, &w),
            "X,Y,vx,vy,count,solid_fraction\n-0.5,1,1.5,-0.25,3,0.75\n"
        );
        let p = pooled(&[w.clone(), w]);
        assert_eq!((p.count[0], p.vx[0], p.samples_in_time), (6, 1.5, 4));
        assert_eq!(p.solid_fraction[0], 0.75);
    }
}
