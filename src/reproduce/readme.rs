//! `DIR/README.md`: the table of every figure's rows (from each `DIR/figNN/outcome.json`, so
//! figures run by separate invocations are all there; a figure without one is a row "not yet
//! run"), the cost of each figure and of this invocation, and `DIR/runs.md`: the DEM runs
//! with their cost.

use super::{Ctx, FIGURES, Outcome, Verdict};
use crate::pipeline::cpu::Cost;
use crate::studies::short;
use crate::util::fs::write_atomic;
use std::path::{Path, PathBuf};

/// `|` and line breaks out of a table cell.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// The outcome recorded in `DIR/figNN/outcome.json`, if any.
fn recorded(out: &Path, dir: &str) -> Option<Outcome> {
    let text = std::fs::read_to_string(out.join(dir).join("outcome.json")).ok()?;
    serde_json::from_str(&text).ok()
}

/// The README's text.
pub fn render(out: &Path, quick: bool, cost: Cost) -> String {
    let mut table = String::from(
        "| fig. | paper's statement | ours | how measured | verdict |\n|---|---|---|---|---|\n",
    );
    let mut costs = String::from("| figure | CPU s | wall s | set |\n|---|---|---|---|\n");
    let (mut cpu, mut wall) = (0.0, 0.0);
    for fig in FIGURES {
        match recorded(out, fig.dir) {
            Some(o) => {
                for r in &o.rows {
                    let verdict = if r.reason.is_empty() {
                        r.verdict.words().to_string()
                    } else {
                        format!("{}: {}", r.verdict.words(), r.reason)
                    };
                    table.push_str(&format!(
                        "| {} | {} | {} | {} | {} |\n",
                        cell(&r.figure),
                        cell(&r.statement),
                        cell(&r.ours),
                        cell(&r.how),
                        cell(&verdict)
                    ));
                }
                costs.push_str(&format!(
                    "| {} | {:.1} | {:.1} | {} |\n",
                    fig.title,
                    o.cost.cpu,
                    o.cost.wall,
                    if o.quick { "quick" } else { "full" }
                ));
                cpu += o.cost.cpu;
                wall += o.cost.wall;
            }
            None => table.push_str(&format!(
                "| {} | {} | — | — | {}: needs {} (costs in runs.md) |\n",
                fig.id,
                cell(fig.pending),
                Verdict::NotYetRun.words(),
                cell(fig.needs)
            )),
        }
    }
    format!(
        "# The paper's figures, reproduced\n\n\
         Made by `espm-post reproduce{}` from the embedded scenes (Sonar, Modi & Sharma 2019; \
         `espm-post scene paper`), ESPM by the paper's own method (`--method paper`, whatever \
         the default preset). Each figure's plot, CSV and `outcome.json` are in its folder; \
         the DEM runs are kept in `runs/` (not committed; `runs.md` lists them with their cost) \
         and reused by a later run. Criteria are set in each figure's module (src/reproduce/), \
         before the runs; no setting was tuned to meet the paper's numbers.{}\n\n{table}\n\
         ## Cost\n\nPer figure (process CPU over all threads, wall), as last run; a figure's cost \
         includes the DEM runs it made (a reused run costs nothing).\n\n{costs}\n\
         Sum of the figures: CPU {cpu:.1} s, wall {wall:.1} s. This invocation: CPU {:.1} s, \
         wall {:.1} s.\n",
        if quick { " --quick" } else { "" },
        if out.join("NOTES.md").exists() {
            " How the committed set was made, and what its rows mean, is in NOTES.md."
        } else {
            ""
        },
        cost.cpu,
        cost.wall
    )
}

/// Writes `DIR/README.md`.
pub fn write(
    out: &Path,
    quick: bool,
    _outcomes: &[Outcome],
    cost: Cost,
) -> anyhow::Result<PathBuf> {
    let path = out.join("README.md");
    write_atomic(&path, render(out, quick, cost).as_bytes())?;
    Ok(path)
}

/// Writes `DIR/runs.md`: every run kept in `DIR/runs/`, with its cost as it was made (from
/// its `run.json`).
pub fn write_runs(ctx: &Ctx) -> anyhow::Result<()> {
    let mut s = String::from(
        "# DEM runs\n\nEach run's cost as it was made (`run.json` in its folder under `runs/`; \
         process CPU over all threads, wall).\n\n\
         | run | grains | frames | bed settled in this run | CPU s | wall s |\n|---|---|---|---|---|---|\n",
    );
    let mut dirs: Vec<PathBuf> = match std::fs::read_dir(ctx.out.join("runs")) {
        Ok(entries) => entries.filter_map(|e| e.ok().map(|e| e.path())).collect(),
        Err(_) => Vec::new(),
    };
    dirs.sort();
    for dir in dirs {
        let Ok(text) = std::fs::read_to_string(dir.join("run.json")) else {
            continue;
        };
        let v: serde_json::Value = serde_json::from_str(&text)?;
        let r = &v["record"];
        let n = |k: &str| r[k].as_f64().map_or("—".to_string(), short);
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            dir.file_name()
                .map_or(String::new(), |n| n.to_string_lossy().to_string()),
            n("grains"),
            n("frames"),
            r["settled"].as_bool().unwrap_or(false),
            r["cost"]["cpu"]
                .as_f64()
                .map_or("—".into(), |c| format!("{c:.1}")),
            r["cost"]["wall"]
                .as_f64()
                .map_or("—".into(), |c| format!("{c:.1}")),
        ));
    }
    write_atomic(&ctx.out.join("runs.md"), s.as_bytes())?;
    Ok(())
}
