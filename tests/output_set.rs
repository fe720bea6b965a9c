//! File safety of the outputs (`util::fs`): planted symlinks, special files, a full disk,
//! concurrent runs and `kill -9` never leave a mixed or corrupt set, and nothing outside the
//! output directory is written.
//!
//! The full-disk test mounts a small tmpfs (it needs root, as in CI; elsewhere it skips with
//! a message, and fails when `CI` is set). The process tests re-run this test binary as a
//! writer child: the ignored test `child_writer`, driven by environment variables.

mod util;

use espm::grid::Grid;
use espm::output::h5::{read_h5, write_h5};
use espm::output::{FieldSet, Quantity};
use espm::scene::Units;
use espm::util::fs::{OutputSet, verify_set, write_atomic};
use std::os::unix::ffi::OsStrExt;
use std::os::unix::fs::{FileTypeExt, symlink};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::Duration;

/// One test at a time: libhdf5 opens files without `O_CLOEXEC` and `flock`s them, so a child
/// spawned by one test while another has an HDF5 file open inherits that lock, and the other
/// test's next open of the file fails (EAGAIN).
static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// Names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// A field set of `nx × ny` nodes whose values carry `tag`.
fn fields(nx: usize, ny: usize, tag: f64) -> FieldSet {
    let grid = Grid {
        h: 0.5,
        i0: 0,
        j0: 0,
        nx,
        ny,
    };
    let n = nx * ny;
    let values = (0..n).map(|k| tag + k as f64).collect();
    FieldSet::new(grid, Units::Lj)
        .with_mask("valid", "every node", vec![true; n])
        .with_field("p", Quantity::Stress, values, "valid")
        .with_field("q", Quantity::Stress, vec![tag; n], "valid")
        .with_attr("tag", tag)
}

/// Writes a whole set tagged `tag` into `out`: three text files, a plot and `fields.h5`.
fn write_set(out: &Path, tag: &str) -> Result<(), Box<dyn std::error::Error>> {
    let set = OutputSet::begin(out)?;
    set.write(
        "forces.json",
        format!("{{\"tag\": \"{tag}\"}}\n").as_bytes(),
    )?;
    set.write(
        "velocity.csv",
        format!("X,Y,vx,vy\n{tag}\n").repeat(50).as_bytes(),
    )?;
    write_h5(&fields(8, 6, tag.len() as f64), &set.path("fields.h5")?)?;
    set.write("plots/F.svg", format!("<svg>{tag}</svg>").as_bytes())?;
    set.commit()?;
    Ok(())
}

/// Checks that `out` holds one whole set by its manifest, all written by one writer; returns
/// that writer's tag.
fn whole_set_tag(out: &Path) -> String {
    let m = verify_set(out).unwrap_or_else(|e| panic!("{}: not a whole set: {e}", out.display()));
    let names: Vec<&str> = m.files.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(
        names,
        ["fields.h5", "forces.json", "plots/F.svg", "velocity.csv"]
    );
    let json = std::fs::read_to_string(out.join("forces.json")).unwrap();
    let tag = json.split('"').nth(3).unwrap().to_string();
    let csv = std::fs::read_to_string(out.join("velocity.csv")).unwrap();
    assert!(
        csv.lines().nth(1) == Some(tag.as_str()),
        "velocity.csv of another run"
    );
    let svg = std::fs::read_to_string(out.join("plots/F.svg")).unwrap();
    assert_eq!(svg, format!("<svg>{tag}</svg>"), "the plot of another run");
    let h5 = read_h5(&out.join("fields.h5")).unwrap();
    assert_eq!(
        h5.fields[1].values[0],
        tag.len() as f64,
        "fields.h5 of another run"
    );
    tag
}

/// No staging directory or temporary file is left beside or in `out`.
fn assert_clean(parent: &Path, out: &Path) {
    let name = out.file_name().unwrap().to_string_lossy().into_owned();
    for n in names(parent) {
        assert!(
            n == name || n == format!(".{name}.espm-lock") || !n.contains(&name),
            "left beside OUT: {n}"
        );
    }
    if out.exists() {
        for n in names(out) {
            assert!(!n.contains(".espm-tmp-"), "left in OUT: {n}");
        }
    }
}

#[test]
fn planted_symlinks_are_not_written_through() {
    let _serial = serial();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("OUT");
    let victim = tmp.path().join("victim.txt");
    let victim_dir = tmp.path().join("victim_dir");
    std::fs::write(&victim, b"keep").unwrap();
    std::fs::create_dir(&victim_dir).unwrap();
    write_set(&out, "old").unwrap();
    // At the final name, at an earlier version's fixed temporary names, and at every staging
    // name this process may try next.
    std::fs::remove_file(out.join("forces.json")).unwrap();
    symlink(&victim, out.join("forces.json")).unwrap();
    symlink(&victim, out.join(".velocity.csv.partial")).unwrap();
    symlink(&victim, out.join(".forces.json.partial")).unwrap();
    for k in 0..64 {
        let stage = format!(".OUT.espm-stage-{}-{k}", std::process::id());
        symlink(&victim_dir, tmp.path().join(stage)).unwrap();
    }
    write_set(&out, "new").unwrap();
    assert_eq!(whole_set_tag(&out), "new");
    assert_eq!(std::fs::read(&victim).unwrap(), b"keep");
    assert!(names(&victim_dir).is_empty());
    assert!(!names(&out).iter().any(|n| n.contains("partial")));
    // A bare write_atomic at a planted link refuses, naming the link.
    let e = write_atomic(&tmp.path().join("link"), b"x");
    assert!(e.is_ok());
    std::fs::remove_file(tmp.path().join("link")).unwrap();
    symlink(&victim, tmp.path().join("link")).unwrap();
    let e = write_atomic(&tmp.path().join("link"), b"x").unwrap_err();
    assert!(e.to_string().contains("link: is a symbolic link"), "{e}");
    assert_eq!(std::fs::read(&victim).unwrap(), b"keep");
}

/// A special file for the refusal tests: a null device node (root), else a FIFO.
fn special_file(path: &Path) -> &'static str {
    let c = std::ffi::CString::new(path.as_os_str().as_bytes()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    let dev = unsafe { libc::mknod(c.as_ptr(), libc::S_IFCHR | 0o666, libc::makedev(1, 3)) };
    if dev == 0 {
        return "a character device";
    }
    // SAFETY: as above.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o666) }, 0);
    "a FIFO"
}

fn is_special(path: &Path) -> bool {
    let t = std::fs::symlink_metadata(path).unwrap().file_type();
    t.is_char_device() || t.is_fifo()
}

#[test]
fn special_files_and_directories_at_a_target_are_refused() {
    let _serial = serial();
    let tmp = tempfile::tempdir().unwrap();
    let node = tmp.path().join("node");
    let kind = special_file(&node);
    let e = write_atomic(&node, b"x").unwrap_err();
    assert!(e.to_string().contains(kind), "{e}");
    assert!(is_special(&node));
    let d = tmp.path().join("d");
    std::fs::create_dir(&d).unwrap();
    let e = write_h5(&fields(2, 2, 1.0), &d).unwrap_err();
    assert!(e.to_string().contains("is a directory"), "{e}");
    // OUT itself must be a directory.
    let e = OutputSet::begin(&node).unwrap_err();
    assert!(e.to_string().contains("not a directory"), "{e}");
    // A special file of the user's in OUT is refused at commit; the old set stays.
    let out = tmp.path().join("OUT");
    write_set(&out, "old").unwrap();
    special_file(&out.join("pipe"));
    assert!(write_set(&out, "new").is_err());
    assert_eq!(whole_set_tag(&out), "old");
    assert_clean(tmp.path(), &out);
}

const SCENE: &str = "[plough]\ndepth = 2.0\n\
    [dem]\nbed_length = 20.0\nbed_height = 4.0\ntravel = 4.0\nsettle_time = 4.0\n";

#[test]
fn pour_data_refuses_a_device_node() {
    let _serial = serial();
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("scene.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let node = tmp.path().join("node");
    let kind = special_file(&node);
    let o = util::espm_post(&[
        "simulate",
        scene.to_str().unwrap(),
        "-o",
        tmp.path().join("d").to_str().unwrap(),
        "--pour-data",
        node.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", util::text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("node: is ") && err.contains(kind), "{err}");
    assert!(is_special(&node));
    assert_eq!(names(tmp.path()), ["node", "scene.toml"]);
}

#[test]
fn deck_refuses_a_symlink_planted_at_its_input_file() {
    let _serial = serial();
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("scene.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let (clean, dir) = (tmp.path().join("clean"), tmp.path().join("deck"));
    let deck =
        |d: &Path| util::espm_post(&["deck", scene.to_str().unwrap(), "-o", d.to_str().unwrap()]);
    let o = deck(&clean);
    assert!(o.status.success(), "{}", util::text(&o));
    assert!(clean.join("in.plough").is_file());
    let victim = tmp.path().join("victim.txt");
    std::fs::write(&victim, b"keep").unwrap();
    std::fs::create_dir(&dir).unwrap();
    symlink(&victim, dir.join("in.plough")).unwrap();
    let o = deck(&dir);
    assert_eq!(o.status.code(), Some(1), "{}", util::text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("in.plough: is a symbolic link"), "{err}");
    assert_eq!(std::fs::read(&victim).unwrap(), b"keep");
}

#[test]
fn a_bed_cache_that_climbs_out_is_refused() {
    let _serial = serial();
    let tmp = tempfile::tempdir().unwrap();
    let work = tmp.path().join("a/b");
    std::fs::create_dir_all(&work).unwrap();
    std::fs::write(
        work.join("scene.toml"),
        format!("{SCENE}bed_cache = \"../../X\"\n"),
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_espm-post"))
        .args(["simulate", "scene.toml", "-o", "d"])
        .current_dir(&work)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", util::text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("dem.bed_cache") && err.contains("climbs out"),
        "{err}"
    );
    assert_eq!(names(tmp.path()), ["a"]);
    assert_eq!(names(&work), ["scene.toml"]);
}

/// A tmpfs of `kib` KiB mounted at a fresh directory, unmounted on drop.
struct SmallDisk {
    _dir: tempfile::TempDir,
    mount: PathBuf,
}

impl SmallDisk {
    fn mount(kib: usize) -> Option<SmallDisk> {
        let dir = tempfile::tempdir().unwrap();
        let mount = dir.path().join("disk");
        std::fs::create_dir(&mount).unwrap();
        let o = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={kib}k"), "tmpfs"])
            .arg(&mount)
            .output();
        match o {
            Ok(o) if o.status.success() => Some(SmallDisk { _dir: dir, mount }),
            other => {
                let why = format!("cannot mount a tmpfs (needs root): {other:?}");
                assert!(std::env::var_os("CI").is_none(), "{why}");
                eprintln!("SKIPPED a full disk test: {why}");
                None
            }
        }
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.mount).status();
    }
}

#[test]
fn a_full_disk_leaves_the_previous_set_and_no_temporary() {
    let _serial = serial();
    let Some(disk) = SmallDisk::mount(256) else {
        return;
    };
    let (parent, out) = (&disk.mount, disk.mount.join("OUT"));
    write_set(&out, "old").unwrap();
    // A text file larger than the disk.
    let set = OutputSet::begin(&out).unwrap();
    let e = set
        .write("velocity.csv", &vec![b'x'; 512 << 10])
        .unwrap_err();
    assert!(e.to_string().contains("velocity.csv"), "{e}");
    assert!(e.to_string().contains("No space left"), "{e}");
    drop(set);
    assert_eq!(whole_set_tag(&out), "old");
    assert_clean(parent, &out);
    // fields.h5 larger than the disk: libhdf5's write errors are reported, not renamed over.
    let big = fields(200, 200, 9.0);
    let set = OutputSet::begin(&out).unwrap();
    let e = write_h5(&big, &set.path("fields.h5").unwrap()).unwrap_err();
    assert!(e.to_string().contains("HDF5"), "{e}");
    drop(set);
    let e = write_h5(&big, &out.join("fields.h5")).unwrap_err();
    assert!(e.to_string().contains("fields.h5"), "{e}");
    assert_eq!(whole_set_tag(&out), "old");
    assert_clean(parent, &out);
    // The disk nearly full: the set's files fit, its manifest or swap may not; either way
    // OUT holds one whole set, the new one exactly when the run succeeded.
    let filler = parent.join("filler");
    let (mut fits, mut fails) = (0, 0);
    for kib in (0..256usize).rev().step_by(8) {
        let _ = std::fs::remove_file(&filler);
        if std::fs::write(&filler, vec![0u8; kib << 10]).is_err() {
            continue;
        }
        let before = whole_set_tag(&out);
        let next = if before == "old" { "new" } else { "old" };
        let ok = write_set(&out, next).is_ok();
        assert_eq!(whole_set_tag(&out), if ok { next } else { &before });
        assert_clean(parent, &out);
        if ok { fits += 1 } else { fails += 1 }
    }
    eprintln!("full disk: {fits} fill levels let the set through, {fails} did not");
    assert!(fails > 0, "no fill level stopped a set");
    // fields.h5 alone over a good one, the disk filled in 4 KiB steps: libhdf5 defers small
    // writes to its flush and close, so the disk fills inside the library at some levels.
    std::fs::remove_file(&filler).unwrap();
    let (good, next) = (fields(30, 30, 1.0), fields(30, 30, 2.0));
    let path = parent.join("fields.h5");
    write_h5(&good, &path).unwrap();
    let (mut fits, mut fails) = (0, 0);
    for kib in (0..256usize).step_by(4) {
        let _ = std::fs::remove_file(&filler);
        if std::fs::write(&filler, vec![0u8; kib << 10]).is_err() {
            break;
        }
        let before = read_h5(&path).unwrap();
        let wrote = if before == good { &next } else { &good };
        match write_h5(wrote, &path) {
            Ok(()) => fits += 1,
            Err(e) => {
                assert!(e.to_string().contains("fields.h5"), "{e}");
                fails += 1;
            }
        }
        let after = read_h5(&path).unwrap();
        assert!(
            after == before || after == *wrote,
            "fields.h5 is neither set"
        );
        assert!(!names(parent).iter().any(|n| n.contains(".espm-tmp-")));
    }
    eprintln!("full disk, fields.h5 alone: {fits} levels wrote it, {fails} failed cleanly");
    assert!(fits > 0 && fails > 0);
    assert!(fits > 0, "no fill level let a set through");
}

/// Writes the set a child is told to write (see [`spawn_writer`]); not a test of its own.
#[test]
#[ignore = "the writer child of the process tests"]
fn child_writer() {
    let out = std::env::var_os("ESPM_SET_OUT").expect("ESPM_SET_OUT");
    let tag = std::env::var("ESPM_SET_TAG").unwrap();
    let pause = std::env::var("ESPM_SET_PAUSE_MS").map_or(0, |v| v.parse().unwrap());
    let set = OutputSet::begin(Path::new(&out)).unwrap();
    for k in 0..4 {
        set.write(format!("part{k}.txt"), tag.as_bytes()).unwrap();
        std::thread::sleep(Duration::from_millis(pause));
    }
    for k in 0..4 {
        std::fs::remove_file(set.path(format!("part{k}.txt")).unwrap()).unwrap();
    }
    drop(set);
    write_set(Path::new(&out), &tag).unwrap();
}

/// Starts a child that writes a set tagged `tag` into `out`, pausing `pause_ms` between
/// its first files.
fn spawn_writer(out: &Path, tag: &str, pause_ms: u64) -> std::process::Child {
    Command::new(std::env::current_exe().unwrap())
        .args([
            "--ignored",
            "--exact",
            "child_writer",
            "--test-threads=1",
            "-q",
        ])
        .env("ESPM_SET_OUT", out)
        .env("ESPM_SET_TAG", tag)
        .env("ESPM_SET_PAUSE_MS", pause_ms.to_string())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn concurrent_writers_leave_one_whole_set() {
    let _serial = serial();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("OUT");
    // Threads: 60 trials of two writers at once.
    let mut wins = [0usize; 2];
    for trial in 0..60 {
        let tags = [format!("a{trial}"), format!("bb{trial}")];
        std::thread::scope(|s| {
            for t in &tags {
                let out = &out;
                s.spawn(move || write_set(out, t).unwrap());
            }
        });
        let tag = whole_set_tag(&out);
        wins[usize::from(tag == tags[1])] += 1;
        assert!(tags.contains(&tag));
    }
    assert_clean(tmp.path(), &out);
    eprintln!("threads: 60 trials, last writer a/b: {wins:?}");
    // Processes: 50 trials of two writers at once.
    let mut wins = [0usize; 2];
    for trial in 0..50 {
        let tags = [format!("pa{trial}"), format!("pbb{trial}")];
        let children: Vec<_> = tags.iter().map(|t| spawn_writer(&out, t, 0)).collect();
        for c in children {
            let o = c.wait_with_output().unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        }
        let tag = whole_set_tag(&out);
        wins[usize::from(tag == tags[1])] += 1;
        assert!(tags.contains(&tag));
    }
    assert_clean(tmp.path(), &out);
    eprintln!("processes: 50 trials, last writer a/b: {wins:?}");
}

#[test]
fn kill_9_mid_write_leaves_the_old_or_the_new_set() {
    let _serial = serial();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("OUT");
    // How long an undisturbed writer lives, to spread the kills over its life.
    let start = std::time::Instant::now();
    assert!(spawn_writer(&out, "old0", 10).wait().unwrap().success());
    let life = start.elapsed();
    eprintln!("kill -9: an undisturbed writer lives {life:?}");
    let mut outcome = [0usize; 2];
    let trials = 24;
    for trial in 0..trials {
        let old = whole_set_tag(&out);
        let new = format!("new{trial}");
        let mut child = spawn_writer(&out, &new, 10);
        // From start-up through the staged files and the commit to after the exit.
        std::thread::sleep(life.mul_f64(1.5 * trial as f64 / trials as f64));
        child.kill().unwrap();
        child.wait().unwrap();
        let tag = whole_set_tag(&out);
        assert!(tag == old || tag == new, "{tag}: neither {old} nor {new}");
        outcome[usize::from(tag == new)] += 1;
        // A later run succeeds and cleans the dead run's stage.
        write_set(&out, &format!("after{trial}")).unwrap();
        assert_eq!(whole_set_tag(&out), format!("after{trial}"));
        assert_clean(tmp.path(), &out);
    }
    eprintln!("kill -9: {trials} trials, old/new set after the kill: {outcome:?}");
    assert!(outcome[0] > 0, "no kill landed before the commit");
}
