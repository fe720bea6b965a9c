//! `espm-post sweep SCENE --speeds 0.5,1,2,5,10,20 [-o DIR]`: forces against the ploughing
//! speed (paper Fig. 17), one built-in DEM run per speed (see `studies::sweep`).

use super::study_common::{StudyArgs, print_written};
use crate::studies::sweep::{SweepPlan, sweep};
use std::path::PathBuf;

/// Arguments of `sweep`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Ploughing speeds v_c, length per time unit, comma-separated or repeated.
    #[arg(long, value_delimiter = ',', num_args = 1.., default_value = "0.5,1,2,5,10,20", value_parser = super::values::positive)]
    pub speeds: Vec<f64>,
    /// Output directory (runs in DIR/runs/vcV/).
    #[arg(short, long, value_name = "DIR", default_value = "sweep")]
    pub out: PathBuf,
    #[command(flatten)]
    pub study: StudyArgs,
}

/// Runs `sweep`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let scene = args.study.scene()?;
    let plan = SweepPlan {
        speeds: args.speeds,
        scene,
        out: args.out,
        opts: args.study.run.options(),
        avg: args.study.averaging(),
    };
    let result = args.study.run.install(|| sweep(&plan))?;
    print!("{}", result.table.to_markdown()?);
    println!("√(2gH) = {:.3}", result.v_star);
    print_written(&result.outputs);
    Ok(())
}
