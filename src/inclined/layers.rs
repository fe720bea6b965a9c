//! The DEM's own stresses on the inclined plane, per layer in z, time-averaged over the dumped
//! steady period: the check's reference for ESPM's P(z) and τ(z) (paper Appendix B, Fig. 25).
//!
//! Input: the [`System`] at each probe of the dumped period (`dem::incline::PROBES_PER_FRAME`
//! per dump interval; x periodic over l, z normal to the base).
//! Layer j is the slab z_j ± Δz/2 with z_j = j Δz, the rows of the ESPM grid of spacing Δz
//! (grid nodes at multiples of h), so that both are compared row by row.
//!
//! - **Contact part** (Love–Weber, `calibrate::stress::contact_stress`): each contact's f ⊗ l
//!   is shared among the layers its branch crosses, in proportion to the branch's length in
//!   each (a contact parallel to the base goes whole to its layer), over the layer's area
//!   l Δz. For σ_zz this is the mean over the layer's planes of the force per length across
//!   them: what the momentum balance of the layer above sees.
//! - **Kinetic part**: −(1/(l Δz)) Σ m v′ ⊗ v′ over the grains whose centre is in the layer,
//!   v′ = v − ū_j with ū_j the layer's mass-weighted mean velocity over the whole period (so
//!   that the layer's drift is not counted). It is included in P and τ, and reported apart.
//! - **Weight**: W_j, the mass per length l of the grains whose centre lies above a plane,
//!   times g, averaged over the layer's planes (a grain inside the layer counts for the
//!   fraction of the layer below its centre), time-averaged. In steady uniform flow each plane
//!   carries the weight above it, so P = W cos θ and τ = W sin θ: the DEM's own momentum
//!   balance, a check of the binning and of the steadiness. Also the density ρ_j (grain mass by
//!   centre over l Δz).
//!
//! Steadiness: the stresses are also kept for the first and the second half of the period.

use crate::calibrate::stress::{Stress2, contact_stress};
use crate::dem::{PairContact, System};
use serde::Serialize;

/// Running sums of one frame's layers.
#[derive(Debug, Clone)]
struct FrameSums {
    contact: Vec<Stress2>,
    mass: Vec<f64>,
    momentum: Vec<[f64; 2]>,
    /// Σ m v_x², Σ m v_x v_z, Σ m v_z².
    second: Vec<[f64; 3]>,
    /// Σ m × the fraction of the layer below the centre, over the layer's grains.
    partial: Vec<f64>,
}

/// The layered stresses gathered frame by frame (see the module documentation).
#[derive(Debug, Clone)]
pub struct LayerAccumulator {
    period: f64,
    dz: f64,
    frames: Vec<FrameSums>,
}

/// The DEM's time-averaged stresses per layer.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DemLayers {
    /// Layer centres z_j = j Δz, from the lowest to the highest layer holding mass.
    pub z: Vec<f64>,
    pub dz: f64,
    /// Probes averaged over.
    pub probes: usize,
    /// P = −σ_zz and τ = σ_xz, contact plus kinetic parts.
    pub normal: Vec<f64>,
    pub shear: Vec<f64>,
    /// The kinetic part's share of P and of τ.
    pub normal_kinetic: Vec<f64>,
    pub shear_kinetic: Vec<f64>,
    /// P and τ over the first and the second half of the probes.
    pub normal_halves: [Vec<f64>; 2],
    pub shear_halves: [Vec<f64>; 2],
    /// Bulk density ρ(z) (grain mass by centre over l Δz) and the weight per length carried
    /// by the layer's planes, W (see the module documentation).
    pub density: Vec<f64>,
    pub weight: Vec<f64>,
}

impl LayerAccumulator {
    /// An empty accumulator for a period `period` and layers of thickness `dz`.
    pub fn new(period: f64, dz: f64) -> LayerAccumulator {
        LayerAccumulator {
            period,
            dz,
            frames: Vec::new(),
        }
    }

    /// Probes added so far.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// The layer of height `z`.
    fn layer(&self, z: f64) -> i64 {
        crate::grid::node_index(z, self.dz)
    }

    /// Adds the stresses of `sys` at its current step.
    pub fn add(&mut self, sys: &System) {
        let mut per_layer: Vec<Vec<PairContact>> = Vec::new();
        let slot = |v: &mut Vec<Vec<PairContact>>, j: i64| -> Option<usize> {
            let j = usize::try_from(j).ok()?;
            if v.len() <= j {
                v.resize(j + 1, Vec::new());
            }
            Some(j)
        };
        for c in sys.contacts() {
            let zi = sys.pos(c.i)[1];
            for (j, share) in self.shares(zi - c.branch[1], zi) {
                if let Some(j) = slot(&mut per_layer, j) {
                    per_layer[j].push(PairContact {
                        branch: [share * c.branch[0], share * c.branch[1]],
                        ..c
                    });
                }
            }
        }
        let area = self.period * self.dz;
        let mut sums = FrameSums {
            contact: per_layer.iter().map(|c| contact_stress(c, area)).collect(),
            mass: vec![],
            momentum: vec![],
            second: vec![],
            partial: vec![],
        };
        for i in (0..sys.len()).filter(|&i| !sys.driven(i)) {
            let Ok(j) = usize::try_from(self.layer(sys.pos(i)[1])) else {
                continue;
            };
            if sums.mass.len() <= j {
                sums.mass.resize(j + 1, 0.0);
                sums.momentum.resize(j + 1, [0.0; 2]);
                sums.second.resize(j + 1, [0.0; 3]);
                sums.partial.resize(j + 1, 0.0);
            }
            let (m, v, z) = (sys.mass(i), sys.vel(i), sys.pos(i)[1]);
            sums.mass[j] += m;
            sums.partial[j] += m * (z / self.dz - j as f64 + 0.5);
            sums.momentum[j][0] += m * v[0];
            sums.momentum[j][1] += m * v[1];
            sums.second[j][0] += m * v[0] * v[0];
            sums.second[j][1] += m * v[0] * v[1];
            sums.second[j][2] += m * v[1] * v[1];
        }
        self.frames.push(sums);
    }

    /// The layers a branch from height `a` to `b` crosses, each with the fraction of the
    /// branch in it (the whole branch to its layer when it is parallel to the base).
    fn shares(&self, a: f64, b: f64) -> Vec<(i64, f64)> {
        let (lo, hi) = (a.min(b), a.max(b));
        let (j0, j1) = (self.layer(lo), self.layer(hi));
        if j0 == j1 || hi - lo < 1e-12 * self.dz {
            return vec![(j0, 1.0)];
        }
        (j0..=j1)
            .map(|j| {
                let (e0, e1) = ((j as f64 - 0.5) * self.dz, (j as f64 + 0.5) * self.dz);
                (j, (hi.min(e1) - lo.max(e0)).max(0.0) / (hi - lo))
            })
            .collect()
    }

    /// The time averages over all probes (see [`DemLayers`]); `gravity` g for the weight.
    pub fn finish(&self, gravity: f64) -> DemLayers {
        let n = self.frames.len();
        let all = self.mean(0..n);
        let halves = [self.mean(0..n / 2), self.mean(n / 2..n)];
        let layers = all.mass.len();
        let area = self.period * self.dz;
        let density: Vec<f64> = all.mass.iter().map(|m| m / area).collect();
        let mut weight = vec![0.0; layers];
        let mut above = 0.0;
        for j in (0..layers).rev() {
            weight[j] = gravity * (above + all.partial[j]) / self.period;
            above += all.mass[j];
        }
        let total = |m: &FrameSums| -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
            let (mut p, mut t, mut pk, mut tk) = (vec![], vec![], vec![], vec![]);
            for j in 0..layers {
                let c = m.contact.get(j).copied().unwrap_or_default();
                let k = kinetic(m, j, area);
                p.push(-(c.yy + k.yy));
                t.push(c.xy + k.xy);
                pk.push(-k.yy);
                tk.push(k.xy);
            }
            (p, t, pk, tk)
        };
        let (normal, shear, normal_kinetic, shear_kinetic) = total(&all);
        let (h0, h1) = (total(&halves[0]), total(&halves[1]));
        DemLayers {
            z: (0..layers).map(|j| j as f64 * self.dz).collect(),
            dz: self.dz,
            probes: n,
            normal,
            shear,
            normal_kinetic,
            shear_kinetic,
            normal_halves: [h0.0, h1.0],
            shear_halves: [h0.1, h1.1],
            density,
            weight,
        }
    }

    /// The mean of the probes in `range`, layer by layer (mass and momenta summed then
    /// divided, so that the kinetic part uses the range's mean velocity).
    fn mean(&self, range: std::ops::Range<usize>) -> FrameSums {
        let layers = self
            .frames
            .iter()
            .map(|f| f.mass.len().max(f.contact.len()))
            .max()
            .unwrap_or(0);
        let n = range.len().max(1) as f64;
        let mut m = FrameSums {
            contact: vec![Stress2::default(); layers],
            mass: vec![0.0; layers],
            momentum: vec![[0.0; 2]; layers],
            second: vec![[0.0; 3]; layers],
            partial: vec![0.0; layers],
        };
        for f in &self.frames[range] {
            for (j, c) in f.contact.iter().enumerate() {
                m.contact[j] = plus(m.contact[j], *c, 1.0);
            }
            for j in 0..f.mass.len() {
                m.mass[j] += f.mass[j];
                m.partial[j] += f.partial[j];
                for a in 0..2 {
                    m.momentum[j][a] += f.momentum[j][a];
                }
                for a in 0..3 {
                    m.second[j][a] += f.second[j][a];
                }
            }
        }
        for j in 0..layers {
            m.contact[j] = plus(Stress2::default(), m.contact[j], 1.0 / n);
            m.mass[j] /= n;
            m.partial[j] /= n;
            m.momentum[j] = m.momentum[j].map(|v| v / n);
            m.second[j] = m.second[j].map(|v| v / n);
        }
        m
    }
}

/// a + f b.
fn plus(a: Stress2, b: Stress2, f: f64) -> Stress2 {
    Stress2 {
        xx: a.xx + f * b.xx,
        xy: a.xy + f * b.xy,
        yx: a.yx + f * b.yx,
        yy: a.yy + f * b.yy,
    }
}

/// The kinetic stress of layer `j` of the mean sums `m`: −(Σ m v v − (Σ m v)(Σ m v)/Σ m)/A.
fn kinetic(m: &FrameSums, j: usize, area: f64) -> Stress2 {
    let mass = m.mass[j];
    if mass <= 0.0 {
        return Stress2::default();
    }
    let [px, pz] = m.momentum[j];
    let [sxx, sxz, szz] = m.second[j];
    let xz = -(sxz - px * pz / mass) / area;
    Stress2 {
        xx: -(sxx - px * px / mass) / area,
        xy: xz,
        yx: xz,
        yy: -(szz - pz * pz / mass) / area,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A branch from z = 0.1 to 1.1 over layers of 0.5 (edges at ±0.25, 0.75, 1.25): 0.15 of
    /// it in layer 0, 0.5 in layer 1, 0.35 in layer 2; a branch parallel to the base goes
    /// whole to its layer.
    #[test]
    fn a_branch_is_shared_by_its_length_in_each_layer() {
        let acc = LayerAccumulator::new(10.0, 0.5);
        let s = acc.shares(1.1, 0.1);
        assert_eq!(s.iter().map(|x| x.0).collect::<Vec<_>>(), [0, 1, 2]);
        for (got, want) in s.iter().map(|x| x.1).zip([0.15, 0.5, 0.35]) {
            assert!((got - want).abs() < 1e-12, "{s:?}");
        }
        assert_eq!(acc.shares(0.6, 0.6), [(1, 1.0)]);
    }
}
