//! A level line of a grid field by marching squares: in each cell of four nodes with finite
//! values, the level's crossings of the cell's edges (linear interpolation along each edge),
//! joined by a segment. A cell with a NaN corner (a masked node) has no segment, so the line
//! stops at the mask. The two saddle cases are resolved by the mean of the four corners.
//!
//! Used for the yield boundary |D| = |D|_c (paper §5.2.1, Fig. 14): the same comparison as the
//! flowing mask (a node is "above" when its value exceeds the level), drawn as a line through
//! the grid rather than one point per row.

use crate::grid::Grid;

/// A straight piece of a level line, from one cell edge to another (data coordinates).
pub type Segment = [(f64, f64); 2];

/// The segments of the level line `values = level` on `grid` (values per node, NaN masked).
pub fn contour(grid: &Grid, values: &[f64], level: f64) -> Vec<Segment> {
    let mut out = Vec::new();
    if values.len() != grid.len() || !level.is_finite() {
        return out;
    }
    for iy in 0..grid.ny.saturating_sub(1) {
        for ix in 0..grid.nx.saturating_sub(1) {
            cell_segments(grid, values, level, ix, iy, &mut out);
        }
    }
    out
}

/// The corners of cell (ix, iy), counter-clockwise from its lower left, as node (ix, iy).
const CORNERS: [(usize, usize); 4] = [(0, 0), (1, 0), (1, 1), (0, 1)];

/// Appends the segments of one cell. Edge `e` joins corners `e` and `e + 1` (mod 4).
fn cell_segments(
    grid: &Grid,
    values: &[f64],
    level: f64,
    ix: usize,
    iy: usize,
    out: &mut Vec<Segment>,
) {
    let node = |c: usize| (ix + CORNERS[c].0, iy + CORNERS[c].1);
    let v: [f64; 4] = std::array::from_fn(|c| {
        let (i, j) = node(c);
        values[grid.index(i, j)]
    });
    if v.iter().any(|x| !x.is_finite()) {
        return;
    }
    let above = v.map(|x| x > level);
    let crossing = |e: usize| -> (f64, f64) {
        let (a, b) = (e, (e + 1) % 4);
        let t = (level - v[a]) / (v[b] - v[a]);
        let ((ia, ja), (ib, jb)) = (node(a), node(b));
        let (xa, ya, xb, yb) = (grid.x(ia), grid.y(ja), grid.x(ib), grid.y(jb));
        (xa + t * (xb - xa), ya + t * (yb - ya))
    };
    let cut: Vec<usize> = (0..4).filter(|&e| above[e] != above[(e + 1) % 4]).collect();
    match cut.len() {
        2 => out.push([crossing(cut[0]), crossing(cut[1])]),
        4 => {
            // saddle: cut off the two corners on the other side from the cell's centre
            let centre = v.iter().sum::<f64>() / 4.0 > level;
            for c in (0..4).filter(|&c| above[c] != centre) {
                out.push([crossing((c + 3) % 4), crossing(c)]);
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(h: f64, n: usize) -> Grid {
        Grid {
            h,
            i0: -(n as i64) / 2,
            j0: -(n as i64) / 2,
            nx: n,
            ny: n,
        }
    }

    #[test]
    fn a_linear_field_gives_its_level_line_exactly() {
        let g = grid(0.5, 12);
        let f = |x: f64, y: f64| 0.7 * x - 0.3 * y;
        let segs = contour(&g, &g.at_nodes(f), 0.4);
        assert!(segs.len() >= 10, "{}", segs.len());
        for p in segs.iter().flatten() {
            assert!((f(p.0, p.1) - 0.4).abs() < 1e-12, "{p:?}");
        }
    }

    #[test]
    fn a_circle_is_traced_within_the_interpolation_error_and_closes() {
        // |D| = distance from (0.3, -0.2); the level line is a circle of radius 2.
        let (h, r) = (0.25, 2.0);
        let g = grid(h, 24);
        let f = |x: f64, y: f64| (x - 0.3).hypot(y + 0.2);
        let segs = contour(&g, &g.at_nodes(f), r);
        // linear interpolation over an edge of length h of a function whose second derivative
        // along it is at most 1/(r − h) errs by h²/(8(r − h)) < h²/(4r); a chord (at most √2 h
        // long) bows in from the circle by (√2 h)²/(8r) = h²/(4r) more
        for s in &segs {
            for p in s {
                assert!((f(p.0, p.1) - r).abs() <= h * h / (4.0 * r), "{p:?}");
            }
            let m = (0.5 * (s[0].0 + s[1].0), 0.5 * (s[0].1 + s[1].1));
            assert!((f(m.0, m.1) - r).abs() <= h * h / (2.0 * r), "{s:?}");
        }
        // a closed curve: every end point is shared by exactly two segments
        let ends: Vec<(f64, f64)> = segs.iter().flatten().copied().collect();
        for p in &ends {
            let shared = ends
                .iter()
                .filter(|q| (q.0 - p.0).hypot(q.1 - p.1) < 1e-12)
                .count();
            assert_eq!(shared, 2, "{p:?}");
        }
        let length: f64 = segs
            .iter()
            .map(|s| (s[1].0 - s[0].0).hypot(s[1].1 - s[0].1))
            .sum();
        let circle = 2.0 * std::f64::consts::PI * r;
        assert!(
            (length - circle).abs() < 0.01 * circle,
            "{length} vs {circle}"
        );
    }

    #[test]
    fn no_segment_crosses_a_masked_cell() {
        let g = grid(0.5, 8);
        let mut v = g.at_nodes(|x, _| x);
        // mask the column at x = 0: the line x = 0.1 would pass through its cells
        for iy in 0..g.ny {
            v[g.index(4, iy)] = f64::NAN;
        }
        assert_eq!(g.x(4), 0.0);
        assert!(contour(&g, &v, 0.1).is_empty());
        assert!(!contour(&g, &v, 0.6).is_empty());
    }

    #[test]
    fn a_saddle_keeps_the_centre_side_connected() {
        let g = Grid {
            h: 1.0,
            i0: 0,
            j0: 0,
            nx: 2,
            ny: 2,
        };
        // nodes (0, 0) and (1, 1) above 0.5, mean 0.6 above: the high diagonal is joined, so
        // the segments cut off the nodes (1, 0) and (0, 1)
        let v = [1.0, 0.2, 0.2, 1.0];
        let segs = contour(&g, &v, 0.5);
        assert_eq!(segs.len(), 2);
        for s in &segs {
            let near_1 = s.iter().all(|p| (p.0 - 1.0).hypot(p.1) < 0.7);
            let near_3 = s.iter().all(|p| p.0.hypot(p.1 - 1.0) < 0.7);
            assert!(near_1 || near_3, "{s:?}");
        }
    }
}
