//! The Appendix B check, run: at each θ the built-in DEM's inclined-plane flow
//! (`dem::incline`) is run to a steady state and dumped; its own stresses are gathered per
//! layer at every dumped frame ([`LayerAccumulator`]); ESPM is applied to the dumps (binned in
//! the lab frame, pooled over x, [`super::stresses`]) with a φ fixed independently of θ; and the
//! two are compared row by row ([`compare`]).
//!
//! φ: the scene's `espm.phi_deg`. `"measured"` (the embedded incline scene's setting) is
//! resolved by [`resolve_phi`] from `calibrate`'s measured value for the scene's grains (the
//! standard calibration, or the quick one, from the calibration cache when it holds it).

use super::compare::{Comparison, compare};
use super::layers::{DemLayers, LayerAccumulator};
use super::{Incline, Profile, Stresses};
use crate::calibrate::{self, CalibrateSettings};
use crate::dem::incline::Steadiness;
use crate::dem::{RunOptions, run_incline};
use crate::kinematics::samples::{SampleSettings, VelocitySource};
use crate::pipeline::{BinnedRun, CollectSettings, DumpInput};
use crate::scene::{Scene, Spar};
use anyhow::Context;
use serde::Serialize;
use std::path::Path;

/// The check at one θ.
#[derive(Debug, Clone, Serialize)]
pub struct ThetaRun {
    pub theta_deg: f64,
    pub grains: usize,
    pub frames: usize,
    pub steadiness: Steadiness,
    pub warnings: Vec<String>,
    /// Wall seconds of the DEM's run-up and of its dumped period.
    pub run_up_wall: f64,
    pub sample_wall: f64,
    pub espm: Stresses,
    pub dem: DemLayers,
    pub comparison: Comparison,
}

/// Sets `scene.espm.phi_deg` from `calibrate` when it is `"measured"` (the `quick`
/// calibration without its angle of repose, or the standard one, seeded by `dem.seed`);
/// returns where φ came from.
pub fn resolve_phi(scene: &mut Scene, quick: bool) -> anyhow::Result<String> {
    if !scene.espm.phi_measured() {
        return Ok(format!("espm.phi_deg = {}", scene.espm.phi_deg));
    }
    let settings = if quick {
        // φ is the critical state's: the quick set skips the angle of repose
        CalibrateSettings {
            repose: None,
            ..CalibrateSettings::quick(scene.dem.seed)
        }
    } else {
        CalibrateSettings::standard(scene.dem.seed)
    };
    let m = calibrate::measured(scene, &settings, |t| {
        eprintln!(
            "calibrate: σ_n = {}: critical state φ_mob = {:.2}°",
            t.run.pressure, t.critical.phi_deg
        )
    })
    .context("measuring φ of the incline's grains (calibrate)")?;
    scene.espm.phi_deg = m.calibration.phi_deg;
    Ok(format!(
        "{}{}",
        m.source(),
        if quick { ", quick settings" } else { "" }
    ))
}

/// Runs the check at `theta_deg` on `scene` (its φ a number), the dumps in `dir/dumps`.
pub fn run_theta(
    scene: &Scene,
    theta_deg: f64,
    dir: &Path,
    opts: &RunOptions,
) -> anyhow::Result<ThetaRun> {
    anyhow::ensure!(
        !scene.espm.phi_measured(),
        "espm.phi_deg is \"measured\": resolve it first (inclined::check::resolve_phi)"
    );
    anyhow::ensure!(
        theta_deg > 0.0 && theta_deg < 90.0,
        "θ = {theta_deg}° is not an incline: give 0 < θ < 90"
    );
    let mut scene = scene.clone();
    scene.dem.incline_deg = theta_deg;
    let dumps = dir.join("dumps");
    let mut acc = LayerAccumulator::new(scene.dem.bed_length, scene.espm.grid);
    let report = run_incline(&scene, &dumps, opts, |sys| acc.add(sys))
        .with_context(|| format!("simulating the inclined plane at θ = {theta_deg}°"))?;
    let espm = espm_stresses(&dumps, &scene)?;
    let dem = acc.finish(scene.gravity);
    let comparison = compare(&espm, &dem, theta_deg)?;
    Ok(ThetaRun {
        theta_deg,
        grains: report.grains,
        frames: report.frames,
        steadiness: report.steadiness,
        warnings: report.warnings,
        run_up_wall: report.run_up.wall.as_secs_f64(),
        sample_wall: report.sample.wall.as_secs_f64(),
        espm,
        dem,
        comparison,
    })
}

/// The row-pooled profile of an inclined-plane run's dumps, binned in the lab frame on the
/// scene's grid.
pub fn dump_profile(dumps: &Path, scene: &Scene) -> anyhow::Result<Profile> {
    let cs = CollectSettings {
        h: scene.espm.grid,
        source: VelocitySource::Displacement,
        developing: false,
        region: None,
        from_time: None,
    };
    let mut ss = SampleSettings::from_scene(scene, VelocitySource::Displacement);
    ss.lab_frame = true;
    ss.speed = 0.0;
    let run = BinnedRun::open_with(&DumpInput::dir(dumps), scene, &cs, ss)
        .with_context(|| format!("reading the dumps in {}", dumps.display()))?;
    Ok(super::profile(&run.collected.field, scene.dem.bed_length))
}

/// ESPM's stresses on the dumps of an inclined-plane run: [`dump_profile`], the column
/// momentum balance integrated down from the surface with `scene.espm.phi_deg`.
pub fn espm_stresses(dumps: &Path, scene: &Scene) -> anyhow::Result<Stresses> {
    let profile = dump_profile(dumps, scene)?;
    let inc = Incline {
        theta_deg: scene.dem.incline_deg,
        phi_deg: scene.espm.phi_deg,
        gravity: scene.gravity,
        grain_density: scene.grains.density,
        spar: match scene.espm.spar {
            Spar::Value(v) => Some(v),
            Spar::None => None,
        },
    };
    Ok(super::stresses(&profile, &inc)?)
}
