//! `--plots`: field maps of the last window (paper Figs. 5, 6, 13, 14, 16): V_x, V_y, the
//! components of D, |D| and the pressure with the yield boundary |D| = |D|_c, and the
//! dilatation, each with the plough's face and the free surface drawn. Nodes with no value are
//! NaN, drawn in the mask grey: the invalid nodes (too few grains, behind the face) in every
//! map, and for the pressure also the nodes above the free surface, where p = 0 is no
//! measurement. The yield boundary is the contour of the window's |D| over the bed's nodes at
//! the threshold the kinetics used (|D|_c = β|D|_max, `KineticsResult::dnorm_c`).

use super::post::PostResult;
use crate::kinematics::Kinematics;
use crate::kinetics::yield_region::material;
use crate::kinetics::{Face, KineticsResult};
use crate::plot::{FieldMap, Labels, Overlay, contour, field_map};
use crate::scene::{Plane, Scene, Units};
use anyhow::Context;
use std::path::{Path, PathBuf};

/// Unit names of the maps' quantities.
struct MapUnits {
    length: &'static str,
    rate: &'static str,
    speed: &'static str,
    /// A stress: force per length of the plane in 2D (ρ is a mass per area), force per area
    /// of a 3D slab (ρ per volume); the forces integrated from it are per unit width.
    stress: &'static str,
}

fn units(scene: &Scene) -> MapUnits {
    match scene.units {
        Units::Si => MapUnits {
            length: "m",
            rate: "1/s",
            speed: "m/s",
            stress: if scene.plane == Plane::Xz {
                "Pa"
            } else {
                "N/m"
            },
        },
        Units::Lj => MapUnits {
            length: "d.u.",
            rate: "1/t.u.",
            speed: "d.u./t.u.",
            stress: "LJ stress units",
        },
    }
}

/// `values` where `keep`, NaN elsewhere.
fn masked(values: &[f64], keep: &[bool]) -> Vec<f64> {
    values
        .iter()
        .zip(keep)
        .map(|(&v, &k)| if k { v } else { f64::NAN })
        .collect()
}

/// The yield boundary: the contour |D| = |D|_c of |D| over the bed's nodes (none when nothing
/// flows).
fn yield_boundary(kin: &Kinematics, k: &KineticsResult, scene: &Scene) -> Overlay {
    let bed = material(kin, &Face::new(scene.plough.angle_deg), &k.surface);
    let segments = if k.dnorm_c > 0.0 {
        contour(&kin.grid, &masked(&kin.dnorm, &bed), k.dnorm_c)
    } else {
        Vec::new()
    };
    Overlay::segments(
        format!(
            "yield boundary |D| = |D|_c = β|D|_max, β = {}",
            scene.espm.beta
        ),
        &segments,
    )
}

/// Writes the maps into `out/plots/`; returns the files written.
pub fn field_maps(out: &Path, result: &PostResult, scene: &Scene) -> anyhow::Result<Vec<PathBuf>> {
    let kin = result.kinematics.last().context("no time window")?;
    let k = result.kinetics.last().context("no time window")?;
    let g = &kin.grid;
    let surface = Overlay::broken_line(
        "free surface".into(),
        (0..g.nx).map(|ix| k.surface.ys[ix].map(|y| (g.x(ix), y))),
    );
    let boundary = yield_boundary(kin, k, scene);
    let u = units(scene);
    let field = |v: &[f64]| masked(v, &kin.valid);
    // The kinematic maps, masked where invalid: (file name, title, the colour bar's symbol,
    // field, its unit, with the yield boundary).
    #[rustfmt::skip]
    let kinematic = [
        ("vx", "V_x, plough frame (Fig. 5a)", "V_x", &kin.vx, u.speed, false),
        ("vy", "V_y, plough frame (Fig. 5b)", "V_y", &kin.vy, u.speed, false),
        ("Dxx", "D_xx (Fig. 6a)", "D_xx", &kin.dxx, u.rate, false),
        ("Dyy", "D_yy (Fig. 6b)", "D_yy", &kin.dyy, u.rate, false),
        ("Dxy", "D_xy (Fig. 6c)", "D_xy", &kin.dxy, u.rate, false),
        ("Dnorm", "|D| and the yield boundary (Fig. 14)", "|D|", &kin.dnorm, u.rate, true),
        ("dilatation", "Dilatation rate tr D (Fig. 13)", "tr D", &kin.dilatation, u.rate, false),
    ];
    // (file name, title, values with NaN where masked, colour-bar label, with the boundary)
    let mut maps: Vec<(&str, &str, Vec<f64>, String, bool)> = kinematic
        .into_iter()
        .map(|(name, title, sym, v, unit, b)| (name, title, field(v), format!("{sym} ({unit})"), b))
        .collect();
    maps.push((
        "pressure",
        "Pressure p from (5.6), the bed below the free surface (Fig. 16b)",
        masked(&k.pressure, &super::post::bed_mask(k)),
        format!("p, a stress ({})", u.stress),
        true,
    ));
    let dir = out.join("plots");
    let mut written = Vec::new();
    let axis = |a: &str| format!("{a} from the tip ({})", u.length);
    for (name, title, values, bar, with_boundary) in maps {
        let mut overlays = vec![surface.clone()];
        if with_boundary {
            overlays.push(boundary.clone());
        }
        let valid: Vec<bool> = values.iter().map(|v| v.is_finite()).collect();
        let map = FieldMap {
            grid: g,
            values: &values,
            valid: &valid,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masked_values_are_nan_not_zero() {
        let m = masked(&[1.0, 0.0, 3.0], &[true, false, true]);
        assert_eq!(m[0], 1.0);
        assert!(m[1].is_nan());
        assert_eq!(m[2], 3.0);
    }

    #[test]
    fn a_stress_is_labelled_per_length_in_2d_and_per_area_in_3d() {
        let mut scene = Scene {
            units: Units::Lj,
            ..Scene::default()
        };
        assert_eq!(units(&scene).stress, "LJ stress units");
        scene.units = Units::Si;
        scene.plane = Plane::Xy;
        assert_eq!(units(&scene).stress, "N/m");
        scene.plane = Plane::Xz;
        assert_eq!(units(&scene).stress, "Pa");
    }
}
