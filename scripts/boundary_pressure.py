#!/usr/bin/python3
"""The DEM's pressure at ESPM's yield boundary, and the force with it (option `dem-boundary`).

usage: boundary_pressure.py ESPM_POST OUTROOT RUNDIR...

RUNDIR is a built-in DEM run whose dumps carry the grains' pressure (5.7), e.g.
docs/paper/runs/mu0.3_vc10_d0.67_seed1-*. For each it runs `ESPM_POST RUNDIR --method
coulomb-face --phi PHI --from-time T` as it is, with `--option overburden-boundary` and with
`--option dem-boundary`, and with `--option overburden-boundary --option inertial-boundary`
(the preset `coulomb-inertial`), into OUTROOT/NAME, NAME-ob, NAME-db and NAME-in, where PHI is the validation's measured φ for the run's μ
(docs/validation/validation.csv) and T the start of the scene's `dem.window`. It prints one
markdown row per run:
- the DEM's continuum pressure (`fields.h5` `dem_pressure`) over the lithostatic p that ESPM
  takes at X_b, the last node of each row's integrated run (median and range over the rows
  0 <= Y <= 8 with a run of three nodes or more), and the median X_b;
- how far ahead that ratio stays above 1.2 (median over the same rows: the first X beyond
  X_b where dem_pressure / p falls below 1.2, p lithostatic there);
- p inside the runs (the face's node and X_b left out) against the DEM's continuum pressure:
  the median of |p / p_DEM - 1| with the lithostatic X_b and with `dem-boundary`;
- ESPM's F_N over the DEM's front above the tip (`dem.front_above_tip`) for the three, and
  F_x, F_y, delta against it with each option (signed: -10% is 10% short);
- with `overburden-boundary` alone and with `inertial-boundary` added: ESPM's p(X_b) over the
  DEM's continuum pressure there (median and range over the same rows), and the latter's F_N
  over the DEM's front above the tip.
Needs h5py (Debian: python3-h5py), hence /usr/bin/python3.
"""
import csv
import json
import math
import os
import statistics
import subprocess
import sys
import tomllib

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
VALIDATION = os.path.join(HERE, "..", "docs", "validation", "validation.csv")


def measured_phi():
    """φ measured per μ, as the validation table used it."""
    phi = {}
    with open(VALIDATION) as f:
        for r in csv.DictReader(f):
            if r["phi_from"] == "measured" and r["phi_deg"]:
                phi[float(r["mu"])] = r["phi_deg"]
    return phi


def solve(espm_post, run, out, args):
    subprocess.run([espm_post, run, "-o", out] + args, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(os.path.join(out, "forces.json")) as f:
        return json.load(f)


def runs_of(out):
    """X, p, dem_pressure of OUT/fields.h5, and each row 0 <= Y <= 8 with an integrated run:
    (iy, the run's node indices)."""
    with h5py.File(os.path.join(out, "fields.h5")) as f:
        x, y = f["X"][:], f["Y"][:]
        p, dem = f["pressure"][:], f["dem_pressure"][:]
        run = f["masks/integrated"][:].astype(bool)
    rows = [(iy, np.where(run[iy])[0]) for iy in np.where((y >= 0) & (y <= 8))[0]]
    return x, p, dem, rows


def boundary_ratios(out):
    """Per row with a run of >= 3 nodes in 0 <= Y <= 8: (X_b, dem/litho at X_b, reach)."""
    x, p, dem, runs = runs_of(out)
    rows = []
    for iy, nodes in runs:
        if len(nodes) < 3:
            continue
        b = nodes.max()
        ahead = [i for i in range(b, len(x)) if np.isfinite(dem[iy, i]) and p[iy, i] > 0]
        below = next((i for i in ahead if dem[iy, i] / p[iy, i] < 1.2), None)
        reach = x[below] if below is not None else math.nan
        rows.append((x[b], dem[iy, b] / p[iy, b], reach))
    return rows


def start_ratios(out):
    """ESPM's p(X_b) over the DEM's continuum pressure there, per row as in boundary_ratios."""
    _, p, dem, runs = runs_of(out)
    ratios = [p[iy, n.max()] / dem[iy, n.max()] for iy, n in runs if len(n) >= 3]
    return f"{statistics.median(ratios):.2f} ({min(ratios):.2f}–{max(ratios):.2f})"


def inside_error(out):
    """Median |p / dem_pressure - 1| over the integrated runs' nodes of the rows 0 <= Y <= 8,
    the face's own node and X_b left out (the one partly blade, the other set by the rule)."""
    _, p, dem, runs = runs_of(out)
    err = [abs(p[iy, i] / dem[iy, i] - 1.0) for iy, nodes in runs for i in nodes[1:-1]
           if np.isfinite(dem[iy, i]) and dem[iy, i] > 0]
    return statistics.median(err)


def delta(fn, ft):
    return math.degrees(math.atan2(ft, -fn))


def main():
    espm_post, root, runs = sys.argv[1], sys.argv[2], sys.argv[3:]
    phi = measured_phi()
    print("| run | X_b (median) | DEM p / lithostatic at X_b: median (range) | above 1.2 "
          "up to X (median) | F_N / DEM's above the tip: lithostatic X_b | "
          "`overburden-boundary` | `dem-boundary` | F_x, F_y, δ against the DEM above the "
          "tip: `overburden-boundary` | `dem-boundary` | p inside the runs against the DEM's, "
          "median of abs(p/p_DEM - 1): lithostatic X_b | `dem-boundary` | p(X_b) / DEM p there: "
          "`overburden-boundary` | `+ inertial-boundary` | F_N / DEM's above the tip: "
          "`+ inertial-boundary` |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for run in runs:
        with open(os.path.join(run, "scene.toml"), "rb") as f:
            scene = tomllib.load(f)
        mu, speed = scene["grains"]["friction"], scene["plough"]["speed"]
        start = scene["dem"]["window"][0] / speed
        args = ["--method", "coulomb-face", "--phi", phi[mu], "--from-time", str(start)]
        name = os.path.basename(run.rstrip("/")).rsplit("-", 1)[0]
        out = {tag: os.path.join(root, name + tag) for tag in ("", "-ob", "-db", "-in")}
        base = solve(espm_post, run, out[""], args)
        ob = solve(espm_post, run, out["-ob"], args + ["--option", "overburden-boundary"])
        db = solve(espm_post, run, out["-db"], args + ["--option", "dem-boundary"])
        inertial = solve(espm_post, run, out["-in"], args + [
            "--option", "overburden-boundary", "--option", "inertial-boundary"])
        rows = boundary_ratios(out[""])
        ratio = [r[1] for r in rows]
        dem = base["dem"]["front_above_tip"]
        fn = lambda f: f"{f['espm']['fn'] / dem['fn']:.2f}"

        def against(f):
            e = f["espm"]
            pct = lambda k: 100.0 * (e[k] - dem[k]) / dem[k]
            dd = delta(e["fn"], e["ft"]) - delta(dem["fn"], dem["ft"])
            return f"{pct('fx'):+.1f}%, {pct('fy'):+.1f}%, {dd:+.1f}°"

        print(f"| {name} | {statistics.median(r[0] for r in rows):.1f} "
              f"| {statistics.median(ratio):.2f} ({min(ratio):.2f}–{max(ratio):.2f}) "
              f"| {np.nanmedian([r[2] for r in rows]):.1f} "
              f"| {fn(base)} | {fn(ob)} | {fn(db)} | {against(ob)} | {against(db)} "
              f"| {inside_error(out['']):.2f} | {inside_error(out['-db']):.2f} "
              f"| {start_ratios(out['-ob'])} | {start_ratios(out['-in'])} | {fn(inertial)} |")


if __name__ == "__main__":
    main()
