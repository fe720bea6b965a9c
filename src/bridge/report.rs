//! The cross-check's result: one scene on two engines (the built-in DEM and LIGGGHTS), each
//! through the ESPM pipeline, compared. Printed as a table and written as `crosscheck.json`.
//!
//! Contents: per engine, its dump directory, its run's summary, the ESPM force per unit width
//! (F_x, F_y, F_N, F_T; eqs. 5.8–5.11, docs/METHOD.md §3 signs: the force of the grains on the plough)
//! and the direct DEM force (Σ f over the plough's atoms, frame mean and standard error); e_rel
//! (eq. 4.5) of D_xx, D_yy, D_xy between the engines on their common valid nodes
//! ([`super::compare`]); the ratios second engine / first engine of each force component.
//! Forces are in the scene's units (per unit width in 2D). Undefined numbers (an e_rel with no
//! shared node, a ratio over a zero force, an absent DEM force) are `null` in the JSON and named
//! as such in the table; a NaN or ∞ anywhere else is an error, never written.

use super::compare::FieldDiff;
use crate::grid::Grid;
use crate::kinetics::force::{DemForce, ForceComponents};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;

/// A cross-check that cannot be reported.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{what} is {value}: a cross-check never writes a non-finite number")]
    NonFinite { what: String, value: f64 },
}

/// One engine's side of the cross-check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Side {
    /// `builtin` or `liggghts`.
    pub engine: String,
    pub dumps: PathBuf,
    /// The run's summary line (grains, steps, wall time, particle-steps/s).
    pub run: String,
    /// The ESPM grid of the run.
    pub grid: Grid,
    pub espm: ForceComponents,
    pub dem: Option<DemForce>,
}

/// Ratios (second engine / first engine) of the force components; `None` over a zero force.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Ratios {
    pub espm_fx: Option<f64>,
    pub espm_fy: Option<f64>,
    pub espm_fn: Option<f64>,
    pub espm_ft: Option<f64>,
    pub dem_fx: Option<f64>,
    pub dem_fy: Option<f64>,
}

/// The whole cross-check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Crosscheck {
    pub scene: PathBuf,
    /// Frames before this time (the start-up) were left out of both pipelines.
    pub from_time: f64,
    pub sides: [Side; 2],
    /// e_rel (4.5) of D_xx, D_yy, D_xy between the two runs.
    pub strain_rate: Vec<FieldDiff>,
    pub ratios: Ratios,
}

fn ratio(num: f64, den: f64) -> Option<f64> {
    (den != 0.0).then(|| num / den)
}

impl Crosscheck {
    /// The cross-check of two sides; their ratios are computed here.
    pub fn new(
        scene: PathBuf,
        from_time: f64,
        sides: [Side; 2],
        strain_rate: Vec<FieldDiff>,
    ) -> Result<Crosscheck, ReportError> {
        let [a, b] = &sides;
        let dem = |f: fn(&DemForce) -> f64| match (&a.dem, &b.dem) {
            (Some(x), Some(y)) => ratio(f(y), f(x)),
            _ => None,
        };
        let ratios = Ratios {
            espm_fx: ratio(b.espm.fx, a.espm.fx),
            espm_fy: ratio(b.espm.fy, a.espm.fy),
            espm_fn: ratio(b.espm.f_n, a.espm.f_n),
            espm_ft: ratio(b.espm.f_t, a.espm.f_t),
            dem_fx: dem(|d| d.fx),
            dem_fy: dem(|d| d.fy),
        };
        let c = Crosscheck {
            scene,
            from_time,
            sides,
            strain_rate,
            ratios,
        };
        c.check_finite()?;
        Ok(c)
    }

    /// Every number, with its name.
    fn numbers(&self) -> Vec<(String, f64)> {
        let mut v = vec![("from_time".to_string(), self.from_time)];
        for s in &self.sides {
            let e = &s.espm;
            for (k, x) in [("fx", e.fx), ("fy", e.fy), ("fn", e.f_n), ("ft", e.f_t)] {
                v.push((format!("{}.espm.{k}", s.engine), x));
            }
            if let Some(d) = &s.dem {
                for (k, x) in [
                    ("fx", d.fx),
                    ("fy", d.fy),
                    ("fx_stderr", d.fx_stderr),
                    ("fy_stderr", d.fy_stderr),
                ] {
                    v.push((format!("{}.dem.{k}", s.engine), x));
                }
            }
        }
        for d in &self.strain_rate {
            v.extend(d.e_rel.map(|e| (format!("e_rel({})", d.field), e)));
        }
        let r = &self.ratios;
        for (k, x) in [
            ("espm_fx", r.espm_fx),
            ("espm_fy", r.espm_fy),
            ("espm_fn", r.espm_fn),
            ("espm_ft", r.espm_ft),
            ("dem_fx", r.dem_fx),
            ("dem_fy", r.dem_fy),
        ] {
            v.extend(x.map(|x| (format!("ratios.{k}"), x)));
        }
        v
    }

    fn check_finite(&self) -> Result<(), ReportError> {
        match self.numbers().into_iter().find(|(_, x)| !x.is_finite()) {
            Some((what, value)) => Err(ReportError::NonFinite { what, value }),
            None => Ok(()),
        }
    }

    /// `crosscheck.json`.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a cross-check serialises") + "\n"
    }

    /// The table: the runs, e_rel of D, the forces side by side with their ratio.
    pub fn table(&self) -> String {
        let [a, b] = &self.sides;
        let mut s = String::new();
        let _ = writeln!(s, "cross-check of {}", self.scene.display());
        for side in &self.sides {
            let _ = writeln!(
                s,
                "  {:<9} {} ({})",
                side.engine,
                side.run,
                side.dumps.display()
            );
        }
        let _ = writeln!(
            s,
            "frames from t = {} on; grids: {} {} nodes, {} {} nodes",
            self.from_time,
            a.engine,
            a.grid.len(),
            b.engine,
            b.grid.len()
        );
        let _ = writeln!(s, "\ne_rel (eq. 4.5) on the nodes valid in both:");
        let _ = writeln!(s, "{:<10} {:>8} {:>10}", "field", "nodes", "e_rel");
        for d in &self.strain_rate {
            let e = d
                .e_rel
                .map_or("undefined".to_string(), |e| format!("{e:.4}"));
            let _ = writeln!(s, "{:<10} {:>8} {:>10}", d.field, d.nodes, e);
        }
        let _ = writeln!(
            s,
            "\nforce on the plough per unit width (grains on plough):"
        );
        let _ = writeln!(
            s,
            "{:<10} {:>14} {:>14} {:>10}",
            "", a.engine, b.engine, "ratio"
        );
        let r = &self.ratios;
        let rows = [
            ("ESPM Fx", Some(a.espm.fx), Some(b.espm.fx), r.espm_fx),
            ("ESPM Fy", Some(a.espm.fy), Some(b.espm.fy), r.espm_fy),
            ("ESPM FN", Some(a.espm.f_n), Some(b.espm.f_n), r.espm_fn),
            ("ESPM FT", Some(a.espm.f_t), Some(b.espm.f_t), r.espm_ft),
            ("DEM Fx", a.dem.map(|d| d.fx), b.dem.map(|d| d.fx), r.dem_fx),
            ("DEM Fy", a.dem.map(|d| d.fy), b.dem.map(|d| d.fy), r.dem_fy),
        ];
        let cell = |x: Option<f64>, p: usize| x.map_or("none".to_string(), |x| format!("{x:.p$}"));
        for (name, x, y, q) in rows {
            let _ = writeln!(
                s,
                "{name:<10} {:>14} {:>14} {:>10}",
                cell(x, 3),
                cell(y, 3),
                cell(q, 3)
            );
        }
        for side in &self.sides {
            if let Some(d) = &side.dem {
                let _ = writeln!(
                    s,
                    "DEM {}: ± {:.3} (Fx), ± {:.3} (Fy) standard errors over {} frames",
                    side.engine, d.fx_stderr, d.fy_stderr, d.frames
                );
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn side(engine: &str, fx: f64, dem: Option<f64>) -> Side {
        Side {
            engine: engine.into(),
            dumps: PathBuf::from(engine),
            run: "grains 10".into(),
            grid: Grid {
                h: 0.5,
                i0: 0,
                j0: 0,
                nx: 2,
                ny: 2,
            },
            espm: ForceComponents {
                fx,
                fy: 2.0,
                f_n: 3.0,
                f_t: 0.0,
            },
            dem: dem.map(|fx| DemForce {
                fx,
                fy: 1.0,
                fx_stderr: 0.1,
                fy_stderr: 0.1,
                frames: 5,
                front: None,
                front_above_tip: None,
                back: None,
            }),
        }
    }

    fn diffs() -> Vec<FieldDiff> {
        vec![
            FieldDiff {
                field: "Dxx".into(),
                nodes: 4,
                e_rel: Some(0.2),
            },
            FieldDiff {
                field: "Dxy".into(),
                nodes: 0,
                e_rel: None,
            },
        ]
    }

    #[test]
    fn ratios_are_second_over_first_and_undefined_over_zero() {
        let c = Crosscheck::new(
            "s.toml".into(),
            1.0,
            [
                side("builtin", -4.0, Some(-2.0)),
                side("liggghts", -5.0, Some(-3.0)),
            ],
            diffs(),
        )
        .unwrap();
        assert_eq!(c.ratios.espm_fx, Some(1.25));
        assert_eq!(c.ratios.dem_fx, Some(1.5));
        assert_eq!(c.ratios.espm_ft, None, "F_T is zero on the first side");
        let json: serde_json::Value = serde_json::from_str(&c.to_json()).unwrap();
        assert_eq!(json["ratios"]["espm_ft"], serde_json::Value::Null);
        assert_eq!(json["strain_rate"][0]["e_rel"], 0.2);
        assert_eq!(json["sides"][1]["dem"]["fx"], -3.0);
        let t = c.table();
        assert!(t.contains("Dxy") && t.contains("undefined"), "{t}");
        assert!(t.contains("1.250"), "{t}");
    }

    #[test]
    fn a_missing_dem_force_has_no_ratio_and_nan_is_refused() {
        let c = Crosscheck::new(
            "s.toml".into(),
            1.0,
            [
                side("builtin", -4.0, None),
                side("liggghts", -5.0, Some(-3.0)),
            ],
            diffs(),
        )
        .unwrap();
        assert_eq!((c.ratios.dem_fx, c.ratios.dem_fy), (None, None));
        let bad = Crosscheck::new(
            "s.toml".into(),
            1.0,
            [
                side("builtin", f64::NAN, None),
                side("liggghts", -5.0, None),
            ],
            diffs(),
        );
        match bad {
            Err(ReportError::NonFinite { what, .. }) => assert_eq!(what, "builtin.espm.fx"),
            other => panic!("not refused: {other:?}"),
        }
    }
}
