//! Subcommands of `espm-post`: one module per command, each with its `Args` and `run`.

use clap::{Parser, Subcommand};

pub mod compare;
pub mod correct;
pub mod pipeline;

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
    /// e_rel (eq. 4.5) between the fields of runs on one grid.
    Compare(compare::Args),
    /// Correct a measured force table for surcharge and side-wall friction (eqs. 6.2–6.5).
    Correct(correct::Args),
}

/// Runs the command line's request.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        None => pipeline::run(cli.pipeline),
        Some(Command::Compare(args)) => compare::run(args),
        Some(Command::Correct(a)) => correct::run(a),
    }
}
