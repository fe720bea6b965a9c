//! `espm-post validate`: the validation table of issue 15 (`docs/validation/`): ESPM by every
//! method, McKyes and RFT against the direct DEM (total, front and back of the blade), on the
//! embedded `paper` scene at the paper's speeds and materials, on the built-in DEM and on
//! LIGGGHTS.
//!
//! Inputs: a [`Plan`] (output directory OUT, `--quick`, the runs). The DEM runs come from the
//! reproduction's run store ([`crate::reproduce::runs::Store`], keyed by the scene without
//! `[espm]`: by default `docs/paper/runs/`, shared with `espm-post reproduce`); φ from
//! `calibrate::measured` (cached). Each run is binned once and solved by every predictor
//! ([`measure`]).
//!
//! Outputs in OUT: `cases/RUN/case.json` (a [`measure::CaseResult`]) and each ESPM solve's
//! `forces.json` under `cases/RUN/METHOD-phi-FROM/`; then, from every `case.json` of the same
//! kind (quick or full) present, `validation.csv`, the plots and `README.md`
//! ([`readme`]), written again after each run, so that a command stopped part-way leaves a
//! table of the runs made and names the others with their estimated cost.

pub mod cases;
pub mod engine;
pub mod measure;
pub mod plots;
pub mod readme;
pub mod table;

use crate::dem::RunOptions;
use crate::reproduce::runs::Store;
use anyhow::Context;
use cases::Case;
use measure::{Bench, CaseResult};
use std::path::{Path, PathBuf};

/// What to validate.
#[derive(Debug, Clone)]
pub struct Plan {
    pub out: PathBuf,
    /// The cut-down scene (`reproduce::scenes::quick`) and its short list ([`cases::quick`]).
    pub quick: bool,
    /// The runs to measure now, in order (none: the table is written again from the runs
    /// measured before).
    pub cases: Vec<Case>,
    /// The full list the README accounts for (what is not measured is named as left out).
    pub all: Vec<Case>,
    /// The run store's directory (runs in `STORE/runs/`).
    pub store: PathBuf,
    pub opts: RunOptions,
}

/// What the command wrote.
#[derive(Debug, Clone)]
pub struct Validation {
    /// Every run in the table (this command's and earlier ones').
    pub results: Vec<CaseResult>,
    pub readme: PathBuf,
    pub csv: PathBuf,
    pub plots: Vec<PathBuf>,
}

/// Measures the runs of `plan` one after another, rewriting the table after each.
pub fn validate(plan: &Plan) -> anyhow::Result<Validation> {
    std::fs::create_dir_all(&plan.out)
        .with_context(|| format!("creating {}", plan.out.display()))?;
    let base = if plan.quick {
        crate::reproduce::scenes::quick(&plan.out)?
    } else {
        crate::dem::demo::paper_scene()
    };
    let store = Store::new(&plan.store, plan.opts.clone());
    let mut bench = Bench::new(&plan.out, plan.quick, base.clone(), store);
    let mut written = None;
    for (k, case) in plan.cases.iter().enumerate() {
        eprintln!("[{}/{}] {}", k + 1, plan.cases.len(), case.label());
        let result = bench.case(case)?;
        if let Some(e) = &result.error {
            eprintln!("  failed: {e}");
        }
        let dir = plan.out.join("cases").join(&result.name);
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        crate::util::fs::write_atomic(
            &dir.join("case.json"),
            serde_json::to_string_pretty(&result)?.as_bytes(),
        )?;
        written = Some(write_table(plan, &base)?);
    }
    match written {
        Some(v) => Ok(v),
        None => write_table(plan, &base),
    }
}

/// The results present in OUT for the runs of `all` (in its order), of the same kind.
pub fn load(
    out: &Path,
    quick: bool,
    all: &[Case],
    base: &crate::scene::Scene,
) -> anyhow::Result<Vec<CaseResult>> {
    let mut results = Vec::new();
    for case in all {
        let path = out.join("cases").join(case.name(base)?).join("case.json");
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        let r: CaseResult = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a validation result", path.display()))?;
        if r.quick == quick && r.case == *case {
            results.push(r);
        }
    }
    Ok(results)
}

/// `validation.csv`, the plots and `README.md` from the results present.
fn write_table(plan: &Plan, base: &crate::scene::Scene) -> anyhow::Result<Validation> {
    let results = load(&plan.out, plan.quick, &plan.all, base)?;
    let rows = table::rows(&results);
    let csv = plan.out.join("validation.csv");
    table::csv(&rows).write_csv(&csv)?;
    let plots = plots::write(&plan.out, &rows)?;
    let names: Vec<String> = plots
        .iter()
        .map(|p| p.strip_prefix(&plan.out).unwrap_or(p).display().to_string())
        .collect();
    let text = readme::render(plan.quick, &plan.all, &results, &rows, &names);
    let readme = plan.out.join("README.md");
    crate::util::fs::write_atomic(&readme, text.as_bytes())?;
    Ok(Validation {
        results,
        readme,
        csv,
        plots,
    })
}
