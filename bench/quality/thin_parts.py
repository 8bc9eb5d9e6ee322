#!/usr/bin/python3
# thin_parts.py: how much of each PU-Net shape is thinner than the filter's ball.
"""Usage (from the repository root):
  /usr/bin/python3 bench/quality/thin_parts.py [SHAPE ...]   (default: all 20 PU-Net shapes)

On the clean cloud with its normals, at the k = 30 radius r of the clean points: the fraction of
points whose ball holds a second sheet behind them (a point q with <n_q, n_p> < -0.5 on the
inner side, <q - p, n_p> < 0), and the median thickness there (the nearest such sheet's depth),
in units of the bounding-sphere radius R. The noise of the PU-Net cells is 1 / 2 / 3 % of R,
so a thickness of 0.02 R is two noise deviations at 1 %. A ball holding both sheets of a part
pulls them together in MCM (bench/quality/RESULTS.md, PU-Net section)."""
import os
import sys

import numpy as np
from scipy.spatial import cKDTree

import harness as H


def thin_fraction(clean, normals, r):
    tree = cKDTree(clean)
    thin = []
    for i, ball in enumerate(tree.query_ball_point(clean, r)):
        ball = np.asarray(ball)
        depth = (clean[ball] - clean[i]) @ normals[i]
        behind = (normals[ball] @ normals[i] < -0.5) & (depth < 0)
        if behind.any():
            thin.append(-depth[behind].max())
    return len(thin) / len(clean), float(np.median(thin)) if thin else 0.0


def main():
    folder = os.path.join(H.DATA, "punet-mc5k")
    names = sys.argv[1:] or sorted(f[:-4] for f in os.listdir(folder) if f.endswith(".xyz"))
    print("shape             r/R   two-sheet balls   median thickness/R")
    for name in names:
        clean, nrm = H.load_real(f"punet-mc5k/{name}.xyz")
        nrm = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
        big_r = float(np.linalg.norm(clean - 0.5 * (clean.min(0) + clean.max(0)), axis=1).max())
        r = H.radius_for_k(clean, 30)
        frac, thick = thin_fraction(clean, nrm, r)
        print(f"{name:15s} {r / big_r:6.4f} {frac:12.3f} {thick / big_r:16.4f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
