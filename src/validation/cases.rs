//! The runs of the validation table: the embedded `paper` scene moved to each (μ, v_c, seed)
//! on each engine ([`Case`], [`full`]), or the reproduction's cut-down scene for `--quick`
//! ([`quick`]), in priority order (the cheapest speeds first: a run's steps grow as 1/v_c).
//! A run of the plan that has not been made is named in the README with its estimated cost
//! ([`estimate_cpu`]).

use crate::reproduce::runs::run_name;
use crate::reproduce::scenes::{with_mu, with_speed};
use crate::scene::Scene;
use crate::studies::short;
use serde::{Deserialize, Serialize};

/// The DEM engine of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    /// The built-in 2D DEM (`dem::simulate`).
    Builtin,
    /// LIGGGHTS through the scene's deck (`bridge::simulate`, one rank).
    Liggghts,
}

impl Engine {
    /// The engine's name in the table and in directory names.
    pub fn name(self) -> &'static str {
        match self {
            Engine::Builtin => "builtin",
            Engine::Liggghts => "liggghts",
        }
    }
}

/// One DEM run of the table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Case {
    pub engine: Engine,
    /// Inter-grain friction μ.
    pub mu: f64,
    /// Ploughing speed v_c.
    pub vc: f64,
    /// `dem.seed` (the bed's pour).
    pub seed: u64,
}

impl Case {
    /// The case's scene: `base` at μ, v_c (the dump interval scaled to keep the travel per
    /// frame, `studies::variant`) and seed.
    pub fn scene(&self, base: &Scene) -> anyhow::Result<Scene> {
        let mut s = with_speed(&with_mu(base, self.mu)?, self.vc)?;
        s.dem.seed = self.seed;
        Ok(s)
    }

    /// The case's name: engine and the run store's readable name (μ, v_c, d, seed).
    pub fn name(&self, base: &Scene) -> anyhow::Result<String> {
        Ok(format!(
            "{}-{}",
            self.engine.name(),
            run_name(&self.scene(base)?)
        ))
    }

    /// The short label of plots and tables: `μ 0.3, v_c 10, seed 1 (builtin)`.
    pub fn label(&self) -> String {
        format!(
            "μ {}, v_c {}, seed {} ({})",
            short(self.mu),
            short(self.vc),
            self.seed,
            self.engine.name()
        )
    }

    /// The same run on another seed.
    pub fn same_but_seed(&self, other: &Case) -> bool {
        self.engine == other.engine
            && self.mu == other.mu
            && self.vc == other.vc
            && self.seed != other.seed
    }
}

/// The paper's speeds (Table 1: v_c from 1 to 20).
pub const SPEEDS: [f64; 5] = [1.0, 2.0, 5.0, 10.0, 20.0];
/// The paper's materials: μ = 0.07 (steel) and 0.3 (gravel).
pub const FRICTIONS: [f64; 2] = [0.07, 0.3];
/// The speeds of the LIGGGHTS runs (μ = 0.3).
pub const LIGGGHTS_SPEEDS: [f64; 2] = [10.0, 2.0];
/// The speed of the second seed, per μ.
pub const SEED_SPEED: f64 = 10.0;

/// The full plan, in priority order: per speed from the fastest (cheapest) down, both μ, the
/// second seed after v_c = 10; LIGGGHTS at v_c = 10 then 2 (μ = 0.3).
pub fn full(engines: &[Engine]) -> Vec<Case> {
    let mut out = Vec::new();
    if engines.contains(&Engine::Builtin) {
        let b = |mu, vc, seed| Case {
            engine: Engine::Builtin,
            mu,
            vc,
            seed,
        };
        for &vc in [10.0, 20.0].iter() {
            FRICTIONS
                .iter()
                .rev()
                .for_each(|&mu| out.push(b(mu, vc, 1)));
        }
        FRICTIONS
            .iter()
            .rev()
            .for_each(|&mu| out.push(b(mu, SEED_SPEED, 2)));
        for &vc in [5.0, 2.0, 1.0].iter() {
            FRICTIONS
                .iter()
                .rev()
                .for_each(|&mu| out.push(b(mu, vc, 1)));
        }
    }
    if engines.contains(&Engine::Liggghts) {
        for &vc in &LIGGGHTS_SPEEDS {
            out.push(Case {
                engine: Engine::Liggghts,
                mu: 0.3,
                vc,
                seed: 1,
            });
        }
    }
    out
}

/// The quick plan: the quick scene at μ = 0.3, v_c = 10 and 20, and a second seed at 10 (the
/// built-in DEM only).
pub fn quick() -> Vec<Case> {
    let b = |vc, seed| Case {
        engine: Engine::Builtin,
        mu: 0.3,
        vc,
        seed,
    };
    vec![b(10.0, 1), b(20.0, 1), b(10.0, 2)]
}

/// The cases of `plan` kept by the filters (empty: all).
pub fn filter(plan: Vec<Case>, speeds: &[f64], mus: &[f64]) -> Vec<Case> {
    plan.into_iter()
        .filter(|c| speeds.is_empty() || speeds.contains(&c.vc))
        .filter(|c| mus.is_empty() || mus.contains(&c.mu))
        .collect()
}

/// A run's measured CPU seconds, split into the ploughing and the settling of its bed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunCost {
    pub plough_cpu: f64,
    pub settle_cpu: f64,
}

/// CPU seconds of a LIGGGHTS run per second of the same run on the built-in DEM, one core:
/// 2.35 settling and 2.25 ploughing on the demo scene (benches/RESULTS.md,
/// `dem_vs_liggghts.sh`); the larger is taken.
pub const LIGGGHTS_PER_BUILTIN: f64 = 2.35;

/// An estimated cost of a run not made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub cpu: f64,
    /// The run needs a settled bed of its own and no run made settled one (all came from the
    /// bed cache): its cost is not in `cpu`.
    pub bed_unmeasured: bool,
}

/// The estimated CPU seconds of `case` from the runs made (`done`, with their costs): the
/// ploughing's cost scales with the steps, as 1/v_c at a fixed travel, from the made run of the
/// same engine nearest in speed; a bed is added when no made run shares its μ and seed (the
/// largest settling measured; every LIGGGHTS run settles its own). A LIGGGHTS run without a
/// LIGGGHTS run made is estimated from the built-in runs times [`LIGGGHTS_PER_BUILTIN`].
/// `None` when no run of either was made.
pub fn estimate_cpu(case: &Case, done: &[(Case, RunCost)]) -> Option<Estimate> {
    let of = |engine: Engine| -> Vec<&(Case, RunCost)> {
        done.iter().filter(|(c, _)| c.engine == engine).collect()
    };
    let (same, factor) = match (case.engine, of(case.engine)) {
        (Engine::Liggghts, s) if s.is_empty() => (of(Engine::Builtin), LIGGGHTS_PER_BUILTIN),
        (_, s) => (s, 1.0),
    };
    let (near, cost) = same.iter().min_by(|a, b| {
        let d = |c: &Case| (c.vc.ln() - case.vc.ln()).abs();
        d(&a.0).total_cmp(&d(&b.0))
    })?;
    let plough = cost.plough_cpu * near.vc / case.vc;
    // a LIGGGHTS deck settles its own bed on every run
    let needs_bed = case.engine == Engine::Liggghts
        || !same
            .iter()
            .any(|(c, _)| c.mu == case.mu && c.seed == case.seed);
    let bed = if needs_bed {
        same.iter().map(|(_, c)| c.settle_cpu).fold(0.0, f64::max)
    } else {
        0.0
    };
    Some(Estimate {
        cpu: factor * (plough + bed),
        bed_unmeasured: needs_bed && bed == 0.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_full_plan_covers_the_paper_grid_cheapest_first() {
        let p = full(&[Engine::Builtin, Engine::Liggghts]);
        assert_eq!(p.len(), 5 * 2 + 2 + 2);
        for vc in SPEEDS {
            for mu in FRICTIONS {
                assert!(
                    p.iter()
                        .any(|c| c.vc == vc && c.mu == mu && c.engine == Engine::Builtin)
                );
            }
        }
        assert_eq!(p[0].vc, 10.0);
        let builtin: Vec<&Case> = p.iter().filter(|c| c.engine == Engine::Builtin).collect();
        assert_eq!(builtin.last().unwrap().vc, 1.0);
        assert_eq!(filter(p, &[2.0], &[0.3]).len(), 2);
    }

    #[test]
    fn the_estimate_scales_with_the_steps_and_adds_a_bed() {
        let c = |vc, mu| Case {
            engine: Engine::Builtin,
            mu,
            vc,
            seed: 1,
        };
        let done = [(
            c(10.0, 0.3),
            RunCost {
                plough_cpu: 100.0,
                settle_cpu: 300.0,
            },
        )];
        let cpu = |case: &Case, done: &[(Case, RunCost)]| estimate_cpu(case, done).map(|e| e.cpu);
        assert_eq!(cpu(&c(1.0, 0.3), &done), Some(1000.0));
        assert_eq!(cpu(&c(5.0, 0.07), &done), Some(500.0));
        let lig = Case {
            engine: Engine::Liggghts,
            ..c(10.0, 0.3)
        };
        assert_eq!(cpu(&lig, &done), Some(LIGGGHTS_PER_BUILTIN * 400.0));
        // a bed from the cache: the new material's bed is not counted, and says so
        let cached = [(
            c(10.0, 0.3),
            RunCost {
                plough_cpu: 100.0,
                settle_cpu: 0.0,
            },
        )];
        let e = estimate_cpu(&c(10.0, 0.07), &cached).unwrap();
        assert!(e.cpu == 100.0 && e.bed_unmeasured);
        assert!(!estimate_cpu(&c(5.0, 0.3), &cached).unwrap().bed_unmeasured);
        assert_eq!(estimate_cpu(&lig, &[]), None);
    }
}
