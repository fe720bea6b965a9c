#!/usr/bin/env python3
"""The plough's contact lists of a dump directory split by side of the blade (as
`espm::kinematics::sides`: front when n.(x_grain - x_disc) > 0) and by the grain's height
against the tip's centre: the mean force per frame over the frames with steps in [FROM, TO].

Usage: scripts/sides_by_height.py DUMPDIR FROM_STEP TO_STEP [ALPHA_DEG]
Reads contacts.*.txt (or *_contacts.*.txt) and, for the tip's height, the lowest atom of
type 2 in the atom dump of step FROM_STEP (dump.STEP.txt or plough.STEP.txt)."""
import math, sys
from plough_contacts import frames, plough_of

d, lo, hi = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
a = math.radians(float(sys.argv[4]) if len(sys.argv) > 4 else 50.0)
n, t = (math.sin(a), math.cos(a)), (-math.cos(a), math.sin(a))
y_tip, plough = plough_of(d, lo)
acc, count = {}, 0
for contacts in frames(d, lo, hi, plough):
    count += 1
    for disc, grain, (cx, cy) in contacts:
        ahead = n[0] * (grain[0] - disc[0]) + n[1] * (grain[1] - disc[1])
        key = ("front" if ahead > 0 else "back",
               "grain below the tip" if grain[1] < y_tip else "grain above the tip")
        s = acc.setdefault(key, [0.0, 0.0])
        s[0] += cx
        s[1] += cy
for (side, where), (sx, sy) in sorted(acc.items()):
    fx, fy = sx / count, sy / count
    fn, ft = n[0] * fx + n[1] * fy, t[0] * fx + t[1] * fy
    print(f"{side:5} {where:20} Fx {fx:9.1f} Fy {fy:8.1f} FN {fn:9.1f} FT {ft:8.1f} "
          f"delta {math.degrees(math.atan2(ft, -fn)):5.1f} deg")
print(f"{count} frames; tip centre at y = {y_tip}")
