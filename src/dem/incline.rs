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
//! then after each further window W = `settle_time`/2 (at most until 4 × `settle_time`), the
//! means of E over the last two windows give the drift |Ē_last − Ē_previous| / Ē_last; the
//! flow is steady when the drift is below [`STEADY_DRIFT`]. (Means over whole windows, not a
//! fitted slope: a small flow's kinetic energy fluctuates by ±10% on a time scale of a few
//! units, which makes slopes over one window noisy.) A flow still dilating near its surface
//! shows a mean normal-velocity gradient that ESPM reads as D_yy ≠ 0. A flow still drifting at the end is
//! dumped anyway, with a warning.

use super::DemError;
use super::bed::{self, rough_base};
use super::run::{RunOptions, StageStats, check_scene};
use super::system::System;
use crate::scene::Scene;
use crate::util::fs::write_atomic;
use std::path::Path;
use std::time::Instant;

/// The embedded inclined-plane scene's TOML text (`incline_scene.toml`).
pub const INCLINE_SCENE: &str = include_str!("incline_scene.toml");

/// The embedded inclined-plane scene: θ = 22°, l = 20 d, h ≈ 20 d, a rough base.
pub fn incline_scene() -> Scene {
    Scene::parse(INCLINE_SCENE, "incline_scene.toml").expect("the embedded incline scene is valid")
}

/// The embedded scene cut down for checks that must be quick: x periodic over 10 large
/// diameters, about 10 thick, soft grains (k_n = 5e4, k_t = 2/7 k_n, so that Δt = 5e-4
/// resolves contacts), a run-up of 40 and a dumped period of 10 (a frame every 0.05).
pub fn small_incline_scene() -> Scene {
    let mut s = incline_scene();
    s.dt = 5.0e-4;
    s.grains.kn = 5.0e4;
    s.grains.kt = 5.0e4 * 2.0 / 7.0;
    s.dem.bed_length = 10.0;
    s.dem.bed_height = 10.0;
    s.dem.settle_time = 40.0;
    s.dem.sample_time = 10.0;
    s.dem.dump_every = 100;
    s
}

/// Largest relative kinetic-energy drift over one window of a steady flow.
pub const STEADY_DRIFT: f64 = 0.03;
/// Calls of `run_incline`'s observer per dump interval: the DEM's instantaneous stresses
/// fluctuate on the collision time, far shorter than a dump interval, so that their time
/// average needs more samples than the frames.
pub const PROBES_PER_FRAME: u64 = 10;
/// Time between kinetic-energy probes.
const PROBE_TIME: f64 = 0.1;

/// How steady the flow was when dumping began.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Steadiness {
    /// Run-up time before dumping.
    pub run_up: f64,
    /// Window length W of the test.
    pub window: f64,
    /// |Ē_last − Ē_previous| / Ē_last over the last two windows.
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
    /// The drift and the mean of the last of two consecutive windows of length `window`
    /// ending at the last probe (an infinite drift before two windows have passed).
    fn drift(&self, window: f64) -> (f64, f64) {
        let t_end = self.t.last().copied().unwrap_or(0.0);
        let mean_from = |t0: f64, t1: f64| {
            let (a, b) = (
                self.t.partition_point(|&t| t <= t0),
                self.t.partition_point(|&t| t <= t1),
            );
            let v = &self.e[a..b];
            (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
        };
        let last = mean_from(t_end - window, t_end);
        let prev = mean_from(t_end - 2.0 * window, t_end - window);
        match (last, prev) {
            (Some(l), Some(p)) if t_end >= 2.0 * window - 1e-9 => {
                ((l - p).abs() / l.abs().max(f64::MIN_POSITIVE), l)
            }
            _ => (f64::INFINITY, last.unwrap_or(0.0)),
        }
    }

    fn text(&self) -> String {
        let mut s = String::from("# kinetic energy per grain during the run-up\n# time energy\n");
        for (t, e) in self.t.iter().zip(&self.e) {
            s.push_str(&format!("{t} {e}\n"));
        }
        s
    }
}

/// Runs the inclined-plane flow into `dumpdir`, calling `each` with the system
/// [`PROBES_PER_FRAME`] times per dump interval of the dumped period (e.g. to gather the DEM's
/// own stresses, `inclined::layers`).
pub fn run_incline(
    scene: &Scene,
    dumpdir: &Path,
    opts: &RunOptions,
    each: impl FnMut(&System),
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
            "the flow is not steady after a run-up of {:.1}: the mean kinetic energy of the \
             last {:.1} time units differs by {:.1}% from the {:.1} before (steady: below {:.0}%)",
            steadiness.run_up,
            steadiness.window,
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
    write_atomic(&dumpdir.join("kinetic_energy.txt"), log.text().as_bytes())?;
    write_atomic(&dumpdir.join("scene.toml"), scene.to_toml().as_bytes())?;
    let t1 = Instant::now();
    let steps = (scene.dem.sample_time / scene.dt).round() as u64;
    let frames = sample(scene, &mut sys, steps, dumpdir, opts, each)?;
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
/// 4 × `settle_time`).
fn run_up(
    scene: &Scene,
    sys: &mut System,
    grains: usize,
    opts: &RunOptions,
) -> Result<(Steadiness, EnergyLog), DemError> {
    let dt = scene.dt;
    let probe = ((PROBE_TIME / dt).round() as u64).max(1);
    let settle = scene.dem.settle_time;
    let window = settle / 2.0;
    let max_steps = (4.0 * settle / dt).round() as u64;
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
/// steps counted from the start of the sample; `each` is called [`PROBES_PER_FRAME`] times per
/// frame interval (at every frame and evenly between). Returns the number of frames.
fn sample(
    scene: &Scene,
    sys: &mut System,
    steps: u64,
    dumpdir: &Path,
    opts: &RunOptions,
    mut each: impl FnMut(&System),
) -> Result<usize, DemError> {
    let bar = super::run::bar(opts, steps, "sampling");
    let origin = sys.step_count();
    let every = scene.dem.dump_every;
    let stride = (every / PROBES_PER_FRAME).max(1);
    let mut frames = 0;
    loop {
        let n = sys.step_count() - origin;
        if n.is_multiple_of(every) {
            let frame = super::output::frame(sys, n, scene.dem.bed_length);
            super::output::write_dump(dumpdir, &frame)?;
            frames += 1;
            bar.set_position(n);
        }
        if n.is_multiple_of(stride) {
            each(sys);
        }
        if n >= steps {
            break;
        }
        let next = ((n / stride + 1) * stride)
            .min((n / every + 1) * every)
            .min(steps);
        sys.run(next - n)?;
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
        for k in 1..=100 {
            log.t.push(k as f64 * 0.1);
            log.e.push(10.0 + 0.1 * k as f64 * 0.1);
        }
        // windows (5, 10] and (0, 5]: means 10.755 and 10.255
        let (drift, mean) = log.drift(5.0);
        assert!((mean - 10.755).abs() < 1e-9, "{mean}");
        assert!((drift - 0.5 / 10.755).abs() < 1e-9, "{drift}");
        assert_eq!(log.drift(6.0).0, f64::INFINITY);
        log.e.iter_mut().for_each(|e| *e = 3.0);
        assert_eq!(log.drift(5.0), (0.0, 3.0));
    }

    #[test]
    fn the_incline_scene_round_trips_and_fits_its_time_step() {
        let s = incline_scene();
        assert!(s.dem.periodic && s.dem.incline_deg == 22.0 && s.dem.base_roughness == 1.0);
        // φ is "measured" (NaN in memory, so the scenes are compared as text)
        assert!(s.espm.phi_measured());
        let back = Scene::parse(&s.to_toml(), "round trip").unwrap();
        assert!(back.espm.phi_measured());
        assert_eq!(s.to_toml(), back.to_toml());
        assert!(check_scene(&s).is_empty(), "{:?}", check_scene(&s));
        // the dump interval: the fastest grains (u ≈ 10) move less than the small diameter
        assert!(10.0 * s.dt * (s.dem.dump_every as f64) < 0.7);
    }

    #[test]
    fn a_plough_scene_is_not_an_incline() {
        let scene = Scene::parse("[dem]\nperiodic = true\n", "x").unwrap();
        let dir = tempfile::tempdir().unwrap();
        match run_incline(&scene, dir.path(), &RunOptions::default(), |_| {}) {
            Err(DemError::Setting { key, .. }) => assert_eq!(key, "dem.incline_deg"),
            other => panic!("{other:?}"),
        }
    }
}
