//! `espm-post simulate SCENE -o DUMPDIR [--threads N] [--engine builtin]`: runs a plough scene
//! with the built-in 2D DEM into a dump directory that the pipeline reads like a LIGGGHTS one.

use crate::dem::{RunOptions, RunReport};
use anyhow::Context;
use std::io::IsTerminal;
use std::path::PathBuf;

/// Arguments of `simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scene file (scene.toml).
    pub scene: PathBuf,
    /// Dump directory to write (created when missing).
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Worker threads (default: the scene's dem.threads; 0 = all cores). Results do not
    /// depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// DEM engine; only `builtin` for now.
    #[arg(long, default_value = "builtin")]
    pub engine: String,
    /// Only write the initial pour as a LAMMPS data file (atom_style granular) to FILE, and
    /// exit: the same grains for an engine deck.
    #[arg(long, value_name = "FILE")]
    pub pour_data: Option<PathBuf>,
}

/// Runs `simulate`.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.engine != "builtin" {
        anyhow::bail!(
            "--engine {}: unknown engine (available: builtin)",
            args.engine
        );
    }
    let scene = crate::scene::Scene::load(&args.scene)?;
    if let Some(path) = &args.pour_data {
        let n = crate::dem::bed::write_lammps_data(&scene, path)?;
        println!("{n} grains written to {}", path.display());
        return Ok(());
    }
    let threads = args.threads.unwrap_or(scene.dem.threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("starting worker threads")?;
    let opts = RunOptions {
        progress: std::io::stderr().is_terminal(),
    };
    let report = pool
        .install(|| crate::dem::simulate(&scene, &args.out, &opts))
        .with_context(|| format!("simulating {}", args.scene.display()))?;
    print_report(&report, &args.out, pool.current_num_threads());
    Ok(())
}

/// The summary: warnings, what was written, LIGGGHTS-like loop lines per stage.
pub fn print_report(r: &RunReport, out: &std::path::Path, threads: usize) {
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    match (&r.settle, &r.bed_file) {
        (Some(s), _) => println!("settling:  {}", s.summary()),
        (None, Some(f)) => println!("settling:  skipped, bed from {}", f.display()),
        (None, None) => println!("settling:  skipped"),
    }
    println!("ploughing: {}", r.plough.summary());
    println!("total:     {} ({threads} threads)", r.total.summary());
    println!(
        "{} grains, {} plough discs, {} frames in {}",
        r.grains,
        r.plough_discs,
        r.frames,
        out.display()
    );
}
