//! The built-in DEM against exact answers: restitution of a head-on collision, energy
//! conservation of an elastic system, Coulomb sliding on the base, the lithostatic base
//! pressure of a settled bed; and determinism across thread counts and the bed cache; the
//! plough's force split by side of the blade adding up to its total.

use espm::dem::law::ContactLaw;
use espm::dem::{Body, Config, RunOptions, System, Wall, bed, simulate};
use espm::kinematics::sides::{read_sides, side_forces};
use espm::kinetics::Face;
use espm::scene::{Plane, Scene};
use rand::{RngExt, SeedableRng};
use std::collections::HashSet;
use std::path::Path;

fn config(law: ContactLaw, gravity: f64, dt: f64, walls: Vec<Wall>) -> Config {
    Config {
        law,
        density: 1.2764,
        gravity: [0.0, -gravity],
        period: None,
        dt,
        rotation: false,
        walls,
        skin: 0.1,
        sleep: None,
    }
}

fn disc(id: u64, radius: f64, pos: [f64; 2], vel: [f64; 2]) -> Body {
    Body {
        id,
        kind: 1,
        radius,
        pos,
        vel,
        driven: false,
    }
}

/// Runs a head-on collision of two discs until they separate; returns (sys, v_rel before).
fn collide(e: f64, r: [f64; 2]) -> (System, f64) {
    let law = ContactLaw::new(1e6, 1e6, 0.3, e);
    let bodies = [
        disc(1, r[0], [0.0, 0.0], [1.0, 0.0]),
        disc(2, r[1], [r[0] + r[1] + 0.01, 0.0], [-0.5, 0.0]),
    ];
    let mut sys = System::new(config(law, 0.0, 1e-5, vec![]), &bodies).unwrap();
    let apart = |s: &System| s.pos(1)[0] - s.pos(0)[0] > r[0] + r[1] + 0.005;
    while !(sys.time() > 0.02 && apart(&sys)) {
        sys.step().unwrap();
        assert!(sys.time() < 1.0, "no separation");
    }
    (sys, 1.5)
}

#[test]
fn a_head_on_collision_rebounds_with_the_restitution_coefficient() {
    for (e, r) in [
        (0.5, [0.335, 0.335]),
        (0.5, [0.335, 0.235]),
        (0.8, [0.235, 0.335]),
    ] {
        let (sys, before) = collide(e, r);
        let after = sys.vel(1)[0] - sys.vel(0)[0];
        assert!(
            (after / before - e).abs() < 0.01 * e,
            "e = {e}, radii {r:?}: rebound ratio {}",
            after / before
        );
        // momentum is conserved and the motion stays on the line of centres
        let p: f64 = (0..2).map(|i| sys.mass(i) * sys.vel(i)[0]).sum();
        let p0 = sys.mass(0) * 1.0 - sys.mass(1) * 0.5;
        assert!((p - p0).abs() < 1e-12 * p0.abs().max(1.0));
        assert!(sys.vel(0)[1].abs() + sys.vel(1)[1].abs() < 1e-15);
    }
}

#[test]
fn an_elastic_frictionless_system_conserves_energy() {
    let law = ContactLaw::new(1e4, 1e4, 0.0, 1.0);
    let l = 8.0;
    let walls = vec![
        Wall {
            origin: [0.0, 0.0],
            normal: [0.0, 1.0],
        },
        Wall {
            origin: [0.0, l],
            normal: [0.0, -1.0],
        },
        Wall {
            origin: [0.0, 0.0],
            normal: [1.0, 0.0],
        },
        Wall {
            origin: [l, 0.0],
            normal: [-1.0, 0.0],
        },
    ];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let bodies: Vec<Body> = (0..49)
        .map(|i| {
            let pos = [0.8 + 1.05 * (i % 7) as f64, 0.8 + 1.05 * (i / 7) as f64];
            let r = if i % 2 == 0 { 0.335 } else { 0.235 };
            let vel = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
            disc(i as u64 + 1, r, pos, vel)
        })
        .collect();
    let mut sys = System::new(config(law, 1.0, 1e-4, walls), &bodies).unwrap();
    let e0 = sys.energy().total();
    let mut worst: f64 = 0.0;
    for _ in 0..100 {
        sys.run(1000).unwrap();
        worst = worst.max((sys.energy().total() - e0).abs() / e0);
    }
    assert_eq!(sys.step_count(), 100_000);
    assert!(worst < 1e-4, "relative energy error {worst:e}");
    // collisions did happen: kinetic energy was exchanged with the walls and between discs
    assert!(sys.rebuilds() > 10);
}

#[test]
fn a_non_rotating_disc_slides_on_the_base_decelerating_at_mu_g() {
    let mu = 0.3;
    let law = ContactLaw::new(1e6, 1e6, mu, 0.5);
    let base = vec![Wall {
        origin: [0.0, 0.0],
        normal: [0.0, 1.0],
    }];
    let r = 0.335;
    let m = 1.2764 * std::f64::consts::PI * r * r;
    let rest = r - m / 1e6; // at the equilibrium overlap under its weight
    let mut sys = System::new(
        config(law, 1.0, 1e-4, base),
        &[disc(1, r, [0.0, rest], [2.0, 0.0])],
    )
    .unwrap();
    sys.run(5000).unwrap();
    let (t1, v1) = (sys.time(), sys.vel(0)[0]);
    sys.run(40000).unwrap();
    let (t2, v2) = (sys.time(), sys.vel(0)[0]);
    let decel = (v1 - v2) / (t2 - t1);
    assert!(
        (decel - mu).abs() < 1e-3 * mu,
        "deceleration {decel}, μg = {mu}"
    );
    // and it stops (the spring holds it) once the speed is used up: t = v0 / μg ≈ 6.7
    sys.run(30000).unwrap();
    assert!(
        sys.vel(0)[0].abs() < 1e-3,
        "still moving at {}",
        sys.vel(0)[0]
    );
}

/// A small scene for runs through `simulate`.
fn small_scene(cache: &Path) -> Scene {
    let text = format!(
        r#"
[plough]
depth = 2.0
[dem]
bed_length = 20.0
bed_height = 3.5
settle_time = 3.0
travel = 3.0
blade_height = 3.0
dump_every = 500
bed_cache = "{}"
"#,
        cache.display()
    );
    Scene::parse(&text, "small").unwrap()
}

fn run_in_pool(scene: &Scene, out: &Path, threads: usize) -> espm::dem::RunReport {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| simulate(scene, out, &RunOptions::default()))
        .unwrap()
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn one_and_two_threads_and_a_cached_bed_give_identical_dumps() {
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("cache");
    let scene = small_scene(&cache);
    let one = run_in_pool(&scene, &tmp.path().join("one"), 1);
    assert!(one.settle.is_some(), "the first run pours the bed");
    let two = run_in_pool(&scene, &tmp.path().join("two"), 2);
    assert!(two.settle.is_none(), "the second run reuses the cached bed");
    let mut uncached = scene.clone();
    uncached.dem.bed_cache = "off".into();
    let three = run_in_pool(&uncached, &tmp.path().join("three"), 2);
    assert!(three.settle.is_some());
    let a = files(&tmp.path().join("one"));
    assert_eq!(
        a.len(),
        2 + 2 * 7,
        "scene.toml, plough_force.txt and 7 frames, each with its contact list"
    );
    let three_files: Vec<_> = files(&tmp.path().join("three"))
        .into_iter()
        .filter(|(n, _)| n != "scene.toml")
        .collect();
    assert_eq!(a, files(&tmp.path().join("two")));
    let a_no_scene: Vec<_> = a.into_iter().filter(|(n, _)| n != "scene.toml").collect();
    assert_eq!(a_no_scene, three_files);
    // the plough met the grains: on average a resisting force
    let forces = std::fs::read_to_string(tmp.path().join("one/plough_force.txt")).unwrap();
    let fx: Vec<f64> = forces
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.split_whitespace().nth(2).unwrap().parse().unwrap())
        .collect();
    let mean = fx[1..].iter().sum::<f64>() / (fx.len() - 1) as f64;
    assert!(mean < 0.0, "mean F_x = {mean}, rows {fx:?}");
}

/// The plough's contact lists split its force by side of the blade, and the two sides add up
/// to the force on its discs to round-off: frame by frame against `plough_force.txt`, and in
/// `forces.json` (`dem.front` + `dem.back` = `dem`), with no warning of a gap; the summary
/// names both sides, and the force over time is written (`force_over_time`). (Here the
/// back carries nothing: the blade's back faces down and away from its motion; the next test
/// loads both sides.)
#[test]
fn front_and_back_of_the_blade_add_up_to_the_plough_force() {
    let tmp = tempfile::tempdir().unwrap();
    let mut scene = small_scene(&tmp.path().join("cache"));
    scene.dem.dump_every = 250;
    let out = tmp.path().join("run");
    run_in_pool(&scene, &out, 2);
    let mut frame = espm::dump::Frame::default();
    let bytes = std::fs::read(out.join("dump.0.txt")).unwrap();
    espm::dump::parse_frame(&bytes, 1, &mut frame).unwrap();
    let ids: HashSet<u64> = (0..frame.len())
        .filter(|&k| frame.kind[k] == scene.plough.atom_type)
        .map(|k| frame.id[k])
        .collect();
    let face = Face::new(scene.plough.angle_deg);
    let sides = read_sides(&out, &ids, scene.plane, face.normal()).unwrap();
    let log = std::fs::read_to_string(out.join("plough_force.txt")).unwrap();
    let rows: Vec<Vec<f64>> = log
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(sides.len(), rows.len());
    let scale = rows.iter().map(|r| r[2].hypot(r[3])).fold(0.0, f64::max);
    assert!(scale > 0.0, "the plough met grains");
    for r in &rows {
        let s = sides[&(r[0] as u64)];
        for c in 0..2 {
            let gap = s.front[c] + s.back[c] - r[2 + c];
            assert!(gap.abs() < 1e-6 * scale, "step {}: gap {gap} in {c}", r[0]);
        }
    }
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_espm-post"))
        .arg(&out)
        .args(["--out", tmp.path().join("espm").to_str().unwrap()])
        .args(["--from-time", "0", "--plots"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{stdout}");
    assert!(stdout.contains("DEM front of the blade") && stdout.contains("DEM back of the blade"));
    for read in ["plough_force.txt", "contacts."] {
        assert!(!stdout.contains(&format!("skipped: {read}")), "{stdout}");
    }
    force_over_time(&tmp.path().join("espm"), rows.len());
    dem_pressure_is_written(&tmp.path().join("espm/fields.h5"));
    let text = std::fs::read_to_string(tmp.path().join("espm/forces.json")).unwrap();
    let forces: serde_json::Value = serde_json::from_str(&text).unwrap();
    let dem = &forces["dem"];
    for key in ["fx", "fy"] {
        let sum = dem["front"][key].as_f64().unwrap() + dem["back"][key].as_f64().unwrap();
        let total = dem[key].as_f64().unwrap();
        assert!(
            (sum - total).abs() < 1e-6 * scale,
            "{key}: {sum} against {total}"
        );
    }
    for side in ["front", "back"] {
        for key in [
            "fn",
            "ft",
            "fx_stderr",
            "fy_stderr",
            "fn_stderr",
            "ft_stderr",
        ] {
            assert!(dem[side][key].is_f64(), "dem.{side}.{key}");
        }
    }
    assert!(!text.contains("contact lists give"), "{text}");
}

/// The built-in DEM's dumps carry the grains' pressure (5.7): `fields.h5` holds it as
/// `dem_pressure`, finite on its mask `dem` and NaN off it, and compressive at most nodes (a
/// contact's normal force includes its dashpot, so a grain leaving its neighbours can read
/// below 0).
fn dem_pressure_is_written(h5: &Path) {
    let set = espm::output::h5::read_h5(h5).unwrap();
    let p = &set.field("dem_pressure").unwrap().values;
    let dem = &set.mask("dem").unwrap().valid;
    let on: Vec<f64> = p
        .iter()
        .zip(dem)
        .filter(|(_, d)| **d)
        .map(|(v, _)| *v)
        .collect();
    assert!(on.len() > 10, "{} nodes with a DEM pressure", on.len());
    for (v, &d) in p.iter().zip(dem) {
        assert_eq!(v.is_finite(), d, "{v} on mask {d}");
    }
    let compressive = on.iter().filter(|&&v| v > 0.0).count();
    assert!(
        2 * compressive > on.len(),
        "{compressive} of {} nodes",
        on.len()
    );
}

/// `forces_timeseries.csv` of a built-in DEM run: per frame the DEM force (total, front,
/// back), the ESPM force of the one window, and the engine's history, which for the
/// built-in DEM is the force at each dump step, so equal to the frames' total to their 7
/// digits; and its two charts.
fn force_over_time(out: &Path, frames: usize) {
    let text = std::fs::read_to_string(out.join("forces_timeseries.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("source,t_start,t_end,fx,fy"));
    let rows: Vec<(String, Vec<f64>)> = lines
        .map(|l| {
            let (source, rest) = l.split_once(',').unwrap();
            (
                source.to_string(),
                rest.split(',').map(|v| v.parse().unwrap()).collect(),
            )
        })
        .collect();
    let of = |source: &str| -> Vec<&Vec<f64>> {
        rows.iter()
            .filter(|r| r.0 == source)
            .map(|r| &r.1)
            .collect()
    };
    for source in ["dem_total", "dem_front", "dem_back", "engine"] {
        assert_eq!(of(source).len(), frames, "{source}");
    }
    assert_eq!(of("espm").len(), 1);
    let (total, engine) = (of("dem_total"), of("engine"));
    let scale = total.iter().map(|r| r[2].hypot(r[3])).fold(0.0, f64::max);
    for (d, e) in total.iter().zip(&engine) {
        assert_eq!(d[1], e[1], "the same instants");
        for c in 2..4 {
            assert!((d[c] - e[c]).abs() < 1e-6 * scale, "{d:?} against {e:?}");
        }
    }
    for c in ["fx", "fy"] {
        let png = out.join(format!("plots/forces_timeseries_{c}.png"));
        assert!(
            std::fs::metadata(&png).unwrap().len() > 1000,
            "{}",
            png.display()
        );
    }
}

/// A blade of driven discs with one grain on its face and one under its back, each
/// slightly overlapping it: the step's own contacts, split by side, add up to the force on
/// the discs, and each side carries its own grain's push (along −n̂ on the face, +n̂ on
/// the back).
#[test]
fn the_contacts_of_a_blade_split_its_force_by_side() {
    let law = ContactLaw::new(1e6, 1e6, 0.3, 0.5);
    let alpha = 50f64.to_radians();
    let (t, n) = ([-alpha.cos(), alpha.sin()], [alpha.sin(), alpha.cos()]);
    let (rd, rg) = (0.1675, 0.3);
    let mut bodies: Vec<Body> = (0..12)
        .map(|k| {
            let s = k as f64 * rd;
            Body {
                driven: true,
                kind: 2,
                ..disc(100 + k, rd, [5.0 + s * t[0], 2.0 + s * t[1]], [0.0; 2])
            }
        })
        .collect();
    let at = |s: f64, side: f64| {
        let d = side * (rd + rg - 0.002);
        [5.0 + s * t[0] + d * n[0], 2.0 + s * t[1] + d * n[1]]
    };
    bodies.push(disc(1, rg, at(0.5, 1.0), [0.0; 2]));
    bodies.push(disc(2, rg, at(1.2, -1.0), [0.0; 2]));
    let sys = System::new(config(law, 1.0, 1e-5, vec![]), &bodies).unwrap();
    let ids: HashSet<u64> = (100..112).collect();
    let contacts = espm::dem::output::contacts(&sys);
    assert!(contacts.len() >= 2, "{contacts:?}");
    let s = side_forces(&contacts, &ids, Plane::Xy, n, None);
    let total = sys.driven_force();
    for c in 0..2 {
        let gap = s.front[c] + s.back[c] - total[c];
        assert!(
            gap.abs() < 1e-6 * total[0].hypot(total[1]),
            "{s:?} against {total:?}"
        );
    }
    let along_n = |f: [f64; 2]| f[0] * n[0] + f[1] * n[1];
    assert!(
        along_n(s.front) < 0.0,
        "the face is pushed back: {:?}",
        s.front
    );
    assert!(
        along_n(s.back) > 0.0,
        "the back is pushed forward: {:?}",
        s.back
    );
}

#[test]
fn a_settled_bed_presses_on_its_base_with_rho_g_h() {
    let text = r#"
dt = 2.0e-4
[grains]
kn = 1.0e5
kt = 1.0e5
[dem]
bed_length = 60.0
bed_height = 6.0
settle_time = 10.0  # a surface avalanche may still run at t = 8
"#;
    let scene = Scene::parse(text, "bed").unwrap();
    let (b, _) = bed::settle(&scene, |_| {}).unwrap();
    assert!(b.max_speed() < 0.05, "not settled: {}", b.max_speed());
    let surface = b.surface(scene.large_diameter());
    let rho = scene.grains.density * surface.fraction;
    // base force from the overlaps with the base (at rest the dashpot is idle)
    let base: f64 = b
        .grains
        .iter()
        .map(|g| scene.grains.kn * (g.radius - g.pos[1]).max(0.0))
        .sum();
    let p = base / scene.dem.bed_length;
    let litho = rho * scene.gravity * surface.height;
    assert!(
        (p / litho - 1.0).abs() < 0.05,
        "base pressure {p:.4}, ρgh = {litho:.4} (φ_b = {:.3}, h = {:.3})",
        surface.fraction,
        surface.height
    );
}

#[test]
fn simulate_refuses_unknown_engines() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_espm-post"))
        .args([
            "simulate",
            "nowhere.toml",
            "-o",
            "nowhere",
            "--engine",
            "yade",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("'yade' for '--engine") && err.contains("builtin, liggghts, lammps"),
        "{err}"
    );
}

#[test]
fn discs_touching_across_a_periodic_boundary_repel_and_wrap() {
    let law = ContactLaw::new(1e6, 1e6, 0.3, 0.5);
    let l = 10.0;
    let mut cfg = config(law, 0.0, 1e-5, vec![]);
    cfg.period = Some(l);
    // overlapping by 0.01 through x = 0 ≡ l; the right one also drifts across the boundary
    let bodies = [
        disc(1, 0.3, [0.295, 1.0], [0.0, 0.0]),
        disc(2, 0.3, [l - 0.295, 1.0], [0.5, 0.0]),
    ];
    let mut sys = System::new(cfg, &bodies).unwrap();
    assert!(sys.force(0)[0] > 0.0 && sys.force(1)[0] < 0.0);
    assert_eq!(sys.force(0)[0], -sys.force(1)[0]);
    sys.run(20_000).unwrap();
    // apart again, momentum conserved, both inside [0, l)
    let p: f64 = (0..2).map(|i| sys.mass(i) * sys.vel(i)[0]).sum();
    assert!((p - sys.mass(1) * 0.5).abs() < 1e-12);
    for i in 0..2 {
        let x = sys.pos(i)[0];
        assert!((0.0..l).contains(&x), "body {i} at {x}");
    }
    assert!(sys.vel(0)[0] > 0.0, "the left disc was pushed forward");
}

#[test]
fn a_free_disc_on_an_incline_accelerates_along_the_tilted_gravity() {
    let law = ContactLaw::new(1e6, 1e6, 0.3, 0.5);
    let theta = 22f64.to_radians();
    let mut cfg = config(law, 1.0, 1e-4, vec![]);
    cfg.gravity = [theta.sin(), -theta.cos()];
    let mut sys = System::new(cfg, &[disc(1, 0.3, [0.0, 50.0], [0.0, 0.0])]).unwrap();
    sys.run(10_000).unwrap();
    let v = sys.vel(0);
    assert!(
        (v[0] - theta.sin()).abs() < 1e-9 && (v[1] + theta.cos()).abs() < 1e-9,
        "{v:?}"
    );
}
