//! The command line's conventions, on the built binary and the committed LIGGGHTS fixture
//! (`fixtures/liggghts/plough_small`): `-o` everywhere, `--region` with negative numbers in
//! both spellings, value enums and lists, completions and man pages, a run's outputs never
//! stale, `deck`'s refusals, `field --density`, warnings that name their fix.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/liggghts/plough_small")
}

fn espm_post<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_espm-post"))
        .args(args)
        .output()
        .unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn ok(o: Output) -> String {
    assert!(o.status.success(), "{}", text(&o));
    text(&o)
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Every file below `dir`, relative, sorted.
fn files(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().display().to_string());
            }
        }
    }
    out.sort();
    out
}

#[test]
fn dash_o_and_the_region_take_negative_numbers_in_either_spelling() {
    let tmp = tempfile::tempdir().unwrap();
    let d = fixture();
    let mut fx = Vec::new();
    for (i, region) in [
        vec!["--region", "-5", "5", "-2", "6"],
        vec!["--region=-5,5,-2,6"],
        vec!["--region", "-5,5,-2,6"],
    ]
    .iter()
    .enumerate()
    {
        let out = tmp.path().join(format!("o{i}"));
        let mut args = vec![d.to_str().unwrap(), "-o", out.to_str().unwrap()];
        args.extend(region);
        let printed = ok(espm_post(&args));
        // The samples outside the region are dropped with a warning that names the fix.
        assert!(printed.contains("widen --region"), "{printed}");
        fx.push(
            json(&out.join("forces.json"))["espm"]["fx"]
                .as_f64()
                .unwrap(),
        );
    }
    assert!(fx.iter().all(|f| *f == fx[0]), "{fx:?}");
    let o = espm_post(&[
        d.to_str().unwrap(),
        "-o",
        "/nonexistent",
        "--region",
        "1",
        "2",
        "3",
    ]);
    assert!(!o.status.success());
    assert!(
        text(&o).contains("--region: expected 4 numbers"),
        "{}",
        text(&o)
    );
    // OUT may not be the dump directory: the run replaces OUT whole.
    let o = espm_post(&[d.to_str().unwrap(), "-o", d.to_str().unwrap()]);
    assert!(!o.status.success() && text(&o).contains("is the input directory"));
}

#[test]
fn a_rerun_without_plots_leaves_no_stale_plot_and_the_input_directory_is_announced() {
    let tmp = tempfile::tempdir().unwrap();
    let dumps = tmp.path().join("dumps");
    std::fs::create_dir(&dumps).unwrap();
    for f in std::fs::read_dir(fixture()).unwrap() {
        let p = f.unwrap().path();
        std::fs::copy(&p, dumps.join(p.file_name().unwrap())).unwrap();
    }
    let d = dumps.to_str().unwrap();
    let first = ok(espm_post(&[d, "--plots", "--sensitivity"]));
    assert!(
        first.contains("outputs are inside the dump directory"),
        "{first}"
    );
    let out = dumps.join("espm");
    let before = files(&out);
    assert!(before.iter().any(|f| f.starts_with("plots/")), "{before:?}");
    assert!(before.iter().any(|f| f.contains("tornado")), "{before:?}");
    std::fs::write(out.join("my_notes.txt"), "mine").unwrap();
    ok(espm_post(&[d]));
    let after = files(&out);
    assert!(
        !after
            .iter()
            .any(|f| f.starts_with("plots/") || f.contains("tornado")),
        "{after:?}"
    );
    assert!(after.contains(&"my_notes.txt".to_string()), "{after:?}");
    assert!(json(&out.join("forces.json"))["espm"]["fx"].is_number());
    // Outside the input directory: no note.
    let elsewhere = tmp.path().join("out");
    let printed = ok(espm_post(&[d, "-o", elsewhere.to_str().unwrap()]));
    assert!(!printed.contains("inside the dump directory"), "{printed}");
}

#[test]
fn the_drafted_scene_gives_back_the_fixtures_and_a_missing_scene_points_to_it() {
    let tmp = tempfile::tempdir().unwrap();
    let d = fixture();
    let scene = tmp.path().join("scene.toml");
    ok(espm_post(&[
        "scene".as_ref(),
        "--from".as_ref(),
        d.as_os_str(),
        d.join("log.liggghts").as_os_str(),
        "-o".as_ref(),
        scene.as_os_str(),
    ]));
    let got = espm::scene::Scene::load(&scene).unwrap();
    let want = espm::scene::Scene::load(&d.join("scene.toml")).unwrap();
    assert_eq!(got.plough.atom_type, want.plough.atom_type);
    assert!((got.plough.angle_deg - want.plough.angle_deg).abs() < 0.01);
    assert!((got.plough.depth - want.plough.depth).abs() < 0.02);
    assert_eq!(got.grains.diameters, want.grains.diameters);
    assert_eq!((got.dt, got.plane), (want.dt, want.plane));
    let drafted = std::fs::read_to_string(&scene).unwrap();
    for line in drafted.lines().filter(|l| l.contains(" = ")) {
        assert!(line.contains("  # "), "an uncommented value: {line}");
    }
    // An existing file is kept.
    let o = espm_post(&[
        "scene".as_ref(),
        "--from".as_ref(),
        d.as_os_str(),
        "-o".as_ref(),
        scene.as_os_str(),
    ]);
    assert!(
        !o.status.success() && text(&o).contains("--force"),
        "{}",
        text(&o)
    );
    // The drafted scene runs the pipeline.
    let out = tmp.path().join("out");
    ok(espm_post(&[
        d.as_os_str(),
        "--scene".as_ref(),
        scene.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]));
    // No scene: the error says how to make one, and gives its reason once.
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let o = espm_post(&[&empty]);
    let e = text(&o);
    assert!(
        !o.status.success() && e.contains("espm-post scene --from"),
        "{e}"
    );
    assert!(!e.contains("os error"), "{e}");
}

#[test]
fn deck_refuses_an_edited_deck_and_a_directory_of_dumps_without_force() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("deck");
    let deck = |extra: &[&str]| {
        let mut a = vec!["deck", "demo", "-o", dir.to_str().unwrap()];
        a.extend(extra);
        espm_post(&a)
    };
    ok(deck(&[]));
    ok(deck(&[])); // unchanged: rewritten
    let input = dir.join("in.plough");
    std::fs::write(
        &input,
        std::fs::read_to_string(&input).unwrap() + "# mine\n",
    )
    .unwrap();
    let o = deck(&[]);
    assert!(!o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("in.plough") && text(&o).contains("--force"),
        "{}",
        text(&o)
    );
    assert!(
        std::fs::read_to_string(&input)
            .unwrap()
            .ends_with("# mine\n")
    );
    ok(deck(&["--force"]));
    assert!(!std::fs::read_to_string(&input).unwrap().contains("# mine"));
    let dump = "plough.155000.txt";
    std::fs::copy(fixture().join(dump), dir.join(dump)).unwrap();
    let o = deck(&[]);
    assert!(
        !o.status.success() && text(&o).contains("dump frames"),
        "{}",
        text(&o)
    );
}

#[test]
fn field_takes_the_density_and_the_force_scales_with_it() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    ok(espm_post(&[
        fixture().as_os_str(),
        "-o".as_ref(),
        run.as_os_str(),
    ]));
    let mut fx = Vec::new();
    for rho in ["1", "2"] {
        let out = tmp.path().join(format!("rho{rho}"));
        ok(espm_post(&[
            "field".as_ref(),
            run.join("velocity.csv").as_os_str(),
            "--scene".as_ref(),
            fixture().join("scene.toml").as_os_str(),
            "--density".as_ref(),
            rho.as_ref(),
            "-o".as_ref(),
            out.as_os_str(),
        ]));
        fx.push(
            json(&out.join("forces.json"))["espm"]["fx"]
                .as_f64()
                .unwrap(),
        );
    }
    assert!((fx[1] - 2.0 * fx[0]).abs() <= 1e-9 * fx[1].abs(), "{fx:?}");
    // By default beside the CSV, in field/: the run's set (and the CSV in it) stays whole.
    let csv = run.join("velocity.csv");
    ok(espm_post(&[
        "field".as_ref(),
        csv.as_os_str(),
        "--scene".as_ref(),
        fixture().join("scene.toml").as_os_str(),
        "--density".as_ref(),
        "1".as_ref(),
    ]));
    assert!(csv.exists() && run.join("field/forces.json").exists());
    espm::util::fs::verify_set(&run).unwrap();
    let o = espm_post(&[
        "field".as_ref(),
        csv.as_os_str(),
        "--scene".as_ref(),
        fixture().join("scene.toml").as_os_str(),
        "-o".as_ref(),
        run.as_os_str(),
    ]);
    assert!(
        !o.status.success() && text(&o).contains("is the input directory"),
        "{}",
        text(&o)
    );
    assert!(csv.exists());
}

#[test]
fn engines_and_lists_are_checked_by_clap_and_help_shows_units_and_defaults() {
    let o = espm_post(&[
        "simulate",
        "demo",
        "-o",
        "/nonexistent",
        "--engine",
        "gromacs",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("builtin, liggghts, lammps"),
        "{}",
        text(&o)
    );
    let o = espm_post(&["sweep", "demo", "--speeds", "1,x", "-o", "/nonexistent"]);
    assert!(text(&o).contains("'x' for '--speeds"), "{}", text(&o));
    let o = espm_post(&["sweep", "demo", "--speeds", "1,-2", "-o", "/nonexistent"]);
    assert!(text(&o).contains("must be > 0"), "{}", text(&o));
    let help = ok(espm_post(&["--help"]));
    for want in [
        "-o, --out <DIR>",
        "[default: DUMPDIR/espm]",
        "degrees",
        "time units",
    ] {
        assert!(help.contains(want), "{want}: {help}");
    }
    let help = ok(espm_post(&["tradeoff", "--help"]));
    assert!(help.contains("[default: 1.5,1.25,1]"), "{help}");
}

#[test]
fn completions_and_man_pages_come_from_the_command_line() {
    let bash = ok(espm_post(&["completions", "bash"]));
    assert!(
        bash.contains("espm-post") && bash.contains("--region"),
        "{bash}"
    );
    let page = ok(espm_post(&["man"]));
    assert!(page.starts_with(".ie") || page.contains(".TH"), "{page}");
    let tmp = tempfile::tempdir().unwrap();
    ok(espm_post(&["man", "-o", tmp.path().to_str().unwrap()]));
    let pages = files(tmp.path());
    for want in ["espm-post.1", "espm-post-scene.1", "espm-post-deck.1"] {
        assert!(pages.contains(&want.to_string()), "{pages:?}");
    }
}

/// Output into a pipe whose reader is gone (`espm-post … | head`) ends the process by SIGPIPE,
/// quietly, as Unix tools do: no panic message.
#[test]
fn a_closed_pipe_ends_the_run_without_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = Command::new(env!("CARGO_BIN_EXE_espm-post"))
        .args(["scene", "paper"])
        .stdout(writer)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(
        out.status.signal(),
        Some(libc::SIGPIPE),
        "{:?}: {stderr}",
        out.status
    );
}
