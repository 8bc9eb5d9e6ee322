#!/usr/bin/python3
# quality.py: add fixed-seed Gaussian noise to a clean cloud, run simfilter filters on it, and
# print point-to-surface RMSE (overall and near sharp edges) and the time per stage.
#
# Point-to-surface distance: the cube [-1, 1]^3 is analytic (--cube); other shapes use the
# distance to the tangent plane of the nearest clean sample (the clean cloud's .normals file).
# Points in the output keep the input order, so point i is compared with clean point i's
# neighbourhood. "Edge" points: clean samples with a clean sample within 1% of the bounding-box
# diagonal whose normal differs by more than 30 degrees (for the cube: within 2% of the side of
# an edge).
import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
from scipy.spatial import cKDTree


def load_xyz(path):
    return np.loadtxt(path, comments="#", usecols=(0, 1, 2), dtype=np.float64)


def cube_distance(p):
    a = np.abs(p) - 1.0
    inside = np.all(a <= 0, axis=1)
    out = np.sqrt(np.sum(np.maximum(a, 0.0) ** 2, axis=1))
    return np.where(inside, -np.max(a, axis=1), out)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("clean", help="clean .xyz (with .normals beside it unless --cube)")
    ap.add_argument("--cube", action="store_true", help="the clean shape is the cube [-1,1]^3")
    ap.add_argument("--noise", type=float, default=0.005, help="sigma / bbox diagonal")
    ap.add_argument("--seed", type=int, default=20120616)
    ap.add_argument("--cli", default="build/simfilter")
    ap.add_argument("--filters", default="denoise,smooth,bilateral")
    ap.add_argument("--args", default="--backend reference", help="extra CLI arguments")
    o = ap.parse_args()

    clean = load_xyz(o.clean)
    diag = float(np.linalg.norm(clean.max(0) - clean.min(0)))
    rng = np.random.default_rng(o.seed)
    noisy = clean + rng.normal(0.0, o.noise * diag, clean.shape)
    if o.cube:
        dist = cube_distance
        close = np.sum(np.abs(clean) >= 1.0 - 0.04, axis=1)
        edge = close >= 2
    else:
        normals = load_xyz(os.path.splitext(o.clean)[0] + ".normals")
        tree = cKDTree(clean)

        def dist(p):
            _, j = tree.query(p)
            return np.abs(np.sum((p - clean[j]) * normals[j], axis=1))

        edge = np.zeros(len(clean), bool)
        for i, nb in enumerate(tree.query_ball_point(clean, 0.01 * diag)):
            edge[i] = np.min(normals[nb] @ normals[i]) < np.cos(np.radians(30))

    def rmse(p):
        d = dist(p)
        return float(np.sqrt(np.mean(d * d))), float(np.sqrt(np.mean(d[edge] ** 2)))

    res = {"points": len(clean), "edge_points": int(edge.sum()), "noise_sigma": o.noise * diag}
    res["noisy"] = rmse(noisy)
    with tempfile.TemporaryDirectory() as tmp:
        inp = os.path.join(tmp, "noisy.xyz")
        np.savetxt(inp, noisy, fmt="%.9g")
        radius = None
        for f in o.filters.split(","):
            out = os.path.join(tmp, f + ".xyz")
            extra = o.args.split() if f == "denoise" else ["--backend", "reference"]
            if radius is not None and f != "denoise":
                extra += ["--radius", repr(radius)]  # the same radius for every filter
            cmd = [o.cli, "--json", "-q", f, inp, "-o", out] + extra
            run = subprocess.run(cmd, capture_output=True, text=True)
            if run.returncode != 0:
                sys.exit(f"{' '.join(cmd)} failed: {run.stdout}{run.stderr}")
            rep = json.loads(run.stdout)
            if f == "denoise":
                radius = rep["radius"]
            res[f] = rmse(load_xyz(out))
            res[f + "_report"] = {k: rep[k] for k in ("radius", "sigma", "isolated", "degenerate")}
            res[f + "_stages"] = {s["name"]: round(s["seconds"], 3) for s in rep["stages"]}
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
