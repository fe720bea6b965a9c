//! The Mohr–Coulomb envelope of several Mohr circles, and the summaries of a shear history.
//!
//! Mohr–Coulomb in 2D: a circle of centre s (the mean pressure) and radius t touches the line
//! τ = c + σ tan φ when t = s sin φ + c cos φ. A least-squares line t = a + b s through the
//! circles of the runs gives sin φ = b and the cohesion c = a / cos φ (about 0 for dry grains:
//! a check of the test).

use super::shear::{ShearRun, ShearSample};
use super::stress::Stress2;
use crate::util::stats::{LineFit, fit_line};
use serde::{Deserialize, Serialize};

/// A Mohr–Coulomb envelope.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// φ in degrees, and its standard error (from the fit's residuals; 0 with two circles).
    pub phi_deg: f64,
    pub phi_stderr_deg: f64,
    /// The cohesion c (stress units) and its standard error.
    pub cohesion: f64,
    pub cohesion_stderr: f64,
    pub circles: usize,
}

/// The envelope of circles `(s, t)`; `None` with fewer than two or a slope outside (0, 1).
pub fn envelope(circles: &[(f64, f64)]) -> Option<Envelope> {
    let LineFit { a, b, se_a, se_b } = fit_line(circles)?;
    if !(b > 0.0 && b < 1.0) {
        return None;
    }
    let cos = (1.0 - b * b).sqrt();
    Some(Envelope {
        phi_deg: b.asin().to_degrees(),
        // dφ = db / cos φ.
        phi_stderr_deg: (se_b / cos).to_degrees(),
        cohesion: a / cos,
        cohesion_stderr: se_a / cos,
        circles: circles.len(),
    })
}

/// One state of a shear test: the stress, its Mohr circle and ratios.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Strain at the state (critical state: the middle of the averaged range).
    pub strain: f64,
    /// s = −(σxx + σyy)/2 and t, the radius of the symmetric part's circle.
    pub s: f64,
    pub t: f64,
    /// φ_mob = asin(t/s) in degrees, and its standard error (block means; 0 at the peak).
    pub phi_deg: f64,
    pub phi_stderr_deg: f64,
    /// τ/σ_n = σxy / (−σyy) on the shear plane, and σyx / (−σyy) on the vertical plane.
    pub shear_ratio: f64,
    pub vertical_ratio: f64,
    /// The wall's τ/σ_n (−F_x / F_y), a check of the contact stress.
    pub wall_ratio: f64,
    pub solid_fraction: f64,
    /// I = γ̇ d̄ / √(−σyy/ρ) from the mean shear rate and the mean stress.
    pub inertial: f64,
}

fn state(run: &ShearRun, rows: &[ShearSample], strain: f64) -> State {
    let n = rows.len().max(1) as f64;
    let mean = |f: &dyn Fn(&ShearSample) -> f64| rows.iter().map(f).sum::<f64>() / n;
    let stresses: Vec<Stress2> = rows.iter().map(ShearSample::stress).collect();
    let m = Stress2::mean(&stresses);
    State {
        strain,
        s: m.pressure(),
        t: m.radius(),
        phi_deg: m.sin_phi().asin().to_degrees(),
        phi_stderr_deg: 0.0,
        shear_ratio: m.shear_ratio(),
        vertical_ratio: m.yx / -m.yy,
        wall_ratio: mean(&|r| r.wall_xy) / -mean(&|r| r.wall_yy),
        solid_fraction: mean(&|r| r.solid_fraction),
        inertial: mean(&|r| r.shear_rate) * run.mean_diameter / (-m.yy / run.density).sqrt(),
    }
}

/// Blocks the critical state's rows are split into for its standard error.
pub const BLOCKS: usize = 5;

/// The critical state: the mean over the rows from `steady_from` on, with the standard error
/// of φ from [`BLOCKS`] block means.
pub fn critical(run: &ShearRun, steady_from: f64) -> Option<State> {
    let rows: Vec<ShearSample> = run
        .history
        .iter()
        .filter(|r| r.strain >= steady_from)
        .copied()
        .collect();
    if rows.len() < BLOCKS {
        return None;
    }
    let mid = 0.5 * (rows[0].strain + rows[rows.len() - 1].strain);
    let mut st = state(run, &rows, mid);
    let per = rows.len() / BLOCKS;
    let phis: Vec<f64> = rows
        .chunks(per)
        .take(BLOCKS)
        .map(|b| state(run, b, 0.0).phi_deg)
        .collect();
    let (_, sd) = crate::util::stats::mean_sd(&phis);
    st.phi_stderr_deg = sd / (BLOCKS as f64).sqrt();
    Some(st)
}

/// The peak: the largest φ_mob of a running mean over three rows before `steady_from`.
pub fn peak(run: &ShearRun, steady_from: f64) -> Option<State> {
    let rows: Vec<&ShearSample> = run
        .history
        .iter()
        .take_while(|r| r.strain < steady_from)
        .collect();
    rows.windows(3)
        .map(|w| {
            let w: Vec<ShearSample> = w.iter().map(|r| **r).collect();
            state(run, &w, w[1].strain)
        })
        .max_by(|a, b| a.phi_deg.total_cmp(&b.phi_deg))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_envelope_of_circles_on_a_line_is_that_line() {
        let (phi, c) = (25f64.to_radians(), 0.3);
        let circles: Vec<(f64, f64)> = [2.0, 5.0, 11.0]
            .iter()
            .map(|&s| (s, s * phi.sin() + c * phi.cos()))
            .collect();
        let e = envelope(&circles).unwrap();
        assert!((e.phi_deg - 25.0).abs() < 1e-10 && (e.cohesion - c).abs() < 1e-10);
        assert!(e.phi_stderr_deg < 1e-8);
        assert!(envelope(&circles[..1]).is_none());
    }
}
