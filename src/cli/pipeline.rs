//! `espm-post DUMPDIR`: the ESPM pipeline on a dump directory.

use crate::kinematics::samples::VelocitySource;
use crate::pipeline::post::Choices;
use crate::pipeline::{CollectSettings, DumpInput, Plan, run_dumps};
use crate::scene::{Scene, Spar};
use anyhow::Context;
use std::path::PathBuf;

/// Arguments of the pipeline run (docs/METHOD.md §5). Lengths are in the scene's units
/// (`units = "lj"`: large-grain diameters of the paper's Table 1), times in its time units.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Directory of LIGGGHTS/LAMMPS `dump custom` files.
    pub dumpdir: Option<PathBuf>,
    /// Scene file [default: DUMPDIR/scene.toml; `espm-post scene --from DUMPDIR` drafts one].
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Output directory, replaced as a whole by each run [default: DUMPDIR/espm].
    #[arg(short = 'o', long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Grid spacing h, length [default: the scene's espm.grid, 0.5 if unset].
    #[arg(long, value_name = "H", allow_hyphen_values = true, value_parser = super::values::positive)]
    pub grid: Option<f64>,
    /// R smooth.spline spar, or `none` [default: the scene's espm.spar, 0.6 if unset].
    #[arg(long)]
    pub spar: Option<Spar>,
    /// Yield threshold β, in (0, 1): a node flows when |D| > β |D|_max [default: the scene's
    /// espm.beta, 0.05 if unset].
    #[arg(long, allow_hyphen_values = true, value_parser = super::values::finite)]
    pub beta: Option<f64>,
    /// Bulk friction angle φ in degrees, or `measured`: `calibrate` on the scene's grains,
    /// cached by their parameters [default: the scene's espm.phi_deg, 25 if unset].
    #[arg(long, value_name = "DEGREES|measured", allow_hyphen_values = true, value_parser = super::values::phi)]
    pub phi: Option<f64>,
    /// Bulk density ρ, mass per area (2D) or volume (3D) [default: the scene's espm.density,
    /// else grains.density × the measured bulk solid fraction].
    #[arg(long, value_name = "RHO", allow_hyphen_values = true, value_parser = super::values::positive)]
    pub density: Option<f64>,
    /// The method: `paper` is the paper's steps as docs/METHOD.md §4 fixes them; the presets
    /// add named options (docs/METHOD.md §4.10) [default: the scene's espm.method,
    /// coulomb-overburden if unset: the closest to the DEM and the most robust on the
    /// validation table].
    #[arg(long, value_enum)]
    pub method: Option<crate::scene::Method>,
    /// A named option of the method, added to its preset's and the scene's espm.options
    /// (docs/METHOD.md §4.10); repeat for several [default: none].
    #[arg(long = "option", value_enum, value_name = "NAME")]
    pub options: Vec<crate::scene::MethodOption>,
    /// Read only the dump files matching this pattern (`*` and `?` wildcards) [default: every
    /// dump file of DUMPDIR].
    #[arg(long, value_name = "PATTERN")]
    pub glob: Option<String>,
    /// Skip a truncated last frame (a running simulation) with a warning instead of failing.
    #[arg(long)]
    pub allow_partial: bool,
    /// Use the dump's own vx, vy columns instead of eq. 4.1 (for dumps written too rarely).
    #[arg(long)]
    pub dump_velocities: bool,
    /// Developing flow: consecutive windows of 15 large-grain diameters of plough travel
    /// [default: one steady window over the kept frames].
    #[arg(long)]
    pub developing: bool,
    /// Keep only samples in this region of the plough frame, lengths from the tip: XMIN XMAX
    /// YMIN YMAX, space- or comma-separated, negatives allowed (`--region -5 5 -2 6`,
    /// `--region=-5,5,-2,6`) [default: the scene's espm.region, else each frame's box seen
    /// from the tip].
    #[arg(
        long,
        num_args = 1..=4,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_names = ["XMIN", "XMAX", "YMIN", "YMAX"],
        value_parser = super::values::finite
    )]
    pub region: Vec<f64>,
    /// Leave out the frames before this time, time units (the run's start-up: settling, the
    /// heap growing) [default: none; `demo` and the studies default to the start of the
    /// scene's `dem.window`, else the time at which the plough has covered half its travel,
    /// less one dump interval].
    #[arg(long, value_name = "TIME", allow_hyphen_values = true, value_parser = super::values::finite)]
    pub from_time: Option<f64>,
    /// Also write the fields along the row Y (length above the tip) as `profile_y{Y}.csv`
    /// [default: no profile].
    #[arg(long, value_name = "Y", allow_hyphen_values = true, value_parser = super::values::finite)]
    pub profile_y: Option<f64>,
    /// Also compute the force with each open choice moved one at a time (β 0.02/0.1, spar
    /// none/0.5/0.7/0.9, h 0.25/1.0, first-order edges, flat surface): a table in forces.json
    /// and a tornado.
    #[arg(long)]
    pub sensitivity: bool,
    /// Also write field maps (V, D, |D| with the yield boundary, pressure, dilatation).
    #[arg(long)]
    pub plots: bool,
}

impl Args {
    /// The scene with this command line's overrides, validated again.
    pub fn scene_with_overrides(&self, mut scene: Scene, origin: &str) -> anyhow::Result<Scene> {
        if let Some(h) = self.grid {
            scene.espm.grid = h;
        }
        if let Some(s) = self.spar {
            scene.espm.spar = s;
        }
        if let Some(b) = self.beta {
            scene.espm.beta = b;
        }
        if let Some(p) = self.phi {
            scene.espm.phi_deg = p;
        }
        if let Some(m) = self.method {
            scene.espm.method = m;
        }
        scene.espm.options.extend(&self.options);
        if let Some(r) = self.density {
            scene.espm.density = Some(r);
        }
        scene.validate().map_err(|(key, msg)| {
            anyhow::anyhow!("{origin} with the command line's overrides: key `{key}`: {msg}")
        })?;
        Ok(scene)
    }

    /// The validated plan of a dump-directory run.
    pub fn plan(&self) -> anyhow::Result<Plan> {
        let dir = self
            .dumpdir
            .clone()
            .context("no DUMPDIR given (see espm-post --help)")?;
        let (scene, scene_path) = super::scene::for_dumps(&dir, self.scene.as_deref())?;
        let scene = self.scene_with_overrides(scene, &scene_path.display().to_string())?;
        let region = super::values::region(&self.region).map_err(anyhow::Error::msg)?;
        let out = self.out.clone().unwrap_or_else(|| dir.join("espm"));
        super::outputs::check_out(&dir, &out)?;
        Ok(Plan {
            out,
            input: DumpInput {
                dir,
                glob: self.glob.clone(),
                allow_partial: self.allow_partial,
            },
            collect: CollectSettings {
                h: scene.espm.grid,
                source: if self.dump_velocities {
                    VelocitySource::DumpColumns
                } else {
                    VelocitySource::Displacement
                },
                developing: self.developing,
                region,
                from_time: self.from_time,
            },
            profile_y: self.profile_y,
            choices: Choices::default(),
            sensitivity: self.sensitivity,
            plots: self.plots,
            scene,
        })
    }
}

/// Runs the pipeline and prints its summary, and where its outputs went when that is inside
/// the dump directory.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut plan = args.plan()?;
    if let Some(m) = crate::calibrate::resolve_phi(&mut plan.scene)? {
        eprintln!("phi_deg = {:.2}: {}", plan.scene.espm.phi_deg, m.source());
    }
    let report = run_dumps(&plan)?;
    print!("{report}");
    if let Some(line) = super::outputs::inside_input(&plan.input.dir, &plan.out) {
        println!("{line}");
    }
    Ok(())
}
