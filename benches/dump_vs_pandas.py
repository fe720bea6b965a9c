#!/usr/bin/env python3
"""Dump reading, espm against pandas, in one run on the same files.

1. `cargo bench --bench dump_read` generates (once) a dump directory of 20 000 grains x
   100 frames, one file per frame, LAMMPS formatting (~200 MB, $ESPM_BENCH_DIR, default
   /tmp/espm-bench-dump) and times espm's reader: scan + parse of every frame, rayon on 2
   threads and on 1 (criterion; medians read from target/criterion).
2. pandas.read_csv(sep=' ', engine='c', skiprows=9, header=None) over the same files, parse
   only, in 1 process and in 2 processes (one file per task), median of 3 passes.
Prints MB/s, grain-frames/s and the ratios. Usage: python3 benches/dump_vs_pandas.py
"""
import glob
import json
import multiprocessing
import os
import statistics
import subprocess
import sys
import time

import pandas as pd

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DIR = os.environ.get("ESPM_BENCH_DIR", "/tmp/espm-bench-dump")
TARGET = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))


def parse(path):
    return len(pd.read_csv(path, sep=" ", engine="c", skiprows=9, header=None))


def pandas_pass(files, procs):
    t = time.perf_counter()
    if procs == 1:
        rows = sum(map(parse, files))
    else:
        with multiprocessing.Pool(procs) as pool:
            rows = sum(pool.map(parse, files, chunksize=1))
    return time.perf_counter() - t, rows


def criterion_median(name):
    path = os.path.join(TARGET, "criterion", "dump_read", name, "new", "estimates.json")
    with open(path) as f:
        return json.load(f)["median"]["point_estimate"] * 1e-9


def main():
    subprocess.run(["cargo", "bench", "--bench", "dump_read"], cwd=ROOT, check=True,
                   env=dict(os.environ, ESPM_BENCH_DIR=DIR))
    files = sorted(glob.glob(os.path.join(DIR, "plough.*.txt")))
    mb = sum(os.path.getsize(f) for f in files) / 1e6
    results = {}
    for procs in (1, 2):
        passes = [pandas_pass(files, procs) for _ in range(3)]
        results[f"pandas, {procs} process(es)"] = statistics.median(p[0] for p in passes)
        grain_frames = passes[0][1]
    for threads in (2, 1):
        results[f"espm, {threads} thread(s)"] = criterion_median(f"read_all_{threads}_threads")
    results["espm scan only, 1 thread"] = criterion_median("scan_only_1_thread")
    print(f"\n{len(files)} files, {mb:.1f} MB, {grain_frames} grain-frames")
    for name, sec in results.items():
        print(f"{name:28s} {sec:8.3f} s {mb / sec:9.1f} MB/s {grain_frames / sec:12.4g} grain-frames/s")
    base1 = results["pandas, 1 process(es)"]
    base2 = results["pandas, 2 process(es)"]
    espm2 = results["espm, 2 thread(s)"]
    print(f"espm (2 threads) vs pandas 1 process: {base1 / espm2:.1f}x; "
          f"vs pandas 2 processes: {base2 / espm2:.1f}x")


if __name__ == "__main__":
    sys.exit(main())
