#!/usr/bin/python3
# flipped_normals.py: input normals with some of their signs wrong, sides kept apart or not.
"""Usage (from the repository root, after building build/simfilter and running the PU-Net rows
of punet-defaults, whose bilateral figures are the reference):
  /usr/bin/python3 bench/quality/flipped_normals.py [SHARES]   (default 0,0.05,0.2,0.5)

For every PU-Net 5k cell: the noisy points with their true normals, a share of the normals'
signs flipped at random (seed 1234, the same points at every share), denoised at the defaults
with `--separate-sides 1` and `0`. Prints each cell's ratio to the better bilateral row, then
per share the geometric mean, the cells won and the mean `sides_agreement` of the report, the
reading that turns the sides off when the signs look random."""
import json
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

import numpy as np

import harness as H
import lost_cell as L


def one(args):
    rel, nf, shares, tmp = args
    case = H.real_case(rel, nf, os.path.join(H.REPO, "build", "quality"))
    base = np.loadtxt(case.paths["xyzn"], ndmin=2)
    ref = L.bilateral_ref()[case.name]
    flip = np.random.default_rng(1234).random(len(base))
    ratios, readings = [], []
    for share in shares:
        d = base.copy()
        d[flip < share, 3:] *= -1
        src = os.path.join(tmp, f"{case.name}.flip.xyz")
        np.savetxt(src, d, fmt="%.9g")
        for sides in (1, 0):
            out = os.path.join(tmp, f"{case.name}.out.xyz")
            res = subprocess.run([L.CLI, "-q", "--json", "denoise", src, "-o", out, "--threads",
                                  "1", "--separate-sides", str(sides)],
                                 capture_output=True, text=True, check=True)
            ratios.append(case.metrics(H.read_xyz(out))["surf"] / ref)
            if sides:
                readings.append(json.loads(res.stdout).get("sides_agreement", -1.0))
    return case.name, ratios, readings


def main():
    shares = [float(s) for s in (sys.argv[1] if len(sys.argv) > 1 else "0,0.05,0.2,0.5").split(",")]
    folder = os.path.join(H.DATA, "punet-mc5k")
    cells = [(f"punet-mc5k/{f}", nf) for f in sorted(os.listdir(folder)) if f.endswith(".xyz")
             for nf in (0.01, 0.02, 0.03)]
    with tempfile.TemporaryDirectory() as tmp:
        jobs = []
        for i, (rel, nf) in enumerate(cells):
            sub = os.path.join(tmp, str(i))
            os.makedirs(sub)
            jobs.append((rel, nf, shares, sub))
        with ThreadPoolExecutor(2) as ex:
            rows = list(ex.map(one, jobs))
    cols = [f"{s:g} {'on' if k == 0 else 'off'}" for s in shares for k in (0, 1)]
    print("cell " + " ".join(cols))
    for name, r, _ in rows:
        print(name, " ".join(f"{x:.3f}" for x in r))
    R = np.array([r for _, r, _ in rows])
    A = np.array([a for _, _, a in rows])
    print("\n| flipped share | sides on: geo-mean, cells won | sides off | sides_agreement (mean, min-max) |")
    print("|---|---|---|---|")
    for i, s in enumerate(shares):
        on, off = R[:, 2 * i], R[:, 2 * i + 1]
        g = lambda v: np.exp(np.log(v).mean())
        print(f"| {s:g} | {g(on):.4f}, {(on < 1).sum()}/60 | {g(off):.4f}, {(off < 1).sum()}/60 | "
              f"{A[:, i].mean():.3f}, {A[:, i].min():.3f}-{A[:, i].max():.3f} |")


if __name__ == "__main__":
    sys.exit(main())
