//! `--plots`: field maps of the last window (paper Figs. 5, 6, 13, 14, 16): V_x, V_y, the
//! components of D, |D| with the yield boundary X_b(Y), the pressure and the dilatation, each
//! with the plough's face and the free surface drawn and the masked nodes grey.

use super::post::PostResult;
use crate::plot::{FieldMap, Labels, field_map};
use crate::scene::Scene;
use anyhow::Context;
use std::path::{Path, PathBuf};

/// Writes the maps into `out/plots/`; returns the files written.
pub fn field_maps(out: &Path, result: &PostResult, scene: &Scene) -> anyhow::Result<Vec<PathBuf>> {
    let kin = result.kinematics.last().context("no time window")?;
    let k = result.kinetics.last().context("no time window")?;
    let g = &kin.grid;
    let surface: Vec<(f64, f64)> = (0..g.nx)
        .filter_map(|ix| k.surface.ys[ix].map(|y| (g.x(ix), y)))
        .collect();
    let boundary: Vec<(f64, f64)> = (0..g.ny)
        .filter_map(|iy| k.yield_boundary[iy].map(|x| (x, g.y(iy))))
        .collect();
    let has_p: Vec<bool> = k.pressure.iter().map(|p| p.is_finite()).collect();
    let u = if scene.units == crate::scene::Units::Si {
        ("m", "1/s", "m/s", "Pa")
    } else {
        ("d.u.", "1/t.u.", "d.u./t.u.", "p.u.")
    };
    // (file name, title, values, valid, colour-bar label, with the yield boundary)
    type Map<'a> = (&'a str, &'a str, &'a [f64], &'a [bool], String, bool);
    let maps: [Map; 8] = [
        (
            "vx",
            "V_x, plough frame (Fig. 5a)",
            &kin.vx,
            &kin.valid,
            format!("V_x ({})", u.2),
            false,
        ),
        (
            "vy",
            "V_y, plough frame (Fig. 5b)",
            &kin.vy,
            &kin.valid,
            format!("V_y ({})", u.2),
            false,
        ),
        (
            "Dxx",
            "D_xx (Fig. 6a)",
            &kin.dxx,
            &kin.valid,
            format!("D_xx ({})", u.1),
            false,
        ),
        (
            "Dyy",
            "D_yy (Fig. 6b)",
            &kin.dyy,
            &kin.valid,
            format!("D_yy ({})", u.1),
            false,
        ),
        (
            "Dxy",
            "D_xy (Fig. 6c)",
            &kin.dxy,
            &kin.valid,
            format!("D_xy ({})", u.1),
            false,
        ),
        (
            "Dnorm",
            "|D| and the yield boundary (Fig. 14)",
            &kin.dnorm,
            &kin.valid,
            format!("|D| ({})", u.1),
            true,
        ),
        (
            "dilatation",
            "Dilatation rate tr D (Fig. 13)",
            &kin.dilatation,
            &kin.valid,
            format!("tr D ({})", u.1),
            false,
        ),
        (
            "pressure",
            "Pressure p from (5.6) (Fig. 16b)",
            &k.pressure,
            &has_p,
            format!("p ({} per unit width)", u.3),
            true,
        ),
    ];
    let dir = out.join("plots");
    let mut written = Vec::new();
    let axis = |a: &str| format!("{a} from the tip ({})", u.0);
    for (name, title, values, valid, bar, with_boundary) in maps {
        let mut overlays = vec![("free surface".to_string(), surface.clone())];
        if with_boundary {
            overlays.push((
                format!("yield boundary (beta = {})", scene.espm.beta),
                boundary.clone(),
            ));
        }
        let map = FieldMap {
            grid: g,
            values,
            valid,
            labels: Labels {
                title: title.to_string(),
                x: axis("X"),
                y: axis("Y"),
            },
            bar,
            plough: Some((scene.plough.angle_deg, k.force.y_top)),
            overlays,
        };
        written.extend(field_map(&dir.join(name), &map)?);
    }
    Ok(written)
}
