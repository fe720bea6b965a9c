//! Summary statistics shared by the pipeline, the studies and the checks: the mean with the
//! sample variance or standard deviation (n − 1 in the denominator; 0 for one value), the
//! median (the mean of the middle two for an even count), and the least-squares line.

/// The mean and the sample variance of `v` (variance 0 for one value; NaN for none).
pub fn mean_var(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (m, var)
}

/// The mean and the sample standard deviation of `v` (0 for one value; NaN for none).
pub fn mean_sd(v: &[f64]) -> (f64, f64) {
    let (m, var) = mean_var(v);
    (m, var.sqrt())
}

/// Pools independent parts, each a mean over `count` samples with its standard error: the
/// count-weighted mean Σ n_i x_i / N (`mean`) and its standard error (Σ (n_i s_i)²)^½ / N
/// (`stderr`), for the values `x` and standard errors `s` that the caller picks out.
pub struct Pooled<'a, T> {
    parts: &'a [T],
    count: fn(&T) -> usize,
    total: f64,
}

impl<'a, T> Pooled<'a, T> {
    /// `None` when the parts hold no sample.
    pub fn new(parts: &'a [T], count: fn(&T) -> usize) -> Option<Self> {
        let total: usize = parts.iter().map(count).sum();
        (total > 0).then_some(Pooled {
            parts,
            count,
            total: total as f64,
        })
    }

    pub fn mean(&self, x: fn(&T) -> f64) -> f64 {
        let n = self.count;
        self.parts.iter().map(|p| x(p) * n(p) as f64).sum::<f64>() / self.total
    }

    pub fn stderr(&self, s: fn(&T) -> f64) -> f64 {
        let n = self.count;
        let sq: f64 = self
            .parts
            .iter()
            .map(|p| (s(p) * n(p) as f64).powi(2))
            .sum();
        sq.sqrt() / self.total
    }
}

/// The median of a list (the mean of the middle two for an even count; `None` when empty).
pub fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// A least-squares line y = a + b x with the standard errors of a and b from its residuals
/// (n − 2 degrees of freedom; 0 for two points).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFit {
    pub a: f64,
    pub b: f64,
    pub se_a: f64,
    pub se_b: f64,
}

/// The ordinary least-squares line through `points` (x, y); `None` under two points. The slope
/// is NaN when every x is the same.
pub fn fit_line(points: &[(f64, f64)]) -> Option<LineFit> {
    let n = points.len();
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    let mx = points.iter().map(|p| p.0).sum::<f64>() / nf;
    let my = points.iter().map(|p| p.1).sum::<f64>() / nf;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let b = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / sxx;
    let a = my - b * mx;
    let rss: f64 = points.iter().map(|p| (p.1 - a - b * p.0).powi(2)).sum();
    let var = if n > 2 { rss / (nf - 2.0) } else { 0.0 };
    Some(LineFit {
        a,
        b,
        se_a: (var * (1.0 / nf + mx * mx / sxx)).sqrt(),
        se_b: (var / sxx).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_fit_recovers_a_line_and_its_standard_errors() {
        let exact: Vec<(f64, f64)> = (0..5).map(|k| (k as f64, 2.0 - 0.5 * k as f64)).collect();
        let f = fit_line(&exact).unwrap();
        assert!(
            (f.a - 2.0).abs() < 1e-15 && (f.b + 0.5).abs() < 1e-15,
            "{f:?}"
        );
        assert!(f.se_a < 1e-15 && f.se_b < 1e-15);
        // y = 0, 1, 0, 1 at x = 0..3: b = 0.2, a = 0.2, RSS = 0.8 over 2 degrees of freedom.
        let f = fit_line(&[(0.0, 0.0), (1.0, 1.0), (2.0, 0.0), (3.0, 1.0)]).unwrap();
        assert!((f.b - 0.2).abs() < 1e-15 && (f.a - 0.2).abs() < 1e-15);
        assert!((f.se_b - (0.4f64 / 5.0).sqrt()).abs() < 1e-15);
        assert!((f.se_a - (0.4f64 * (0.25 + 2.25 / 5.0)).sqrt()).abs() < 1e-15);
        assert!(fit_line(&[(1.0, 1.0)]).is_none());
        assert!(fit_line(&[(1.0, 1.0), (1.0, 2.0)]).unwrap().b.is_nan());
    }

    #[test]
    fn median_of_even_and_odd_lists() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(vec![]), None);
    }

    #[test]
    fn sample_standard_deviation_and_one_value() {
        let (m, sd) = mean_sd(&[-2.0, -4.0]);
        assert!((m + 3.0).abs() < 1e-15 && (sd - 2f64.sqrt()).abs() < 1e-15);
        assert_eq!(mean_sd(&[5.0]), (5.0, 0.0));
        assert_eq!(mean_var(&[1.0, 2.0, 3.0]), (2.0, 1.0));
    }
}
