//! The built-in 2D DEM of the plough scene (paper §3, Table 1).
//!
//! Inputs: a [`Scene`](crate::scene::Scene) (its `[grains]`, `[plough]`, `dt`, `gravity` and this
//! module's `[dem]` table). Outputs: a dump directory that reads like a LIGGGHTS one (docs/METHOD.md §5):
//! `dump.<step>.txt` frames (`id type x y vx vy fx fy radius pressure`, the pressure of eq. 5.7
//! in 2D: Σ_j F_n,ij / 2πr_i), `scene.toml`, and `plough_force.txt` (step, time, F_x, F_y: the
//! sum of the contact forces on the plough's discs, i.e. the force of the grains on the plough).
//!
//! Stages, one file each: `law` (contact law: linear spring–dashpot normal force from e_n,
//! tangential spring with Coulomb truncation), `neighbours` (cell list → half Verlet list with
//! a skin, and its transpose), `system` (each contact computed once, reactions gathered in a
//! fixed order, velocity Verlet, sleeping), `team` (the threads that step a system together,
//! taking chunks of each phase), `bed` (pouring and settling, the settled-bed cache), `plough` (the
//! blade as a row of driven discs), `output` (dump frames), `run` (the whole `simulate` run), `demo` (the embedded demo scene),
//! `incline` (the inclined-plane flow of Appendix B and its embedded scene).
//!
//! Geometry (documented choice): the container is three planar walls, the base y = 0 and the
//! side walls x = 0 and x = `bed_length`, open at the top; walls act on grains only and carry
//! the same contact law with m_eff = m of the grain. Grain types are 1, 2, … by diameter index,
//! skipping the plough's type. Time and steps in the dumps count from the plough's start.
//!
//! The inclined-plane flow of the paper's Appendix B (`incline`) uses three more keys: x
//! periodic over `bed_length` instead of side walls (`periodic`), gravity g (sin θ, −cos θ) in
//! the frame of the base (`incline_deg`: x down the slope, y normal to it), and a rough base of
//! fixed discs in place of the base wall (`base_roughness`).

pub mod bed;
pub mod demo;
pub mod incline;
pub mod law;
pub mod neighbours;
pub mod output;
pub mod plough;
pub mod run;
pub mod system;
pub mod team;

pub use demo::demo_scene;
pub use incline::{InclineReport, incline_scene, run_incline, small_incline_scene};
pub use run::{RunOptions, RunReport, StageStats, simulate};
pub use system::{Body, Config, PairContact, SleepRule, System, Wall};

use serde::{Deserialize, Serialize};

/// An error of the built-in DEM.
#[derive(Debug, thiserror::Error)]
pub enum DemError {
    #[error("body {id}: its position, velocity or radius is not finite (radius must be > 0)")]
    BadBody { id: u64 },
    #[error(
        "step {step}: body {id} at ({:.6e}, {:.6e}) left the scene or became non-finite \
         (the timestep may be too long for the stiffness)",
        pos[0], pos[1]
    )]
    Unstable { step: u64, id: u64, pos: [f64; 2] },
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: line {line}: {message}")]
    BedFile {
        path: String,
        line: usize,
        message: String,
    },
    #[error("scene key `{key}`: {message}")]
    Setting { key: String, message: String },
    #[error("{what}: {value} is not finite; nothing written")]
    NonFinite { what: String, value: f64 },
    #[error(transparent)]
    Fs(#[from] crate::util::fs::FsError),
}

impl DemError {
    pub(crate) fn io(path: &std::path::Path, source: std::io::Error) -> DemError {
        DemError::Io {
            path: path.display().to_string(),
            source,
        }
    }
}

/// Settings of the built-in DEM (`[dem]` in the scene); other engines ignore them.
/// Lengths and times are in the scene's units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemSettings {
    /// Seed of the random bed preparation (grain sizes and positions in the pour).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Length of the container (paper, Table 1: 200).
    #[serde(default = "defaults::bed_length")]
    pub bed_length: f64,
    /// Approximate height of the settled bed: the grain count is
    /// bed_length · bed_height · 0.82 / (mean grain area). Not in Table 1; default twice the
    /// paper's depth of cut.
    #[serde(default = "defaults::bed_height")]
    pub bed_height: f64,
    /// Time the poured grains are given to fall and settle before the plough starts (a bed
    /// 6 high needs about 8: 3 to fall, 5 for the surface avalanches to stop).
    #[serde(default = "defaults::settle_time")]
    pub settle_time: f64,
    /// Distance the plough travels.
    #[serde(default = "defaults::travel")]
    pub travel: f64,
    /// x of the plough's tip at the start; default: the blade's top one large diameter from the
    /// left wall.
    #[serde(default)]
    pub start_x: Option<f64>,
    /// Height of the blade above its tip; default 2 × `plough.depth`.
    #[serde(default)]
    pub blade_height: Option<f64>,
    /// The steady window `[from, to]` in plough travel (the distance the tip has moved since
    /// ploughing started; the tip is at `start_x` + travel): the part of the run the averages
    /// take, the start-up before it left out. A window ending after `travel` ends with the run.
    /// Default: none (each command's own start-up rule).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window: Option<[f64; 2]>,
    /// Steps between dump frames (default 200: 0.02 time units at Δt = 1e-4, so that
    /// v_c · interval stays below a grain diameter for v_c ≤ 20).
    #[serde(default = "defaults::dump_every")]
    pub dump_every: u64,
    /// Verlet skin in units of the smallest grain diameter.
    #[serde(default = "defaults::skin")]
    pub skin: f64,
    /// Let grains at rest sleep (not integrated until touched by a moving body). Measured on
    /// the demo scene (1 thread, CPU time): settling 25.2 s → 14.2 s, ploughing the same bed
    /// 11.7 s → 10.4 s; the mean plough force over the 200 frames moved from F_x = −1392 ± 196
    /// to −1572 ± 195 (standard errors of the instantaneous frame values): no significant change.
    #[serde(default)]
    pub sleep: bool,
    /// Sleep threshold speed, in units of √(g d_large).
    #[serde(default = "defaults::sleep_speed")]
    pub sleep_speed: f64,
    /// Time a grain must stay below the sleep speed before it sleeps.
    #[serde(default = "defaults::sleep_time")]
    pub sleep_time: f64,
    /// Worker threads; 0: all cores. Results do not depend on it.
    #[serde(default)]
    pub threads: usize,
    /// Where settled beds are kept for reuse: "auto" ($XDG_CACHE_HOME/espm/beds or
    /// ~/.cache/espm/beds), "off", or a directory: absolute, or relative to the working
    /// directory and below it (a relative path with `..` is refused).
    #[serde(default = "defaults::bed_cache")]
    pub bed_cache: String,
    /// x periodic with period `bed_length` (no side walls); positions in [0, bed_length).
    #[serde(default, skip_serializing_if = "is_false")]
    pub periodic: bool,
    /// Inclination θ of the base in degrees: gravity is g (sin θ, −cos θ) in the base's frame
    /// (x down the slope, y normal to it). 0: the plough scene's −g ŷ.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub incline_deg: f64,
    /// A rough base: a row of touching fixed discs (Silbert et al. 2001's rough base, as a
    /// single row) of diameter `base_roughness` × the large grain diameter, centres on y = 0,
    /// of atom type `grains.wall_types[0]`, in place of the base wall. 0: the flat base wall.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub base_roughness: f64,
    /// Time dumped after the run-up of a flow without plough (the inclined plane), once steady.
    #[serde(
        default = "defaults::sample_time",
        skip_serializing_if = "defaults::is_sample_time"
    )]
    pub sample_time: f64,
}

// The inclined-plane keys are written only when set, so that plough scenes serialise as before.
fn is_false(v: &bool) -> bool {
    !*v
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn default_seed() -> u64 {
    1
}

mod defaults {
    pub fn bed_length() -> f64 {
        200.0
    }
    pub fn bed_height() -> f64 {
        20.0
    }
    pub fn settle_time() -> f64 {
        10.0
    }
    pub fn travel() -> f64 {
        40.0
    }
    pub fn dump_every() -> u64 {
        200
    }
    pub fn skin() -> f64 {
        0.25
    }
    pub fn sleep_speed() -> f64 {
        0.01
    }
    pub fn sleep_time() -> f64 {
        0.05
    }
    pub fn sample_time() -> f64 {
        20.0
    }
    pub fn is_sample_time(v: &f64) -> bool {
        *v == sample_time()
    }
    pub fn bed_cache() -> String {
        "auto".to_string()
    }
}

impl Default for DemSettings {
    fn default() -> Self {
        toml::from_str("").expect("defaults of [dem]")
    }
}

impl DemSettings {
    /// The steady window in plough travel, its end cut at the run's `travel`; `None` without
    /// `dem.window`.
    pub fn travel_window(&self) -> Option<[f64; 2]> {
        self.window.map(|[from, to]| [from, to.min(self.travel)])
    }

    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<(), (String, String)> {
        use crate::scene::{non_negative, positive};
        positive("dem.bed_length", self.bed_length)?;
        positive("dem.bed_height", self.bed_height)?;
        non_negative("dem.settle_time", self.settle_time)?;
        non_negative("dem.travel", self.travel)?;
        if let Some(x) = self.start_x {
            positive("dem.start_x", x)?;
        }
        if let Some(h) = self.blade_height {
            positive("dem.blade_height", h)?;
        }
        if let Some([from, to]) = self.window
            && !(from.is_finite() && to.is_finite() && 0.0 <= from && from < to)
        {
            return Err((
                "dem.window".into(),
                format!("[{from}, {to}] is not a travel interval 0 ≤ from < to"),
            ));
        }
        if self.dump_every == 0 {
            return Err(("dem.dump_every".into(), "must be at least 1 step".into()));
        }
        positive("dem.skin", self.skin)?;
        positive("dem.sleep_speed", self.sleep_speed)?;
        positive("dem.sleep_time", self.sleep_time)?;
        if !(self.incline_deg.is_finite() && (0.0..90.0).contains(&self.incline_deg)) {
            return Err((
                "dem.incline_deg".into(),
                format!("{} is not in [0, 90)", self.incline_deg),
            ));
        }
        non_negative("dem.base_roughness", self.base_roughness)?;
        non_negative("dem.sample_time", self.sample_time)?;
        if self.bed_cache.is_empty() {
            return Err((
                "dem.bed_cache".into(),
                "is empty (use \"auto\", \"off\" or a directory)".into(),
            ));
        }
        let dir = std::path::Path::new(&self.bed_cache);
        if !dir.is_absolute() && crate::util::fs::climbs_out(dir) {
            return Err((
                "dem.bed_cache".into(),
                format!(
                    "\"{}\" climbs out of the directory it is read from (`..`): name a \
                     directory below it, an absolute path, or \"auto\"",
                    self.bed_cache
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::scene::Scene;
    use crate::scene::tests::err_key as key_of;

    #[test]
    fn bad_dem_values_name_their_key() {
        assert_eq!(key_of("[dem]\nbed_length = 0.0"), "dem.bed_length");
        assert_eq!(key_of("[dem]\ndump_every = 0"), "dem.dump_every");
        assert_eq!(key_of("[dem]\nskin = -1.0"), "dem.skin");
        assert_eq!(key_of("[dem]\nbed_cache = \"\""), "dem.bed_cache");
        assert_eq!(key_of("[dem]\nbed_cache = \"../../X\""), "dem.bed_cache");
        assert_eq!(
            key_of("[dem]\nbed_cache = \"beds/../../X\""),
            "dem.bed_cache"
        );
        assert_eq!(key_of("[dem]\ntravel = nan"), "dem.travel");
        assert_eq!(key_of("[dem]\nincline_deg = 90.0"), "dem.incline_deg");
        assert_eq!(key_of("[dem]\nbase_roughness = -1.0"), "dem.base_roughness");
    }

    #[test]
    fn dem_table_round_trips_and_rejects_unknown_keys() {
        let s = Scene::parse("[dem]\nsleep = true\nstart_x = 20.0\n", "x").unwrap();
        assert!(s.dem.sleep);
        assert_eq!(s, Scene::parse(&s.to_toml(), "round trip").unwrap());
        assert!(Scene::parse("[dem]\nsleeep = true\n", "x").is_err());
    }
}
