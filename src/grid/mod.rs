//! The square grid of the plough frame (paper §4.1, Fig. 4; docs/METHOD.md §4.2, §5).
//!
//! Node (i, j) sits at (X, Y) = (i h, j h) from the plough's tip and owns the cell
//! [X − h/2, X + h/2) × [Y − h/2, Y + h/2). Fields are stored row-major: rows are lines of
//! constant Y (index `iy`), running in X (index `ix`), so `index(ix, iy) = iy * nx + ix`.
//! Lengths are in the scene's units.

use serde::Serialize;

pub mod bin;

/// The most grid nodes a run may hold, summed over its time windows: 2²¹ = 2 097 152 (e.g.
/// 1448 × 1448 nodes in one window, or 20 windows of 100 000). The paper's grid is about
/// 200 × 60 nodes; a bound keeps a stray sample or a tiny `h` from taking all memory: the
/// binning holds at most 48 bytes per node per part of the run (two parts per thread), the
/// solve a few hundred bytes per node.
pub const MAX_NODES: usize = 1 << 21;

/// A grid that would exceed [`MAX_NODES`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "the grid would have {nodes} nodes ({} × {} at h = {h:?}{per_window}), more than the {max} allowed: use a coarser grid (--grid, espm.grid) or a smaller region of interest (--region, espm.region)",
    count(*nx),
    count(*ny),
    nodes = count(nx.saturating_mul(*ny).saturating_mul(*windows as u128)),
    per_window = if *windows > 1 { format!(", in each of {windows} windows") } else { String::new() },
    max = MAX_NODES
)]
pub struct GridTooLarge {
    pub nx: u128,
    pub ny: u128,
    pub h: f64,
    pub windows: usize,
}

/// A node count for messages: exact up to 10¹², then in e-notation (and "over" once node
/// indices saturated at ±2⁶³).
fn count(n: u128) -> String {
    match n {
        0..1_000_000_000_000 => n.to_string(),
        _ if n >= 1 << 64 => format!("over {:.1e}", (1u128 << 64) as f64),
        _ => format!("{:.3e}", n as f64),
    }
}

impl GridTooLarge {
    /// An error when `nx × ny` nodes in each of `windows` windows exceed [`MAX_NODES`].
    pub fn check(nx: u128, ny: u128, h: f64, windows: usize) -> Result<(), GridTooLarge> {
        let nodes = nx.saturating_mul(ny).saturating_mul(windows.max(1) as u128);
        if nodes > MAX_NODES as u128 {
            Err(GridTooLarge { nx, ny, h, windows })
        } else {
            Ok(())
        }
    }
}

/// A rectangular block of grid nodes in the plough frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Grid {
    /// Node spacing h.
    pub h: f64,
    /// Integer X index of the first column (X = i0 · h).
    pub i0: i64,
    /// Integer Y index of the first row (Y = j0 · h).
    pub j0: i64,
    /// Number of columns (nodes along X).
    pub nx: usize,
    /// Number of rows (nodes along Y).
    pub ny: usize,
}

impl Grid {
    /// The smallest grid of spacing `h` whose cells cover [xmin, xmax] × [ymin, ymax]; an
    /// error when it would exceed [`MAX_NODES`].
    pub fn covering(
        h: f64,
        xmin: f64,
        xmax: f64,
        ymin: f64,
        ymax: f64,
    ) -> Result<Grid, GridTooLarge> {
        let span = |a: i64, b: i64| (i128::from(b) - i128::from(a) + 1).max(0) as u128;
        let (i0, i1) = (node_index(xmin, h), node_index(xmax, h));
        let (j0, j1) = (node_index(ymin, h), node_index(ymax, h));
        let (nx, ny) = (span(i0, i1), span(j0, j1));
        GridTooLarge::check(nx, ny, h, 1)?;
        Ok(Grid {
            h,
            i0,
            j0,
            nx: nx as usize,
            ny: ny as usize,
        })
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// True when the grid has no nodes.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// X of column `ix`.
    pub fn x(&self, ix: usize) -> f64 {
        (self.i0 + ix as i64) as f64 * self.h
    }

    /// Y of row `iy`.
    pub fn y(&self, iy: usize) -> f64 {
        (self.j0 + iy as i64) as f64 * self.h
    }

    /// Flat index of node (ix, iy).
    pub fn index(&self, ix: usize, iy: usize) -> usize {
        iy * self.nx + ix
    }

    /// (ix, iy) of a flat index.
    pub fn coords(&self, k: usize) -> (usize, usize) {
        (k % self.nx, k / self.nx)
    }

    /// f(X, Y) at every node, row-major: a field given by its nodes' positions.
    pub fn at_nodes(&self, f: impl Fn(f64, f64) -> f64) -> Vec<f64> {
        (0..self.len())
            .map(|k| {
                let (ix, iy) = self.coords(k);
                f(self.x(ix), self.y(iy))
            })
            .collect()
    }

    /// The node whose cell holds the point (X, Y), if it is on this grid.
    pub fn cell_of(&self, x: f64, y: f64) -> Option<usize> {
        let i = node_index(x, self.h) - self.i0;
        let j = node_index(y, self.h) - self.j0;
        if i < 0 || j < 0 || i as usize >= self.nx || j as usize >= self.ny {
            None
        } else {
            Some(self.index(i as usize, j as usize))
        }
    }

    /// Column of the node at X (rounded to the nearest node), if on the grid.
    pub fn column_of(&self, x: f64) -> Option<usize> {
        let i = node_index(x, self.h) - self.i0;
        (i >= 0 && (i as usize) < self.nx).then_some(i as usize)
    }

    /// Row of the node at Y (rounded to the nearest node), if on the grid.
    pub fn row_of(&self, y: f64) -> Option<usize> {
        let j = node_index(y, self.h) - self.j0;
        (j >= 0 && (j as usize) < self.ny).then_some(j as usize)
    }
}

/// Integer index of the node whose half-open cell [ih − h/2, ih + h/2) holds `v`.
pub fn node_index(v: f64, h: f64) -> i64 {
    (v / h + 0.5).floor() as i64
}

/// The binned grain velocities of one time window (before any smoothing).
///
/// A node's velocity is ΣU / Σcount over the samples whose centres lie in its cell; a node
/// with no sample is masked (`count == 0`), never zero-filled.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// Start, end and centre of the window (time, scene units).
    pub t_start: f64,
    pub t_end: f64,
    pub t_mid: f64,
    /// Number of frame pairs (or frames, with the dump's own velocities) pooled.
    pub samples_in_time: usize,
    /// Mean V_x, V_y per node (plough frame); NaN where masked.
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    /// Samples pooled per node.
    pub count: Vec<u64>,
    /// Solid fraction per node: Σ grain area / (samples_in_time · h²) (docs/METHOD.md §4.2).
    pub solid_fraction: Vec<f64>,
    /// Per column: the number of frame pairs in which it held at least one sample.
    pub column_presence: Vec<usize>,
    /// Mean DEM pressure per grain (eq. 5.7) per node, when the dumps carry it.
    pub dem_pressure: Option<Vec<f64>>,
}

impl Window {
    /// True when node `k` holds at least one sample.
    pub fn occupied(&self, k: usize) -> bool {
        self.count[k] > 0
    }
}

/// The binned field: a grid and its time windows (one for steady flow).
#[derive(Debug, Clone, PartialEq)]
pub struct BinnedField {
    pub grid: Grid,
    pub windows: Vec<Window>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_are_half_open_and_centred_on_nodes() {
        let g = Grid::covering(0.5, -1.0, 1.0, 0.0, 1.0).unwrap();
        assert_eq!((g.i0, g.nx, g.j0, g.ny), (-2, 5, 0, 3));
        let k = g.cell_of(0.2499, 0.0).unwrap();
        assert_eq!(g.coords(k), (2, 0));
        let k = g.cell_of(0.25, 0.0).unwrap();
        assert_eq!(g.coords(k), (3, 0));
        assert_eq!(g.cell_of(-1.26, 0.0), None);
        assert_eq!(g.x(0), -1.0);
        assert_eq!(g.y(2), 1.0);
    }

    #[test]
    fn a_grid_beyond_the_bound_is_an_error_naming_its_size_and_knobs() {
        let e = Grid::covering(1e-300, 0.0, 30.0, 0.0, 6.0).unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("--grid") && text.contains("--region"),
            "{text}"
        );
        assert!(Grid::covering(1e-6, 0.0, 30.0, 0.0, 6.0).is_err());
        assert!(Grid::covering(0.5, -1e300, 1e300, 0.0, 1.0).is_err());
        let g = Grid::covering(1.0, 0.0, 1447.0, 0.0, 1447.0).unwrap();
        assert!(g.len() <= MAX_NODES);
        assert!(Grid::covering(1.0, 0.0, 1448.0, 0.0, 1448.0).is_err());
    }
}
