//! From the binned field to forces and fields (docs/METHOD.md §4.3–4.9): mask behind the face,
//! smooth (R smooth.spline), differentiate, solve the kinetics per window, and write
//! `forces.json` (a [`ForcesReport`]), `fields.h5`, `fields.vti` and an optional profile.

use super::report::ForcesReport;
use crate::grid::{BinnedField, Grid, Window};
use crate::kinematics::Kinematics;
use crate::kinematics::diff::{EdgeOrder, NoSlipFace};
use crate::kinematics::fields::{VelocityField, kinematics};
use crate::kinetics::force::DemForce;
use crate::kinetics::surface::SolidFraction;
use crate::kinetics::{KineticsInput, KineticsResult, SurfaceInput, solve};
use crate::output::FieldSet;
use crate::scene::{MethodOption, Scene};
use crate::smooth::grid::{Smoother, smooth_fields_with};
use crate::util::fs::OutputSet;
use anyhow::Context;
use std::path::PathBuf;

/// The open choices of the method that a run may move (all default to docs/METHOD.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Choices {
    pub edge: EdgeOrder,
    /// A flat free surface at Y = H instead of the measured one.
    pub flat_surface: bool,
}

/// Where the free surface comes from for this input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SurfaceSource {
    /// Measured from each window's solid fraction (dumps, or a field file that has it).
    SolidFraction,
    /// The undisturbed bed surface Y = `plough.depth` (a field file without solid fraction).
    Flat,
}

/// What the post-binning stages need besides the scene.
#[derive(Debug, Clone)]
pub struct PostInput<'a> {
    pub field: &'a BinnedField,
    pub surface: SurfaceSource,
    /// Height of the blade's top above the tip (`None`: H, as for a field input).
    pub blade_top: Option<f64>,
    /// The direct DEM force per window, when the dumps carry plough forces.
    pub dem: Vec<Option<DemForce>>,
}

/// The kinematics and kinetics of every window.
#[derive(Debug, Clone)]
pub struct PostResult {
    pub kinematics: Vec<Kinematics>,
    pub kinetics: Vec<KineticsResult>,
}

/// The velocity of each window, masked behind the face above the tip and smoothed (METHOD.md
/// §4.2–4.3).
pub fn velocity_fields(field: &BinnedField, scene: &Scene) -> anyhow::Result<Vec<VelocityField>> {
    let g = &field.grid;
    let face = crate::kinetics::Face::new(scene.plough.angle_deg);
    let material: Vec<bool> = (0..g.len())
        .map(|k| {
            let (ix, iy) = g.coords(k);
            face.material(g.x(ix), g.y(iy), g.h)
        })
        .collect();
    let smoother = Smoother::of_scene(scene);
    field
        .windows
        .iter()
        .enumerate()
        .map(|(n, w)| {
            let valid: Vec<bool> = (0..g.len()).map(|k| w.occupied(k) && material[k]).collect();
            // vx and vy share each run's fit set-up (same nodes, same mask).
            let [vx, vy]: [Vec<f64>; 2] = smooth_fields_with(g, &[&w.vx, &w.vy], &valid, smoother)
                .map_err(|(k, e)| {
                    anyhow::Error::from(e)
                        .context(format!("smoothing {} of window {n}", ["vx", "vy"][k]))
                })?
                .try_into()
                .expect("two fields in, two out");
            Ok(VelocityField {
                grid: *g,
                t: w.t_mid,
                vx,
                vy,
                valid,
            })
        })
        .collect()
}

/// X of the farthest column that held grains in every frame pair of the window.
fn full_column_x(grid: &Grid, w: &Window) -> f64 {
    (0..grid.nx)
        .rev()
        .find(|&ix| w.column_presence[ix] >= w.samples_in_time)
        .map_or(grid.x(grid.nx.saturating_sub(1)), |ix| grid.x(ix))
}

/// The face as a no-slip edge of the velocity differences, when the scene's method asks for it
/// (docs/METHOD.md §4.10, `no-slip-face`).
pub fn face_wall(scene: &Scene) -> Option<NoSlipFace> {
    scene
        .espm
        .uses(MethodOption::NoSlipFace)
        .then(|| NoSlipFace::new(scene.plough.angle_deg))
}

/// Smoothing, kinematics and kinetics of every window.
pub fn solve_windows(
    input: &PostInput,
    scene: &Scene,
    choices: Choices,
    density: Option<f64>,
) -> anyhow::Result<PostResult> {
    let fields = velocity_fields(input.field, scene)?;
    let kin = kinematics(
        &fields,
        scene.plough.angle_deg,
        choices.edge,
        face_wall(scene),
    )?;
    let g = &input.field.grid;
    let kinetics = kin
        .iter()
        .zip(&input.field.windows)
        .map(|(k, w)| {
            let surface = if input.surface == SurfaceSource::Flat || choices.flat_surface {
                SurfaceInput::Flat {
                    height: scene.plough.depth,
                }
            } else {
                SurfaceInput::Measured(SolidFraction {
                    solid_fraction: &w.solid_fraction,
                    count: &w.count,
                    full_column_x: full_column_x(g, w),
                })
            };
            let blade_top = input.blade_top.or(Some(scene.plough.depth));
            solve(&KineticsInput {
                kin: k,
                surface,
                scene,
                blade_top,
                density_override: density,
            })
            .map_err(anyhow::Error::from)
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    Ok(PostResult {
        kinematics: kin,
        kinetics,
    })
}

/// The fields of a window as written to `fields.h5` and `fields.vti`.
pub fn field_set(kin: &Kinematics, k: &KineticsResult, scene: &Scene) -> FieldSet {
    let has_p: Vec<bool> = k.pressure.iter().map(|p| p.is_finite()).collect();
    FieldSet::from(kin)
        .with_mask("has_pressure", has_p)
        .with_mask("yield", k.flowing.clone())
        .with_mask("integrated", k.integrated.clone())
        .with_field("pressure", k.pressure.clone(), "has_pressure")
        .with_field("sxx", k.stress.sxx.clone(), "has_pressure")
        .with_field("sxy", k.stress.sxy.clone(), "has_pressure")
        .with_field("syy", k.stress.syy.clone(), "has_pressure")
        .with_attr(
            "spar",
            serde_json::to_string(&scene.espm.spar).unwrap_or_default(),
        )
        .with_attr("beta", scene.espm.beta)
        .with_attr("phi_deg", scene.espm.phi_deg)
        .with_attr("alpha_deg", scene.plough.angle_deg)
        .with_attr("rho", k.rho)
        .with_attr("k", k.k)
        .with_attr("rheology", k.rheology)
}

/// Writes `forces.json`, `fields.h5`, `fields.vti` (last window) and the profile into the
/// output set `set`; returns the paths they will have in `OUT` once the set is committed.
pub fn write_outputs(
    set: &OutputSet,
    result: &PostResult,
    forces: &ForcesReport,
    scene: &Scene,
    profile_y: Option<f64>,
) -> anyhow::Result<Vec<PathBuf>> {
    let kin = result.kinematics.last().context("no time window")?;
    let k = result.kinetics.last().context("no time window")?;
    let fields = field_set(kin, k, scene).with_command(&forces.provenance.command);
    // A non-finite force is refused before any file is written.
    let json = forces.to_json()?;
    let h5 = set.path("fields.h5")?;
    let (wrote_h5, vti) = rayon::join(
        || -> anyhow::Result<()> {
            crate::output::h5::write_h5_new(&fields, &h5)?;
            Ok(set.seal(&h5)?)
        },
        || -> anyhow::Result<PathBuf> {
            let parts = crate::output::vti::vti_parts(&fields)?;
            let parts: Vec<&[u8]> = parts.iter().map(Vec::as_slice).collect();
            Ok(set.write_parts("fields.vti", &parts)?)
        },
    );
    wrote_h5?;
    let mut written = vec![h5, vti?];
    if let Some(y) = profile_y {
        written.push(crate::output::profile::write_profile(
            &fields,
            y,
            set.dir(),
        )?);
    }
    written.push(set.write("forces.json", json.as_bytes())?);
    Ok(written.iter().map(|p| set.final_path(p)).collect())
}
