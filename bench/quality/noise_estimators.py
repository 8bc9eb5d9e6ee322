#!/usr/bin/python3
# noise_estimators.py: automatic noise estimates against the true noise on the PU-Net cells.
"""Usage (from the repository root, after building build/simfilter):
  /usr/bin/python3 bench/quality/noise_estimators.py

For each of the 60 PU-Net 5k cells (noise 1 / 2 / 3 % of the bounding-sphere radius), the
ratio of each estimate to the true noise's standard deviation:
  mcm      1.4826 x the median displacement of one MCM step at the k = 30 radius (what the
           bilateral base's automatic width is scaled from)
  plane16, quad16, plane30, quad30
           the RMS residual of a plane or a quadric (height over the PCA frame) fitted to the
           16 or 30 nearest neighbours, divided by the degrees of freedom left; median over the
           points
and, last, each estimate's spread over the cells (largest ratio over smallest). An estimate that
the bilateral base could use without a per-cloud scale would have a spread near 1."""
import os
import sys
import tempfile

import numpy as np
from scipy.spatial import cKDTree

import harness as H

CLI = os.path.join(H.REPO, "build", "simfilter")


def fit_residual(pts, k, quadric):
    """Median over points of the dof-corrected RMS residual of a local height fit."""
    _, idx = cKDTree(pts).query(pts, k)
    q = pts[idx]
    x = q - q.mean(1)[:, None]
    _, vec = np.linalg.eigh(np.einsum("nki,nkj->nij", x, x))
    n, t1, t2 = vec[:, :, 0], vec[:, :, 2], vec[:, :, 1]
    d = q - pts[:, None]
    u, v, h = (np.einsum("nki,ni->nk", d, a) for a in (t1, t2, n))
    cols = [np.ones_like(u), u, v] + ([u * u, u * v, v * v] if quadric else [])
    a = np.stack(cols, -1)
    coef = np.linalg.solve(np.einsum("nki,nkj->nij", a, a) + 1e-12 * np.eye(len(cols)),
                           np.einsum("nki,nk->ni", a, h))
    res = h - np.einsum("nki,ni->nk", a, coef)
    return float(np.median(np.sqrt((res ** 2).sum(1) / (k - len(cols)))))


def mcm_estimate(case, tmp):
    out = os.path.join(tmp, "step.xyz")
    H.run_one_mcm_step(CLI, case.paths["xyz"], out, case.radius)
    return 1.4826 * float(np.median(np.linalg.norm(H.read_xyz(out) - case.noisy, axis=1)))


def main():
    names = ["mcm", "plane16", "quad16", "plane30", "quad30"]
    print("cell                     " + " ".join(f"{n:>8s}" for n in names))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = os.path.join(H.DATA, "punet-mc5k")
        for f in sorted(os.listdir(folder)):
            if not f.endswith(".xyz"):
                continue
            for nf in (0.01, 0.02, 0.03):
                case = H.real_case("punet-mc5k/" + f, nf, tmp)
                est = [mcm_estimate(case, tmp)]
                est += [fit_residual(case.noisy, k, quad) for k in (16, 30) for quad in (False, True)]
                r = np.array(est) / case.noise_std
                rows.append(r)
                print(f"{case.name:24s} " + " ".join(f"{x:8.2f}" for x in r), flush=True)
    rows = np.array(rows)
    print("spread (max / min)       " + " ".join(f"{x:8.2f}" for x in rows.max(0) / rows.min(0)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
