#!/usr/bin/env python3
"""The face's normal force by height: ESPM against the direct DEM, row by row and in three
bands (a run of two nodes or more from the face; the face's node alone, the bed beyond it
rigid; the surcharge rows above H_bed, never integrated).

Usage: face_by_height.py OUT DUMPDIR FROM_STEP TO_STEP [EVERY]
OUT is an `espm-post` output directory (fields.h5, forces.json); DUMPDIR the run's dumps with
their contact lists (the built-in DEM's contacts.STEP.txt). ESPM: σ·n̂ at the first valid node
ahead of the face in each row Y ≥ 0, per unit height (÷ sin α). DEM: the front's contact
forces (as `sides_by_height.py`: n̂·(x_grain − x_disc) > 0) binned by the grain's height over
the tip's centre in rows of h, per frame and per unit height, over every EVERY-th frame with
its step in [FROM_STEP, TO_STEP]. Prints each row, and each band's F_N (ESPM, DEM, ratio) and
δ = atan(F_T / F_N) of both."""
import json, math, sys
import h5py
import numpy as np
from plough_contacts import frames, plough_of

out, d, lo, hi = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
every = int(sys.argv[5]) if len(sys.argv) > 5 else 1
settings = json.load(open(f"{out}/forces.json"))["settings"]
a = math.radians(settings["alpha_deg"])
n = np.array([math.sin(a), math.cos(a)])
t = np.array([-math.cos(a), math.sin(a)])
f = h5py.File(f"{out}/fields.h5")
h, x0, y0 = f.attrs["h"], f.attrs["X0"], f.attrs["Y0"]
sxx, sxy, syy = (f[k][()] for k in ("sxx", "sxy", "syy"))
valid = f["masks/valid"][()].astype(bool)
integrated = f["masks/integrated"][()].astype(bool)
ny, nx = sxx.shape

y_tip, plough = plough_of(d, lo)
dem, count = {}, 0
for contacts in frames(d, lo, hi, plough, every):
    count += 1
    for disc, grain, force in contacts:
        if n @ (np.array(grain) - np.array(disc)) <= 0:
            continue
        row = int(math.floor((grain[1] - y_tip) / h + 0.5))
        dem[row] = dem.get(row, np.zeros(2)) + np.array(force)

print(f"{count} frames; the tip's centre at y = {y_tip}; H_bed = {settings['h_bed']:.2f}")
print("    Y  ESPM F_N/dY  DEM F_N/dY  ESPM F_T/dY  DEM F_T/dY  band")
bands = {}
for iy in range(ny):
    y = y0 + iy * h
    if y < -1e-9:
        continue
    f_dem = dem.get(int(round(y / h)), np.zeros(2)) / max(count, 1) / h
    d_n, d_t = -(n @ f_dem), t @ f_dem
    x_face = -y / math.tan(a)
    ix = next((i for i in range(nx) if x0 + i * h > x_face + 1e-9 and valid[iy, i]
               and np.isfinite(sxx[iy, i])), None)
    if ix is None:
        if d_n:
            print(f"{y:5.1f}  {'—':>11} {d_n:11.1f}  {'—':>11} {d_t:11.1f}  no ESPM node")
        continue
    s = np.array([[sxx[iy, ix], sxy[iy, ix]], [sxy[iy, ix], syy[iy, ix]]])
    traction = -(s @ n) / math.sin(a)
    e_n, e_t = n @ traction, -(t @ traction)
    band = ("surcharge (Y > H_bed)" if y > settings["h_bed"] else
            "run from the face" if integrated[iy].sum() >= 2 else "face node alone")
    b = bands.setdefault(band, np.zeros(4))
    b += np.array([e_n, d_n, e_t, d_t]) * h
    print(f"{y:5.1f} {e_n:11.1f} {d_n:11.1f} {e_t:12.1f} {d_t:11.1f}  {band}")
deg = lambda ft, fn: math.degrees(math.atan2(ft, fn))
for band, (e, dm, et, dt) in list(bands.items()) + [("all rows Y >= 0", sum(bands.values()))]:
    print(f"{band}: F_N ESPM {e:.1f}, DEM {dm:.1f}, ratio {e / dm:.2f}; "
          f"δ = atan(F_T/F_N) ESPM {deg(et, e):.1f}°, DEM {deg(dt, dm):.1f}°")
