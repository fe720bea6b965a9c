"""The plough's contact lists of a dump directory, shared by `sides_by_height.py` and
`face_by_height.py`: the plough's discs and the tip's height from an atom dump, and each
frame's grain–disc contacts with the force on the plough."""
import glob
import os


def plough_of(d, step):
    """The tip's centre height (the lowest atom of type 2) and the plough's atom ids, from the
    atom dump of `step` (dump.STEP.txt or plough.STEP.txt) in directory `d`."""
    dump = next(p for p in (f"{d}/dump.{step}.txt", f"{d}/plough.{step}.txt")
                if os.path.exists(p))
    lines = open(dump).read().split("\n")
    names = lines[8].split()[2:]
    atoms = [dict(zip(names, map(float, l.split()))) for l in lines[9:] if l.strip()]
    y_tip = min(r["y"] for r in atoms if r["type"] == 2)
    return y_tip, {int(r["id"]) for r in atoms if r["type"] == 2}


def frames(d, lo, hi, plough, every=1):
    """Every `every`-th contact file (contacts.STEP.txt or *_contacts.STEP.txt) with STEP in
    [lo, hi], in step order; each a list of (disc (x, y), grain (x, y), (fx, fy) on the
    plough) for the contacts between a disc and a grain."""
    paths = glob.glob(f"{d}/contacts.*.txt") + glob.glob(f"{d}/*_contacts.*.txt")
    steps = sorted((int(p.split(".")[-2]), p) for p in paths)
    for _, path in [sp for sp in steps if lo <= sp[0] <= hi][::every]:
        contacts = []
        for l in open(path).read().split("\n")[9:]:
            v = l.split()
            if not v or (int(v[6]) in plough) == (int(v[7]) in plough):
                continue
            v = list(map(float, v))
            first = int(v[6]) in plough
            disc, grain, sign = (v[0:2], v[3:5], 1) if first else (v[3:5], v[0:2], -1)
            contacts.append((disc, grain, (sign * v[9], sign * v[10])))
        yield contacts
