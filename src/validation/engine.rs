//! The LIGGGHTS runs of the table, kept beside the built-in DEM's in the run store:
//! `STORE/runs/liggghts-NAME-KEY/` (NAME-KEY as the store names the scene's built-in run), made
//! by `bridge::simulate` on one rank and reused while its `engine.json` records the same scene
//! without `[espm]` (`studies::runs::dem_text`). The deck pours and settles its own bed, so
//! every run pays for one; its CPU seconds are the engine process's (`getrusage` of the
//! children), split between settling and ploughing by the stages' wall times.

use super::cases::RunCost;
use crate::bridge::simulate;
use crate::deck::Engine;
use crate::reproduce::runs::Store;
use crate::scene::Scene;
use crate::studies::runs::dem_text;
use anyhow::Context;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

#[derive(Serialize, Deserialize)]
struct Record {
    scene: String,
    cost: RunCost,
}

/// CPU seconds (user + system) of this process's finished children.
fn children_cpu() -> f64 {
    // SAFETY: getrusage writes into the zeroed struct it is given and reads nothing else.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut u) } != 0 {
        return f64::NAN;
    }
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(u.ru_utime) + t(u.ru_stime)
}

/// The directory of `scene`'s LIGGGHTS run in `store`.
pub fn dir(store: &Store, scene: &Scene) -> PathBuf {
    let built = store.dir(scene);
    let name = built
        .file_name()
        .map_or_else(String::new, |n| n.to_string_lossy().to_string());
    built.with_file_name(format!("liggghts-{name}"))
}

/// The earlier complete run in `dir` of the same scene, if any.
fn earlier(dir: &Path, scene: &Scene) -> Option<RunCost> {
    let text = std::fs::read_to_string(dir.join("engine.json")).ok()?;
    let r: Record = serde_json::from_str(&text).ok()?;
    (r.scene == dem_text(scene)).then_some(r.cost)
}

/// `scene` run on LIGGGHTS (or the earlier run reused): its dump directory and cost.
pub fn ensure(store: &Store, scene: &Scene) -> anyhow::Result<(PathBuf, RunCost)> {
    let dir = dir(store, scene);
    if let Some(cost) = earlier(&dir, scene) {
        return Ok((dir, cost));
    }
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    eprintln!("LIGGGHTS run {}", dir.display());
    let c0 = children_cpu();
    let report = simulate(scene, &dir, Engine::Liggghts, 1)
        .with_context(|| format!("LIGGGHTS run into {}", dir.display()))?;
    let cpu = children_cpu() - c0;
    let settle_wall = report.settle.map_or(0.0, |s| s.wall_seconds);
    let wall = settle_wall + report.plough.wall_seconds;
    let settle_cpu = if wall > 0.0 {
        cpu * settle_wall / wall
    } else {
        0.0
    };
    let cost = RunCost {
        plough_cpu: cpu - settle_cpu,
        settle_cpu,
    };
    let record = Record {
        scene: dem_text(scene),
        cost,
    };
    crate::util::fs::write_atomic(
        &dir.join("engine.json"),
        serde_json::to_string_pretty(&record)?.as_bytes(),
    )?;
    Ok((dir, cost))
}
