//! `espm-post reproduce`: the paper's figures (Sonar, Modi & Sharma 2019) made again from the
//! embedded `paper` scene, each checked against the paper's own statement.
//!
//! Inputs: a [`Plan`] (figures, output directory DIR, `--quick`). Outputs, per figure, in
//! `DIR/figNN/`: its plot (PNG; the SVG copies `plot` writes are removed), a CSV of what was plotted, and
//! `outcome.json` (its rows and cost); and `DIR/README.md`: one table, the paper's statement |
//! ours | how measured | verdict, built from every `outcome.json` present (a figure not run
//! yet is a row saying so), with the CPU and wall seconds of each figure and of the whole
//! command. The DEM runs are kept in `DIR/runs/` ([`runs::Store`]) and reused.
//!
//! Each figure is a module with one `run(&Ctx) -> anyhow::Result<Vec<Row>>`; [`FIGURES`]
//! lists them in priority order. The studies do the work (`studies::sensitivity`,
//! `studies::knobs`, `studies::sweep`, `studies::psi`), on runs of the store; the figures
//! here add the paper's comparison.

pub mod forces;
pub mod inclined;
pub mod maps;
pub mod readme;
pub mod runs;
pub mod scenes;
pub mod steady;
pub mod strain;
pub mod study;

use crate::dem::RunOptions;
use crate::pipeline::BinnedRun;
use crate::pipeline::cpu::{Cost, measure};
use crate::scene::Scene;
use crate::studies::post::{self, Averaging};
use anyhow::Context;
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;

/// What to reproduce.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Figure ids (`2`, `14`, …, see [`FIGURES`]); empty: all.
    pub figures: Vec<String>,
    pub out: PathBuf,
    /// The cut-down set ([`scenes::quick`]): a small bed of coarse grains, few frames.
    pub quick: bool,
    pub opts: RunOptions,
}

/// A verdict on one of the paper's statements.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Verdict {
    Reproduced,
    NotReproduced,
    Partly,
    NotYetRun,
}

impl Verdict {
    /// Reproduced when `ok`, else partly when `partly`, else not reproduced.
    pub fn of(ok: bool, partly: bool) -> Verdict {
        match (ok, partly) {
            (true, _) => Verdict::Reproduced,
            (false, true) => Verdict::Partly,
            (false, false) => Verdict::NotReproduced,
        }
    }

    /// The verdict's words in the table.
    pub fn words(&self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::NotReproduced => "not reproduced",
            Verdict::Partly => "partly",
            Verdict::NotYetRun => "not yet run",
        }
    }
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub figure: String,
    /// The paper's statement, with its number.
    pub statement: String,
    /// Our number.
    pub ours: String,
    /// How ours was measured (runs, window, line, criterion).
    pub how: String,
    pub verdict: Verdict,
    /// Why, for anything but `Reproduced`: the cause found.
    pub reason: String,
}

/// What a figure did: its rows and cost, kept as `DIR/figNN/outcome.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    pub id: String,
    pub title: String,
    pub quick: bool,
    pub rows: Vec<Row>,
    pub cost: Cost,
    /// Files written, relative to DIR.
    pub files: Vec<String>,
}

/// A figure of the registry.
pub struct Figure {
    /// The id of `--figures` (`2`, `5-6-13`, …).
    pub id: &'static str,
    pub title: &'static str,
    /// Its directory under DIR.
    pub dir: &'static str,
    pub run: fn(&Ctx, &Path) -> anyhow::Result<Vec<Row>>,
    /// What its row says before it has run.
    pub pending: &'static str,
    /// The DEM runs it needs (the README's row until it has run).
    pub needs: &'static str,
}

/// The figures in priority order.
pub const FIGURES: &[Figure] = &[
    Figure {
        id: "2",
        title: "Fig. 2: steady flow while the tip moves from 50 to 130",
        dir: "fig02",
        run: steady::run,
        pending: "V along y = 9 at five instants of the steady window",
        needs: "the base run (scene `paper`, v_c = 10)",
    },
    Figure {
        id: "14",
        title: "Fig. 14: |D| against distance from the tip; |D|_max",
        dir: "fig14",
        run: strain::run,
        pending: "|D|_max = 1.7 at y = 4 at v_c = 10",
        needs: "the base run (scene `paper`, v_c = 10)",
    },
    Figure {
        id: "5-6-13",
        title: "Figs. 5, 6, 13: V, D and dilatation maps",
        dir: "fig05-06-13",
        run: maps::run_maps,
        pending: "high strain rates near the tip; volume preserved in the bulk",
        needs: "the base run (scene `paper`, v_c = 10)",
    },
    Figure {
        id: "16",
        title: "Fig. 16: DEM pressure (5.7) against ESPM's (5.6)",
        dir: "fig16",
        run: maps::run_pressure,
        pending: "a high-pressure region at the tip in both",
        needs: "the base run (scene `paper`, v_c = 10)",
    },
    Figure {
        id: "15",
        title: "Fig. 15: F_x against β at v_c = 5",
        dir: "fig15",
        run: study::run_beta,
        pending: "F_x flat for β from 0.05 to 0.1 at v_c = 5",
        needs: "a run at v_c = 5 (twice the steps of the base run)",
    },
    Figure {
        id: "10",
        title: "Fig. 10: D along y = 9 for μ from 0.1 to 1",
        dir: "fig10",
        run: study::run_mu,
        pending: "normal strain rates within 20 %, shear within 30 % (μ 0.1–0.5)",
        needs: "runs at μ = 0.1, 0.5 and 1 and one with seed 2, at v_c = 10, each on its own settled bed",
    },
    Figure {
        id: "11",
        title: "Fig. 11: D along y = 9 for d from 0.25 to 1",
        dir: "fig11",
        run: study::run_d,
        pending: "D saturates for d ≤ 0.67; d = 1 differs",
        needs: "a run with the diameters scaled to d = 1 (about 4 000 grains, its own settled bed)",
    },
    Figure {
        id: "12",
        title: "Fig. 12: D along y = 9 for v_c from 0.1 to 10",
        dir: "fig12",
        run: study::run_vc,
        pending: "strain rates change with ploughing speed",
        needs: "runs at μ = 0.5 with v_c = 5 and 10, and one with seed 2",
    },
    Figure {
        id: "7",
        title: "Fig. 7: rotating against non-rotating grains",
        dir: "fig07",
        run: study::run_rotation,
        pending: "rotation has no significant effect on D along y = 9",
        needs: "runs at μ = 0.5 with rotation off and on (each its own settled bed), and one with seed 2",
    },
    Figure {
        id: "17",
        title: "Fig. 17: F_x, F_y against v_c, DEM and ESPM",
        dir: "fig17",
        run: forces::run_sweep,
        pending: "ESPM matches the DEM qualitatively; slope change near √(2gH)",
        needs: "runs at μ = 0.07 and 0.3, v_c = 5 and 10",
    },
    Figure {
        id: "19",
        title: "Fig. 19: ESPM with φ = ψ (eq. 6.1); sensitivity to φ",
        dir: "fig19",
        run: forces::run_psi,
        pending: "φ = ψ improves the match with the DEM at low speed",
        needs: "the runs of Fig. 17",
    },
    Figure {
        id: "B",
        title: "App. B: steady flow down an inclined plane, ESPM against the DEM's stresses",
        dir: "appB",
        run: inclined::run,
        pending: "φ_b ≈ 0.76; ESPM's P and τ agree with the direct DEM's (Fig. 25)",
        needs: "inclined-plane runs at θ = 20°, 22°, 24° and a calibration of their grains",
    },
];

/// The figure of `id`.
pub fn figure(id: &str) -> Option<&'static Figure> {
    FIGURES.iter().find(|f| f.id == id)
}

/// The ids of the registry, comma-separated.
pub fn figure_ids() -> String {
    FIGURES.iter().map(|f| f.id).collect::<Vec<_>>().join(", ")
}

/// What every figure shares: the base scene, the lists of values, the run store, and the
/// runs opened so far.
pub struct Ctx {
    pub out: PathBuf,
    pub quick: bool,
    pub base: Scene,
    pub lists: scenes::Lists,
    pub store: runs::Store,
    opened: RefCell<HashMap<(PathBuf, bool), Rc<BinnedRun>>>,
    /// The sweeps of Figs. 17 and 19, by material.
    sweeps: RefCell<HashMap<String, Rc<crate::studies::sweep::Sweep>>>,
}

impl Ctx {
    /// The context of `plan`.
    pub fn new(plan: &Plan) -> anyhow::Result<Ctx> {
        let mut base = if plan.quick {
            scenes::quick(&plan.out)?
        } else {
            crate::dem::demo::paper_scene()
        };
        // The paper's claims are about the paper's method, whatever the default preset is.
        base.espm.method = crate::scene::Method::Paper;
        Ok(Ctx {
            out: plan.out.clone(),
            quick: plan.quick,
            base,
            lists: scenes::Lists::new(plan.quick),
            store: runs::Store::new(&plan.out, plan.opts.clone()),
            opened: RefCell::new(HashMap::new()),
            sweeps: RefCell::new(HashMap::new()),
        })
    }

    /// The averaging: the whole steady window (`dem.window`) as one time window, or in
    /// developing-flow windows of 15 large diameters of travel.
    pub fn averaging(developing: bool) -> Averaging {
        Averaging {
            developing,
            from_time: None,
        }
    }

    /// The run of `scene`, made or reused, read and binned (once per command).
    pub fn open(&self, scene: &Scene, developing: bool) -> anyhow::Result<Rc<BinnedRun>> {
        let record = self.store.ensure(scene)?;
        let key = (record.dir.clone(), developing);
        if let Some(r) = self.opened.borrow().get(&key) {
            return Ok(r.clone());
        }
        let run = post::open(
            &record.dir,
            scene,
            scene.espm.grid,
            &Self::averaging(developing),
        )
        .with_context(|| format!("binning {}", record.dir.display()))?;
        let run = Rc::new(run);
        self.opened.borrow_mut().insert(key, run.clone());
        Ok(run)
    }
}

/// What the command did: the outcome of each figure run, and the whole cost.
#[derive(Debug, Clone)]
pub struct Reproduction {
    pub outcomes: Vec<Outcome>,
    pub cost: Cost,
    pub readme: PathBuf,
}

/// Runs the figures of `plan` in priority order, then writes `DIR/README.md`. A figure that
/// fails is recorded as not run, with its error, and the others go on.
pub fn reproduce(plan: &Plan) -> anyhow::Result<Reproduction> {
    for id in &plan.figures {
        if figure(id).is_none() {
            anyhow::bail!("--figures: unknown figure `{id}` (known: {})", figure_ids());
        }
    }
    std::fs::create_dir_all(&plan.out)
        .with_context(|| format!("creating {}", plan.out.display()))?;
    let (outcomes, cost) = measure(|| -> anyhow::Result<Vec<Outcome>> {
        let ctx = Ctx::new(plan)?;
        let mut outcomes = Vec::new();
        for fig in FIGURES {
            if !plan.figures.is_empty() && !plan.figures.iter().any(|f| f == fig.id) {
                continue;
            }
            let outcome = run_figure(&ctx, fig)?;
            eprintln!(
                "{}: CPU {:.1} s, wall {:.1} s",
                fig.title, outcome.cost.cpu, outcome.cost.wall
            );
            outcomes.push(outcome);
        }
        readme::write_runs(&ctx)?;
        Ok(outcomes)
    });
    let outcomes = outcomes?;
    let readme = readme::write(&plan.out, plan.quick, &outcomes, cost)?;
    Ok(Reproduction {
        outcomes,
        cost,
        readme,
    })
}

/// Runs one figure into `DIR/figNN/` and records its outcome there.
fn run_figure(ctx: &Ctx, fig: &Figure) -> anyhow::Result<Outcome> {
    let dir = ctx.out.join(fig.dir);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let (rows, cost) = measure(|| (fig.run)(ctx, &dir));
    let rows = rows.unwrap_or_else(|e| {
        vec![Row {
            figure: fig.id.to_string(),
            statement: fig.pending.to_string(),
            ours: "—".into(),
            how: "—".into(),
            verdict: Verdict::NotYetRun,
            reason: format!("failed: {e:#}"),
        }]
    });
    let rows = match ctx.lists.left_out(ctx.quick, fig.id) {
        Some(note) => rows.into_iter().map(|r| left_out(r, note)).collect(),
        None => rows,
    };
    drop_svgs(&dir)?;
    let files = files_under(&ctx.out, &dir)?;
    let outcome = Outcome {
        id: fig.id.to_string(),
        title: fig.title.to_string(),
        quick: ctx.quick,
        rows,
        cost,
        files,
    };
    crate::util::fs::write_atomic(
        &dir.join("outcome.json"),
        serde_json::to_string_pretty(&outcome)?.as_bytes(),
    )?;
    Ok(outcome)
}

/// A row of a figure run on part of the paper's values: "reproduced" becomes "partly", and
/// the reason says what was left out.
fn left_out(mut r: Row, note: &str) -> Row {
    if r.verdict == Verdict::NotYetRun {
        return r;
    }
    if r.verdict == Verdict::Reproduced {
        r.verdict = Verdict::Partly;
        r.reason = "reproduced on the values run".into();
    }
    r.reason = format!("{}; left out today: {note}", r.reason)
        .trim_start_matches("; ")
        .to_string();
    r
}

/// Removes the SVG copies `plot` writes beside each PNG from `dir` and below (not its run
/// links): the set keeps PNGs (a field map's SVG is 5.5 MB on the paper's grid).
fn drop_svgs(dir: &Path) -> anyhow::Result<()> {
    for e in std::fs::read_dir(dir).with_context(|| format!("listing {}", dir.display()))? {
        let e = e?;
        let ty = e.file_type()?;
        if ty.is_dir() && e.file_name() != "runs" {
            drop_svgs(&e.path())?;
        } else if ty.is_file() && e.path().extension().is_some_and(|x| x == "svg") {
            std::fs::remove_file(e.path())
                .with_context(|| format!("removing {}", e.path().display()))?;
        }
    }
    Ok(())
}

/// The files of `dir` (not its run links), relative to `root`, sorted.
fn files_under(root: &Path, dir: &Path) -> anyhow::Result<Vec<String>> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).with_context(|| format!("listing {}", d.display()))? {
            let e = e?;
            let ty = e.file_type()?;
            let name = e.file_name().to_string_lossy().to_string();
            if ty.is_dir() && name != "runs" {
                stack.push(e.path());
            } else if ty.is_file() && name != "outcome.json" {
                let rel = e
                    .path()
                    .strip_prefix(root)
                    .unwrap_or(&e.path())
                    .to_path_buf();
                out.push(rel.to_string_lossy().to_string());
            }
        }
    }
    out.sort();
    Ok(out)
}

/// A number as the table shows it: 3 significant digits.
pub fn num(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    let digits = (2 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.digits$}")
}
