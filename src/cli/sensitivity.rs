//! `espm-post sensitivity SCENE --vary mu=0.1,0.3,0.5,1 [--line-y Y] [-o DIR]`: the strain
//! rates along a line for several μ, d scales or v_c, and e_rel (eq. 4.5; Figs. 10–12).

use super::study_common::{StudyArgs, print_written};
use crate::studies::sensitivity::{SensitivityPlan, parse_vary, sensitivity};
use std::path::PathBuf;

/// Arguments of `sensitivity`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// NAME=V1,V2,…: `mu` (inter-grain friction), `d` (scale of the grain diameters) or `vc`
    /// (ploughing speed, length per time unit).
    #[arg(long)]
    pub vary: String,
    /// Height Y above the tip (length) of the line the strain rates are compared along
    /// [default: 0.9 H].
    #[arg(long, allow_hyphen_values = true, value_parser = super::values::finite)]
    pub line_y: Option<f64>,
    /// Where the line ends ahead of the tip, length [default: 2 H].
    #[arg(long, allow_hyphen_values = true, value_parser = super::values::finite)]
    pub line_x_max: Option<f64>,
    /// Output directory (runs in DIR/runs/LABEL/).
    #[arg(short, long, default_value = "sensitivity")]
    pub out: PathBuf,
    #[command(flatten)]
    pub study: StudyArgs,
}

/// Runs `sensitivity`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let (axis, values) = parse_vary(&args.vary)?;
    let plan = SensitivityPlan {
        scene: args.study.scene()?,
        axis,
        values,
        line_y: args.line_y,
        line_x_max: args.line_x_max,
        out: args.out,
        opts: args.study.run.options(),
        avg: args.study.averaging(),
    };
    let result = args.study.run.install(|| sensitivity(&plan))?;
    println!("strain rates along Y = {}", result.line_y);
    print!("{}", result.erel.to_markdown()?);
    print_written(&result.outputs);
    Ok(())
}
