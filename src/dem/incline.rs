//! Steady flow down an inclined plane (the paper's Appendix B; Silbert et al. 2001's L2
//! geometry in 2D): grains poured onto a rough base of fixed discs, x periodic, gravity
//! g (sin θ, −cos θ) in the frame of the base, run up to a steady flow, then dumped.
//!
//! Inputs: a scene with `dem.incline_deg > 0` and `dem.periodic = true` (`dem.bed_length` is
//! the period l, `dem.bed_height` sizes the pour: the flow's thickness h, `dem.base_roughness`
//! the base, `dem.settle_time` the run-up, `dem.sample_time` the dumped period). Outputs: a
//! dump directory like the plough's (`output.rs`, box flags `pp fm pp`, base discs of type
//! `grains.wall_types[0]`; time and steps count from the start of the dumped period),
//! `kinetic_energy.txt` (time since the pour, kinetic energy per grain) and an
//! [`InclineReport`].
//!
//! Steadiness: the kinetic energy E(t) is probed every 0.1 time units. After the run-up, and
//! then after each further window W = `settle_time`/4 (at most until 3 × `settle_time`), the
//! least-squares slope s of E over the last window gives the drift |s| W / Ē; the flow is
//! steady when the drift is below [`STEADY_DRIFT`]. A flow still drifting at the end is
//! dumped anyway, with a warning.

use super::DemError;
use super::bed::{self, rough_base};
use super::output;
use super::run::{RunOptions, StageStats, check_scene};
use super::system::System;
use crate::scene::Scene;
use std::path::Path;
use std::time::Instant;

/// The embedded inclined-plane scene's TOML text (`incline_scene.toml`).
pub const INCLINE_SCENE: &str = include_str!("incline_scene.toml");

/// The embedded inclined-plane scene: θ = 22°, l = 20 d, h ≈ 20 d, a rough base.
pub fn incline_scene() -> Scene {
    Scene::parse(INCLINE_SCENE, "incline_scene.toml").expect("the embedded incline scene is valid")
}

/// Largest relative kinetic-energy drift over one window of a steady flow.
pub const STEADY_DRIFT: f64 = 0.05;
/// Time between kinetic-energy probes.
const PROBE_TIME: f64 = 0.1;

/// How steady the flow was when dumping began.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Steadiness {
    /// Run-up time before dumping.
    pub run_up: f64,
    /// Window length W of the test.
    pub window: f64,
    /// |slope| W / mean of the kinetic energy over the last window.
    pub drift: f64,
    /// Mean kinetic energy per grain over the last window.
    pub kinetic: f64,
    pub steady: bool,
}

/// What an inclined-plane run did.
#[derive(Debug, Clone)]
pub struct InclineReport {
    pub grains: usize,
    pub base_discs: usize,
    pub run_up: StageStats,
    pub sample: StageStats,
    pub steadiness: Steadiness,
    pub frames: usize,
    pub warnings: Vec<String>,
}

/// Refuses scenes that are not an inclined plane.
fn check(scene: &Scene) -> Result<(), DemError> {
    let d = &scene.dem;
    let bad = |key: &str, message: &str| DemError::Setting {
        key: key.into(),
        message: message.into(),
    };
    if d.incline_deg <= 0.0 {
        return Err(bad(
            "dem.incline_deg",
            "is 0: the inclined plane needs θ > 0",
        ));
    }
    if !d.periodic {
        return Err(bad(
            "dem.periodic",
            "is false: the inclined plane is periodic in x",
        ));
    }
    Ok(())
}

/// A kinetic-energy history, one probe per [`PROBE_TIME`].
#[derive(Debug, Default)]
struct EnergyLog {
    t: Vec<f64>,
    e: Vec<f64>,
}

impl EnergyLog {
    /// The drift and mean over the probes of the last `window`.
    fn drift(&self, window: f64) -> (f64, f64) {
        let t_end = self.t.last().copied().unwrap_or(0.0);
        let from = self.t.partition_point(|&t| t < t_end - window);
        let (t, e) = (&self.t[from..], &self.e[from..]);
        let n = t.len() as f64;
        if n < 3.0 {
            return (f64::INFINITY, e.last().copied().unwrap_or(0.0));
        }
        let (mt, me) = (t.iter().sum::<f64>() / n, e.iter().sum::<f64>() / n);
        let sxy: f64 = t.iter().zip(e).map(|(a, b)| (a - mt) * (b - me)).sum();
        let sxx: f64 = t.iter().map(|a| (a - mt).powi(2)).sum();
        let slope = sxy / sxx;
        ((slope * window / me).abs(), me)
    }

    fn text(&self) -> String {
        let mut s = String::from("# kinetic energy per grain during the run-up\n# time energy\n");
        for (t, e) in self.t.iter().zip(&self.e) {
            s.push_str(&format!("{t} {e}\n"));
        }
        s
    }
}

/// Runs the inclined-plane flow into `dumpdir`.
pub fn run_incline(
    scene: &Scene,
    dumpdir: &Path,
    opts: &RunOptions,
) -> Result<InclineReport, DemError> {
    check(scene)?;
    let mut warnings = check_scene(scene);
    std::fs::create_dir_all(dumpdir).map_err(|e| DemError::io(dumpdir, e))?;
    let grains = bed::pour(scene);
    let first_id = grains.len() as u64 + 1;
    let base = rough_base(scene, first_id)?;
    let bodies: Vec<_> = grains.iter().chain(&base).cloned().collect();
    let t0 = Instant::now();
    let mut sys = System::new(bed::config(scene), &bodies)?;
    let (steadiness, log) = run_up(scene, &mut sys, grains.len(), opts)?;
    let at_rest = 1e-3 * scene.gravity * scene.large_diameter() * bed::grain_mass_mean(scene);
    if steadiness.kinetic < at_rest {
        warnings.push(format!(
            "the flow has stopped: kinetic energy {:.3e} per grain after a run-up of {:.1} \
             (the layer is too thin or the incline too shallow for a steady flow)",
            steadiness.kinetic, steadiness.run_up
        ));
    } else if !steadiness.steady {
        warnings.push(format!(
            "the flow is not steady after a run-up of {:.1}: its kinetic energy drifts by \
             {:.1}% over the last {:.1} time units (steady: below {:.0}%)",
            steadiness.run_up,
            100.0 * steadiness.drift,
            steadiness.window,
            100.0 * STEADY_DRIFT
        ));
    }
    let run_up_stats = StageStats {
        particles: sys.len(),
        steps: sys.step_count(),
        wall: t0.elapsed(),
    };
    bed::write_atomically(&dumpdir.join("kinetic_energy.txt"), log.text().as_bytes())?;
    bed::write_atomically(&dumpdir.join("scene.toml"), scene.to_toml().as_bytes())?;
    let t1 = Instant::now();
    let steps = (scene.dem.sample_time / scene.dt).round() as u64;
    let frames = sample(scene, &mut sys, steps, dumpdir, opts)?;
    Ok(InclineReport {
        grains: grains.len(),
        base_discs: base.len(),
        run_up: run_up_stats,
        sample: StageStats {
            particles: sys.len(),
            steps,
            wall: t1.elapsed(),
        },
        steadiness,
        frames,
        warnings,
    })
}

/// Runs for `settle_time`, then window by window until the kinetic energy is steady (at most
/// 3 × `settle_time`).
fn run_up(
    scene: &Scene,
    sys: &mut System,
    grains: usize,
    opts: &RunOptions,
) -> Result<(Steadiness, EnergyLog), DemError> {
    let dt = scene.dt;
    let probe = ((PROBE_TIME / dt).round() as u64).max(1);
    let settle = scene.dem.settle_time;
    let window = settle / 4.0;
    let max_steps = (3.0 * settle / dt).round() as u64;
    let mut target = (settle / dt).round() as u64;
    let bar = super::run::bar(opts, max_steps, "run-up");
    let mut log = EnergyLog::default();
    loop {
        while sys.step_count() < target {
            let n = probe.min(target - sys.step_count());
            sys.run(n)?;
            log.t.push(sys.time());
            log.e.push(sys.energy().kinetic / grains as f64);
            bar.set_position(sys.step_count());
        }
        let (drift, kinetic) = log.drift(window);
        let steady = drift < STEADY_DRIFT;
        if steady || target >= max_steps {
            bar.finish_and_clear();
            let s = Steadiness {
                run_up: sys.time(),
                window,
                drift,
                kinetic,
                steady,
            };
            return Ok((s, log));
        }
        target = (target + (window / dt).round() as u64).min(max_steps);
    }
}

/// Dumps `steps` steps of the flow, a frame every `dem.dump_every` steps (and at the start),
/// steps counted from the start of the sample. Returns the number of frames.
fn sample(
    scene: &Scene,
    sys: &mut System,
    steps: u64,
    dumpdir: &Path,
    opts: &RunOptions,
) -> Result<usize, DemError> {
    let every = scene.dem.dump_every;
    let n0 = sys.step_count();
    let bar = super::run::bar(opts, steps, "sampling");
    let mut frames = 0;
    loop {
        let n = sys.step_count() - n0;
        if n.is_multiple_of(every) {
            output::write_dump(dumpdir, &output::frame(sys, n, scene.dem.bed_length))?;
            frames += 1;
            bar.set_position(n);
        }
        if n >= steps {
            break;
        }
        sys.step()?;
    }
    bar.finish_and_clear();
    Ok(frames)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linear_energy_drifts_by_its_slope_and_a_constant_not() {
        let mut log = EnergyLog::default();
        for k in 0..100 {
            log.t.push(k as f64 * 0.1);
            log.e.push(10.0 + 0.1 * k as f64 * 0.1);
        }
        let (drift, mean) = log.drift(5.0);
        // probes from t = 4.9 (or 5.0, by rounding) to 9.9
        assert!((mean - 10.74).abs() < 0.006, "{mean}");
        assert!((drift - 0.1 * 5.0 / mean).abs() < 1e-9, "{drift}");
        log.e.iter_mut().for_each(|e| *e = 3.0);
        assert_eq!(log.drift(5.0).0, 0.0);
    }

    #[test]
    fn a_plough_scene_is_not_an_incline() {
        let scene = Scene::parse("[dem]\nperiodic = true\n", "x").unwrap();
        let dir = tempfile::tempdir().unwrap();
        match run_incline(&scene, dir.path(), &RunOptions::default()) {
            Err(DemError::Setting { key, .. }) => assert_eq!(key, "dem.incline_deg"),
            other => panic!("{other:?}"),
        }
    }
}
