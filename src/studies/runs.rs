//! DEM runs of a study, each in its own directory `OUT/runs/LABEL/`, with the settled bed
//! reused from the bed cache (variants in speed or travel share one bed) and a complete
//! earlier run reused as it is: `run.json` records the scene it was run with and its cost, so
//! a study that was stopped picks up where it was. Runs are compared without their `[espm]`
//! table (post-processing settings do not change a DEM run), so a study that solves with
//! another φ or β reuses the same dumps.
//!
//! Inputs: a scene per run, [`RunOptions`]. Outputs: the dump directory (`dem::simulate`) and
//! `run.json` (`scene`, the TOML text run; `record`, a [`RunRecord`]). CPU seconds are the
//! process's (all threads) around `dem::simulate`; the settling part is apportioned by the
//! stages' wall times.

use super::cpu::{Cost, measure};
use crate::dem::{RunOptions, simulate};
use crate::scene::Scene;
use crate::util::fs::write_atomic;
use anyhow::Context;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What one DEM run of a study cost and did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    pub label: String,
    pub dir: PathBuf,
    pub grains: usize,
    pub frames: usize,
    /// The bed was poured and settled in this run (not taken from the cache).
    pub settled: bool,
    /// Process CPU and wall seconds of the whole `simulate` call.
    pub cost: Cost,
    /// CPU seconds of the settling stage (0 when the bed came from the cache).
    pub settle_cpu: f64,
    pub warnings: Vec<String>,
    /// Taken from an earlier complete run in the same directory (not written by this study
    /// run).
    #[serde(skip)]
    pub reused: bool,
}

#[derive(Serialize, Deserialize)]
struct RunFile {
    scene: String,
    record: RunRecord,
}

/// Files a run writes into its directory (a stale, incomplete run is cleared of these).
fn is_run_file(name: &str) -> bool {
    (name.starts_with("dump.") && name.ends_with(".txt"))
        || matches!(name, "plough_force.txt" | "scene.toml" | "run.json")
}

/// The scene's TOML with one fixed `[espm]` table, whatever the scene's: what a DEM run
/// depends on, and the key of the run stores. The fixed table is the `[espm]` default with
/// the method `paper`, the table the stores' keys were first made with, so that a change of
/// the default method (or of any `[espm]` default) does not orphan the runs already made.
pub fn dem_text(scene: &Scene) -> String {
    let mut s = scene.clone();
    s.espm = Scene::default().espm;
    s.espm.method = crate::scene::Method::Paper;
    s.to_toml()
}

/// The earlier complete run of `scene` in `dir`, if there is one (its `[espm]` may differ).
fn earlier(dir: &Path, scene: &Scene) -> Option<RunRecord> {
    let text = std::fs::read_to_string(dir.join("run.json")).ok()?;
    let file: RunFile = serde_json::from_str(&text).ok()?;
    let run = Scene::parse(&file.scene, "run.json").ok()?;
    (dem_text(&run) == dem_text(scene) && dir.join("plough_force.txt").exists()).then(|| {
        RunRecord {
            reused: true,
            dir: dir.to_path_buf(),
            ..file.record
        }
    })
}

/// Removes the files of an incomplete or different earlier run from `dir`.
fn clear(dir: &Path) -> anyhow::Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries {
        let e = e?;
        if is_run_file(&e.file_name().to_string_lossy()) {
            std::fs::remove_file(e.path())
                .with_context(|| format!("clearing {}", e.path().display()))?;
        }
    }
    Ok(())
}

/// Runs `scene` into `dir` with the built-in DEM, or reuses the complete earlier run there.
pub fn ensure_run(
    label: &str,
    scene: &Scene,
    dir: &Path,
    opts: &RunOptions,
) -> anyhow::Result<RunRecord> {
    if let Some(r) = earlier(dir, scene) {
        return Ok(r);
    }
    clear(dir)?;
    let (report, cost) = measure(|| simulate(scene, dir, opts));
    let report = report.with_context(|| format!("DEM run {label} into {}", dir.display()))?;
    let settle_cpu = report.settle.map_or(0.0, |s| {
        cost.cpu * s.wall.as_secs_f64() / report.total.wall.as_secs_f64().max(1e-12)
    });
    let record = RunRecord {
        label: label.to_string(),
        dir: dir.to_path_buf(),
        grains: report.grains,
        frames: report.frames,
        settled: report.settle.is_some(),
        cost,
        settle_cpu,
        warnings: report.warnings,
        reused: false,
    };
    let file = RunFile {
        scene: scene.to_toml(),
        record: record.clone(),
    };
    write_atomic(
        &dir.join("run.json"),
        serde_json::to_string_pretty(&file)?.as_bytes(),
    )?;
    Ok(record)
}

/// A line of progress on stderr when it is a terminal (the DEM draws its own bars).
pub fn announce(opts: &RunOptions, k: usize, n: usize, what: &str) {
    if opts.progress {
        eprintln!("[{}/{n}] {what}", k + 1);
    }
}

/// `OUT/runs/LABEL`.
pub fn run_dir(out: &Path, label: &str) -> PathBuf {
    out.join("runs").join(label)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The key ignores `[espm]`, the default method included: a run made before the default
    /// changed keeps its key.
    #[test]
    fn the_dem_text_ignores_the_espm_table_and_the_default_method() {
        let mut a = Scene::default();
        let mut b = Scene::default();
        b.espm.method = crate::scene::Method::Robust;
        b.espm.phi_deg = 33.0;
        assert_eq!(dem_text(&a), dem_text(&b));
        assert!(
            dem_text(&a).contains("method = \"paper\""),
            "{}",
            dem_text(&a)
        );
        a.grains.friction = 0.5;
        assert_ne!(dem_text(&a), dem_text(&b));
    }

    #[test]
    fn a_run_is_keyed_by_its_scene_without_espm() {
        let a = Scene::default();
        let mut b = a.clone();
        b.espm.phi_deg = 30.0;
        b.espm.beta = 0.1;
        assert_eq!(dem_text(&a), dem_text(&b));
        let mut c = a.clone();
        c.grains.friction = 0.07;
        assert_ne!(dem_text(&a), dem_text(&c));
    }
}
