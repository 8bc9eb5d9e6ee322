#!/usr/bin/python3
# walls.py: the thin-wall test (detect_thin_walls) read on the bench clouds, and its null table.
"""Usage (from the repository root, after building build/simfilter):
  /usr/bin/python3 bench/quality/walls.py           the 60 PU-Net cells and the 100k shapes
  /usr/bin/python3 bench/quality/walls.py null      the separation one flat noisy sheet reaches

Cells: `simfilter info --json` on each noisy cloud (the k = 30 radius, as denoise's automatic
one) gives `thin_walls`, the share of balls whose heights along the ball's PCA normal split
into two separated groups, and `wall_gap`, their median gap; printed with the gap over the
true noise's deviation and the share of the clean shape's balls that hold a second sheet
behind them (thin_parts.py); then the PCPNet 100k shapes, clean (n0r) and noisy, and the 100k
synthetic shapes. denoise counts a cloud as thin-walled over 10 %.

null: the best two-group split (each group at least 20 % of the ball) of m points uniform on a
unit disk with Gaussian heights (deviation 0.15 of the radius; the PCA normal fitted as in the
library), 12,000 balls per size: percentiles of the separation D = sqrt(2) x mean gap /
sqrt(var1 + var2). The 98th percentile is host/octree/thin_walls.cpp's kNullD98 (one sheet reads
as two in 2 % of its balls at every size); from 30 points on the library uses 4, since a curved
patch's heights (nearly uniform) read D = 3.46 whatever the noise."""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

import harness as H
import thin_parts as TP

CLI = os.path.join(H.REPO, "build", "simfilter")


def separation(q, min_side=0.2):
    """Best two-group split of q's heights along its PCA normal: D."""
    x = q - q.mean(0)
    h = np.sort(x @ np.linalg.eigh(x.T @ x)[1][:, 0])
    m = len(h)
    lo = int(np.ceil(min_side * m))
    k = np.arange(lo, m - lo + 1)
    cs, cs2 = np.cumsum(h), np.cumsum(h * h)
    sl, sl2 = cs[k - 1], cs2[k - 1]
    ml, mr = sl / k, (cs[-1] - sl) / (m - k)
    wl, wr = sl2 - k * ml ** 2, (cs2[-1] - sl2) - (m - k) * mr ** 2
    j = np.argmin(wl + wr)
    var = wl[j] / k[j] + wr[j] / (m - k[j])
    return np.sqrt(2.0) * (mr[j] - ml[j]) / np.sqrt(max(var, 1e-30))


def null_table():
    rng = np.random.default_rng(7)
    print("points  D: p50     p97     p98     p99    share above 4")
    for m in (10, 12, 15, 20, 25, 30, 40, 50, 70, 100, 200):
        d = []
        for _ in range(12000):
            rad, th = np.sqrt(rng.uniform(0, 1, m)), rng.uniform(0, 2 * np.pi, m)
            d.append(separation(np.c_[rad * np.cos(th), rad * np.sin(th), rng.normal(0, 0.15, m)]))
        d = np.array(d)
        p = np.percentile(d, [50, 97, 98, 99])
        print(f"{m:6d} " + " ".join(f"{v:7.3f}" for v in p) + f"   {(d > 4).mean():.4f}", flush=True)


def info(path):
    out = subprocess.run([CLI, "--json", "info", path], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def cells():
    print("cell                 thin_walls  gap/noise  clean two-sheet balls")
    folder = os.path.join(H.DATA, "punet-mc5k")
    with tempfile.TemporaryDirectory() as tmp:
        for name in sorted(f[:-4] for f in os.listdir(folder) if f.endswith(".xyz")):
            clean, nrm = H.load_real(f"punet-mc5k/{name}.xyz")
            two, _ = TP.thin_fraction(clean, nrm / np.linalg.norm(nrm, axis=1, keepdims=True),
                                      H.radius_for_k(clean, 30))
            for nf in (0.01, 0.02, 0.03):
                case = H.real_case(f"punet-mc5k/{name}.xyz", nf, tmp)
                r = info(case.paths["xyz"])
                print(f"{case.name:20s} {r['thin_walls']:9.3f} {r['wall_gap'] / case.noise_std:9.2f}"
                      f" {two:12.3f}", flush=True)
        for rel in ("cube100k", "fandisk100k", "armadillo100k"):
            for nf in (0.0, 0.01, 0.02, 0.03):
                path = os.path.join(H.DATA, "boulch-pcpnet-shapes", rel + ".xyz")
                if nf > 0:
                    case = H.real_case(f"boulch-pcpnet-shapes/{rel}.xyz", nf, tmp)
                    path = case.paths["xyz"]
                r = info(path)
                gap = r["wall_gap"] / case.noise_std if nf > 0 else 0.0
                print(f"{rel}_n{nf * 100:g}r".ljust(20) + f" {r['thin_walls']:9.3f} {gap:9.2f}"
                      "            -", flush=True)
        for shape in ("cube", "cylinder", "sphere", "plate"):
            for nf in (0.0025, 0.005, 0.01):
                case = H.synthetic_case(shape, 100000, nf, tmp)
                r = info(case.paths["xyz"])
                print(f"{case.name:20s} {r['thin_walls']:9.3f} {r['wall_gap'] / case.noise_std:9.2f}"
                      "            -", flush=True)


if __name__ == "__main__":
    sys.exit(null_table() if sys.argv[1:] == ["null"] else cells())
