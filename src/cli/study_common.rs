//! What the study commands share: the scene argument (a file or an embedded scene's name), the engine and
//! thread options, the worker pool.

use crate::dem::RunOptions;
use crate::scene::Scene;
use crate::studies::post::Averaging;
use std::io::IsTerminal;
use std::path::PathBuf;

/// What the study commands that run the DEM share (`sensitivity`, `sweep`, `tradeoff`),
/// flattened after each command's own arguments: the scene, the runs' options and the frames
/// averaged (developing-flow windows).
#[derive(Debug, Clone, clap::Args)]
pub struct StudyArgs {
    /// The scene: a file, or an embedded scene's name (`demo`, `paper`; `espm-post scene NAME`).
    pub scene: String,
    #[command(flatten)]
    pub run: RunArgs,
    #[command(flatten)]
    pub averaging: AveragingArgs,
}

impl StudyArgs {
    /// The scene ([`load_scene`]).
    pub fn scene(&self) -> anyhow::Result<Scene> {
        load_scene(&self.scene)
    }

    /// The averaging: developing-flow windows from `--from-time`.
    pub fn averaging(&self) -> Averaging {
        self.averaging.averaging(false)
    }
}

/// Options of the DEM runs of a study.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// Worker threads [default: all cores; 0 = all cores]. Results do not depend on it.
    #[arg(long, value_parser = super::values::threads)]
    pub threads: Option<usize>,
    /// DEM engine of the study's runs.
    #[arg(long, value_enum, default_value_t = super::values::StudyEngine::Builtin)]
    pub engine: super::values::StudyEngine,
}

impl RunArgs {
    /// The DEM's run options (progress bars on a terminal).
    pub fn options(&self) -> RunOptions {
        RunOptions {
            progress: std::io::stderr().is_terminal(),
        }
    }

    /// Runs `f` on a pool of the requested threads.
    pub fn install<T: Send>(
        &self,
        f: impl FnOnce() -> anyhow::Result<T> + Send,
    ) -> anyhow::Result<T> {
        let pool = super::worker_pool(self.threads.unwrap_or(0))?;
        pool.install(f)
    }
}

/// Which frames a study averages.
#[derive(Debug, Clone, clap::Args)]
pub struct AveragingArgs {
    /// Leave out the frames before this time, time units (the start-up: the heap in front of the plough
    /// growing) [default: the start of the scene's `dem.window`, else the time at which the
    /// plough has covered half its travel, less one dump interval].
    #[arg(long, allow_hyphen_values = true, value_parser = super::values::finite)]
    pub from_time: Option<f64>,
}

impl AveragingArgs {
    /// The averaging, with developing-flow windows unless `steady`.
    pub fn averaging(&self, steady: bool) -> Averaging {
        Averaging {
            developing: !steady,
            from_time: self.from_time,
        }
    }
}

/// The scene at `arg`: a file or an embedded scene's name ([`crate::scene::resolve`]).
pub fn load_scene(arg: &str) -> anyhow::Result<Scene> {
    Ok(crate::scene::resolve(arg)?)
}

/// Prints `wrote PATH` for each of a command's outputs.
pub fn print_written(outputs: &[PathBuf]) {
    for o in outputs {
        println!("wrote {}", o.display());
    }
}
