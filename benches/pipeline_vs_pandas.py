#!/usr/bin/env python3
"""The whole `espm-post DUMPDIR` against pandas' parse alone, side by side in one run.

The dump: 20 000 grains x 100 frames, one file per frame, as LAMMPS writes `dump custom`
(`id type x y z vx vy vz fx fy fz radius`, `%d`/`%g` values, `%-1.16e` box bounds, rows in
LAMMPS' spatially sorted storage order, ids in no order), about 160 MB of text, with a plough
(a row of type-2 discs along a face at alpha = 50 deg, moving at v_c) pushing a bed of
bidisperse grains through a smooth kinematic flow, and the `scene.toml` that describes it.
Made once in $ESPM_BENCH_DIR (default: `espm-pipeline-bench` in the system temp dir), kept.

Timed, interleaved, PASSES times each (default 3), medians quoted:
- `espm-post DIR --out TMP` (release build, RAYON_NUM_THREADS=2): wall, and CPU (user + sys)
  and peak RSS from GNU time (`apt-get install time`);
- pandas.read_csv(sep=' ', engine='c', skiprows=9, header=None) over the same files, parse
  only, in 1 process and in 2 processes (a warm pool, one file per task): wall and CPU; once
  with every column, and once like for like: `usecols` the columns espm-post converts on this
  scene (id, type, x, y, fx, fy, radius; see `dump::columns::Wanted`). The pool is built and
  warmed before the first timed pass.
Prints MB/s, grain-frames/s, the wall and CPU ratios and espm's peak memory.

Usage: python3 benches/pipeline_vs_pandas.py   (env: ESPM_BENCH_DIR, PASSES, ESPM_POST)
"""
import glob
import math
import multiprocessing
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import pandas as pd

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DIR = os.environ.get("ESPM_BENCH_DIR",
                     os.path.join(tempfile.gettempdir(), "espm-pipeline-bench"))
TARGET = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
PASSES = int(os.environ.get("PASSES", "3"))

GRAINS, FRAMES = 20_000, 100
DT, EVERY, SPEED = 1.0e-4, 1000, 1.0  # the plough moves 0.1 per frame
ALPHA = math.radians(50.0)
BED = (440, 50, 0.6, 0.55)  # columns, rows, spacing in x and y
TIP0 = (40.0, 50 * 0.55 - 10.0)  # tip 10 below the surface
BLADE = 20.0  # height of the face above the tip
SCENE = f"""# The generated benchmark run of benches/pipeline_vs_pandas.py (a kinematic flow, not DEM).
units = "lj"
gravity = 1.0
plane = "xy"
dt = {DT}

[grains]
density = 1.2764
diameters = [0.67, 0.47]
fractions = [0.5, 0.5]

[plough]
type = 2
angle_deg = 50.0
depth = 10.0
speed = {SPEED}
width = 1.0

[espm]
grid = 0.5
spar = 0.6
beta = 0.05
phi_deg = 25.0
"""


def plough_atoms():
    """Centres of the plough's discs (d = 0.335, 0.1675 apart) along the face, tip first."""
    n = int(BLADE / math.sin(ALPHA) / 0.1675) + 1
    s = 0.1675 * np.arange(n)
    return -math.cos(ALPHA) * s, math.sin(ALPHA) * s


def lab_velocity(x, y, tip):
    """A smooth flow ahead of the face: grains at the face move with its normal motion and
    slide up along it; the disturbance decays over 3 units ahead of the face and below it."""
    X, Y = x - tip[0], y - tip[1]
    n = np.array([math.sin(ALPHA), math.cos(ALPHA)])
    t = np.array([-math.cos(ALPHA), math.sin(ALPHA)])
    ahead = np.maximum((X + Y / math.tan(ALPHA)) * math.sin(ALPHA), 0.0)
    decay = np.exp(-ahead / 3.0) * np.exp(np.minimum(Y, 0.0) / 2.0)
    u = SPEED * decay[:, None] * (math.sin(ALPHA) * n + 0.4 * t)
    return u[:, 0], u[:, 1]


def initial_bed(rng):
    """A jittered lattice of bidisperse grains, the trench behind the face left empty: the
    first GRAINS sites (in x) that are ahead of the face or below the tip."""
    nx, ny, sx, sy = BED
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    x = (i + 0.5 * (j % 2)).ravel() * sx + rng.uniform(-0.03, 0.03, nx * ny)
    y = j.ravel() * sy + 0.3 + rng.uniform(-0.03, 0.03, nx * ny)
    X, Y = x - TIP0[0], y - TIP0[1]
    keep = ~((Y > -0.4) & (X < -Y / math.tan(ALPHA) + 0.4))
    x, y = x[keep][:GRAINS], y[keep][:GRAINS]
    radius = np.where(np.arange(GRAINS) % 2 == 0, 0.335, 0.235)
    return x, y, radius


def lammps_order(x, y):
    """The order LAMMPS writes atoms in: its storage order, which `atom_modify sort` (on by
    default, every 1000 steps) keeps sorted by spatial bins of half the neighbour cutoff
    (x fastest); ids end up in no order."""
    bins = np.floor(y / 0.5) * 1e6 + np.floor(x / 0.5)
    return np.argsort(bins, kind="stable")


def write_frame(path, step, cols):
    """One frame as LAMMPS `dump custom` writes it."""
    with open(path, "w") as f:
        f.write(f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{len(cols[0])}\n")
        f.write("ITEM: BOX BOUNDS ff fm pp\n")
        for lo, hi in ((-10.0, 260.0), (0.0, 40.0), (-0.5, 0.5)):
            f.write(f"{lo:-1.16e} {hi:-1.16e}\n")
        f.write("ITEM: ATOMS id type x y z vx vy vz fx fy fz radius\n")
        np.savetxt(f, np.column_stack(cols), fmt=["%d", "%d"] + ["%g"] * 10)


def generate():
    """Writes the dump directory and scene.toml unless a complete one is there."""
    stamp = os.path.join(DIR, ".complete")
    want = f"{GRAINS} {FRAMES} v4"
    if os.path.exists(stamp) and open(stamp).read() == want:
        return
    shutil.rmtree(DIR, ignore_errors=True)
    os.makedirs(DIR)
    print(f"generating {GRAINS} grains x {FRAMES} frames in {DIR}", file=sys.stderr)
    rng = np.random.default_rng(7)
    x, y, radius = initial_bed(rng)
    px, py = plough_atoms()
    ids = np.arange(1, GRAINS + len(px) + 1)
    kind = np.where(ids > GRAINS, 2, 1)
    rad = np.concatenate([radius, np.full(len(px), 0.1675)])
    dt = EVERY * DT
    for k in range(FRAMES):
        tip = (TIP0[0] + SPEED * k * dt, TIP0[1])
        ux, uy = lab_velocity(x, y, tip)
        fx = np.concatenate([rng.normal(0, 1e-3, GRAINS), np.full(len(px), -4.0)])
        fy = np.concatenate([rng.normal(-1e-2, 1e-3, GRAINS), np.full(len(px), -2.5)])
        zero = np.zeros(len(ids))
        jiggle = [rng.normal(0, 0.02, GRAINS) for _ in range(2)]  # rattling, in v only
        cols = [ids, kind, np.concatenate([x, tip[0] + px]), np.concatenate([y, tip[1] + py]),
                zero, np.concatenate([ux + jiggle[0], np.full(len(px), SPEED)]),
                np.concatenate([uy + jiggle[1], np.zeros(len(px))]), zero, fx, fy, zero, rad]
        order = lammps_order(cols[2], cols[3])
        write_frame(os.path.join(DIR, f"plough.{k * EVERY}.txt"), k * EVERY,
                    [c[order] for c in cols])
        x = x + ux * dt + rng.normal(0, 2e-3, GRAINS)
        y = np.maximum(y + uy * dt + rng.normal(0, 2e-3, GRAINS), 0.3)
    with open(os.path.join(DIR, "scene.toml"), "w") as f:
        f.write(SCENE)
    with open(stamp, "w") as f:
        f.write(want)


def espm_post():
    """The release binary (built here unless $ESPM_POST names one)."""
    if "ESPM_POST" in os.environ:
        return os.environ["ESPM_POST"]
    subprocess.run(["cargo", "build", "--release", "--bin", "espm-post"], cwd=ROOT, check=True)
    return os.path.join(TARGET, "release", "espm-post")


def run_espm(binary, out):
    """One `espm-post DIR --out OUT`: (wall s, CPU s, peak MB, its summary). CPU and peak RSS
    come from GNU time, which forks a small process: a child forked from this Python (pandas
    loaded) would count the parent's pages in its peak RSS."""
    env = dict(os.environ, RAYON_NUM_THREADS="2")
    with tempfile.NamedTemporaryFile("r", suffix=".time") as usage:
        cmd = ["/usr/bin/time", "-o", usage.name, "-f", "%U %S %M", binary, DIR, "--out", out]
        t = time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, env=env, text=True)
        wall = time.perf_counter() - t
        if p.returncode != 0:
            sys.exit(f"espm-post failed:\n{p.stdout}{p.stderr}")
        user, sys_s, peak_kb = usage.read().split()[-3:]
    return wall, float(user) + float(sys_s), float(peak_kb) / 1024, p.stdout


# The columns espm-post converts on the bench's scene (plane xy, the plough's forces):
# id type x y fx fy radius of `id type x y z vx vy vz fx fy fz radius`.
USECOLS = [0, 1, 2, 3, 8, 9, 11]


def parse(path, usecols=None):
    """pandas' parse of one file (every column, or `usecols`): (rows, CPU s of this process)."""
    c = time.process_time()
    rows = len(pd.read_csv(path, sep=" ", engine="c", skiprows=9, header=None,
                           usecols=usecols))
    return rows, time.process_time() - c


def parse_used(path):
    """`parse` of the columns espm-post converts."""
    return parse(path, USECOLS)


def run_pandas(files, pool, parser=parse):
    """One pandas pass, in this process or over `pool`: (wall s, CPU s, rows)."""
    t = time.perf_counter()
    res = list(map(parser, files)) if pool is None else pool.map(parser, files, chunksize=1)
    wall = time.perf_counter() - t
    return wall, sum(r[1] for r in res), sum(r[0] for r in res)


def main():
    generate()
    binary = espm_post()
    files = sorted(glob.glob(os.path.join(DIR, "plough.*.txt")))
    mb = sum(os.path.getsize(f) for f in files) / 1e6
    out = tempfile.mkdtemp(prefix="espm-bench-out-")
    baselines = [("pandas, 1 process", None, parse), ("pandas, 2 processes", "pool", parse),
                 ("pandas usecols, 1 process", None, parse_used),
                 ("pandas usecols, 2 processes", "pool", parse_used)]
    runs = {"espm-post (2 threads)": [], **{name: [] for name, _, _ in baselines}}
    peaks, summary, grain_frames = [], "", 0
    with multiprocessing.Pool(2) as pool:
        pool.map(parse_used, files[:2])  # warm: imports done, files cached
        for _ in range(PASSES):
            wall, cpu, peak, summary = run_espm(binary, out)
            runs["espm-post (2 threads)"].append((wall, cpu))
            peaks.append(peak)
            for name, p, parser in baselines:
                wall, cpu, grain_frames = run_pandas(files, pool if p else None, parser)
                runs[name].append((wall, cpu))
    shutil.rmtree(out, ignore_errors=True)
    print(summary.rstrip())
    print(f"\n{len(files)} files, {mb:.1f} MB, {grain_frames} rows; {PASSES} passes, medians")
    med = {k: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v))
           for k, v in runs.items()}
    for name, (wall, cpu) in med.items():
        print(f"{name:28s} wall {wall:7.3f} s {mb / wall:8.1f} MB/s "
              f"{grain_frames / wall:10.4g} grain-frames/s   CPU {cpu:7.3f} s "
              f"({mb / cpu:6.1f} MB per CPU s)")
    ew, ec = med["espm-post (2 threads)"]
    for name, _, _ in baselines:
        pw, pc = med[name]
        print(f"espm-post vs {name}: wall {pw / ew:.2f}x, CPU {pc / ec:.2f}x")
    print(f"espm-post peak RSS: median {statistics.median(peaks):.1f} MB, max {max(peaks):.1f} MB")


if __name__ == "__main__":
    sys.exit(main())
