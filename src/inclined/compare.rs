//! ESPM's P(z) and τ(z) against the DEM's own layered stresses ([`DemLayers`]), row by row,
//! and the DEM's stresses against its own weight (the momentum balance of a steady uniform
//! flow: P = W cos θ, τ = W sin θ with W(z) = g ∫_z ρ dz′).
//!
//! The bulk compared is 0.1 h ≤ z ≤ 0.9 h, h ESPM's flow top: the rows near the base feel its
//! discs, those near the surface are dilute. Over it the relative errors e(z) = ESPM/DEM − 1
//! are summarised by their rms and largest magnitude; the check agrees when the rms of both
//! P and τ is within [`TOLERANCE`].

use super::Stresses;
use super::layers::DemLayers;
use serde::Serialize;

/// Largest rms relative error of P and of τ over the bulk for ESPM to agree with the DEM.
pub const TOLERANCE: f64 = 0.10;

/// ESPM and the DEM on the rows both hold, with the relative error profiles.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    pub theta_deg: f64,
    /// ESPM's φ (eq. 5.3) and the τ/P it implies in simple shear, k/√2.
    pub phi_deg: f64,
    pub espm_ratio: f64,
    pub z: Vec<f64>,
    pub espm_normal: Vec<f64>,
    pub espm_shear: Vec<f64>,
    pub dem_normal: Vec<f64>,
    pub dem_shear: Vec<f64>,
    /// ESPM/DEM − 1 per row (NaN where the DEM's stress is 0).
    pub normal_error: Vec<f64>,
    pub shear_error: Vec<f64>,
    pub bulk: Bulk,
}

/// Summaries over the bulk rows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bulk {
    pub z_lo: f64,
    pub z_hi: f64,
    pub rows: usize,
    /// rms and largest |ESPM/DEM − 1| of P and τ.
    pub normal_rms: f64,
    pub normal_max: f64,
    pub shear_rms: f64,
    pub shear_max: f64,
    /// The DEM's mean τ/P and tan θ.
    pub dem_ratio: f64,
    pub tan_theta: f64,
    /// rms of DEM P/(W cos θ) − 1 and τ/(W sin θ) − 1: the DEM's own momentum balance.
    pub balance_normal: f64,
    pub balance_shear: f64,
    /// Largest |P₂ − P₁| / P and |τ₂ − τ₁| / τ between the period's halves.
    pub halves_normal: f64,
    pub halves_shear: f64,
    /// Largest kinetic share of the DEM's P and of its τ.
    pub kinetic_normal: f64,
    pub kinetic_shear: f64,
}

impl Comparison {
    /// Whether ESPM's P and τ are both within [`TOLERANCE`] (rms) of the DEM's.
    pub fn agrees(&self) -> bool {
        self.bulk.normal_rms <= TOLERANCE && self.bulk.shear_rms <= TOLERANCE
    }
}

/// An ESPM profile and a DEM layering that cannot be compared.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error("the DEM's layers are {dem} thick and ESPM's rows {espm} apart; they must match")]
    Spacing { dem: f64, espm: f64 },
    #[error("no row of the bulk ({0:.2} ≤ z ≤ {1:.2}) holds both ESPM and the DEM")]
    NoBulk(f64, f64),
}

/// Compares `espm` with `dem` on an incline of `theta_deg` (see the module documentation).
pub fn compare(
    espm: &Stresses,
    dem: &DemLayers,
    theta_deg: f64,
) -> Result<Comparison, CompareError> {
    let dz = dem.dz;
    if espm.z.len() > 1 && ((espm.z[1] - espm.z[0]) - dz).abs() > 1e-9 * dz {
        return Err(CompareError::Spacing {
            dem: dz,
            espm: espm.z[1] - espm.z[0],
        });
    }
    let theta = theta_deg.to_radians();
    let mut c = Comparison {
        theta_deg,
        phi_deg: espm.phi_deg,
        espm_ratio: espm.k / std::f64::consts::SQRT_2,
        z: vec![],
        espm_normal: vec![],
        espm_shear: vec![],
        dem_normal: vec![],
        dem_shear: vec![],
        normal_error: vec![],
        shear_error: vec![],
        bulk: Bulk {
            z_lo: 0.1 * espm.h,
            z_hi: 0.9 * espm.h,
            rows: 0,
            normal_rms: 0.0,
            normal_max: 0.0,
            shear_rms: 0.0,
            shear_max: 0.0,
            dem_ratio: 0.0,
            tan_theta: theta.tan(),
            balance_normal: 0.0,
            balance_shear: 0.0,
            halves_normal: 0.0,
            halves_shear: 0.0,
            kinetic_normal: 0.0,
            kinetic_shear: 0.0,
        },
    };
    let rel = |a: f64, b: f64| if b == 0.0 { f64::NAN } else { a / b - 1.0 };
    let mut bulk_rows = Vec::new();
    for (i, &z) in espm.z.iter().enumerate() {
        let j = (z / dz).round();
        if j < 0.0 || j as usize >= dem.z.len() {
            continue;
        }
        let j = j as usize;
        let (pn, pt) = (dem.normal[j], dem.shear[j]);
        c.z.push(z);
        c.espm_normal.push(espm.normal[i]);
        c.espm_shear.push(espm.shear[i]);
        c.dem_normal.push(pn);
        c.dem_shear.push(pt);
        c.normal_error.push(rel(espm.normal[i], pn));
        c.shear_error.push(rel(espm.shear[i], pt));
        if z >= c.bulk.z_lo && z <= c.bulk.z_hi {
            bulk_rows.push((c.z.len() - 1, j));
        }
    }
    if bulk_rows.is_empty() {
        return Err(CompareError::NoBulk(c.bulk.z_lo, c.bulk.z_hi));
    }
    let stats = |f: &dyn Fn(usize, usize) -> f64| -> (f64, f64) {
        let v: Vec<f64> = bulk_rows.iter().map(|&(r, j)| f(r, j)).collect();
        let rms = (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt();
        (rms, v.iter().fold(0.0, |m, e| m.max(e.abs())))
    };
    let (normal_rms, normal_max) = stats(&|r, _| c.normal_error[r]);
    let (shear_rms, shear_max) = stats(&|r, _| c.shear_error[r]);
    let halves = |h: &[Vec<f64>; 2], all: &[f64]| stats(&|_, j| (h[1][j] - h[0][j]) / all[j]).1;
    let bulk = Bulk {
        rows: bulk_rows.len(),
        normal_rms,
        normal_max,
        shear_rms,
        shear_max,
        dem_ratio: bulk_rows
            .iter()
            .map(|&(_, j)| dem.shear[j] / dem.normal[j])
            .sum::<f64>()
            / bulk_rows.len() as f64,
        balance_normal: stats(&|_, j| rel(dem.normal[j], dem.weight[j] * theta.cos())).0,
        balance_shear: stats(&|_, j| rel(dem.shear[j], dem.weight[j] * theta.sin())).0,
        halves_normal: halves(&dem.normal_halves, &dem.normal),
        halves_shear: halves(&dem.shear_halves, &dem.shear),
        kinetic_normal: stats(&|_, j| dem.normal_kinetic[j] / dem.normal[j]).1,
        kinetic_shear: stats(&|_, j| dem.shear_kinetic[j] / dem.shear[j]).1,
        ..c.bulk
    };
    c.bulk = bulk;
    Ok(c)
}

impl std::fmt::Display for Comparison {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let b = &self.bulk;
        writeln!(
            f,
            "θ = {}°, ESPM φ = {:.2}° (τ/P = k/√2 = {:.4}); over {:.2} ≤ z ≤ {:.2} ({} rows):",
            self.theta_deg, self.phi_deg, self.espm_ratio, b.z_lo, b.z_hi, b.rows
        )?;
        writeln!(
            f,
            "  ESPM against the DEM: P rms {:.1}% (max {:.1}%), τ rms {:.1}% (max {:.1}%): {}",
            100.0 * b.normal_rms,
            100.0 * b.normal_max,
            100.0 * b.shear_rms,
            100.0 * b.shear_max,
            if self.agrees() { "agree" } else { "MISMATCH" }
        )?;
        writeln!(
            f,
            "  the DEM: τ/P = {:.4} (tan θ = {:.4}); against its weight P rms {:.1}%, τ rms \
             {:.1}%; halves differ by ≤ {:.1}% (P), {:.1}% (τ); kinetic share ≤ {:.1}% (P), \
             {:.1}% (τ)",
            b.dem_ratio,
            b.tan_theta,
            100.0 * b.balance_normal,
            100.0 * b.balance_shear,
            100.0 * b.halves_normal,
            100.0 * b.halves_shear,
            100.0 * b.kinetic_normal,
            100.0 * b.kinetic_shear
        )?;
        write!(f, "  (agree: rms of both within {:.0}%)", 100.0 * TOLERANCE)
    }
}
