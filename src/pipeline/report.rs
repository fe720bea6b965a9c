//! `forces.json` as one typed report (docs/METHOD.md §5): the ESPM force averaged over the time
//! windows (per unit width, and × `plough.width`), the direct DEM force, each window's forces
//! and their spread, the sensitivity table when asked, the settings that produced the force,
//! the warnings, and where the report came from (version, command line, input, time window).
//!
//! The file's keys are those of the report's fields, written in sorted order (serde_json's
//! map); `windows` and `espm_spread` appear for more than one window, `dem` when the dumps
//! carry the plough's forces (`dem.front` and `dem.back` when they carry its contact lists
//! too), `sensitivity` when it was run; `predictors` holds McKyes' and RFT's forces beside
//! ESPM's. Every number must be finite.

use super::post::{PostInput, PostResult};
use super::sensitivity::Variant;
use crate::kinetics::force::{DemForce, ForceComponents, ForceSettings, SideForce};
use crate::kinetics::{KineticsError, KineticsResult};
use crate::predictors::{self, Predictions};
use crate::scene::Scene;
use crate::util::stats::mean_sd;
use anyhow::Context;
use serde::Serialize;
use std::fmt;

/// Which run wrote a report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Provenance {
    /// `espm-post`'s version.
    pub version: &'static str,
    /// The command line of the process that wrote the report.
    pub command: String,
    /// The dump directory (or field file) read.
    pub input: String,
    /// Time of the first and last frame used (absent for a field input, which has none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub from_time: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub to_time: Option<f64>,
    /// Dump frames used.
    pub frames: usize,
}

impl Provenance {
    /// The provenance of a report on `input`, written by this process.
    pub fn new(input: &std::path::Path, window: Option<(f64, f64)>, frames: usize) -> Self {
        Provenance {
            version: env!("CARGO_PKG_VERSION"),
            command: command_line(),
            input: input.display().to_string(),
            from_time: window.map(|w| w.0),
            to_time: window.map(|w| w.1),
            frames,
        }
    }
}

/// This process's command line, its arguments separated by spaces (an argument holding a
/// space or a quote is single-quoted, as a shell would take it back).
pub fn command_line() -> String {
    std::env::args_os()
        .map(|a| {
            let a = a.to_string_lossy().into_owned();
            if a.is_empty() || a.contains(|c: char| c.is_whitespace() || "'\"\\$`".contains(c)) {
                format!("'{}'", a.replace('\'', r"'\''"))
            } else {
                a
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// The forces of one time window.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WindowForces {
    pub t_start: f64,
    pub t_end: f64,
    pub espm: ForceComponents,
    /// `null` when the window has no frame with plough forces.
    pub dem: Option<DemForce>,
}

/// `OUT/forces.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ForcesReport {
    /// Per unit width, the mean over the windows.
    pub espm: ForceComponents,
    /// × `plough.width`.
    pub espm_total: ForceComponents,
    /// The direct DEM force over all windows (frame-weighted).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dem: Option<DemForce>,
    /// Each window's forces (more than one window only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub windows: Option<Vec<WindowForces>>,
    /// The standard deviation of the windows' ESPM forces (more than one window only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub espm_spread: Option<ForceComponents>,
    /// The force with each open choice moved (`--sensitivity`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sensitivity: Option<Vec<Variant>>,
    /// The last window's settings (ρ, φ_b, H_bed, Y_top are measured per window).
    pub settings: ForceSettings,
    /// McKyes' wedge and RFT's plate on the last window's bed (docs/METHOD.md, "Comparisons").
    pub predictors: Predictions,
    pub provenance: Provenance,
    pub warnings: Vec<String>,
}

/// The mean over the windows of one force component of each window's kinetics.
fn per_window(result: &PostResult, f: fn(&KineticsResult) -> f64) -> Vec<f64> {
    result.kinetics.iter().map(f).collect()
}

/// Each component's (mean, sample standard deviation) over the windows.
fn components_stats(result: &PostResult) -> (ForceComponents, ForceComponents) {
    let s = |f| mean_sd(&per_window(result, f));
    let [(fx, sx), (fy, sy), (f_n, sn), (f_t, st)] = [
        s(|k| k.force.per_width.fx),
        s(|k| k.force.per_width.fy),
        s(|k| k.force.per_width.f_n),
        s(|k| k.force.per_width.f_t),
    ];
    (
        ForceComponents { fx, fy, f_n, f_t },
        ForceComponents {
            fx: sx,
            fy: sy,
            f_n: sn,
            f_t: st,
        },
    )
}

/// The ESPM force per unit width, averaged over the windows.
pub fn mean_force(result: &PostResult) -> ForceComponents {
    components_stats(result).0
}

impl ForcesReport {
    /// The report of a solve: forces averaged over the windows, the last window's settings,
    /// the caller's warnings (reader, binning) then each window's.
    pub fn new(
        result: &PostResult,
        input: &PostInput,
        scene: &Scene,
        warnings: &[String],
        provenance: Provenance,
    ) -> anyhow::Result<ForcesReport> {
        let last = result.kinetics.last().context("no time window")?;
        let (espm, spread) = components_stats(result);
        let several = result.kinetics.len() > 1;
        let mut all = warnings.to_vec();
        for (n, k) in result.kinetics.iter().enumerate() {
            let tag = if several {
                format!("window {n}: ")
            } else {
                String::new()
            };
            all.extend(k.warnings.iter().map(|w| format!("{tag}{w}")));
        }
        let windows = several.then(|| {
            result
                .kinetics
                .iter()
                .zip(&input.field.windows)
                .zip(&input.dem)
                .map(|((k, w), d)| WindowForces {
                    t_start: w.t_start,
                    t_end: w.t_end,
                    espm: k.force.per_width,
                    dem: *d,
                })
                .collect()
        });
        Ok(ForcesReport {
            espm,
            espm_total: espm.scaled(scene.plough.width),
            dem: mean_dem(&input.dem),
            windows,
            espm_spread: several.then_some(spread),
            sensitivity: None,
            settings: last.settings(scene),
            predictors: predictors::predict(&predictors::wedge_of(last, scene)),
            provenance,
            warnings: all,
        })
    }

    /// The text of `forces.json` (pretty, keys sorted). A non-finite number (which
    /// serde_json would write as `null`) is refused, naming its key; only a window without
    /// plough forces has a `null` (its `dem`).
    pub fn to_json(&self) -> Result<String, KineticsError> {
        let json = |e: serde_json::Error| KineticsError::Json(e.to_string());
        let value = serde_json::to_value(self).map_err(json)?;
        let mut checked = value.clone();
        let windows = checked.get_mut("windows").and_then(|w| w.as_array_mut());
        for w in windows.into_iter().flatten() {
            if let Some(m) = w.as_object_mut().filter(|m| m["dem"].is_null()) {
                m.remove("dem");
            }
        }
        if let Some(at) = crate::kinetics::force::non_finite(&checked, "") {
            return Err(KineticsError::NonFinite { what: at });
        }
        serde_json::to_string_pretty(&value).map_err(json)
    }

    /// Writes `forces.json` at `path` (through a temporary file and a rename); nothing is
    /// written when a number is not finite.
    pub fn write(&self, path: &std::path::Path) -> anyhow::Result<()> {
        crate::util::fs::write_atomic(path, self.to_json()?.as_bytes())?;
        Ok(())
    }

    /// The report of one window's kinetics `k` alone, with the direct DEM force `dem`.
    pub fn of_window(
        k: &KineticsResult,
        scene: &Scene,
        dem: Option<DemForce>,
        provenance: Provenance,
    ) -> ForcesReport {
        ForcesReport {
            espm: k.force.per_width,
            espm_total: k.force.total,
            dem,
            windows: None,
            espm_spread: None,
            sensitivity: None,
            settings: k.settings(scene),
            predictors: predictors::predict(&predictors::wedge_of(k, scene)),
            provenance,
            warnings: k.warnings.clone(),
        }
    }
}

/// The summary: the time window, the forces (ESPM, and DEM when present) and the warnings.
impl fmt::Display for ForcesReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = &self.provenance;
        if let (Some(t0), Some(t1)) = (p.from_time, p.to_time) {
            let windows = self.windows.as_ref().map_or(1, Vec::len);
            writeln!(
                f,
                "time window: t = {t0:.4} to {t1:.4} ({} frames, {windows} window(s))",
                p.frames
            )?;
        }
        writeln!(
            f,
            "method: {} (docs/METHOD.md §4.10){}",
            self.settings.method,
            {
                let options = self
                    .settings
                    .extra
                    .get("options")
                    .and_then(|o| o.as_array());
                let names: Vec<&str> = options
                    .into_iter()
                    .flatten()
                    .filter_map(|v| v.as_str())
                    .collect();
                if names.is_empty() {
                    String::new()
                } else {
                    format!(", options: {}", names.join(", "))
                }
            }
        )?;
        let e = &self.espm;
        writeln!(
            f,
            "ESPM force per unit width: Fx = {:.6}, Fy = {:.6}, FN = {:.6}, FT = {:.6}",
            e.fx, e.fy, e.f_n, e.f_t
        )?;
        if let Some(d) = &self.dem {
            writeln!(
                f,
                "DEM force per unit width:  Fx = {:.6} ± {:.6}, Fy = {:.6} ± {:.6} ({} frames)",
                d.fx, d.fx_stderr, d.fy, d.fy_stderr, d.frames
            )?;
            match (&d.front, &d.back) {
                (Some(front), Some(back)) => {
                    write_side(f, "front of the blade", front)?;
                    if let Some(above) = &d.front_above_tip {
                        write_side(f, "front above the tip (ESPM's face)", above)?;
                    }
                    write_side(f, "back of the blade", back)?;
                }
                _ => writeln!(
                    f,
                    "DEM force front/back of the blade: unavailable (the dumps have no contact \
                     lists of the plough: compute pair/gran/local pos id force, docs/ENGINES.md)"
                )?,
            }
        }
        let face = crate::kinetics::Face::new(self.settings.alpha_deg);
        let dem_delta = self.dem.as_ref().map_or(String::new(), |d| {
            let c = ForceComponents::from_vector(&face, [d.fx, d.fy]);
            format!(", DEM {:.1} deg", c.delta_deg())
        });
        writeln!(
            f,
            "face friction delta = atan(FT/-FN): ESPM {:.1} deg{dem_delta}",
            e.delta_deg()
        )?;
        writeln!(f, "{}", self.predictors)?;
        for w in &self.warnings {
            writeln!(f, "warning: {w}")?;
        }
        Ok(())
    }
}

/// One side's line of the summary: lab and face components, δ = atan(F_T / −F_N).
fn write_side(f: &mut fmt::Formatter<'_>, name: &str, s: &SideForce) -> fmt::Result {
    let c = s.force;
    let delta = match c.delta_deg() {
        d if d.is_finite() => format!("{d:.2} deg"),
        _ => "undefined (no force)".to_string(),
    };
    writeln!(
        f,
        "  DEM {name}: Fx = {:.6} ± {:.6}, Fy = {:.6} ± {:.6}, FN = {:.6} ± {:.6}, \
         FT = {:.6} ± {:.6}, delta = {delta} ({} frames)",
        c.fx, s.fx_stderr, c.fy, s.fy_stderr, c.f_n, s.fn_stderr, c.f_t, s.ft_stderr, s.frames
    )
}

/// The DEM force over all windows (frame-weighted), with the standard error of that mean.
fn mean_dem(d: &[Option<DemForce>]) -> Option<DemForce> {
    let all: Vec<DemForce> = d.iter().flatten().copied().collect();
    let p = crate::util::stats::Pooled::new(&all, |d| d.frames)?;
    Some(DemForce {
        fx: p.mean(|d| d.fx),
        fy: p.mean(|d| d.fy),
        fx_stderr: p.stderr(|d| d.fx_stderr),
        fy_stderr: p.stderr(|d| d.fy_stderr),
        frames: all.iter().map(|d| d.frames).sum(),
        front: SideForce::pooled(&all.iter().filter_map(|d| d.front).collect::<Vec<_>>()),
        back: SideForce::pooled(&all.iter().filter_map(|d| d.back).collect::<Vec<_>>()),
        front_above_tip: SideForce::pooled(
            &all.iter()
                .filter_map(|d| d.front_above_tip)
                .collect::<Vec<_>>(),
        ),
    })
}
