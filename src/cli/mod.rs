//! Subcommands of `espm-post`: one module per command, each with its `Args` and `run`.

use clap::{Parser, Subcommand};

pub mod deck;
pub mod pipeline;
pub mod simulate;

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
    /// Runs a plough scene with the built-in 2D DEM into a dump directory.
    Simulate(simulate::Args),
}

/// Runs the command line's request.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        None => pipeline::run(cli.pipeline),
        Some(Command::Deck(args)) => deck::run(args),
        Some(Command::Simulate(args)) => simulate::run(args),
    }
}
