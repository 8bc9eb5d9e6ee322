#!/usr/bin/python3
# noise_estimators.py: automatic noise estimates against the true noise (PU-Net, synthetic shapes).
"""Usage (from the repository root, after building build/simfilter):
  /usr/bin/python3 bench/quality/noise_estimators.py          the 60 PU-Net cells
  /usr/bin/python3 bench/quality/noise_estimators.py synthetic  the 100k cube, cylinder, sphere,
                                                              plate at 0.1-1 % noise
  /usr/bin/python3 bench/quality/noise_estimators.py plane    the MCM and quadric estimates on a
                                                              noisy plane (their tables)
  /usr/bin/python3 bench/quality/noise_estimators.py clean    the fits' residual on the clean
                                                              PU-Net shapes (what geometry adds)

For each of the 60 PU-Net 5k cells (noise 1 / 2 / 3 % of the bounding-sphere radius), the
ratio of each estimate to the true noise's standard deviation:
  mcm      1.4826 x the median displacement of one MCM step at the k = 30 radius (what the
           bilateral base's first width was scaled from before `library`; later passes still
           scale that width as this estimate falls)
  mcm-corr the same corrected for the ball's truncation of the noise, by the plane's table
           (harness.MCM_PLANE_TABLE, printed by the `plane` mode)
  plane8, quad12, plane16, quad16, plane30, quad30
           the RMS residual of a plane or a quadric (height over the PCA frame) fitted to the
           8, 12, 16 or 30 nearest neighbours, divided by the degrees of freedom left; median
           over the points (smaller neighbourhoods hold less of the shape's curvature, creases
           and second sheets, and more sampling noise in each fit)
  library  the bilateral base's estimate in the library (quad16 read through the plane's
           table; the `noise` of `simfilter info`, at the k = 30 radius as the filter's)
and the ratio of the first to the last (mcm / library: above 1 where one MCM step moves the
points more than the noise), then base / library: the median displacement of the whole MCM base
(`simfilter smooth`, the default 8 steps) over the library estimate (noise alone moves a point
by 0.674 of its deviation, the half-normal median; above 1 the base removes shape, not only
noise: thin parts pulled together, features cut), and, last, each estimate's spread over the cells (largest ratio
over smallest). An estimate that the bilateral base could use without a per-cloud scale would
have a spread near 1. `synthetic`: the same columns on the 100k shapes.

`clean`: the same fits on each clean PU-Net shape (no noise added), over the 1 % cell's noise:
the part of an estimate that the shape's own geometry at the sampling scale contributes.

`plane`: a unit square of 20,000 points with Gaussian noise of standard deviation sigma, the
radius at k = 30; prints sigma / r, the median displacement m of one MCM step over r (interior
points), and 1.4826 m / sigma. Once the noise is a sizeable fraction of the ball, the ball cuts
the noise slab and its plane follows the centre point: the estimate reads low, and m / r peaks
near sigma / r = 0.39 (harness.MCM_PLANE_TABLE holds its rising branch). Then, for the quadric
fit over the 16 nearest: sigma / rho16 and quad16 / rho16 (rho16 the median distance to the
16th nearest point), the table of host/octree/noise_estimate.cpp, and quad16 / sigma."""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
from scipy.spatial import cKDTree

import harness as H

CLI = os.path.join(H.REPO, "build", "simfilter")


def fit_residual(pts, k, quadric):
    """Median over points of the dof-corrected RMS residual of a local height fit."""
    _, idx = cKDTree(pts).query(pts, k)
    _, res = H.height_fit(pts[idx], pts, quadric)
    return float(np.median(np.sqrt((res ** 2).sum(1) / (k - (6 if quadric else 3)))))


def plane_table():
    rng = np.random.default_rng(5)
    n = 20000
    quad = []
    print("sigma/r    m/r   1.4826 m/sigma")
    with tempfile.TemporaryDirectory() as tmp:
        for sig in (0.0005, 0.001, 0.002, 0.004, 0.006, 0.008, 0.01, 0.013, 0.016, 0.02, 0.025):
            xy = rng.uniform(0, 1, (n, 2))
            noisy = np.c_[xy, np.zeros(n)] + rng.normal(scale=sig, size=(n, 3))
            r = H.radius_for_k(noisy, 30)
            inp, out = os.path.join(tmp, "in.xyz"), os.path.join(tmp, "out.xyz")
            H.write_xyz(inp, noisy)
            H.run_one_mcm_step(CLI, inp, out, r)
            inner = np.all((xy > 2 * r) & (xy < 1 - 2 * r), axis=1)
            m = float(np.median(np.linalg.norm(H.read_xyz(out) - noisy, axis=1)[inner]))
            print(f"{sig / r:7.4f} {m / r:7.4f} {1.4826 * m / sig:8.3f}", flush=True)
            rho = float(np.median(cKDTree(noisy).query(noisy, 16)[0][:, -1]))
            quad.append((sig, rho, fit_residual(noisy, 16, True)))
    print("sigma/rho16  quad16/rho16  quad16/sigma")
    for sig, rho, e in quad:
        print(f"{sig / rho:9.4f} {e / rho:12.4f} {e / sig:12.3f}")
    return 0


def mcm_base_displacement(case, tmp):
    out = os.path.join(tmp, "base.xyz")
    subprocess.run([CLI, "smooth", case.paths["xyz"], "-o", out], check=True,
                   capture_output=True)
    return float(np.median(np.linalg.norm(H.read_xyz(out) - case.noisy, axis=1)))


def library_estimate(case):
    res = subprocess.run([CLI, "--json", "info", case.paths["xyz"]], check=True,
                         capture_output=True, text=True)
    return float(json.loads(res.stdout)["noise"])


FITS = ((8, False), (12, True), (16, False), (16, True), (30, False), (30, True))


def clean_floor():
    folder = os.path.join(H.DATA, "punet-mc5k")
    print("shape           " + " ".join(f"{'plane' if not q else 'quad'}{k:<3d}" for k, q in FITS)
          + "  (clean residual / the 1 % noise)")
    with tempfile.TemporaryDirectory() as tmp:
        for f in sorted(os.listdir(folder)):
            if f.endswith(".xyz"):
                case = H.real_case("punet-mc5k/" + f, 0.01, tmp)
                r = [fit_residual(case.clean, k, q) / case.noise_std for k, q in FITS]
                print(f"{f[:-4]:15s} " + " ".join(f"{x:8.2f}" for x in r), flush=True)
    return 0


def cases(which, tmp):
    """The 60 PU-Net cells, or the 100k synthetic shapes at 0.1-1 % of the diagonal."""
    if which == "synthetic":
        for shape in ("cube", "cylinder", "sphere", "plate"):
            for nf in (0.001, 0.0025, 0.005, 0.01):
                yield H.synthetic_case(shape, 100000, nf, tmp)
        return
    folder = os.path.join(H.DATA, "punet-mc5k")
    for f in sorted(os.listdir(folder)):
        if f.endswith(".xyz"):
            for nf in (0.01, 0.02, 0.03):
                yield H.real_case("punet-mc5k/" + f, nf, tmp)


def main():
    if sys.argv[1:] == ["plane"]:
        return plane_table()
    if sys.argv[1:] == ["clean"]:
        return clean_floor()
    which = "synthetic" if sys.argv[1:] == ["synthetic"] else "punet"
    names = ["mcm", "mcm-corr"] + [f"{'quad' if q else 'plane'}{k}" for k, q in FITS] + ["library"]
    print("cell                     " + " ".join(f"{n:>8s}" for n in names)
          + "  mcm/library  base/library")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for case in cases(which, tmp):
            m = H.mcm_noise_estimate(CLI, case)
            est = [m, H.corrected_mcm_noise(m, case.radius)]
            est += [fit_residual(case.noisy, k, quad) for k, quad in FITS]
            est.append(library_estimate(case))
            r = np.array(est) / case.noise_std
            rows.append(r)
            base = mcm_base_displacement(case, tmp) / est[-1]
            print(f"{case.name:24s} " + " ".join(f"{x:8.2f}" for x in r) + f"  {r[0] / r[-1]:8.3f}"
                  f"  {base:12.3f}", flush=True)
    rows = np.array(rows)
    print("spread (max / min)       " + " ".join(f"{x:8.2f}" for x in rows.max(0) / rows.min(0)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
