#!/usr/bin/python3
# cv_width.py: can a held-out part of the cloud choose the smooth base and its width?
"""Usage (from the repository root, after building build/simfilter):
  /usr/bin/python3 bench/quality/cv_width.py [--holdout F] [--repeats R] [--mode-width W]
                                             [--mode-k K] [SHAPE ...]
                                             (default: all 20 PU-Net shapes)

For each PU-Net 5k cell (noise 1 / 2 / 3 % of the bounding-sphere radius) the candidates are
the MCM base and the bilateral base at f x the library's noise estimate (`simfilter info`), f in
FACTORS. The cloud is split at random (seed 1) into A and B (A keeps the input order). Each
candidate denoises the whole cloud (its true RMSE against the clean shape, over the best
`bilateral` of punet-defaults, is what a choice would give) and A alone at the whole cloud's
automatic radius. With --holdout F, B is that fraction of the points (default 0.5, the halves); with
--repeats R, R disjoint B's are held out in turn (F = 0.25, R = 4: every point once) and the
losses summed. A loss then scores A's output against the noisy B, which A never saw:
  near   B's points against the tangent plane of their nearest output point
  tang   the same, with the nearest point chosen by tangential distance among the 8 nearest
  bfit   each output point against a quadric fitted to its 24 nearest points of B
  mode   each output point against a quadric over its nearest points of B (--mode-k, 40), in
         the output's own frame, refitted with Gaussian weights on the residual (--mode-width
         x the noise estimate, 0.25) from the output point's height: it settles on B's
         nearest sheet instead of averaging two
  oquad  B's points against a quadric fitted to their 10 nearest output points (the output's
         own surface at b: the height under b of the fit, in the fit's PCA frame)
  A-true A's output against the clean shape (needs the ground truth: the best a loss could do)
Per cell it prints each candidate's true ratio, which candidate each loss picks, and the
default's ratio; at the end, per loss: cells won (ratio < 1), geometric mean, worst cell, over
all cells and then per noise level."""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
from scipy.spatial import cKDTree

import harness as H

CLI = os.path.join(H.REPO, "build", "simfilter")
FACTORS = (0.5, 0.7, 1.0, 1.4, 2.0, 2.8)
LOSSES = ("near", "tang", "bfit", "mode", "oquad", "A-true")


def denoise(inp, out, args):
    res = subprocess.run([CLI, "--json", "denoise", inp, "-o", out, "--threads", "2"] + args,
                         check=True, capture_output=True, text=True)
    return H.read_xyz(out), json.loads(res.stdout)


def pca_normals(pts, k=8):
    _, idx = cKDTree(pts).query(pts, k)
    x = pts[idx] - pts[idx].mean(1)[:, None]
    return np.linalg.eigh(np.einsum("nki,nkj->nij", x, x))[1][:, :, 0]


def loss_near(b, out):
    _, j = cKDTree(out).query(b)
    h = np.einsum("ni,ni->n", b - out[j], pca_normals(out)[j])
    return float(np.mean(h * h))


def loss_tang(b, out, k=8):
    _, cand = cKDTree(out).query(b, k)
    d = b[:, None] - out[cand]
    n = pca_normals(out)[cand]
    h = np.einsum("nki,nki->nk", d, n)
    j = np.argmin(np.einsum("nki,nki->nk", d, d) - h * h, 1)
    hh = h[np.arange(len(b)), j]
    return float(np.mean(hh * hh))


def loss_bfit(b, out, k=24):
    _, idx = cKDTree(b).query(out, k)
    coef, _ = H.height_fit(b[idx], out)
    return float(np.mean(coef[:, 0] ** 2))  # the fit's height under the output point


def loss_mode(b, out, width, k, iters=8):
    """Each output point against the nearest sheet of B under it: a quadric over its k nearest
    points of B, in the output's own frame (independent of B's noise), refitted with Gaussian
    weights on the residual (width) from the output point's height, so that it settles on the
    nearest sheet instead of averaging two."""
    nrm = pca_normals(out)
    _, idx = cKDTree(b).query(out, k)
    d = b[idx] - out[:, None]
    t1 = np.cross(nrm, np.where(np.abs(nrm[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]]))
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(nrm, t1)
    u, v, h = (np.einsum("nki,ni->nk", d, a) for a in (t1, t2, nrm))
    a = H.quadric_design(u, v)
    coef = np.zeros((len(out), 6))
    for _ in range(iters):
        res = h - np.einsum("nki,ni->nk", a, coef)
        w = np.exp(-0.5 * (res / width) ** 2) + 1e-12
        aw = a * w[..., None]
        coef = np.linalg.solve(np.einsum("nki,nkj->nij", aw, a) + 1e-9 * np.eye(6),
                               np.einsum("nki,nk->ni", aw, h))
    return float(np.mean(coef[:, 0] ** 2))


def loss_oquad(b, out, k=10):
    _, idx = cKDTree(out).query(b, k)
    coef, _ = H.height_fit(out[idx], b)
    return float(np.mean(coef[:, 0] ** 2))  # the fit's height under b


def best_bilateral():
    best = {}
    with open(os.path.join(H.HERE, "results.csv"), newline="") as f:
        for r in csv.DictReader(f):
            if r["exp"] == "punet-defaults" and r["filter"] == "bilateral":
                best[r["case"]] = min(best.get(r["case"], np.inf), float(r["surf"]))
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--holdout", type=float, default=0.5)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--mode-width", type=float, default=0.25)
    ap.add_argument("--mode-k", type=int, default=40)
    ap.add_argument("shapes", nargs="*")
    opt = ap.parse_args()
    if not (0 < opt.holdout < 1) or opt.repeats < 1 or opt.holdout * opt.repeats > 1:
        ap.error("need 0 < holdout < 1, repeats >= 1, holdout x repeats <= 1")
    folder = os.path.join(H.DATA, "punet-mc5k")
    names = opt.shapes or sorted(f[:-4] for f in os.listdir(folder) if f.endswith(".xyz"))
    bil = best_bilateral()
    picks = {k: [] for k in LOSSES + ("default", "oracle")}
    level = []  # each cell's noise, % of the bounding-sphere radius
    labels = ["mcm"] + [f"b{f:g}" for f in FACTORS]
    print("cell               true ratio per candidate: " + " ".join(f"{x:>6s}" for x in labels))
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "out.xyz")
        part = os.path.join(tmp, "a.xyz")
        for name in names:
            for nf in (0.01, 0.02, 0.03):
                case = H.real_case(f"punet-mc5k/{name}.xyz", nf, tmp)
                ref = bil[case.name]
                info = subprocess.run([CLI, "--json", "info", case.paths["xyz"]], check=True,
                                      capture_output=True, text=True)
                est = float(json.loads(info.stdout)["noise"])
                pts, rep = denoise(case.paths["xyz"], out, [])
                default = case.metrics(pts)["surf"] / ref
                n = len(case.noisy)
                perm = np.random.default_rng(1).permutation(n)
                m = n - n // 2 if opt.holdout == 0.5 else int(round(opt.holdout * n))
                # holdout 0.5, one repeat: B = the second half of the permutation
                folds = [perm[n - m:]] if opt.repeats == 1 else \
                    [perm[r * m:(r + 1) * m] for r in range(opt.repeats)]
                radius = ["--radius", repr(rep["radius"])]
                cands = [["--base", "mcm"]] + [["--base", "bilateral", "--base-sigma-n",
                                                 repr(f * est)] for f in FACTORS]
                true, loss = [], {k: [] for k in LOSSES}
                for args in cands:
                    whole = denoise(case.paths["xyz"], out, args)[0]
                    true.append(case.metrics(whole)["surf"] / ref)
                    score = dict.fromkeys(LOSSES, 0.0)
                    for ib in folds:
                        keep = np.ones(n, bool)
                        keep[ib] = False
                        H.write_xyz(part, case.noisy[keep])
                        a_out = denoise(part, out, args + radius)[0]
                        b = case.noisy[ib]
                        score["near"] += loss_near(b, a_out)
                        score["tang"] += loss_tang(b, a_out)
                        score["bfit"] += loss_bfit(b, a_out)
                        score["mode"] += loss_mode(b, a_out, opt.mode_width * est, opt.mode_k)
                        score["oquad"] += loss_oquad(b, a_out)
                        score["A-true"] += float(np.mean(case.distance(a_out) ** 2))
                    for k in LOSSES:
                        loss[k].append(score[k])
                chosen = {k: int(np.argmin(v)) for k, v in loss.items()}
                for k, i in chosen.items():
                    picks[k].append(true[i])
                picks["default"].append(default)
                level.append(round(100 * nf))
                picks["oracle"].append(min(true))
                print(f"{case.name:18s} " + " ".join(f"{t:6.3f}" for t in true) + " | picks: " +
                      " ".join(f"{k} {labels[i]}" for k, i in chosen.items()) +
                      f" | default {default:.3f}", flush=True)
    level = np.array(level)
    for title, sel in [("all cells", level > 0)] + [(f"noise {x} %", level == x) for x in (1, 2, 3)]:
        print(f"{title}\nchoice     cells won  geo-mean  worst")
        for k, v in picks.items():
            v = np.array(v)[sel]
            print(f"{k:10s} {int((v < 1).sum()):3d}/{len(v):<3d}    {np.exp(np.log(v).mean()):.3f}  "
                  f"{v.max():.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
