//! The scene file (`scene.toml`): what every engine and tool shares about one plough run.
//!
//! Inputs: TOML text (docs/METHOD.md §5). Output: a validated [`Scene`]. Unknown keys are errors and
//! impossible values are errors that name the key (`plough.angle_deg`, `espm.grid`, …).
//! Units are those of the scene (`units = "lj"`: g = 1 and the paper's Table 1 lengths).

use serde::{Deserialize, Serialize};
use std::path::Path;

pub mod draft;

/// An error in a scene file: where, and what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The reason is in the message, not a `source`: a chain printed with `{:#}` would
    /// repeat it.
    #[error("{path}: cannot read: {error}")]
    Io { path: String, error: std::io::Error },
    #[error(
        "{path}: no such scene file, and not the name of an embedded scene (embedded: {names}; \
         `espm-post scene NAME` prints one)"
    )]
    NotFound { path: String, names: String },
    #[error("{path}: {message}")]
    Syntax { path: String, message: String },
    #[error("{path}: key `{key}`: {message}")]
    Value {
        path: String,
        key: String,
        message: String,
    },
}

/// Unit system of the scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Units {
    /// Nondimensional, g = 1 (the paper's Table 1).
    Lj,
    /// SI units.
    Si,
}

/// The ESPM method: the paper's steps with their open choices fixed (docs/METHOD.md §4.10). Further
/// methods are named presets of measured improvements; `paper` stays as written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// docs/METHOD.md §4 as written: the paper's method with its open choices fixed.
    Paper,
    /// `paper` with the face as a no-slip edge of the velocity differences (the plough at rest
    /// in its own frame), so that the grains' slip on the face enters D (docs/METHOD.md §4.10).
    #[serde(rename = "no-slip-face")]
    #[value(name = "no-slip-face")]
    NoSlipFace,
    /// `paper` with the options that measured most robust (docs/METHOD.md §4.10):
    /// [`Method::ROBUST`].
    Robust,
    /// `no-slip-face` with the face's shear from Coulomb friction on the plough
    /// (docs/METHOD.md §4.10): [`Method::COULOMB_FACE`]. The default until 2026-12-18.
    #[serde(rename = "coulomb-face")]
    #[value(name = "coulomb-face")]
    CoulombFace,
    /// `no-slip-face` with the face a fully rough wall (docs/METHOD.md §4.10):
    /// [`Method::ROUGH_FACE`].
    #[serde(rename = "rough-face")]
    #[value(name = "rough-face")]
    RoughFace,
    /// `coulomb-face` with each pressure run starting where the flowing grains' vertical
    /// stress carries the overburden, a passive (Rankine) state at X_b rather than an
    /// isotropic one (docs/METHOD.md §4.10): [`Method::COULOMB_OVERBURDEN`]. The default: on
    /// the validation table (docs/validation/) it is the closest to the DEM and the most robust
    /// of the presets, and beats `paper` on both on every run.
    #[default]
    #[serde(rename = "coulomb-overburden")]
    #[value(name = "coulomb-overburden")]
    CoulombOverburden,
    /// `coulomb-overburden` with each pressure run's start raised by the momentum flux of the
    /// decelerating bed ahead (docs/METHOD.md §4.10): [`Method::COULOMB_INERTIAL`].
    #[serde(rename = "coulomb-inertial")]
    #[value(name = "coulomb-inertial")]
    CoulombInertial,
    /// `rough-face` with `coulomb-inertial`'s start of each pressure run: overburden and the
    /// bed's momentum flux (docs/METHOD.md §4.10): [`Method::ROUGH_INERTIAL`].
    #[serde(rename = "rough-inertial")]
    #[value(name = "rough-inertial")]
    RoughInertial,
    /// `rough-inertial` with each run started at the rheology's passive limit instead of the
    /// local overburden, the face's own node too where the flow there is that node alone
    /// (docs/METHOD.md §4.10): [`Method::ROUGH_PASSIVE`].
    #[serde(rename = "rough-passive")]
    #[value(name = "rough-passive")]
    RoughPassive,
}

impl Method {
    /// The options of the preset `robust`: the face's shear, a normalisation that ignores
    /// single nodes, and a pressure solve that does not amplify noise (chosen by the
    /// measurements of docs/METHOD.md §4.10; `outer-contour` measured neutral and
    /// `physical-smoothing` worse there).
    pub const ROBUST: &'static [MethodOption] = &[
        MethodOption::NoSlipFace,
        MethodOption::DmaxQuantile,
        MethodOption::SmoothDirection,
    ];

    /// The options of the preset `coulomb-face`: the face's no-slip edge shapes D and so the
    /// pressure; the face's shear is Coulomb's, σ_nt = min(k/√2, μ_w) p.
    pub const COULOMB_FACE: &'static [MethodOption] =
        &[MethodOption::NoSlipFace, MethodOption::WallFriction];

    /// The options of the preset `rough-face`: the face's no-slip edge, and its shear the
    /// largest the rheology carries, σ_nt = (k/√2) p, as on a wall rough at the grain scale.
    pub const ROUGH_FACE: &'static [MethodOption] =
        &[MethodOption::NoSlipFace, MethodOption::RoughFace];

    /// The options of the preset `coulomb-overburden`: `coulomb-face`'s, and p(X_b) from the
    /// overburden, p (1 − k D̂_yy) = ρg(Y_s − Y).
    pub const COULOMB_OVERBURDEN: &'static [MethodOption] = &[
        MethodOption::NoSlipFace,
        MethodOption::WallFriction,
        MethodOption::OverburdenBoundary,
    ];

    /// The options of the preset `coulomb-inertial`: `coulomb-overburden`'s, and p(X_b) raised
    /// by the bed's momentum flux, ρ ∫ a_x dX from X_b to the end of the bed ahead.
    pub const COULOMB_INERTIAL: &'static [MethodOption] = &[
        MethodOption::NoSlipFace,
        MethodOption::WallFriction,
        MethodOption::OverburdenBoundary,
        MethodOption::InertialBoundary,
    ];

    /// The options of the preset `rough-inertial`: `rough-face`'s, and `coulomb-inertial`'s
    /// p(X_b).
    pub const ROUGH_INERTIAL: &'static [MethodOption] = &[
        MethodOption::NoSlipFace,
        MethodOption::RoughFace,
        MethodOption::OverburdenBoundary,
        MethodOption::InertialBoundary,
    ];

    /// The options of the preset `rough-passive`: `rough-face`'s, p(X_b) at the passive limit
    /// p (1 − k/√2) = ρg(Y_s − Y), raised by the bed's momentum flux.
    pub const ROUGH_PASSIVE: &'static [MethodOption] = &[
        MethodOption::NoSlipFace,
        MethodOption::RoughFace,
        MethodOption::PassiveBoundary,
        MethodOption::InertialBoundary,
    ];

    /// The name written in `forces.json` `settings.method` and accepted by `--method`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Paper => "paper",
            Method::NoSlipFace => "no-slip-face",
            Method::Robust => "robust",
            Method::CoulombFace => "coulomb-face",
            Method::RoughFace => "rough-face",
            Method::CoulombOverburden => "coulomb-overburden",
            Method::CoulombInertial => "coulomb-inertial",
            Method::RoughInertial => "rough-inertial",
            Method::RoughPassive => "rough-passive",
        }
    }

    /// The options this preset bundles (none for `paper`).
    pub fn options(self) -> &'static [MethodOption] {
        match self {
            Method::Paper => &[],
            Method::NoSlipFace => &[MethodOption::NoSlipFace],
            Method::Robust => Method::ROBUST,
            Method::CoulombFace => Method::COULOMB_FACE,
            Method::RoughFace => Method::ROUGH_FACE,
            Method::CoulombOverburden => Method::COULOMB_OVERBURDEN,
            Method::CoulombInertial => Method::COULOMB_INERTIAL,
            Method::RoughInertial => Method::ROUGH_INERTIAL,
            Method::RoughPassive => Method::ROUGH_PASSIVE,
        }
    }
}

/// A named improvement of the method (`espm.options`, `--option`; docs/METHOD.md §4.10), each
/// off in `paper`.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
#[value(rename_all = "kebab-case")]
pub enum MethodOption {
    /// The face as a no-slip edge of the velocity differences (the method `no-slip-face`).
    NoSlipFace,
    /// |D|_max as the 0.99 quantile of |D| over the bed away from the tip and the spill region
    /// above the blade's top, not the largest node.
    DmaxQuantile,
    /// Each row's yield boundary X_b at the outer |D| = |D|_c contour (the farthest flowing node
    /// reached from the face through valid bed), not the end of the contiguous run.
    OuterContour,
    /// The derivatives of D̂ in the pressure ODE (5.6) from D̂ smoothed as the velocities are.
    SmoothDirection,
    /// Smoothing of a fixed physical width: all knots and λ per unit length, with spar read at
    /// the paper's grid, so that the width depends on neither h nor the row's extent.
    PhysicalSmoothing,
    /// The face's shear from Coulomb friction on the plough: σ_nt = min(k/√2, μ_w) p at the
    /// face, μ_w the grains' friction (`grains.friction`, the grain–plough friction of the
    /// built-in DEM and the decks), along the grains' slip.
    WallFriction,
    /// p from the least-squares solution of both momentum balances (5.4), (5.5) over the
    /// flowing runs, with the lithostatic values around them as data, instead of the ODE
    /// (5.6): no derivative of D̂ is taken on its own.
    LsqPressure,
    /// The face a fully rough wall: its shear the rheology's largest, σ_nt = (k/√2) p along
    /// the grains' slip (`wall-friction` with μ_w unbounded): a blade rough at the grain scale
    /// (the DEM's row of discs) shears the grains next to it, not its own contacts.
    RoughFace,
    /// Each flowing run's starting value p(X_b) from the DEM's own pressure (5.7) as a
    /// continuum stress (the node's solid fraction times its grains' mean p_i), instead of
    /// lithostatic: a diagnostic of the ODE's boundary condition on dumps with a `pressure`
    /// column, not a predictor (it needs the DEM's forces, which the method avoids).
    DemBoundary,
    /// Each flowing run's starting value p(X_b) such that the flowing material's vertical
    /// stress (5.1) there carries the overburden, p (1 − k D̂_yy) = ρg(Y_s − Y), instead of
    /// p = ρg(Y_s − Y), with which σ_yy jumps at the yield boundary.
    OverburdenBoundary,
    /// Each flowing run's p(X_b), and the face node's where the run is that node alone, at the
    /// rheology's passive (Rankine) limit, p (1 − k/√2) = ρg(Y_s − Y): the rigid bed the plough
    /// pushes ahead of the flow is at incipient failure, not at rest. Takes precedence over
    /// `overburden-boundary`; `dem-boundary` over both.
    PassiveBoundary,
    /// Each flowing run's p(X_b) raised by the momentum the bed ahead gives up as the plough
    /// slows it, ρ ∫_{X_b}^{X_e} a_x dX along the row (the x-balance (5.4) with isotropic
    /// stress ahead of the flow): the rigid region is not static but decelerating.
    InertialBoundary,
}

impl MethodOption {
    /// The option's name in `espm.options`, `--option` and `forces.json` `settings.options`.
    pub fn name(self) -> &'static str {
        match self {
            MethodOption::NoSlipFace => "no-slip-face",
            MethodOption::DmaxQuantile => "dmax-quantile",
            MethodOption::OuterContour => "outer-contour",
            MethodOption::SmoothDirection => "smooth-direction",
            MethodOption::PhysicalSmoothing => "physical-smoothing",
            MethodOption::WallFriction => "wall-friction",
            MethodOption::LsqPressure => "lsq-pressure",
            MethodOption::RoughFace => "rough-face",
            MethodOption::DemBoundary => "dem-boundary",
            MethodOption::OverburdenBoundary => "overburden-boundary",
            MethodOption::PassiveBoundary => "passive-boundary",
            MethodOption::InertialBoundary => "inertial-boundary",
        }
    }
}

/// The dump axes that form the 2D plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Plane {
    /// x horizontal, y vertical (true 2D).
    Xy,
    /// x horizontal, z vertical (a quasi-2D slab; dump z becomes y).
    Xz,
}

impl Plane {
    /// Index of the dump axis used as the vertical coordinate.
    pub fn vertical_axis(self) -> usize {
        match self {
            Plane::Xy => 1,
            Plane::Xz => 2,
        }
    }
    /// Index of the out-of-plane dump axis (averaged over).
    pub fn normal_axis(self) -> usize {
        match self {
            Plane::Xy => 2,
            Plane::Xz => 1,
        }
    }
}

/// Smoothing parameter: R's `spar`, or no smoothing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Spar {
    Value(f64),
    #[serde(with = "none_string")]
    None,
}

/// `espm.phi_deg`: a number, or `"measured"` (NaN in memory; a NaN number is refused).
mod phi_value {
    use serde::{Deserialize, Deserializer, Serializer};

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Raw {
        Num(f64),
        Text(String),
    }

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_nan() {
            s.serialize_str("measured")
        } else {
            s.serialize_f64(*v)
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        match Raw::deserialize(d)? {
            Raw::Num(v) if v.is_nan() => Err(serde::de::Error::custom(
                "φ is not a number (give degrees, or \"measured\")",
            )),
            Raw::Num(v) => Ok(v),
            Raw::Text(t) if t == "measured" => Ok(f64::NAN),
            Raw::Text(t) => Err(serde::de::Error::custom(format!(
                "expected degrees or \"measured\", found \"{t}\""
            ))),
        }
    }
}

mod none_string {
    use serde::{Deserialize, Deserializer, Serializer};
    pub fn serialize<S: Serializer>(s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str("none")
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<(), D::Error> {
        let s = String::deserialize(d)?;
        if s == "none" {
            Ok(())
        } else {
            Err(serde::de::Error::custom(format!(
                "expected a number or \"none\", found \"{s}\""
            )))
        }
    }
}

impl std::str::FromStr for Spar {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "none" {
            return Ok(Spar::None);
        }
        s.parse::<f64>()
            .map(Spar::Value)
            .map_err(|_| format!("spar must be a number or `none`, found `{s}`"))
    }
}

impl Spar {
    /// The numeric spar, or `None` when smoothing is off.
    pub fn value(self) -> Option<f64> {
        match self {
            Spar::Value(v) => Some(v),
            Spar::None => None,
        }
    }
}

/// Grain properties (`[grains]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grains {
    /// Grain material density (mass per area in 2D, per volume in 3D). Table 1: m = 0.45 for
    /// d = 0.67 gives 1.2764.
    #[serde(default = "defaults::density")]
    pub density: f64,
    /// Grain diameters; default the paper's bidisperse 0.67 / 0.47 (ratio 1 : 0.7).
    #[serde(default = "defaults::diameters")]
    pub diameters: Vec<f64>,
    /// Number fractions of each diameter; they must sum to 1.
    #[serde(default = "defaults::fractions")]
    pub fractions: Vec<f64>,
    /// Coulomb friction coefficient μ between grains (and with walls and plough).
    #[serde(default = "defaults::friction")]
    pub friction: f64,
    /// Normal restitution coefficient e_n, in (0, 1].
    #[serde(default = "defaults::restitution")]
    pub restitution: f64,
    /// Normal spring constant k_n (Table 1: 1e6 in units of mg/l).
    #[serde(default = "defaults::stiffness")]
    pub kn: f64,
    /// Tangential spring constant k_t.
    #[serde(default = "defaults::stiffness")]
    pub kt: f64,
    /// Whether grains rotate (the paper suppresses rotation).
    #[serde(default)]
    pub rotation: bool,
    /// Atom types that are container walls, not grains.
    #[serde(default)]
    pub wall_types: Vec<i64>,
}

/// The plough (`[plough]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plough {
    /// Atom type of the plough's discs.
    #[serde(rename = "type", default = "defaults::plough_type")]
    pub atom_type: i64,
    /// Inclination α of the face to the horizontal, degrees, in (0, 90].
    #[serde(default = "defaults::angle")]
    pub angle_deg: f64,
    /// Depth of cut H: the tip below the undisturbed surface.
    #[serde(default = "defaults::depth")]
    pub depth: f64,
    /// Ploughing speed v_c along +x.
    #[serde(default = "defaults::speed")]
    pub speed: f64,
    /// Out-of-plane width; 2D forces are per unit width and are also reported × width.
    #[serde(default = "defaults::width")]
    pub width: f64,
}

/// ESPM post-processing settings (`[espm]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Espm {
    /// Grid spacing h (paper: 0.5).
    #[serde(default = "defaults::grid")]
    pub grid: f64,
    /// R smooth.spline `spar` (paper: 0.6), or "none".
    #[serde(default = "defaults::spar")]
    pub spar: Spar,
    /// Yield threshold β: a node flows when |D| > β |D|_max (paper: 0.05).
    #[serde(default = "defaults::beta")]
    pub beta: f64,
    /// Bulk internal friction angle φ, degrees, in [0, 90); or `"measured"`: measured on the
    /// scene's grains by `espm-post calibrate` (held as NaN until the pipeline resolves it, see
    /// [`Espm::phi_measured`]; a stage handed an unresolved φ refuses it).
    #[serde(default = "defaults::phi", with = "phi_value")]
    pub phi_deg: f64,
    /// Where φ came from when not from the scene's number (a calibration and its cache file);
    /// set by the pipeline, recorded in `forces.json` settings, never read from a scene.
    #[serde(skip)]
    pub phi_source: Option<String>,
    /// Bulk density ρ; when absent, grain density × bulk solid fraction.
    #[serde(default)]
    pub density: Option<f64>,
    /// Region of interest [XMIN, XMAX, YMIN, YMAX] in the plough frame (lengths from the
    /// tip): only samples inside it are binned, others are counted in a warning and dropped.
    /// When absent, each frame's simulation box seen from the tip (widened by two large
    /// diameters). `--region` overrides it.
    #[serde(default)]
    pub region: Option<[f64; 4]>,
    /// The method (docs/METHOD.md §4.10; default `coulomb-face`).
    #[serde(default)]
    pub method: Method,
    /// Named options added to the method's own (docs/METHOD.md §4.10; default none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub options: Vec<MethodOption>,
}

/// A validated scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    #[serde(default = "defaults::units")]
    pub units: Units,
    /// Magnitude of gravity g.
    #[serde(default = "defaults::gravity")]
    pub gravity: f64,
    #[serde(default = "defaults::plane")]
    pub plane: Plane,
    /// The simulation's timestep; dump steps × dt = time.
    #[serde(default = "defaults::dt")]
    pub dt: f64,
    #[serde(default)]
    pub grains: Grains,
    #[serde(default)]
    pub plough: Plough,
    #[serde(default)]
    pub espm: Espm,
    /// Built-in DEM settings (`[dem]`); other tools ignore this table.
    #[serde(default)]
    pub dem: crate::dem::DemSettings,
}

mod defaults {
    use super::*;
    pub fn density() -> f64 {
        1.2764
    }
    pub fn diameters() -> Vec<f64> {
        vec![0.67, 0.47]
    }
    pub fn fractions() -> Vec<f64> {
        vec![0.5, 0.5]
    }
    pub fn friction() -> f64 {
        0.3
    }
    pub fn restitution() -> f64 {
        0.5
    }
    pub fn stiffness() -> f64 {
        1.0e6
    }
    pub fn plough_type() -> i64 {
        2
    }
    pub fn angle() -> f64 {
        50.0
    }
    pub fn depth() -> f64 {
        10.0
    }
    pub fn speed() -> f64 {
        10.0
    }
    pub fn width() -> f64 {
        1.0
    }
    pub fn grid() -> f64 {
        0.5
    }
    pub fn spar() -> Spar {
        Spar::Value(0.6)
    }
    pub fn beta() -> f64 {
        0.05
    }
    pub fn phi() -> f64 {
        25.0
    }
    pub fn units() -> Units {
        Units::Lj
    }
    pub fn gravity() -> f64 {
        1.0
    }
    pub fn plane() -> Plane {
        Plane::Xy
    }
    pub fn dt() -> f64 {
        1.0e-4
    }
}

impl Default for Grains {
    fn default() -> Self {
        toml::from_str("").expect("defaults of [grains]")
    }
}
impl Default for Plough {
    fn default() -> Self {
        toml::from_str("").expect("defaults of [plough]")
    }
}
impl Espm {
    /// Whether φ is `"measured"` and not yet resolved (by `calibrate::measured_phi`).
    pub fn phi_measured(&self) -> bool {
        self.phi_deg.is_nan()
    }

    /// Every option in use: the method's preset and `espm.options`, sorted, each once.
    pub fn all_options(&self) -> Vec<MethodOption> {
        let mut all: Vec<MethodOption> = self.method.options().to_vec();
        all.extend(&self.options);
        all.sort();
        all.dedup();
        all
    }

    /// True when option `o` is in use (by the method's preset or `espm.options`).
    pub fn uses(&self, o: MethodOption) -> bool {
        self.method.options().contains(&o) || self.options.contains(&o)
    }
}

impl Default for Espm {
    fn default() -> Self {
        toml::from_str("").expect("defaults of [espm]")
    }
}
impl Default for Scene {
    fn default() -> Self {
        toml::from_str("").expect("defaults of a scene")
    }
}

/// The scene a command-line argument names: an embedded scene by its name (`demo`, `paper`;
/// [`crate::dem::demo::EMBEDDED`]), else a scene file's path (`./demo` for a file called
/// `demo`). A path that does not exist is an error listing the embedded names.
pub fn resolve(arg: impl AsRef<Path>) -> Result<Scene, SceneError> {
    let arg = arg.as_ref();
    if let Some(scene) = arg.to_str().and_then(crate::dem::demo::embedded) {
        return Ok(scene);
    }
    Scene::load(arg).map_err(|e| match e {
        SceneError::Io { path, error } if error.kind() == std::io::ErrorKind::NotFound => {
            SceneError::NotFound {
                path,
                names: crate::dem::demo::embedded_names(),
            }
        }
        other => other,
    })
}

impl Scene {
    /// Reads and validates a scene file.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|error| SceneError::Io {
            path: path.display().to_string(),
            error,
        })?;
        Scene::parse(&text, &path.display().to_string())
    }

    /// Parses and validates scene text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Scene, SceneError> {
        let scene: Scene = toml::from_str(text).map_err(|e| SceneError::Syntax {
            path: origin.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        scene
            .validate()
            .map_err(|(key, message)| SceneError::Value {
                path: origin.to_string(),
                key,
                message,
            })?;
        Ok(scene)
    }

    /// The scene as TOML text (what decks and dump directories carry).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scene always serialises")
    }

    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let g = &self.grains;
        let p = &self.plough;
        let e = &self.espm;
        positive("gravity", self.gravity)?;
        positive("dt", self.dt)?;
        positive("grains.density", g.density)?;
        if g.diameters.is_empty() {
            return bad("grains.diameters", "needs at least one diameter");
        }
        for d in &g.diameters {
            positive("grains.diameters", *d)?;
        }
        if g.fractions.len() != g.diameters.len() {
            return bad(
                "grains.fractions",
                &format!(
                    "has {} entries but grains.diameters has {}",
                    g.fractions.len(),
                    g.diameters.len()
                ),
            );
        }
        for f in &g.fractions {
            if !(f.is_finite() && *f >= 0.0) {
                return bad("grains.fractions", &format!("{f} is not a fraction ≥ 0"));
            }
        }
        let total: f64 = g.fractions.iter().sum();
        if (total - 1.0).abs() > 1e-9 {
            return bad("grains.fractions", &format!("sum to {total}, not 1"));
        }
        non_negative("grains.friction", g.friction)?;
        if !(g.restitution > 0.0 && g.restitution <= 1.0) {
            return bad(
                "grains.restitution",
                &format!("{} is outside (0, 1]", g.restitution),
            );
        }
        positive("grains.kn", g.kn)?;
        non_negative("grains.kt", g.kt)?;
        if g.wall_types.contains(&p.atom_type) {
            return bad(
                "grains.wall_types",
                &format!("contains the plough's type {}", p.atom_type),
            );
        }
        if !(p.angle_deg > 0.0 && p.angle_deg <= 90.0) {
            return bad(
                "plough.angle_deg",
                &format!("{} is outside (0°, 90°]", p.angle_deg),
            );
        }
        positive("plough.depth", p.depth)?;
        if !(p.speed.is_finite() && p.speed >= 0.0) {
            return bad("plough.speed", &format!("{} is not a speed ≥ 0", p.speed));
        }
        positive("plough.width", p.width)?;
        positive("espm.grid", e.grid)?;
        if let Spar::Value(s) = e.spar
            && !(s.is_finite() && (-1.5..=3.0).contains(&s))
        {
            return bad("espm.spar", &format!("{s} is outside R's range [-1.5, 3]"));
        }
        if !(e.beta > 0.0 && e.beta < 1.0) {
            return bad("espm.beta", &format!("{} is outside (0, 1)", e.beta));
        }
        if !(e.phi_measured() || (e.phi_deg >= 0.0 && e.phi_deg < 90.0)) {
            return bad(
                "espm.phi_deg",
                &format!("{} is outside [0°, 90°)", e.phi_deg),
            );
        }
        if let Some(rho) = e.density {
            positive("espm.density", rho)?;
        }
        if let Some(r) = &e.region {
            check_region(r).or_else(|m| bad("espm.region", &m))?;
        }
        self.dem.validate()?;
        self.check_dem_work()
    }

    /// Bounds on what the built-in DEM would hold and write: at most [`MAX_GRAINS`] grains,
    /// [`MAX_FRAMES`] dump frames, a skin of [`MAX_SKIN`], [`MAX_THREADS`](crate::cli::values::MAX_THREADS) threads,
    /// and a bed at least two large diameters long.
    fn check_dem_work(&self) -> Result<(), (String, String)> {
        let d = &self.dem;
        let large = self.large_diameter();
        if d.bed_length < 2.0 * large {
            return bad(
                "dem.bed_length",
                &format!(
                    "{} is shorter than two large grain diameters ({})",
                    d.bed_length,
                    2.0 * large
                ),
            );
        }
        let grains = crate::dem::bed::grain_count(self);
        if grains > MAX_GRAINS {
            return bad(
                "dem.bed_length",
                &format!(
                    "a bed of {} × {} (dem.bed_length × dem.bed_height) holds about {grains} grains of grains.diameters, more than {MAX_GRAINS}",
                    d.bed_length, d.bed_height
                ),
            );
        }
        if d.travel > 0.0 && self.plough.speed == 0.0 {
            return bad(
                "plough.speed",
                "is 0 while dem.travel > 0: the plough would never cover it (set dem.travel = 0 for a plough at rest)",
            );
        }
        let steps = |time: f64| time / self.dt;
        let moving = if d.travel > 0.0 {
            steps(d.travel / self.plough.speed)
        } else {
            0.0
        };
        let frames = (moving + steps(d.sample_time)) / d.dump_every as f64;
        if frames.is_nan() || frames > MAX_FRAMES as f64 {
            return bad(
                "dem.dump_every",
                &format!(
                    "{} every {} steps of dt = {} over dem.travel {} at plough.speed {} (and dem.sample_time {}) would write {frames:.0} frames, more than {MAX_FRAMES}",
                    "a frame", d.dump_every, self.dt, d.travel, self.plough.speed, d.sample_time
                ),
            );
        }
        if d.skin > MAX_SKIN {
            return bad(
                "dem.skin",
                &format!(
                    "{} is more than {MAX_SKIN} smallest diameters: the neighbour lists would hold most pairs of grains",
                    d.skin
                ),
            );
        }
        if d.threads > crate::cli::values::MAX_THREADS {
            return bad(
                "dem.threads",
                &format!(
                    "{} is more than {}",
                    d.threads,
                    crate::cli::values::MAX_THREADS
                ),
            );
        }
        Ok(())
    }

    /// The smallest grain diameter.
    pub fn small_diameter(&self) -> f64 {
        self.grains
            .diameters
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min)
    }

    /// The largest grain diameter.
    pub fn large_diameter(&self) -> f64 {
        self.grains.diameters.iter().cloned().fold(0.0, f64::max)
    }
}

/// The most grains of a built-in DEM bed (the paper's beds hold about 10⁴).
pub const MAX_GRAINS: usize = 1_000_000;

/// The largest Verlet skin, in smallest grain diameters (default 0.25): each grain's list
/// holds the grains within about this distance, so its memory grows with its square.
pub const MAX_SKIN: f64 = 4.0;

/// The most dump frames a built-in DEM run writes.
pub const MAX_FRAMES: usize = 100_000;

fn bad(key: &str, message: &str) -> Result<(), (String, String)> {
    Err((key.to_string(), message.to_string()))
}

/// Checks a region [XMIN, XMAX, YMIN, YMAX]: finite bounds, XMIN < XMAX and YMIN < YMAX.
pub fn check_region(r: &[f64; 4]) -> Result<(), String> {
    let [x0, x1, y0, y1] = *r;
    if !r.iter().all(|v| v.is_finite()) {
        return Err(format!(
            "{r:?} must be four finite numbers XMIN, XMAX, YMIN, YMAX"
        ));
    }
    if !(x0 < x1 && y0 < y1) {
        return Err(format!("{r:?} needs XMIN < XMAX and YMIN < YMAX"));
    }
    Ok(())
}

/// Requires a finite value > 0.
pub(crate) fn positive(key: &str, v: f64) -> Result<(), (String, String)> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        bad(key, &format!("{v} must be a finite number > 0"))
    }
}

/// Requires a finite value ≥ 0.
pub(crate) fn non_negative(key: &str, v: f64) -> Result<(), (String, String)> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        bad(key, &format!("{v} must be a finite number ≥ 0"))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The key a scene's value error names (`syntax: …` for a syntax error).
    pub(crate) fn err_key(text: &str) -> String {
        match Scene::parse(text, "scene.toml") {
            Err(SceneError::Value { key, .. }) => key,
            Err(SceneError::Syntax { message, .. }) => format!("syntax: {message}"),
            other => panic!("expected an error, got {other:?}"),
        }
    }

    #[test]
    fn phi_measured_parses_round_trips_and_refuses_other_words() {
        let s = Scene::parse("[espm]\nphi_deg = \"measured\"\n", "x").unwrap();
        assert!(s.espm.phi_measured());
        let again = Scene::parse(&s.to_toml(), "round trip").unwrap();
        assert!(again.espm.phi_measured());
        assert!(!Scene::default().espm.phi_measured());
        assert!(Scene::parse("[espm]\nphi_deg = \"measure\"\n", "x").is_err());
        assert!(Scene::parse("[espm]\nphi_deg = nan\n", "x").is_err());
    }

    #[test]
    fn design_example_parses_with_its_values() {
        let text = r#"
units = "lj"
gravity = 1.0
plane = "xy"
dt = 1.0e-4
[grains]
density = 1.2764
diameters = [0.67, 0.47]
fractions = [0.5, 0.5]
friction = 0.3
restitution = 0.5
kn = 1.0e6
kt = 1.0e6
rotation = false
wall_types = []
[plough]
type = 2
angle_deg = 50.0
depth = 10.0
speed = 10.0
width = 1.0
[espm]
grid = 0.5
spar = 0.6
beta = 0.05
phi_deg = 25.0
"#;
        let s = Scene::parse(text, "x").unwrap();
        assert_eq!(s.plough.atom_type, 2);
        assert_eq!(s.espm.spar, Spar::Value(0.6));
        assert_eq!(s.espm.density, None);
        assert_eq!(s, Scene::parse(&s.to_toml(), "round trip").unwrap());
    }

    #[test]
    fn spar_none_is_accepted() {
        let s = Scene::parse("[espm]\nspar = \"none\"\n", "x").unwrap();
        assert_eq!(s.espm.spar, Spar::None);
        assert_eq!(s, Scene::parse(&s.to_toml(), "round trip").unwrap());
    }

    #[test]
    fn the_method_defaults_to_coulomb_overburden_and_an_unknown_one_names_the_key() {
        assert_eq!(Scene::default().espm.method, Method::CoulombOverburden);
        let s = Scene::parse("[espm]\nmethod = \"paper\"\n", "x").unwrap();
        assert_eq!(s.espm.method.name(), "paper");
        let e = Scene::parse("[espm]\nmethod = \"magic\"\n", "x").unwrap_err();
        assert!(e.to_string().contains("method"), "{e}");
    }

    #[test]
    fn options_add_to_the_method_preset_and_an_unknown_one_names_the_key() {
        let text =
            "[espm]\nmethod = \"no-slip-face\"\noptions = [\"outer-contour\", \"no-slip-face\"]\n";
        let s = Scene::parse(text, "x").unwrap();
        assert_eq!(
            s.espm.all_options(),
            vec![MethodOption::NoSlipFace, MethodOption::OuterContour]
        );
        assert!(
            s.espm.uses(MethodOption::OuterContour) && !s.espm.uses(MethodOption::DmaxQuantile)
        );
        assert_eq!(s, Scene::parse(&s.to_toml(), "round trip").unwrap());
        assert_eq!(
            Scene::default().espm.all_options(),
            Method::COULOMB_OVERBURDEN.to_vec()
        );
        let paper = Scene::parse("[espm]\nmethod = \"paper\"\n", "x").unwrap();
        assert!(paper.espm.all_options().is_empty());
        let robust = Scene::parse("[espm]\nmethod = \"robust\"\n", "x").unwrap();
        assert_eq!(robust.espm.all_options(), Method::ROBUST.to_vec());
        let e = Scene::parse("[espm]\noptions = [\"magic\"]\n", "x").unwrap_err();
        assert!(e.to_string().contains("options"), "{e}");
    }

    #[test]
    fn impossible_values_name_their_key() {
        assert_eq!(err_key("[plough]\nangle_deg = 0.0"), "plough.angle_deg");
        assert_eq!(err_key("[plough]\nangle_deg = 91.0"), "plough.angle_deg");
        assert_eq!(err_key("[espm]\ngrid = 0.0"), "espm.grid");
        assert_eq!(err_key("[espm]\ngrid = -1.0"), "espm.grid");
        assert_eq!(err_key("[grains]\ndensity = -1.0"), "grains.density");
        assert_eq!(err_key("[espm]\ndensity = -2.0"), "espm.density");
        assert_eq!(
            err_key("[grains]\nfractions = [0.5, 0.6]"),
            "grains.fractions"
        );
        assert_eq!(err_key("[grains]\nrestitution = 0.0"), "grains.restitution");
        assert_eq!(err_key("[espm]\nbeta = 1.5"), "espm.beta");
        assert_eq!(err_key("[plough]\ndepth = 0.0"), "plough.depth");
        assert_eq!(
            err_key("[espm]\nregion = [0.0, inf, 0.0, 1.0]"),
            "espm.region"
        );
        assert_eq!(
            err_key("[espm]\nregion = [5.0, 1.0, 0.0, 1.0]"),
            "espm.region"
        );
    }

    /// Knobs that would make the built-in DEM hold or write without bound.
    #[test]
    fn dem_work_beyond_its_bounds_names_the_key() {
        assert_eq!(err_key("[dem]\nbed_length = 1e9"), "dem.bed_length");
        assert_eq!(err_key("[dem]\nbed_length = 0.1"), "dem.bed_length");
        assert_eq!(
            err_key("[grains]\ndiameters = [1e-4, 1e-4]"),
            "dem.bed_length"
        );
        assert_eq!(err_key("dt = 1e-300"), "dem.dump_every");
        assert_eq!(err_key("[plough]\nspeed = 0.0"), "plough.speed");
        assert_eq!(err_key("[plough]\nspeed = 1e-300"), "dem.dump_every");
        assert_eq!(err_key("[dem]\nthreads = 100000"), "dem.threads");
        assert_eq!(err_key("[dem]\nskin = 1e6"), "dem.skin");
        assert!(Scene::parse("[dem]\ntravel = 0.0\n[plough]\nspeed = 0.0", "x").is_ok());
    }

    #[test]
    fn resolve_takes_embedded_names_and_paths_and_lists_the_names_when_neither() {
        assert_eq!(resolve("paper").unwrap(), crate::dem::demo::paper_scene());
        assert_eq!(resolve("demo").unwrap(), crate::dem::demo_scene());
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("s.toml");
        std::fs::write(&file, "[plough]\nspeed = 2.0\n").unwrap();
        assert_eq!(resolve(&file).unwrap().plough.speed, 2.0);
        let missing = dir.path().join("papr.toml");
        let e = resolve(&missing).unwrap_err().to_string();
        assert!(e.contains("papr.toml") && e.contains("demo, paper"), "{e}");
    }

    #[test]
    fn unknown_keys_are_errors_that_name_them() {
        let k = err_key("[plough]\nangel_deg = 50.0");
        assert!(k.contains("angel_deg"), "{k}");
        let k = err_key("colour = \"red\"");
        assert!(k.contains("colour"), "{k}");
    }
}
