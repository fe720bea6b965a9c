//! Finite differences on a masked grid (docs/METHOD.md §4.4).
//!
//! Along each axis a node's derivative is the central difference when both neighbours are
//! valid; at a masked edge the second-order one-sided 3-point difference, or the 2-point one
//! where only two nodes exist; a node with no valid neighbour along an axis has no derivative
//! (`None`). [`EdgeOrder::First`] replaces the 3-point edge formula by the 2-point one (a named
//! option for sensitivity studies, never the default).
//!
//! With a [`NoSlipFace`], a node whose neighbours toward the plough's face are all masked up
//! to the face takes the face as its edge: the velocity is zero there, at the face's distance
//! d from the node along the axis, and the one-sided difference runs through that point (three
//! points, unequally spaced; two for [`EdgeOrder::First`] or where the node has no other
//! neighbour). d may exceed the step h, up to the face's reach ([`NoSlipFace::new`]): grain
//! centres never come nearer the face than a grain radius and the plough's disc radius, so on a
//! fine grid the first node holding grains lies more than one step from it. This brings the
//! jump from the grains sliding on the face to the plough, at rest in its own frame, into D
//! (docs/METHOD.md §4.10, the option `no-slip face`).

use crate::grid::Grid;

/// Accuracy of the one-sided differences at masked edges.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EdgeOrder {
    /// 3-point one-sided difference (second order) where three nodes exist.
    #[default]
    Second,
    /// 2-point one-sided difference (first order).
    First,
}

/// The plough's face X = −Y cot α (Y > 0) as a no-slip edge of the differences, in the
/// plough's frame: the velocity there is zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoSlipFace {
    cot: f64,
    reach: f64,
}

impl NoSlipFace {
    /// The face at α degrees to the horizontal, α in (0, 90]. `reach` (length) is the farthest
    /// a node may lie from the face, along X or Y, and still take it as its edge when every
    /// node between them is masked; never less than one step h. The pipeline passes the large
    /// grains' diameter: the gap that the grains touching the face leave between their centres
    /// and the face's line (a grain radius plus the disc radius, d_large / 4 in the built-in
    /// DEM) plus half a cell.
    pub fn new(alpha_deg: f64, reach: f64) -> NoSlipFace {
        let cot = 1.0 / alpha_deg.to_radians().tan();
        NoSlipFace {
            cot: if alpha_deg >= 90.0 { 0.0 } else { cot },
            reach,
        }
    }

    /// The distance from node (x, y) back along −X to the face, when it is in (0, reach].
    fn gap_x(&self, x: f64, y: f64, h: f64) -> Option<f64> {
        (y > 0.0)
            .then_some(x + y * self.cot)
            .filter(|&d| within(d, h.max(self.reach)))
    }

    /// The distance from node (x, y) down along −Y to the face, when it is in (0, reach].
    fn gap_y(&self, x: f64, y: f64, h: f64) -> Option<f64> {
        (x < 0.0 && self.cot > 0.0)
            .then_some(y + x / self.cot)
            .filter(|&d| within(d, h.max(self.reach)))
    }

    /// The face's distance from node (ix, iy) along −X, when the node takes it as its edge
    /// there: within reach, with every node between them masked.
    fn edge_x(&self, grid: &Grid, valid: &[bool], ix: usize, iy: usize) -> Option<f64> {
        let d = self.gap_x(grid.x(ix), grid.y(iy), grid.h)?;
        let between = |m: usize| ix.checked_sub(m).map(|i| grid.index(i, iy));
        clear(valid, d, grid.h, between).then_some(d)
    }

    /// As [`edge_x`](Self::edge_x), along −Y.
    fn edge_y(&self, grid: &Grid, valid: &[bool], ix: usize, iy: usize) -> Option<f64> {
        let d = self.gap_y(grid.x(ix), grid.y(iy), grid.h)?;
        let between = |m: usize| iy.checked_sub(m).map(|j| grid.index(ix, j));
        clear(valid, d, grid.h, between).then_some(d)
    }

    /// True when node `k` takes the face as its edge along X or Y.
    pub fn is_edge_of(&self, grid: &Grid, valid: &[bool], k: usize) -> bool {
        let (ix, iy) = grid.coords(k);
        valid[k]
            && (self.edge_x(grid, valid, ix, iy).is_some()
                || self.edge_y(grid, valid, ix, iy).is_some())
    }
}

/// True when every node `node(m)`, m = 1, 2, … steps back from a node, that lies nearer than
/// the face at distance `d` is masked (or off the grid).
fn clear(valid: &[bool], d: f64, h: f64, node: impl Fn(usize) -> Option<usize>) -> bool {
    (1..)
        .take_while(|&m| (m as f64) * h < d * (1.0 - 1e-9))
        .all(|m| node(m).is_none_or(|k| !valid[k]))
}

/// True when a gap d lies in (0, reach], with a relative slack of 1e-9 for nodes on the face.
fn within(d: f64, reach: f64) -> bool {
    d > 1e-9 * reach && d <= reach * (1.0 + 1e-9)
}

/// The derivative at a node of value `c` whose low-side neighbour is behind a zero-valued
/// wall at distance `d`, with the high-side neighbour's value `r` one step `h` away.
fn wall_derivative(c: f64, r: Option<f64>, d: f64, h: f64, order: EdgeOrder) -> f64 {
    match (order, r) {
        (EdgeOrder::Second, Some(r)) => c * (h - d) / (d * h) + r * d / (h * (h + d)),
        _ => c / d,
    }
}

/// The derivative at position `k` of a line of values `v` with validity `ok`, spacing `h`;
/// `wall` is the distance to a zero-valued wall on the low side of `k`, if one is there.
fn line_derivative(
    v: &[f64],
    ok: &[bool],
    k: usize,
    h: f64,
    order: EdgeOrder,
    wall: Option<f64>,
) -> Option<f64> {
    if !ok[k] {
        return None;
    }
    let at = |i: isize| -> Option<f64> {
        (i >= 0 && (i as usize) < v.len() && ok[i as usize]).then(|| v[i as usize])
    };
    let k = k as isize;
    let (left, right) = (at(k - 1), at(k + 1));
    let c = v[k as usize];
    match (left, right, wall) {
        (None, r, Some(d)) => Some(wall_derivative(c, r, d, h, order)),
        (left, right, _) => edge_derivative(c, left, right, [at(k - 2), at(k + 2)], h, order),
    }
}

/// The central difference, or the one-sided one at a masked edge (`far`: the nodes two steps
/// away on each side).
fn edge_derivative(
    c: f64,
    left: Option<f64>,
    right: Option<f64>,
    far: [Option<f64>; 2],
    h: f64,
    order: EdgeOrder,
) -> Option<f64> {
    match (left, right) {
        (Some(l), Some(r)) => Some((r - l) / (2.0 * h)),
        (None, Some(r)) => Some(match (order, far[1]) {
            (EdgeOrder::Second, Some(r2)) => (-3.0 * c + 4.0 * r - r2) / (2.0 * h),
            _ => (r - c) / h,
        }),
        (Some(l), None) => Some(match (order, far[0]) {
            (EdgeOrder::Second, Some(l2)) => (3.0 * c - 4.0 * l + l2) / (2.0 * h),
            _ => (c - l) / h,
        }),
        (None, None) => None,
    }
}

/// ∂f/∂X and ∂f/∂Y of a node field; `None` where the node is invalid or has no neighbour
/// along that axis (nor, with `wall`, the face as its edge).
pub fn gradient(
    grid: &Grid,
    f: &[f64],
    valid: &[bool],
    order: EdgeOrder,
    wall: Option<NoSlipFace>,
) -> (Vec<Option<f64>>, Vec<Option<f64>>) {
    let (nx, ny) = (grid.nx, grid.ny);
    let mut dx = vec![None; grid.len()];
    let mut dy = vec![None; grid.len()];
    for iy in 0..ny {
        let row = iy * nx..(iy + 1) * nx;
        for ix in 0..nx {
            let gap = wall.and_then(|w| w.edge_x(grid, valid, ix, iy));
            dx[iy * nx + ix] =
                line_derivative(&f[row.clone()], &valid[row.clone()], ix, grid.h, order, gap);
        }
    }
    let mut col = vec![0.0; ny];
    let mut col_ok = vec![false; ny];
    for ix in 0..nx {
        for iy in 0..ny {
            col[iy] = f[iy * nx + ix];
            col_ok[iy] = valid[iy * nx + ix];
        }
        for iy in 0..ny {
            let gap = wall.and_then(|w| w.edge_y(grid, valid, ix, iy));
            dy[iy * nx + ix] = line_derivative(&col, &col_ok, iy, grid.h, order, gap);
        }
    }
    (dx, dy)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(h: f64, n: usize) -> Grid {
        Grid {
            h,
            i0: 0,
            j0: 0,
            nx: n,
            ny: n,
        }
    }

    /// Largest error of ∂f/∂X, ∂f/∂Y of f = sin(X) cos(Y) + X² Y on [0, 2]² with a masked
    /// square hole, so that edges of both kinds are exercised.
    fn max_error(h: f64, order: EdgeOrder) -> f64 {
        let n = (2.0 / h).round() as usize + 1;
        let g = grid(h, n);
        let mut f = vec![0.0; g.len()];
        let mut ok = vec![true; g.len()];
        for iy in 0..n {
            for ix in 0..n {
                let (x, y) = (g.x(ix), g.y(iy));
                let k = g.index(ix, iy);
                f[k] = x.sin() * y.cos() + x * x * y;
                ok[k] = !((0.8..1.2).contains(&x) && (0.8..1.2).contains(&y));
            }
        }
        let (dx, dy) = gradient(&g, &f, &ok, order, None);
        let mut err: f64 = 0.0;
        for k in 0..g.len() {
            let (ix, iy) = g.coords(k);
            let (x, y) = (g.x(ix), g.y(iy));
            if let (Some(a), Some(b)) = (dx[k], dy[k]) {
                err = err.max((a - (x.cos() * y.cos() + 2.0 * x * y)).abs());
                err = err.max((b - (-x.sin() * y.sin() + x * x)).abs());
            }
        }
        err
    }

    #[test]
    fn second_order_including_masked_edges() {
        let ratio = max_error(0.1, EdgeOrder::Second) / max_error(0.05, EdgeOrder::Second);
        assert!((3.5..4.6).contains(&ratio), "error ratio {ratio}");
    }

    #[test]
    fn first_order_edges_converge_at_first_order() {
        let ratio = max_error(0.1, EdgeOrder::First) / max_error(0.05, EdgeOrder::First);
        assert!((1.7..2.4).contains(&ratio), "error ratio {ratio}");
    }

    /// Largest error, over the nodes next to the face, of the gradient of a field that
    /// vanishes on the face X = −Y cot α, with the nodes behind it masked and the face as a
    /// no-slip edge.
    fn face_error(h: f64, order: EdgeOrder) -> (f64, usize) {
        let (alpha, n) = (50f64, (4.0 / h).round() as usize + 1);
        let cot = 1.0 / alpha.to_radians().tan();
        let g = Grid {
            h,
            i0: -(n as i64 / 2),
            j0: 0,
            nx: n,
            ny: n,
        };
        let s = |x: f64, y: f64| x + y * cot;
        let f_at = |x: f64, y: f64| s(x, y) * (1.0 + 0.3 * x - 0.2 * y).exp();
        let (mut f, mut ok) = (vec![0.0; g.len()], vec![false; g.len()]);
        for k in 0..g.len() {
            let (ix, iy) = g.coords(k);
            let (x, y) = (g.x(ix), g.y(iy));
            f[k] = f_at(x, y);
            ok[k] = y <= 0.0 || s(x, y) >= 0.0;
        }
        let wall = NoSlipFace::new(alpha, 0.0);
        let (dx, dy) = gradient(&g, &f, &ok, order, Some(wall));
        let (mut err, mut next_to_face) = (0f64, 0);
        for k in 0..g.len() {
            let (ix, iy) = g.coords(k);
            let (x, y) = (g.x(ix), g.y(iy));
            let near = wall.gap_x(x, y, h).is_some() || wall.gap_y(x, y, h).is_some();
            if !ok[k] || !near || ix + 1 >= n || iy + 1 >= n {
                continue;
            }
            next_to_face += 1;
            let e = (1.0 + 0.3 * x - 0.2 * y).exp();
            let (fx, fy) = (e * (1.0 + 0.3 * s(x, y)), e * (cot - 0.2 * s(x, y)));
            err = err
                .max((dx[k].unwrap() - fx).abs())
                .max((dy[k].unwrap() - fy).abs());
        }
        (err, next_to_face)
    }

    #[test]
    fn no_slip_face_edge_is_second_order() {
        let ((coarse, n1), (fine, n2)) = (
            face_error(0.1, EdgeOrder::Second),
            face_error(0.05, EdgeOrder::Second),
        );
        assert!(n1 > 20 && n2 > n1, "{n1} {n2} nodes next to the face");
        let ratio = coarse / fine;
        assert!((3.3..4.8).contains(&ratio), "error ratio {ratio}");
        let first = face_error(0.1, EdgeOrder::First).0 / face_error(0.05, EdgeOrder::First).0;
        assert!((1.6..2.5).contains(&first), "first-order ratio {first}");
    }

    /// The wall is used only where the node's neighbour toward the face lies behind it: a node
    /// with a valid neighbour there keeps the central difference.
    #[test]
    fn the_face_is_an_edge_only_between_a_node_and_a_masked_neighbour() {
        let g = Grid {
            h: 1.0,
            i0: -2,
            j0: 1,
            nx: 5,
            ny: 1,
        };
        // Row Y = 1 at α = 45°: the face is at X = −1. Nodes X = −2 (behind), −1 (on the face),
        // 0, 1, 2.
        let f = [7.0, 0.0, 1.0, 5.0, 3.0];
        let wall = Some(NoSlipFace::new(45.0, 0.0));
        let ok = [false, true, true, true, true];
        let (dx, _) = gradient(&g, &f, &ok, EdgeOrder::Second, wall);
        // X = −1 sits on the face (gap 0): its own one-sided difference; X = 0 is central.
        assert_eq!(dx[1], Some((-3.0 * 0.0 + 4.0 * 1.0 - 5.0) / 2.0));
        assert_eq!(dx[2], Some((5.0 - 0.0) / 2.0));
        let ok = [false, false, true, true, true];
        let (dx, _) = gradient(&g, &f, &ok, EdgeOrder::Second, wall);
        // X = 0 is one step from the face, its neighbour masked: through (−1, 0), (0, 1), (1, 5)
        // (d = h: 0 · 1 + 5 · 1/2), not the one-sided (−3 · 1 + 4 · 5 − 3)/2 = 7 within the grains.
        assert!((dx[2].unwrap() - 2.5).abs() < 1e-12, "{:?}", dx[2]);
        let (dx, _) = gradient(&g, &f, &ok, EdgeOrder::Second, None);
        assert_eq!(dx[2], Some(7.0));
    }

    /// On a grid finer than the gap the grains leave at the face, the face stays the edge of
    /// the first node that holds grains, up to the reach, and the difference through it is
    /// exact for a quadratic; a valid node between them, or a face beyond the reach, is not.
    #[test]
    fn the_face_reaches_past_one_step_over_masked_nodes() {
        let g = Grid {
            h: 0.25,
            i0: 0,
            j0: 4,
            nx: 12,
            ny: 1,
        };
        // Row Y = 1 at α = 90°: the face is X = 0 (ix = 0); f vanishes there.
        let f: Vec<f64> = (0..12).map(|i| g.x(i) * (2.0 - g.x(i))).collect();
        let wall = NoSlipFace::new(90.0, 0.67);
        let mut ok = vec![true; 12];
        // Masked up to X = 0.5: the first node with grains, X = 0.75, is beyond the reach and
        // keeps its own one-sided difference.
        ok[..=2].fill(false);
        assert!(!wall.is_edge_of(&g, &ok, 3));
        let (dx, _) = gradient(&g, &f, &ok, EdgeOrder::Second, Some(wall));
        assert_eq!(dx[3], Some((-3.0 * f[3] + 4.0 * f[4] - f[5]) / 0.5));
        // Masked up to X = 0.25: X = 0.5, two steps from the face, takes it as its edge.
        ok[2] = true;
        assert!(wall.is_edge_of(&g, &ok, 2));
        let (dx, _) = gradient(&g, &f, &ok, EdgeOrder::Second, Some(wall));
        assert!(
            (dx[2].unwrap() - (2.0 - 2.0 * 0.5)).abs() < 1e-12,
            "{:?}",
            dx[2]
        );
        // A valid node between them is the edge instead; without the reach only one step counts.
        ok[1] = true;
        assert!(!wall.is_edge_of(&g, &ok, 2) && wall.is_edge_of(&g, &ok, 1));
        ok[1] = false;
        assert!(!NoSlipFace::new(90.0, 0.0).is_edge_of(&g, &ok, 2));
    }

    #[test]
    fn isolated_node_has_no_derivative_and_pairs_use_two_points() {
        let g = Grid {
            h: 1.0,
            i0: 0,
            j0: 0,
            nx: 5,
            ny: 1,
        };
        let f = [1.0, 5.0, 2.0, 4.0, 9.0];
        let ok = [true, false, true, true, false];
        let (dx, dy) = gradient(&g, &f, &ok, EdgeOrder::Second, None);
        assert_eq!(dx, vec![None, None, Some(2.0), Some(2.0), None]);
        assert!(dy.iter().all(Option::is_none));
    }
}
