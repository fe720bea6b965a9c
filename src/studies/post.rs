//! The studies' view of a binned run: the forces of a solve summarised for the tables, and
//! which frames are averaged.
//!
//! A dump directory is binned once ([`open`], a [`BinnedRun`]) and solved for several settings
//! (β, φ, choices). [`Averaging`]: developing flow (time windows of 15 large diameters of
//! travel, docs/METHOD.md §4.2) or one window, after the start-up left out by the pipeline's one rule
//! ([`default_from_time`]: the first half of the travel, less a dump interval) unless
//! `--from-time` is given.
//! [`ForceSummary`]: per component the mean over time windows and their standard deviation
//! ("spread"), for ESPM and for the direct DEM force (the mean over each window's frames of
//! Σ f over the plough's atoms). F_N = n̂·F, F_T = t̂·F with n̂ = (sin α, cos α),
//! t̂ = (−cos α, sin α).

use super::table::Cell;
use crate::kinematics::samples::VelocitySource;
use crate::kinetics::Face;
use crate::pipeline::run::default_from_time;
use crate::pipeline::{BinnedRun, CollectSettings, DumpInput, Solved};
use crate::scene::Scene;
use crate::util::stats::mean_sd;
use std::path::Path;

/// Mean over time windows and the (sample) standard deviation between them.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Stat {
    pub mean: f64,
    pub spread: f64,
}

impl Stat {
    /// The mean and standard deviation of `v` (spread 0 for one value).
    pub fn of(v: &[f64]) -> Stat {
        let (mean, spread) = mean_sd(v);
        Stat { mean, spread }
    }
}

/// A force in lab and face axes, each component over the time windows.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Forces {
    pub fx: Stat,
    pub fy: Stat,
    pub f_n: Stat,
    pub f_t: Stat,
}

impl Forces {
    /// From (F_x, F_y) per window, with F_N, F_T on the face at α degrees.
    pub fn from_windows(f: &[[f64; 2]], alpha_deg: f64) -> Forces {
        let face = Face::new(alpha_deg);
        let (n, t) = (face.normal(), face.tangent());
        let dot = |a: [f64; 2], v: &[f64; 2]| a[0] * v[0] + a[1] * v[1];
        let col = |g: &dyn Fn(&[f64; 2]) -> f64| Stat::of(&f.iter().map(g).collect::<Vec<_>>());
        Forces {
            fx: col(&|v| v[0]),
            fy: col(&|v| v[1]),
            f_n: col(&|v| dot(n, v)),
            f_t: col(&|v| dot(t, v)),
        }
    }

    /// The mean (F_x, F_y).
    pub fn vector(&self) -> [f64; 2] {
        [self.fx.mean, self.fy.mean]
    }

    /// The column names of [`Forces::cells`], after `prefix` (`espm`, `dem`).
    pub fn columns(prefix: &str) -> Vec<String> {
        ["fx", "fx_spread", "fy", "fy_spread", "fn", "ft"]
            .map(|c| format!("{prefix}_{c}"))
            .to_vec()
    }

    /// A table's cells of a force's means: F_x, F_y, F_N, F_T (empty cells for no force).
    pub fn means(f: Option<&Forces>) -> Vec<Cell> {
        let stats = f.map(|f| [f.fx, f.fy, f.f_n, f.f_t]);
        (0..4)
            .map(|c| Cell::from(stats.map(|s| s[c].mean)))
            .collect()
    }

    /// A table's cells of a force: F_x and F_y with their spreads, F_N and F_T (empty cells
    /// for no force).
    pub fn cells(f: Option<&Forces>) -> Vec<Cell> {
        let c = |g: fn(&Forces) -> f64| Cell::from(f.map(g));
        vec![
            c(|f| f.fx.mean),
            c(|f| f.fx.spread),
            c(|f| f.fy.mean),
            c(|f| f.fy.spread),
            c(|f| f.f_n.mean),
            c(|f| f.f_t.mean),
        ]
    }
}

/// ESPM and direct DEM forces of one solve.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ForceSummary {
    pub windows: usize,
    pub espm: Forces,
    /// `None` when the dumps carry no plough forces (or a window has no frame).
    pub dem: Option<Forces>,
}

impl ForceSummary {
    /// ψ of eq. 6.1 as printed, tan ψ = |F_N| / |F_T| of the direct DEM force, in degrees.
    pub fn psi_eq61_deg(&self) -> Option<f64> {
        self.dem
            .map(|d| d.f_n.mean.abs().atan2(d.f_t.mean.abs()).to_degrees())
    }

    /// The plough–grain friction angle, tan δ = |F_T| / |F_N| of the direct DEM force (the
    /// reciprocal ratio of eq. 6.1), in degrees.
    pub fn wall_friction_deg(&self) -> Option<f64> {
        self.dem
            .map(|d| d.f_t.mean.abs().atan2(d.f_n.mean.abs()).to_degrees())
    }
}

impl ForceSummary {
    /// The forces of a solve of `run`: ESPM per window, and the direct DEM force per window
    /// when every window has one.
    pub fn of(run: &BinnedRun, solved: &Solved, alpha_deg: f64) -> ForceSummary {
        let espm: Vec<[f64; 2]> = solved
            .result
            .kinetics
            .iter()
            .map(|k| [k.force.per_width.fx, k.force.per_width.fy])
            .collect();
        ForceSummary {
            windows: espm.len(),
            espm: Forces::from_windows(&espm, alpha_deg),
            dem: Self::dem_of(run, alpha_deg),
        }
    }

    /// The direct DEM force of `run` over its windows, when every window has one.
    pub fn dem_of(run: &BinnedRun, alpha_deg: f64) -> Option<Forces> {
        let dem: Option<Vec<[f64; 2]>> = run.dem.iter().map(|d| d.map(|d| [d.fx, d.fy])).collect();
        dem.filter(|d| !d.is_empty())
            .map(|d| Forces::from_windows(&d, alpha_deg))
    }
}

/// Which frames are averaged, and in how many windows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Averaging {
    /// Developing-flow windows (15 large diameters of travel each) instead of one.
    pub developing: bool,
    /// Frames before this time are left out; `None`: the pipeline's start-up rule
    /// ([`default_from_time`]: the first half of the travel, less one dump interval).
    pub from_time: Option<f64>,
}

impl Default for Averaging {
    fn default() -> Self {
        Averaging {
            developing: true,
            from_time: None,
        }
    }
}

impl Averaging {
    /// The time from which frames of a run of `scene` are averaged.
    pub fn from_time(&self, scene: &Scene) -> f64 {
        self.from_time.unwrap_or_else(|| default_from_time(scene))
    }

    /// How a run of `scene` is binned on a grid of spacing `h`.
    pub fn collect_settings(&self, scene: &Scene, h: f64) -> CollectSettings {
        CollectSettings {
            h,
            source: VelocitySource::Displacement,
            developing: self.developing,
            region: None,
            from_time: Some(self.from_time(scene)),
        }
    }
}

/// Solves `run` with `scene`'s `[espm]` settings (and the method's default choices), with its
/// forces summarised.
pub fn solve(run: &BinnedRun, scene: &Scene) -> anyhow::Result<(Solved, ForceSummary)> {
    let solved = run.solve(scene, Default::default())?;
    let forces = ForceSummary::of(run, &solved, scene.plough.angle_deg);
    Ok((solved, forces))
}

/// Reads and bins the dumps of `dir` on a grid of spacing `h`.
pub fn open(dir: &Path, scene: &Scene, h: f64, avg: &Averaging) -> anyhow::Result<BinnedRun> {
    BinnedRun::open(&DumpInput::dir(dir), scene, &avg.collect_settings(scene, h))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forces_in_face_axes_and_their_spread() {
        // α = 90°: n̂ = (1, 0), t̂ = (0, 1)
        let f = Forces::from_windows(&[[-2.0, 1.0], [-4.0, 3.0]], 90.0);
        assert!((f.fx.mean + 3.0).abs() < 1e-12 && (f.fx.spread - 2f64.sqrt()).abs() < 1e-12);
        assert!((f.f_n.mean + 3.0).abs() < 1e-12);
        assert!((f.f_t.mean - 2.0).abs() < 1e-12);
        let s = ForceSummary {
            windows: 2,
            espm: f,
            dem: Some(f),
        };
        // tan ψ = 3 / 2 and its reciprocal
        assert!((s.psi_eq61_deg().unwrap() - 1.5f64.atan().to_degrees()).abs() < 1e-12);
        assert!((s.psi_eq61_deg().unwrap() + s.wall_friction_deg().unwrap() - 90.0).abs() < 1e-9);
    }

    #[test]
    fn the_start_up_is_half_the_travel_unless_given() {
        let s = crate::scene::Scene::default();
        let a = Averaging::default();
        // half of the travel, less one dump interval (v_c dt dump_every), at v_c
        let frame = s.plough.speed * s.dt * s.dem.dump_every as f64;
        let t0 = (0.5 * s.dem.travel - frame) / s.plough.speed;
        assert!((a.from_time(&s) - t0).abs() < 1e-12);
        assert_eq!(a.collect_settings(&s, 0.5).from_time, Some(a.from_time(&s)));
        // a second half of two 15-diameter windows holds both
        let mut two = s.clone();
        two.dem.travel = 2.0 * 30.0 * two.large_diameter();
        let t_end = two.dem.travel / two.plough.speed;
        let window = 15.0 * two.large_diameter() / two.plough.speed;
        let w = crate::grid::bin::Windows::developing(a.from_time(&two), t_end, window).unwrap();
        assert_eq!(w.count, 2);
        let given = Averaging {
            developing: true,
            from_time: Some(0.5),
        };
        assert_eq!(given.from_time(&s), 0.5);
    }

    #[test]
    fn one_window_has_no_spread() {
        assert_eq!(
            Stat::of(&[5.0]),
            Stat {
                mean: 5.0,
                spread: 0.0
            }
        );
    }
}
