//! `espm-post DUMPDIR`: the ESPM pipeline on a dump directory.

use std::path::PathBuf;

/// Arguments of the pipeline run.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Directory of LIGGGHTS/LAMMPS `dump custom` files.
    pub dumpdir: Option<PathBuf>,
}

/// Runs the pipeline.
pub fn run(args: Args) -> anyhow::Result<()> {
    let Some(dir) = args.dumpdir else {
        anyhow::bail!("no DUMPDIR given (see --help)");
    };
    anyhow::bail!("{}: pipeline not wired yet", dir.display())
}
