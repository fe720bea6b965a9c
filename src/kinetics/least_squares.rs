//! The pressure as the least-squares solution of both momentum balances (5.4), (5.5) over the
//! flowing region (option `lsq-pressure`, docs/METHOD.md §4.10).
//!
//! With σ = p M at each node (M = kD̂ − 1 where the bed flows, −1 elsewhere: the stress of
//! (5.1) and of the rigid region), the balances are
//! ∂x(p M_xx) + ∂y(p M_xy) = ρ a_x and ∂x(p M_xy) + ∂y(p M_yy) = ρ (a_y + g).
//! Each cell of the grid (four nodes that all carry a pressure, at least one of them unknown)
//! gives both as a box scheme: the x-derivative is the difference of the cell's right and left
//! edges, each the mean of its two nodes, over the cell's width; the y-derivative likewise;
//! the right-hand side is the mean of the four nodes'. That is second order at the cell's
//! centre. The unknown nodes' p minimise the sum of the squared residuals of every such cell;
//! the known nodes (the lithostatic values at the yield boundary, the free surface and the
//! rigid bed) enter as data. Unlike (5.6), no derivative of D̂ is taken on its own: only
//! differences of σ, which D̂'s noise enters once, not divided by |D| ≈ |D|_c.
//!
//! The normal equations are banded (an unknown couples only with its eight neighbours), and
//! are solved by a banded Cholesky factorisation. The same solve on the nodes of every other
//! row and column, with cells of 2h (the step-doubling of the ODE, in both axes), estimates
//! the discretisation error: |p_h − p_2h|/3 on the shared nodes.

use crate::grid::Grid;

/// A pivot of the normal equations below this fraction of its diagonal entry marks them
/// singular: an unknown that no cell determines.
const PIVOT_FLOOR: f64 = 1e-12;

/// The least-squares problem on one grid.
#[derive(Debug, Clone, Copy)]
pub struct BoxProblem<'a> {
    pub grid: &'a Grid,
    /// σ = p M: the factors (M_xx, M_xy, M_yy) per node.
    pub m: [&'a [f64]; 3],
    /// The balances' right-hand sides per node: (ρ a_x, ρ (a_y + g)).
    pub body: [&'a [f64]; 2],
    /// p per node: the value of a known node, the start of an unknown one; NaN where the node
    /// has no pressure (it is then no cell's corner).
    pub p: &'a [f64],
    /// The unknown nodes.
    pub unknown: &'a [bool],
}

impl BoxProblem<'_> {
    /// Whether node `k` can be a cell's corner: p, M and the body terms all finite there.
    fn defined(&self, k: usize) -> bool {
        self.p[k].is_finite()
            && self.m.iter().all(|m| m[k].is_finite())
            && self.body.iter().all(|b| b[k].is_finite())
    }
}

/// A least-squares solution.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxSolution {
    /// p per node: the problem's, with the solved unknowns replaced.
    pub p: Vec<f64>,
    /// Per node: p comes from this solve (an unknown on the lattice that a cell holds).
    pub solved: Vec<bool>,
    /// Unknown nodes on the lattice that no cell holds, kept at their starting value.
    pub isolated: usize,
}

/// The normal equations could not be solved: no cell determines the pressure at (x, y).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Singular {
    pub x: f64,
    pub y: f64,
}

/// One balance of one cell: up to four unknowns (index, coefficient) and the right-hand
/// side once the known nodes are moved to it.
struct Row {
    terms: [(usize, f64); 4],
    len: usize,
    rhs: f64,
}

/// Whether node (ix, iy) of `g` is on the lattice of `stride`: every stride-th column and row
/// counted back from the grid's last column and row. The lattice is anchored there, at the
/// far side from the face, where the rigid bed's data lie (the face is a natural boundary
/// of the least-squares problem, with no data), so that a coarse lattice keeps them.
fn on_lattice(g: &Grid, stride: usize, ix: usize, iy: usize) -> bool {
    (g.nx - 1 - ix).is_multiple_of(stride) && (g.ny - 1 - iy).is_multiple_of(stride)
}

/// Solves `problem` on the lattice of `stride` (every stride-th column and row counted back
/// from the grid's last), with cells of `stride`·h; other nodes keep their value.
pub fn solve(problem: &BoxProblem, stride: usize) -> Result<BoxSolution, Singular> {
    let g = problem.grid;
    let on = |ix: usize, iy: usize| on_lattice(g, stride, ix, iy);
    let nodes: Vec<usize> = (0..g.len())
        .filter(|&k| {
            let (ix, iy) = g.coords(k);
            problem.unknown[k] && on(ix, iy) && problem.defined(k)
        })
        .collect();
    let mut index = vec![usize::MAX; g.len()];
    for (u, &k) in nodes.iter().enumerate() {
        index[k] = u;
    }
    let rows = cell_rows(problem, stride, &index);
    let mut held = vec![false; nodes.len()];
    for row in &rows {
        for &(u, _) in &row.terms[..row.len] {
            held[u] = true;
        }
    }
    let mut p = problem.p.to_vec();
    let isolated = held.iter().filter(|&&h| !h).count();
    // An unknown no cell holds keeps its value: it is known to the normal equations.
    let solved = normal_solve(&rows, &held).map_err(|u| {
        let (ix, iy) = g.coords(nodes[u]);
        Singular {
            x: g.x(ix),
            y: g.y(iy),
        }
    })?;
    let mut mask = vec![false; g.len()];
    for (u, &k) in nodes.iter().enumerate() {
        if held[u] {
            p[k] = solved[u];
            mask[k] = true;
        }
    }
    Ok(BoxSolution {
        p,
        solved: mask,
        isolated,
    })
}

/// The corners (a, b, c, d) = (ix, iy), (ix+s, iy), (ix, iy+s), (ix+s, iy+s) of every cell
/// of stride s whose four nodes carry a pressure, a stress factor and a body term.
fn cells(problem: &BoxProblem, s: usize) -> impl Iterator<Item = [usize; 4]> {
    let g = problem.grid;
    // The lattice's first column and row (see `on_lattice`).
    let (x0, y0) = ((g.nx - 1) % s, (g.ny - 1) % s);
    let rows = (y0..g.ny.saturating_sub(s)).step_by(s);
    rows.flat_map(move |iy| {
        (x0..g.nx.saturating_sub(s))
            .step_by(s)
            .map(move |ix| {
                [
                    g.index(ix, iy),
                    g.index(ix + s, iy),
                    g.index(ix, iy + s),
                    g.index(ix + s, iy + s),
                ]
            })
            .filter(|c| c.iter().all(|&k| problem.defined(k)))
    })
}

/// The two balances of a cell as coefficients of its corners' p, and their right-hand sides.
fn cell_balance(problem: &BoxProblem, corners: [usize; 4], width: f64) -> [([f64; 4], f64); 2] {
    let [mxx, mxy, myy] = problem.m;
    let d = 0.5 / width;
    // ∂x of a corner's value: +d on the right edge (b, d), −d on the left (a, c); ∂y: +d on
    // the top edge (c, d), −d on the bottom (a, b).
    let sx = [-d, d, -d, d];
    let sy = [-d, -d, d, d];
    let mut x = [0.0; 4];
    let mut y = [0.0; 4];
    for (n, &k) in corners.iter().enumerate() {
        x[n] = sx[n] * mxx[k] + sy[n] * mxy[k];
        y[n] = sx[n] * mxy[k] + sy[n] * myy[k];
    }
    let mean = |f: &[f64]| corners.iter().map(|&k| f[k]).sum::<f64>() / 4.0;
    [(x, mean(problem.body[0])), (y, mean(problem.body[1]))]
}

/// The least-squares rows of every cell that holds an unknown.
fn cell_rows(problem: &BoxProblem, stride: usize, index: &[usize]) -> Vec<Row> {
    let width = stride as f64 * problem.grid.h;
    let mut rows = Vec::new();
    for corners in cells(problem, stride) {
        if corners.iter().all(|&k| index[k] == usize::MAX) {
            continue;
        }
        for (coef, rhs) in cell_balance(problem, corners, width) {
            let mut row = Row {
                terms: [(0, 0.0); 4],
                len: 0,
                rhs,
            };
            for (n, &k) in corners.iter().enumerate() {
                if index[k] == usize::MAX {
                    row.rhs -= coef[n] * problem.p[k];
                } else {
                    row.terms[row.len] = (index[k], coef[n]);
                    row.len += 1;
                }
            }
            rows.push(row);
        }
    }
    rows
}

/// Solves the normal equations of `rows` for the unknowns marked `held` (the others are
/// returned as 0 and never used) by banded Cholesky; `Err(u)` names the unknown whose pivot
/// vanished.
fn normal_solve(rows: &[Row], held: &[bool]) -> Result<Vec<f64>, usize> {
    let n = held.len();
    let band = rows
        .iter()
        .map(|r| {
            let t = &r.terms[..r.len];
            let hi = t.iter().map(|x| x.0).max().unwrap_or(0);
            let lo = t.iter().map(|x| x.0).min().unwrap_or(0);
            hi - lo
        })
        .max()
        .unwrap_or(0);
    let mut a = Banded::new(n, band);
    let mut b = vec![0.0; n];
    for r in rows {
        let t = &r.terms[..r.len];
        for &(u, cu) in t {
            b[u] += cu * r.rhs;
            for &(v, cv) in t.iter().filter(|(v, _)| *v <= u) {
                *a.at(u, v) += cu * cv;
            }
        }
    }
    for (u, _) in held.iter().enumerate().filter(|(_, h)| !**h) {
        *a.at(u, u) = 1.0;
    }
    a.cholesky()?;
    Ok(a.solve(b))
}

/// A symmetric banded matrix, its lower band stored by row: entry (i, j), i − band ≤ j ≤ i,
/// at `i·(band+1) + (i − j)`.
struct Banded {
    n: usize,
    band: usize,
    v: Vec<f64>,
}

impl Banded {
    fn new(n: usize, band: usize) -> Banded {
        Banded {
            n,
            band,
            v: vec![0.0; n * (band + 1)],
        }
    }

    fn at(&mut self, i: usize, j: usize) -> &mut f64 {
        &mut self.v[i * (self.band + 1) + (i - j)]
    }

    fn get(&self, i: usize, j: usize) -> f64 {
        self.v[i * (self.band + 1) + (i - j)]
    }

    /// In place: L with A = L Lᵀ; `Err(j)` when pivot j is not positive against its diagonal.
    fn cholesky(&mut self) -> Result<(), usize> {
        for i in 0..self.n {
            let lo = i.saturating_sub(self.band);
            for j in lo..=i {
                let jlo = lo.max(j.saturating_sub(self.band));
                let dot: f64 = (jlo..j).map(|k| self.get(i, k) * self.get(j, k)).sum();
                let value = self.get(i, j) - dot;
                if i == j {
                    if value <= PIVOT_FLOOR * self.get(i, i) || !value.is_finite() {
                        return Err(i);
                    }
                    *self.at(i, i) = value.sqrt();
                } else {
                    *self.at(i, j) = value / self.get(j, j);
                }
            }
        }
        Ok(())
    }

    /// x with L Lᵀ x = b (after [`cholesky`](Self::cholesky)).
    fn solve(&self, mut b: Vec<f64>) -> Vec<f64> {
        for i in 0..self.n {
            let lo = i.saturating_sub(self.band);
            let dot: f64 = (lo..i).map(|k| self.get(i, k) * b[k]).sum();
            b[i] = (b[i] - dot) / self.get(i, i);
        }
        for i in (0..self.n).rev() {
            let hi = (i + self.band).min(self.n - 1);
            let dot: f64 = (i + 1..=hi).map(|k| self.get(k, i) * b[k]).sum();
            b[i] = (b[i] - dot) / self.get(i, i);
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grid of n × n nodes, spacing h, from (0, 0).
    fn grid(n: usize, h: f64) -> Grid {
        Grid {
            h,
            i0: 0,
            j0: 0,
            nx: n,
            ny: n,
        }
    }

    /// A manufactured field on the square [0, 1]²: D̂ rotating with position (trace-free,
    /// |D̂| = 1), k = 0.8, p = 1 + x y + sin(x + 2y); the body terms are the balances of its σ
    /// in closed form. Known p on the square's edge, unknown inside. Returns the max error.
    fn manufactured_error(n: usize) -> f64 {
        let g = grid(n, 1.0 / (n - 1) as f64);
        let k = 0.8;
        let theta = |x: f64, y: f64| 1.3 * x - 0.7 * y;
        let p = |x: f64, y: f64| 1.0 + x * y + (x + 2.0 * y).sin();
        let px = |x: f64, y: f64| y + (x + 2.0 * y).cos();
        let py = |x: f64, y: f64| x + 2.0 * (x + 2.0 * y).cos();
        // M = k D̂ − 1 with D̂ = (cos θ, sin θ, −cos θ)/√2.
        let s = k / 2f64.sqrt();
        let (mut mxx, mut mxy, mut myy, mut bx, mut by, mut p0, mut unknown) =
            (vec![], vec![], vec![], vec![], vec![], vec![], vec![]);
        for kk in 0..g.len() {
            let (ix, iy) = g.coords(kk);
            let (x, y) = (g.x(ix), g.y(iy));
            let (c, sn) = (theta(x, y).cos(), theta(x, y).sin());
            mxx.push(s * c - 1.0);
            mxy.push(s * sn);
            myy.push(-s * c - 1.0);
            // ∂x(p Mxx) + ∂y(p Mxy), with ∂θ/∂x = 1.3, ∂θ/∂y = −0.7.
            let fx = px(x, y) * (s * c - 1.0)
                + p(x, y) * (-s * sn * 1.3)
                + py(x, y) * s * sn
                + p(x, y) * s * c * -0.7;
            let fy = px(x, y) * s * sn
                + p(x, y) * s * c * 1.3
                + py(x, y) * (-s * c - 1.0)
                + p(x, y) * s * sn * -0.7;
            bx.push(fx);
            by.push(fy);
            let edge = ix == 0 || iy == 0 || ix == n - 1 || iy == n - 1;
            p0.push(if edge { p(x, y) } else { 0.0 });
            unknown.push(!edge);
        }
        let problem = BoxProblem {
            grid: &g,
            m: [&mxx, &mxy, &myy],
            body: [&bx, &by],
            p: &p0,
            unknown: &unknown,
        };
        let sol = solve(&problem, 1).unwrap();
        assert_eq!(sol.isolated, 0);
        (0..g.len())
            .map(|kk| {
                let (ix, iy) = g.coords(kk);
                (sol.p[kk] - p(g.x(ix), g.y(iy))).abs()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn a_manufactured_pressure_converges_at_second_order() {
        let (e1, e2, e3) = (
            manufactured_error(11),
            manufactured_error(21),
            manufactured_error(41),
        );
        assert!(e1 < 1e-2, "{e1}");
        for (coarse, fine) in [(e1, e2), (e2, e3)] {
            let order = (coarse / fine).log2();
            assert!((1.8..2.3).contains(&order), "order {order}: {e1} {e2} {e3}");
        }
    }

    #[test]
    fn a_hydrostatic_bed_is_solved_exactly_and_stride_two_agrees() {
        // Rigid bed (M = −1), a = 0: p = ρ g (H − y) satisfies both balances exactly, and the
        // box scheme is exact for a linear p.
        let g = grid(9, 0.5);
        let (rho, gravity, top) = (1.5, 1.0, 4.0);
        let n = g.len();
        let minus = vec![-1.0; n];
        let zero = vec![0.0; n];
        let body_y = vec![rho * gravity; n];
        let exact: Vec<f64> = (0..n)
            .map(|k| rho * gravity * (top - g.y(g.coords(k).1)))
            .collect();
        let unknown: Vec<bool> = (0..n)
            .map(|k| {
                let (ix, iy) = g.coords(k);
                ix > 0 && iy > 0 && ix < 8 && iy < 8
            })
            .collect();
        let start: Vec<f64> = (0..n)
            .map(|k| if unknown[k] { 0.0 } else { exact[k] })
            .collect();
        let problem = BoxProblem {
            grid: &g,
            m: [&minus, &zero, &minus],
            body: [&zero, &body_y],
            p: &start,
            unknown: &unknown,
        };
        for stride in [1, 2] {
            let sol = solve(&problem, stride).unwrap();
            for k in (0..n).filter(|&k| unknown[k]) {
                let (ix, iy) = g.coords(k);
                if on_lattice(&g, stride, ix, iy) {
                    assert!((sol.p[k] - exact[k]).abs() < 1e-10, "{stride}: {k}");
                } else {
                    assert_eq!(sol.p[k], 0.0, "off the stride's nodes: kept");
                }
            }
        }
    }

    #[test]
    fn an_unknown_no_cell_holds_is_kept_and_counted() {
        // The unknown's only neighbours have no pressure: no cell holds it.
        let g = grid(3, 1.0);
        let mut p = vec![f64::NAN; 9];
        p[4] = 7.0;
        let unknown: Vec<bool> = (0..9).map(|k| k == 4).collect();
        let m = vec![-1.0; 9];
        let zero = vec![0.0; 9];
        let problem = BoxProblem {
            grid: &g,
            m: [&m, &zero, &m],
            body: [&zero, &zero],
            p: &p,
            unknown: &unknown,
        };
        let sol = solve(&problem, 1).unwrap();
        assert_eq!((sol.isolated, sol.p[4], sol.solved[4]), (1, 7.0, false));
    }

    #[test]
    fn banded_cholesky_solves_a_tridiagonal_system() {
        // [2 −1 0; −1 2 −1; 0 −1 2] x = [1, 0, 1] has x = [1, 1, 1].
        let mut a = Banded::new(3, 1);
        for i in 0..3 {
            *a.at(i, i) = 2.0;
        }
        *a.at(1, 0) = -1.0;
        *a.at(2, 1) = -1.0;
        a.cholesky().unwrap();
        let x = a.solve(vec![1.0, 0.0, 1.0]);
        for v in x {
            assert!((v - 1.0).abs() < 1e-14, "{v}");
        }
        let mut singular = Banded::new(2, 1);
        *singular.at(0, 0) = 1.0;
        *singular.at(1, 0) = 1.0;
        *singular.at(1, 1) = 1.0;
        assert_eq!(singular.cholesky(), Err(1));
    }
}
