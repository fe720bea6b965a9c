#!/usr/bin/python3
"""The validation table's sensitivity knobs, per method: the worst over the runs with issue
15's knobs only (beta 0.1, spar 0.5 and 0.7, grid 0.25 and 1, first-order edges, the flat free
surface), and the same without the flat free surface.

usage: knob_breakdown.py [CASES]   (default docs/validation/cases)

Reads each run's `*-phi-measured/forces.json` `sensitivity`; a knob's change is the larger of
|F_x| and |F_y|'s, in %. Prints a markdown row per method: the worst with its knob and run,
the median over the runs, and how many runs have every knob under 10%.
"""
import glob
import json
import os
import statistics
import sys

ISSUE_KNOBS = {("beta", "0.1"), ("spar", "0.5"), ("spar", "0.7"), ("grid", "0.25"),
               ("grid", "1.0"), ("edge_differences", "first order"),
               ("free_surface", "flat at H")}


def worst(entries, keep):
    """(largest change, knob) over the entries `keep` accepts."""
    return max((max(abs(e["change_fx_percent"]), abs(e["change_fy_percent"])),
                f"{e['knob']} {e['setting']}") for e in entries if keep(e))


def main():
    cases = sys.argv[1] if len(sys.argv) > 1 else "docs/validation/cases"
    by_method = {}
    for path in sorted(glob.glob(os.path.join(cases, "*", "*-phi-measured", "forces.json"))):
        method = os.path.basename(os.path.dirname(path)).removesuffix("-phi-measured")
        run = os.path.basename(os.path.dirname(os.path.dirname(path)))
        with open(path) as f:
            entries = [e for e in json.load(f).get("sensitivity") or []
                       if e.get("change_fx_percent") is not None]
        issue = worst(entries, lambda e: (e["knob"], e["setting"]) in ISSUE_KNOBS)
        rest = worst(entries, lambda e: (e["knob"], e["setting"]) in ISSUE_KNOBS
                     and e["knob"] != "free_surface")
        by_method.setdefault(method, []).append((run, issue, rest))
    print("| method | issue's knobs: worst (knob, run) | median | without the flat free surface: "
          "worst (knob, run) | median | runs with every such knob < 10% |")
    print("|---|---|---|---|---|---|")
    for method, rows in sorted(by_method.items()):
        def cell(i):
            w = max(rows, key=lambda r: r[i][0])
            return (f"{w[i][0]:.1f}% ({w[i][1]}, {w[0]}) | "
                    f"{statistics.median(r[i][0] for r in rows):.1f}%")
        met = sum(r[2][0] < 10 for r in rows)
        print(f"| `{method}` | {cell(1)} | {cell(2)} | {met} of {len(rows)} |")


if __name__ == "__main__":
    main()
