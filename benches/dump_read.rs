//! Dump reading throughput: a generated directory of 20 000 grains × 100 frames, one file per
//! frame, LAMMPS formatting (values at `%g` precision, `%-1.16e` box bounds; about 200 MB),
//! scanned and read in full with rayon on 2 threads (and on 1, for the per-core rate).
//!
//! The directory is made once at `$ESPM_BENCH_DIR` (default `/tmp/espm-bench-dump`) and kept;
//! `benches/dump_vs_pandas.py` times pandas' C parser over the same files in the same run.
//! `ESPM_BENCH_GRAINS` and `ESPM_BENCH_FRAMES` shrink it for a quick look.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use espm::dump::write::c_general;
use espm::dump::{
    Boundary, DumpSeries, Frame, ReadOptions, SimBox, Style, parse_frame, write_frame,
};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Duration;

fn env_or(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// A reproducible uniform number in [0, 1) (splitmix64).
fn uniform(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// `v` rounded as `%g` prints it, so the written text is what LAMMPS would write.
fn g6(v: f64) -> f64 {
    c_general(v, 6).parse().expect("%g text parses")
}

/// Frame `k` of the generated run: grains in a 60 × 40 bed, unsorted ids, 2D.
fn frame(k: usize, grains: usize) -> Frame {
    let mut s = 0x5eed_u64 + k as u64;
    let mut col = |f: &mut dyn FnMut(&mut u64) -> f64| (0..grains).map(|_| f(&mut s)).collect();
    let x: Vec<f64> = col(&mut |s| g6(60.0 * uniform(s)));
    let y: Vec<f64> = col(&mut |s| g6(40.0 * uniform(s)));
    let vx: Vec<f64> = col(&mut |s| g6(uniform(s) - 0.5));
    let vy: Vec<f64> = col(&mut |s| g6(0.3 * (uniform(s) - 0.5)));
    let fx: Vec<f64> = col(&mut |s| g6(1e-3 * (uniform(s) - 0.5)));
    let fy: Vec<f64> = col(&mut |s| g6(-1e-2 * uniform(s)));
    let zeros = vec![0.0; grains];
    let mut id: Vec<u64> = (1..=grains as u64).collect();
    id.rotate_left(k * 7919 % grains.max(1));
    Frame {
        timestep: (k * 500) as u64,
        sim_box: SimBox {
            lo: [-0.5, 0.0, -0.5],
            hi: [60.0, 40.0, 0.5],
            tilt: None,
            boundary: [
                (Boundary::Fixed, Boundary::Fixed),
                (Boundary::Fixed, Boundary::ShrinkMin),
                (Boundary::Periodic, Boundary::Periodic),
            ],
        },
        columns: vec![],
        kind: id.iter().map(|&i| 1 + (i % 2) as i64).collect(),
        radius: Some(id.iter().map(|&i| [0.335, 0.235][i as usize % 2]).collect()),
        id,
        pos: [x, y, zeros.clone()],
        vel: Some([vx, vy, zeros.clone()]),
        force: Some([fx, fy, zeros]),
        extra: vec![],
    }
}

/// Makes the benchmark directory unless it is complete.
fn generate(dir: &Path, grains: usize, frames: usize) -> std::io::Result<()> {
    let stamp = dir.join(".complete");
    let want = format!("{grains} {frames}");
    if std::fs::read_to_string(&stamp).is_ok_and(|s| s == want) {
        return Ok(());
    }
    if dir.exists() {
        std::fs::remove_dir_all(dir)?;
    }
    std::fs::create_dir_all(dir)?;
    eprintln!(
        "generating {grains} grains × {frames} frames in {}",
        dir.display()
    );
    (0..frames).into_par_iter().try_for_each(|k| {
        let f = frame(k, grains);
        let path = dir.join(format!("plough.{}.txt", f.timestep));
        let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
        write_frame(&mut out, &f, Style::Lammps).map_err(std::io::Error::other)
    })?;
    std::fs::write(stamp, want)
}

/// Opens the series and reads every frame, frames in parallel; returns the atoms read.
fn read_all(dir: &Path) -> usize {
    let series = DumpSeries::open(dir, None, ReadOptions::default()).expect("bench dump opens");
    (0..series.len())
        .into_par_iter()
        .map_init(Frame::default, |f, i| {
            series.read(i, f).expect("bench frame reads");
            f.len()
        })
        .sum()
}

fn bench(c: &mut Criterion) {
    let grains = env_or("ESPM_BENCH_GRAINS", 20_000);
    let frames = env_or("ESPM_BENCH_FRAMES", 100);
    let dir = PathBuf::from(
        std::env::var("ESPM_BENCH_DIR").unwrap_or_else(|_| "/tmp/espm-bench-dump".into()),
    );
    generate(&dir, grains, frames).expect("bench dump written");
    let series = DumpSeries::open(&dir, None, ReadOptions::default()).expect("bench dump opens");
    let bytes = series.bytes();
    eprintln!(
        "{} frames, {bytes} bytes, {} grain-frames",
        series.len(),
        grains * frames
    );
    let mut group = c.benchmark_group("dump_read");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(2))
        .measurement_time(Duration::from_secs(10))
        .throughput(Throughput::Bytes(bytes));
    for threads in [2, 1] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool");
        group.bench_function(format!("read_all_{threads}_threads"), |b| {
            b.iter(|| pool.install(|| assert_eq!(read_all(&dir), grains * frames)))
        });
    }
    group.bench_function("scan_only_1_thread", |b| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .expect("a pool");
        b.iter(|| {
            pool.install(|| DumpSeries::open(&dir, None, ReadOptions::default()).map(|s| s.len()))
        })
    });
    group.finish();
    bench_parse_frame(c, &dir);
}

/// The parsing core alone: one frame's text, already in memory, parsed on one thread.
fn bench_parse_frame(c: &mut Criterion, dir: &Path) {
    let file = std::fs::read_dir(dir)
        .expect("bench dir lists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x == "txt"))
        .expect("a bench frame");
    let text = std::fs::read(&file).expect("bench frame reads");
    let mut group = c.benchmark_group("parse_frame");
    group
        .sample_size(30)
        .throughput(Throughput::Bytes(text.len() as u64));
    let mut frame = Frame::default();
    group.bench_function("one_frame_in_memory", |b| {
        b.iter(|| parse_frame(&text, 1, &mut frame).expect("bench frame parses"))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
