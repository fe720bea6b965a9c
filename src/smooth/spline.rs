//! R's `stats::smooth.spline(x, y, w, spar, all.knots)` with `spar` given and `cv = FALSE`,
//! reproduced step by step (see `fixtures/smooth_spline/` for R's own numbers).
//!
//! The fit minimises `Σ w_i (y_i − f(x̄_i))² + λ ∫₀¹ f''(t)² dt` over cubic splines on R's
//! knots, in the scaled abscissa `x̄ = (x − min)/range ∈ [0, 1]`, with
//! `λ = r · 16^(6 spar − 2)` (= r · 256^(3 spar − 1)) and `r = tr′(X'WX) / tr′(Σ)`, the ratio of
//! partial traces over the diagonal entries 3..nk−3 (1-based). The penalty Gram matrix uses
//! R's constant 0.3330 in place of 1/3 in its Simpson-like integral. x and y are in the
//! caller's units; `lambda` is in the scaled units; derivatives from [`SmoothingSpline::predict`]
//! are in the caller's units (d/dx, not d/dx̄).

use super::band::Band;
use super::bspline::{self, ORDER};
use super::pool::{self, Pooled};
use super::{SplineError, SplineWarning};

/// R's weight on the cross term of `∫ B_i'' B_j''` over a knot interval (1/3 in exact maths).
const GRAM_CUBIC_TERM: f64 = 0.3330;

/// A fitted smoothing spline: R's `smooth.spline` object, reduced to what ESPM and the CLI
/// read.
#[derive(Debug, Clone, PartialEq)]
pub struct SmoothingSpline {
    ux: Vec<f64>,
    fitted: Vec<f64>,
    leverages: Vec<f64>,
    knots: Vec<f64>,
    coef: Vec<f64>,
    xmin: f64,
    range: f64,
    ratio: f64,
    lambda: f64,
    df: f64,
    warning: Option<SplineWarning>,
}

/// Fitted values at the sorted distinct x, and R's warning if any.
pub(crate) type Fitted = (Vec<f64>, Option<SplineWarning>);

/// Four diagonals of a symmetric band matrix: `diag[k][i]` is element (i, i + k).
type Diagonals = [Vec<f64>; ORDER];

impl SmoothingSpline {
    /// Fits R's smoothing spline of `y` on `x` (optional weights `w`, smoothing parameter
    /// `spar`, `all_knots` = R's `all.knots`).
    ///
    /// Errors as R stops: non-finite or mismatched inputs, negative or all-zero weights, fewer
    /// than four distinct x, a zero IQR of x, and a system that cannot be factored when
    /// `spar < 0.5`. For `spar >= 0.5` R instead warns and returns the mean of y; so does this,
    /// with [`SmoothingSpline::warning`] set.
    pub fn fit(
        x: &[f64],
        y: &[f64],
        w: Option<&[f64]>,
        spar: f64,
        all_knots: bool,
    ) -> Result<Self, SplineError> {
        if !spar.is_finite() {
            return Err(SplineError::BadSpar { spar });
        }
        let w = pool::check(x, y, w)?;
        let data = pool::pool(x, y, w.as_deref())?;
        Design::new(&data, spar, all_knots, None).fit(&data.ybar, y, true)
    }

    /// R's fitted values (at the sorted distinct x) of unweighted fits with default knots of
    /// each of `ys` on the same `x`, with R's warning for each; the leverages are not computed.
    /// This is the grid's path. Each fit is bit for bit that of [`Self::fit`], but the knots,
    /// X'WX, Σ, λ and the factorisation, which depend on x alone, are computed once. An error
    /// comes with the index of the y it is about.
    ///
    /// With `lambda = Some(λ)` the fits use all knots (R's `all.knots = TRUE`) and that λ, in
    /// R's scaled units of x̄ ∈ [0, 1], in place of R's `r · 256^(3 spar − 1)`; `spar` then
    /// only names the fit in its errors.
    pub(crate) fn fitted_values_each(
        x: &[f64],
        ys: &[&[f64]],
        spar: f64,
        lambda: Option<f64>,
    ) -> Result<Vec<Fitted>, (usize, SplineError)> {
        if !spar.is_finite() || lambda.is_some_and(|l| !(l.is_finite() && l > 0.0)) {
            return Err((0, SplineError::BadSpar { spar }));
        }
        let pooled = ys
            .iter()
            .enumerate()
            .map(|(k, y)| {
                pool::check(x, y, None)
                    .and_then(|_| pool::pool(x, y, None))
                    .map_err(|e| (k, e))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let Some(first) = pooled.first() else {
            return Ok(Vec::new());
        };
        let design = Design::new(first, spar, lambda.is_some(), lambda);
        ys.iter()
            .zip(&pooled)
            .enumerate()
            .map(|(k, (y, data))| {
                let fit = design.fit(&data.ybar, y, false).map_err(|e| (k, e))?;
                Ok((fit.fitted, fit.warning))
            })
            .collect()
    }

    /// R's answer when the system cannot be factored at `spar >= 0.5`: the mean of y, df = 1.
    /// (R leaves the coefficients unsolved; here they are the mean too, so that `predict`
    /// agrees with `fitted`.)
    fn mean_fallback(mut self, mean: f64, spar: f64, pivot: usize) -> Self {
        let nx = self.ux.len();
        self.fitted = vec![mean; nx];
        self.coef = vec![mean; self.knots.len() - ORDER];
        self.leverages = vec![0.0; nx];
        self.df = 1.0;
        self.warning = Some(SplineWarning::SparTooLarge { spar, pivot });
        self
    }

    /// R's `predict(fit, x, deriv)$y`: the `deriv`-th derivative (in x's units) at `x`. Outside
    /// the data's range the spline is continued linearly (value and slope of the end), so the
    /// first derivative is the end slope there and higher ones are 0. NaN for a NaN `x`.
    pub fn predict(&self, x: f64, deriv: u32) -> f64 {
        let s = (x - self.xmin) / self.range;
        let y = if (0.0..=1.0).contains(&s) {
            bspline::evaluate(&self.knots, &self.coef, s, deriv)
        } else if s.is_nan() {
            return f64::NAN;
        } else {
            self.extrapolate(s, deriv)
        };
        match deriv {
            0 => y,
            1 => y / self.range,
            2 => y / (self.range * self.range),
            d => y / self.range.powf(f64::from(d)),
        }
    }

    /// The value (deriv 0) or scaled slope (deriv 1) outside [0, 1] in scaled units, as R's
    /// `predict.smooth.spline.fit` builds it from the ends.
    fn extrapolate(&self, s: f64, deriv: u32) -> f64 {
        // R evaluates the ends at (min - min)/range and ((min + range) - min)/range.
        let end = if s < 0.0 {
            0.0
        } else {
            (((self.xmin + self.range) - self.xmin) / self.range).min(1.0)
        };
        let slope = bspline::evaluate(&self.knots, &self.coef, end, 1) / self.range * self.range;
        match deriv {
            0 => {
                let value = bspline::evaluate(&self.knots, &self.coef, end, 0);
                if s < 0.0 {
                    value + slope * (s - 0.0)
                } else {
                    value + slope * (s - 1.0)
                }
            }
            1 => slope,
            _ => 0.0,
        }
    }

    /// R's `fit$y`: fitted values at the distinct x ([`SmoothingSpline::ux`]).
    pub fn fitted(&self) -> &[f64] {
        &self.fitted
    }

    /// R's `fit$x`: the distinct x, sorted.
    pub fn ux(&self) -> &[f64] {
        &self.ux
    }

    /// R's `fit$lambda`, in the scaled units of x̄ ∈ [0, 1].
    pub fn lambda(&self) -> f64 {
        self.lambda
    }

    /// R's `fit$ratio`: tr′(X'WX) / tr′(Σ) over the partial traces.
    pub fn ratio(&self) -> f64 {
        self.ratio
    }

    /// R's `fit$df`: equivalent degrees of freedom, the sum of the leverages.
    pub fn df(&self) -> f64 {
        self.df
    }

    /// R's `fit$lev`: leverages at the distinct x.
    pub fn leverages(&self) -> &[f64] {
        &self.leverages
    }

    /// R's `fit$fit$knot`: the knot vector on [0, 1], boundary knots 4-fold.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// R's `fit$fit$coef`: the B-spline coefficients.
    pub fn coef(&self) -> &[f64] {
        &self.coef
    }

    /// The warning R would have raised, if any.
    pub fn warning(&self) -> Option<&SplineWarning> {
        self.warning.as_ref()
    }
}

/// Number of inner knots for `n` distinct x: R's `.nknots.smspl` (all up to 49, then a
/// piecewise log-linear growth, truncated: 50 gives 49 by rounding of 2^log2(50)).
pub fn knot_count(n: usize) -> usize {
    if n < 50 {
        return n;
    }
    let (a1, a2, a3, a4) = (50f64.log2(), 100f64.log2(), 140f64.log2(), 200f64.log2());
    let n = n as f64;
    let v = if n < 200.0 {
        2f64.powf(a1 + (a2 - a1) * (n - 50.0) / 150.0)
    } else if n < 800.0 {
        2f64.powf(a2 + (a3 - a2) * (n - 200.0) / 600.0)
    } else if n < 3200.0 {
        2f64.powf(a3 + (a4 - a3) * (n - 800.0) / 2400.0)
    } else {
        200.0 + (n - 3200.0).powf(0.2)
    };
    v.trunc() as usize
}

/// R's knot vector: `nknots` of the scaled x chosen by `trunc(seq(1, nx, length.out))`, with
/// the two ends repeated three more times.
fn knot_vector(xbar: &[f64], nknots: usize) -> Vec<f64> {
    let nx = xbar.len();
    let mut knots = vec![xbar[0]; 3];
    if nknots == nx {
        knots.extend_from_slice(xbar);
    } else {
        let by = (nx - 1) as f64 / (nknots - 1) as f64;
        knots.extend((0..nknots).map(|i| {
            let index = if i + 1 == nknots {
                nx
            } else {
                (1.0 + i as f64 * by).trunc() as usize
            };
            xbar[index - 1]
        }));
    }
    knots.extend([xbar[nx - 1]; 3]);
    knots
}

/// Everything of a fit that depends on the distinct x and their weights alone (not on y):
/// R's knots, the basis at each point, X'WX (R's `stxwx`), Σ (R's `sgram`), the trace ratio
/// and λ (R's `sbart`), and the Cholesky factor of X'WX + λΣ (or the pivot where it failed).
struct Design {
    ux: Vec<f64>,
    xbar: Vec<f64>,
    xmin: f64,
    range: f64,
    knots: Vec<f64>,
    ws2: Vec<f64>,
    /// Knot interval and basis values at each distinct point.
    basis: Vec<(usize, [f64; ORDER])>,
    ratio: f64,
    lambda: f64,
    spar: f64,
    factor: Result<Band, usize>,
}

impl Design {
    /// The design of pooled `data` (its y is not used), with R's λ of `spar`, or `lambda` when
    /// given.
    fn new(data: &Pooled, spar: f64, all_knots: bool, lambda: Option<f64>) -> Design {
        let nx = data.ux.len();
        let (xmin, range) = (data.ux[0], data.ux[nx - 1] - data.ux[0]);
        let xbar: Vec<f64> = data.ux.iter().map(|u| (u - xmin) / range).collect();
        let nknots = if all_knots { nx } else { knot_count(nx) };
        let knots = knot_vector(&xbar, nknots);
        // R's sbart works with sqrt(w) and squares it again.
        let ws2: Vec<f64> = data
            .wbar
            .iter()
            .map(|&w| if w > 0.0 { w.sqrt() } else { w })
            .map(|s| s * s)
            .collect();
        let nk = knots.len() - ORDER;
        let basis: Vec<_> = xbar
            .iter()
            .map(|&x| {
                let l = bspline::interval(&knots, nk, x);
                (l, bspline::values(&knots, l, x))
            })
            .collect();
        let xtwx = cross_products(nk, &basis, &ws2);
        let gram = penalty_gram(&knots);
        let part = 2..nk - 3;
        let ratio = xtwx[0][part.clone()].iter().sum::<f64>() / gram[0][part].iter().sum::<f64>();
        let lambda = lambda.unwrap_or_else(|| ratio * 16f64.powf(spar * 6.0 - 2.0));
        let factor = Band::from_fn(nk, |j, k| xtwx[k][j - k] + lambda * gram[k][j - k]).factor();
        Design {
            ux: data.ux.clone(),
            xbar,
            xmin,
            range,
            knots,
            ws2,
            basis,
            ratio,
            lambda,
            spar,
            factor,
        }
    }

    /// The fit of the pooled responses `ybar` (of the raw `y`, whose mean R returns when the
    /// system cannot be factored at `spar >= 0.5`).
    fn fit(
        &self,
        ybar: &[f64],
        y: &[f64],
        with_leverages: bool,
    ) -> Result<SmoothingSpline, SplineError> {
        let spline = SmoothingSpline {
            ux: self.ux.clone(),
            fitted: vec![],
            leverages: vec![],
            knots: self.knots.clone(),
            coef: vec![],
            xmin: self.xmin,
            range: self.range,
            ratio: self.ratio,
            lambda: self.lambda,
            df: 0.0,
            warning: None,
        };
        let spar = self.spar;
        match &self.factor {
            Ok(r) => Ok(self.solved(spline, r, ybar, with_leverages)),
            Err(pivot) if spar < 0.5 => Err(SplineError::NotPositiveDefinite {
                spar,
                pivot: *pivot,
            }),
            Err(pivot) => Ok(spline.mean_fallback(pool::mean(y), spar, *pivot)),
        }
    }

    /// Completes `spline` from the Cholesky factor `r` and the right-hand side X'Wy of `ybar`.
    fn solved(
        &self,
        mut spline: SmoothingSpline,
        r: &Band,
        ybar: &[f64],
        with_leverages: bool,
    ) -> SmoothingSpline {
        let mut coef = right_hand_side(self.knots.len() - ORDER, &self.basis, ybar, &self.ws2);
        r.solve(&mut coef);
        spline.fitted = self
            .xbar
            .iter()
            .zip(&self.basis)
            .map(|(&s, &(l, _))| bspline::evaluate_in(&self.knots, &coef, l, s, 0))
            .collect();
        spline.coef = coef;
        if with_leverages {
            spline.leverages = leverages(r, &self.knots, &self.xbar, &self.basis, &self.ws2);
            spline.df = spline.leverages.iter().sum();
        }
        spline
    }
}

fn zero_diagonals(nk: usize) -> Diagonals {
    std::array::from_fn(|_| vec![0.0; nk])
}

/// X'WX (four diagonals) over the distinct points from their basis values, weights `ws2`
/// (R's `stxwx`).
fn cross_products(nk: usize, basis: &[(usize, [f64; ORDER])], ws2: &[f64]) -> Diagonals {
    let mut hs = zero_diagonals(nk);
    for (&(l, v), &w2) in basis.iter().zip(ws2) {
        let j0 = l + 1 - ORDER;
        for i in 0..ORDER {
            hs[0][j0 + i] += w2 * (v[i] * v[i]);
            for k in 1..ORDER - i {
                hs[k][j0 + i] += w2 * v[i] * v[i + k];
            }
        }
    }
    hs
}

/// X'Wy over the distinct points (the rest of R's `stxwx`).
fn right_hand_side(
    nk: usize,
    basis: &[(usize, [f64; ORDER])],
    ybar: &[f64],
    ws2: &[f64],
) -> Vec<f64> {
    let mut xwy = vec![0.0; nk];
    for ((&(l, v), &z), &w2) in basis.iter().zip(ybar).zip(ws2) {
        let j0 = l + 1 - ORDER;
        for i in 0..ORDER {
            xwy[j0 + i] += w2 * z * v[i];
        }
    }
    xwy
}

/// Σ_ij = ∫₀¹ B_i'' B_j'' (four diagonals), interval by interval with B'' linear on each, as
/// R's `sgram` computes it (including its constant 0.3330).
fn penalty_gram(knots: &[f64]) -> Diagonals {
    let nk = knots.len() - ORDER;
    let mut sg = zero_diagonals(nk);
    for i in 0..nk {
        let h = knots[i + 1] - knots[i];
        if h == 0.0 {
            continue;
        }
        let l = bspline::interval(knots, nk, knots[i]);
        let a = bspline::second_derivatives(knots, l, knots[i]);
        let right = bspline::second_derivatives(knots, l, knots[i + 1]);
        let b: [f64; ORDER] = std::array::from_fn(|m| right[m] - a[m]);
        let j0 = l + 1 - ORDER;
        for ii in 0..ORDER {
            for (k, diagonal) in sg.iter_mut().enumerate().take(ORDER - ii) {
                let jj = ii + k;
                diagonal[j0 + ii] += h
                    * (a[ii] * a[jj]
                        + (b[ii] * a[jj] + b[jj] * a[ii]) * 0.5
                        + b[ii] * b[jj] * GRAM_CUBIC_TERM);
            }
        }
    }
    sg
}

/// Leverages `w_i b_iᵀ A⁻¹ b_i` at the distinct points (R's `sslvrg` with `sinerp`). At the
/// right end R evaluates the basis just inside the last interval; elsewhere the basis values
/// are those of X'WX.
fn leverages(
    r: &Band,
    knots: &[f64],
    xbar: &[f64],
    basis: &[(usize, [f64; ORDER])],
    ws2: &[f64],
) -> Vec<f64> {
    let nk = knots.len() - ORDER;
    let p = r.inverse_band();
    xbar.iter()
        .zip(basis)
        .zip(ws2)
        .map(|((&x, &(l, b)), &w2)| {
            let (l, b) = if x >= knots[nk] {
                let xv = knots[nk] - 1e-11;
                let l = bspline::interval(knots, nk, xv);
                (l, bspline::values(knots, l, xv))
            } else {
                (l, b)
            };
            let j = l + 1 - ORDER;
            let quad = p[j][0] * (b[0] * b[0])
                + 2.0 * p[j][1] * b[0] * b[1]
                + 2.0 * p[j][2] * b[0] * b[2]
                + 2.0 * p[j][3] * b[0] * b[3]
                + p[j + 1][0] * (b[1] * b[1])
                + 2.0 * p[j + 1][1] * b[1] * b[2]
                + 2.0 * p[j + 1][2] * b[1] * b[3]
                + p[j + 2][0] * (b[2] * b[2])
                + 2.0 * p[j + 2][1] * b[2] * b[3]
                + p[j + 3][0] * (b[3] * b[3]);
            quad * w2
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn knot_counts_match_r() {
        let cases = [
            (49, 49),
            (50, 49),
            (51, 50),
            (120, 69),
            (199, 99),
            (200, 99),
            (401, 111),
            (800, 140),
            (803, 140),
            (3200, 200),
            (5000, 204),
        ];
        for (n, k) in cases {
            assert_eq!(knot_count(n), k, "n = {n}");
        }
    }

    #[test]
    fn a_straight_line_is_reproduced() {
        let x: Vec<f64> = (0..30).map(|i| (i as f64 * 0.37).powf(1.3)).collect();
        let y: Vec<f64> = x.iter().map(|x| 2.0 - 0.5 * x).collect();
        let fit = SmoothingSpline::fit(&x, &y, None, 0.8, false).unwrap();
        for (f, want) in fit.fitted().iter().zip(&y) {
            assert!((f - want).abs() < 1e-10, "{f} vs {want}");
        }
        assert!((fit.predict(100.0, 0) - (2.0 - 50.0)).abs() < 1e-9);
        assert!((fit.predict(-3.0, 1) + 0.5).abs() < 1e-10);
        assert_eq!(fit.predict(-3.0, 2), 0.0);
    }

    /// R 4.2.2 on x = 0..19, y = sin(x/3): spar 1.5 fits (df 2.0000079977285252, y[1]
    /// 0.797_758_107_741_770_8), and so does spar 2, ill-conditioned (df 2.00047); spar 3
    /// warns "smoothing parameter value too large" and returns the mean; spar −5 stops with
    /// "smoothing parameter value too small".
    #[test]
    fn spar_far_too_small_or_large_is_handled_as_r_does() {
        let x: Vec<f64> = (0..20).map(f64::from).collect();
        let y: Vec<f64> = x.iter().map(|x| (x / 3.0).sin()).collect();
        assert!(matches!(
            SmoothingSpline::fit(&x, &y, None, f64::NAN, false),
            Err(SplineError::BadSpar { .. })
        ));
        let fit = SmoothingSpline::fit(&x, &y, None, 1.5, false).unwrap();
        assert!(fit.warning().is_none());
        assert!((fit.df() - 2.000_007_997_728_525).abs() < 1e-6);
        assert!((fit.fitted()[0] - 0.797_758_107_741_770_8).abs() < 1e-6);
        // At spar 2 the system is barely factorable (R: df 2.00047); it must still fit.
        let fit = SmoothingSpline::fit(&x, &y, None, 2.0, false).unwrap();
        assert!(fit.warning().is_none() && (fit.df() - 2.0).abs() < 1e-3);
        let fit = SmoothingSpline::fit(&x, &y, None, 3.0, false).unwrap();
        assert!(matches!(
            fit.warning(),
            Some(SplineWarning::SparTooLarge { .. })
        ));
        let mean = 0.001439998;
        assert!(fit.fitted().iter().all(|&f| (f - mean).abs() < 1e-9));
        assert!((fit.predict(7.5, 0) - fit.fitted()[0]).abs() < 1e-15);
        assert_eq!(fit.df(), 1.0);
        assert!(matches!(
            SmoothingSpline::fit(&x, &y, None, -5.0, false),
            Err(SplineError::NotPositiveDefinite { .. })
        ));
    }
}
