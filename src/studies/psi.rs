//! The ψ variant (paper §6.1, eq. 6.1): φ in the rheology (5.3) set from the direct DEM
//! forces on the plough instead of the bulk friction angle, and the kinetics solved again.
//!
//! Eq. 6.1 as printed reads tan ψ = F_N / F_T. The plough–grain friction angle it names is
//! usually tan δ = F_T / F_N (the reciprocal), and on our runs F_N > F_T, so ψ as printed
//! exceeds 45°, beyond φ = 42.2° where k = √2 and the pressure ODE (5.6) becomes singular.
//! Both are solved and reported: `psi` (as printed) and `delta` (the reciprocal), next to the
//! scene's own φ. Inputs: a binned dump directory with plough forces. Outputs: one
//! [`PsiVariant`] per angle, and `psi.csv`.

use super::post::{ForceSummary, Forces};
use super::table::Table;
use crate::pipeline::BinnedRun;
use crate::scene::Scene;
use anyhow::Context;

/// One choice of φ and its forces.
#[derive(Debug, Clone)]
pub struct PsiVariant {
    /// `phi` (the scene's), `psi` (eq. 6.1 as printed) or `delta` (its reciprocal ratio).
    pub name: &'static str,
    pub phi_deg: f64,
    /// `None` when the kinetics refused that φ (the pressure ODE diverged, e.g. near 42.2°);
    /// the reason is in `warnings`.
    pub forces: Option<ForceSummary>,
    pub warnings: Vec<String>,
}

impl PsiVariant {
    /// The forces of the scene's own φ (the first variant), `None` when the kinetics refused
    /// it.
    pub fn base_forces(variants: &[PsiVariant]) -> Option<&ForceSummary> {
        variants.first().and_then(|v| v.forces.as_ref())
    }

    /// The variant `name` at φ = `phi_deg` that the kinetics refused, with `why`, printed as a
    /// warning.
    pub fn refused(name: &'static str, phi_deg: f64, why: String) -> PsiVariant {
        eprintln!("warning: {why}");
        PsiVariant {
            name,
            phi_deg,
            forces: None,
            warnings: vec![why],
        }
    }
}

/// φ from the scene, ψ and δ from the DEM force of `base`, each solved on `run`.
pub fn psi_variants(
    run: &BinnedRun,
    scene: &Scene,
    base: &ForceSummary,
) -> anyhow::Result<Vec<PsiVariant>> {
    let psi = base
        .psi_eq61_deg()
        .context("ψ (eq. 6.1) needs the direct DEM force: the dumps carry no plough forces")?;
    let delta = base.wall_friction_deg().context("no DEM force")?;
    let mut out = vec![PsiVariant {
        name: "phi",
        phi_deg: scene.espm.phi_deg,
        forces: Some(base.clone()),
        warnings: Vec::new(),
    }];
    for (name, phi) in [("psi", psi), ("delta", delta)] {
        let mut s = scene.clone();
        s.espm.phi_deg = phi;
        // Near φ = 42.2° the pressure ODE diverges and the kinetics refuse to give a force:
        // that variant is left out (its table cells stay empty), with the reason printed.
        let (solved, forces) = match super::post::solve(run, &s) {
            Ok(solved) => solved,
            Err(e) => {
                let why = format!("kinetics with φ = {name} = {phi:.2}° refused: {e:#}");
                out.push(PsiVariant::refused(name, phi, why));
                continue;
            }
        };
        out.push(PsiVariant {
            name,
            phi_deg: phi,
            forces: Some(forces),
            warnings: solved.report.warnings,
        });
    }
    Ok(out)
}

/// `psi.csv`: one row per φ.
pub fn psi_table(variants: &[PsiVariant]) -> Table {
    let mut t = Table::new(&[
        "variant", "phi_deg", "espm_fx", "espm_fy", "espm_fn", "espm_ft", "dem_fx", "dem_fy",
        "dem_fn", "dem_ft", "warnings",
    ]);
    for v in variants {
        let e = v.forces.as_ref().map(|f| &f.espm);
        let d = v.forces.as_ref().and_then(|f| f.dem.as_ref());
        let mut row = vec![v.name.into(), v.phi_deg.into()];
        row.extend(Forces::means(e));
        row.extend(Forces::means(d));
        row.push(v.warnings.len().into());
        t.push(row);
    }
    t
}
