//! The validation table from the measured runs: `validation.csv` (one row per predictor and
//! run, full precision) and the rows of the README, with each line's deviation from the direct
//! DEM total, the spread between seeds and the verdicts on issue 15's targets:
//! - **knobs**: every `--sensitivity` variant changes F_x and F_y by less than
//!   [`KNOB_LIMIT`] percent;
//! - **DEM**: with φ from `calibrate`, F_x and F_y within [`FORCE_LIMIT`] percent of the
//!   direct DEM total, and δ within [`DELTA_LIMIT`] degrees.
//!
//! Both apply to the ESPM lines with φ measured; the others carry their figures without a
//! verdict.

use super::cases::Case;
use super::measure::{CaseResult, Kind, Line, PhiFrom, phi_word};
use crate::studies::table::{Cell, Table};
use crate::util::stats::mean_sd;

/// The knobs' target: percent change of F_x or F_y.
pub const KNOB_LIMIT: f64 = 10.0;
/// The DEM target for F_x and F_y: percent of the DEM total.
pub const FORCE_LIMIT: f64 = 15.0;
/// The DEM target for δ: degrees.
pub const DELTA_LIMIT: f64 = 5.0;

/// One line of a run, with what the table adds to it.
#[derive(Debug, Clone)]
pub struct Row<'a> {
    pub result: &'a CaseResult,
    pub line: &'a Line,
    /// 100 (F − F_DEM) / F_DEM for F_x and F_y (positive when larger in the DEM's direction),
    /// and δ − δ_DEM (not for DEM lines).
    pub vs_dem: Option<[f64; 3]>,
    /// The sample standard deviation of F_x and F_y over the seeds of this run (two or more).
    pub seed_sd: Option<[f64; 2]>,
    /// Seeds the spread is over.
    pub seeds: usize,
}

/// A target's verdict on a row: `None` when the target does not apply.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Verdict {
    Met,
    Missed,
    /// The figure is missing (a refused variant, no DEM force).
    NoFigure,
}

impl Verdict {
    pub fn words(self) -> &'static str {
        match self {
            Verdict::Met => "met",
            Verdict::Missed => "missed",
            Verdict::NoFigure => "no figure",
        }
    }
}

impl Row<'_> {
    /// Whether the targets apply: an ESPM line with φ measured.
    pub fn targeted(&self) -> bool {
        self.line.kind == Kind::Espm && self.line.phi_from == Some(PhiFrom::Measured)
    }

    /// The knobs' verdict.
    pub fn knobs(&self) -> Option<Verdict> {
        if !self.targeted() {
            return None;
        }
        Some(match &self.line.knob {
            Some(k) if k.refused.is_empty() && k.change_percent < KNOB_LIMIT => Verdict::Met,
            Some(k) if k.change_percent >= KNOB_LIMIT => Verdict::Missed,
            _ => Verdict::NoFigure,
        })
    }

    /// The DEM target's verdict.
    pub fn dem(&self) -> Option<Verdict> {
        if !self.targeted() {
            return None;
        }
        Some(match self.vs_dem {
            Some([x, y, d]) => {
                if x.abs() < FORCE_LIMIT && y.abs() < FORCE_LIMIT && d.abs() < DELTA_LIMIT {
                    Verdict::Met
                } else {
                    Verdict::Missed
                }
            }
            None => Verdict::NoFigure,
        })
    }
}

/// The same line (predictor and φ's source) of `result`.
fn same_line<'a>(result: &'a CaseResult, line: &Line) -> Option<&'a Line> {
    result
        .lines
        .iter()
        .find(|l| l.predictor == line.predictor && l.phi_from == line.phi_from)
}

/// The rows of `results`, in their order, with deviations and seed spreads.
pub fn rows(results: &[CaseResult]) -> Vec<Row<'_>> {
    let mut out = Vec::new();
    for r in results {
        let dem = r
            .lines
            .iter()
            .find(|l| l.kind == Kind::Dem && l.predictor == "DEM total");
        for line in &r.lines {
            let vs_dem = match (line.kind != Kind::Dem, dem, line.fx) {
                (true, Some(d), Some(_)) => deviation(line, d),
                _ => None,
            };
            let seeds: Vec<&Line> = results
                .iter()
                .filter(|o| o.case == r.case || o.case.same_but_seed(&r.case))
                .filter_map(|o| same_line(o, line))
                .filter(|l| l.fx.is_some())
                .collect();
            let sd = |f: fn(&Line) -> Option<f64>| {
                mean_sd(&seeds.iter().filter_map(|l| f(l)).collect::<Vec<_>>()).1
            };
            out.push(Row {
                result: r,
                line,
                vs_dem,
                seed_sd: (seeds.len() >= 2).then(|| [sd(|l| l.fx), sd(|l| l.fy)]),
                seeds: seeds.len(),
            });
        }
    }
    out
}

/// `line` against the DEM total `dem`: percent in F_x and F_y (positive when larger in the
/// DEM's direction), degrees in δ.
fn deviation(line: &Line, dem: &Line) -> Option<[f64; 3]> {
    let pct = |a: f64, b: f64| 100.0 * (a - b) / b;
    Some([
        pct(line.fx?, dem.fx?),
        pct(line.fy?, dem.fy?),
        line.delta_deg? - dem.delta_deg?,
    ])
}

/// The CSV's columns.
pub const COLUMNS: &[&str] = &[
    "run",
    "engine",
    "mu",
    "vc",
    "seed",
    "predictor",
    "method",
    "phi_deg",
    "phi_from",
    "fx",
    "fy",
    "delta_deg",
    "fx_stderr",
    "fy_stderr",
    "fx_vs_dem_percent",
    "fy_vs_dem_percent",
    "delta_vs_dem_deg",
    "largest_knob",
    "largest_knob_change_percent",
    "seed_sd_fx",
    "seed_sd_fy",
    "seeds",
    "cpu_s",
    "knobs_target",
    "dem_target",
    "forces_json",
    "error",
];

/// Text safe in a CSV cell (no commas, quotes or newlines).
fn plain(s: &str) -> String {
    s.replace([',', '\n'], ";").replace('"', "'")
}

/// The CSV table of `rows`.
pub fn csv(rows: &[Row]) -> Table {
    let mut t = Table::new(COLUMNS);
    for r in rows {
        let (c, l): (&Case, &Line) = (&r.result.case, r.line);
        let text = |s: Option<&str>| s.map_or(Cell::Empty, |s| Cell::Text(plain(s)));
        t.push(vec![
            Cell::Text(r.result.name.clone()),
            c.engine.name().into(),
            c.mu.into(),
            c.vc.into(),
            Cell::Int(c.seed as i64),
            l.predictor.as_str().into(),
            text(l.method.as_deref()),
            l.phi_deg.into(),
            text(l.phi_from.map(phi_word)),
            l.fx.into(),
            l.fy.into(),
            l.delta_deg.into(),
            l.fx_stderr.into(),
            l.fy_stderr.into(),
            r.vs_dem.map(|v| v[0]).into(),
            r.vs_dem.map(|v| v[1]).into(),
            r.vs_dem.map(|v| v[2]).into(),
            text(l.knob.as_ref().map(|k| k.variant.as_str())),
            l.knob.as_ref().map(|k| k.change_percent).into(),
            r.seed_sd.map(|s| s[0]).into(),
            r.seed_sd.map(|s| s[1]).into(),
            r.seeds.into(),
            l.cpu.into(),
            text(r.knobs().map(Verdict::words)),
            text(r.dem().map(Verdict::words)),
            text(l.forces_json.as_deref()),
            text(l.error.as_deref()),
        ]);
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validation::cases::{Engine, RunCost};

    fn line(kind: Kind, name: &str, f: [f64; 3], from: Option<PhiFrom>) -> Line {
        let mut l = Line::new(kind, name);
        l.phi_from = from;
        (l.fx, l.fy, l.delta_deg) = (Some(f[0]), Some(f[1]), Some(f[2]));
        l
    }

    fn result(seed: u64, espm: [f64; 3]) -> CaseResult {
        CaseResult {
            case: Case {
                engine: Engine::Builtin,
                mu: 0.3,
                vc: 10.0,
                seed,
            },
            name: format!("s{seed}"),
            quick: true,
            run_dir: String::new(),
            run_cost: RunCost {
                plough_cpu: 1.0,
                settle_cpu: 0.0,
            },
            bin_cpu: 0.0,
            phi_measured_deg: Some(20.0),
            phi_source: String::new(),
            lines: vec![
                line(Kind::Espm, "ESPM paper", espm, Some(PhiFrom::Measured)),
                line(Kind::Dem, "DEM total", [-100.0, -50.0, 20.0], None),
            ],
            command: String::new(),
            error: None,
        }
    }

    #[test]
    fn deviations_spreads_and_verdicts() {
        let rs = [
            result(1, [-110.0, -40.0, 18.0]),
            result(2, [-90.0, -40.0, 18.0]),
        ];
        let rows = rows(&rs);
        assert_eq!(rows.len(), 4);
        let e = &rows[0];
        let v = e.vs_dem.unwrap();
        assert!(
            (v[0] - 10.0).abs() < 1e-9 && (v[1] + 20.0).abs() < 1e-9 && (v[2] + 2.0).abs() < 1e-9
        );
        // F_y is 20% off: the DEM target is missed
        assert_eq!(e.dem(), Some(Verdict::Missed));
        // no sensitivity figure
        assert_eq!(e.knobs(), Some(Verdict::NoFigure));
        // two seeds: -110 and -90 have s.d. √200
        assert!((e.seed_sd.unwrap()[0] - 200f64.sqrt()).abs() < 1e-9);
        assert_eq!(rows[1].vs_dem, None);
        assert_eq!(rows[1].dem(), None);
        let t = csv(&rows);
        assert_eq!(t.rows.len(), 4);
        assert!(t.to_csv().is_ok());
    }
}
