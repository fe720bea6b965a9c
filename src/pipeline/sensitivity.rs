//! How much the force depends on the method's own knobs: the force again with each
//! open choice of docs/METHOD.md §4 moved one at a time — β 0.02 and 0.1, spar none, 0.5, 0.7 and 0.9, h = 0.25 and 1.0,
//! first-order edge differences, a flat free surface — as a table and a tornado chart.

use super::binned::{BinnedRun, Solved};
use super::post::{Choices, PostInput, solve_windows};
use super::report::mean_force;
use super::run::Plan;
use crate::kinematics::diff::EdgeOrder;
use crate::kinetics::force::ForceComponents;
use crate::plot::{Knob, Panel};
use crate::scene::{Scene, Spar};
use serde::Serialize;

/// One moved knob and the force it gave (or why none).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Variant {
    /// The knob (`beta`, `spar`, `grid`, `edge_differences`, `free_surface`).
    pub knob: &'static str,
    /// Its setting in this variant.
    pub setting: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub espm: Option<ForceComponents>,
    /// Relative change of F_x and F_y from the base run, 100 (F − F_base)/F_base: positive
    /// when the component grows in the base run's direction.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub change_fx_percent: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub change_fy_percent: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// A variant's scene, choices, and whether it needs binning again (a new grid).
struct Move {
    knob: &'static str,
    setting: String,
    scene: Scene,
    choices: Choices,
    rebin: bool,
}

fn moves(plan: &Plan) -> Vec<Move> {
    let base = || plan.scene.clone();
    let with = |knob, setting: &str, f: &dyn Fn(&mut Scene, &mut Choices)| {
        let (mut scene, mut choices) = (base(), plan.choices);
        f(&mut scene, &mut choices);
        let rebin = scene.espm.grid != plan.scene.espm.grid;
        Move {
            knob,
            setting: setting.to_string(),
            scene,
            choices,
            rebin,
        }
    };
    // The near moves (β 0.1, spar 0.5 and 0.7, h 0.25 and 1) are issue 15's robustness knobs;
    // β 0.02 and spar none / 0.9 are the far ones. A move that leaves the base as it is goes.
    let all = vec![
        with("beta", "0.02", &|s, _| s.espm.beta = 0.02),
        with("beta", "0.1", &|s, _| s.espm.beta = 0.1),
        with("spar", "none", &|s, _| s.espm.spar = Spar::None),
        with("spar", "0.5", &|s, _| s.espm.spar = Spar::Value(0.5)),
        with("spar", "0.7", &|s, _| s.espm.spar = Spar::Value(0.7)),
        with("spar", "0.9", &|s, _| s.espm.spar = Spar::Value(0.9)),
        with("grid", "0.25", &|s, _| s.espm.grid = 0.25),
        with("grid", "1.0", &|s, _| s.espm.grid = 1.0),
        with("edge_differences", "first order", &|_, c| {
            c.edge = EdgeOrder::First
        }),
        with("free_surface", "flat at H", &|_, c| c.flat_surface = true),
    ];
    all.into_iter()
        .filter(|m| m.scene.espm != plan.scene.espm || m.choices != plan.choices)
        .collect()
}

/// 100 (v − base)/base: positive when the component grows in the base's direction.
fn percent(v: f64, base: f64) -> Option<f64> {
    (base != 0.0).then(|| 100.0 * (v - base) / base)
}

/// Runs every variant on the binned run (binned again for a new grid), against its base solve.
pub fn variants(plan: &Plan, run: &BinnedRun, base_solve: &Solved) -> Vec<Variant> {
    let base = base_solve.report.espm;
    let base_rho = base_solve
        .result
        .kinetics
        .last()
        .map_or(f64::NAN, |k| k.rho);
    let bar = crate::progress::bar(moves(plan).len() as u64, "sensitivity");
    let out = moves(plan)
        .into_iter()
        .map(|m| {
            let force = one(run, &m, base_rho);
            bar.inc(1);
            let (espm, error) = match force {
                Ok(f) => (Some(f), None),
                Err(e) => (None, Some(format!("{e:#}"))),
            };
            Variant {
                knob: m.knob,
                setting: m.setting,
                change_fx_percent: espm.and_then(|f| percent(f.fx, base.fx)),
                change_fy_percent: espm.and_then(|f| percent(f.fy, base.fy)),
                espm,
                error,
            }
        })
        .collect();
    bar.finish_and_clear();
    out
}

/// The force of one variant. A flat surface has no solid fraction to weigh the bed by, so it
/// keeps the base run's density.
fn one(run: &BinnedRun, m: &Move, base_rho: f64) -> anyhow::Result<ForceComponents> {
    let density = m
        .scene
        .espm
        .density
        .or(m.choices.flat_surface.then_some(base_rho));
    let base_input = run.post_input();
    if !m.rebin {
        let r = solve_windows(&base_input, &m.scene, m.choices, density)?;
        return Ok(mean_force(&r));
    }
    let c = run.rebin(&m.scene, m.scene.espm.grid)?;
    let input = PostInput {
        field: &c.field,
        ..base_input
    };
    Ok(mean_force(&solve_windows(
        &input, &m.scene, m.choices, density,
    )?))
}

/// The tornado's panels: the change of F_x and of F_y, each knob with its settings in the
/// order run (a failed variant has no value).
fn panels(variants: &[Variant]) -> [Panel; 2] {
    let mut knobs: Vec<(&str, Vec<&Variant>)> = Vec::new();
    for v in variants {
        match knobs.iter_mut().find(|k| k.0 == v.knob) {
            Some(k) => k.1.push(v),
            None => knobs.push((v.knob, vec![v])),
        }
    }
    let panel = |name: &str, change: fn(&Variant) -> Option<f64>| Panel {
        title: name.to_string(),
        x: format!("change of {name} from the base run (%; + = larger in magnitude)"),
        knobs: knobs
            .iter()
            .map(|(knob, vs)| Knob {
                name: knob.replace('_', " "),
                settings: vs.iter().map(|v| (v.setting.clone(), change(v))).collect(),
            })
            .collect(),
    };
    [
        panel("F_x", |v| v.change_fx_percent),
        panel("F_y", |v| v.change_fy_percent),
    ]
}

/// The tornado chart of the F_x and F_y changes: a panel each, a bar per setting.
pub fn tornado(
    out: &std::path::Path,
    variants: &[Variant],
) -> anyhow::Result<Vec<std::path::PathBuf>> {
    crate::plot::tornado(
        &out.join("sensitivity_tornado"),
        "Sensitivity of the force to the method's choices",
        &panels(variants),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn variant(knob: &'static str, setting: &str, fx: Option<f64>, fy: Option<f64>) -> Variant {
        Variant {
            knob,
            setting: setting.into(),
            espm: None,
            change_fx_percent: fx,
            change_fy_percent: fy,
            error: None,
        }
    }

    #[test]
    fn the_tornado_has_an_fx_and_an_fy_series_with_every_setting() {
        let v = [
            variant("beta", "0.02", Some(-10.0), Some(4.0)),
            variant("beta", "0.1", Some(12.0), Some(-3.0)),
            variant("free_surface", "flat at H", None, None),
        ];
        let [fx, fy] = panels(&v);
        assert_eq!((fx.title.as_str(), fy.title.as_str()), ("F_x", "F_y"));
        assert_eq!(fx.knobs.len(), 2);
        assert_eq!(
            fx.knobs[0].settings,
            vec![
                ("0.02".to_string(), Some(-10.0)),
                ("0.1".to_string(), Some(12.0))
            ]
        );
        assert_eq!(fy.knobs[0].settings[1], ("0.1".to_string(), Some(-3.0)));
        assert_eq!(fy.knobs[1].name, "free surface");
        assert_eq!(fy.knobs[1].settings, vec![("flat at H".to_string(), None)]);
    }
}
