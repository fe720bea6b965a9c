//! Symmetric positive definite matrices of bandwidth 3 (seven diagonals), the system matrix
//! `X'WX + λΣ` of the smoothing spline: Cholesky factor `A = RᵀR` and solve in the order of
//! LINPACK's `dpbfa`/`dpbsl`, and the central band of `A⁻¹` by the Hutchinson–de Hoog
//! recursion (R's `sinerp`), from which the leverages come.

/// Number of superdiagonals.
const BAND: usize = 3;

/// An upper band: `d[j][k]` is the entry in row `j - k`, column `j` (`k = 0` is the diagonal).
#[derive(Debug, Clone)]
pub(crate) struct Band {
    d: Vec<[f64; BAND + 1]>,
}

impl Band {
    /// A band of order `n`, filled by `entry(j, k)` = element (j − k, j); entries that fall
    /// outside the matrix (j < k) are never asked for.
    pub(crate) fn from_fn(n: usize, entry: impl Fn(usize, usize) -> f64) -> Band {
        let d = (0..n)
            .map(|j| std::array::from_fn(|k| if k <= j { entry(j, k) } else { 0.0 }))
            .collect();
        Band { d }
    }

    fn n(&self) -> usize {
        self.d.len()
    }

    /// Element (i, j) of the upper band, `j - 3 <= i <= j`.
    fn at(&self, i: usize, j: usize) -> f64 {
        self.d[j][j - i]
    }

    /// Factors the matrix in place into its Cholesky factor R (upper, `A = RᵀR`), as `dpbfa`
    /// does. On failure returns the 1-based column whose pivot was not positive (LINPACK's
    /// `info`).
    pub(crate) fn factor(mut self) -> Result<Band, usize> {
        for j in 0..self.n() {
            let r0 = j.saturating_sub(BAND);
            let mut s = 0.0;
            for r in r0..j {
                let mut dot = 0.0;
                for i in r0..r {
                    dot += self.at(i, r) * self.at(i, j);
                }
                let t = (self.at(r, j) - dot) / self.at(r, r);
                self.d[j][j - r] = t;
                s += t * t;
            }
            let s = self.d[j][0] - s;
            // LINPACK stops at s <= 0; a NaN pivot stops here too.
            if s.is_nan() || s <= 0.0 {
                return Err(j + 1);
            }
            self.d[j][0] = s.sqrt();
        }
        Ok(self)
    }

    /// Solves `RᵀR x = b` in place, with `self` the factor R (`dpbsl`).
    pub(crate) fn solve(&self, b: &mut [f64]) {
        let n = self.n();
        for k in 0..n {
            let lo = k.saturating_sub(BAND);
            let mut t = 0.0;
            for (i, bi) in (lo..k).zip(&b[lo..k]) {
                t += self.at(i, k) * bi;
            }
            b[k] = (b[k] - t) / self.at(k, k);
        }
        for k in (0..n).rev() {
            b[k] /= self.at(k, k);
            let t = -b[k];
            let lo = k.saturating_sub(BAND);
            for (i, bi) in (lo..k).zip(&mut b[lo..k]) {
                *bi += t * self.at(i, k);
            }
        }
    }

    /// The central band of `A⁻¹` from the factor R (R's `sinerp`, pass 1): `out[j][k]` is
    /// element (j, j + k) of `A⁻¹`, k = 0..=3 (zero past the matrix).
    pub(crate) fn inverse_band(&self) -> Vec<[f64; BAND + 1]> {
        let n = self.n();
        let mut out = vec![[0.0; BAND + 1]; n];
        // w3, w2, w1: the inverse's entries already known below-right of column j.
        let (mut w3, mut w2, mut w1) = ([0.0; 3], [0.0; 2], 0.0);
        for j in (0..n).rev() {
            let c0 = 1.0 / self.at(j, j);
            let c = |k: usize| {
                if j + k < n {
                    self.at(j, j + k) * c0
                } else {
                    0.0
                }
            };
            let (c1, c2, c3) = (c(3), c(2), c(1));
            let p3 = -(c1 * w3[0] + c2 * w3[1] + c3 * w3[2]);
            let p2 = -(c1 * w3[1] + c2 * w2[0] + c3 * w2[1]);
            let p1 = -(c1 * w3[2] + c2 * w2[1] + c3 * w1);
            let p0 = c0 * c0
                + c1 * c1 * w3[0]
                + 2.0 * c1 * c2 * w3[1]
                + 2.0 * c1 * c3 * w3[2]
                + c2 * c2 * w2[0]
                + 2.0 * c2 * c3 * w2[1]
                + c3 * c3 * w1;
            out[j] = [p0, p1, p2, p3];
            w3 = [w2[0], w2[1], p2];
            w2 = [w1, p1];
            w1 = p0;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A diagonally dominant symmetric band matrix of order n, as a dense matrix too.
    fn sample(n: usize) -> (Band, Vec<Vec<f64>>) {
        let entry = |j: usize, k: usize| {
            if k == 0 {
                10.0 + j as f64
            } else {
                1.0 / (1.0 + k as f64 + 0.1 * j as f64)
            }
        };
        let mut dense = vec![vec![0.0; n]; n];
        for j in 0..n {
            for k in 0..=BAND.min(j) {
                dense[j - k][j] = entry(j, k);
                dense[j][j - k] = entry(j, k);
            }
        }
        (Band::from_fn(n, entry), dense)
    }

    #[test]
    fn solve_inverts_the_matrix() {
        let (a, dense) = sample(9);
        let x: Vec<f64> = (0..9).map(|i| (i as f64).sin()).collect();
        let mut b: Vec<f64> = dense
            .iter()
            .map(|row| row.iter().zip(&x).map(|(a, x)| a * x).sum())
            .collect();
        a.factor().unwrap().solve(&mut b);
        for (bi, xi) in b.iter().zip(&x) {
            assert!((bi - xi).abs() < 1e-14);
        }
    }

    #[test]
    fn inverse_band_matches_solves_with_unit_vectors() {
        let (a, _) = sample(8);
        let r = a.factor().unwrap();
        let inv = r.inverse_band();
        for j in 0..8 {
            let mut e = vec![0.0; 8];
            e[j] = 1.0;
            r.solve(&mut e);
            for k in 0..=BAND {
                let want = if j + k < 8 { e[j + k] } else { 0.0 };
                assert!((inv[j][k] - want).abs() < 1e-15, "({j}, {k})");
            }
        }
    }

    #[test]
    fn factor_reports_the_failing_column() {
        let a = Band::from_fn(5, |j, k| {
            if k == 0 {
                if j == 2 { -1.0 } else { 2.0 }
            } else {
                0.0
            }
        });
        assert_eq!(a.factor().unwrap_err(), 3);
    }
}
