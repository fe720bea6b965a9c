//! One run of the table measured: its DEM run made or reused, binned once
//! ([`crate::pipeline::BinnedRun`]), and solved by every predictor.
//!
//! The lines of a run ([`Line`]), each with F_x, F_y (per unit width, the grains' force on the
//! plough) and δ = atan(F_T / −F_N) on the face's axes:
//! - ESPM by every method of [`Method`] (its clap variants, so a new preset appears here), with
//!   φ measured by `calibrate` on the run's grains; and `paper` with the paper's φ (21.3° for
//!   μ = 0.07, 30° for μ = 0.3). Each has the `--sensitivity` variants' largest change
//!   (`pipeline::sensitivity`) and its `forces.json` (with the variants) under
//!   `OUT/cases/NAME/METHOD-PHI/`.
//! - McKyes and RFT, from the `paper` φ-measured solve's `forces.json` `predictors`.
//! - The direct DEM: total, front and back of the blade (`forces.json` `dem`, `dem.front`,
//!   `dem.back`), with the standard errors of their frame means.
//!
//! Costs are CPU seconds (`pipeline::cpu`, the process over all threads): an ESPM line is the
//! binning plus its solve (not the sensitivity variants), a DEM line its run's ploughing (the
//! settled bed apart), a predictor its formula.

use super::cases::{Case, Engine, RunCost};
use crate::calibrate::{self, CalibrateSettings};
use crate::kinetics::Face;
use crate::kinetics::force::ForceComponents;
use crate::pipeline::cpu::measure;
use crate::pipeline::sensitivity::{self, Variant};
use crate::pipeline::{BinnedRun, Solved};
use crate::reproduce::runs::Store;
use crate::scene::{Method, Scene};
use crate::studies::post::{self, Averaging};
use anyhow::Context;
use clap::ValueEnum;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// What produced a line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    Espm,
    McKyes,
    Rft,
    Dem,
}

/// Where a line's φ came from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PhiFrom {
    /// `calibrate::measured` on the run's grains.
    Measured,
    /// The paper's value for the material (21.3° or 30°).
    Paper,
}

/// The largest change of the `--sensitivity` variants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Knob {
    /// `knob setting` of the variant with the largest |change|.
    pub variant: String,
    /// max(|ΔF_x|, |ΔF_y|) / |F| of that variant, percent.
    pub change_percent: f64,
    /// The variants that gave no force, with why.
    pub refused: Vec<String>,
}

/// One predictor on one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Line {
    pub kind: Kind,
    /// The table's name: `ESPM paper`, `McKyes`, `DEM front`, …
    pub predictor: String,
    /// The ESPM method.
    pub method: Option<String>,
    pub phi_deg: Option<f64>,
    pub phi_from: Option<PhiFrom>,
    pub fx: Option<f64>,
    pub fy: Option<f64>,
    pub delta_deg: Option<f64>,
    /// The standard errors of a DEM line's frame means.
    pub fx_stderr: Option<f64>,
    pub fy_stderr: Option<f64>,
    pub knob: Option<Knob>,
    pub cpu: f64,
    /// The `forces.json` the numbers come from, relative to OUT.
    pub forces_json: Option<String>,
    /// Why there is no force.
    pub error: Option<String>,
}

impl Line {
    /// A line of `kind` for `predictor` with no force yet.
    pub(super) fn new(kind: Kind, predictor: &str) -> Line {
        Line {
            kind,
            predictor: predictor.to_string(),
            method: None,
            phi_deg: None,
            phi_from: None,
            fx: None,
            fy: None,
            delta_deg: None,
            fx_stderr: None,
            fy_stderr: None,
            knob: None,
            cpu: 0.0,
            forces_json: None,
            error: None,
        }
    }

    /// The line with force `f` (lab axes) and its δ on `face` (none for a zero force: a side of
    /// the blade no grain touched).
    fn with_force(mut self, face: &Face, f: [f64; 2]) -> Line {
        self.fx = Some(f[0]);
        self.fy = Some(f[1]);
        let delta = ForceComponents::from_vector(face, f).delta_deg();
        self.delta_deg = delta.is_finite().then_some(delta);
        self
    }
}

/// A run of the table, measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    pub case: Case,
    pub name: String,
    pub quick: bool,
    /// The dump directory.
    pub run_dir: String,
    pub run_cost: RunCost,
    /// CPU seconds of reading and binning the dumps once.
    pub bin_cpu: f64,
    /// φ measured for the run's grains and where it came from.
    pub phi_measured_deg: Option<f64>,
    pub phi_source: String,
    pub lines: Vec<Line>,
    /// The command that made this result.
    pub command: String,
    /// Why the run has no lines (its DEM run or binning failed).
    pub error: Option<String>,
}

/// The paper's φ for a material: 21.3° for steel balls (μ = 0.07), 30° for gravel (μ = 0.3).
pub fn paper_phi_deg(mu: f64) -> f64 {
    if mu < 0.15 { 21.3 } else { 30.0 }
}

/// What the runs of one command share: the base scene, the run store, the calibrations by μ.
pub struct Bench {
    pub out: PathBuf,
    pub quick: bool,
    pub base: Scene,
    pub store: Store,
    calibrations: HashMap<u64, (f64, String)>,
}

impl Bench {
    pub fn new(out: &Path, quick: bool, base: Scene, store: Store) -> Bench {
        Bench {
            out: out.to_path_buf(),
            quick,
            base,
            store,
            calibrations: HashMap::new(),
        }
    }

    /// φ of eq. 5.3 measured on `scene`'s grains (the standard calibration, or the quick one for
    /// `--quick`; seeded by the base scene's seed, so every seed of a material shares it), once
    /// per μ; and its source.
    fn phi(&mut self, scene: &Scene) -> anyhow::Result<(f64, String)> {
        let key = scene.grains.friction.to_bits();
        if let Some(p) = self.calibrations.get(&key) {
            return Ok(p.clone());
        }
        let seed = self.base.dem.seed;
        let settings = if self.quick {
            CalibrateSettings::quick(seed)
        } else {
            CalibrateSettings::standard(seed)
        };
        eprintln!("calibrate: μ = {}", scene.grains.friction);
        let (m, cost) = measure(|| calibrate::measured(scene, &settings, |_| {}));
        let m = m.with_context(|| format!("calibrating μ = {}", scene.grains.friction))?;
        let p = (
            m.calibration.phi_deg,
            format!("{}; CPU {:.0} s", m.source(), cost.cpu),
        );
        self.calibrations.insert(key, p.clone());
        Ok(p)
    }

    /// Measures `case`: a result with the error when its run, binning or calibration failed.
    pub fn case(&mut self, case: &Case) -> anyhow::Result<CaseResult> {
        let scene = case.scene(&self.base)?;
        let name = case.name(&self.base)?;
        let mut result = CaseResult {
            case: *case,
            name: name.clone(),
            quick: self.quick,
            run_dir: String::new(),
            run_cost: RunCost {
                plough_cpu: 0.0,
                settle_cpu: 0.0,
            },
            bin_cpu: 0.0,
            phi_measured_deg: None,
            phi_source: String::new(),
            lines: Vec::new(),
            command: crate::pipeline::report::command_line(),
            error: None,
        };
        if let Err(e) = self.fill(&scene, &mut result) {
            result.error = Some(format!("{e:#}"));
        }
        Ok(result)
    }

    fn fill(&mut self, scene: &Scene, r: &mut CaseResult) -> anyhow::Result<()> {
        let (dir, cost) = match r.case.engine {
            Engine::Builtin => {
                let rec = self.store.ensure(scene)?;
                let cost = RunCost {
                    plough_cpu: rec.cost.cpu - rec.settle_cpu,
                    settle_cpu: rec.settle_cpu,
                };
                (rec.dir, cost)
            }
            Engine::Liggghts => super::engine::ensure(&self.store, scene)?,
        };
        r.run_dir = dir.display().to_string();
        r.run_cost = cost;
        let avg = Averaging {
            developing: false,
            from_time: None,
        };
        let run = post::open(&dir, scene, scene.espm.grid, &avg)
            .with_context(|| format!("binning {}", dir.display()))?;
        r.bin_cpu = run.cost.cpu;
        let (phi, source) = self.phi(scene)?;
        r.phi_measured_deg = Some(phi);
        r.phi_source = source;
        let from_time = avg.from_time(scene);
        let face = Face::new(scene.plough.angle_deg);
        let case_dir = self.out.join("cases").join(&r.name);
        let mut solves: Vec<(Method, PhiFrom, f64)> = Method::value_variants()
            .iter()
            .map(|&m| (m, PhiFrom::Measured, phi))
            .collect();
        solves.push((Method::Paper, PhiFrom::Paper, paper_phi_deg(r.case.mu)));
        let mut reference = None;
        for (method, from, phi_deg) in solves {
            let mut s = scene.clone();
            s.espm.method = method;
            s.espm.phi_deg = phi_deg;
            let sub = format!("{}-phi-{}", method.name(), phi_word(from));
            let (line, solved) = espm_line(&run, &s, from, from_time, &case_dir.join(&sub))?;
            let mut line = line;
            line.forces_json = solved
                .as_ref()
                .map(|_| format!("cases/{}/{sub}/forces.json", r.name));
            if let (Some(sv), Method::Paper, PhiFrom::Measured) = (&solved, method, from) {
                reference = Some((sv.clone(), line.forces_json.clone(), s.clone()));
            }
            r.lines.push(line);
        }
        match reference {
            Some((sv, json, s)) => {
                r.lines
                    .extend(predictor_lines(&sv, &s, &face, json.clone()));
                r.lines.extend(dem_lines(&sv, &face, r.run_cost, json));
            }
            None => anyhow::bail!("the `paper` solve with φ measured gave no force"),
        }
        Ok(())
    }
}

/// `measured` or `paper`.
pub fn phi_word(from: PhiFrom) -> &'static str {
    match from {
        PhiFrom::Measured => "measured",
        PhiFrom::Paper => "paper",
    }
}

/// One ESPM solve of `run` with `scene`'s settings, its sensitivity variants, and its
/// `forces.json` written into `dir`; a line with the error when the solve gave no force.
fn espm_line(
    run: &BinnedRun,
    scene: &Scene,
    from: PhiFrom,
    from_time: f64,
    dir: &Path,
) -> anyhow::Result<(Line, Option<Solved>)> {
    let mut line = Line::new(Kind::Espm, &format!("ESPM {}", scene.espm.method.name()));
    line.method = Some(scene.espm.method.name().to_string());
    line.phi_deg = Some(scene.espm.phi_deg);
    line.phi_from = Some(from);
    let solved = match run.solve(scene, Default::default()) {
        Ok(s) => s,
        Err(e) => {
            line.error = Some(format!("{e:#}"));
            return Ok((line, None));
        }
    };
    line.cpu = run.cost.cpu + solved.cost.cpu;
    let face = Face::new(scene.plough.angle_deg);
    let e = solved.report.espm;
    line = line.with_force(&face, [e.fx, e.fy]);
    let plan = crate::pipeline::run::Plan::steady(&run.input.dir, scene, from_time);
    let variants = sensitivity::variants(&plan, run, &solved);
    line.knob = largest(&variants);
    let mut report = solved.report.clone();
    report.sensitivity = Some(variants);
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    report.write(&dir.join("forces.json"))?;
    Ok((line, Some(solved)))
}

/// The variant with the largest change of F_x or F_y, and those that gave no force.
fn largest(variants: &[Variant]) -> Option<Knob> {
    let refused = variants
        .iter()
        .filter_map(|v| {
            v.error
                .as_ref()
                .map(|e| format!("{} {}: {e}", v.knob, v.setting))
        })
        .collect();
    let change = |v: &Variant| {
        let c = [v.change_fx_percent, v.change_fy_percent];
        c.iter()
            .flatten()
            .map(|c| c.abs())
            .fold(None, |m: Option<f64>, c| Some(m.map_or(c, |m| m.max(c))))
    };
    let best = variants
        .iter()
        .filter_map(|v| change(v).map(|c| (v, c)))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    Some(Knob {
        variant: format!("{} {}", best.0.knob, best.0.setting),
        change_percent: best.1,
        refused,
    })
}

/// McKyes' and RFT's lines from a solve's `forces.json` `predictors` (their φ is the solve's).
fn predictor_lines(solved: &Solved, scene: &Scene, face: &Face, json: Option<String>) -> Vec<Line> {
    let p = &solved.report.predictors;
    let kinetics = solved.result.kinetics.last();
    let (_, cost) = measure(|| {
        kinetics.map(|k| crate::predictors::predict(&crate::predictors::wedge_of(k, scene)))
    });
    let at = |mut l: Line| {
        l.phi_deg = Some(scene.espm.phi_deg);
        l.phi_from = Some(PhiFrom::Measured);
        l.cpu = cost.cpu;
        l.forces_json = json.clone();
        l
    };
    let mckyes = match &p.mckyes {
        Some(m) => {
            at(Line::new(Kind::McKyes, "McKyes")).with_force(face, [m.per_width.fx, m.per_width.fy])
        }
        None => {
            let mut l = at(Line::new(Kind::McKyes, "McKyes"));
            l.error = Some(
                "no rupture angle gives a wedge (forces.json predictors.mckyes is absent)".into(),
            );
            l
        }
    };
    let r = &p.rft.per_width;
    let rft = at(Line::new(Kind::Rft, "RFT")).with_force(face, [r.fx, r.fy]);
    vec![mckyes, rft]
}

/// The direct DEM's lines: total, front (and its part above the tip, ESPM's face) and back of
/// the blade, with their standard errors.
fn dem_lines(solved: &Solved, face: &Face, cost: RunCost, json: Option<String>) -> Vec<Line> {
    let Some(d) = &solved.report.dem else {
        let mut l = Line::new(Kind::Dem, "DEM total");
        l.error = Some("the dumps carry no plough force".into());
        return vec![l];
    };
    let line = |name: &str, f: [f64; 2], se: [f64; 2]| {
        let mut l = Line::new(Kind::Dem, name).with_force(face, f);
        l.fx_stderr = Some(se[0]);
        l.fy_stderr = Some(se[1]);
        l.cpu = cost.plough_cpu;
        l.forces_json = json.clone();
        l
    };
    let mut out = vec![line("DEM total", [d.fx, d.fy], [d.fx_stderr, d.fy_stderr])];
    for (name, side) in [
        ("DEM front", d.front),
        ("DEM front above the tip", d.front_above_tip),
        ("DEM back", d.back),
    ] {
        match side {
            Some(s) => out.push(line(
                name,
                [s.force.fx, s.force.fy],
                [s.fx_stderr, s.fy_stderr],
            )),
            None => {
                let mut l = Line::new(Kind::Dem, name);
                l.error = Some("the dumps carry no contact lists of the plough".into());
                out.push(l);
            }
        }
    }
    out
}
