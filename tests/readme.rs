//! The README's walkthrough, "From LIGGGHTS dumps to a force plot and a ParaView view", run as
//! it is written: its code blocks are taken from README.md and run, in a temporary directory
//! that holds a copy of `fixtures/liggghts/plough_small`, with the built `espm-post` on PATH.
//! The `sh` blocks run in bash (`-euo pipefail`), the `python` blocks in Debian's python3
//! (h5py; xarray with h5netcdf and pandas). The ParaView block runs under `xvfb-run`, and the
//! view it renders, `walk/view.png`, is decoded and looked at (size, 1:1, colours). A missing
//! h5py, xarray, pvpython, xvfb-run or xauth skips its block with a message, and fails the test
//! when `CI` is set.

mod util;

use espm::output::h5::read_h5;
use plotters::style::colors::colormaps::ViridisRGB;
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::Command;
use util::{DEBIAN_PYTHON, repo, require_h5py, require_tool, require_xarray};

const HEADING: &str = "## From LIGGGHTS dumps to a force plot and a ParaView view";

/// The walkthrough's text: from its heading to the next heading of its level.
fn section() -> String {
    let readme = std::fs::read_to_string(repo("README.md")).unwrap();
    let start = readme
        .find(&format!("\n{HEADING}\n"))
        .expect("README.md has the walkthrough's heading");
    let body = &readme[start + HEADING.len() + 2..];
    let end = body.find("\n## ").unwrap_or(body.len());
    body[..end].to_string()
}

/// The fenced code blocks of `text`: (info string, code).
fn blocks(text: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut open: Option<(String, String)> = None;
    for line in text.lines() {
        match (&mut open, line.strip_prefix("```")) {
            (None, Some(info)) => open = Some((info.trim().to_string(), String::new())),
            (Some(_), Some("")) => out.push(open.take().unwrap()),
            (Some((_, code)), _) => {
                code.push_str(line);
                code.push('\n');
            }
            (None, None) => {}
        }
    }
    assert!(open.is_none(), "an unclosed code block in the walkthrough");
    out
}

/// A temporary directory holding `fixtures/liggghts/plough_small` as in the repository.
fn workspace() -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().unwrap();
    let rel = "fixtures/liggghts/plough_small";
    let dest = tmp.path().join(rel);
    std::fs::create_dir_all(&dest).unwrap();
    for e in std::fs::read_dir(repo(rel)).unwrap() {
        let e = e.unwrap();
        assert!(e.file_type().unwrap().is_file(), "{:?}", e.path());
        std::fs::copy(e.path(), dest.join(e.file_name())).unwrap();
    }
    let root = tmp.path().to_path_buf();
    (tmp, root)
}

/// PATH with the built `espm-post` first.
fn path_with_binary() -> std::ffi::OsString {
    let bin = Path::new(env!("CARGO_BIN_EXE_espm-post")).parent().unwrap();
    let rest = std::env::var_os("PATH").unwrap_or_default();
    std::env::join_paths(std::iter::once(bin.to_path_buf()).chain(std::env::split_paths(&rest)))
        .unwrap()
}

/// Runs `program args… code` in `dir`; returns stdout, panicking with the output on failure
/// or when stderr reports an error (VTK's readers report one and go on).
fn run(program: &str, args: &[&str], code: &str, dir: &Path) -> String {
    let out = Command::new(program)
        .args(args)
        .arg(code)
        .current_dir(dir)
        .env("PATH", path_with_binary())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success() && !stderr.contains("ERROR"),
        "{program} failed on\n{code}\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    stdout
}

#[test]
fn the_walkthrough_runs_as_written() {
    let blocks = blocks(&section());
    let infos: Vec<&str> = blocks.iter().map(|b| b.0.as_str()).collect();
    assert_eq!(
        infos,
        ["sh", "python", "python", "sh"],
        "the walkthrough's blocks"
    );
    let (_tmp, root) = workspace();

    let printed = run("bash", &["-euo", "pipefail", "-c"], &blocks[0].1, &root);
    assert!(printed.contains("ESPM force per unit width"), "{printed}");
    let out = root.join("walk/out");
    for file in [
        "forces.json",
        "forces_timeseries.csv",
        "plots/forces_timeseries_fx.png",
        "plots/forces_timeseries_fy.png",
        "plots/pressure.png",
        "fields.h5",
        "fields.vti",
        "geometry.vtp",
    ] {
        assert!(out.join(file).is_file(), "walk/out/{file} is missing");
    }
    let scene = std::fs::read_to_string(root.join("walk/scene.toml")).unwrap();
    assert!(scene.contains("# measured"), "a drafted scene: {scene}");

    if require_h5py() {
        check_python_example(&blocks[1].1, &root, &out);
    }
    if require_xarray() {
        check_xarray_example(&blocks[2].1, &root, &out);
    }
    let paraview = ["pvpython", "xvfb-run", "xauth"].map(require_tool);
    if paraview.iter().all(|&present| present) && require_h5py() {
        run("bash", &["-euo", "pipefail", "-c"], &blocks[3].1, &root);
        let state = std::fs::read_to_string(root.join("walk/view.pvsm")).unwrap();
        for needle in ["walk/out/fields.vti", "walk/out/geometry.vtp", "Glyph"] {
            assert!(state.contains(needle), "walk/view.pvsm lacks {needle}");
        }
        check_view(&blocks[3].1, &root.join("walk/view.png"), &out);
    }
}

/// An 8-bit RGB image, row by row from the top.
struct Picture {
    width: usize,
    height: usize,
    rgb: Vec<[u8; 3]>,
}

type Lines = std::ops::RangeInclusive<usize>;

impl Picture {
    /// Decodes the PNG at `path` (RGB or RGBA; alpha dropped).
    fn read(path: &Path) -> Picture {
        let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
        let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
        decoder.set_transformations(png::Transformations::normalize_to_color8());
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        let channels = match info.color_type {
            png::ColorType::Rgb => 3,
            png::ColorType::Rgba => 4,
            other => panic!("{path:?} is {other:?}, not RGB"),
        };
        let rgb = buf[..info.buffer_size()]
            .chunks_exact(channels)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        let (width, height) = (info.width as usize, info.height as usize);
        Picture { width, height, rgb }
    }

    fn at(&self, col: usize, row: usize) -> [u8; 3] {
        self.rgb[row * self.width + col]
    }

    /// The box of the columns and of the rows of which at least a twentieth are pixels that
    /// `is` holds for (a colour's region, without the stray anti-aliased pixels of text).
    fn region(&self, is: impl Fn([u8; 3]) -> bool) -> (Lines, Lines) {
        let (w, h) = (self.width, self.height);
        let lines = |n: usize, long: usize, count: &dyn Fn(usize) -> usize| -> Lines {
            let many: Vec<usize> = (0..n).filter(|&i| count(i) >= long / 20).collect();
            let (lo, hi) = (many.first(), many.last());
            *lo.expect("a region of the colour")..=*hi.unwrap()
        };
        let cols = lines(w, h, &|c| (0..h).filter(|&r| is(self.at(c, r))).count());
        let rows = lines(h, w, &|r| (0..w).filter(|&c| is(self.at(c, r))).count());
        (cols, rows)
    }

    /// The pixels of columns `cols` and rows `rows`.
    fn within(&self, cols: Lines, rows: Lines) -> Vec<[u8; 3]> {
        rows.flat_map(|r| cols.clone().map(move |c| self.at(c, r)))
            .collect()
    }
}

/// The largest difference of one channel between two colours.
fn distance(a: [u8; 3], b: [u8; 3]) -> u8 {
    (0..3).map(|i| a[i].abs_diff(b[i])).max().unwrap()
}

/// How many of `pixels` lie within 8 of viridis (plotters' table, matplotlib's map), counted
/// by the quarter of the map they are nearest to.
fn viridis_quarters(pixels: &[[u8; 3]]) -> [usize; 4] {
    let map: Vec<[u8; 3]> = (0..256)
        .map(|i| ViridisRGB::get_color_normalized(i as f32, 0.0, 255.0))
        .map(|c| [c.0, c.1, c.2])
        .collect();
    let mut quarters = [0; 4];
    for &c in pixels {
        let nearest = (0..map.len()).min_by_key(|&i| distance(c, map[i])).unwrap();
        if distance(c, map[nearest]) <= 8 {
            quarters[nearest / 64] += 1;
        }
    }
    quarters
}

/// The numbers in `code` from `{key}[` to the next `]`, as in `key=[1600, 620]`.
fn numbers_after(code: &str, key: &str) -> Vec<f64> {
    let start = code
        .find(&format!("{key}["))
        .unwrap_or_else(|| panic!("the ParaView block sets no {key}"))
        + key.len()
        + 1;
    let list = &code[start..start + code[start..].find(']').unwrap()];
    list.split(',').map(|n| n.trim().parse().unwrap()).collect()
}

/// `walk/view.png` as the ParaView block `code` asks for it: the size of its
/// `ImageResolution`, and nowhere a NaN colour of ParaView's own (5.11: yellow for its default
/// map, red for its viridis preset); the grid, found as
/// the region of the block's `NanColor`, drawn at 1:1 and filling most of the frame; in it,
/// the pressure in colours of every quarter of viridis, the white arrows of V, the black face
/// and the magenta free surface.
fn check_view(code: &str, png: &Path, out: &Path) {
    let picture = Picture::read(png);
    let (w, h) = (picture.width, picture.height);
    let size = numbers_after(code, "ImageResolution=");
    assert_eq!(vec![w as f64, h as f64], size, "the size of {png:?}");
    let distinct: HashSet<&[u8; 3]> = picture.rgb.iter().collect();
    assert!(distinct.len() >= 100, "{png:?}: {} colours", distinct.len());
    for (own, colour) in [
        ("the default map", [255, 255, 0]),
        ("the viridis preset", [255, 0, 0]),
    ] {
        let seen = picture.rgb.iter().filter(|&&c| distance(c, colour) <= 10);
        assert_eq!(
            seen.count(),
            0,
            "{png:?} has ParaView's NaN colour for {own}"
        );
    }

    let nan = numbers_after(code, "NanColor = ");
    let grey = [0, 1, 2].map(|i| (nan[i] * 255.0).round() as u8);
    let (cols, rows) = picture.region(|c| distance(c, grey) <= 2);
    let (wide, high) = (cols.end() - cols.start(), rows.end() - rows.start());
    let grid = read_h5(&out.join("fields.h5")).unwrap().grid;
    let aspect = (grid.nx - 1) as f64 / (grid.ny - 1) as f64;
    let drawn = wide as f64 / high as f64;
    assert!(
        (drawn / aspect - 1.0).abs() < 0.01,
        "the grid drawn {wide} x {high} px, {drawn:.4} wide per high; {aspect:.4} at 1:1"
    );
    assert!(
        wide > w * 6 / 10 && high > h * 6 / 10,
        "the grid fills {wide} x {high} of {w} x {h} px"
    );

    let inside = picture.within(cols, rows);
    let area = inside.len();
    let quarters = viridis_quarters(&inside);
    assert!(
        quarters.iter().all(|&n| n >= area / 1000) && quarters.iter().sum::<usize>() >= area / 20,
        "pixels of viridis by quarter {quarters:?}, of {area} in the grid"
    );
    let count = |colour: [u8; 3]| inside.iter().filter(|&&c| c == colour).count();
    let (white, black, magenta) = (count([255; 3]), count([0; 3]), count([255, 0, 255]));
    assert!(
        white >= area / 200,
        "{white} white pixels (arrows) of {area}"
    );
    assert!(
        black >= 100 && magenta >= 100,
        "{black} black pixels (the face), {magenta} magenta (the free surface)"
    );
}

/// The Python example prints the unit, the node count of `bed`, the command, and p along
/// the row Y = 1 as `fields.h5` holds it.
fn check_python_example(code: &str, root: &Path, out: &Path) {
    let printed = run(DEBIAN_PYTHON, &["-c"], code, root);
    let set = read_h5(&out.join("fields.h5")).unwrap();
    let bed = set
        .mask("bed")
        .unwrap()
        .valid
        .iter()
        .filter(|&&b| b)
        .count();
    let mut lines = printed.lines();
    let head = lines.next().unwrap();
    let want =
        format!("p in lj stress on {bed} nodes, by espm-post fixtures/liggghts/plough_small");
    assert!(head.starts_with(&want), "{head}\nwanted {want}");
    let g = set.grid;
    let row = g.row_of(1.0).unwrap();
    let p = set.written_values(set.field("pressure").unwrap());
    let want: Vec<(f64, f64)> = (0..g.nx)
        .map(|ix| (g.x(ix), p[g.index(ix, row)]))
        .filter(|(_, v)| v.is_finite())
        .collect();
    let got: Vec<(f64, f64)> = lines
        .map(|l| {
            let l = l.strip_prefix("X = ").unwrap_or_else(|| panic!("{l}"));
            let (x, v) = l.split_once("  p = ").unwrap();
            (x.trim().parse().unwrap(), v.trim().parse().unwrap())
        })
        .collect();
    assert!(!want.is_empty(), "row Y = 1 has pressures");
    assert_eq!(got.len(), want.len(), "{printed}");
    for ((gx, gv), (wx, wv)) in got.iter().zip(&want) {
        assert!((gx - wx).abs() < 1e-9, "X {gx} vs {wx}");
        assert!((gv - wv).abs() <= 5e-5 + 1e-12 * wv.abs(), "p {gv} vs {wv}");
    }
}

/// The xarray example prints the row Y = 1's node count, largest p and unit, then the bed's
/// largest p and its X, as `fields.h5` holds them.
fn check_xarray_example(code: &str, root: &Path, out: &Path) {
    let printed = run(DEBIAN_PYTHON, &["-c"], code, root);
    let set = read_h5(&out.join("fields.h5")).unwrap();
    let g = set.grid;
    let p = set.written_values(set.field("pressure").unwrap());
    let finite = |i: usize| p[i].is_finite().then_some((g.x(i % g.nx), p[i]));
    let largest = |nodes: Vec<(f64, f64)>| {
        nodes.into_iter().fold(
            (f64::NAN, f64::NEG_INFINITY),
            |a, b| if b.1 > a.1 { b } else { a },
        )
    };
    let row = g.row_of(1.0).unwrap();
    let in_row: Vec<_> = (0..g.nx)
        .filter_map(|ix| finite(g.index(ix, row)))
        .collect();
    let (count, (_, row_max)) = (in_row.len(), largest(in_row));
    let (x_max, bed_max) = largest((0..p.len()).filter_map(finite).collect());
    let lines: Vec<&str> = printed.lines().collect();
    assert_eq!(
        lines,
        [
            format!("row Y = 1: {count} nodes, largest p {row_max:?} lj stress"),
            format!("largest p of the bed: {bed_max:?} at X = {x_max:?}"),
        ],
        "{printed}"
    );
}

#[test]
fn the_block_reader_finds_fenced_blocks_and_their_languages() {
    let text = "a\n```sh\necho 1\necho 2\n```\nb\n```python\nprint(3)\n```\n";
    let b = blocks(text);
    assert_eq!(
        b,
        [
            ("sh".to_string(), "echo 1\necho 2\n".to_string()),
            ("python".to_string(), "print(3)\n".to_string())
        ]
    );
}
