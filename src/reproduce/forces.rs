//! Figs. 17 (F_x, F_y against v_c, the DEM's and ESPM's) and 19 (ESPM with φ = ψ of eq. 6.1),
//! by `studies::sweep` on runs of the store, for the paper's two materials: μ = 0.07 with
//! φ = 21.3° (steel balls) and μ = 0.3 with φ = 30° (gravel). Each run's steady window is one
//! time window. The DEM force is the total on the plough (the front/back split is another
//! branch's).
//!
//! Criteria, set before the runs: Fig. 17, a qualitative match is the same sign of F_x and
//! F_y in both and the same trend with v_c (|F| grows with v_c in both, or in neither); it is
//! reproduced when ESPM is also within a factor 2 of the DEM at every speed. Fig. 19: φ = ψ
//! improves the match when |ESPM F_x − DEM F_x| shrinks at the lowest speed.
//!
//! Outputs: `DIR/fig17/mu0.07/` and `mu0.3/` (`sweep.csv`, `sweep.md`, `sweep.png`),
//! `DIR/fig19/phi.csv` and `phi.png` (F against φ on the base run, with the DEM force).

use super::scenes::{Material, with_mu};
use super::{Ctx, Row, Verdict, num};
use crate::kinetics::rheology::phi_tensile_deg;
use crate::plot::{Labels, Series, lines};
use crate::studies::post;
use crate::studies::short;
use crate::studies::sweep::{Sweep, SweepPlan, sweep};
use crate::studies::table::{Cell, Table};
use crate::studies::variant::{Variant, vary};
use std::rc::Rc;

/// The sweep of material `m` over its speeds, once per command.
pub fn sweep_of(ctx: &Ctx, m: &Material) -> anyhow::Result<Rc<Sweep>> {
    let name = format!("mu{}", short(m.mu));
    if let Some(s) = ctx.sweeps.borrow().get(&name) {
        return Ok(s.clone());
    }
    let mut base = with_mu(&ctx.base, m.mu)?;
    base.espm.phi_deg = m.phi;
    let out = ctx.out.join("fig17").join(&name);
    for &v in &m.speeds {
        let label = format!("vc{}", short(v));
        let scene = vary(&base, &Variant::speed(v), &label)?;
        ctx.store.link(&out, &label, &scene)?;
    }
    let s = Rc::new(sweep(&SweepPlan {
        scene: base,
        speeds: m.speeds.clone(),
        out,
        opts: Default::default(),
        avg: Ctx::averaging(false),
    })?);
    ctx.sweeps.borrow_mut().insert(name, s.clone());
    Ok(s)
}

/// v_c, ESPM (F_x, F_y) and the DEM's, at one speed; ESPM's `None` where its kinetics were
/// refused.
type SpeedForces = (f64, Option<[f64; 2]>, Option<[f64; 2]>);

/// v_c, ESPM (F_x, F_y) and the DEM's, at a speed with both.
type BothForces = (f64, [f64; 2], [f64; 2]);

/// ESPM and DEM (F_x, F_y) per speed of a sweep's plain run.
fn forces(s: &Sweep) -> Vec<SpeedForces> {
    s.rows
        .iter()
        .map(|r| {
            (
                r.speed,
                r.espm().map(|f| f.vector()),
                r.dem.map(|d| d.vector()),
            )
        })
        .collect()
}

/// The speeds of `s` where the kinetics refused the scene's φ, each with the reason.
fn refused(s: &Sweep) -> Vec<String> {
    s.rows
        .iter()
        .filter(|r| r.espm().is_none())
        .flat_map(|r| r.variants.iter().take(1).flat_map(|v| v.warnings.clone()))
        .collect()
}

/// Runs Fig. 17.
pub fn run_sweep(ctx: &Ctx, _dir: &std::path::Path) -> anyhow::Result<Vec<Row>> {
    let mut rows = Vec::new();
    for m in &ctx.lists.materials {
        let s = sweep_of(ctx, m)?;
        let all = forces(&s);
        let ratios: Vec<String> = all
            .iter()
            .map(|(v, e, d)| match (e, d) {
                (Some(e), Some(d)) => format!(
                    "v_c {}: ESPM/DEM F_x {}, F_y {}",
                    short(*v),
                    num(e[0] / d[0]),
                    num(e[1] / d[1])
                ),
                (None, _) => format!("v_c {}: no ESPM force (kinetics refused)", short(*v)),
                (_, None) => format!("v_c {}: no DEM force", short(*v)),
            })
            .collect();
        // The criteria are judged on the speeds with both forces; a refused speed caps the
        // verdict at partly.
        let f: Vec<BothForces> = all
            .iter()
            .filter_map(|(v, e, d)| Some((*v, (*e)?, (*d)?)))
            .collect();
        let same_sign = f
            .iter()
            .all(|(_, e, d)| e[0].signum() == d[0].signum() && e[1].signum() == d[1].signum());
        let grows = |pick: &dyn Fn(&BothForces) -> f64| {
            f.windows(2).all(|w| pick(&w[1]).abs() >= pick(&w[0]).abs())
        };
        let trend = f.len() >= 2 && grows(&|r| r.1[0]) == grows(&|r| r.2[0]);
        let within = f
            .iter()
            .all(|(_, e, d)| (0..2).all(|c| (0.5..=2.0).contains(&(e[c] / d[c]))));
        let refusals = refused(&s);
        let verdict = Verdict::of(
            same_sign && trend && within && refusals.is_empty(),
            same_sign && trend,
        );
        rows.push(Row {
            figure: "17".into(),
            statement: format!(
                "ESPM (φ = {}°) matches the DEM (μ = {}) qualitatively, with quantitative \
                 deviations (Fig. 17{})",
                m.phi,
                m.mu,
                if m.mu < 0.1 { "a, steel" } else { "b, gravel" }
            ),
            ours: ratios.join("; "),
            how: format!(
                "built-in DEM, scene `{}` at μ = {}, v_c = {}; steady window; `studies::sweep`; \
                 same signs and trend = qualitative, within a factor 2 = reproduced; \
                 fig17/mu{}/sweep.csv",
                if ctx.quick { "quick" } else { "paper" },
                m.mu,
                m.speeds
                    .iter()
                    .map(|v| short(*v))
                    .collect::<Vec<_>>()
                    .join(", "),
                short(m.mu)
            ),
            verdict: verdict.clone(),
            reason: match (&verdict, refusals.is_empty()) {
                (Verdict::Reproduced, _) => String::new(),
                (Verdict::Partly, true) => "the signs and trend agree, ESPM is off by more \
                                            than a factor 2 at some speed"
                    .into(),
                (Verdict::Partly, false) => format!(
                    "the signs and trend agree where ESPM has a force{}; {}",
                    if within {
                        ""
                    } else {
                        " (off by more than a factor 2 at some speed)"
                    },
                    refusals.join("; ")
                ),
                _ => std::iter::once(
                    "the signs or the trend with v_c differ between ESPM and the DEM".to_string(),
                )
                .chain(refusals.iter().cloned())
                .collect::<Vec<_>>()
                .join("; "),
            },
        });
    }
    for m in &ctx.lists.materials {
        let s = sweep_of(ctx, m)?;
        rows.push(slope_row(m.mu, &s));
    }
    Ok(rows)
}

/// How much steeper |F| must rise above √(2gH) than below it for "forces increase sharply
/// from this point onwards" (§6.1.1), set before the runs: a slope ratio of at least 2.
const SHARPER: f64 = 2.0;

/// Slope of |F_x| (component 0) or |F_y| (1) against v_c below and at-or-above `v_star`,
/// for ESPM (`dem = false`) or the DEM, and their ratio (above / below).
fn slope_ratio(f: &[SpeedForces], v_star: f64, dem: bool, c: usize) -> Option<(f64, f64, f64)> {
    let pts: Vec<(f64, f64)> = f
        .iter()
        .filter_map(|(v, e, d)| if dem { *d } else { *e }.map(|f| (*v, f[c].abs())))
        .collect();
    match crate::studies::sweep::slope_change(&pts, v_star) {
        (Some(lo), Some(hi)) => Some((lo, hi, hi / lo)),
        _ => None,
    }
}

/// Fig. 17's knee (§6.1.1): the slopes of |F_x| and |F_y| against v_c below and above
/// √(2gH), DEM and ESPM. Reproduced when |F_x| rises at least [`SHARPER`] times as steeply
/// above as below in both; partly when in one.
fn slope_row(mu: f64, s: &Sweep) -> Row {
    let f = forces(s);
    let v_star = s.v_star;
    let below = f.iter().filter(|r| r.0 <= v_star).count();
    let above = f.iter().filter(|r| r.0 >= v_star).count();
    let name = ["F_x", "F_y"];
    let mut parts = vec![format!("√(2gH) = {}", num(v_star))];
    // Per engine (DEM, ESPM): whether |F_x| rises at least SHARPER times as steeply above.
    let mut sharp = [None, None];
    for (e, (who, dem)) in [("DEM", true), ("ESPM", false)].into_iter().enumerate() {
        for (c, n) in name.iter().enumerate() {
            match slope_ratio(&f, v_star, dem, c) {
                Some((lo, hi, r)) => {
                    parts.push(format!(
                        "{who} |{n}|: slope {} below, {} above, ratio {}",
                        num(lo),
                        num(hi),
                        num(r)
                    ));
                    if c == 0 {
                        sharp[e] = Some(r >= SHARPER);
                    }
                }
                None => parts.push(format!("{who} |{n}|: too few speeds")),
            }
        }
    }
    let refusals = refused(s);
    let verdict = match sharp {
        [None, _] => Verdict::NotYetRun,
        [Some(d), Some(e)] => Verdict::of(d && e, d || e),
        // ESPM refused at too many speeds for a slope: the DEM alone, at most partly.
        [Some(d), None] => Verdict::of(false, d),
    };
    let n_sharp = sharp.iter().flatten().filter(|&&b| b).count();
    let speeds: Vec<String> = f.iter().map(|r| short(r.0)).collect();
    Row {
        figure: "17".into(),
        statement: "the forces' slope changes near v_c = √(2gh) ≈ 5: they increase sharply from \
                    there on, in the DEM and ESPM alike (§6.1.1)"
            .into(),
        ours: parts.join("; "),
        how: format!(
            "least-squares slopes of |F| against v_c over v_c ≤ √(2gH) and v_c ≥ √(2gH) \
             (H = plough depth; the paper's h ≈ 15, the bed, gives 5.5), v_c = {}, μ = {}; \
             a ratio above/below ≥ {SHARPER} in |F_x| = sharper, set before the runs; \
             fig17/mu{}/sweep.md",
            speeds.join(", "),
            short(mu),
            short(mu),
        ),
        verdict: verdict.clone(),
        reason: match verdict {
            Verdict::NotYetRun => format!(
                "needs at least two speeds on each side of √(2gH); {below} below, {above} above \
                 (v_c ≤ 2: 5x the steps of v_c = 10 each; cost in the runs table)"
            ),
            Verdict::Reproduced => String::new(),
            _ => std::iter::once(format!(
                "|F_x| rises at least {SHARPER}x as steeply above √(2gH) in {n_sharp} of DEM and \
                 ESPM{}",
                if sharp[1].is_none() {
                    " (ESPM: too few speeds with a force)"
                } else {
                    ""
                }
            ))
            .chain(refusals)
            .collect::<Vec<_>>()
            .join("; "),
        },
    }
}

/// Runs Fig. 19.
pub fn run_psi(ctx: &Ctx, dir: &std::path::Path) -> anyhow::Result<Vec<Row>> {
    let mut rows = Vec::new();
    for m in &ctx.lists.materials {
        let s = sweep_of(ctx, m)?;
        let r = &s.rows[0];
        let espm = r.espm().map(|f| f.fx.mean);
        let psi = r.variants.iter().find(|v| v.name == "psi");
        let dem = r.dem.map(|d| d.fx.mean);
        // beyond φ = 42.2° (k > √2) the rheology is tensile and (5.6) singular: a force
        // computed there is not one (the sweep's table leaves it empty too)
        let with_psi = psi
            .filter(|v| v.phi_deg < phi_tensile_deg())
            .and_then(|v| v.forces.as_ref())
            .map(|f| f.espm.fx.mean);
        let (ours, verdict, reason) = match (dem, with_psi, psi, espm) {
            (Some(d), Some(p), Some(v), Some(e)) => {
                let better = (p - d).abs() < (e - d).abs();
                (
                    format!(
                        "v_c {}: ψ = {}°; F_x DEM {}, ESPM φ = {}° {}, φ = ψ {}",
                        short(r.speed),
                        num(v.phi_deg),
                        num(d),
                        m.phi,
                        num(e),
                        num(p)
                    ),
                    Verdict::of(better, false),
                    if better {
                        String::new()
                    } else {
                        "φ = ψ moves ESPM away from the DEM".into()
                    },
                )
            }
            (_, _, _, None) => (
                format!("v_c {}: no ESPM force at φ = {}°", short(r.speed), m.phi),
                Verdict::NotYetRun,
                refused(&s).join("; "),
            ),
            (_, _, v, _) => (
                format!(
                    "v_c {}: ψ = {}°: no ESPM force with it",
                    short(r.speed),
                    v.map_or("—".into(), |v| num(v.phi_deg))
                ),
                Verdict::NotReproduced,
                v.map_or("no DEM force".into(), |v| {
                    format!(
                        "ψ of eq. 6.1 as printed (tan ψ = F_N / F_T) is {}°, beyond 42.2° where k \
                         > √2 and (5.6) is singular{}",
                        num(v.phi_deg),
                        if v.warnings.is_empty() {
                            String::new()
                        } else {
                            format!(": {}", v.warnings.join("; "))
                        }
                    )
                }),
            ),
        };
        rows.push(Row {
            figure: "19".into(),
            statement: format!(
                "with φ = ψ (eq. 6.1) the match with the DEM improves at low speed (μ = {})",
                m.mu
            ),
            ours,
            how: "`studies::psi` on the lowest speed of the Fig. 17 sweep; fig17/mu*/sweep.csv"
                .into(),
            verdict,
            reason,
        });
    }
    rows.push(phi_sensitivity(ctx, dir)?);
    Ok(rows)
}

/// F against φ on the base run (v_c = 10), with the DEM force: how much φ moves ESPM.
fn phi_sensitivity(ctx: &Ctx, dir: &std::path::Path) -> anyhow::Result<Row> {
    let run = ctx.open(&ctx.base, false)?;
    let mut t = Table::new(&["phi_deg", "espm_fx", "espm_fy", "dem_fx", "dem_fy"]);
    let mut pts = [Vec::new(), Vec::new()];
    let mut dem = None;
    let mut refused = Vec::new();
    for &phi in &ctx.lists.phi {
        let mut s = ctx.base.clone();
        s.espm.phi_deg = phi;
        // near φ = 42.2° (k = √2) the pressure ODE may diverge: that φ has no force
        let e = match post::solve(&run, &s) {
            Ok((_, f)) => {
                dem = f.dem.map(|d| d.vector());
                let e = f.espm.vector();
                pts[0].push((phi, e[0]));
                pts[1].push((phi, e[1]));
                Some(e)
            }
            Err(err) => {
                refused.push(format!("φ = {}°: {err:#}", short(phi)));
                None
            }
        };
        t.push(vec![
            phi.into(),
            Cell::from(e.map(|e| e[0])),
            Cell::from(e.map(|e| e[1])),
            Cell::from(dem.map(|d| d[0])),
            Cell::from(dem.map(|d| d[1])),
        ]);
    }
    t.write_csv(&dir.join("phi.csv"))?;
    let mut series: Vec<Series> = ["ESPM F_x", "ESPM F_y"]
        .iter()
        .zip(&pts)
        .map(|(l, p)| Series {
            label: l.to_string(),
            points: p.clone(),
            errors: None,
            markers_only: false,
        })
        .collect();
    let (lo, hi) = (ctx.lists.phi[0], *ctx.lists.phi.last().unwrap_or(&0.0));
    if let Some(d) = dem {
        for (c, l) in ["DEM F_x", "DEM F_y"].iter().enumerate() {
            series.push(Series {
                label: l.to_string(),
                points: vec![(lo, d[c]), (hi, d[c])],
                errors: None,
                markers_only: false,
            });
        }
    }
    lines(
        &dir.join("phi"),
        &Labels {
            title: "ESPM force against φ (μ = 0.3, v_c = 10)".into(),
            x: "φ (degrees)".into(),
            y: "force per unit width (LJ units)".into(),
        },
        &series,
    )?;
    let fx = &pts[0];
    anyhow::ensure!(
        fx.len() >= 2,
        "fewer than two φ gave a force: {}",
        refused.join("; ")
    );
    let (lo, hi) = (fx[0].0, fx[fx.len() - 1].0);
    let slope = (fx[fx.len() - 1].1 - fx[0].1) / (hi - lo) / fx[0].1;
    Ok(Row {
        figure: "19".into(),
        statement: "(Fig. 19's premise) ESPM's force depends on φ, so φ = ψ changes it".into(),
        ours: format!(
            "ESPM F_x moves by {} of F_x({}°) per degree of φ over {}°–{}°",
            num(slope),
            short(lo),
            short(lo),
            short(hi)
        ),
        how: "the base run (μ = 0.3, v_c = 10) solved at each φ; fig19/phi.csv".into(),
        verdict: Verdict::Partly,
        reason: format!(
            "a measurement for the ψ rows above, not a number the paper gives{}",
            if refused.is_empty() {
                String::new()
            } else {
                format!("; no force at {}", refused.join("; "))
            }
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::post::{ForceSummary, Forces};
    use crate::studies::psi::PsiVariant;
    use crate::studies::runs::RunRecord;
    use crate::studies::sweep::SweepRow;

    /// A sweep's row at speed `v` with the DEM force `dem` and, unless `None`, ESPM's.
    fn row(v: f64, dem: [f64; 2], espm: Option<[f64; 2]>) -> SweepRow {
        let dem = Some(Forces::from_windows(&[dem], 50.0));
        let variant = match espm {
            Some(e) => PsiVariant {
                name: "phi",
                phi_deg: 30.0,
                forces: Some(ForceSummary {
                    windows: 1,
                    espm: Forces::from_windows(&[e], 50.0),
                    dem,
                }),
                warnings: Vec::new(),
            },
            None => PsiVariant::refused("phi", 30.0, format!("v_c = {v}: diverged")),
        };
        SweepRow {
            speed: v,
            run: RunRecord {
                label: format!("vc{v}"),
                dir: Default::default(),
                grains: 1,
                frames: 1,
                settled: false,
                cost: Default::default(),
                settle_cpu: 0.0,
                warnings: Vec::new(),
                reused: false,
            },
            post_cpu: 0.0,
            dem,
            variants: vec![variant],
        }
    }

    fn sweep(rows: Vec<SweepRow>) -> Sweep {
        Sweep {
            rows,
            table: Table::new(&["v_c"]),
            v_star: 4.47,
            outputs: Vec::new(),
        }
    }

    /// |F| rising 1 per unit v_c below the knee and 4 above it: sharper, by a ratio of 4.
    fn knee(v: f64) -> [f64; 2] {
        let f = if v < 4.47 { v } else { 4.47 + 4.0 * (v - 4.47) };
        [-f, -0.5 * f]
    }

    #[test]
    fn the_knee_is_reproduced_when_both_rise_sharply_and_partly_when_espm_is_refused() {
        let speeds = [2.0, 3.0, 5.0, 10.0];
        let both = sweep(
            speeds
                .iter()
                .map(|&v| row(v, knee(v), Some(knee(v))))
                .collect(),
        );
        let r = slope_row(0.3, &both);
        assert_eq!(r.verdict, Verdict::Reproduced, "{}", r.ours);
        assert!(
            r.ours
                .contains("DEM |F_x|: slope 1.00 below, 4.00 above, ratio 4.00"),
            "{}",
            r.ours
        );
        // ESPM refused at v_c = 2: one speed below is left, too few for its slope.
        let refused = sweep(
            speeds
                .iter()
                .map(|&v| row(v, knee(v), (v > 2.0).then(|| knee(v))))
                .collect(),
        );
        let r = slope_row(0.3, &refused);
        assert_eq!(r.verdict, Verdict::Partly, "{}", r.ours);
        assert!(r.ours.contains("ESPM |F_x|: too few speeds"), "{}", r.ours);
        assert!(r.reason.contains("v_c = 2: diverged"), "{}", r.reason);
        // A straight line has no knee: not reproduced.
        let line = sweep(
            speeds
                .iter()
                .map(|&v| row(v, [-v, -v], Some([-v, -v])))
                .collect(),
        );
        assert_eq!(slope_row(0.3, &line).verdict, Verdict::NotReproduced);
    }
}
