//! Input decks for the real DEM engines (LIGGGHTS 3.8, LAMMPS 2021) from a scene, and running
//! them.
//!
//! Inputs: a validated [`Scene`] and its [`Layout`] (the `[dem]` geometry keys), plus
//! [`DeckOptions`] (engine, plough model, file-name stem). Outputs, in one directory: the input
//! deck (`in.NAME`), the plough's STL for the mesh model, `deck.json` (the [`Manifest`]: what
//! [`run::run_engine`] and the reader need to know), and a copy of the scene (`scene.toml`), so
//! the directory is a dump directory for `espm-post DIR` once the engine has run.
//!
//! The run (paper §3, Fig. 3): grains poured from a loose lattice settle in a container
//! (walls at x = 0 and L, floor at 0); the plough, a row of discs of half the large diameter
//! along a face at α (or a mesh plate), is put with its tip `plough.depth` below the surface,
//! grains under it removed, and moved at v_c along +x. Dumps (`dump custom`, one file per output
//! step, columns `id type x y z vx vy vz fx fy fz radius`) and the engine's own force on the plough
//! (Σ fx, Σ f_vertical over its atoms, each line the mean over the dump interval ending at its
//! step) are written while it moves. Contact law and types: [`contact`]. True 2D by default;
//! `plane = "xz"` gives a quasi-2D slab of spheres, periodic in y over `plough.width`.
//! Every string written into a deck passes [`tokens::plain_word`] (no command injection).

pub mod contact;
pub mod layout;
pub mod run;
pub mod script;
pub mod stl;
pub mod tokens;

use crate::scene::Scene;
pub use layout::{Derived, Layout};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// An error while writing a deck.
#[derive(Debug, thiserror::Error)]
pub enum DeckError {
    #[error("key `{key}`: refused {value:?} for an engine deck: it {reason}")]
    UnsafeString {
        key: String,
        value: String,
        reason: String,
    },
    #[error("key `{key}`: {message}")]
    Layout { key: String, message: String },
    #[error("{engine:?} deck: {message}")]
    Unsupported { engine: Engine, message: String },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// The engine a deck is written for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    /// LIGGGHTS-PUBLIC 3.8 (binary `liggghts`).
    Liggghts,
    /// LAMMPS 29 Sep 2021 (binary `lmp`).
    Lammps,
}

impl Engine {
    /// The engine's executable.
    pub fn binary(self) -> &'static str {
        match self {
            Engine::Liggghts => "liggghts",
            Engine::Lammps => "lmp",
        }
    }
}

/// How the plough is modelled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum PloughModel {
    /// A rigid row of discs moved at v_c (the paper's Fig. 3).
    Particles,
    /// A plate (STL mesh) moved with `fix move/mesh` (LIGGGHTS only); one marker atom of the
    /// plough type, which touches nothing, rides at the tip so that dumps show where it is.
    Mesh,
}

/// Choices of a deck that are not part of the scene.
#[derive(Debug, Clone, PartialEq)]
pub struct DeckOptions {
    pub engine: Engine,
    pub plough: PloughModel,
    /// Stem of the deck's file names (`in.NAME`, `NAME.STEP.txt`, `NAME_force.txt`).
    pub name: String,
}

impl Default for DeckOptions {
    fn default() -> Self {
        DeckOptions {
            engine: Engine::Liggghts,
            plough: PloughModel::Particles,
            name: "plough".to_string(),
        }
    }
}

/// What a deck directory holds and how to run it (`deck.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub engine: Engine,
    pub plough_model: PloughModel,
    /// The input file, relative to the deck directory.
    pub input: String,
    /// Dump file pattern for one rank (`*` = step) and for many (`%` = rank); the deck's
    /// `dumpname` variable, overridden with `-var dumpname …`.
    pub dump_pattern: String,
    pub dump_pattern_per_rank: String,
    /// The engine's force history on the plough.
    pub force_file: String,
    /// The plough's STL, for the mesh model.
    pub mesh_file: Option<String>,
    pub settle_steps: u64,
    pub rest_steps: u64,
    pub plough_steps: u64,
    pub total_steps: u64,
    pub dump_every: u64,
    /// Atoms of the plough type in the dumps.
    pub plough_atoms: usize,
    /// The engine's thermo interval (progress lines in its log).
    pub thermo_every: u64,
}

/// A deck in memory: file names (relative) and their contents, and its manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct Deck {
    pub files: Vec<(String, String)>,
    pub manifest: Manifest,
}

/// Builds the deck for a scene.
pub fn build(scene: &Scene, layout: &Layout, opts: &DeckOptions) -> Result<Deck, DeckError> {
    check_strings(scene, opts)?;
    layout.check(scene)?;
    let derived = Derived::of(scene, layout);
    let name = &opts.name;
    let mesh = opts.plough == PloughModel::Mesh;
    if mesh && opts.engine == Engine::Lammps {
        return Err(DeckError::Unsupported {
            engine: opts.engine,
            message: "LAMMPS has no moving mesh walls; use --plough particles".into(),
        });
    }
    if mesh && !derived.slab {
        return Err(DeckError::Unsupported {
            engine: opts.engine,
            message: "LIGGGHTS 3.8 aborts with mesh walls in true 2D (`assertion failed` in \
                      region_neighbor_list_I.h); the mesh plough needs a quasi-2D slab \
                      (plane = \"xz\") or --plough particles"
                .into(),
        });
    }
    let thermo_every = (layout.total_steps(scene) / 200).clamp(100, 10_000);
    let manifest = Manifest {
        engine: opts.engine,
        plough_model: opts.plough,
        input: format!("in.{name}"),
        dump_pattern: format!("{name}.*.txt"),
        dump_pattern_per_rank: format!("{name}.*.%.txt"),
        force_file: format!("{name}_force.txt"),
        mesh_file: mesh.then(|| format!("{name}_plough.stl")),
        settle_steps: layout.settle_steps,
        rest_steps: layout.rest_steps,
        plough_steps: layout.plough_steps(scene),
        total_steps: layout.total_steps(scene),
        dump_every: layout.dump_every,
        plough_atoms: if mesh { 1 } else { derived.plough_atoms() },
        thermo_every,
    };
    let input = script::render(scene, layout, &derived, &manifest);
    let mut files = vec![(manifest.input.clone(), input)];
    if let Some(stl) = &manifest.mesh_file {
        files.push((stl.clone(), stl::plate(scene, layout, &derived)));
    }
    Ok(Deck { files, manifest })
}

/// Refuses any scene string or option that could inject engine commands.
fn check_strings(scene: &Scene, opts: &DeckOptions) -> Result<(), DeckError> {
    tokens::plain_word("--name", &opts.name)?;
    let tree = toml::Value::try_from(scene).expect("a scene always serialises");
    tokens::check_tree("", &tree)
}

/// Writes a deck, its manifest and the scene into `dir` (created when missing).
pub fn write(dir: &Path, scene: &Scene, deck: &Deck) -> Result<(), DeckError> {
    let io = |path: PathBuf| move |source| DeckError::Io { path, source };
    std::fs::create_dir_all(dir).map_err(io(dir.to_path_buf()))?;
    let manifest = serde_json::to_string_pretty(&deck.manifest).expect("a manifest serialises");
    let scene_text = format!(
        "# The scene of this deck (written by espm-post deck).\n{}",
        scene.to_toml()
    );
    let all = deck
        .files
        .iter()
        .map(|(n, t)| (n.as_str(), t.as_str()))
        .chain([
            ("deck.json", manifest.as_str()),
            ("scene.toml", &scene_text),
        ]);
    for (name, text) in all {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(io(path.clone()))?;
    }
    Ok(())
}

/// Reads a deck directory's manifest.
pub fn read_manifest(dir: &Path) -> Result<Manifest, DeckError> {
    let path = dir.join("deck.json");
    let text = std::fs::read_to_string(&path).map_err(|source| DeckError::Io {
        path: path.clone(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|e| DeckError::Io {
        path,
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, e),
    })
}

/// A number as the engines read it: shortest round-trip text (never NaN or ∞: every value is
/// checked finite before it gets here).
pub(crate) fn num(v: f64) -> String {
    debug_assert!(v.is_finite());
    let s = format!("{v}");
    if s.contains('e') || s.contains('.') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}
