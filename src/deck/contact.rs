//! Atom types and the per-type-pair contact coefficients a deck gives the engine.
//!
//! Each grain diameter gets its own atom type (1, 3, 4, … when the plough is type 2: the
//! lowest positive types not taken by the plough or `grains.wall_types`), so that the normal
//! damping can be exact for every pair. Both engines' Hookean dashpot is
//! F_n = k_n δ − m_eff γ_n v_n (LIGGGHTS `hooke/stiffness` with `absolute_damping off`; LAMMPS
//! `pair_style granular … damping mass_velocity` with η = m_eff γ_n, see `docs/ENGINES.md`),
//! so for a restitution e_n the rate is γ_n = 2ζ √(k_n / m_eff), ζ = −ln e / √(π² + ln² e), with
//! m_eff = m_i m_j / (m_i + m_j) between grains and m_eff = m_i against the plough and the walls
//! (both far heavier than a grain; the walls take the plough type's coefficients). No tangential
//! dashpot (γ_t = 0): the paper's Table 1 gives none, and the built-in DEM has none.
//! Masses: ρ π r² per disc in true 2D, ρ (4/3) π r³ per sphere in a quasi-2D slab.

use crate::dem::law::damping_ratio;
use crate::scene::Scene;
use std::f64::consts::PI;

/// Mass of a plough disc over the mass of the largest grain: large enough that m_eff with the
/// plough is the grain's mass to a part in 10⁶.
pub const PLOUGH_MASS_RATIO: f64 = 1.0e6;

/// The atom types of a deck.
#[derive(Debug, Clone, PartialEq)]
pub struct AtomTypes {
    /// One type per `grains.diameters` entry, in order.
    pub grain: Vec<i64>,
    /// The plough's type (`plough.type`).
    pub plough: i64,
    /// Number of atom types the box is created with (the largest type used).
    pub count: i64,
}

impl AtomTypes {
    /// Types for a scene's grains and plough.
    pub fn of(scene: &Scene) -> AtomTypes {
        let taken = |t: i64| t == scene.plough.atom_type || scene.grains.wall_types.contains(&t);
        let grain: Vec<i64> = (1..)
            .filter(|t| !taken(*t))
            .take(scene.grains.diameters.len())
            .collect();
        let count = grain
            .iter()
            .copied()
            .chain([scene.plough.atom_type])
            .max()
            .unwrap_or(1);
        AtomTypes {
            grain,
            plough: scene.plough.atom_type,
            count,
        }
    }
}

/// Mass of a grain of diameter `d` and density `rho` (`slab`: a sphere, else a disc).
pub fn grain_mass(rho: f64, d: f64, slab: bool) -> f64 {
    let r = d / 2.0;
    if slab {
        rho * 4.0 / 3.0 * PI * r.powi(3)
    } else {
        rho * PI * r * r
    }
}

/// Square matrices over atom types (row-major, types 1…count), as the engines take them.
#[derive(Debug, Clone, PartialEq)]
pub struct PairTable {
    pub count: usize,
    pub values: Vec<f64>,
}

impl PairTable {
    /// The value for types `i`, `j` (1-based).
    pub fn get(&self, i: i64, j: i64) -> f64 {
        self.values[(i as usize - 1) * self.count + (j as usize - 1)]
    }
}

/// The per-type-pair normal damping rate γ_n; 0 for plough–plough and unused types.
pub fn gamma_n(scene: &Scene, types: &AtomTypes, slab: bool) -> PairTable {
    let g = &scene.grains;
    let zeta = damping_ratio(g.restitution);
    let n = types.count as usize;
    let mass_of = |t: i64| -> Option<f64> {
        types
            .grain
            .iter()
            .position(|&gt| gt == t)
            .map(|k| grain_mass(g.density, g.diameters[k], slab))
    };
    let mut values = vec![0.0; n * n];
    for i in 1..=types.count {
        for j in 1..=types.count {
            let meff = match (mass_of(i), mass_of(j)) {
                (Some(a), Some(b)) => Some(a * b / (a + b)),
                (Some(a), None) | (None, Some(a)) if i == types.plough || j == types.plough => {
                    Some(a)
                }
                _ => None,
            };
            if let Some(m) = meff {
                values[(i as usize - 1) * n + (j as usize - 1)] = 2.0 * zeta * (g.kn / m).sqrt();
            }
        }
    }
    PairTable { count: n, values }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linear_dashpot_with_this_rate_rebounds_with_e() {
        // Integrate m x'' = -k x - m γ x' through one collision (exact solution check).
        let (k, m, e) = (1.0e6_f64, 0.225_f64, 0.5);
        let gamma = 2.0 * damping_ratio(e) * (k / m).sqrt();
        let (mut x, mut v, dt) = (0.0_f64, -1.0_f64, 1e-8);
        loop {
            let a = |x: f64, v: f64| -(k / m) * x - gamma * v;
            // RK4 on overlap δ = −x while in contact.
            let (k1x, k1v) = (v, a(x, v));
            let (k2x, k2v) = (
                v + 0.5 * dt * k1v,
                a(x + 0.5 * dt * k1x, v + 0.5 * dt * k1v),
            );
            let (k3x, k3v) = (
                v + 0.5 * dt * k2v,
                a(x + 0.5 * dt * k2x, v + 0.5 * dt * k2v),
            );
            let (k4x, k4v) = (v + dt * k3v, a(x + dt * k3x, v + dt * k3v));
            x += dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            if x >= 0.0 {
                break;
            }
        }
        assert!((v - e).abs() < 1e-4, "rebound speed {v}");
    }

    #[test]
    fn types_skip_the_plough_and_walls() {
        let mut s = Scene::default();
        assert_eq!(AtomTypes::of(&s).grain, vec![1, 3]);
        assert_eq!(AtomTypes::of(&s).count, 3);
        s.plough.atom_type = 7;
        s.grains.wall_types = vec![1];
        let t = AtomTypes::of(&s);
        assert_eq!((t.grain.clone(), t.count), (vec![2, 3], 7));
    }

    #[test]
    fn gamma_table_uses_the_pair_effective_mass() {
        let s = Scene::default();
        let t = AtomTypes::of(&s);
        let g = gamma_n(&s, &t, false);
        // The fixture deck's values (liggghts_inputs/fixture_plough.in).
        let close = |a: f64, b: f64| (a - b).abs() < 1e-5 * b;
        assert!(close(g.get(1, 1), 908.418424));
        assert!(close(g.get(1, 3), 1118.524882) && g.get(3, 1) == g.get(1, 3));
        assert!(close(g.get(3, 3), 1294.979456));
        assert!(close(g.get(1, 2), 642.348828) && close(g.get(2, 3), 915.688755));
        assert_eq!(g.get(2, 2), 0.0);
    }
}
