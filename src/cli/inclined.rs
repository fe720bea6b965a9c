//! `espm-post inclined [-o DIR] [--scene FILE] [--theta LIST] [--phi DEG|measured]
//! [--quick-calibration]`: the inclined-plane check of the paper's Appendix B
//! (`inclined::check`). At each θ it runs the built-in DEM's inclined-plane flow to a steady
//! state, gathers the DEM's own layered stresses, applies ESPM to the dumps with a φ fixed
//! independently of θ, prints the comparison and writes the tables and plots of
//! `inclined::output` (per θ in `DIR/thetaNN/`, the summary in `DIR/inclined.{csv,md,json}`).

use crate::dem::{RunOptions, incline_scene};
use crate::inclined::check::{resolve_phi, run_theta};
use crate::inclined::output::{theta_dir, write_summary, write_theta};
use crate::scene::Scene;
use anyhow::Context;
use std::io::IsTerminal;
use std::path::PathBuf;

/// Arguments of `inclined`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Directory for the dumps (`DIR/thetaNN/dumps`) and the outputs.
    #[arg(short, long, value_name = "DIR", default_value = "espm-inclined")]
    pub out: PathBuf,
    /// An inclined-plane scene (default: the embedded one, l = 20 d, h ≈ 20 d, φ measured).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Inclination angles θ in degrees, comma-separated.
    #[arg(long, value_delimiter = ',', num_args = 1.., default_value = "20,22,24", value_parser = super::values::positive)]
    pub theta: Vec<f64>,
    /// ESPM's φ (5.3) in degrees, or `measured` (`calibrate` on the scene's grains, cached)
    /// [default: the scene's espm.phi_deg; the embedded scene's is `measured`].
    #[arg(long, value_name = "DEGREES|measured", value_parser = super::values::phi)]
    pub phi: Option<f64>,
    /// With φ `measured`: the quick calibration (a cell 8 × 8, γ to 1.2, no angle of repose)
    /// instead of the standard one.
    #[arg(long)]
    pub quick_calibration: bool,
    /// Worker threads (0 = all cores); results do not depend on it.
    #[arg(long, default_value_t = 0, value_parser = super::values::threads)]
    pub threads: usize,
}

/// Runs the check.
pub fn run(a: Args) -> anyhow::Result<()> {
    let mut scene = match &a.scene {
        Some(p) => Scene::load(p).with_context(|| format!("reading {}", p.display()))?,
        None => incline_scene(),
    };
    if let Some(p) = a.phi {
        scene.espm.phi_deg = p;
    }
    let pool = super::worker_pool(a.threads)?;
    let phi_source = pool.install(|| resolve_phi(&mut scene, a.quick_calibration))?;
    println!("φ = {:.2}°: {phi_source}", scene.espm.phi_deg);
    let opts = RunOptions {
        progress: std::io::stderr().is_terminal(),
    };
    let mut runs = Vec::new();
    for &theta in &a.theta {
        let dir = theta_dir(&a.out, theta);
        let r = pool.install(|| run_theta(&scene, theta, &dir, &opts))?;
        for w in &r.warnings {
            eprintln!("warning: θ = {theta}°: {w}");
        }
        let s = &r.steadiness;
        println!(
            "θ = {theta}°: {} grains, steady {} after t = {:.1} (kinetic energy {:.4} per grain, \
             {:.2}% from the {:.1} before), {} frames; run-up {:.1} s, sampling {:.1} s; h = \
             {:.2}, φ_b = {:.3} (paper 0.76)",
            r.grains,
            if s.steady { "yes" } else { "NO" },
            s.run_up,
            s.kinetic,
            100.0 * s.drift,
            s.window,
            r.frames,
            r.run_up_wall,
            r.sample_wall,
            r.espm.h,
            r.espm.phi_b
        );
        println!("{}", r.comparison);
        write_theta(&dir, &r)?;
        runs.push(r);
    }
    write_summary(&a.out, &runs, &phi_source)?;
    println!(
        "outputs: {} (.csv, .md, .json), {}, thetaNN/inclined.{{csv,png,svg}}",
        a.out.join("inclined").display(),
        a.out.join("inclined_errors.png").display()
    );
    Ok(())
}
