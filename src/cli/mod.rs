//! Subcommands of `espm-post`: one module per command, each with its `Args` and `run`.

use clap::{Parser, Subcommand};

pub mod calibrate;
pub mod compare;
pub mod completions;
pub mod correct;
pub mod crosscheck;
pub mod deck;
pub mod demo;
pub mod field;
pub mod inclined;
pub mod man;
pub mod outputs;
pub mod pipeline;
pub mod psi;
pub mod reproduce;
pub mod scene;
pub mod sensitivity;
pub mod simulate;
pub mod spline;
pub mod study_common;
pub mod study_knob;
pub mod sweep;
pub mod tradeoff;
pub mod validate;
pub mod values;

/// Forces on a plough moving through a granular bed, by the extended strain path method.
#[derive(Debug, Parser)]
#[command(name = "espm-post", version, args_conflicts_with_subcommands = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    #[command(flatten)]
    pub pipeline: pipeline::Args,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Write a LIGGGHTS/LAMMPS input deck for a scene.
    Deck(deck::Args),
    /// The kinetics on a velocity field given on the grid (PIV, another code), skipping dumps.
    Field(field::Args),
    /// The built-in default scene through the built-in DEM and the ESPM pipeline.
    Demo(demo::Args),
    /// Correct a measured force table for surcharge and side-wall friction (eqs. 6.2–6.5).
    Correct(correct::Args),
    /// R's smooth.spline on a CSV of x, y[, w]: fitted values (and dy/dx) at each x.
    Spline(spline::Args),
    /// e_rel (eq. 4.5) between the fields of runs on one grid.
    Compare(compare::Args),
    /// Runs a plough scene with the built-in 2D DEM (or LIGGGHTS/LAMMPS) into a dump directory.
    Simulate(simulate::Args),
    /// Forces against the ploughing speed (Fig. 17): one built-in DEM run per speed.
    Sweep(sweep::Args),
    /// Strain rates along a line for several μ, d or v_c, and e_rel (eq. 4.5; Figs. 10–12).
    Sensitivity(sensitivity::Args),
    /// The force for several β on an existing dump directory (Fig. 15).
    StudyBeta(study_knob::BetaArgs),
    /// The force for several grid spacings h on an existing dump directory (Appendix A).
    StudyGrid(study_knob::GridArgs),
    /// CPU cost against the force's deviation from the finest run.
    Tradeoff(tradeoff::Args),
    /// φ set from the direct DEM force (ψ, eq. 6.1) and the kinetics solved again.
    Psi(psi::Args),
    /// One scene on the built-in DEM and on LIGGGHTS, ESPM on both: e_rel of D and the forces.
    Crosscheck(crosscheck::Args),
    /// The bulk friction angle of a scene's grains, measured in the built-in DEM (simple
    /// shear, Mohr–Coulomb fit, angle of repose): prints `phi_deg = X`.
    #[command(long_about = calibrate::LONG_ABOUT)]
    Calibrate(calibrate::Args),
    /// Prints an embedded scene (`demo`, `paper`) as TOML, ready to edit, or drafts one from
    /// a dump directory and its log (`--from DUMPDIR [LOG]`).
    Scene(scene::Args),
    /// The inclined-plane check (Appendix B): steady built-in DEM flows at several θ, ESPM's P
    /// and τ (φ from calibrate) against the DEM's own stresses.
    Inclined(inclined::Args),
    /// A shell's completion script for espm-post (bash, zsh, fish, elvish, powershell).
    Completions(completions::Args),
    /// Manual pages: the main one printed, or every command's written with -o DIR.
    Man(man::Args),
    /// The paper's figures from the embedded scenes: plots, CSVs and DIR/README.md's table.
    Reproduce(reproduce::Args),
    /// The validation table: ESPM by every method, McKyes and RFT against the direct DEM at
    /// the paper's speeds and materials (README.md, CSV, plots).
    Validate(validate::Args),
}

/// A pool of `threads` worker threads (0: one per core) for a command's parallel work.
pub fn worker_pool(threads: usize) -> anyhow::Result<rayon::ThreadPool> {
    use anyhow::Context;
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("starting worker threads")
}

/// Runs the command line's request.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        None => pipeline::run(cli.pipeline),
        Some(Command::Deck(args)) => deck::run(args),
        Some(Command::Correct(a)) => correct::run(a),
        Some(Command::Demo(a)) => demo::run(a),
        Some(Command::Field(a)) => field::run(a),
        Some(Command::Spline(args)) => spline::run(args),
        Some(Command::Compare(args)) => compare::run(args),
        Some(Command::Simulate(args)) => simulate::run(args),
        Some(Command::Sweep(a)) => sweep::run(a),
        Some(Command::Sensitivity(a)) => sensitivity::run(a),
        Some(Command::StudyBeta(a)) => study_knob::run_beta(a),
        Some(Command::StudyGrid(a)) => study_knob::run_grid(a),
        Some(Command::Tradeoff(a)) => tradeoff::run(a),
        Some(Command::Psi(a)) => psi::run(a),
        Some(Command::Crosscheck(args)) => crosscheck::run(args),
        Some(Command::Inclined(a)) => inclined::run(a),
        Some(Command::Scene(a)) => scene::run(a),
        Some(Command::Completions(a)) => completions::run(a),
        Some(Command::Man(a)) => man::run(a),
        Some(Command::Calibrate(a)) => calibrate::run(a),
        Some(Command::Reproduce(a)) => reproduce::run(a),
        Some(Command::Validate(a)) => validate::run(a),
    }
}
