#!/usr/bin/python3
# bilateral_reach.py: the PU-Net comparison again, our bilateral's isolated points reached as denoise's are.
"""Usage (from the repository root, after building build/simfilter; reads the punet-defaults
bilateral rows and the punet-outcollapse denoise rows of results.csv):
  /usr/bin/python3 bench/quality/bilateral_reach.py

`simfilter bilateral` leaves a point with fewer than 4 points in its ball where it is, as the
stages of denoise do; denoise then moves such points onto the plane of their 16 nearest
filtered points (reach_isolated), the bilateral does not. Here each cell's bilateral output (2
and 3 iterations, the harness radius) gets the same step in numpy: every point with fewer than
4 input points in its ball moves onto the PCA plane of its 16 nearest outputs among the others,
when that plane lies within min(2 r, 8 x the input's noise estimate). Prints, per cell, the
bilateral's surface RMSE before and after, the points moved, and denoise's ratio to each; then
the cells won and the geometric mean."""
import csv
import json
import math
import os
import subprocess
import sys

import numpy as np
from scipy.spatial import cKDTree

import harness as H

B = os.path.join(H.REPO, "build", "simfilter")
rows = list(csv.DictReader(open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "results.csv"))))
den = {r["case"]: float(r["surf"]) for r in rows if r["exp"] == "punet-outcollapse" and r["filter"] == "denoise"}
bil = {}
for r in rows:
    if r["exp"] == "punet-defaults" and r["filter"] == "bilateral":
        bil[r["case"]] = min(bil.get(r["case"], 1e9), float(r["surf"]))
def reach(inp, out, r, noise):
    t = cKDTree(inp); cnt = np.array([len(l) for l in t.query_ball_point(inp, r)])
    lost = np.flatnonzero(cnt < 4); kept = np.flatnonzero(cnt >= 4)
    o = out.copy()
    if len(lost) == 0: return o, 0
    tk = cKDTree(out[kept]); _, nb = tk.query(out[lost], 16)
    moved = 0
    for i, js in zip(lost, nb):
        q = out[kept][js]; c = q.mean(0); x = q - c
        n = np.linalg.eigh(x.T @ x)[1][:, 0]
        h = n @ (c - out[i])
        if abs(h) <= min(2 * r, 8 * noise):
            o[i] = out[i] + h * n; moved += 1
    return o, moved
work = os.path.join(H.REPO, "build", "quality")
shapes = sorted(f[:-4] for f in os.listdir(H.DATA + "/punet-mc5k") if f.endswith(".xyz"))
ratios_old, ratios_new = [], []
for s in shapes:
    for nf in (0.01, 0.02, 0.03):
        c = H.real_case(f"punet-mc5k/{s}.xyz", nf, work)
        noise = json.loads(subprocess.run([B, "--json", "info", c.paths["xyz"]], capture_output=True, text=True).stdout)["noise"]
        best, bestm = 1e9, 0
        for it in (2, 3):
            o = os.path.join(work, c.name + ".b.xyz")
            subprocess.run([B, "-q", "bilateral", c.paths["xyz"], "-o", o, "--iterations", str(it), "--radius", "%.6g" % c.radius, "--threads", "2"], check=True, capture_output=True)
            out, m = reach(c.noisy, H.read_xyz(o), c.radius, noise)
            v = c.metrics(out)["surf"]
            if v < best: best, bestm = v, m
        ro, rn = den[c.name] / bil[c.name], den[c.name] / best
        ratios_old.append(ro); ratios_new.append(rn)
        print(f"{c.name:20s} bilateral {bil[c.name]*1e3:.4f} reached {best*1e3:.4f} ({bestm} moved)  denoise/bil {ro:.3f} -> {rn:.3f}", flush=True)
g = lambda v: math.exp(sum(map(math.log, v)) / len(v))
print(f"won {sum(x < 1 for x in ratios_old)} -> {sum(x < 1 for x in ratios_new)} of {len(ratios_new)}; geo {g(ratios_old):.3f} -> {g(ratios_new):.3f}")
