//! The scenes and value lists of the reproduction: the embedded `paper` scene and the
//! paper's ranges for the full set; a cut-down scene ([`quick`], `quick_scene.toml`: a small
//! bed of coarse grains, few frames) and short lists for `--quick`.

use crate::scene::Scene;
use crate::studies::variant::{Variant, vary};
use std::path::Path;

/// The quick scene's TOML text.
pub const QUICK_SCENE: &str = include_str!("quick_scene.toml");

/// The quick scene, its settled beds kept in `out/beds` (not the user's cache).
pub fn quick(out: &Path) -> anyhow::Result<Scene> {
    let mut s = Scene::parse(QUICK_SCENE, "embedded quick scene")?;
    s.dem.bed_cache = out.join("beds").to_string_lossy().to_string();
    Ok(s)
}

/// A material of Fig. 17: its grains' friction, the φ ESPM takes for it, and the speeds run.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// μ of the grains.
    pub mu: f64,
    /// φ (degrees).
    pub phi: f64,
    /// v_c of its sweep, ascending.
    pub speeds: Vec<f64>,
}

/// The values each figure moves.
#[derive(Debug, Clone, PartialEq)]
pub struct Lists {
    /// Fig. 10: μ at v_c = 10.
    pub mu: Vec<f64>,
    /// Fig. 11: scales of the grain diameters (1: d = 0.67).
    pub d_scale: Vec<f64>,
    /// Fig. 12: v_c at μ = `mu_fig7_12`.
    pub vc: Vec<f64>,
    /// μ of Figs. 7 and 12 (the paper's 0.5; the quick set's base μ, to share its runs).
    pub mu_fig7_12: f64,
    /// Fig. 17: the materials with their speeds.
    pub materials: Vec<Material>,
    /// Fig. 15: β at v_c = 5.
    pub beta: Vec<f64>,
    /// Fig. 19: φ of the sensitivity (degrees).
    pub phi: Vec<f64>,
}

impl Lists {
    /// The lists run (the full set leaves out what is too slow for one session,
    /// [`Lists::left_out`]; the README's table says which).
    pub fn new(quick: bool) -> Lists {
        if quick {
            Lists {
                mu: vec![0.3, 0.5],
                d_scale: vec![1.0, 1.25],
                vc: vec![5.0, 10.0],
                mu_fig7_12: 0.3,
                // φ = 30° makes (5.6) diverge on the quick scene's coarse field (measured): the
                // quick set exercises the sweep at the scene's own φ
                materials: vec![Material {
                    mu: 0.3,
                    phi: 25.0,
                    speeds: vec![5.0, 10.0],
                }],
                beta: vec![0.02, 0.05, 0.1, 0.2],
                phi: vec![25.0, 30.0],
            }
        } else {
            Lists {
                // μ = 1 is reported apart, as the paper does.
                mu: vec![0.1, 0.3, 0.5, 1.0],
                // d = 0.5, 0.67, 1 (0.25's 64 000 grains are left out).
                d_scale: vec![0.5 / 0.67, 1.0, 1.0 / 0.67],
                // The slow runs of Fig. 17 (μ = 0.3) serve here too.
                vc: vec![1.0, 2.0, 3.0, 5.0, 10.0],
                mu_fig7_12: 0.3,
                materials: vec![
                    // Steel: the validation's runs (docs/validation/), v_c = 5 to 20.
                    Material {
                        mu: 0.07,
                        phi: 21.3,
                        speeds: vec![5.0, 10.0, 20.0],
                    },
                    // Gravel: three speeds below √(2gH) = 4.47 and three above, for
                    // §6.1.1's change of slope.
                    Material {
                        mu: 0.3,
                        phi: 30.0,
                        speeds: vec![1.0, 2.0, 3.0, 5.0, 10.0, 20.0],
                    },
                ],
                beta: vec![0.01, 0.02, 0.03, 0.05, 0.075, 0.1, 0.15, 0.2],
                phi: vec![20.0, 25.0, 30.0, 35.0],
            }
        }
    }
}

impl Lists {
    /// What the full set leaves out of figure `id` today (too slow for one session on the
    /// shared machine; each run's cost is in `runs.md`); `None` for the quick set.
    pub fn left_out(&self, quick: bool, id: &str) -> Option<&'static str> {
        if quick {
            return None;
        }
        Some(match id {
            "11" => "d = 0.25 (7.1x the grains at 0.37x the step: about 19x a run's cost)",
            "12" => {
                "v_c = 0.1 and 0.5 (the steps grow as 1/v_c: v_c = 0.1 is 100x those of v_c = \
                 10), and μ = 0.3 here, not the paper's 0.5, to share the μ = 0.3 runs"
            }
            "7" => "μ = 0.3 here, not the paper's 0.5, to share the μ = 0.3 runs",
            "17" | "19" => {
                "v_c below 5 for μ = 0.07 (steel: its runs are the validation's, v_c = 5, 10, \
                 20), and v_c below 1 (the paper's 0.1 to 1)"
            }
            _ => return None,
        })
    }
}

/// `base` moved by `v`, labelled `label` in errors.
pub fn moved(base: &Scene, v: Variant, label: &str) -> anyhow::Result<Scene> {
    Ok(vary(base, &v, label)?)
}

/// `base` at friction μ.
pub fn with_mu(base: &Scene, mu: f64) -> anyhow::Result<Scene> {
    let v = Variant {
        friction: Some(mu),
        ..Variant::default()
    };
    moved(base, v, &format!("mu{mu}"))
}

/// `base` at speed v_c (the dump interval scaled to keep the travel per frame).
pub fn with_speed(base: &Scene, vc: f64) -> anyhow::Result<Scene> {
    moved(base, Variant::speed(vc), &format!("vc{vc}"))
}
