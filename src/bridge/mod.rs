//! The bridge to the real engines: a scene run on LIGGGHTS or LAMMPS into a dump directory
//! ([`simulate`]), and the cross-check of an engine's run against the built-in DEM's
//! ([`compare`]: e_rel of eq. 4.5 on grids of different extent; [`report`]: the table and
//! `crosscheck.json`).
//!
//! [`simulate`] inputs: a validated [`Scene`], the dump directory, the [`Engine`] and the number
//! of MPI ranks. It writes the scene's deck into the directory ([`crate::deck::build`], with its
//! `scene.toml`, so that `espm-post DUMPDIR` reads it as it is), removes the dumps of an earlier
//! run there (files named like this deck's dumps only: a stale frame would join the new series),
//! runs the engine ([`run_engine`]: `mpirun -np N` when N > 1, one dump piece per rank), and
//! opens the dumps with the reader ([`DumpSeries`], which merges a frame's per-rank pieces), so
//! that an unreadable dump is an error here and not later. Output: an [`EngineReport`], whose
//! [`EngineReport::lines`] are the built-in engine's summary (`settling:`, `ploughing:`,
//! `total:` with grains, steps, wall time and particle-steps/s, from the engine's own
//! `Loop time` lines; then grains, plough atoms, frames and the directory).

pub mod compare;
pub mod report;

use crate::deck::run::{EngineRun, LogScan, Loop, RunError, run_engine};
use crate::deck::{self, DeckError, DeckOptions, Engine, Layout, Manifest};
use crate::dump::{DumpError, DumpSeries, ReadOptions};
use crate::scene::Scene;
use std::path::{Path, PathBuf};

/// An error of a bridge run.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    #[error(transparent)]
    Deck(#[from] DeckError),
    #[error(transparent)]
    Run(#[from] RunError),
    #[error("reading the engine's dumps: {0}")]
    Dump(#[from] DumpError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{screen}: the engine's output has no `Loop time` line for the ploughing run")]
    NoPloughLoop { screen: PathBuf },
}

/// One stage of an engine run, from its `Loop time` lines.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stage {
    /// Grains in the stage (its atoms less the plough's).
    pub grains: u64,
    pub steps: u64,
    /// Wall time, seconds.
    pub wall_seconds: f64,
    /// Σ steps × atoms / Σ wall time.
    pub particle_steps_per_second: f64,
}

impl Stage {
    /// The stage of some loops; `plough_atoms` are taken off the last loop's atom count.
    fn of(loops: &[Loop], plough_atoms: u64) -> Option<Stage> {
        let last = loops.last()?;
        let wall: f64 = loops.iter().map(|l| l.seconds).sum();
        let work: f64 = loops.iter().map(|l| l.steps as f64 * l.atoms as f64).sum();
        Some(Stage {
            grains: last.atoms.saturating_sub(plough_atoms),
            steps: loops.iter().map(|l| l.steps).sum(),
            wall_seconds: wall,
            particle_steps_per_second: if wall > 0.0 { work / wall } else { 0.0 },
        })
    }

    /// `grains N, steps S, wall T s, P particle-steps/s` (as [`crate::dem::StageStats`]).
    pub fn summary(&self) -> String {
        format!(
            "grains {}, steps {}, wall {:.2} s, {:.3e} particle-steps/s",
            self.grains, self.steps, self.wall_seconds, self.particle_steps_per_second
        )
    }
}

/// What an engine run into a dump directory did.
#[derive(Debug, Clone)]
pub struct EngineReport {
    pub engine: Engine,
    pub dir: PathBuf,
    pub run: EngineRun,
    /// Pouring, settling and placing the plough (every run of the deck before the last).
    pub settle: Option<Stage>,
    /// The last run of the deck: the plough moving.
    pub plough: Stage,
    pub plough_atoms: usize,
    /// Frames the reader finds (a frame's per-rank pieces count once).
    pub frames: usize,
}

impl EngineReport {
    /// The summary lines, as the built-in engine prints them (warnings apart).
    pub fn lines(&self) -> Vec<String> {
        let ranks = self.run.ranks;
        let s = if ranks == 1 { "" } else { "s" };
        let settle = match &self.settle {
            Some(st) => st.summary(),
            None => "none".to_string(),
        };
        vec![
            format!("settling:  {settle}"),
            format!("ploughing: {}", self.plough.summary()),
            format!("total:     {} ({ranks} MPI rank{s})", self.run.summary()),
            format!(
                "{} grains, {} plough discs, {} frames in {} ({:?})",
                self.run.grains,
                self.plough_atoms,
                self.frames,
                self.dir.display(),
                self.engine
            ),
        ]
    }
}

/// Runs `scene` on `engine` with `np` MPI ranks (1: no mpirun) into the dump directory `dir`
/// (created when missing).
pub fn simulate(
    scene: &Scene,
    dir: &Path,
    engine: Engine,
    np: usize,
) -> Result<EngineReport, BridgeError> {
    let layout = Layout::for_scene(scene)?;
    let opts = DeckOptions {
        engine,
        ..DeckOptions::default()
    };
    let built = deck::build(scene, &layout, &opts)?;
    deck::write(dir, scene, &built)?;
    remove_stale_dumps(dir, &built.manifest)?;
    let run = run_engine(dir, engine, np)?;
    let loops = screen_loops(&run.screen)?;
    let plough_atoms = built.manifest.plough_atoms;
    let (plough_loop, before) = loops.split_last().ok_or(BridgeError::NoPloughLoop {
        screen: run.screen.clone(),
    })?;
    let plough = Stage::of(std::slice::from_ref(plough_loop), plough_atoms as u64)
        .expect("one loop makes a stage");
    let settle = before
        .first()
        .and_then(|first| Stage::of(before, 0).map(|s| (first, s)))
        .map(|(first, s)| Stage {
            grains: first.atoms,
            ..s
        });
    let frames = DumpSeries::open(dir, None, ReadOptions::default())?.len();
    Ok(EngineReport {
        engine,
        dir: dir.to_path_buf(),
        run,
        settle,
        plough,
        plough_atoms,
        frames,
    })
}

/// The `Loop time` lines of the engine's screen output.
fn screen_loops(screen: &Path) -> Result<Vec<Loop>, BridgeError> {
    let text = std::fs::read_to_string(screen).map_err(|source| BridgeError::Io {
        path: screen.to_path_buf(),
        source,
    })?;
    let mut scan = LogScan::default();
    text.lines().for_each(|l| scan.feed(l));
    Ok(scan.loops)
}

/// Whether `file` is named like a dump of the deck: `STEM.<digits>.txt` (one rank) or
/// `STEM.<digits>.<digits>.txt` (per rank), for the manifest's patterns `STEM.*.txt` and
/// `STEM.*.%.txt`.
fn is_deck_dump(file: &str, m: &Manifest) -> bool {
    let Some(stem) = m.dump_pattern.strip_suffix(".*.txt") else {
        return false;
    };
    let Some(middle) = file
        .strip_prefix(stem)
        .and_then(|r| r.strip_prefix('.'))
        .and_then(|r| r.strip_suffix(".txt"))
    else {
        return false;
    };
    let parts: Vec<&str> = middle.split('.').collect();
    (1..=2).contains(&parts.len())
        && parts
            .iter()
            .all(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()))
}

/// Removes the dumps an earlier run of this deck left in `dir`.
fn remove_stale_dumps(dir: &Path, m: &Manifest) -> Result<(), BridgeError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| BridgeError::Io { path, source }
    };
    for entry in std::fs::read_dir(dir).map_err(io(dir))? {
        let entry = entry.map_err(io(dir))?;
        let name = entry.file_name();
        if is_deck_dump(&name.to_string_lossy(), m) && entry.path().is_file() {
            std::fs::remove_file(entry.path()).map_err(io(&entry.path()))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn manifest() -> Manifest {
        let s = Scene::default();
        let l = Layout::for_scene(&s).unwrap();
        deck::build(&s, &l, &DeckOptions::default())
            .unwrap()
            .manifest
    }

    #[test]
    fn only_the_decks_own_dump_names_are_stale() {
        let m = manifest();
        for name in ["plough.0.txt", "plough.20500.txt", "plough.200.1.txt"] {
            assert!(is_deck_dump(name, &m), "{name}");
        }
        for name in [
            "plough_force.txt",
            "plough.txt",
            "plough..txt",
            "plough.1.2.3.txt",
            "plough.1a.txt",
            "plough.100.txt.gz",
            "other.100.txt",
            "scene.toml",
            "in.plough",
        ] {
            assert!(!is_deck_dump(name, &m), "{name}");
        }
    }

    #[test]
    fn stale_dumps_go_and_other_files_stay() {
        let m = manifest();
        let dir = tempfile::tempdir().unwrap();
        for name in [
            "plough.0.txt",
            "plough.200.1.txt",
            "notes.txt",
            "scene.toml",
        ] {
            std::fs::write(dir.path().join(name), "x").unwrap();
        }
        remove_stale_dumps(dir.path(), &m).unwrap();
        let mut left: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(left, ["notes.txt", "scene.toml"]);
    }

    #[test]
    fn stages_sum_their_loops_and_leave_out_the_plough() {
        let loops = [
            Loop {
                seconds: 2.0,
                procs: 1,
                steps: 1000,
                atoms: 500,
            },
            Loop {
                seconds: 1.0,
                procs: 1,
                steps: 100,
                atoms: 530,
            },
        ];
        let s = Stage::of(&loops, 30).unwrap();
        assert_eq!((s.grains, s.steps), (500, 1100));
        assert_eq!(s.wall_seconds, 3.0);
        assert!((s.particle_steps_per_second - (500_000.0 + 53_000.0) / 3.0).abs() < 1e-9);
        assert!(
            s.summary()
                .starts_with("grains 500, steps 1100, wall 3.00 s, ")
        );
        assert!(Stage::of(&[], 0).is_none());
    }
}
