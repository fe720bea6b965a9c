#!/usr/bin/env python3
"""The DEM's pressure (5.7, dem_pressure) over lithostatic rho g (Y_s - Y) in the rigid bed
ahead of the flow: valid bed nodes not integrated, 0 <= Y <= H_bed, X0 <= X <= X1 (ahead of
the face), Y_s - Y >= 1; median and quartiles; beside it the rheology's passive limit
1/(1 - k/sqrt2). Usage: rigid_pressure.py X0 X1 OUTDIR... (each an espm-post output)"""
import json, math, sys, h5py, numpy as np
x0, x1 = float(sys.argv[1]), float(sys.argv[2])
print("| run | DEM p / lithostatic, rigid bed, median (quartiles) | nodes | passive limit 1/(1 − k/√2) |")
print("|---|---|---|---|")
for out in sys.argv[3:]:
    s = json.load(open(f"{out}/forces.json"))["settings"]
    f = h5py.File(f"{out}/fields.h5"); A = f.attrs; h = A['h']; X0, Y0 = A['X0'], A['Y0']
    pd = f['dem_pressure'][()]; bed = f['masks/bed'][()].astype(bool)
    integ = f['masks/integrated'][()].astype(bool)
    ny, nx = pd.shape
    top = np.array([Y0 + np.nonzero(bed[:, ix])[0].max()*h + h/2 if bed[:, ix].any() else np.nan for ix in range(nx)])
    r = []
    for iy in range(ny):
        Y = Y0 + iy*h
        if not 0 <= Y <= s["h_bed"]: continue
        for ix in range(nx):
            X = X0 + ix*h
            if x0 <= X <= x1 and X > -Y/math.tan(math.radians(s["alpha_deg"])) and bed[iy, ix] and not integ[iy, ix] \
               and np.isfinite(pd[iy, ix]) and top[ix] - Y >= 1:
                r.append(pd[iy, ix] / (s["rho"]*s["gravity"]*(top[ix]-Y)))
    q = np.percentile(r, [25, 50, 75])
    print(f"| {out.split('/')[-1]} | {q[1]:.2f} ({q[0]:.2f}–{q[2]:.2f}) | {len(r)} | {1/(1-s['k']/math.sqrt(2)):.2f} |")
