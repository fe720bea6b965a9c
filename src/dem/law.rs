//! The contact law of the paper's Table 1, as LIGGGHTS `hooke/stiffness` with
//! `tangential history` computes it (`docs/ENGINES.md`).
//!
//! Normal: F_n = k_n δ − 2ζ √(k_n m_eff) v_n along n̂ (n̂ from the partner to the grain, δ the
//! overlap, v_n = (v_i − v_j)·n̂), ζ = −ln e_n / √(π² + ln² e_n), m_eff = m_i m_j / (m_i + m_j)
//! (m_eff = m_i against a wall or a driven plough disc). The normal force is not clipped at
//! zero (LIGGGHTS' default `limitForce off`).
//! Tangential: a spring on the accumulated tangential displacement ξ (ξ += v_t Δt, a scalar in
//! 2D along t̂ = ẑ × n̂), f_t = −k_t ξ, truncated to μ|F_n| with ξ rescaled (sliding); no
//! tangential dashpot (LIGGGHTS `tangential_damping off`). With μ = 0 there is no tangential
//! force and no history at all.
//! Units: those of the scene (k in force/length, masses from the grain density per area).

use crate::scene::Grains;

/// Coefficients of the contact law, shared by every pair (grain, wall and plough alike).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactLaw {
    /// Normal stiffness k_n (force/length).
    pub kn: f64,
    /// Tangential stiffness k_t (force/length).
    pub kt: f64,
    /// Coulomb friction coefficient μ.
    pub mu: f64,
    /// Damping ratio ζ from the restitution coefficient.
    pub zeta: f64,
    /// 2ζ√k_n: the dashpot is `damp · √m_eff · v_n`.
    pub damp: f64,
    /// 1/k_t (0 when k_t = 0).
    inv_kt: f64,
}

impl ContactLaw {
    /// The law of a scene's `[grains]` table.
    pub fn from_grains(g: &Grains) -> ContactLaw {
        ContactLaw::new(g.kn, g.kt, g.friction, g.restitution)
    }

    /// A law from k_n, k_t, μ and e_n ∈ (0, 1].
    pub fn new(kn: f64, kt: f64, mu: f64, restitution: f64) -> ContactLaw {
        let zeta = damping_ratio(restitution);
        ContactLaw {
            kn,
            kt,
            mu,
            zeta,
            damp: 2.0 * zeta * kn.sqrt(),
            inv_kt: if kt > 0.0 { 1.0 / kt } else { 0.0 },
        }
    }

    /// Whether the law has a tangential force (μ > 0 and k_t > 0); without it no history is kept.
    pub fn has_friction(&self) -> bool {
        self.mu > 0.0 && self.kt > 0.0
    }

    /// Duration of one contact of effective mass `m_eff`: π / ω_d with
    /// ω_d = √(k_n / m_eff) · √(1 − ζ²).
    pub fn collision_time(&self, m_eff: f64) -> f64 {
        std::f64::consts::PI / ((self.kn / m_eff).sqrt() * (1.0 - self.zeta * self.zeta).sqrt())
    }
}

/// ζ = −ln e / √(π² + ln² e): the damping ratio whose linear dashpot rebounds with e (the
/// built-in DEM's and the decks' alike).
pub fn damping_ratio(restitution: f64) -> f64 {
    let l = restitution.ln();
    -l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

/// Force of one contact on the grain it is evaluated for.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ContactForce {
    /// Total force (normal + tangential) on the grain.
    pub f: [f64; 2],
    /// Normal force F_n (positive in compression).
    pub normal: f64,
    /// Tangential force f_t along t̂ (for the torque −r f_t).
    pub tangential: f64,
}

/// Kinematics of one contact, seen from the grain it is evaluated for.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Kinematics {
    /// Unit normal toward the grain.
    pub n: [f64; 2],
    /// Overlap δ > 0.
    pub delta: f64,
    /// Relative velocity v_i − v_j.
    pub dv: [f64; 2],
    /// r_i ω_i + r_j ω_j (0 without rotation).
    pub spin: f64,
    /// √m_eff.
    pub sqrt_meff: f64,
}

/// Evaluates one contact; `xi` is the pair's tangential history when the law has friction.
#[inline(always)]
pub(crate) fn contact(
    law: &ContactLaw,
    k: &Kinematics,
    xi: Option<&mut f64>,
    dt: f64,
) -> ContactForce {
    let Kinematics {
        n,
        delta,
        dv,
        spin,
        sqrt_meff,
    } = *k;
    let vn = dv[0] * n[0] + dv[1] * n[1];
    let normal = law.kn * delta - law.damp * sqrt_meff * vn;
    let mut f = [normal * n[0], normal * n[1]];
    let mut tangential = 0.0;
    if let Some(xi) = xi {
        let t = [-n[1], n[0]];
        let vt = dv[0] * t[0] + dv[1] * t[1] - spin;
        *xi += vt * dt;
        let mut ft = -law.kt * *xi;
        let limit = law.mu * normal.abs();
        if ft.abs() > limit {
            ft = limit.copysign(ft);
            *xi = -ft * law.inv_kt;
        }
        f[0] += ft * t[0];
        f[1] += ft * t[1];
        tangential = ft;
    }
    ContactForce {
        f,
        normal,
        tangential,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damping_ratio_matches_engines_md() {
        assert!((damping_ratio(0.5) - 0.2154537619662468).abs() < 1e-15);
        assert_eq!(damping_ratio(1.0), 0.0);
    }

    #[test]
    fn friction_truncates_the_spring_and_rescales_history() {
        let law = ContactLaw::new(1e4, 1e4, 0.5, 1.0);
        let mut xi: f64 = 0.0;
        // overlap 1e-3 → F_n = 10; a large tangential slip → |f_t| capped at 5.
        let k = Kinematics {
            n: [0.0, 1.0],
            delta: 1e-3,
            dv: [1.0, 0.0],
            spin: 0.0,
            sqrt_meff: 1.0,
        };
        let c = contact(&law, &k, Some(&mut xi), 1e-2);
        assert!((c.normal - 10.0).abs() < 1e-12);
        assert!((c.tangential.abs() - 5.0).abs() < 1e-12);
        assert!((law.kt * xi.abs() - 5.0).abs() < 1e-12);
        // t̂ = (−1, 0) for n̂ = (0, 1); slip +x means v_t < 0, so ξ < 0 and f_t > 0 along t̂:
        // the force opposes the slip.
        assert!(c.f[0] < 0.0);
    }

    #[test]
    fn pair_forces_are_exactly_antisymmetric() {
        let law = ContactLaw::new(1e6, 1e6, 0.3, 0.5);
        let n = [0.6, 0.8];
        let dv = [0.3, -1.7];
        let (mut a, mut b) = (0.0, 0.0);
        for _ in 0..5 {
            let ki = Kinematics {
                n,
                delta: 1e-4,
                dv,
                spin: 0.1,
                sqrt_meff: 0.4,
            };
            let kj = Kinematics {
                n: [-n[0], -n[1]],
                dv: [-dv[0], -dv[1]],
                ..ki
            };
            let ci = contact(&law, &ki, Some(&mut a), 1e-4);
            let cj = contact(&law, &kj, Some(&mut b), 1e-4);
            assert_eq!(ci.f[0], -cj.f[0]);
            assert_eq!(ci.f[1], -cj.f[1]);
        }
    }
}
