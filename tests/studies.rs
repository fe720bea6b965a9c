//! The study commands on a tiny scene (a few hundred grains, a few thousand steps): the
//! tables have their columns and finite numbers, the plots are written, the sweep shares the
//! settled bed between speeds and reuses complete runs.

use clap::ValueEnum;
use espm::dem::RunOptions;
use espm::scene::Scene;
use espm::studies::knobs::{Knob, KnobPlan, knob_study};
use espm::studies::post::{self, Averaging};
use espm::studies::psi::psi_variants;
use espm::studies::sensitivity::{Axis, SensitivityPlan, sensitivity};
use espm::studies::sweep::{Sweep, SweepPlan, sweep};
use espm::studies::tradeoff::{TradeoffPlan, tradeoff};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// A bed of ~300 grains 20 long, a cut 3 deep, 4 units of travel.
fn tiny_scene(beds: &Path) -> Scene {
    let text = format!(
        "units = \"lj\"\ngravity = 1.0\ndt = 1.0e-4\n\
         [grains]\ndiameters = [0.67, 0.47]\nfractions = [0.5, 0.5]\n\
         [plough]\ndepth = 3.0\nspeed = 10.0\n\
         [espm]\ngrid = 0.5\n\
         [dem]\nbed_length = 20.0\nbed_height = 5.0\nsettle_time = 2.0\ntravel = 4.0\n\
         bed_cache = \"{}\"\n",
        beds.display()
    );
    Scene::parse(&text, "tiny").unwrap()
}

/// A fresh directory under the test target's temporary directory.
fn fresh(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("studies")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The sweep over v_c = 5, 10, run once for all tests.
fn the_sweep() -> &'static (PathBuf, Sweep) {
    static SWEEP: OnceLock<(PathBuf, Sweep)> = OnceLock::new();
    SWEEP.get_or_init(|| {
        let dir = fresh("sweep");
        let plan = SweepPlan {
            scene: tiny_scene(&dir.join("beds")),
            speeds: vec![10.0, 5.0],
            out: dir.join("out"),
            opts: RunOptions::default(),
            avg: Averaging::default(),
        };
        let s = sweep(&plan).unwrap();
        (dir, s)
    })
}

/// Reads a CSV: header and rows of cells.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (header, rows)
}

/// Every cell of these columns is a finite number.
fn assert_finite(path: &Path, columns: &[&str]) {
    let (header, rows) = read_csv(path);
    assert!(!rows.is_empty(), "{}: no rows", path.display());
    for c in columns {
        let k = header
            .iter()
            .position(|h| h == c)
            .unwrap_or_else(|| panic!("{}: no column {c} in {header:?}", path.display()));
        for r in &rows {
            assert_eq!(r.len(), header.len());
            let v: f64 = r[k].parse().unwrap_or_else(|_| panic!("{c} = `{}`", r[k]));
            assert!(v.is_finite(), "{c} = {v}");
        }
    }
}

fn assert_plot(stem: &Path) {
    let png = std::fs::read(stem.with_extension("png")).unwrap();
    assert_eq!(&png[1..4], b"PNG", "{}", stem.display());
    let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
    assert!(svg.contains("<svg"));
}

#[test]
fn the_sweep_writes_its_table_and_plot() {
    let (dir, s) = the_sweep();
    let out = dir.join("out");
    let csv = out.join("sweep.csv");
    assert_finite(
        &csv,
        &[
            "v_c",
            "espm_fx",
            "espm_fx_spread",
            "espm_fy",
            "espm_fn",
            "espm_ft",
            "dem_fx",
            "dem_fy",
            "dem_fx_spread",
            "psi_deg",
            "delta_deg",
            "dem_cpu_s",
        ],
    );
    let (header, rows) = read_csv(&csv);
    assert_eq!(header[0], "v_c");
    let speeds: Vec<&str> = rows.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(speeds, ["5", "10"], "sorted by speed");
    assert_plot(&out.join("sweep"));
    assert!(
        std::fs::read_to_string(out.join("sweep.md"))
            .unwrap()
            .contains("√(2gH)")
    );
    // each speed's own pipeline outputs
    for r in &s.rows {
        assert!(r.run.dir.join("espm").join("forces.json").exists());
        assert!(r.run.frames >= 20, "{} frames", r.run.frames);
        // ψ of eq. 6.1 and δ are complementary
        let phi = |n: &str| r.variants.iter().find(|v| v.name == n).unwrap().phi_deg;
        assert!((phi("psi") + phi("delta") - 90.0).abs() < 1e-9);
    }
    // the same travel per frame at both speeds, the same travel
    assert_eq!(s.rows[0].run.frames, s.rows[1].run.frames);
}

#[test]
fn the_second_speed_reuses_the_settled_bed_and_a_rerun_reuses_the_runs() {
    let (dir, s) = the_sweep();
    assert!(s.rows[0].run.settled, "the first speed settles the bed");
    assert!(
        !s.rows[1].run.settled,
        "the second speed takes the cached bed"
    );
    assert!(s.rows.iter().all(|r| !r.run.reused));
    let plan = SweepPlan {
        scene: tiny_scene(&dir.join("beds")),
        speeds: vec![5.0, 10.0],
        out: dir.join("out"),
        opts: RunOptions::default(),
        avg: Averaging::default(),
    };
    let again = sweep(&plan).unwrap();
    assert!(again.rows.iter().all(|r| r.run.reused));
    // a rerun from the same dumps gives the same forces (only the measured costs differ)
    for c in ["espm_fx", "espm_fy", "dem_fx", "psi_deg", "espm_psi_fx"] {
        assert_eq!(again.table.column(c), s.table.column(c), "{c}");
    }
    // the recorded DEM cost is read back from run.json (to JSON's float precision)
    let cost = |t: &espm::studies::table::Table| t.column("dem_cpu_s").unwrap();
    for (a, b) in cost(&again.table).iter().zip(cost(&s.table)) {
        assert!((a.unwrap() - b.unwrap()).abs() < 1e-9);
    }
}

#[test]
fn beta_and_grid_studies_on_a_dump_directory() {
    let (_, s) = the_sweep();
    let run = &s.rows[1].run;
    let scene = Scene::load(&run.dir.join("scene.toml")).unwrap();
    for (knob, values, name) in [
        (Knob::Beta, vec![0.05, 0.1, 0.2], "beta"),
        (Knob::Grid, vec![0.5, 1.0], "grid"),
    ] {
        let out = fresh(&format!("knob_{name}"));
        let plan = KnobPlan {
            dir: run.dir.clone(),
            scene: scene.clone(),
            knob,
            values: values.clone(),
            avg: Averaging::default(),
            out: out.clone(),
        };
        let study = knob_study(&plan).unwrap();
        assert_eq!(study.forces.len(), values.len());
        let csv = out.join(format!("study_{name}.csv"));
        assert_finite(&csv, &[name, "espm_fx", "espm_fy", "espm_fx_rel", "dem_fx"]);
        assert_plot(&out.join(format!("study_{name}")));
        // the scene's own setting is the reference of the relative columns
        let rel = study.table.column("espm_fx_rel").unwrap();
        let own = values.iter().position(|v| *v == 0.05 || *v == 0.5).unwrap();
        assert_eq!(rel[own], Some(0.0));
    }
}

#[test]
fn psi_resolves_the_kinetics_with_phi_from_the_dem_force() {
    let (_, s) = the_sweep();
    let run = &s.rows[1].run;
    let scene = Scene::load(&run.dir.join("scene.toml")).unwrap();
    let dump = post::open(&run.dir, &scene, scene.espm.grid, &Averaging::default()).unwrap();
    let (_, base) = post::solve(&dump, &scene).unwrap();
    let v = psi_variants(&dump, &scene, &base).unwrap();
    let names: Vec<&str> = v.iter().map(|v| v.name).collect();
    assert_eq!(names, ["phi", "psi", "delta"]);
    let d = base.dem.unwrap();
    let want = d.f_n.mean.abs().atan2(d.f_t.mean.abs()).to_degrees();
    assert!((v[1].phi_deg - want).abs() < 1e-12);
    // a different φ gives a different force, or the kinetics refuse it and say why
    let fx = |i: usize| v[i].forces.as_ref().map(|f| f.espm.fx.mean);
    match fx(2) {
        Some(f) => assert_ne!(f, fx(0).unwrap()),
        None => assert!(v[2].warnings[0].contains("refused"), "{:?}", v[2].warnings),
    }
    let solved = v.iter().filter_map(|v| v.forces.as_ref());
    assert!(solved.clone().count() >= 1);
    assert!(solved.map(|f| f.espm.fx.mean).all(f64::is_finite));
}

#[test]
fn sensitivity_to_speed_compares_strain_rates_on_a_shared_grid() {
    let (dir, _) = the_sweep();
    let out = fresh("sensitivity");
    let plan = SensitivityPlan {
        scene: tiny_scene(&dir.join("beds")),
        axis: Axis::Vc,
        values: vec![5.0, 10.0],
        line_y: None,
        line_x_max: None,
        out: out.clone(),
        opts: RunOptions::default(),
        avg: Averaging::default(),
    };
    let s = sensitivity(&plan).unwrap();
    assert_eq!(s.line_y, 2.5, "0.9 H = 2.7 snapped to the nearest grid row");
    assert_finite(
        &out.join("sensitivity_line.csv"),
        &[
            "X",
            "mean_dxx_over_vc",
            "spread_dxy_over_vc",
            "dyy_over_vc_vc10",
        ],
    );
    let erel = out.join("sensitivity_erel.csv");
    assert_finite(
        &erel,
        &["vc", "line_erel_dxx", "grid_erel_dyy", "grid_nodes"],
    );
    // with two runs, e_rel (4.5) is the same for both, and at most 1
    let e = s.erel.column("grid_erel_dxx").unwrap();
    let (a, b) = (e[0].unwrap(), e[1].unwrap());
    assert!((a - b).abs() < 1e-12 && (0.0..=1.0).contains(&a), "{a} {b}");
    for c in ["dxx", "dxy", "dyy", "erel"] {
        assert_plot(&out.join(format!("sensitivity_{c}")));
    }
}

#[test]
fn tradeoff_measures_cost_and_deviation_from_the_finest_run() {
    let out = fresh("tradeoff");
    let plan = TradeoffPlan {
        scene: tiny_scene(&out.join("unused-beds")),
        scales: vec![1.0, 1.25],
        travels: vec![0.5],
        frames: vec![],
        grids: vec![1.0],
        out: out.clone(),
        opts: RunOptions::default(),
        avg: Averaging::default(),
    };
    let t = tradeoff(&plan).unwrap();
    let labels: Vec<&str> = t.rows.iter().map(|r| r.coarse.label.as_str()).collect();
    assert_eq!(
        labels,
        ["finest (d x1)", "d x1.25", "travel x0.5", "grid h=1"]
    );
    let csv = out.join("tradeoff.csv");
    assert_finite(
        &csv,
        &[
            "total_cpu_s",
            "plough_cpu_s",
            "espm_dev",
            "dem_dev",
            "espm_fx",
            "grains",
        ],
    );
    let dev = t.table.column("espm_dev").unwrap();
    assert_eq!(
        dev[0],
        Some(0.0),
        "the reference deviates by nothing from itself"
    );
    // coarser grains are fewer; the grid variant has the reference's DEM force exactly
    assert!(t.rows[1].run.grains < t.rows[0].run.grains);
    assert_eq!(t.table.column("dem_dev").unwrap()[3], Some(0.0));
    // every bed was settled in this study, so each DEM row carries a settling cost
    assert!(out.join("beds").is_dir());
    assert!(t.rows.iter().all(|r| r.settle_cpu > 0.0));
    assert!(t.answer.contains("ESPM") && t.answer.contains("DEM"));
    // every method is measured on the same dumps, F_x and F_y one by one, and answered for
    for m in espm::scene::Method::value_variants() {
        let name = m.name();
        for c in ["fx", "fy", "vs_dem"] {
            assert_finite(&csv, &[&format!("{name}_{c}")]);
        }
        for c in ["dev_fx", "dev_fy"] {
            let dev = t.table.column(&format!("{name}_{c}")).unwrap();
            assert_eq!(
                dev[0],
                Some(0.0),
                "{name}_{c}: the reference against itself"
            );
        }
        let rows: Vec<f64> = t
            .rows
            .iter()
            .map(|r| r.methods.iter().find(|x| x.0 == *m).unwrap().1.fx.mean)
            .collect();
        assert_eq!(
            t.table.column(&format!("{name}_fx")).unwrap(),
            rows.iter().map(|&v| Some(v)).collect::<Vec<_>>()
        );
        assert!(
            t.answer.contains(&format!("- ESPM `{name}`")),
            "{}",
            t.answer
        );
    }
    // the grid variant's DEM force is the reference's: never the DEM answer
    let dem_line = t.answer.lines().find(|l| l.starts_with("- DEM")).unwrap();
    assert!(!dem_line.contains("grid"), "{dem_line}");
    assert_plot(&out.join("tradeoff"));
}

#[test]
fn bad_requests_fail_with_a_message() {
    let bin = env!("CARGO_BIN_EXE_espm-post");
    let run = |args: &[&str]| {
        let o = std::process::Command::new(bin).args(args).output().unwrap();
        assert!(!o.status.success(), "{args:?}");
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    let dir = fresh("bad");
    let out = dir.display().to_string();
    assert!(run(&["sweep", "demo", "--speeds", "1,x", "-o", &out]).contains("--speeds"));
    assert!(run(&["sweep", "demo", "--engine", "liggghts", "-o", &out]).contains("liggghts"));
    assert!(run(&["sensitivity", "demo", "--vary", "nu=1,2", "-o", &out]).contains("nu=1,2"));
    assert!(run(&["study-beta", &out, "--betas", "0.05"]).contains("scene.toml"));
}
