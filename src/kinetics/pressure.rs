//! The pressure: lithostatic ρg(Y_s − Y) in the rigid region and the surcharge, and the ODE
//! (5.6) along each flowing run from the yield boundary X_b toward the face (paper §5.2;
//! docs/METHOD.md §4.7–4.8).
//!
//! Inputs: D, a (kinematics, 1/time and length/time²), the yield region, the free surface, k,
//! ρ (mass per area in 2D) and g. Output: p per node (stress units, > 0 in compression); NaN
//! only at nodes that are invalid or behind the face. Above the free surface p = 0.
//!
//! Along a row, A p' + B p = C with
//! A = (kD̂xx − 1)(1 − kD̂yy) + k²D̂xy²,
//! B = k²D̂xy(∂xD̂xy + ∂yD̂yy) + k(∂xD̂xx + ∂yD̂xy)(1 − kD̂yy),
//! C = ρa_x(1 − kD̂yy) + kρD̂xy(a_y + g),
//! where the derivatives of D̂ = D/|D| are the masked differences of docs/METHOD.md §4.4 over the valid
//! nodes ahead of the face where |D| > 0. With b = B/A and c = C/A each the mean of a cell's
//! two nodes, the cell is integrated exactly: p_i = p_{i+1} e^{bh} − c h (e^{bh} − 1)/(bh).
//! |A| is kept ≥ 1e-9 with its sign; small or sign-changing A is reported; a step that leaves
//! the floating-point range is an error, never a NaN or ∞. Each run is integrated a second
//! time at step 2h (a diagnostic only): |p_h − p_2h|/3 estimates the scheme's error, which
//! near φ ≈ 42.2° grows large well before |A| is small, and is reported above 2%.
//!
//! With the option `smooth-direction` (docs/METHOD.md §4.10) the derivatives of D̂ in B are
//! differences of D̂ smoothed as the velocities are (§4.3), over the same nodes; A, C and the
//! integration are unchanged. Near the yield boundary |D| ≈ |D|_c, and differences of D/|D|
//! there amplify the noise of D by |D|_max/|D|_c = 1/β.

use super::least_squares;
use super::surface::FreeSurface;
use super::yield_region::YieldRegion;
use super::{Face, KineticsError};
use crate::kinematics::Kinematics;
use crate::kinematics::diff::{EdgeOrder, gradient};
use crate::smooth::grid::{Smoother, smooth_fields_with};

/// Smallest |A| the integration divides by.
pub const A_FLOOR: f64 = 1e-9;
/// |A| below this on an integrated run is reported.
pub const A_WARN: f64 = 0.05;
/// A step-doubling estimate of p's discretisation error above this fraction of the run's
/// max |p| is reported.
pub const STEP_ERROR_WARN: f64 = 0.02;
/// p below −this × max|p| of the integrated nodes is reported as tension (round-off of a zero
/// pressure at the free surface is not).
const NEGATIVE_RELATIVE: f64 = 1e-9;
/// How far p may grow above its scale along a run (the boundary value, or ρ g h) before the
/// solve is refused as divergent: inertia raises p above lithostatic by about v_c²/(g h), 1600
/// at v_c = 20 and h = 0.25, so 1e6 only trips on a near-singular A.
const GROWTH_LIMIT: f64 = 1e6;

/// The pressure field of one window.
#[derive(Debug, Clone, PartialEq)]
pub struct Pressure {
    /// p per node; NaN where the node is invalid or behind the face.
    pub p: Vec<f64>,
    /// True where p comes from the ODE (5.6) (the nodes of an integrated run).
    pub integrated: Vec<bool>,
    /// The coefficient A of (5.6) at integrated nodes (before the floor); NaN elsewhere, and
    /// everywhere with `lsq-pressure`.
    pub ode_a: Vec<f64>,
    /// The largest step-doubling estimate of p's discretisation error over the runs, relative
    /// to each run's max |p| (0 when no run has three nodes); with `lsq-pressure`, the
    /// largest |p_h − p_2h|/3 of the least-squares solve relative to its largest |p|.
    pub step_error: f64,
}

/// What the pressure stage needs besides the kinematics.
#[derive(Debug, Clone, Copy)]
pub struct PressureSetup<'a> {
    pub face: &'a Face,
    pub surface: &'a FreeSurface,
    pub region: &'a YieldRegion,
    /// k of the rheology.
    pub k: f64,
    /// Bulk density ρ.
    pub rho: f64,
    /// Gravity g (magnitude).
    pub gravity: f64,
    /// Option `smooth-direction` (docs/METHOD.md §4.10): the derivatives of D̂ in B are taken
    /// of D̂ smoothed by this smoother; `None`: of D̂ itself (§4.8).
    pub direction_smoother: Option<Smoother>,
    /// Option `lsq-pressure` (docs/METHOD.md §4.10): p from the least-squares balances
    /// ([`super::least_squares`]) instead of the ODE.
    pub least_squares: bool,
    /// Each run's starting value p(X_b).
    pub boundary: Boundary<'a>,
    /// Option `inertial-boundary` (docs/METHOD.md §4.10): each run's p(X_b) gains the
    /// momentum flux of the bed ahead, ρ∫ a_x dX from X_b to the bed's end; not with [`Boundary::Dem`], which holds it.
    pub inflow: bool,
}

/// The starting value p(X_b) of each flowing run (docs/METHOD.md §4.8, §4.10): of two nodes or
/// more, and with [`Boundary::Passive`] of one node too (the face's own).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Boundary<'a> {
    /// Lithostatic, ρg(Y_s − Y) (paper §5.2.1: the rigid region's p).
    Lithostatic,
    /// Option `overburden-boundary`: the flowing material's vertical stress (5.1) at X_b
    /// carries the overburden, p (1 − k D̂_yy) = ρg(Y_s − Y). In a passive wedge
    /// (D̂_yy = 1/√2) that is 1/(1 − k/√2) times lithostatic, 1.93 at φ = 21.5°.
    Overburden,
    /// Option `passive-boundary`: the rigid region ahead of the flow at the rheology's passive
    /// (Rankine) limit, its vertical stress the overburden and the horizontal the major
    /// principal stress: p (1 − k/√2) = ρg(Y_s − Y), 1.93 times lithostatic at φ = 21.5°.
    /// Unlike the other rules it also starts a run of one node: the face's node, with the
    /// rigid region (a stagnant wedge on the face) beyond it.
    Passive,
    /// Option `dem-boundary`: this field, the DEM's pressure (5.7) as a continuum stress, where
    /// it is finite and positive (a diagnostic: it takes the DEM's forces).
    Dem(&'a [f64]),
}

impl Boundary<'_> {
    /// Whether the rule also starts a run of one node, the face's own. Only the passive limit
    /// does: the others read the flow at X_b (D̂ there, or the DEM's pressure, low in a cell
    /// the blade fills in part), which a lone face node does not give.
    fn starts_face_node(&self) -> bool {
        matches!(self, Boundary::Passive)
    }
}

/// 1 − k D̂_yy below this leaves a node of `overburden-boundary` lithostatic: the vertical
/// stress would then need p beyond ten times lithostatic (k near √2, φ near 42°).
const OVERBURDEN_FLOOR: f64 = 0.1;

/// One step of the per-cell exact scheme for p' + b p = c with constant b, c, from X_{i+1}
/// to X_i = X_{i+1} − h: p_i = p_{i+1} e^{bh} − c h (e^{bh} − 1)/(bh).
pub fn exact_cell_step(p_next: f64, b: f64, c: f64, h: f64) -> f64 {
    let x = b * h;
    let phi1 = if x.abs() < 1e-5 {
        1.0 + x / 2.0 + x * x / 6.0
    } else {
        x.exp_m1() / x
    };
    p_next * x.exp() - c * h * phi1
}

/// D̂ = D/|D| and its derivatives at every node (NaN / `None` where undefined).
struct DirectionField {
    d: [Vec<f64>; 3],
    dx_xx: Vec<Option<f64>>,
    dx_xy: Vec<Option<f64>>,
    dy_xy: Vec<Option<f64>>,
    dy_yy: Vec<Option<f64>>,
}

/// D̂ = D/|D| (xx, xy, yy) at the valid nodes of the bed where |D| > 0, NaN elsewhere; and
/// those nodes.
fn unit_direction(kin: &Kinematics, face: &Face) -> ([Vec<f64>; 3], Vec<bool>) {
    let g = &kin.grid;
    let ok: Vec<bool> = (0..g.len())
        .map(|k| {
            let (ix, iy) = g.coords(k);
            kin.valid[k] && kin.dnorm[k] > 0.0 && face.material(g.x(ix), g.y(iy), g.h)
        })
        .collect();
    let unit = |f: &[f64]| -> Vec<f64> {
        (0..g.len())
            .map(|k| if ok[k] { f[k] / kin.dnorm[k] } else { f64::NAN })
            .collect()
    };
    ([unit(&kin.dxx), unit(&kin.dxy), unit(&kin.dyy)], ok)
}

fn direction_field(
    kin: &Kinematics,
    face: &Face,
    smoother: Option<Smoother>,
) -> Result<DirectionField, KineticsError> {
    let g = &kin.grid;
    let (d, ok) = unit_direction(kin, face);
    let smoothed;
    let of: [&[f64]; 3] = match smoother {
        None => [&d[0], &d[1], &d[2]],
        Some(s) => {
            smoothed =
                smooth_fields_with(g, &[&d[0], &d[1], &d[2]], &ok, Some(s)).map_err(|(k, e)| {
                    KineticsError::DirectionSmoothing {
                        component: ["xx", "xy", "yy"][k],
                        error: e,
                    }
                })?;
            [&smoothed[0], &smoothed[1], &smoothed[2]]
        }
    };
    let (dx_xx, _) = gradient(g, of[0], &ok, EdgeOrder::Second, None);
    let (dx_xy, dy_xy) = gradient(g, of[1], &ok, EdgeOrder::Second, None);
    let (_, dy_yy) = gradient(g, of[2], &ok, EdgeOrder::Second, None);
    Ok(DirectionField {
        d,
        dx_xx,
        dx_xy,
        dy_xy,
        dy_yy,
    })
}

/// Where the ODE was delicate, gathered over all runs for the warnings.
#[derive(Debug, Default)]
struct Diagnostics {
    runs: usize,
    /// Per run with |A| < A_WARN: (Y, X, A) of its smallest |A|.
    small_a: Vec<(f64, f64, f64)>,
    /// Per run where A changes sign: (Y, X_i, X_{i+1}).
    sign_changes: Vec<(f64, f64, f64)>,
    floored: usize,
    /// Run nodes with a derivative of D̂ missing (taken as 0): (count, first (Y, X)).
    missing_derivative: (usize, Option<(f64, f64)>),
    /// The largest step-doubling error estimate relative to its run's max |p|: (value, Y, X).
    step_error: Option<(f64, f64, f64)>,
}

/// Solves for p on the grid: lithostatic everywhere, then along each run of the rows
/// 0 ≤ Y ≤ H_bed by the ODE, or with `lsq-pressure` by the least-squares balances
/// ([`super::least_squares`]). Returns the field and its warnings.
pub fn solve(
    kin: &Kinematics,
    setup: &PressureSetup,
) -> Result<(Pressure, Vec<String>), KineticsError> {
    let g = &kin.grid;
    let mut p = lithostatic(kin, setup);
    let runs = integrated_runs(kin, setup);
    let mut warnings = set_boundary(kin, setup, &runs, &mut p);
    let mut integrated = vec![false; g.len()];
    for r in &runs {
        for ix in r.first..=r.last {
            integrated[g.index(ix, r.iy)] = true;
        }
    }
    let mut ode_a = vec![f64::NAN; g.len()];
    let (step_error, solve_warnings) = if setup.least_squares {
        let (dhat, _) = unit_direction(kin, setup.face);
        least_squares_solve(kin, setup, &dhat, &runs, &mut p)?
    } else {
        let dir = direction_field(kin, setup.face, setup.direction_smoother)?;
        let mut diag = Diagnostics {
            runs: runs.len(),
            ..Diagnostics::default()
        };
        for &row in &runs {
            integrate_row(kin, setup, &dir, row, &mut p, &mut ode_a, &mut diag)?;
        }
        (
            diag.step_error.map_or(0.0, |e| e.0),
            diagnostics_warnings(&diag),
        )
    };
    warnings.extend(solve_warnings);
    let solver = if setup.least_squares {
        "the least-squares pressure"
    } else {
        "the pressure ODE"
    };
    warnings.extend(negative_pressure_warning(kin, &p, &integrated, solver));
    Ok((
        Pressure {
            p,
            integrated,
            ode_a,
            step_error,
        },
        warnings,
    ))
}

/// Sets the last node (X_b) of each run by `setup.boundary` (a run of one node, the face's
/// own, only where [`Boundary::starts_face_node`]; else it keeps lithostatic), plus the bed's
/// momentum flux with `setup.inflow` (runs of two nodes or more); returns the warnings: the
/// rows where the rule gives no value (they keep lithostatic), and those whose bed ahead the
/// grid cuts.
fn set_boundary(
    kin: &Kinematics,
    setup: &PressureSetup,
    runs: &[RowRun],
    p: &mut [f64],
) -> Vec<String> {
    let g = &kin.grid;
    // σ_yy (5.1) carrying the column above: p (1 − k D̂_yy) = ρg(Y_s − Y), given k D̂_yy.
    let carrying = |lithostatic: f64, k_dyy: f64| {
        let carry = 1.0 - k_dyy;
        (carry >= OVERBURDEN_FLOOR).then(|| lithostatic / carry)
    };
    let value = |k: usize, lithostatic: f64| -> Option<f64> {
        match setup.boundary {
            Boundary::Lithostatic => Some(lithostatic),
            Boundary::Dem(field) => Some(field[k]).filter(|b| b.is_finite() && *b > 0.0),
            Boundary::Overburden => carrying(lithostatic, setup.k * kin.dyy[k] / kin.dnorm[k]),
            Boundary::Passive => carrying(lithostatic, setup.k / std::f64::consts::SQRT_2),
        }
    };
    let single = setup.boundary.starts_face_node();
    let inflow_on = setup.inflow && !matches!(setup.boundary, Boundary::Dem(_));
    let (mut kept, mut cut) = (Vec::new(), Vec::new());
    for r in runs.iter().filter(|r| r.last > r.first || single) {
        let k = g.index(r.last, r.iy);
        match value(k, p[k]) {
            Some(b) => p[k] = b,
            None => kept.push(g.y(r.iy).to_string()),
        }
        if inflow_on && r.last > r.first {
            let flux = inflow(kin, setup, *r);
            p[k] += flux.pressure;
            if flux.cut {
                cut.push(g.y(r.iy).to_string());
            }
        }
    }
    let mut warnings = Vec::new();
    if !kept.is_empty() {
        let rule = match setup.boundary {
            Boundary::Dem(_) => "dem-boundary: the DEM's pressure is missing",
            Boundary::Passive => "passive-boundary: 1 - k/√2 < 0.1 (φ near 42°?)",
            _ => "overburden-boundary: 1 - k D̂_yy < 0.1 (φ near 42°?)",
        };
        warnings.push(format!(
            "{rule} at X_b of the rows Y = {}; they start lithostatic",
            kept.join(", ")
        ));
    }
    if !cut.is_empty() {
        warnings.push(format!(
            "inertial-boundary: the bed ahead of X_b reaches the grid's edge (X = {}) in the \
             rows Y = {}: the momentum flux of the bed beyond it is not counted, and p(X_b) is \
             low by it. A region of interest reaching the undisturbed bed (--region) counts it",
            g.x(g.nx - 1),
            cut.join(", ")
        ));
    }
    warnings
}

/// The momentum flux the bed ahead of a run passes to it.
struct Inflow {
    /// ρ ∫ a_x dX from X_b to the end of the bed ahead.
    pressure: f64,
    /// True when the bed ahead reaches the grid's last column.
    cut: bool,
}

/// Option `inertial-boundary`: the x-momentum balance (5.4) of the bed ahead of X_b, with
/// its stress isotropic and its shear's gradient neglected there, ∂p/∂X = −ρ a_x: the grains
/// the plough slows on their way in (a_x > 0 in its frame) load X_b by ρ ∫_{X_b}^{X_e} a_x dX,
/// X_e the last node of the bed ahead along the row (valid, at or below the free surface).
/// For V = V_x(X) x̂ that is ½ρ(V_x(X_e)² − V_x(X_b)²). The trapezoidal rule over the nodes.
fn inflow(kin: &Kinematics, setup: &PressureSetup, run: RowRun) -> Inflow {
    let g = &kin.grid;
    let bed = |ix: usize| {
        let k = g.index(ix, run.iy);
        kin.valid[k] && kin.ax[k].is_finite() && setup.surface.below(g, ix, run.iy)
    };
    let end = (run.last + 1..g.nx)
        .take_while(|&ix| bed(ix))
        .last()
        .unwrap_or(run.last);
    let a = |ix: usize| kin.ax[g.index(ix, run.iy)];
    let integral: f64 = (run.last..end)
        .map(|ix| 0.5 * (a(ix) + a(ix + 1)) * g.h)
        .sum();
    Inflow {
        pressure: setup.rho * integral,
        cut: end == g.nx - 1,
    }
}

/// The flowing runs of the rows 0 ≤ Y ≤ H_bed: where p is solved for.
fn integrated_runs(kin: &Kinematics, setup: &PressureSetup) -> Vec<RowRun> {
    let g = &kin.grid;
    let tol = 1e-9 * g.h;
    (0..g.ny)
        .filter(|&iy| (-tol..=setup.surface.h_bed + tol).contains(&g.y(iy)))
        .filter_map(|iy| setup.region.run[iy].map(|(first, last)| RowRun { iy, first, last }))
        .collect()
}

/// Option `lsq-pressure`: p at the runs' nodes but their last (X_b, lithostatic as for the
/// ODE) from the least-squares balances, at h and, for the error estimate, at 2h. Returns
/// the estimate (relative to the largest solved |p|) and the warnings.
fn least_squares_solve(
    kin: &Kinematics,
    setup: &PressureSetup,
    dhat: &[Vec<f64>; 3],
    runs: &[RowRun],
    p: &mut [f64],
) -> Result<(f64, Vec<String>), KineticsError> {
    let g = &kin.grid;
    let mut unknown = vec![false; g.len()];
    for r in runs {
        for ix in r.first..r.last {
            unknown[g.index(ix, r.iy)] = true;
        }
    }
    let (m, body) = box_coefficients(kin, setup, dhat);
    // Corners: the bed ahead of the face, and under the tip's row only at X ≥ 0 (the furrow
    // behind the tip lies under the blade, cut off from the heap).
    let start: Vec<f64> = (0..g.len())
        .map(|k| {
            let (ix, iy) = g.coords(k);
            let (x, y) = (g.x(ix), g.y(iy));
            let corner = if y > 0.0 {
                setup.face.ahead(x, y, g.h)
            } else {
                x >= -1e-9 * g.h
            };
            if corner { p[k] } else { f64::NAN }
        })
        .collect();
    let problem = least_squares::BoxProblem {
        grid: g,
        m: [&m[0], &m[1], &m[2]],
        body: [&body[0], &body[1]],
        p: &start,
        unknown: &unknown,
    };
    let singular = |e: least_squares::Singular| KineticsError::PressureSingular { x: e.x, y: e.y };
    let fine = least_squares::solve(&problem, 1).map_err(singular)?;
    let coarse = least_squares::solve(&problem, 2).map_err(singular)?;
    let solved = (0..g.len()).filter(|&k| unknown[k] && fine.p[k].is_finite());
    let scale = solved.clone().fold(0.0, |a: f64, k| a.max(fine.p[k].abs()));
    let error = solved
        .filter(|&k| fine.solved[k] && coarse.solved[k])
        .map(|k| ((fine.p[k] - coarse.p[k]).abs() / 3.0 / scale, k))
        .fold(
            (0.0, None),
            |a, (e, k)| if e > a.0 { (e, Some(k)) } else { a },
        );
    for k in (0..g.len()).filter(|&k| unknown[k]) {
        p[k] = fine.p[k];
    }
    let mut warnings = Vec::new();
    if fine.isolated > 0 {
        warnings.push(format!(
            "{} run nodes are in no cell of four nodes with a pressure: the least-squares \
             pressure (lsq-pressure) kept them lithostatic",
            fine.isolated
        ));
    }
    if let (e, Some(k)) = error
        && e > STEP_ERROR_WARN
    {
        let (ix, iy) = g.coords(k);
        warnings.push(format!(
            "the least-squares pressure's discretisation error, estimated against the same \
             solve at step 2h, reaches {:.1}% of the largest solved p (row Y = {}, X = {}): p \
             and the force are uncertain by about that much",
            100.0 * e,
            g.y(iy),
            g.x(ix)
        ));
    }
    Ok((error.0, warnings))
}

/// σ = p M per node (M = kD̂ − 1 where the bed flows, −1 elsewhere, as
/// [`super::force::stress_field`]) and the balances' right-hand sides ρ a_x, ρ (a_y + g).
fn box_coefficients(
    kin: &Kinematics,
    setup: &PressureSetup,
    dhat: &[Vec<f64>; 3],
) -> ([Vec<f64>; 3], [Vec<f64>; 2]) {
    let n = kin.grid.len();
    let flows = |k: usize| setup.region.flowing[k] && dhat[0][k].is_finite();
    let m = |c: usize, diagonal: f64| -> Vec<f64> {
        (0..n)
            .map(|k| if flows(k) { setup.k * dhat[c][k] } else { 0.0 } - diagonal)
            .collect()
    };
    let rho = setup.rho;
    (
        [m(0, 1.0), m(1, 0.0), m(2, 1.0)],
        [
            kin.ax.iter().map(|a| rho * a).collect(),
            kin.ay.iter().map(|a| rho * (a + setup.gravity)).collect(),
        ],
    )
}

/// p = ρg·max(Y_s − Y, 0) at valid nodes of the bed (ahead of the face, or at or below the
/// tip's row), NaN elsewhere; Y_s is the free surface over the node (the furrow's in the rows
/// Y ≤ 0 behind the tip: the grains the blade carries weigh on the blade, not on them).
fn lithostatic(kin: &Kinematics, setup: &PressureSetup) -> Vec<f64> {
    let g = &kin.grid;
    (0..g.len())
        .map(|k| {
            let (ix, iy) = g.coords(k);
            if !(kin.valid[k] && setup.face.material(g.x(ix), g.y(iy), g.h)) {
                return f64::NAN;
            }
            let over = setup.surface.over(g, ix, iy);
            let depth = over.map_or(0.0, |s| (s - g.y(iy)).max(0.0));
            setup.rho * setup.gravity * depth
        })
        .collect()
}

#[derive(Debug, Clone, Copy)]
struct RowRun {
    iy: usize,
    first: usize,
    last: usize,
}

/// Integrates (5.6) along one run from its last node (lithostatic) to its first.
fn integrate_row(
    kin: &Kinematics,
    setup: &PressureSetup,
    dir: &DirectionField,
    row: RowRun,
    p: &mut [f64],
    ode_a: &mut [f64],
    diag: &mut Diagnostics,
) -> Result<(), KineticsError> {
    let g = &kin.grid;
    let y = g.y(row.iy);
    let mut bc = Vec::with_capacity(row.last - row.first + 1);
    let mut smallest: Option<(f64, f64, f64)> = None;
    let mut sign_change = None;
    for ix in row.first..=row.last {
        let k = g.index(ix, row.iy);
        let (a, b, c) = coefficients(kin, setup, dir, k, diag);
        ode_a[k] = a;
        if smallest.is_none_or(|s| a.abs() < s.2.abs()) {
            smallest = Some((y, g.x(ix), a));
        }
        if ix > row.first && sign_change.is_none() && a * ode_a[k - 1] < 0.0 {
            sign_change = Some((y, g.x(ix - 1), g.x(ix)));
        }
        let a = floored(a, setup.k, &mut diag.floored);
        bc.push((b / a, c / a));
    }
    if let Some(s) = smallest.filter(|s| s.2.abs() < A_WARN) {
        diag.small_a.push(s);
    }
    diag.sign_changes.extend(sign_change);
    let scale = p[g.index(row.last, row.iy)]
        .abs()
        .max(setup.rho * setup.gravity * g.h);
    for ix in (row.first..row.last).rev() {
        let (i, k) = (ix - row.first, g.index(ix, row.iy));
        let b = 0.5 * (bc[i].0 + bc[i + 1].0);
        let c = 0.5 * (bc[i].1 + bc[i + 1].1);
        let next = exact_cell_step(p[k + 1], b, c, g.h);
        if !next.is_finite() || next.abs() > GROWTH_LIMIT * scale {
            return Err(KineticsError::PressureDiverged {
                y,
                x: g.x(ix),
                a: ode_a[k],
                bh: b * g.h,
            });
        }
        p[k] = next;
    }
    let run = &p[g.index(row.first, row.iy)..=g.index(row.last, row.iy)];
    if let Some((i, e)) = step_doubling_error(&bc, run, g.h)
        && diag.step_error.is_none_or(|w| e > w.0)
    {
        diag.step_error = Some((e, y, g.x(row.first + i)));
    }
    Ok(())
}

/// The discretisation error of a run's p, estimated by integrating again at step 2h over
/// every other node (same rule) and taking |p_h − p_2h|/3 (the scheme is second order):
/// the largest estimate relative to the run's max |p|, and the run index where it occurs.
/// An estimate that is not finite counts as infinite.
fn step_doubling_error(bc: &[(f64, f64)], p: &[f64], h: f64) -> Option<(usize, f64)> {
    let n = bc.len();
    let scale = p.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
    if n < 3 || scale == 0.0 {
        return None;
    }
    let (mut q, mut i) = (p[n - 1], n - 1);
    let mut worst = (0, 0.0);
    while i >= 2 {
        let b = 0.5 * (bc[i].0 + bc[i - 2].0);
        let c = 0.5 * (bc[i].1 + bc[i - 2].1);
        q = exact_cell_step(q, b, c, 2.0 * h);
        i -= 2;
        let e = (p[i] - q).abs() / 3.0 / scale;
        let e = if e.is_finite() { e } else { f64::INFINITY };
        if e > worst.1 {
            worst = (i, e);
        }
    }
    Some(worst)
}

/// A, B, C of (5.6) at node `k`.
fn coefficients(
    kin: &Kinematics,
    setup: &PressureSetup,
    dir: &DirectionField,
    k: usize,
    diag: &mut Diagnostics,
) -> (f64, f64, f64) {
    let kk = setup.k;
    let (dxx, dxy, dyy) = (dir.d[0][k], dir.d[1][k], dir.d[2][k]);
    let mut missing = false;
    let mut deriv = |v: Option<f64>| {
        v.unwrap_or_else(|| {
            missing = true;
            0.0
        })
    };
    let (x_xx, x_xy) = (deriv(dir.dx_xx[k]), deriv(dir.dx_xy[k]));
    let (y_xy, y_yy) = (deriv(dir.dy_xy[k]), deriv(dir.dy_yy[k]));
    if missing {
        let (ix, iy) = kin.grid.coords(k);
        diag.missing_derivative.0 += 1;
        diag.missing_derivative
            .1
            .get_or_insert((kin.grid.y(iy), kin.grid.x(ix)));
    }
    let one_m = 1.0 - kk * dyy;
    let a = (kk * dxx - 1.0) * one_m + kk * kk * dxy * dxy;
    let b = kk * kk * dxy * (x_xy + y_yy) + kk * (x_xx + y_xy) * one_m;
    let c = setup.rho * kin.ax[k] * one_m + kk * setup.rho * dxy * (kin.ay[k] + setup.gravity);
    (a, b, c)
}

/// A with |A| ≥ A_FLOOR, its sign kept (an exact zero takes the sign of the isochoric k²/2 − 1).
fn floored(a: f64, k: f64, count: &mut usize) -> f64 {
    if a.abs() >= A_FLOOR {
        return a;
    }
    *count += 1;
    let sign = if a != 0.0 {
        a.signum()
    } else if k * k / 2.0 - 1.0 > 0.0 {
        1.0
    } else {
        -1.0
    };
    sign * A_FLOOR
}

fn diagnostics_warnings(d: &Diagnostics) -> Vec<String> {
    let mut w = Vec::new();
    if let Some(&(y, x, a)) = d
        .small_a
        .iter()
        .min_by(|p, q| p.2.abs().total_cmp(&q.2.abs()))
    {
        w.push(format!(
            "the pressure ODE (5.6) is near-singular: |A| < {A_WARN} on {} of {} integrated \
             runs (smallest A = {a:.3e} at row Y = {y}, X = {x}; first at row Y = {}, X = {}); \
             A = k²/2 − 1 for an isochoric flow vanishes at phi ≈ 42.2°, and p there is \
             unreliable. A φ away from 42.2° (espm.phi_deg, --phi) moves A from 0",
            d.small_a.len(),
            d.runs,
            d.small_a[0].0,
            d.small_a[0].1
        ));
    }
    if !d.sign_changes.is_empty() {
        let places: Vec<String> = d
            .sign_changes
            .iter()
            .take(5)
            .map(|(y, x0, x1)| format!("row Y = {y} between X = {x0} and {x1}"))
            .collect();
        w.push(format!(
            "A of the pressure ODE (5.6) changes sign within {} integrated runs ({}{}): p \
             passes through a singular point there",
            d.sign_changes.len(),
            places.join("; "),
            if d.sign_changes.len() > 5 {
                "; …"
            } else {
                ""
            }
        ));
    }
    if let Some((e, y, x)) = d.step_error.filter(|e| e.0 > STEP_ERROR_WARN) {
        w.push(format!(
            "the pressure ODE's discretisation error, estimated by step doubling, reaches \
             {:.1}% of the run's largest p (row Y = {y}, X = {x}): the grid is coarse for this \
             field there (steep gradients of D/|D|, or a small A near φ ≈ 42°, amplify it); p \
             and the force are uncertain by about that much. A finer grid is no sure cure: on \
             the demo scene (v_c = 10) F_y moved −13% at h = 0.25 and +27% at h = 1 from h = 0.5, and \
             its spread over the windows grew tenfold at h = 0.25, fewer grains per cell \
             (docs/studies/study_grid.csv). `espm-post study-grid DUMPDIR --grids \
             0.25,0.5,1` shows how this run's force moves with h",
            100.0 * e
        ));
    }
    if d.floored > 0 {
        w.push(format!(
            "|A| < {A_FLOOR:e} at {} run nodes: A was held at ±{A_FLOOR:e} (sign kept)",
            d.floored
        ));
    }
    if let (n, Some((y, x))) = d.missing_derivative {
        w.push(format!(
            "{n} run nodes have no neighbour along an axis for the derivatives of D/|D| \
             (first at row Y = {y}, X = {x}); those derivatives were taken as 0"
        ));
    }
    w
}

/// The warning for tension at integrated nodes, naming the `solver` that gave it.
fn negative_pressure_warning(
    kin: &Kinematics,
    p: &[f64],
    integrated: &[bool],
    solver: &str,
) -> Vec<String> {
    let g = &kin.grid;
    let scale = (0..g.len())
        .filter(|&k| integrated[k])
        .map(|k| p[k].abs())
        .fold(0.0, f64::max);
    let neg: Vec<usize> = (0..g.len())
        .filter(|&k| integrated[k] && p[k] < -NEGATIVE_RELATIVE * scale)
        .collect();
    let Some(&first) = neg.first() else {
        return Vec::new();
    };
    let (ix, iy) = g.coords(first);
    vec![format!(
        "{solver} gives p < 0 (tension, which cohesionless grains cannot carry) at {} \
         integrated nodes (first at row Y = {}, X = {}: p = {:.3e})",
        neg.len(),
        g.y(iy),
        g.x(ix),
        p[first]
    )]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// p' + b p = c with constant b, c: p(x) = c/b + (p0 − c/b) e^{−b (x − x0)}; for small
    /// |b Δ| the same written as p0 e^{−bΔ} + c Δ Σ (−bΔ)ⁿ/(n+1)! to avoid cancellation.
    fn closed_form(p0: f64, b: f64, c: f64, dx: f64) -> f64 {
        let z = -b * dx;
        if z.abs() > 1e-2 {
            return c / b + (p0 - c / b) * z.exp();
        }
        let (mut term, mut sum) = (1.0, 0.0);
        for n in 0..12 {
            sum += term;
            term *= z / (n as f64 + 2.0);
        }
        p0 * z.exp() + c * dx * sum
    }

    #[test]
    fn exact_for_constant_coefficients_at_any_step() {
        for (b, c) in [
            (0.8, 2.0),
            (-1.3, 0.5),
            (3.0, -4.0),
            (1e-7, 1.0),
            (0.0, 2.5),
        ] {
            for h in [0.01, 0.25, 2.0] {
                let (mut p, p0) = (7.0, 7.0);
                for _ in 0..20 {
                    p = exact_cell_step(p, b, c, h);
                }
                let exact = closed_form(p0, b, c, -20.0 * h);
                assert!(
                    (p - exact).abs() <= 1e-12 * exact.abs().max(1.0),
                    "b {b} c {c} h {h}: {p} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn small_bh_limit_is_continuous() {
        let h = 0.5;
        let at_zero = exact_cell_step(3.0, 0.0, 2.0, h);
        assert_eq!(at_zero, 3.0 - 2.0 * h);
        for b in [1e-12, -1e-9, 1e-6, 2e-5, -2e-5] {
            let p = exact_cell_step(3.0, b, 2.0, h);
            assert!((p - closed_form(3.0, b, 2.0, -h)).abs() < 1e-14, "b {b}");
        }
    }

    #[test]
    fn overflow_is_not_finite_so_the_caller_can_refuse_it() {
        assert!(!exact_cell_step(1.0, 2000.0, 1.0, 0.5).is_finite());
        assert!(exact_cell_step(1.0, -2000.0, 1.0, 0.5).is_finite());
    }

    /// p(x) = e^{sin x} + x with b(x) = 1 + x²/10 and c = p' + b p, integrated leftward from
    /// x = 4 with endpoint-mean coefficients: second order in h.
    fn variable_coefficient_error(h: f64) -> f64 {
        let p = |x: f64| x.sin().exp() + x;
        let dp = |x: f64| x.cos() * x.sin().exp() + 1.0;
        let b = |x: f64| 1.0 + x * x / 10.0;
        let c = |x: f64| dp(x) + b(x) * p(x);
        let n = (4.0 / h).round() as usize;
        let mut v = p(4.0);
        let mut err: f64 = 0.0;
        for i in (0..n).rev() {
            let (x0, x1) = (i as f64 * h, (i + 1) as f64 * h);
            v = exact_cell_step(v, 0.5 * (b(x0) + b(x1)), 0.5 * (c(x0) + c(x1)), h);
            err = err.max((v - p(x0)).abs());
        }
        err
    }

    #[test]
    fn second_order_for_variable_coefficients() {
        let e = [0.2, 0.1, 0.05].map(variable_coefficient_error);
        for w in e.windows(2) {
            let ratio = w[0] / w[1];
            assert!((3.6..4.4).contains(&ratio), "errors {e:?}");
        }
    }

    #[test]
    fn floor_keeps_the_sign() {
        let mut n = 0;
        assert_eq!(floored(-1e-12, 1.0, &mut n), -A_FLOOR);
        assert_eq!(floored(1e-12, 1.0, &mut n), A_FLOOR);
        assert_eq!(floored(0.0, 1.0, &mut n), -A_FLOOR);
        assert_eq!(floored(0.0, 2.0, &mut n), A_FLOOR);
        assert_eq!(floored(0.3, 1.0, &mut n), 0.3);
        assert_eq!(n, 4);
    }
}
