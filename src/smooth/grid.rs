//! Smoothing a node field on the grid (docs/METHOD.md §4.3): R's `smooth.spline` with the given
//! `spar`, R's default knots and no weights, first along each row (in X), then along each
//! column (in Y) of the row-smoothed field. Each contiguous run of valid nodes of at least
//! four nodes is fitted on its own, on the nodes' coordinates, and its nodes take the fitted
//! values; gaps are never bridged, shorter runs and invalid nodes keep their values.
//!
//! Input and output: row-major fields (`iy * nx + ix`), any unit; the mask is unchanged.

use rayon::prelude::*;

use super::{Axis, SmoothingSpline, SplineError, SplineWarning};
use crate::grid::Grid;
use crate::scene::{MethodOption, Scene};

/// Fewest nodes in a run that is smoothed (R needs four distinct x).
pub const MIN_RUN: usize = 4;

/// How each run of a line is smoothed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Smoother {
    /// R's `smooth.spline` with this `spar` and R's default knots (docs/METHOD.md §4.3): its λ
    /// is relative to the run's own extent and node count, so its physical width moves with
    /// both.
    Spar(f64),
    /// A width fixed in the scene's length units (option `physical-smoothing`,
    /// docs/METHOD.md §4.10): all knots, and λ set so that each run's fit minimises
    /// Σ h (y − f)² + ℓ⁴ ∫ f″² dX. Away from the run's ends its transfer function is
    /// 1/(1 + (ℓω)⁴) (half power at wavenumber ω = 1/ℓ), whatever h or the extent. `spar` only
    /// names the fit in its errors.
    Width { width: f64, spar: f64 },
}

impl Smoother {
    /// The scene's smoother (docs/METHOD.md §4.3): R's `spar`, or with the option
    /// `physical-smoothing` the width that spar stands for (§4.10); `None` for
    /// `spar = "none"`.
    pub fn of_scene(scene: &Scene) -> Option<Smoother> {
        let spar = scene.espm.spar.value()?;
        Some(if scene.espm.uses(MethodOption::PhysicalSmoothing) {
            Smoother::Width {
                width: physical_width(spar, scene.large_diameter()),
                spar,
            }
        } else {
            Smoother::Spar(spar)
        })
    }

    /// λ of one run in R's scaled units (x̄ ∈ [0, 1]) for nodes `h` apart over `range`: `None`
    /// for R's own (from spar).
    fn lambda(self, h: f64, range: f64) -> Option<f64> {
        match self {
            Smoother::Spar(_) => None,
            Smoother::Width { width, .. } => Some(width.powi(4) / (h * range.powi(3))),
        }
    }

    fn spar(self) -> f64 {
        match self {
            Smoother::Spar(spar) | Smoother::Width { spar, .. } => spar,
        }
    }
}

/// ℓ per large grain diameter of [`Smoother::Width`] at `spar` = 0.6: R's own width at the
/// paper's grid (h = 0.5, the paper's grains) on a run short enough (< 50 nodes) for R to
/// use every node as a knot, where its λ is exactly of this form: (λ h range³)^(1/4) =
/// 1.47 large diameters (`paper_equivalent_width` in the tests), rounded. R's width is about
/// 2h at any h there, and grows past 49 nodes as R drops knots (4.8 diameters on 353 nodes).
pub const WIDTH_PER_DIAMETER: f64 = 1.5;

/// The physical width that stands for `spar` (option `physical-smoothing`): λ ∝ 256^(3 spar)
/// as in R, so ℓ = 1.5 d · 256^(0.75 (spar − 0.6)) for large grains of diameter `d`.
pub fn physical_width(spar: f64, diameter: f64) -> f64 {
    WIDTH_PER_DIAMETER * diameter * 256f64.powf(0.75 * (spar - 0.6))
}

/// The field `f` smoothed along rows, then columns, run by run (see the module docs);
/// `spar = None` returns `f` unchanged.
///
/// Errors name the line and run: a non-finite value at a valid node, or a run whose spline
/// cannot be fitted. Where R would warn and return the run's mean (spar ≥ 0.5 and a system
/// that cannot be factored), this is an error too, so that no run is flattened silently.
pub fn smooth_field(
    grid: &Grid,
    f: &[f64],
    valid: &[bool],
    spar: Option<f64>,
) -> Result<Vec<f64>, SplineError> {
    let mut out =
        smooth_fields_with(grid, &[f], valid, spar.map(Smoother::Spar)).map_err(|(_, e)| e)?;
    Ok(out.pop().expect("one field in, one out"))
}

/// [`smooth_field`] of several fields on one mask, with any [`Smoother`] (`None`: unchanged):
/// each is bit for bit what [`smooth_field`] gives for it at [`Smoother::Spar`], but a run's fit
/// is set up once for all of them (its knots, X'WX, Σ, λ and factorisation depend on the nodes
/// alone). An error comes with the index of the field it is about.
pub fn smooth_fields_with(
    grid: &Grid,
    fields: &[&[f64]],
    valid: &[bool],
    smoother: Option<Smoother>,
) -> Result<Vec<Vec<f64>>, (usize, SplineError)> {
    let size = |what, found| SplineError::GridSize {
        what,
        expected: grid.len(),
        found,
    };
    if let Some(k) = fields.iter().position(|f| f.len() != grid.len()) {
        return Err((k, size("field", fields[k].len())));
    }
    if valid.len() != grid.len() {
        return Err((0, size("mask", valid.len())));
    }
    let mut out: Vec<Vec<f64>> = fields.iter().map(|f| f.to_vec()).collect();
    let (nx, ny) = (grid.nx, grid.ny);
    let Some(smoother) = smoother.filter(|_| nx > 0 && ny > 0) else {
        return Ok(out);
    };
    let xs: Vec<f64> = (0..nx).map(|ix| grid.x(ix)).collect();
    let ys: Vec<f64> = (0..ny).map(|iy| grid.y(iy)).collect();
    let rows: Vec<Vec<Vec<f64>>> = (0..ny)
        .into_par_iter()
        .map(|iy| {
            let nodes = iy * nx..(iy + 1) * nx;
            let mut lines: Vec<Vec<f64>> = out.iter().map(|f| f[nodes.clone()].to_vec()).collect();
            smooth_lines(&mut lines, &valid[nodes], &xs, smoother)
                .map_err(|(k, e)| (k, e.at(Axis::Row, iy)))?;
            Ok(lines)
        })
        .collect::<Result<_, _>>()?;
    for (iy, lines) in rows.iter().enumerate() {
        for (f, line) in out.iter_mut().zip(lines) {
            f[iy * nx..(iy + 1) * nx].copy_from_slice(line);
        }
    }
    let columns: Vec<Vec<Vec<f64>>> = (0..nx)
        .into_par_iter()
        .map(|ix| {
            let mut lines: Vec<Vec<f64>> = out
                .iter()
                .map(|f| (0..ny).map(|iy| f[iy * nx + ix]).collect())
                .collect();
            let ok: Vec<bool> = (0..ny).map(|iy| valid[iy * nx + ix]).collect();
            smooth_lines(&mut lines, &ok, &ys, smoother)
                .map_err(|(k, e)| (k, e.at(Axis::Column, ix)))?;
            Ok(lines)
        })
        .collect::<Result<_, _>>()?;
    for (ix, lines) in columns.iter().enumerate() {
        for (f, column) in out.iter_mut().zip(lines) {
            for (iy, &v) in column.iter().enumerate() {
                f[iy * nx + ix] = v;
            }
        }
    }
    Ok(out)
}

/// A failed run of a line: its node range and the fit's error.
struct RunError {
    start: usize,
    end: usize,
    source: SplineError,
}

impl RunError {
    fn at(self, axis: Axis, line: usize) -> SplineError {
        SplineError::Run {
            axis,
            line,
            start: self.start,
            end: self.end,
            source: Box::new(self.source),
        }
    }
}

/// Smooths lines in place, all on the nodes `coord` with one mask: each run of at least
/// [`MIN_RUN`] valid nodes is replaced by its fitted values; an error comes with the index of
/// the line it is about.
fn smooth_lines(
    lines: &mut [Vec<f64>],
    valid: &[bool],
    coord: &[f64],
    smoother: Smoother,
) -> Result<(), (usize, RunError)> {
    for (start, end) in runs(valid) {
        if end - start < MIN_RUN {
            continue;
        }
        let fail = |k, source| (k, RunError { start, end, source });
        let ys: Vec<&[f64]> = lines.iter().map(|l| &l[start..end]).collect();
        let x = &coord[start..end];
        let lambda = smoother.lambda(x[1] - x[0], x[end - start - 1] - x[0]);
        let fits = SmoothingSpline::fitted_values_each(x, &ys, smoother.spar(), lambda)
            .map_err(|(k, e)| fail(k, e))?;
        for (k, (fitted, warning)) in fits.into_iter().enumerate() {
            if let Some(SplineWarning::SparTooLarge { spar, pivot }) = warning {
                return Err(fail(k, SplineError::SparTooLarge { spar, pivot }));
            }
            if fitted.len() != end - start {
                // Node coordinates closer than R's tie tolerance were pooled (h tiny against |X|).
                let tied = SplineError::TiedNodes {
                    distinct: fitted.len(),
                    nodes: end - start,
                };
                return Err(fail(k, tied));
            }
            lines[k][start..end].copy_from_slice(&fitted);
        }
    }
    Ok(())
}

/// The maximal runs `[start, end)` of `true` in `valid`.
fn runs(valid: &[bool]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, &ok) in valid.iter().chain(std::iter::once(&false)).enumerate() {
        match (ok, start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(nx: usize, ny: usize) -> Grid {
        Grid {
            h: 0.5,
            i0: -3,
            j0: 0,
            nx,
            ny,
        }
    }

    fn wiggle(k: usize) -> f64 {
        let k = k as f64;
        (0.37 * k).sin() + 0.3 * (1.7 * k).cos()
    }

    /// R's width at `spar` for a run of `n` nodes `h` apart: (λ h range³)^(1/4), λ of R's fit
    /// (default knots), in physical units.
    fn paper_equivalent_width(n: usize, h: f64, spar: f64) -> f64 {
        let x: Vec<f64> = (0..n).map(|i| i as f64 * h).collect();
        let y: Vec<f64> = (0..n).map(wiggle).collect();
        let fit = SmoothingSpline::fit(&x, &y, None, spar, false).unwrap();
        (fit.lambda() * h * ((n - 1) as f64 * h).powi(3)).powf(0.25)
    }

    #[test]
    fn the_physical_width_at_spar_0_6_is_r_own_at_the_paper_grid_and_r_own_moves_with_h_and_extent()
    {
        let d = 0.67;
        for n in [20, 40] {
            let r = paper_equivalent_width(n, 0.5, 0.6);
            let ours = physical_width(0.6, d);
            assert!((r / ours - 1.0).abs() < 0.03, "n {n}: R {r}, ours {ours}");
        }
        // R's width doubles with h and grows with the extent past 49 nodes (fewer knots).
        let at = |n, h| paper_equivalent_width(n, h, 0.6);
        assert!((at(40, 1.0) / at(40, 0.5) - 2.0).abs() < 0.05);
        assert!(at(353, 0.5) > 3.0 * at(40, 0.5));
        // spar moves λ as R does: λ ∝ 256^(3 spar), ℓ ∝ λ^(1/4).
        let ratio = physical_width(0.7, d) / physical_width(0.5, d);
        assert!((ratio - 256f64.powf(0.15)).abs() < 1e-12);
    }

    /// The amplitude kept of sin(ωX) by `smoother` on one row of `n` nodes `h` apart, fitted
    /// by least squares on sin and cos over the middle half of the row (away from its ends).
    fn kept_amplitude(smoother: Smoother, n: usize, h: f64, omega: f64) -> f64 {
        let g = Grid {
            h,
            i0: 0,
            j0: 0,
            nx: n,
            ny: 1,
        };
        let f: Vec<f64> = (0..n).map(|i| (omega * g.x(i)).sin()).collect();
        let out = smooth_fields_with(&g, &[&f], &vec![true; n], Some(smoother))
            .unwrap()
            .pop()
            .unwrap();
        let (mut ss, mut sc, mut cc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (i, y) in out.iter().enumerate().take(3 * n / 4).skip(n / 4) {
            let (s, c) = (omega * g.x(i)).sin_cos();
            (ss, sc, cc) = (ss + s * s, sc + s * c, cc + c * c);
            (ys, yc) = (ys + y * s, yc + y * c);
        }
        let det = ss * cc - sc * sc;
        let (a, b) = ((ys * cc - yc * sc) / det, (yc * ss - ys * sc) / det);
        a.hypot(b)
    }

    #[test]
    fn a_physical_width_keeps_the_same_share_of_a_wave_whatever_h_and_extent() {
        let width = 1.0;
        let smoother = Smoother::Width { width, spar: 0.6 };
        for omega in [0.5, 1.0, 1.5] {
            let expected = 1.0 / (1.0 + (omega * width).powi(4));
            for (h, extent) in [(0.25, 30.0), (0.5, 30.0), (0.5, 120.0), (0.25, 120.0)] {
                let n = (extent / h) as usize + 1;
                let kept = kept_amplitude(smoother, n, h, omega);
                assert!(
                    (kept - expected).abs() < 0.03,
                    "ω {omega}, h {h}, extent {extent}: kept {kept}, 1/(1 + (ωℓ)⁴) = {expected}"
                );
            }
        }
        // R's spar keeps a share that moves with h and the extent.
        let r = |h: f64, extent: f64| {
            kept_amplitude(Smoother::Spar(0.6), (extent / h) as usize + 1, h, 1.0)
        };
        assert!((r(0.25, 30.0) - r(0.5, 120.0)).abs() > 0.3);
    }

    #[test]
    fn runs_are_maximal() {
        let v = [true, true, false, true, false, false, true, true, true];
        assert_eq!(runs(&v), vec![(0, 2), (3, 4), (6, 9)]);
        assert!(runs(&[false, false]).is_empty());
    }

    #[test]
    fn no_spar_is_the_identity() {
        let g = grid(7, 5);
        let f: Vec<f64> = (0..g.len()).map(wiggle).collect();
        let out = smooth_field(&g, &f, &vec![true; g.len()], None).unwrap();
        assert_eq!(out, f);
    }

    #[test]
    fn a_row_with_a_gap_is_fitted_run_by_run_and_short_runs_stay() {
        let g = grid(20, 1);
        let f: Vec<f64> = (0..20).map(wiggle).collect();
        let mut valid = vec![true; 20];
        valid[7] = false; // runs 0..7, 8..11 (3 nodes, kept), 12..20
        valid[11] = false;
        let out = smooth_field(&g, &f, &valid, Some(0.6)).unwrap();
        let xs: Vec<f64> = (0..20).map(|i| g.x(i)).collect();
        for (s, e) in [(0, 7), (12, 20)] {
            let fit = SmoothingSpline::fit(&xs[s..e], &f[s..e], None, 0.6, false).unwrap();
            assert_eq!(&out[s..e], fit.fitted());
            assert_ne!(&out[s..e], &f[s..e]);
        }
        assert_eq!(&out[7..12], &f[7..12]);
    }

    #[test]
    fn rows_then_columns() {
        let g = grid(9, 6);
        let f: Vec<f64> = (0..g.len()).map(wiggle).collect();
        let valid = vec![true; g.len()];
        let out = smooth_field(&g, &f, &valid, Some(0.5)).unwrap();
        let mut rows = f.clone();
        let xs: Vec<f64> = (0..9).map(|i| g.x(i)).collect();
        let ys: Vec<f64> = (0..6).map(|j| g.y(j)).collect();
        for iy in 0..6 {
            let fit = SmoothingSpline::fit(&xs, &f[iy * 9..iy * 9 + 9], None, 0.5, false).unwrap();
            rows[iy * 9..iy * 9 + 9].copy_from_slice(fit.fitted());
        }
        for ix in 0..9 {
            let col: Vec<f64> = (0..6).map(|iy| rows[iy * 9 + ix]).collect();
            let fit = SmoothingSpline::fit(&ys, &col, None, 0.5, false).unwrap();
            for iy in 0..6 {
                assert_eq!(out[iy * 9 + ix], fit.fitted()[iy]);
            }
        }
    }

    #[test]
    fn a_linear_field_is_reproduced() {
        let g = grid(40, 12);
        let f: Vec<f64> = (0..g.len())
            .map(|k| {
                let (ix, iy) = g.coords(k);
                1.5 - 0.25 * g.x(ix) + 2.0 * g.y(iy)
            })
            .collect();
        let mut valid = vec![true; g.len()];
        for k in [5, 17, 60, 61, 200, 333, 334, 335] {
            valid[k] = false;
        }
        let out = smooth_field(&g, &f, &valid, Some(0.6)).unwrap();
        for (k, (o, v)) in out.iter().zip(&f).enumerate() {
            assert!(
                (o - v).abs() <= 1e-10 * v.abs().max(1.0),
                "node {k}: {o} vs {v}"
            );
        }
    }

    #[test]
    fn fields_smoothed_together_are_each_smoothed_alone_bit_for_bit() {
        let g = grid(30, 9);
        let f: Vec<f64> = (0..g.len()).map(wiggle).collect();
        let h: Vec<f64> = (0..g.len()).map(|k| wiggle(3 * k + 1) - 0.5).collect();
        let mut valid = vec![true; g.len()];
        for k in [4, 40, 41, 100, 171, 200] {
            valid[k] = false;
        }
        let both = smooth_fields_with(&g, &[&f, &h], &valid, Some(Smoother::Spar(0.6))).unwrap();
        for (alone, together) in [&f, &h].iter().zip(&both) {
            let alone = smooth_field(&g, alone, &valid, Some(0.6)).unwrap();
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&alone), bits(together));
        }
        let mut bad = h.clone();
        bad[65] = f64::NAN;
        let (k, err) =
            smooth_fields_with(&g, &[&f, &bad], &valid, Some(Smoother::Spar(0.6))).unwrap_err();
        assert_eq!(k, 1, "the error is about the second field: {err}");
        assert!(matches!(err, SplineError::Run { line: 2, .. }), "{err}");
    }

    #[test]
    fn errors_name_the_line_and_run() {
        let g = grid(10, 2);
        let mut f: Vec<f64> = (0..20).map(wiggle).collect();
        f[13] = f64::NAN;
        let err = smooth_field(&g, &f, &[true; 20], Some(0.6)).unwrap_err();
        assert!(
            matches!(
                err,
                SplineError::Run {
                    axis: Axis::Row,
                    line: 1,
                    start: 0,
                    end: 10,
                    ..
                }
            ),
            "{err}"
        );
        let err = smooth_field(&g, &f[..19], &[true; 20], Some(0.6)).unwrap_err();
        assert!(matches!(err, SplineError::GridSize { what: "field", .. }));
    }
}
