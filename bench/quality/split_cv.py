#!/usr/bin/python3
# split_cv.py: can a held-out half of the cloud tell where the third pass pays? (screen, lost)
"""Usage (from the repository root, after building build/simfilter):
  /usr/bin/python3 bench/quality/split_cv.py

For every PU-Net 5k cell that takes the third pass at the defaults: the noisy cloud split in two
random halves A and B (fixed seed 12345); A denoised at the full cloud's radius with two passes
(`--noisy-extra-pass 0`) and with three (`--passes 3`); the mean squared distance of B's points
to the plane of their 10 nearest denoised A points. B's noise is independent of A's output, so
the distance is the noise variance plus A's error (and the plane fit's), and the lower of the
two would pick the pass count without ground truth. Printed beside the full cloud's surface
RMSE after two and three passes, and whether the pick agrees."""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
from scipy.spatial import cKDTree

import harness as H
import lost_cell as L


def denoise(path, out, args):
    res = subprocess.run([L.CLI, "-q", "--json", "denoise", path, "-o", out, "--threads", "2"]
                         + args, capture_output=True, text=True, check=True)
    return json.loads(res.stdout)


def plane_d2(b, a, k=10):
    """Squared distance of each point of b to the PCA plane of its k nearest points of a."""
    _, idx = cKDTree(a).query(b, k)
    nb = a[idx]
    c = nb.mean(1)
    x = nb - c[:, None, :]
    n = np.linalg.eigh(np.einsum("nki,nkj->nij", x, x))[1][:, :, 0]
    return np.einsum("ni,ni->n", b - c, n) ** 2


def main():
    tmp = tempfile.mkdtemp(prefix="split_cv_")
    agree = total = 0
    print("cell              2 passes  3 passes (surface RMSE x 1e-3)  held-out d2 x 1e-6: "
          "2 passes  3 passes  ratio  pick")
    for case in L.cells(tmp):
        p2, _ = L.run(case, ["--noisy-extra-pass", "0"], tmp)
        p3, rep = L.run(case, [], tmp)
        if rep["passes"] < 3:
            continue
        e2, e3 = case.metrics(p2)["surf"], case.metrics(p3)["surf"]
        perm = np.random.default_rng(12345).permutation(len(case.noisy))
        a, b = case.noisy[perm[::2]], case.noisy[perm[1::2]]
        pa, out = os.path.join(tmp, case.name + ".A.xyz"), os.path.join(tmp, "out.xyz")
        H.write_xyz(pa, a)
        radius = ["--radius", "%.9g" % rep["radius"]]
        denoise(pa, out, radius + ["--noisy-extra-pass", "0"])
        c2 = plane_d2(b, H.read_xyz(out)).mean()
        denoise(pa, out, radius + ["--passes", "3"])
        c3 = plane_d2(b, H.read_xyz(out)).mean()
        ok = (c3 < c2) == (e3 < e2)
        agree += ok
        total += 1
        print(f"{case.name:16s} {e2 * 1e3:9.3f} {e3 * 1e3:9.3f} {'':24s} {c2 * 1e6:9.3f} "
              f"{c3 * 1e6:9.3f} {c3 / c2:6.3f}  {'agrees' if ok else 'WRONG'}", flush=True)
    print(f"picks that agree with the ground truth: {agree} of {total}")


if __name__ == "__main__":
    main()
