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
pub mod shear;
pub mod stl;
pub mod tokens;

use crate::scene::Scene;
pub use layout::{Derived, Layout};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// An error while writing a deck.
#[derive(Debug, thiserror::Error)]
pub enum DeckError {
    #[error("key `{key}`: refused \"{value}\" for an engine deck: it {reason}")]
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
    #[error(transparent)]
    Fs(#[from] crate::util::fs::FsError),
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
    /// A plate (STL mesh) moved with `fix move/mesh`: LIGGGHTS in a quasi-2D slab only
    /// (LIGGGHTS 3.8 aborts with mesh walls in true 2D). One tiny marker atom of the plough type,
    /// which touches nothing, rides just behind the plate's lower edge so that dumps show where
    /// the tip is; the dumps' plough forces are then zero and the force file is the plate's.
    Mesh,
}

/// Choices of a deck that are not part of the scene.
#[derive(Debug, Clone, PartialEq)]
pub struct DeckOptions {
    pub engine: Engine,
    pub plough: PloughModel,
    /// Stem of the deck's file names (`in.NAME`, `NAME.STEP.txt`, `NAME_force.txt`); checked by
    /// [`tokens::plain_word`].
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
    /// The plough's contact lists (`*` = step), LIGGGHTS' `compute pair/gran/local pos id
    /// force` in `dump local` (`crate::dump::contacts`); LIGGGHTS with the disc plough only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_pattern: Option<String>,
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
        contact_pattern: (opts.engine == Engine::Liggghts && !mesh)
            .then(|| format!("{name}_contacts.*.txt")),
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

/// Scene keys holding strings that no deck ever writes (the built-in DEM's own settings).
const NOT_IN_DECKS: &[(&str, &str)] = &[("dem", "bed_cache")];

/// Refuses any scene string or option that could inject engine commands. Every string of the
/// scene is checked (safe by default for keys added later) except [`NOT_IN_DECKS`].
fn check_strings(scene: &Scene, opts: &DeckOptions) -> Result<(), DeckError> {
    tokens::plain_word("--name", &opts.name)?;
    let mut tree = toml::Value::try_from(scene).expect("a scene always serialises");
    for (table, key) in NOT_IN_DECKS {
        if let Some(t) = tree.get_mut(*table).and_then(|t| t.as_table_mut()) {
            t.remove(*key);
        }
    }
    tokens::check_tree("", &tree)
}

/// Writes a deck, its manifest and the scene into `dir` (created when missing), each file
/// with [`crate::util::fs::write_atomic`]: a symlink, directory or device node at a file's
/// name is refused, never written through.
pub fn write(dir: &Path, scene: &Scene, deck: &Deck) -> Result<(), DeckError> {
    let scene_text = format!(
        "# The scene of this deck (written by espm-post deck).\n{}",
        scene.to_toml()
    );
    let files: Vec<(&str, &str)> = deck
        .files
        .iter()
        .map(|(n, t)| (n.as_str(), t.as_str()))
        .chain([("scene.toml", scene_text.as_str())])
        .collect();
    // deck.json also records each file's SHA-256 (key `sha256`), so that an edit is seen.
    #[derive(Serialize)]
    struct WithHashes<'a> {
        #[serde(flatten)]
        manifest: &'a Manifest,
        sha256: std::collections::BTreeMap<&'a str, String>,
    }
    let json = WithHashes {
        manifest: &deck.manifest,
        sha256: files
            .iter()
            .map(|(n, t)| (*n, sha256_hex(t.as_bytes())))
            .collect(),
    };
    let manifest = serde_json::to_string_pretty(&json).expect("a manifest serialises");
    let all = files.into_iter().chain([("deck.json", manifest.as_str())]);
    for (name, text) in all {
        crate::util::fs::write_atomic(&dir.join(name), text.as_bytes())?;
    }
    Ok(())
}

/// SHA-256 of `bytes`, lower-case hex (as `sha256sum` prints it).
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A small scene, changed by `edit`, validated.
    fn scene_with(edit: impl FnOnce(&mut Scene)) -> Scene {
        let base =
            "[plough]\ndepth = 3.0\n[dem]\nbed_length = 30.0\nbed_height = 6.0\ntravel = 10.0\n";
        let mut s = Scene::parse(base, "test").unwrap();
        edit(&mut s);
        s.validate().unwrap();
        s
    }

    fn scene() -> Scene {
        scene_with(|_| {})
    }

    fn slab() -> Scene {
        scene_with(|s| {
            s.plane = crate::scene::Plane::Xz;
            s.plough.width = 2.0;
        })
    }

    fn deck_text(s: &Scene, opts: &DeckOptions) -> String {
        let layout = Layout::for_scene(s).unwrap();
        build(s, &layout, opts).unwrap().files[0].1.clone()
    }

    fn has_line(text: &str, words: &str) -> bool {
        let want: Vec<&str> = words.split_whitespace().collect();
        text.lines()
            .any(|l| l.split_whitespace().collect::<Vec<_>>() == want)
    }

    /// Asserts that the deck `text` has each of `lines` (words compared, not spacing).
    fn assert_lines(text: &str, lines: &[&str]) {
        for line in lines {
            assert!(has_line(text, line), "missing `{line}` in\n{text}");
        }
    }

    #[test]
    fn a_liggghts_deck_is_true_2d_with_the_scene_contact_law() {
        let s = scene();
        let t = deck_text(&s, &DeckOptions::default());
        assert_lines(
            &t,
            &[
                "units lj",
                "dimension 2",
                "boundary f fm p",
                "atom_style granular",
                "pair_style gran model hooke/stiffness tangential history",
                "fix twod all enforce2d",
                "fix integrate grains nve",
                "fix gravity grains gravity 1.0 vector 0 -1 0",
                "neigh_modify exclude type 2 2",
                "timestep 0.0001",
                "reset_timestep 0",
                "fix plough_move plough move linear 10.0 0.0 0.0",
                "compute plough_force plough reduce sum fx fy",
                "fix plough_force_out all ave/time 1 200 200 c_plough_force[1] c_plough_force[2] file plough_force.txt",
                "dump frames all custom 200 ${dumpname} id type x y z vx vy vz fx fy fz radius",
                "variable dumpname index plough.*.txt",
                "set type 1 diameter 0.67",
                "set type 3 diameter 0.47",
                "set group grains density 1.2764",
                "fix wall_x1 grains wall/gran model hooke/stiffness tangential history primitive type 2 xplane 30.0",
            ],
        );
        let gamman = t
            .lines()
            .find(|l| l.starts_with("fix             gamman"))
            .unwrap();
        let values: Vec<f64> = gamman
            .split_whitespace()
            .skip(7)
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(values.len(), 9);
        let table = contact::gamma_n(&s, &contact::AtomTypes::of(&s), false);
        assert_eq!(values, table.values);
        assert!(!t.contains("nve/sphere") && !t.contains("shell"));
    }

    #[test]
    fn rotation_and_the_slab_change_the_commands() {
        let t = deck_text(
            &scene_with(|s| s.grains.rotation = true),
            &DeckOptions::default(),
        );
        assert!(has_line(&t, "fix integrate grains nve/sphere"));
        let t = deck_text(&slab(), &DeckOptions::default());
        assert_lines(
            &t,
            &[
                "dimension 3",
                "boundary f p fm",
                "fix gravity grains gravity 1.0 vector 0 0 -1",
                "compute plough_force plough reduce sum fx fz",
                "displace_atoms plough move 0 0 ${tip} units box",
            ],
        );
        assert!(!t.contains("enforce2d"));
    }

    #[test]
    fn a_lammps_deck_uses_pair_granular_and_disc_masses() {
        let s = scene();
        let opts = DeckOptions {
            engine: Engine::Lammps,
            ..Default::default()
        };
        let t = deck_text(&s, &opts);
        let table = contact::gamma_n(&s, &contact::AtomTypes::of(&s), false);
        let line = format!(
            "pair_coeff 1 3 hooke 1000000.0 {} tangential linear_history 1000000.0 0.0 0.3 damping mass_velocity",
            num(table.get(1, 3))
        );
        assert!(has_line(&t, &line), "missing `{line}`");
        assert_lines(
            &t,
            &[
                "atom_style sphere",
                "pair_style granular",
                "set group grains density/disc 1.2764",
                "dump_modify frames format float %.9g",
            ],
        );
        assert!(!t.contains("property/global"));
    }

    #[test]
    fn the_mesh_needs_liggghts_and_a_slab() {
        let s = scene();
        let layout = Layout::for_scene(&s).unwrap();
        let mesh = DeckOptions {
            plough: PloughModel::Mesh,
            ..Default::default()
        };
        assert!(matches!(
            build(&s, &layout, &mesh),
            Err(DeckError::Unsupported { .. })
        ));
        let lammps = DeckOptions {
            engine: Engine::Lammps,
            ..mesh.clone()
        };
        assert!(matches!(
            build(&s, &layout, &lammps),
            Err(DeckError::Unsupported { .. })
        ));
        let slab = slab();
        let layout = Layout::for_scene(&slab).unwrap();
        let d = build(&slab, &layout, &mesh).unwrap();
        assert_eq!(d.files[1].0, "plough_plough.stl");
        assert_eq!(d.manifest.plough_atoms, 1);
        assert!(
            d.files[0]
                .1
                .contains("fix             plate_move all move/mesh mesh plate linear 10.0")
        );
    }

    #[test]
    fn hostile_strings_are_refused_naming_their_key() {
        let s = scene();
        let layout = Layout::for_scene(&s).unwrap();
        let hostile = DeckOptions {
            name: "x\nshell rm -rf /".into(),
            ..Default::default()
        };
        match build(&s, &layout, &hostile) {
            Err(DeckError::UnsafeString { key, .. }) => assert_eq!(key, "--name"),
            other => panic!("not refused: {other:?}"),
        }
        // The built-in DEM's cache directory is never written into a deck: any path is fine.
        let s2 = scene_with(|s| s.dem.bed_cache = "/my beds/#1".into());
        assert!(build(&s2, &layout, &DeckOptions::default()).is_ok());
    }

    #[test]
    fn numbers_are_written_exactly() {
        assert_eq!(num(1.0e6), "1000000.0");
        assert_eq!(num(1.0e-4), "0.0001");
        assert_eq!(num(0.1 + 0.2), "0.30000000000000004");
        assert_eq!(0.1 + 0.2, num(0.1 + 0.2).parse::<f64>().unwrap());
    }
}
