//! `espm-post validate [-o DIR] [--quick] [--engines builtin,liggghts] [--speeds LIST]
//! [--mu LIST] [--table-only]`: the validation table (`crate::validation`); prints where the table is and
//! each run's line count.

use crate::dem::RunOptions;
use crate::validation::cases::{self, Engine};
use crate::validation::{Plan, validate};
use std::io::IsTerminal;
use std::path::PathBuf;

/// Arguments of `validate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output directory: README.md, validation.csv, the plots, cases/.
    #[arg(short = 'o', long = "out", default_value = "docs/validation")]
    pub out: PathBuf,
    /// The cut-down set: the quick scene at μ = 0.3, v_c = 10 and 20, a second seed (about a
    /// minute).
    #[arg(long)]
    pub quick: bool,
    /// DEM engines, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "builtin")]
    pub engines: Vec<Engine>,
    /// Measure only the runs at these speeds v_c (comma-separated) [default: all of the plan].
    #[arg(long, value_delimiter = ',', value_parser = super::values::positive)]
    pub speeds: Vec<f64>,
    /// Measure only the runs at these frictions μ (comma-separated) [default: all of the plan].
    #[arg(long, value_delimiter = ',', value_parser = super::values::positive)]
    pub mu: Vec<f64>,
    /// Where the DEM runs are kept (in STORE/runs/) and reused [default: docs/paper, shared
    /// with `espm-post reproduce`; with --quick, the output directory].
    #[arg(long)]
    pub store: Option<PathBuf>,
    /// Measure nothing: write the table, CSV and plots again from the runs measured before
    /// (`cases/*/case.json` in the output directory).
    #[arg(long, conflicts_with_all = ["speeds", "mu"])]
    pub table_only: bool,
    /// Worker threads (0 = all cores); results do not depend on it.
    #[arg(long, default_value_t = 0, value_parser = super::values::threads)]
    pub threads: usize,
}

/// Runs `validate`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let all = if a.quick {
        cases::quick()
    } else {
        cases::full(&[Engine::Builtin, Engine::Liggghts])
    };
    let chosen: Vec<_> = all
        .iter()
        .copied()
        .filter(|c| a.engines.contains(&c.engine))
        .collect();
    let chosen = if a.table_only {
        Vec::new()
    } else {
        cases::filter(chosen, &a.speeds, &a.mu)
    };
    if chosen.is_empty() && !a.table_only {
        anyhow::bail!(
            "--engines, --speeds and --mu leave no run of the {} plan",
            if a.quick { "quick" } else { "full" }
        );
    }
    let store = a.store.unwrap_or_else(|| {
        if a.quick {
            a.out.clone()
        } else {
            PathBuf::from("docs/paper")
        }
    });
    let plan = Plan {
        out: a.out,
        quick: a.quick,
        cases: chosen,
        all,
        store,
        opts: RunOptions {
            progress: std::io::stderr().is_terminal(),
        },
    };
    let pool = super::worker_pool(a.threads)?;
    let done = pool.install(|| validate(&plan))?;
    for r in &done.results {
        match &r.error {
            Some(e) => println!("{}: failed: {e}", r.name),
            None => println!("{}: {} lines", r.name, r.lines.len()),
        }
    }
    println!(
        "table in {} ({}), {} plots",
        done.readme.display(),
        done.csv.display(),
        done.plots.len()
    );
    Ok(())
}
