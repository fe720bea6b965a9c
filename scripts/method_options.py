#!/usr/bin/env python3
"""The method's options measured on one dump directory (docs/METHOD.md §4.10).

usage: method_options.py ESPM_POST NAME DUMPDIR OUTROOT CONFIG...

CONFIG is METHOD[+OPTION,OPTION...], e.g. `paper`, `no-slip-face+dmax-quantile`, `robust`.
For each CONFIG it runs `ESPM_POST DUMPDIR --method METHOD --option OPTION... --sensitivity`
and the same with `--spar 0.5`, `--spar 0.7` and `--grid 0.25` (the knobs `--sensitivity` does
not move), each into OUTROOT/NAME-CONFIG-TAG, and prints a markdown row per CONFIG: F_x, F_y,
δ = atan(F_T/-F_N), |D|_max, the step-doubling error, and each knob's change of F_x/F_y in %
from the CONFIG's own base run. The first line gives the direct DEM force and its δ.
The environment's ESPM_ARGS (split on spaces) is added to every run, e.g. `--phi 21.52`.
"""
import json
import math
import os
import subprocess
import sys

KNOBS = ["beta 0.1", "spar 0.5", "spar 0.7", "grid 0.25", "grid 1.0",
         "edge_differences first order", "free_surface flat at H"]
EXTRA_RUNS = {"spar 0.5": ["--spar", "0.5"], "spar 0.7": ["--spar", "0.7"],
              "grid 0.25": ["--grid", "0.25"]}


def config_args(config):
    method, _, options = config.partition("+")
    args = ["--method", method]
    for o in filter(None, options.split(",")):
        args += ["--option", o]
    return args


def run(espm_post, dumps, out, args):
    extra = os.environ.get("ESPM_ARGS", "").split()
    r = subprocess.run([espm_post, dumps, "-o", out] + args + extra, capture_output=True,
                       text=True)
    if r.returncode != 0:
        lines = r.stderr.strip().splitlines()
        return None, lines[-1] if lines else f"exit {r.returncode}"
    with open(os.path.join(out, "forces.json")) as f:
        return json.load(f), None


def delta_deg(fx, fy, alpha_deg):
    a = math.radians(alpha_deg)
    f_n = fx * math.sin(a) + fy * math.cos(a)
    f_t = -fx * math.cos(a) + fy * math.sin(a)
    return math.degrees(math.atan2(f_t, -f_n))


def change(v, base):
    return 100.0 * (v - base) / base


def measure(espm_post, name, dumps, root, config):
    """The row of one CONFIG, and its base forces.json."""
    tag = config.replace("+", "__").replace(",", "_")
    out = lambda what: os.path.join(root, f"{name}-{tag}-{what}")
    base, err = run(espm_post, dumps, out("base"), config_args(config) + ["--sensitivity"])
    if base is None:
        return f"| {config} | failed: {err} |", None
    e, s = base["espm"], base["settings"]
    knobs = {f"{v['knob']} {v['setting']}": v for v in base["sensitivity"]}
    cells = []
    for k in KNOBS:
        if k in EXTRA_RUNS:
            d, err = run(espm_post, dumps, out(k.replace(" ", "")),
                         config_args(config) + EXTRA_RUNS[k])
            cell = (f"{change(d['espm']['fx'], e['fx']):+.1f}/{change(d['espm']['fy'], e['fy']):+.1f}"
                    if d else f"refused: {err}")
        else:
            v = knobs[k]
            cell = (f"{v['change_fx_percent']:+.1f}/{v['change_fy_percent']:+.1f}"
                    if v.get("espm") else f"refused: {v.get('error')}")
        cells.append(cell)
    delta = math.degrees(math.atan2(e["ft"], -e["fn"]))
    row = (f"| {config} | {e['fx']:.1f} | {e['fy']:.1f} | {delta:.1f}° | {s['dnorm_max']:.3g} | "
           f"{100 * s['step_error']:.1f}% | " + " | ".join(cells) + " |")
    return row, base


def main():
    espm_post, name, dumps, root = sys.argv[1:5]
    rows, dem = [], None
    for config in sys.argv[5:]:
        row, base = measure(espm_post, name, dumps, root, config)
        rows.append(row)
        if base is not None and dem is None and "dem" in base:
            d = base["dem"]
            dem = (f"DEM F_x = {d['fx']:.1f} ± {d['fx_stderr']:.1f}, F_y = {d['fy']:.1f} ± "
                   f"{d['fy_stderr']:.1f}, δ = "
                   f"{delta_deg(d['fx'], d['fy'], base['settings']['alpha_deg']):.1f}°")
    print(f"{name}: {dumps}; {dem or 'no DEM force'}")
    print("| method | F_x | F_y | δ | |D|_max | step error | " + " | ".join(KNOBS) + " |")
    print("|---" * (6 + len(KNOBS)) + "|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
