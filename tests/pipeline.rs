//! `espm-post DUMPDIR` end to end: a real LIGGGHTS fixture, a synthetic dump with known motion
//! through files, and bad input at the command line.

mod util;

use espm::dump::write::{Style, write_frame};
use espm::dump::{Boundary, Frame};
use std::path::Path;
use util::{espm_post, repo, text};

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn real_liggghts_fixture_gives_finite_forces_and_every_output() {
    let out = tempfile::tempdir().unwrap();
    let dir = repo("fixtures/liggghts/plough_small");
    let o = espm_post(&[dir.to_str().unwrap(), "--out", out.path().to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("frames 61") && stdout.contains("grains 517"),
        "{stdout}"
    );
    let f = read_json(&out.path().join("forces.json"));
    for k in ["fx", "fy", "fn", "ft"] {
        assert!(f["espm"][k].as_f64().unwrap().is_finite(), "{f}");
    }
    assert!(
        f["espm"]["fx"].as_f64().unwrap() < 0.0,
        "the draft resists the motion: {f}"
    );
    assert_eq!(f["dem"]["frames"], 61);
    let v = std::fs::read_to_string(out.path().join("velocity.csv")).unwrap();
    assert!(v.starts_with("X,Y,vx,vy,count,solid_fraction\n"));
    for name in ["fields.h5", "fields.vti"] {
        assert!(out.path().join(name).is_file(), "{name}");
    }
}

#[test]
fn per_processor_pieces_of_a_two_rank_run_are_merged() {
    let out = tempfile::tempdir().unwrap();
    let dir = repo("fixtures/liggghts/plough_mpi2");
    let o = espm_post(&[dir.to_str().unwrap(), "--out", out.path().to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("frames 3"),
        "{}",
        text(&o)
    );
}

/// A 2D lattice of grains in rigid translation plus simple shear, the plough (type 2) moving
/// at v_c: every frame written as LAMMPS writes it.
fn write_lattice_dumps(dir: &Path, u0: f64, shear: f64, vc: f64) {
    let lattice: Vec<[f64; 2]> = (0..40)
        .flat_map(|i| (0..12).map(move |j| [4.0 + 0.25 * i as f64, 1.125 + 0.25 * j as f64]))
        .collect();
    for n in 0..5u64 {
        let t = n as f64 * 0.01;
        let mut pos: Vec<[f64; 2]> = lattice
            .iter()
            .map(|p| [p[0] + (u0 + shear * p[1]) * t, p[1]])
            .collect();
        pos.push([2.0 + vc * t, 1.0]);
        pos.push([1.8 + vc * t, 1.3]);
        let k = pos.len();
        let frame = Frame {
            timestep: 100 * n,
            sim_box: util::box_2d([0.0, 0.0], [50.0, 20.0], Boundary::Shrink),
            columns: vec![],
            id: (1..=k as u64).rev().collect(),
            kind: (0..k).map(|i| if i + 2 < k { 1 } else { 2 }).collect(),
            pos: [
                pos.iter().map(|p| p[0]).collect(),
                pos.iter().map(|p| p[1]).collect(),
                vec![0.0; k],
            ],
            vel: None,
            force: None,
            radius: Some(vec![0.1; k]),
            extra: vec![],
        };
        let mut bytes = Vec::new();
        write_frame(&mut bytes, &frame, Style::Lammps).unwrap();
        std::fs::write(dir.join(format!("lattice.{}.txt", 100 * n)), bytes).unwrap();
    }
}

/// The lattice dumps with the scene of their plough (v_c = 2).
fn lattice_dir(u0: f64, shear: f64) -> tempfile::TempDir {
    let dumps = tempfile::tempdir().unwrap();
    write_lattice_dumps(dumps.path(), u0, shear, 2.0);
    std::fs::write(
        dumps.path().join("scene.toml"),
        "dt = 1.0e-4\n[plough]\nspeed = 2.0\ndepth = 3.0\n[espm]\ndensity = 1.0\n",
    )
    .unwrap();
    dumps
}

/// `velocity.csv` of a successful `espm-post DUMPS`.
fn velocity_csv_of(dumps: &Path) -> String {
    let out = tempfile::tempdir().unwrap();
    let o = espm_post(&[
        dumps.to_str().unwrap(),
        "--out",
        out.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::read_to_string(out.path().join("velocity.csv")).unwrap()
}

#[test]
fn a_sheared_lattice_bins_to_the_imposed_velocity_through_files() {
    let (u0, shear, vc) = (0.5, 0.4, 2.0);
    let dumps = lattice_dir(u0, shear);
    let csv = velocity_csv_of(dumps.path());
    let mut nodes = 0;
    for line in csv.lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|s| s.parse().unwrap()).collect();
        // Lattice rows at y = 1.125 + 0.25 j; the tip at y = 1: a node's cell
        // [Y − 0.25, Y + 0.25) holds the rows with Y − 0.25 ≤ 0.125 + 0.25 j < Y + 0.25.
        let rows: Vec<f64> = (0..12)
            .map(|j| 0.125 + 0.25 * j as f64)
            .filter(|y| *y >= v[1] - 0.25 && *y < v[1] + 0.25)
            .collect();
        let mean_y = 1.0 + rows.iter().sum::<f64>() / rows.len() as f64;
        let expect = u0 + shear * mean_y - vc;
        assert!(
            (v[2] - expect).abs() < 1e-6,
            "{line}: vx {} vs {expect}",
            v[2]
        );
        assert!(v[3].abs() < 1e-6, "{line}");
        nodes += 1;
    }
    assert!(nodes > 50, "{csv}");
}

#[test]
fn a_file_named_for_one_timestep_but_holding_two_is_read_in_full() {
    let dumps = lattice_dir(0.5, 0.4);
    let separate = velocity_csv_of(dumps.path());
    // lattice.200.txt now also holds timestep 300: the header-only scan of files named by
    // their timestep is wrong about it, and the run scans every file in full instead.
    let (a, b) = (
        dumps.path().join("lattice.200.txt"),
        dumps.path().join("lattice.300.txt"),
    );
    let joined = std::fs::read_to_string(&a).unwrap() + &std::fs::read_to_string(&b).unwrap();
    std::fs::write(&a, joined).unwrap();
    std::fs::remove_file(&b).unwrap();
    assert_eq!(velocity_csv_of(dumps.path()), separate);
}

/// `dem-boundary` needs the grains' pressure (5.7); the LIGGGHTS fixture's dumps have none.
#[test]
fn the_dem_boundary_without_a_pressure_column_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let fixture = util::repo("fixtures/liggghts/plough_small");
    let o = util::espm_post(&[
        fixture.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--option",
        "dem-boundary",
    ]);
    assert!(!o.status.success());
    assert!(
        util::text(&o).contains("no `pressure` column"),
        "{}",
        util::text(&o)
    );
    assert!(!out.exists(), "nothing is written");
}

#[test]
fn bad_input_names_the_place_and_writes_nothing() {
    let out = tempfile::tempdir().unwrap();
    let empty = tempfile::tempdir().unwrap();
    std::fs::write(empty.path().join("scene.toml"), "").unwrap();
    let o = espm_post(&[
        empty.path().to_str().unwrap(),
        "--out",
        out.path().to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains(empty.path().to_str().unwrap()),
        "{}",
        text(&o)
    );
    let bad_scene = tempfile::tempdir().unwrap();
    write_lattice_dumps(bad_scene.path(), 0.0, 0.0, 1.0);
    std::fs::write(
        bad_scene.path().join("scene.toml"),
        "[plough]\nangle_deg = 120.0\n",
    )
    .unwrap();
    let o = espm_post(&[
        bad_scene.path().to_str().unwrap(),
        "--out",
        out.path().to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("plough.angle_deg"),
        "{}",
        text(&o)
    );
    let o = espm_post(&[
        bad_scene.path().to_str().unwrap(),
        "--grid=0.5",
        "--scene",
        "/nonexistent/scene.toml",
    ]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("/nonexistent/scene.toml"),
        "{}",
        text(&o)
    );
    assert_eq!(
        std::fs::read_dir(out.path()).unwrap().count(),
        0,
        "nothing written"
    );
}

#[test]
fn field_command_gives_the_lithostatic_force_of_a_simple_shear_at_phi_zero() {
    let dir = tempfile::tempdir().unwrap();
    let mut csv = String::from("X,Y,vx,vy\n");
    for j in -2..25 {
        for i in -30..60 {
            let (x, y) = (0.5 * i as f64, 0.5 * j as f64);
            csv.push_str(&format!("{x},{y},{},0\n", -10.0 + 0.5 * y));
        }
    }
    let field = dir.path().join("shear.csv");
    std::fs::write(&field, csv).unwrap();
    let scene = dir.path().join("scene.toml");
    std::fs::write(
        &scene,
        "[espm]\ndensity = 1.0\nphi_deg = 0.0\nmethod = \"paper\"\n[plough]\ndepth = 10.0\n",
    )
    .unwrap();
    let o = espm_post(&[
        "field",
        field.to_str().unwrap(),
        "--scene",
        scene.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    // field writes into the CSV's field/ by default.
    let f = read_json(&dir.path().join("field/forces.json"));
    let a = 50f64.to_radians();
    let magnitude = 10.0 * 10.0 / (2.0 * a.sin());
    let (fx, fy) = (
        f["espm"]["fx"].as_f64().unwrap(),
        f["espm"]["fy"].as_f64().unwrap(),
    );
    assert!((fx + magnitude * a.sin()).abs() < 1e-6 * magnitude, "{f}");
    assert!((fy + magnitude * a.cos()).abs() < 1e-6 * magnitude, "{f}");
}

/// A run that fails after binning (a grid too coarse for any flowing row, `--grid 1000`)
/// leaves the previous set whole, and two runs at once into one OUT each leave a whole set:
/// the manifest verifies, every file carries one run's settings, and no stage is left.
#[test]
fn the_outputs_of_a_run_are_one_set_even_when_a_run_fails_or_two_run_at_once() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("OUT");
    let dir = repo("fixtures/liggghts/plough_small");
    let (d, o) = (dir.to_str().unwrap(), out.to_str().unwrap());
    let first = espm_post(&[d, "--out", o, "--beta", "0.05"]);
    assert!(first.status.success(), "{}", text(&first));
    let before = espm::util::fs::verify_set(&out).unwrap();
    let failed = espm_post(&[d, "--out", o, "--grid", "1000"]);
    assert!(!failed.status.success(), "{}", text(&failed));
    assert_eq!(espm::util::fs::verify_set(&out).unwrap(), before);
    for trial in 0..4 {
        let runs: Vec<_> = ["0.05", "0.1"]
            .map(|beta| {
                std::process::Command::new(env!("CARGO_BIN_EXE_espm-post"))
                    .args([d, "--out", o, "--beta", beta])
                    .stdout(std::process::Stdio::null())
                    .spawn()
                    .unwrap()
            })
            .into_iter()
            .collect();
        for mut r in runs {
            assert!(r.wait().unwrap().success(), "trial {trial}");
        }
        espm::util::fs::verify_set(&out).unwrap();
        // fields.h5 holds the command line of the run whose forces.json is there
        let command = read_json(&out.join("forces.json"))["provenance"]["command"]
            .as_str()
            .unwrap()
            .to_owned();
        let h5 = std::fs::read(out.join("fields.h5")).unwrap();
        assert!(
            h5.windows(command.len()).any(|w| w == command.as_bytes()),
            "trial {trial}: fields.h5 is not from the run `{command}`"
        );
        let stray: Vec<_> = std::fs::read_dir(tmp.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains("espm-stage"))
            .collect();
        assert!(stray.is_empty(), "trial {trial}: {stray:?}");
    }
}
