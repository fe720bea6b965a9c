//! Cubic B-splines on a knot vector: de Boor's recurrences, arranged as R's `bsplvb`,
//! `bsplvd` and `bvalue` arrange them, so that the arithmetic (and hence the rounding) is R's.
//!
//! Indices are 0-based. A knot vector `t` of length `nk + 4` carries `nk` cubic B-splines
//! `B_0 … B_{nk-1}`; on the knot interval `[t[l], t[l+1])` the four B-splines
//! `B_{l-3} … B_l` are the nonzero ones. Inputs are in the scaled units of the spline
//! (x in [0, 1]).

/// Order of the splines (cubic).
pub(crate) const ORDER: usize = 4;

/// The knot interval `l` (0-based) holding `x` among the first `nk + 1` knots: the largest
/// `l` with `t[l] <= x`, clamped to `3..=nk-1`, so that `x = t[nk]` (the right end) uses the
/// last interval. This is R's `interv` with the end fixes of `stxwx`, `sslvrg` and `bvalue`
/// (the spline is continuous from the right).
pub(crate) fn interval(t: &[f64], nk: usize, x: f64) -> usize {
    let count = t[..=nk].partition_point(|&tk| tk <= x);
    count.saturating_sub(1).clamp(ORDER - 1, nk - 1)
}

/// Values at `x` of the `order` B-splines of that order that are nonzero on `[t[l], t[l+1])`,
/// in `b[..order]`, built up from order 1 by the de Boor–Cox recurrence of R's `bsplvb`.
fn raise(t: &[f64], l: usize, x: f64, order: usize) -> [f64; ORDER] {
    let mut b = [1.0, 0.0, 0.0, 0.0];
    let mut dl = [0.0; ORDER - 1];
    let mut dr = [0.0; ORDER - 1];
    for j in 0..order - 1 {
        dr[j] = t[l + j + 1] - x;
        dl[j] = x - t[l - j];
        let mut saved = 0.0;
        for i in 0..=j {
            let term = b[i] / (dr[i] + dl[j - i]);
            b[i] = saved + dr[i] * term;
            saved = dl[j - i] * term;
        }
        b[j + 1] = saved;
    }
    b
}

/// Values at `x` of the four cubic B-splines `B_{l-3} … B_l` (R's `bsplvd(…, nderiv = 1)`).
pub(crate) fn values(t: &[f64], l: usize, x: f64) -> [f64; ORDER] {
    raise(t, l, x, ORDER)
}

/// Second derivatives at `x` of the four cubic B-splines `B_{l-3} … B_l`, as the third column
/// of R's `bsplvd(…, nderiv = 3)`: the order-2 values combined with the B-coefficients of the
/// second derivatives, obtained by differencing twice.
pub(crate) fn second_derivatives(t: &[f64], l: usize, x: f64) -> [f64; ORDER] {
    let b2 = raise(t, l, x, 2);
    // a[row][col]: B-coefficient `row` of (a derivative of) B-spline `col`.
    let mut a = [[0.0; ORDER]; ORDER];
    for (i, row) in a.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for k in [3, 2] {
        difference(t, l, &mut a, k);
    }
    let mut d2 = [0.0; ORDER];
    for (i, d) in d2.iter_mut().enumerate() {
        let mut sum = 0.0;
        for j in i.max(2)..ORDER {
            sum += a[j][i] * b2[j - 2];
        }
        *d = sum;
    }
    d2
}

/// One differencing pass of `bsplvd`: turns the B-coefficients in `a` of order `k + 1` into
/// those of their derivative (order `k`).
fn difference(t: &[f64], l: usize, a: &mut [[f64; ORDER]; ORDER], k: usize) {
    let fk = k as f64;
    for step in 0..k {
        let (il, i) = (l - step, ORDER - 1 - step);
        let factor = fk / (t[il + k] - t[il]);
        let (above, below) = a.split_at_mut(i);
        for (aij, &prev) in below[0][..=i].iter_mut().zip(&above[i - 1][..=i]) {
            *aij = (*aij - prev) * factor;
        }
    }
}

/// The `deriv`-th derivative at `x` (in `[0, 1]`) of the spline with B-coefficients `coef` on
/// knots `t` (R's `bvalue`: derivative by differencing the coefficients, continuous from the
/// right). Zero for `deriv >= 4`.
pub(crate) fn evaluate(t: &[f64], coef: &[f64], x: f64, deriv: u32) -> f64 {
    evaluate_in(t, coef, interval(t, coef.len(), x), x, deriv)
}

/// [`evaluate`] with the knot interval `i` of `x` already known.
pub(crate) fn evaluate_in(t: &[f64], coef: &[f64], i: usize, x: f64, deriv: u32) -> f64 {
    let deriv = deriv as usize;
    if deriv >= ORDER {
        return 0.0;
    }
    let mut dm = [0.0; ORDER - 1];
    let mut dp = [0.0; ORDER - 1];
    for j in 0..ORDER - 1 {
        dm[j] = x - t[i - j];
        dp[j] = t[i + j + 1] - x;
    }
    let mut aj = [0.0; ORDER];
    aj.copy_from_slice(&coef[i + 1 - ORDER..=i]);
    for j in 1..=deriv {
        let kmj = ORDER - j;
        let fkmj = kmj as f64;
        for jj in 0..kmj {
            let ilo = kmj - 1 - jj;
            aj[jj] = ((aj[jj + 1] - aj[jj]) / (dm[ilo] + dp[jj])) * fkmj;
        }
    }
    for j in deriv + 1..ORDER {
        let kmj = ORDER - j;
        for jj in 0..kmj {
            let ilo = kmj - 1 - jj;
            aj[jj] = (aj[jj + 1] * dm[ilo] + aj[jj] * dp[jj]) / (dm[ilo] + dp[jj]);
        }
    }
    aj[0]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Uniform knots on [0, 1] with 4-fold ends: 5 inner knots, nk = 7.
    fn knots() -> Vec<f64> {
        let mut t = vec![0.0; 3];
        t.extend((0..5).map(|i| i as f64 / 4.0));
        t.extend([1.0; 3]);
        t
    }

    #[test]
    fn values_are_a_partition_of_unity() {
        let t = knots();
        for &x in &[0.0, 0.1, 0.25, 0.6, 0.99, 1.0] {
            let l = interval(&t, 7, x);
            let s: f64 = values(&t, l, x).iter().sum();
            assert!((s - 1.0).abs() < 1e-15, "x = {x}: sum {s}");
        }
    }

    #[test]
    fn interval_is_right_continuous_and_closed_at_the_end() {
        let t = knots();
        assert_eq!(interval(&t, 7, 0.0), 3);
        assert_eq!(interval(&t, 7, 0.25), 4);
        assert_eq!(interval(&t, 7, 0.2499), 3);
        assert_eq!(interval(&t, 7, 1.0), 6);
    }

    #[test]
    fn evaluate_reproduces_a_cubic_and_its_derivatives() {
        // Coefficients of p(x) = x^3 by blossoming: c_j = t_{j+1} t_{j+2} t_{j+3}.
        let t = knots();
        let coef: Vec<f64> = (0..7).map(|j| t[j + 1] * t[j + 2] * t[j + 3]).collect();
        for &x in &[0.0, 0.3, 0.5, 0.77, 1.0] {
            assert!((evaluate(&t, &coef, x, 0) - x * x * x).abs() < 1e-14);
            assert!((evaluate(&t, &coef, x, 1) - 3.0 * x * x).abs() < 1e-13);
            assert!((evaluate(&t, &coef, x, 2) - 6.0 * x).abs() < 1e-12);
            assert!((evaluate(&t, &coef, x, 3) - 6.0).abs() < 1e-11);
            assert_eq!(evaluate(&t, &coef, x, 4), 0.0);
        }
    }

    #[test]
    fn second_derivatives_match_the_cubic_through_the_basis() {
        // Σ c_j B_j'' at x must equal 6x for the coefficients of x^3.
        let t = knots();
        let coef: Vec<f64> = (0..7).map(|j| t[j + 1] * t[j + 2] * t[j + 3]).collect();
        for &x in &[0.0, 0.3, 0.5, 0.9] {
            let l = interval(&t, 7, x);
            let d2 = second_derivatives(&t, l, x);
            let s: f64 = (0..4).map(|i| coef[l - 3 + i] * d2[i]).sum();
            assert!((s - 6.0 * x).abs() < 1e-12, "x = {x}: {s}");
        }
    }
}
