//! ESPM on steady flow down an inclined plane (paper Appendix B), the method's check against
//! an exact answer: P = ρ g cos θ (h − z) and τ = ρ g sin θ (h − z) (B 1).
//!
//! Inputs: a binned field in the frame of the base (x along the slope, y = z normal to it,
//! gravity g (sin θ, −cos θ)), periodic in x with period l. Each row is pooled over x into a
//! profile u(z), v(z), solid fraction φ(z) (the row's grain area over l h, so that the two
//! half-covered edge columns of a periodic box count once); u and v are smoothed by R's `smooth.spline` along z and
//! differentiated, giving D = [[0, u'/2], [u'/2, v']] and a = (u' v, v' v). The flow's top h is
//! where φ first reaches half the bulk φ_b scanning down (as docs/METHOD.md §4.7 finds a free
//! surface); ρ = grain density × φ_b. The momentum balance normal to the base, with
//! σ = −p1 + k p D̂ (5.1) and ∂/∂x = 0, is the column analogue of (5.6):
//!   (1 − k D̂yy) p' − k (D̂yy)' p = −ρ (a_y + g cos θ),  p(h) = 0,
//! integrated down from h with the per-cell exact scheme of docs/METHOD.md §4.8. Then P = −σ_yy =
//! p (1 − k D̂yy) and τ = σ_xy = k p D̂xy.
//!
//! The rheology's friction coefficient in simple shear is τ/P = k/√2, with k from the
//! material's φ (5.3), a property of the grains, not of the slope: `Incline::phi_deg` is set
//! independently of θ (the scene's `espm.phi_deg`, by default `calibrate`'s measured value for
//! the incline's grains). In a steady uniform flow the momentum balance along the slope forces
//! the DEM's τ/P = tan θ, so ESPM's τ(z) agrees with the DEM's only where k/√2 ≈ tan θ; its
//! P(z) tests the kinematics (D̂yy ≈ 0) and the pressure equation. `layers` bins the DEM's
//! own stresses per layer (Love–Weber), `compare` sets ESPM against them, `check` runs the
//! whole check at several θ and `output` writes it.

pub mod check;
pub mod compare;
pub mod layers;
pub mod output;

use crate::grid::BinnedField;
use crate::kinetics::pressure::exact_cell_step;
use crate::kinetics::rheology::k_of_phi;
use crate::smooth::SmoothingSpline;
use crate::util::stats::median;
use serde::Serialize;

/// A row-pooled profile of a binned field: one entry per grid row that holds grains.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    pub z: Vec<f64>,
    pub u: Vec<f64>,
    pub v: Vec<f64>,
    pub solid_fraction: Vec<f64>,
    pub count: Vec<u64>,
}

/// Pools every row of the first window over x: sample-weighted velocities, and the solid
/// fraction Σ_columns φ h / `length` (the row's grain area over its area l h; the grid's
/// columns may overhang the period, e.g. the half cells at x = 0 and x = l).
pub fn profile(field: &BinnedField, length: f64) -> Profile {
    let g = &field.grid;
    let w = &field.windows[0];
    let mut p = Profile {
        z: vec![],
        u: vec![],
        v: vec![],
        solid_fraction: vec![],
        count: vec![],
    };
    for iy in 0..g.ny {
        let (mut n, mut su, mut sv, mut sf) = (0u64, 0.0, 0.0, 0.0);
        for ix in 0..g.nx {
            let k = g.index(ix, iy);
            sf += w.solid_fraction[k];
            if w.count[k] > 0 {
                n += w.count[k];
                su += w.vx[k] * w.count[k] as f64;
                sv += w.vy[k] * w.count[k] as f64;
            }
        }
        if n > 0 {
            p.z.push(g.y(iy));
            p.u.push(su / n as f64);
            p.v.push(sv / n as f64);
            p.solid_fraction.push(sf * g.h / length);
            p.count.push(n);
        }
    }
    p
}

/// The inclined-plane check's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Incline {
    pub theta_deg: f64,
    /// The rheology's φ (5.3), independent of θ.
    pub phi_deg: f64,
    pub gravity: f64,
    pub grain_density: f64,
    /// R's spar for the profiles (`None`: no smoothing).
    pub spar: Option<f64>,
}

/// ESPM's stresses on the profile beside the analytic ones.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stresses {
    pub z: Vec<f64>,
    pub p: Vec<f64>,
    /// ESPM normal stress P = −σ_yy and shear stress τ = σ_xy.
    pub normal: Vec<f64>,
    pub shear: Vec<f64>,
    /// (B 1) with ρ = grain density × φ_b and the measured h.
    pub normal_exact: Vec<f64>,
    pub shear_exact: Vec<f64>,
    pub dxy_hat: Vec<f64>,
    pub dyy_hat: Vec<f64>,
    /// The profile's u (unsmoothed) and solid fraction.
    pub u: Vec<f64>,
    pub solid_fraction: Vec<f64>,
    /// Flow thickness h, bulk solid fraction φ_b, bulk density ρ, and the rheology's k and φ.
    pub h: f64,
    pub phi_b: f64,
    pub rho: f64,
    pub k: f64,
    pub phi_deg: f64,
}

/// An inclined-plane profile the check cannot use.
#[derive(Debug, thiserror::Error)]
pub enum InclineError {
    #[error("the profile has {0} rows with grains; the check needs at least 8")]
    TooFewRows(usize),
    #[error("the flow is not sheared: u' = 0 at z = {0}")]
    NoShear(f64),
    #[error("smoothing the profile: {0}")]
    Spline(#[from] crate::smooth::SplineError),
}

/// Height where the solid fraction, scanned from the top down, first reaches `level`
/// (linear between rows).
fn surface_height(p: &Profile, level: f64) -> f64 {
    for k in (0..p.z.len()).rev() {
        if p.solid_fraction[k] >= level {
            if k + 1 == p.z.len() {
                return p.z[k];
            }
            let (a, b) = (p.solid_fraction[k + 1], p.solid_fraction[k]);
            return p.z[k + 1] + (p.z[k] - p.z[k + 1]) * (level - a) / (b - a);
        }
    }
    p.z[0]
}

/// The bulk solid fraction and the flow's top: φ_b the mean over the middle 60% of the depth,
/// found after a first top from the median occupied solid fraction; returns (φ_b, h).
pub fn bulk(p: &Profile) -> (f64, f64) {
    let first = surface_height(p, 0.5 * median(p.solid_fraction.clone()).unwrap_or(0.0));
    let mid: Vec<f64> =
        p.z.iter()
            .zip(&p.solid_fraction)
            .filter(|(z, _)| **z >= 0.2 * first && **z <= 0.8 * first)
            .map(|(_, s)| *s)
            .collect();
    let phi_b = if mid.is_empty() {
        median(p.solid_fraction.clone()).unwrap_or(0.0)
    } else {
        mid.iter().sum::<f64>() / mid.len() as f64
    };
    (phi_b, surface_height(p, 0.5 * phi_b))
}

/// Values and first derivatives of a smoothed profile column at its own z, each row weighted
/// by its sample count (its mean's variance goes as 1/count: the dilute rows at the free
/// surface hold few samples and must not bend the fit below it).
fn smooth(
    z: &[f64],
    f: &[f64],
    count: &[u64],
    spar: Option<f64>,
) -> Result<(Vec<f64>, Vec<f64>), InclineError> {
    match spar {
        Some(s) => {
            let w: Vec<f64> = count.iter().map(|&c| c as f64).collect();
            let fit = SmoothingSpline::fit(z, f, Some(&w), s, false)?;
            Ok((
                z.iter().map(|x| fit.predict(*x, 0)).collect(),
                z.iter().map(|x| fit.predict(*x, 1)).collect(),
            ))
        }
        None => {
            let d = (0..z.len())
                .map(|k| {
                    let (a, b) = (k.saturating_sub(1), (k + 1).min(z.len() - 1));
                    (f[b] - f[a]) / (z[b] - z[a])
                })
                .collect();
            Ok((f.to_vec(), d))
        }
    }
}

/// ESPM's normal and shear stress on the profile (see the module documentation).
pub fn stresses(p: &Profile, inc: &Incline) -> Result<Stresses, InclineError> {
    if p.z.len() < 8 {
        return Err(InclineError::TooFewRows(p.z.len()));
    }
    let theta = inc.theta_deg.to_radians();
    let k = k_of_phi(inc.phi_deg);
    let (phi_b, h) = bulk(p);
    let rho = inc.grain_density * phi_b;
    let (_, du) = smooth(&p.z, &p.u, &p.count, inc.spar)?;
    let (v, dv) = smooth(&p.z, &p.v, &p.count, inc.spar)?;
    let n = p.z.len();
    let (mut dxy, mut dyy) = (vec![0.0; n], vec![0.0; n]);
    for i in 0..n {
        let norm = (0.5 * du[i] * du[i] + dv[i] * dv[i]).sqrt();
        if norm == 0.0 {
            return Err(InclineError::NoShear(p.z[i]));
        }
        dxy[i] = 0.5 * du[i] / norm;
        dyy[i] = dv[i] / norm;
    }
    let pr = integrate_down(p, &dyy, &v, &dv, rho, k, inc.gravity * theta.cos(), h);
    let normal: Vec<f64> = (0..n).map(|i| pr[i] * (1.0 - k * dyy[i])).collect();
    let shear: Vec<f64> = (0..n).map(|i| k * pr[i] * dxy[i]).collect();
    let depth = |z: f64| (h - z).max(0.0);
    Ok(Stresses {
        normal_exact: p
            .z
            .iter()
            .map(|z| rho * inc.gravity * theta.cos() * depth(*z))
            .collect(),
        shear_exact: p
            .z
            .iter()
            .map(|z| rho * inc.gravity * theta.sin() * depth(*z))
            .collect(),
        z: p.z.clone(),
        p: pr,
        normal,
        shear,
        dxy_hat: dxy,
        dyy_hat: dyy,
        u: p.u.clone(),
        solid_fraction: p.solid_fraction.clone(),
        h,
        phi_b,
        rho,
        k,
        phi_deg: inc.phi_deg,
    })
}

/// How ESPM's stresses agree with (B 1) over the middle 80% of the depth (0.1 h ≤ z ≤ 0.9 h).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Agreement {
    pub z_lo: f64,
    pub z_hi: f64,
    /// Rows compared.
    pub rows: usize,
    /// Largest |P/P_exact − 1| and |τ/τ_exact − 1|.
    pub normal_error: f64,
    pub shear_error: f64,
    /// Mean of τ/P over the rows, its largest deviation |τ/P / tan θ − 1|, and tan θ.
    pub ratio_mean: f64,
    pub ratio_error: f64,
    pub tan_theta: f64,
}

/// The agreement of `s` with (B 1) for an incline of `theta_deg`.
pub fn agreement(s: &Stresses, theta_deg: f64) -> Agreement {
    let (z_lo, z_hi) = (0.1 * s.h, 0.9 * s.h);
    let tan = theta_deg.to_radians().tan();
    let rows: Vec<usize> = (0..s.z.len())
        .filter(|&i| s.z[i] >= z_lo && s.z[i] <= z_hi)
        .collect();
    let worst = |f: &dyn Fn(usize) -> f64| rows.iter().map(|&i| f(i).abs()).fold(0.0, f64::max);
    let ratio = |i: usize| s.shear[i] / s.normal[i];
    Agreement {
        z_lo,
        z_hi,
        rows: rows.len(),
        normal_error: worst(&|i| s.normal[i] / s.normal_exact[i] - 1.0),
        shear_error: worst(&|i| s.shear[i] / s.shear_exact[i] - 1.0),
        ratio_mean: rows.iter().map(|&i| ratio(i)).sum::<f64>() / rows.len().max(1) as f64,
        ratio_error: worst(&|i| ratio(i) / tan - 1.0),
        tan_theta: tan,
    }
}

impl std::fmt::Display for Agreement {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "over the middle 80% of the depth ({:.2} ≤ z ≤ {:.2}, {} rows):",
            self.z_lo, self.z_hi, self.rows
        )?;
        writeln!(
            f,
            "  P within {:.2}% of ρ g cos θ (h − z), τ within {:.2}% of ρ g sin θ (h − z)",
            100.0 * self.normal_error,
            100.0 * self.shear_error
        )?;
        write!(
            f,
            "  τ/P = {:.4} on average (tan θ = {:.4}), every row within {:.2}% of tan θ",
            self.ratio_mean,
            self.tan_theta,
            100.0 * self.ratio_error
        )
    }
}

/// p from p(h) = 0 down the column: p' = b p + c with b = k (D̂yy)'/(1 − k D̂yy) and
/// c = −ρ (a_y + g cos θ)/(1 − k D̂yy), piecewise constant per cell, stepped exactly.
#[allow(clippy::too_many_arguments)]
fn integrate_down(
    p: &Profile,
    dyy: &[f64],
    v: &[f64],
    dv: &[f64],
    rho: f64,
    k: f64,
    g_normal: f64,
    h: f64,
) -> Vec<f64> {
    let n = p.z.len();
    let ddyy: Vec<f64> = (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            (dyy[b] - dyy[a]) / (p.z[b] - p.z[a])
        })
        .collect();
    let coef = |i: usize| {
        let a = 1.0 - k * dyy[i];
        (k * ddyy[i] / a, -rho * (v[i] * dv[i] + g_normal) / a)
    };
    let mut pr = vec![0.0; n];
    let top = p.z.iter().rposition(|z| *z <= h).unwrap_or(0);
    // From h down to the highest row below it, then row to row.
    let mut prev = (h, 0.0, coef(top));
    for i in (0..=top).rev() {
        let (b1, c1) = coef(i);
        let (b, c) = (0.5 * (prev.2.0 + b1), 0.5 * (prev.2.1 + c1));
        let dz = prev.0 - p.z[i];
        // p' = b p + c is p' + (−b) p = c, stepped by dz towards smaller z: the kinetics'
        // per-cell exact step (5.6).
        pr[i] = exact_cell_step(prev.1, -b, c, dz);
        prev = (p.z[i], pr[i], (b1, c1));
    }
    pr
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Bagnold profile u ∝ h^{3/2} − (h − z)^{3/2}, uniform φ = 0.76 up to h = 30 with a
    /// linear fall to zero over one row.
    fn bagnold(h: f64, dz: f64) -> Profile {
        let rows = (h / dz) as usize + 3;
        let z: Vec<f64> = (0..rows).map(|j| j as f64 * dz).collect();
        let u = z
            .iter()
            .map(|z| 0.1 * (h.powf(1.5) - (h - z.min(h)).powf(1.5)))
            .collect();
        let sf = z
            .iter()
            .map(|z| {
                if *z < h - 0.5 * dz {
                    0.76
                } else if *z < h + 0.5 * dz {
                    0.38
                } else {
                    0.0
                }
            })
            .collect();
        Profile {
            u,
            v: vec![0.0; rows],
            solid_fraction: sf,
            count: vec![10; rows],
            z,
        }
    }

    /// P is lithostatic whatever φ; τ/P is the rheology's k/√2, so τ meets (B 1) only at the
    /// φ whose k/√2 is tan θ (18.26° at 22°) and misses it by k/√2 / tan θ − 1 elsewhere.
    #[test]
    fn a_bagnold_profile_gives_lithostatic_p_and_the_rheology_s_ratio() {
        for (phi, tau_off) in [(18.2612, 0.0), (25.0, 0.4059)] {
            let inc = Incline {
                theta_deg: 22.0,
                phi_deg: phi,
                gravity: 1.0,
                grain_density: 1.0,
                spar: Some(0.3),
            };
            let s = stresses(&bagnold(30.0, 0.5), &inc).unwrap();
            assert!(
                (s.phi_b - 0.76).abs() < 1e-12 && (s.h - 30.0).abs() < 1e-9,
                "{} {}",
                s.phi_b,
                s.h
            );
            for i in (0..s.z.len()).filter(|&i| s.z[i] > 3.0 && s.z[i] < 27.0) {
                let (p, t) = (s.normal[i], s.shear[i]);
                assert!((p / s.normal_exact[i] - 1.0).abs() < 1e-3, "z {}", s.z[i]);
                assert!((t / p - s.k / std::f64::consts::SQRT_2).abs() < 1e-3 * t / p);
                let off = t / s.shear_exact[i] - 1.0;
                assert!((off - tau_off).abs() < 2e-3, "z {}: {off}", s.z[i]);
            }
            assert_eq!(s.phi_deg, phi);
        }
    }

    #[test]
    fn an_unsheared_profile_is_refused() {
        let mut p = bagnold(10.0, 0.5);
        p.u = vec![1.0; p.z.len()];
        let inc = Incline {
            theta_deg: 22.0,
            phi_deg: 25.0,
            gravity: 1.0,
            grain_density: 1.0,
            spar: None,
        };
        assert!(matches!(stresses(&p, &inc), Err(InclineError::NoShear(_))));
    }
}
