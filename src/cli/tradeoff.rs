//! `espm-post tradeoff SCENE [-o DIR]`: CPU cost against the force's deviation from the finest
//! run, over grain size, travel, frames and grid (see `studies::tradeoff`).

use super::study_common::{StudyArgs, print_written};
use crate::studies::tradeoff::{TradeoffPlan, tradeoff};
use std::path::PathBuf;

/// Arguments of `tradeoff`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scales of the grain diameters (× the scene's); the smallest is the reference.
    #[arg(long, value_delimiter = ',', num_args = 1.., default_value = "1.5,1.25,1", value_parser = super::values::positive)]
    pub scales: Vec<f64>,
    /// Travels as fractions of dem.travel (`--travels` with no value: none).
    #[arg(long, value_delimiter = ',', num_args = 0.., default_value = "0.5", value_parser = super::values::positive)]
    pub travels: Vec<f64>,
    /// Factors on the travel per dump frame (fewer frames; `--frames` with no value: none).
    #[arg(long, value_delimiter = ',', num_args = 0.., default_value = "2", value_parser = super::values::positive)]
    pub frames: Vec<f64>,
    /// Grid spacings h (length) for the reference's dumps (`--grids` with no value: none).
    #[arg(long, value_delimiter = ',', num_args = 0.., default_value = "1", value_parser = super::values::positive)]
    pub grids: Vec<f64>,
    /// Output directory (runs in DIR/runs/, beds in DIR/beds/).
    #[arg(short, long, value_name = "DIR", default_value = "tradeoff")]
    pub out: PathBuf,
    #[command(flatten)]
    pub study: StudyArgs,
}

/// Runs `tradeoff`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let plan = TradeoffPlan {
        scene: args.study.scene()?,
        scales: args.scales,
        travels: args.travels,
        frames: args.frames,
        grids: args.grids,
        out: args.out,
        opts: args.study.run.options(),
        avg: args.study.averaging(),
    };
    let result = args.study.run.install(|| tradeoff(&plan))?;
    print!("{}\n{}", result.table.to_markdown()?, result.answer);
    print_written(&result.outputs);
    Ok(())
}
