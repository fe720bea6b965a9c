//! Kinetics: from the kinematic fields of one window to the force on the plough (paper §5,
//! eqs. 5.1–5.11; docs/METHOD.md §4.5–4.9).
//!
//! Stages, one module each: [`rheology`] (σ = −p1 + k p D̂, 5.1–5.3), [`yield_region`]
//! (|D| > β|D|_max, the flowing run of each row and X_b), [`surface`] (free surface Y_s, φ_b,
//! H_bed), [`pressure`] (lithostatic values and the ODE 5.6), [`force`] (σ on the grid, the
//! face traction and F, `forces.json`). [`solve`] runs them in order.
//!
//! Inputs: [`Kinematics`] on a [`Grid`] in the plough frame (node (i, j) at ((i0+i)h, (j0+j)h)
//! from the tip; rows are lines of constant Y), the solid fraction of the window or a flat
//! surface height, the scene (α, φ, β, g, grain density, width), the blade's top and an
//! optional density override. Outputs: [`KineticsResult`]. Units are the scene's; forces are
//! per unit width (force / length) unless named `total`.

pub mod force;
pub mod least_squares;
pub mod pressure;
pub mod rheology;
pub mod surface;
pub mod yield_region;

use crate::grid::Grid;
use crate::kinematics::Kinematics;
use crate::scene::{MethodOption, Scene};
pub use force::{DemForce, ForceComponents, ForceSettings, PloughForce, StressField};
pub use rheology::{PressureBingham, Rheology};
pub use surface::{FreeSurface, SolidFraction};

use rheology::Stress;

/// An error of the kinetics stages: what went wrong and where (field, grid cell, row).
#[derive(Debug, thiserror::Error)]
pub enum KineticsError {
    #[error("field `{field}` has {len} values, the grid has {expected} nodes")]
    GridMismatch {
        field: &'static str,
        len: usize,
        expected: usize,
    },
    #[error("field `{field}` is {value} at node (ix {ix}, iy {iy}) = (X {x}, Y {y}), a valid node")]
    BadValue {
        field: &'static str,
        ix: usize,
        iy: usize,
        x: f64,
        y: f64,
        value: f64,
    },
    #[error("`{key}` = {value}: {why}")]
    BadParameter {
        key: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error(
        "the bulk density is unknown: the input has no solid fraction, so give `espm.density` \
         in the scene (or --density)"
    )]
    MissingDensity,
    #[error("no occupied cell in the window: there are no grains to find a free surface from")]
    NoGrains,
    #[error("cannot measure the bulk solid fraction in the far columns X = {x0} … {x1}: {why}")]
    NoBulkCells { x0: f64, x1: f64, why: String },
    #[error(
        "the pressure ODE (5.6) diverges at row Y = {y}, X = {x}: p grows past 10^6 times its \
         boundary value or leaves the floating-point range \
         (A = {a:.3e}, b h = {bh:.3e}): near-singular A (phi near 42.2°?) makes p grow without \
         bound; no force is given"
    )]
    PressureDiverged { y: f64, x: f64, a: f64, bh: f64 },
    #[error(
        "the least-squares pressure (lsq-pressure) is singular at X = {x}, Y = {y}: no cell \
         of four nodes with a pressure determines p there"
    )]
    PressureSingular { x: f64, y: f64 },
    #[error(
        "no row between the tip and Y_top = {y_top} has a valid node within 2h of the face: \
         there is no traction to integrate"
    )]
    NoFaceData { y_top: f64 },
    #[error("smoothing D̂_{component} for the pressure (option smooth-direction): {error}")]
    DirectionSmoothing {
        component: &'static str,
        error: crate::smooth::SplineError,
    },
    #[error(
        "the option dem-boundary takes p at the yield boundary from the DEM's per-grain \
         pressure (5.7), but the dumps carry no `pressure` column"
    )]
    NoDemPressure,
    #[error("forces.json: {0}")]
    Json(String),
    #[error("forces.json: `{what}` is not a finite number")]
    NonFinite { what: String },
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error(transparent)]
    Fs(#[from] crate::util::fs::FsError),
}

/// The plough's face: a flat plate from the tip at angle α to the horizontal, leaning back
/// (docs/METHOD.md §3). n̂ = (sin α, cos α) points into the grains, t̂ = (−cos α, sin α) up the face.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Face {
    pub alpha_deg: f64,
    pub sin: f64,
    pub cos: f64,
}

impl Face {
    /// The face at α degrees.
    pub fn new(alpha_deg: f64) -> Face {
        let a = alpha_deg.to_radians();
        Face {
            alpha_deg,
            sin: a.sin(),
            cos: a.cos(),
        }
    }

    /// X_p(Y) = −Y cot α.
    pub fn x_p(&self, y: f64) -> f64 {
        -y * self.cos / self.sin
    }

    /// The face's height at X ≤ 0: −X tan α.
    pub fn height_at(&self, x: f64) -> f64 {
        -x * self.sin / self.cos
    }

    /// True when (X, Y) is ahead of the face (X ≥ X_p(Y), within round-off of spacing `h`).
    pub fn ahead(&self, x: f64, y: f64, h: f64) -> bool {
        x >= self.x_p(y) - 1e-9 * h
    }

    /// True when (X, Y) is bed, not plough: ahead of the face, or in the tip's row or a row
    /// below it, whatever X (the face ends at the tip, docs/METHOD.md §4.2).
    pub fn material(&self, x: f64, y: f64, h: f64) -> bool {
        y <= 1e-9 * h || self.ahead(x, y, h)
    }

    /// n̂ = (sin α, cos α).
    pub fn normal(&self) -> [f64; 2] {
        [self.sin, self.cos]
    }

    /// t̂ = (−cos α, sin α).
    pub fn tangent(&self) -> [f64; 2] {
        [-self.cos, self.sin]
    }

    /// The traction σ·n̂ of the grains on the face.
    pub fn traction(&self, s: Stress) -> [f64; 2] {
        let [n0, n1] = self.normal();
        [s[0] * n0 + s[1] * n1, s[1] * n0 + s[2] * n1]
    }
}

/// Where the free surface comes from.
#[derive(Debug, Clone, Copy)]
pub enum SurfaceInput<'a> {
    /// The time-averaged solid fraction of the window (dumps, or a field with
    /// `solid_fraction`): Y_s, φ_b and H_bed are measured (docs/METHOD.md §4.7).
    Measured(SolidFraction<'a>),
    /// A flat surface Y = `height` (a field input without solid fraction: H = `plough.depth`).
    Flat { height: f64 },
}

/// Everything the kinetics of one window needs.
#[derive(Debug, Clone, Copy)]
pub struct KineticsInput<'a> {
    pub kin: &'a Kinematics,
    pub surface: SurfaceInput<'a>,
    /// α (`plough.angle_deg`), φ, β, g, grain density, `espm.density`, width, diameters.
    pub scene: &'a Scene,
    /// Height of the blade's top above the tip (the highest plough atom; H for a field
    /// input); `None`: no cap.
    pub blade_top: Option<f64>,
    /// `--density`: ρ, over the scene's `espm.density` and the measured one.
    pub density_override: Option<f64>,
    /// The DEM's own pressure (5.7), when the dumps carry it.
    pub dem_pressure: Option<DemPressure<'a>>,
}

/// The DEM's per-grain pressure (5.7) binned on the kinematics grid.
#[derive(Debug, Clone, Copy)]
pub struct DemPressure<'a> {
    /// Per node, the mean p_i = Σ_j f^n_ij / S_i of its grains (S_i = 2πr_i, the disc's
    /// perimeter); NaN where no sample carried one.
    pub grain_mean: &'a [f64],
    /// Per node, the solid fraction.
    pub solid_fraction: &'a [f64],
}

impl DemPressure<'_> {
    /// As a continuum stress, comparable with p: the solid fraction times the grains' mean
    /// p_i. With S_i = 2πr_i, (5.7) is a disc's own mean stress Σ r_i f^n / (2 π r_i²) (the
    /// Love–Weber average over the disc), and a cell's stress is the grains' stresses weighted
    /// by the area they fill. NaN where either is missing.
    pub fn continuum(&self) -> Vec<f64> {
        self.grain_mean
            .iter()
            .zip(self.solid_fraction)
            .map(|(p, f)| if f.is_finite() { p * f } else { f64::NAN })
            .collect()
    }
}

/// The kinetics of one window: force, fields on the kinematics grid, and warnings.
#[derive(Debug, Clone, PartialEq)]
pub struct KineticsResult {
    pub force: PloughForce,
    pub grid: Grid,
    /// p per node (stress units; NaN where invalid or behind the face).
    pub pressure: Vec<f64>,
    /// True where p comes from the ODE (5.6).
    pub integrated: Vec<bool>,
    /// A of (5.6) at integrated nodes (NaN elsewhere).
    pub ode_a: Vec<f64>,
    /// Step-doubling estimate of p's discretisation error, relative (see `pressure`).
    pub step_error: f64,
    pub stress: StressField,
    /// The yield mask: |D| > |D|_c at a valid node ahead of the face, below the surface.
    pub flowing: Vec<bool>,
    /// X_b(Y) per row (`None`: the row's start node does not flow, or no start node).
    pub yield_boundary: Vec<Option<f64>>,
    pub surface: FreeSurface,
    pub rho: f64,
    pub rho_source: &'static str,
    pub k: f64,
    pub rheology: &'static str,
    pub dnorm_max: f64,
    pub dnorm_c: f64,
    /// Nodes with p > 0 where σ has a tensile principal value.
    pub tensile_nodes: usize,
    /// The DEM's pressure as a continuum stress ([`DemPressure::continuum`]), when the dumps
    /// carry it.
    pub dem_pressure: Option<Vec<f64>>,
    pub warnings: Vec<String>,
}

impl KineticsResult {
    /// The settings that produced this force, as `forces.json` records them (docs/METHOD.md §5), for
    /// the scene's method preset (§4.10).
    pub fn settings(&self, scene: &Scene) -> ForceSettings {
        let mut extra = serde_json::Map::new();
        if let Ok(spar) = serde_json::to_value(scene.espm.spar) {
            extra.insert("spar".into(), spar);
        }
        let options = scene.espm.all_options();
        if !options.is_empty() {
            let names: Vec<serde_json::Value> = options.iter().map(|o| o.name().into()).collect();
            extra.insert("options".into(), names.into());
        }
        if let Some(source) = &scene.espm.phi_source {
            extra.insert("phi_source".into(), source.clone().into());
        }
        ForceSettings {
            rheology: self.rheology,
            grid: self.grid.h,
            beta: scene.espm.beta,
            phi_deg: scene.espm.phi_deg,
            k: self.k,
            alpha_deg: scene.plough.angle_deg,
            gravity: scene.gravity,
            rho: self.rho,
            rho_source: self.rho_source,
            phi_b: self.surface.phi_b,
            h_bed: self.surface.h_bed,
            y_top: self.force.y_top,
            width: self.force.width,
            dnorm_max: self.dnorm_max,
            dnorm_c: self.dnorm_c,
            step_error: self.step_error,
            method: scene.espm.method.name(),
            extra,
        }
    }
}

/// Runs the kinetics with the scene's rheology (the pressure-dependent Bingham fluid at
/// `espm.phi_deg`).
pub fn solve(input: &KineticsInput) -> Result<KineticsResult, KineticsError> {
    solve_with(input, &PressureBingham::new(input.scene.espm.phi_deg))
}

/// Runs the kinetics with a given rheology.
pub fn solve_with(
    input: &KineticsInput,
    rheology: &dyn Rheology,
) -> Result<KineticsResult, KineticsError> {
    let kin = input.kin;
    let scene = input.scene;
    check_parameters(input)?;
    check_kinematics(kin)?;
    let face = Face::new(scene.plough.angle_deg);
    let mut warnings = rheology.warnings();
    let surface = match input.surface {
        SurfaceInput::Flat { height } => FreeSurface::flat(&kin.grid, height),
        SurfaceInput::Measured(sf) => {
            let (s, w) = surface::measure(&kin.grid, &face, &sf, scene.large_diameter())?;
            warnings.extend(w);
            s
        }
    };
    let (rho, rho_source) = density(input, &surface)?;
    let dem_pressure = input.dem_pressure.map(|d| d.continuum());
    let boundary = boundary_rule(scene, dem_pressure.as_deref())?;
    let y_top = integration_top(input, &surface, &face, &mut warnings);
    let region = yield_region::find(kin, &face, &surface, scene.espm.beta, &region_rule(input));
    warnings.extend(region_warnings(kin, &face, &region, y_top));
    let setup = pressure::PressureSetup {
        face: &face,
        surface: &surface,
        region: &region,
        k: rheology.k(),
        rho,
        gravity: scene.gravity,
        direction_smoother: scene
            .espm
            .uses(MethodOption::SmoothDirection)
            .then(|| crate::smooth::grid::Smoother::of_scene(scene))
            .flatten(),
        least_squares: scene.espm.uses(MethodOption::LsqPressure),
        boundary,
        inflow: scene.espm.uses(MethodOption::InertialBoundary),
    };
    let (p, w) = pressure::solve(kin, &setup)?;
    warnings.extend(w);
    let (stress, tensile_nodes) = force::stress_field(kin, rheology, &p.p, &region.flowing);
    if tensile_nodes > 0 || rheology.k() > std::f64::consts::SQRT_2 {
        warnings.push(format!(
            "σ has a tensile principal stress at {tensile_nodes} nodes with p > 0 (k = {:.4}): \
             cohesionless grains cannot carry it. Where k > √2 (φ > {:.2}°) a lower φ \
             (espm.phi_deg, --phi) avoids it",
            rheology.k(),
            rheology::phi_tensile_deg()
        ));
    }
    let rough = scene.espm.uses(MethodOption::RoughFace);
    let wall = (rough || scene.espm.uses(MethodOption::WallFriction)).then(|| {
        // A rough face's friction is capped by the rheology alone.
        let mu_w = if rough {
            f64::INFINITY
        } else {
            scene.grains.friction
        };
        force::WallFriction::new(rheology.k(), mu_w, &p.p)
    });
    let (force, w) = force::face_force(
        kin,
        &face,
        &region,
        &stress,
        wall.as_ref(),
        y_top,
        scene.plough.width,
    )?;
    warnings.extend(w);
    let yield_boundary = (0..kin.grid.ny).map(|iy| region.x_b(kin, iy)).collect();
    Ok(KineticsResult {
        force,
        grid: kin.grid,
        pressure: p.p,
        integrated: p.integrated,
        ode_a: p.ode_a,
        step_error: p.step_error,
        stress,
        flowing: region.flowing,
        yield_boundary,
        surface,
        rho,
        rho_source,
        k: rheology.k(),
        rheology: rheology.name(),
        dnorm_max: region.dnorm_max,
        dnorm_c: region.dnorm_c,
        tensile_nodes,
        dem_pressure,
        warnings,
    })
}

/// The runs' starting value p(X_b) for the scene's options (docs/METHOD.md §4.10).
fn boundary_rule<'a>(
    scene: &Scene,
    dem_pressure: Option<&'a [f64]>,
) -> Result<pressure::Boundary<'a>, KineticsError> {
    if scene.espm.uses(MethodOption::DemBoundary) {
        return dem_pressure
            .map(pressure::Boundary::Dem)
            .ok_or(KineticsError::NoDemPressure);
    }
    Ok(if scene.espm.uses(MethodOption::PassiveBoundary) {
        pressure::Boundary::Passive
    } else if scene.espm.uses(MethodOption::OverburdenBoundary) {
        pressure::Boundary::Overburden
    } else {
        pressure::Boundary::Lithostatic
    })
}

/// The yield region's rule for the scene's options (docs/METHOD.md §4.10).
fn region_rule(input: &KineticsInput) -> yield_region::RegionRule {
    let (scene, h) = (input.scene, input.kin.grid.h);
    yield_region::RegionRule {
        dmax: scene
            .espm
            .uses(MethodOption::DmaxQuantile)
            .then(|| yield_region::DmaxQuantile::new(h, scene.large_diameter(), input.blade_top)),
        outer_contour: scene.espm.uses(MethodOption::OuterContour),
    }
}

/// ρ: `--density`, else `espm.density`, else grain density × φ_b.
fn density(
    input: &KineticsInput,
    surface: &FreeSurface,
) -> Result<(f64, &'static str), KineticsError> {
    if let Some(rho) = input.density_override {
        return Ok((rho, "--density"));
    }
    if let Some(rho) = input.scene.espm.density {
        return Ok((rho, "espm.density"));
    }
    match surface.phi_b {
        Some(phi_b) => Ok((input.scene.grains.density * phi_b, "grains.density × phi_b")),
        None => Err(KineticsError::MissingDensity),
    }
}

/// Y_top: where the free surface meets the face, capped at the blade's top (docs/METHOD.md §4.9).
fn integration_top(
    input: &KineticsInput,
    surface: &FreeSurface,
    face: &Face,
    warnings: &mut Vec<String>,
) -> f64 {
    let (meets, w) = surface.meets_face(&input.kin.grid, face);
    warnings.extend(w);
    match input.blade_top {
        Some(top) if meets > top + 1e-9 * input.kin.grid.h => {
            warnings.push(format!(
                "grains stand above the blade's top: the free surface meets the face line at \
                 Y = {meets:.4}, the blade ends at Y = {top:.4}; grains spill over it and the \
                 force is integrated to the blade's top only. A taller blade (dem.blade_height, \
                 or the deck's) keeps them in front"
            ));
            top
        }
        _ => meets,
    }
}

/// Warnings about the yield region: no flow at all, masked rows, rows far from the face.
fn region_warnings(
    kin: &Kinematics,
    face: &Face,
    region: &yield_region::YieldRegion,
    y_top: f64,
) -> Vec<String> {
    use yield_region::RowStart;
    let g = &kin.grid;
    let mut w = Vec::new();
    if region.no_flow {
        w.push(format!(
            "no flow: |D|_max = {:.3e} over the grains ahead of the face (zero, or round-off of \
             a rigid field); p is lithostatic everywhere and the force is the lithostatic one. \
             Check that the plough moves in the frames kept (plough.type, plough.speed, \
             --from-time)",
            region.dnorm_max
        ));
    }
    let rows = (0..g.ny).filter(|&iy| g.y(iy) >= -1e-9 * g.h && g.y(iy) < y_top);
    let (mut masked, mut far) = (Vec::new(), Vec::new());
    for iy in rows {
        match region.start[iy] {
            RowStart::Masked => masked.push(format!("{}", g.y(iy))),
            RowStart::TooFar { ix } => far.push(format!(
                "Y = {} (first node X = {}, face X = {:.3})",
                g.y(iy),
                g.x(ix),
                face.x_p(g.y(iy))
            )),
            RowStart::Node { .. } => {}
        }
    }
    if !masked.is_empty() {
        w.push(format!(
            "{} rows below Y_top are entirely masked ahead of the face (lithostatic; the face \
             integral bridges them): Y = {}. More frames (an earlier --from-time, a longer run) \
             or a coarser grid (--grid) put samples in their cells",
            masked.len(),
            masked.join(", ")
        ));
    }
    if !far.is_empty() {
        w.push(format!(
            "{} rows have no valid node within 2h of the face; they are lithostatic and the \
             face integral bridges them: {}. More frames or a coarser grid (--grid) fill the \
             cells at the face",
            far.len(),
            far.join("; ")
        ));
    }
    w
}

fn check_parameters(input: &KineticsInput) -> Result<(), KineticsError> {
    let s = input.scene;
    let bad = |key, value, why| Err(KineticsError::BadParameter { key, value, why });
    let h = input.kin.grid.h;
    if !(h.is_finite() && h > 0.0) {
        return bad("espm.grid", h, "the grid spacing must be > 0");
    }
    if !(s.espm.beta > 0.0 && s.espm.beta < 1.0) {
        return bad("espm.beta", s.espm.beta, "β must lie in (0, 1)");
    }
    if s.espm.phi_measured() {
        let msg = "φ is \"measured\" and was not resolved: the pipeline (`espm-post DUMPDIR`) \
                   measures it with `calibrate`; elsewhere give degrees";
        return bad("espm.phi_deg", s.espm.phi_deg, msg);
    }
    if !(s.espm.phi_deg >= 0.0 && s.espm.phi_deg < 90.0) {
        return bad("espm.phi_deg", s.espm.phi_deg, "φ must lie in [0°, 90°)");
    }
    let alpha = s.plough.angle_deg;
    if !(alpha > 0.0 && alpha <= 90.0) {
        return bad("plough.angle_deg", alpha, "α must lie in (0°, 90°]");
    }
    if !(s.gravity.is_finite() && s.gravity > 0.0) {
        return bad("gravity", s.gravity, "g must be > 0");
    }
    if !(s.plough.width.is_finite() && s.plough.width > 0.0) {
        return bad("plough.width", s.plough.width, "the width must be > 0");
    }
    for (key, v) in [
        ("--density", input.density_override),
        ("espm.density", s.espm.density),
    ] {
        if let Some(rho) = v.filter(|r| !(r.is_finite() && *r > 0.0)) {
            return bad(key, rho, "the density must be > 0");
        }
    }
    if let Some(top) = input.blade_top.filter(|t| !t.is_finite()) {
        return bad("blade top", top, "the blade's top must be finite");
    }
    if let SurfaceInput::Flat { height } = input.surface
        && !height.is_finite()
    {
        return bad("plough.depth", height, "the surface height must be finite");
    }
    Ok(())
}

/// Every field the kinetics reads has one value per node, finite at valid nodes.
fn check_kinematics(kin: &Kinematics) -> Result<(), KineticsError> {
    let g = &kin.grid;
    if kin.valid.len() != g.len() {
        return Err(KineticsError::GridMismatch {
            field: "valid",
            len: kin.valid.len(),
            expected: g.len(),
        });
    }
    let fields: [(&'static str, &[f64]); 8] = [
        ("vx", &kin.vx),
        ("vy", &kin.vy),
        ("dxx", &kin.dxx),
        ("dxy", &kin.dxy),
        ("dyy", &kin.dyy),
        ("dnorm", &kin.dnorm),
        ("ax", &kin.ax),
        ("ay", &kin.ay),
    ];
    for (field, f) in fields {
        if f.len() != g.len() {
            return Err(KineticsError::GridMismatch {
                field,
                len: f.len(),
                expected: g.len(),
            });
        }
        if let Some(k) = (0..g.len()).find(|&k| kin.valid[k] && !f[k].is_finite()) {
            let (ix, iy) = g.coords(k);
            return Err(KineticsError::BadValue {
                field,
                ix,
                iy,
                x: g.x(ix),
                y: g.y(iy),
                value: f[k],
            });
        }
    }
    Ok(())
}
