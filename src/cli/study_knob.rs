//! `espm-post study-beta DUMPDIR --betas 0.02,0.05,0.1,0.2` and `espm-post study-grid DUMPDIR
//! --grids 0.25,0.5,1`: the force against β (Fig. 15) or the grid spacing h (Appendix A),
//! post-processing an existing dump directory again (see `studies::knobs`).

use super::study_common::{AveragingArgs, print_written};
use crate::studies::knobs::{Knob, KnobPlan, knob_study};
use std::path::PathBuf;

/// Arguments of `study-beta`.
#[derive(Debug, clap::Args)]
pub struct BetaArgs {
    /// Directory of dump files.
    pub dumpdir: PathBuf,
    /// Yield thresholds β, each in (0, 1), comma-separated or repeated.
    #[arg(long, value_delimiter = ',', num_args = 1.., default_value = "0.02,0.05,0.1,0.2", value_parser = super::values::positive)]
    pub betas: Vec<f64>,
    #[command(flatten)]
    pub common: Common,
}

/// Arguments of `study-grid`.
#[derive(Debug, clap::Args)]
pub struct GridArgs {
    /// Directory of dump files.
    pub dumpdir: PathBuf,
    /// Grid spacings h, length, comma-separated or repeated.
    #[arg(long, value_delimiter = ',', num_args = 1.., default_value = "0.25,0.5,1", value_parser = super::values::positive)]
    pub grids: Vec<f64>,
    #[command(flatten)]
    pub common: Common,
}

/// Options the studies on a dump directory share (`study-beta`, `study-grid`, `psi`).
#[derive(Debug, clap::Args)]
pub struct Common {
    /// Scene file [default: DUMPDIR/scene.toml; `espm-post scene --from DUMPDIR` drafts one].
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Output directory [default: DUMPDIR/espm].
    #[arg(short = 'o', long = "out", value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// One time window over the whole run instead of developing-flow windows.
    #[arg(long)]
    pub steady: bool,
    #[command(flatten)]
    pub averaging: AveragingArgs,
}

/// Runs `study-beta`.
pub fn run_beta(a: BetaArgs) -> anyhow::Result<()> {
    run(a.dumpdir, a.common, Knob::Beta, a.betas)
}

/// Runs `study-grid`.
pub fn run_grid(a: GridArgs) -> anyhow::Result<()> {
    run(a.dumpdir, a.common, Knob::Grid, a.grids)
}

fn run(dir: PathBuf, c: Common, knob: Knob, values: Vec<f64>) -> anyhow::Result<()> {
    let (scene, _) = super::scene::for_dumps(&dir, c.scene.as_deref())?;
    let out = c.out.unwrap_or_else(|| dir.join("espm"));
    super::outputs::check_out(&dir, &out)?;
    let plan = KnobPlan {
        out,
        dir,
        scene,
        knob,
        values,
        avg: c.averaging.averaging(c.steady),
    };
    let study = knob_study(&plan)?;
    print!("{}", study.table.to_markdown()?);
    print_written(&study.outputs);
    Ok(())
}
