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

CLI = os.path.join(H.REPO, "build", "simfilter")
CSV = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results.csv")


def reach(inp, out, r, noise):
    """out with each point that has fewer than 4 input points in its ball moved onto the PCA
    plane of its 16 nearest outputs among the others, when the plane lies within the reach."""
    tree = cKDTree(inp)
    count = np.array([len(b) for b in tree.query_ball_point(inp, r)])
    lost, kept = np.flatnonzero(count < 4), np.flatnonzero(count >= 4)
    moved_pts = out.copy()
    if len(lost) == 0:
        return moved_pts, 0
    _, nb = cKDTree(out[kept]).query(out[lost], 16)
    moved = 0
    for i, js in zip(lost, nb):
        q = out[kept][js]
        c = q.mean(0)
        x = q - c
        n = np.linalg.eigh(x.T @ x)[1][:, 0]
        h = n @ (c - out[i])
        if abs(h) <= min(2 * r, 8 * noise):
            moved_pts[i] = out[i] + h * n
            moved += 1
    return moved_pts, moved


def main():
    with open(CSV, newline="") as f:
        rows = list(csv.DictReader(f))
    den = {r["case"]: float(r["surf"]) for r in rows
           if r["exp"] == "punet-outcollapse" and r["filter"] == "denoise"}
    bil = {}
    for r in rows:
        if r["exp"] == "punet-defaults" and r["filter"] == "bilateral":
            bil[r["case"]] = min(bil.get(r["case"], 1e9), float(r["surf"]))
    work = os.path.join(H.REPO, "build", "quality")
    shapes = sorted(f[:-4] for f in os.listdir(os.path.join(H.DATA, "punet-mc5k"))
                    if f.endswith(".xyz"))
    before, after = [], []
    for s in shapes:
        for nf in (0.01, 0.02, 0.03):
            c = H.real_case(f"punet-mc5k/{s}.xyz", nf, work)
            info = subprocess.run([CLI, "--json", "info", c.paths["xyz"]], capture_output=True,
                                  text=True, check=True)
            noise = json.loads(info.stdout)["noise"]
            best, best_moved = 1e9, 0
            for it in (2, 3):
                out = os.path.join(work, c.name + ".b.xyz")
                subprocess.run([CLI, "-q", "bilateral", c.paths["xyz"], "-o", out, "--iterations",
                                str(it), "--radius", "%.6g" % c.radius, "--threads", "2"],
                               check=True, capture_output=True)
                pts, moved = reach(c.noisy, H.read_xyz(out), c.radius, noise)
                os.remove(out)
                v = c.metrics(pts)["surf"]
                if v < best:
                    best, best_moved = v, moved
            before.append(den[c.name] / bil[c.name])
            after.append(den[c.name] / best)
            print(f"{c.name:20s} bilateral {bil[c.name] * 1e3:.4f} reached {best * 1e3:.4f} "
                  f"({best_moved} moved)  denoise/bil {before[-1]:.3f} -> {after[-1]:.3f}",
                  flush=True)
    geo = lambda v: math.exp(sum(map(math.log, v)) / len(v))
    print(f"won {sum(x < 1 for x in before)} -> {sum(x < 1 for x in after)} of {len(after)}; "
          f"geo {geo(before):.3f} -> {geo(after):.3f}")


if __name__ == "__main__":
    sys.exit(main())
