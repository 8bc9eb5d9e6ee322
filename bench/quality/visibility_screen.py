#!/usr/bin/python3
# visibility_screen.py: the numpy screen that chose visibility_sides' views, pixel and depth.
"""Usage (from the repository root, after building build/simfilter and running the PU-Net rows
of punet-defaults, whose bilateral figures are the reference):
  /usr/bin/python3 bench/quality/visibility_screen.py agree
      share of side signs that match the true normals, pixel (x spacing) x depth (x noise)
  /usr/bin/python3 bench/quality/visibility_screen.py cells SCREEN [--pixel P] [--seen S]
          [--seen-noise S] [--vote-vector] [CELL:NOISE ...]
      the 60 PU-Net cells (or those named): ratio to the better bilateral row of denoise
      without the sides from visibility (--visibility-sides 0) and of the screening binary
      SCREEN given the screen's side normals (position_sides.py says how to build it: it uses
      input normals for the sides alone). P: pixel, x the radius (default 0.81); S: depth a
      point may lie behind its pixel's nearest, x the radius (default 0.6), or --seen-noise x
      the true noise's deviation. --vote-vector: the side is the sum of the view directions
      that see the point instead of the signed PCA normal.

Each point's side: its ball's PCA normal, signed by the sum of <n, d> over the views d that see
it (128 directions of a Fibonacci lattice, orthographic). The C++ version is
host/octree/visibility.cpp (pixel 0.7 x the radius, depth 0.6 x)."""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
from scipy.spatial import cKDTree

import harness as H
import lost_cell as L


def pca_normals(pts, radius):
    tree = cKDTree(pts)
    out = np.zeros_like(pts)
    for i, ball in enumerate(tree.query_ball_point(pts, radius)):
        x = pts[ball] - pts[ball].mean(0)
        out[i] = np.linalg.eigh(x.T @ x)[1][:, 0]
    return out


def lattice(m):
    i = np.arange(m) + 0.5
    z = 1 - 2 * i / m
    r = np.sqrt(1 - z * z)
    t = np.pi * (1 + 5 ** 0.5) * i
    return np.c_[r * np.cos(t), r * np.sin(t), z]


def sides(pts, nrm, pixel, seen, views=128, vote_vector=False):
    """Side normals from `views` orthographic views with square pixels of `pixel`."""
    vote = np.zeros((len(pts), 3)) if vote_vector else np.zeros(len(pts))
    for d in lattice(views):
        a = np.cross(d, [1, 0, 0] if abs(d[0]) < 0.9 else [0, 1, 0])
        a /= np.linalg.norm(a)
        b = np.cross(d, a)
        u = np.floor(pts @ a / pixel).astype(np.int64)
        v = np.floor(pts @ b / pixel).astype(np.int64)
        key = (u - u.min()) * (v.max() - v.min() + 1) + (v - v.min())
        depth = pts @ d
        order = np.argsort(key)
        ks, ds = key[order], depth[order]
        starts = np.r_[0, np.flatnonzero(np.diff(ks)) + 1]
        nearest = np.maximum.reduceat(ds, starts)
        cell = np.repeat(np.arange(len(starts)), np.diff(np.r_[starts, len(ks)]))
        vis = np.empty(len(pts), bool)
        vis[order] = ds >= nearest[cell] - seen
        if vote_vector:
            vote += np.where(vis[:, None], d[None, :], 0.0)
        else:
            vote += np.where(vis, nrm @ d, 0.0)
    if vote_vector:
        return vote / np.maximum(np.linalg.norm(vote, axis=1, keepdims=True), 1e-30)
    return nrm * np.where(vote >= 0, 1.0, -1.0)[:, None]


def spacing(case):
    return case.radius * np.sqrt(np.pi / 30)  # a disk of 30 points


def agree(tmp):
    print("cell            " + " ".join(f"px{p:g}/d{s:g}" for p in (1, 2, 3) for s in (1, 2, 3)))
    for spec in ("casting:0.02", "casting:0.01", "duck:0.02", "chair:0.02", "camel:0.03"):
        name, nf = spec.split(":")
        case = H.real_case(f"punet-mc5k/{name}.xyz", float(nf), tmp)
        nrm = pca_normals(case.noisy, case.radius)
        row = []
        for p in (1, 2, 3):
            for s in (1, 2, 3):
                o = sides(case.noisy, nrm, p * spacing(case), s * case.noise_std)
                row.append(np.mean(np.einsum("ij,ij->i", o, case.normals) > 0))
        print(f"{case.name:15s} " + " ".join(f"{v:9.3f}" for v in row), flush=True)


def run(cli, path, tmp, extra=(), env=None):
    out = os.path.join(tmp, "out.xyz")
    res = subprocess.run([cli, "--json", "denoise", path, "-o", out, "--threads", "2", *extra],
                         capture_output=True, text=True, check=True, env=env)
    return H.read_xyz(out)[:, :3], json.loads(res.stdout)


def cells(tmp, argv):
    screen, argv = argv[0], argv[1:]
    opts = {"--pixel": 0.81, "--seen": 0.6, "--seen-noise": None}
    vote_vector = "--vote-vector" in argv
    argv = [a for a in argv if a != "--vote-vector"]
    while argv and argv[0] in opts:
        opts[argv[0]], argv = float(argv[1]), argv[2:]
    folder = os.path.join(H.DATA, "punet-mc5k")
    specs = argv or [f"{f[:-4]}:{nf}" for f in sorted(os.listdir(folder)) if f.endswith(".xyz")
                     for nf in (0.01, 0.02, 0.03)]
    ref = L.bilateral_ref()
    env = dict(os.environ, SF_SCREEN_SIDES="1")
    print("cell               agree   bare  sides  (ratio to the bilateral)")
    bare_all, on_all = [], []
    for spec in specs:
        name, nf = spec.split(":")
        case = H.real_case(f"punet-mc5k/{name}.xyz", float(nf), tmp)
        seen = (opts["--seen-noise"] * case.noise_std if opts["--seen-noise"] is not None
                else opts["--seen"] * case.radius)
        o = sides(case.noisy, pca_normals(case.noisy, case.radius),
                  opts["--pixel"] * case.radius, seen, vote_vector=vote_vector)
        share = np.mean(np.einsum("ij,ij->i", o, case.normals) > 0)
        path = os.path.join(tmp, case.name + ".sides.xyz")
        H.write_xyz(path, case.noisy, o)
        bare, _ = run(L.CLI, case.paths["xyz"], tmp, ["--visibility-sides", "0"])
        pts, _ = run(screen, path, tmp, env=env)
        b = ref[case.name]
        bare_all.append(case.metrics(bare)["surf"] / b)
        on_all.append(case.metrics(pts)["surf"] / b)
        print(f"{case.name:18s} {share:6.3f} {bare_all[-1]:6.3f} {on_all[-1]:6.3f}", flush=True)
    a, s = np.array(bare_all), np.array(on_all)
    print(f"geometric mean {np.exp(np.log(a).mean()):.4f} -> {np.exp(np.log(s).mean()):.4f}; "
          f"cells won {(a < 1).sum()} -> {(s < 1).sum()}; worse by over 0.5 %: "
          f"{(s > 1.005 * a).sum()}, at most x {(s / a).max():.3f}")


def main(argv):
    if not argv or argv[0] not in ("agree", "cells"):
        sys.exit(__doc__)
    with tempfile.TemporaryDirectory() as tmp:
        if argv[0] == "agree":
            agree(tmp)
        else:
            cells(tmp, argv[1:])


if __name__ == "__main__":
    main(sys.argv[1:])
