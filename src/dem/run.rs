//! One `simulate` run: the settled bed (from the cache or poured), the plough inserted and
//! driven over `dem.travel`, dump frames every `dem.dump_every` steps, and the timings.
//!
//! Inputs: a validated scene, a dump directory, [`RunOptions`]. Outputs: the dump directory
//! (`output.rs`), a [`RunReport`] with per-stage particle-steps per second (LIGGGHTS' loop-time
//! measure: bodies × steps / wall seconds) and warnings (a timestep above a tenth of the
//! shortest collision time, a bed not at rest after settling).

use super::bed::{self, Bed};
use super::output::{self, ForceLog, Writer};
use super::plough;
use super::system::System;
use super::{DemError, law::ContactLaw};
use crate::dump::Frame;
use crate::scene::Scene;
use std::path::Path;
use std::time::{Duration, Instant};

/// Timing of one stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageStats {
    /// Bodies integrated or held (grains and plough discs).
    pub particles: usize,
    pub steps: u64,
    pub wall: Duration,
}

impl StageStats {
    /// Particle-steps per second.
    pub fn rate(&self) -> f64 {
        self.particles as f64 * self.steps as f64 / self.wall.as_secs_f64().max(1e-12)
    }

    /// `grains N, steps S, wall T s, P particle-steps/s`.
    pub fn summary(&self) -> String {
        format!(
            "grains {}, steps {}, wall {:.2} s, {:.3e} particle-steps/s",
            self.particles,
            self.steps,
            self.wall.as_secs_f64(),
            self.rate()
        )
    }
}

/// How to run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Draw progress bars (on a terminal).
    pub progress: bool,
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct RunReport {
    pub grains: usize,
    pub plough_discs: usize,
    /// Settling stage; `None` when the bed came from the cache.
    pub settle: Option<StageStats>,
    pub plough: StageStats,
    pub total: StageStats,
    pub frames: usize,
    pub bed_file: Option<std::path::PathBuf>,
    pub warnings: Vec<String>,
}

/// The shortest collision time of the scene: two of the smallest grains.
pub fn shortest_collision_time(scene: &Scene) -> f64 {
    let d = scene.small_diameter();
    let m = scene.grains.density * std::f64::consts::PI * d * d / 4.0;
    ContactLaw::from_grains(&scene.grains).collision_time(m / 2.0)
}

/// Warnings about the scene before running.
pub fn check_scene(scene: &Scene) -> Vec<String> {
    let tc = shortest_collision_time(scene);
    let mut w = Vec::new();
    if scene.dt > tc / 10.0 {
        w.push(format!(
            "dt = {} exceeds a tenth of the shortest collision time {:.4e} (two of the smallest \
             grains): contacts are under-resolved",
            scene.dt, tc
        ));
    }
    w
}

/// Runs the scene into `dumpdir`.
pub fn simulate(scene: &Scene, dumpdir: &Path, opts: &RunOptions) -> Result<RunReport, DemError> {
    let t0 = Instant::now();
    let d = &scene.dem;
    if d.periodic || d.incline_deg != 0.0 || d.base_roughness != 0.0 {
        return Err(DemError::Setting {
            key: "dem.incline_deg".into(),
            message: "the plough run has walls and a flat base; a periodic, inclined or \
                      rough-based scene is the inclined plane (`espm-post inclined --scene`)"
                .into(),
        });
    }
    let mut warnings = check_scene(scene);
    if scene.plough.speed <= 0.0 && scene.dem.travel > 0.0 {
        return Err(DemError::Setting {
            key: "plough.speed".into(),
            message: "is 0: the plough would never cover dem.travel".into(),
        });
    }
    std::fs::create_dir_all(dumpdir).map_err(|e| DemError::io(dumpdir, e))?;
    let (bed, settle, bed_file) = obtain_bed(scene, opts, &mut warnings)?;
    let surface = bed.surface(scene.large_diameter());
    let blade = plough::blade(scene, surface.height)?;
    let bodies = blade.insert(&bed.grains, scene);
    let discs = blade.discs.len();
    crate::util::fs::write_atomic(&dumpdir.join("scene.toml"), scene.to_toml().as_bytes())?;
    let steps = if scene.dem.travel > 0.0 {
        (scene.dem.travel / (scene.plough.speed * scene.dt)).round() as u64
    } else {
        0
    };
    let t1 = Instant::now();
    let mut sys = System::new(bed::config(scene), &bodies)?;
    let frames = plough_stage(scene, &mut sys, steps, dumpdir, opts)?;
    let plough = StageStats {
        particles: sys.len(),
        steps,
        wall: t1.elapsed(),
    };
    let settle_steps = settle.map_or(0, |s| s.steps);
    let total = StageStats {
        particles: sys.len(),
        steps: settle_steps + steps,
        wall: t0.elapsed(),
    };
    Ok(RunReport {
        grains: sys.len() - discs,
        plough_discs: discs,
        settle,
        plough,
        total,
        frames,
        bed_file,
        warnings,
    })
}

/// The settled bed: from the cache when a bed of the same settings is there, else poured,
/// settled and stored.
fn obtain_bed(
    scene: &Scene,
    opts: &RunOptions,
    warnings: &mut Vec<String>,
) -> Result<(Bed, Option<StageStats>, Option<std::path::PathBuf>), DemError> {
    let key = bed::bed_key(scene);
    let file = bed::cache_dir(&scene.dem.bed_cache).map(|d| bed::cache_file(&d, scene));
    if let Some(path) = file.as_ref().filter(|p| p.exists()) {
        match Bed::load(path, &key) {
            Ok(Some(b)) => return Ok((b, None, file)),
            Ok(None) => warnings.push(format!(
                "{}: another bed's key; poured anew",
                path.display()
            )),
            Err(e) => warnings.push(format!("{e}; poured anew")),
        }
    }
    let steps = (scene.dem.settle_time / scene.dt).round() as u64;
    let bar = bar(opts, steps, "settling");
    let (poured, stats) = bed::settle(scene, |s| bar.set_position(s))?;
    bar.finish_and_clear();
    let v_rest = 0.05 * (scene.gravity * scene.large_diameter()).sqrt();
    if poured.max_speed() > v_rest {
        warnings.push(format!(
            "after dem.settle_time = {} the fastest grain still moves at {:.3e} (> {:.3e}): \
             the bed may not have settled",
            scene.dem.settle_time,
            poured.max_speed(),
            v_rest
        ));
    }
    if let Some(path) = &file
        && let Err(e) = poured.save(path, &key)
    {
        warnings.push(format!("settled bed not cached: {e}"));
    }
    // The bed file holds these values exactly (round-trip formatting), so this run continues
    // as a later run from the stored bed will.
    Ok((poured, Some(stats), file))
}

pub(crate) fn bar(opts: &RunOptions, len: u64, what: &str) -> indicatif::ProgressBar {
    if opts.progress {
        crate::progress::bar(len, what)
    } else {
        indicatif::ProgressBar::hidden()
    }
}

/// Drives the plough for `steps` steps, writing a frame and a force row every
/// `dem.dump_every` steps (and at step 0). Returns the number of frames.
fn plough_stage(
    scene: &Scene,
    sys: &mut System,
    steps: u64,
    dumpdir: &Path,
    opts: &RunOptions,
) -> Result<usize, DemError> {
    let bar = bar(opts, steps, "ploughing");
    let mut log = ForceLog::new();
    let mut writer = Writer::new();
    let frames = run_dumping(
        scene,
        sys,
        steps,
        0,
        dumpdir,
        &bar,
        &mut writer,
        |sys, frame, w| {
            let (path, bytes) = output::contacts_file(dumpdir, sys, frame);
            w.write(path, bytes)?;
            log.push(frame.timestep, sys.time(), sys.driven_force())
        },
    )?;
    let (path, bytes) = log.file(dumpdir);
    writer.write(path, bytes)?;
    writer.finish()?;
    Ok(frames)
}

/// Runs `sys` to `steps` steps past step `origin`, handing a dump frame (timestep: steps
/// since `origin`) to `writer` every `dem.dump_every` steps and at the start, calling
/// `each(sys, frame, writer)` after each frame; returns the frames made.
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_dumping(
    scene: &Scene,
    sys: &mut System,
    steps: u64,
    origin: u64,
    dumpdir: &Path,
    bar: &indicatif::ProgressBar,
    writer: &mut Writer,
    mut each: impl FnMut(&System, &Frame, &mut Writer) -> Result<(), DemError>,
) -> Result<usize, DemError> {
    let every = scene.dem.dump_every;
    let mut frames = 0;
    loop {
        let n = sys.step_count() - origin;
        if n.is_multiple_of(every) {
            let frame = output::frame(sys, n, scene.dem.bed_length);
            let (path, bytes) = output::dump_file(dumpdir, &frame)?;
            writer.write(path, bytes)?;
            each(sys, &frame, writer)?;
            frames += 1;
            bar.set_position(n);
        }
        if n >= steps {
            break;
        }
        sys.run(((n / every + 1) * every).min(steps) - n)?;
    }
    bar.finish_and_clear();
    Ok(frames)
}
