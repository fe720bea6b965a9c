//! `OUT/README.md`: the targets of issue 15 with the measured figures and a verdict each, the
//! table (one row per predictor and run), φ measured per material, what the plan left out with
//! its estimated cost, and the commands that made the results.

use super::cases::{Case, RunCost, estimate_cpu};
use super::measure::{CaseResult, phi_word};
use super::table::{DELTA_LIMIT, FORCE_LIMIT, KNOB_LIMIT, Row, Verdict};
use crate::reproduce::num;
use crate::scene::Method;
use crate::studies::short;
use std::fmt::Write;

/// A number or a dash.
fn opt(v: Option<f64>) -> String {
    v.map_or("—".into(), num)
}

/// The README's text. `plan` is the full list of runs (for what was left out), `results` those
/// measured, `plots` the plot files relative to OUT.
pub fn render(
    quick: bool,
    plan: &[Case],
    results: &[CaseResult],
    rows: &[Row],
    plots: &[String],
) -> String {
    let mut s = String::new();
    let scene = if quick {
        "the quick scene (`reproduce --quick`'s)"
    } else {
        "the embedded `paper` scene"
    };
    let _ = writeln!(
        s,
        "# Validation: ESPM, McKyes and RFT against the direct DEM\n"
    );
    let _ = writeln!(
        s,
        "Made by `espm-post validate` (src/validation/) on {scene}; every number below is in \
         `validation.csv` and comes from the `forces.json` named there (`cases/RUN/…`). \
         Forces are per unit width, the grains' force on the plough, in LJ units; \
         δ = atan(F_T / −F_N) on the face's axes. The steady window (`dem.window`) is one time \
         window. The `--sensitivity` variants are those of `pipeline::sensitivity`. \
         Hand-written findings are in NOTES.md.\n"
    );
    targets(&mut s, rows);
    table(&mut s, rows);
    phi(&mut s, results);
    left_out(&mut s, plan, results);
    let _ = writeln!(s, "## Plots\n");
    for p in plots {
        let _ = writeln!(s, "- [{p}]({p})");
    }
    let _ = writeln!(s, "\n## Commands\n");
    let mut commands: Vec<String> = Vec::new();
    for c in results.iter().map(|r| as_installed(&r.command)) {
        if !commands.contains(&c) {
            commands.push(c);
        }
    }
    for c in commands {
        let _ = writeln!(s, "    nice -n 10 {c}");
    }
    s
}

/// A command line with the program named `espm-post` (not the path it was run from).
fn as_installed(command: &str) -> String {
    match command.split_once(' ') {
        Some((_, args)) => format!("espm-post {args}"),
        None => "espm-post".into(),
    }
}

/// The targets: per method (φ measured), how many runs meet each, and the worst figure.
fn targets(s: &mut String, rows: &[Row]) {
    let _ = writeln!(s, "## Targets (issue 15)\n");
    let _ = writeln!(
        s,
        "The default method is `{}`. Each target is judged on every run's ESPM line with φ \
         measured; a missed target stays with its figure.\n",
        Method::default().name()
    );
    let _ = writeln!(
        s,
        "| target | method | measured (worst run) | runs met | verdict |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|");
    let mut methods: Vec<&str> = Vec::new();
    for r in rows.iter().filter(|r| r.targeted()) {
        let m = r.line.method.as_deref().unwrap_or("?");
        if !methods.contains(&m) {
            methods.push(m);
        }
    }
    for m in methods {
        let of: Vec<&Row> = rows
            .iter()
            .filter(|r| r.targeted() && r.line.method.as_deref() == Some(m))
            .collect();
        let worst_knob = of
            .iter()
            .filter_map(|r| r.line.knob.as_ref().map(|k| (r, k)))
            .max_by(|a, b| a.1.change_percent.total_cmp(&b.1.change_percent));
        let knob_text = worst_knob.map_or("no figure".into(), |(r, k)| {
            format!(
                "{}% ({}; {})",
                num(k.change_percent),
                k.variant,
                r.result.case.label()
            )
        });
        row(
            s,
            &format!("every sensitivity knob < {KNOB_LIMIT}% in F_x and F_y"),
            m,
            &knob_text,
            &of.iter().map(|r| r.knobs()).collect::<Vec<_>>(),
        );
        let worst = of
            .iter()
            .filter_map(|r| r.vs_dem.map(|v| (r, v)))
            .max_by(|a, b| {
                let w = |v: &[f64; 3]| v[0].abs().max(v[1].abs());
                w(&a.1).total_cmp(&w(&b.1))
            });
        let dem_text = worst.map_or("no figure".into(), |(r, v)| {
            format!(
                "F_x {:+.1}%, F_y {:+.1}%, δ {:+.1}° ({})",
                v[0],
                v[1],
                v[2],
                r.result.case.label()
            )
        });
        row(
            s,
            &format!(
                "φ from calibrate: F_x, F_y within {FORCE_LIMIT}% of the DEM, δ within {DELTA_LIMIT}°"
            ),
            m,
            &dem_text,
            &of.iter().map(|r| r.dem()).collect::<Vec<_>>(),
        );
    }
    let _ = writeln!(s);
}

/// One target row: met when every run meets it.
fn row(s: &mut String, target: &str, method: &str, measured: &str, verdicts: &[Option<Verdict>]) {
    let met = verdicts
        .iter()
        .filter(|v| **v == Some(Verdict::Met))
        .count();
    let verdict = if verdicts.is_empty() {
        "not run"
    } else if met == verdicts.len() {
        "met"
    } else {
        "missed"
    };
    let _ = writeln!(
        s,
        "| {target} | `{method}` | {measured} | {met} of {} | {verdict} |",
        verdicts.len()
    );
}

/// The main table.
fn table(s: &mut String, rows: &[Row]) {
    let _ = writeln!(s, "## The table\n");
    let _ = writeln!(
        s,
        "vs DEM: 100 (F − F_DEM) / F_DEM against the DEM total (positive when larger in the DEM's \
         direction), and δ − δ_DEM. Knob: the \
         `--sensitivity` variant with the largest change of F_x or F_y. Seed s.d.: the standard \
         deviation over the seeds run (F_x, F_y). DEM s.e.: the standard error of the frame mean \
         (F_x, F_y). CPU: an ESPM line's binning and solve, a DEM line's ploughing (its settled \
         bed apart), in seconds.\n"
    );
    let _ = writeln!(
        s,
        "| run | predictor | φ (°) | F_x | F_y | δ (°) | vs DEM F_x, F_y, δ | knob | seed s.d. | DEM s.e. | CPU s | knobs / DEM target |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let l = r.line;
        let phi = match (l.phi_deg, l.phi_from) {
            (Some(p), Some(f)) => format!("{} ({})", num(p), phi_word(f)),
            _ => "—".into(),
        };
        let vs = r.vs_dem.map_or("—".into(), |v| {
            format!("{:+.1}%, {:+.1}%, {:+.1}°", v[0], v[1], v[2])
        });
        let knob = l.knob.as_ref().map_or("—".into(), |k| {
            let refused = if k.refused.is_empty() {
                String::new()
            } else {
                format!("; {} refused", k.refused.len())
            };
            format!("{}% ({}{refused})", num(k.change_percent), k.variant)
        });
        let pair = |v: Option<[f64; 2]>| {
            v.map_or("—".into(), |v| format!("{}, {}", num(v[0]), num(v[1])))
        };
        let se = match (l.fx_stderr, l.fy_stderr) {
            (Some(a), Some(b)) => pair(Some([a, b])),
            _ => "—".into(),
        };
        let verdicts = match (r.knobs(), r.dem()) {
            (Some(k), Some(d)) => format!("{} / {}", k.words(), d.words()),
            _ => "—".into(),
        };
        let (fx, fy) = match &l.error {
            Some(e) => (format!("no force: {}", e.replace('|', "/")), String::new()),
            None => (opt(l.fx), opt(l.fy)),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {phi} | {fx} | {fy} | {} | {vs} | {knob} | {} | {se} | {} | {verdicts} |",
            r.result.case.label(),
            l.predictor,
            opt(l.delta_deg),
            pair(r.seed_sd),
            num(l.cpu),
        );
    }
    let _ = writeln!(s);
}

/// φ measured per material.
fn phi(s: &mut String, results: &[CaseResult]) {
    let _ = writeln!(s, "## φ measured (`calibrate`, the grains of each run)\n");
    let mut seen: Vec<f64> = Vec::new();
    for r in results {
        if seen.contains(&r.case.mu) || r.phi_measured_deg.is_none() {
            continue;
        }
        seen.push(r.case.mu);
        let _ = writeln!(
            s,
            "- μ = {}: φ = {}° — {}",
            short(r.case.mu),
            opt(r.phi_measured_deg),
            r.phi_source
        );
    }
    let _ = writeln!(s);
}

/// The runs of the plan not measured (or failed), with their estimated CPU.
fn left_out(s: &mut String, plan: &[Case], results: &[CaseResult]) {
    let done: Vec<(Case, RunCost)> = results
        .iter()
        .filter(|r| r.error.is_none())
        .map(|r| (r.case, r.run_cost))
        .collect();
    let failed: Vec<&CaseResult> = results.iter().filter(|r| r.error.is_some()).collect();
    let missing: Vec<&Case> = plan
        .iter()
        .filter(|c| !done.iter().any(|(d, _)| d == *c))
        .collect();
    let _ = writeln!(s, "## Left out\n");
    if missing.is_empty() {
        let _ = writeln!(s, "Nothing: every run of the plan was measured.\n");
        return;
    }
    let _ = writeln!(
        s,
        "Runs of the plan not in the table, with the CPU seconds of their DEM run estimated \
         from the runs made (steps ∝ 1/v_c at the same travel, plus a settled bed when none of \
         the runs made shares its μ and seed; a LIGGGHTS run from the built-in's times {} \
         when none was made, benches/RESULTS.md):\n",
        num(super::cases::LIGGGHTS_PER_BUILTIN)
    );
    for c in missing {
        let why = failed
            .iter()
            .find(|r| r.case == *c)
            .and_then(|r| r.error.clone())
            .map_or("not run (time)".to_string(), |e| format!("failed: {e}"));
        let cost = estimate_cpu(c, &done).map_or("unknown (no run made)".into(), |e| {
            let bed = if e.bed_unmeasured {
                " and a settled bed of its own (no run made settled one: not measured)"
            } else {
                ""
            };
            format!("{} s{bed}", num(e.cpu))
        });
        let _ = writeln!(s, "- {}: {why}; estimated CPU {cost}", c.label());
    }
    let _ = writeln!(s);
}
