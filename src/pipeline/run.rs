//! `espm-post DUMPDIR`: plan → dumps → binned field → outputs, with a printed summary.

use super::binned::{BinnedRun, DumpInput, Solved};
use super::collect::{CollectSettings, Collected};
use super::post::{Choices, PostResult};
use super::report::ForcesReport;
use super::{timeseries, velocity_csv};
use crate::scene::Scene;
use crate::util::fs::OutputSet;
use anyhow::Context;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Instant;

/// A validated run: everything is checked before the first dump is read.
#[derive(Debug, Clone)]
pub struct Plan {
    pub input: DumpInput,
    pub out: PathBuf,
    pub scene: Scene,
    pub collect: CollectSettings,
    pub profile_y: Option<f64>,
    pub choices: Choices,
    /// Also run the force with each open choice moved (`forces.json` `sensitivity`, tornado).
    pub sensitivity: bool,
    /// Also write field maps (PNG and SVG).
    pub plots: bool,
}

impl Plan {
    /// The plan for a dump directory with the scene's settings: one steady window from
    /// `from_time` on, eq. 4.1 velocities, outputs in `DIR/espm`, no extras.
    pub fn steady(dir: &Path, scene: &Scene, from_time: f64) -> Plan {
        Plan {
            out: dir.join("espm"),
            input: DumpInput::dir(dir),
            scene: scene.clone(),
            collect: CollectSettings {
                h: scene.espm.grid,
                source: crate::kinematics::samples::VelocitySource::Displacement,
                developing: false,
                region: None,
                from_time: Some(from_time),
            },
            profile_y: None,
            choices: Choices::default(),
            sensitivity: false,
            plots: false,
        }
    }
}

/// The one start-up rule: frames before the scene's steady window (`dem.window`, in plough
/// travel) are left out; without a window, those before the plough has covered the first half
/// of its travel (`dem.travel` at `plough.speed`), less one dump interval. The heap in front
/// of the plough grows over the first part of a run and the force with it (about 20 units of
/// the demo's 40). Half the travel always leaves out part of a run and never all of it,
/// whatever its length or grain size; the dump interval more keeps the frame before the
/// halfway point, so that frame pairs (eq. 4.1) cover the whole second half and a second half
/// of two 15-diameter windows holds two whole developing-flow windows. `demo`, the studies
/// and `crosscheck`, which run their own DEM, use it unless `--from-time T` is given;
/// `espm-post DUMPDIR` leaves nothing out unless `--from-time T` is given (dumps from
/// elsewhere need not start with the plough's travel).
pub fn default_from_time(scene: &Scene) -> f64 {
    if let Some([from, _]) = scene.dem.travel_window() {
        return from / scene.plough.speed;
    }
    let frame = scene.plough.speed * scene.dt * scene.dem.dump_every as f64;
    (0.5 * scene.dem.travel - frame).max(0.0) / scene.plough.speed
}

/// What a run did, for the printed summary.
#[derive(Debug, Clone)]
pub struct Report {
    /// Grains in the first frame binned, and the velocity samples binned.
    pub grains: usize,
    pub samples: u64,
    pub megabytes: f64,
    /// Wall time of reading, pairing and binning the dumps, of the ESPM solve (smoothing to
    /// forces, without the writing of outputs), and of the whole run.
    pub collect_seconds: f64,
    pub solve_seconds: f64,
    pub seconds: f64,
    /// Files of the directory that are not the dump read.
    pub skipped: Vec<String>,
    pub outputs: Vec<PathBuf>,
    /// The content of `forces.json`: forces, time window, frames, warnings.
    pub forces: ForcesReport,
    /// Kinematics and kinetics of every window.
    pub result: PostResult,
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "frames {}, grains {}, windows {}, samples {}",
            self.forces.provenance.frames,
            self.grains,
            self.result.kinetics.len(),
            self.samples
        )?;
        writeln!(
            f,
            "read {:.1} MB in {:.3} s ({:.0} MB/s); solve {:.3} s; whole run {:.3} s",
            self.megabytes,
            self.collect_seconds,
            self.megabytes / self.collect_seconds.max(1e-9),
            self.solve_seconds,
            self.seconds
        )?;
        for s in &self.skipped {
            writeln!(f, "skipped: {s}")?;
        }
        // The time window, the forces, then every warning (the reader's and binning's too).
        write!(f, "{}", self.forces)?;
        for o in &self.outputs {
            writeln!(f, "wrote {}", o.display())?;
        }
        Ok(())
    }
}

/// Runs the pipeline on a dump directory.
pub fn run_dumps(plan: &Plan) -> anyhow::Result<Report> {
    let started = Instant::now();
    let run = BinnedRun::open(&plan.input, &plan.scene, &plan.collect)?;
    let collect_seconds = started.elapsed().as_secs_f64();
    // Every file goes into one set, swapped into OUT whole at the end (or not at all).
    let set = OutputSet::begin(&plan.out)?;
    // velocity.csv (the binned field) is written from the end of the smoothing on, beside
    // the kinematics, the kinetics and the other outputs.
    let velocity = OnceLock::new();
    let solved = rayon::scope(|s| {
        solve_and_write(&set, plan, &run, || {
            s.spawn(|_| {
                let _ = velocity.set(write_velocity(&set, &run.collected));
            })
        })
    });
    let (solved, files) = solved?;
    let mut outputs = velocity
        .into_inner()
        .context("velocity.csv was not written")??;
    outputs.extend(files);
    set.commit()?;
    Ok(Report {
        grains: run.collected.grains,
        samples: run.collected.samples,
        megabytes: run.series.bytes() as f64 / 1e6,
        collect_seconds,
        solve_seconds: solved.cost.wall,
        seconds: started.elapsed().as_secs_f64(),
        skipped: skipped(&run, &plan.scene),
        outputs,
        forces: solved.report,
        result: solved.result,
    })
}

/// The ESPM solve of the binned run (`smoothed` called once its velocity is smoothed,
/// [`BinnedRun::solve_with`]), `forces.json` (with the sensitivity study when asked) and the
/// field files; returns the solve and the files' final paths.
fn solve_and_write(
    set: &OutputSet,
    plan: &Plan,
    run: &BinnedRun,
    smoothed: impl FnOnce(),
) -> anyhow::Result<(Solved, Vec<PathBuf>)> {
    let mut solved = run.solve_with(&plan.scene, plan.choices, smoothed)?;
    let mut files = Vec::new();
    if plan.sensitivity {
        let v = super::sensitivity::variants(plan, run, &solved);
        files.extend(super::sensitivity::tornado(set.dir(), &v)?);
        solved.report.sensitivity = Some(v);
    }
    if plan.plots {
        files.extend(super::plots::field_maps(
            set.dir(),
            &solved.result,
            &plan.scene,
        )?);
    }
    files.extend(write_timeseries(set, plan, run, &solved)?);
    let mut files: Vec<PathBuf> = files.iter().map(|p| set.final_path(p)).collect();
    files.extend(super::post::write_outputs(
        set,
        &solved.result,
        &solved.report,
        &plan.scene,
        plan.profile_y,
    )?);
    Ok((solved, files))
}

/// `forces_timeseries.csv` and, with `--plots`, its charts (paths in the set's stage).
fn write_timeseries(
    set: &OutputSet,
    plan: &Plan,
    run: &BinnedRun,
    solved: &Solved,
) -> anyhow::Result<Vec<PathBuf>> {
    let engine = timeseries::read_engine_force(&run.input.dir, plan.scene.dt)?;
    let plough = &run.collected.plough;
    let windows = &run.collected.field.windows;
    let espm: Vec<_> = solved
        .result
        .kinetics
        .iter()
        .map(|k| k.force.per_width)
        .collect();
    let csv = timeseries::render(plough, windows, &espm, engine.as_ref())?;
    let mut files = vec![set.write("forces_timeseries.csv", csv.as_bytes())?];
    if plan.plots {
        let stem = set.dir().join("plots").join("forces_timeseries");
        std::fs::create_dir_all(set.dir().join("plots"))?;
        files.extend(timeseries::plot(
            &stem,
            plough,
            windows,
            &espm,
            engine.as_ref(),
        )?);
    }
    Ok(files)
}

/// The families of the dump directory that were not read: those the atom-dump reader
/// skipped, less the plough's contact lists (read for the DEM force by side) and the
/// engine's force history (read by [`write_timeseries`]).
fn skipped(run: &BinnedRun, scene: &Scene) -> Vec<String> {
    let engine = timeseries::read_engine_force(&run.input.dir, scene.dt)
        .ok()
        .flatten()
        .map(|e| e.path);
    let read: Vec<String> = run
        .contact_files
        .iter()
        .chain(&engine)
        .filter_map(|p| p.file_name())
        .map(|n| {
            format!(
                "{} (",
                crate::dump::family::family_name(&n.to_string_lossy())
            )
        })
        .collect();
    let skipped = run.series.skipped().iter();
    skipped
        .filter(|s| !read.iter().any(|r| s.starts_with(r.as_str())))
        .cloned()
        .collect()
}

/// `velocity.csv` (all windows pooled) and, for developing flow, one file per window.
fn write_velocity(set: &OutputSet, c: &Collected) -> anyhow::Result<Vec<PathBuf>> {
    let grid = &c.field.grid;
    let pooled = velocity_csv::pooled(&c.field.windows);
    let mut written = vec![set.write(
        "velocity.csv",
        velocity_csv::render(grid, &pooled).as_bytes(),
    )?];
    if c.field.windows.len() > 1 {
        for (k, w) in c.field.windows.iter().enumerate() {
            let name = format!("velocity_window{k}.csv");
            written.push(set.write(name, velocity_csv::render(grid, w).as_bytes())?);
        }
    }
    Ok(written.iter().map(|p| set.final_path(p)).collect())
}
