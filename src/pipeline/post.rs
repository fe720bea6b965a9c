//! From the binned field to forces and fields (docs/METHOD.md §4.3–4.9): mask behind the face,
//! smooth (R smooth.spline), differentiate, solve the kinetics per window, and write
//! `forces.json` (a [`ForcesReport`]), `fields.h5`, `fields.vti`, `geometry.vtp` and an
//! optional profile.

use super::report::ForcesReport;
use crate::grid::{BinnedField, Grid, Window};
use crate::kinematics::Kinematics;
use crate::kinematics::diff::{EdgeOrder, NoSlipFace};
use crate::kinematics::fields::{VelocityField, kinematics};
use crate::kinetics::Face;
use crate::kinetics::force::DemForce;
use crate::kinetics::surface::SolidFraction;
use crate::kinetics::{DemPressure, KineticsInput, KineticsResult, SurfaceInput, solve};
use crate::output::vtp::Polyline;
use crate::output::{FieldSet, Quantity};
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
    /// Height of the blade's top above the tip, as the kinetics took it.
    pub blade_top: f64,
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
/// (docs/METHOD.md §4.10, `no-slip-face`), reaching one large grain diameter from the face
/// (the gap the grains touching it leave, [`NoSlipFace::new`]).
pub fn face_wall(scene: &Scene) -> Option<NoSlipFace> {
    scene
        .espm
        .uses(MethodOption::NoSlipFace)
        .then(|| NoSlipFace::new(scene.plough.angle_deg, scene.large_diameter()))
}

/// Smoothing, kinematics and kinetics of every window.
pub fn solve_windows(
    input: &PostInput,
    scene: &Scene,
    choices: Choices,
    density: Option<f64>,
) -> anyhow::Result<PostResult> {
    solve_windows_with(input, scene, choices, density, || ())
}

/// [`solve_windows`], calling `smoothed` as soon as every window's velocity is smoothed. The
/// smoothing, which is parallel, has both cores; the kinematics, which is not, leaves one
/// free for whatever `smoothed` starts there (e.g. `velocity.csv`, which needs only the
/// binned field, spawned into a rayon scope).
pub fn solve_windows_with(
    input: &PostInput,
    scene: &Scene,
    choices: Choices,
    density: Option<f64>,
    smoothed: impl FnOnce(),
) -> anyhow::Result<PostResult> {
    let fields = velocity_fields(input.field, scene)?;
    smoothed();
    kinematics_and_kinetics(&fields, input, scene, choices, density)
}

/// The kinematics and kinetics of every window from its smoothed velocity `fields`.
fn kinematics_and_kinetics(
    fields: &[VelocityField],
    input: &PostInput,
    scene: &Scene,
    choices: Choices,
    density: Option<f64>,
) -> anyhow::Result<PostResult> {
    let kin = kinematics(
        fields,
        scene.plough.angle_deg,
        choices.edge,
        face_wall(scene),
    )?;
    let g = &input.field.grid;
    let blade_top = input.blade_top.unwrap_or(scene.plough.depth);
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
            solve(&KineticsInput {
                kin: k,
                surface,
                scene,
                blade_top: Some(blade_top),
                density_override: density,
                dem_pressure: w.dem_pressure.as_deref().map(|grain_mean| DemPressure {
                    grain_mean,
                    solid_fraction: &w.solid_fraction,
                }),
            })
            .map_err(anyhow::Error::from)
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    Ok(PostResult {
        kinematics: kin,
        kinetics,
        blade_top,
    })
}

/// What the mask `bed` of [`field_set`] selects.
pub const BED: &str = "valid nodes of the bed, at or below the free surface, in columns that \
     have one: where p and sigma are given (the ODE (5.6) on `integrated`, lithostatic rho g (Y_s - Y) elsewhere; the \
     flowing nodes are `yield`)";

/// The nodes where p and σ are written: p is defined (a valid node of the bed), the node's
/// column has a free surface Y_s, and the node lies at or below the free surface. The
/// kinetics gives p = 0 (and σ = 0) at the valid nodes above the surface, and in the columns
/// without a Y_s (behind the face, where only the rows at or below the tip's row are bed);
/// written as 0 they would read as a bed under no load, so they are masked (NaN).
pub fn bed_mask(k: &KineticsResult) -> Vec<bool> {
    let g = &k.grid;
    (0..g.len())
        .map(|n| {
            let (ix, iy) = g.coords(n);
            k.pressure[n].is_finite() && k.surface.at(ix).is_some() && k.surface.below(g, ix, iy)
        })
        .collect()
}

/// The fields of a window as written to `fields.h5` and `fields.vti`: the kinematics
/// ([`FieldSet::kinematics`]), p and σ on the mask `bed` ([`bed_mask`]) with σ also as the
/// tensor `sigma`, the masks `yield` and `integrated`, and the settings.
pub fn field_set(kin: &Kinematics, k: &KineticsResult, scene: &Scene) -> FieldSet {
    let stress = |set: FieldSet, name: &str, values: &[f64]| {
        set.with_field(name, Quantity::Stress, values.to_vec(), "bed")
    };
    let set = FieldSet::kinematics(kin, scene.units)
        .with_mask("bed", BED, bed_mask(k))
        .with_mask(
            "yield",
            "flowing nodes: |D| > beta |D|_max, ahead of the face, below the free surface",
            k.flowing.clone(),
        )
        .with_mask(
            "integrated",
            "nodes where p comes from the ODE (5.6), along each row's flowing run",
            k.integrated.clone(),
        );
    let set = stress(set, "pressure", &k.pressure);
    let set = match &k.dem_pressure {
        Some(p) => with_dem_pressure(set, kin, p),
        None => set,
    };
    let set = stress(set, "sxx", &k.stress.sxx);
    let set = stress(set, "sxy", &k.stress.sxy);
    stress(set, "syy", &k.stress.syy)
        .with_tensor("sigma", ["sxx", "sxy", "syy"])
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

/// The DEM's own pressure (5.7) as a continuum stress ([`crate::kinetics::DemPressure`]),
/// `dem_pressure`, on the mask `dem`: the valid nodes whose grains carried a pressure.
fn with_dem_pressure(set: FieldSet, kin: &Kinematics, p: &[f64]) -> FieldSet {
    let dem = kin
        .valid
        .iter()
        .zip(p)
        .map(|(&v, p)| v && p.is_finite())
        .collect();
    set.with_mask(
        "dem",
        "valid nodes whose grains carried the DEM's pressure (5.7): where dem_pressure is given",
        dem,
    )
    .with_field("dem_pressure", Quantity::Stress, p.to_vec(), "dem")
}

/// `part` of the plough's face in `geometry.vtp`.
pub const PART_FACE: i32 = 0;
/// `part` of the free surface in `geometry.vtp`.
pub const PART_SURFACE: i32 = 1;

/// The lines of `geometry.vtp`, in the plough frame: the face from the tip to the blade's top
/// `blade_top` ([`PART_FACE`]), and the free surface Y_s(X) through the columns that have one,
/// one line per run of such columns of two or more ([`PART_SURFACE`]).
pub fn geometry(k: &KineticsResult, alpha_deg: f64, blade_top: f64) -> Vec<Polyline> {
    let face = Face::new(alpha_deg);
    let mut lines = vec![Polyline {
        part: PART_FACE,
        points: vec![[0.0, 0.0], [face.x_p(blade_top), blade_top]],
    }];
    let g = &k.grid;
    let mut run: Vec<[f64; 2]> = Vec::new();
    for ix in 0..=g.nx {
        match k.surface.at(ix) {
            Some(y) if ix < g.nx => run.push([g.x(ix), y]),
            _ => {
                if run.len() >= 2 {
                    lines.push(Polyline {
                        part: PART_SURFACE,
                        points: std::mem::take(&mut run),
                    });
                }
                run.clear();
            }
        }
    }
    lines
}

/// Writes `forces.json`, `fields.h5`, `fields.vti`, `geometry.vtp` (last window) and the
/// profile into the output set `set`; returns the paths they will have in `OUT` once the set
/// is committed.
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
        || {
            set.write_stream("fields.vti", |w| {
                let path = w.path().to_path_buf();
                crate::output::vti::write_vti_to(&fields, w, &path)
            })
        },
    );
    wrote_h5?;
    let lines = geometry(k, scene.plough.angle_deg, result.blade_top);
    let vtp =
        crate::output::vtp::vtp_text(&lines, &set.final_path(&set.dir().join("geometry.vtp")))?;
    let mut written = vec![h5, vti?, set.write("geometry.vtp", vtp.as_bytes())?];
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
