#!/usr/bin/python3
# step_spread.py: how one MCM step's displacements spread (90th percentile over the median).
"""Usage (from the repository root, after building build/simfilter):
  /usr/bin/python3 bench/quality/step_spread.py punet              the 20 PU-Net shapes, 1/2/3 %
  /usr/bin/python3 bench/quality/step_spread.py synthetic [--n N]  cube, cylinder, sphere, plate
  /usr/bin/python3 bench/quality/step_spread.py files FILE...      any clouds (automatic radius)

Runs `simfilter smooth --mcm-iterations 1` and prints, per cloud, the median displacement of
the step (relative to the radius where the case has one) and p90 / p50 of the displacements.
Pure noise on a flat part is half-normal (p90 / p50 = 2.44); a part thinner than the ball moves
its points by about half its thickness, which piles the displacements up away from 0 and lowers
the ratio (bench/quality/RESULTS.md, PU-Net section)."""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

import harness as H

CLI = os.path.join(H.REPO, "build", "simfilter")


def spread(d):
    d = d[np.isfinite(d) & (d > 0)]
    return float(np.median(d)), float(np.percentile(d, 90) / np.median(d))


def case_row(name, case, tmp):
    out = os.path.join(tmp, "step.xyz")
    H.run_one_mcm_step(CLI, case.paths["xyz"], out, case.radius)
    med, ratio = spread(np.linalg.norm(H.read_xyz(out) - case.noisy, axis=1))
    print(f"{name:24s} median/r {med / case.radius:.3f}  p90/p50 {ratio:.3f}", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("what", choices=["punet", "synthetic", "files"])
    ap.add_argument("files", nargs="*")
    ap.add_argument("--n", type=int, default=100000)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if args.what == "punet":
            folder = os.path.join(H.DATA, "punet-mc5k")
            for f in sorted(os.listdir(folder)):
                if f.endswith(".xyz"):
                    for nf in (0.01, 0.02, 0.03):
                        case_row(f"{f[:-4]}_n{nf * 100:g}", H.real_case("punet-mc5k/" + f, nf, tmp), tmp)
        elif args.what == "synthetic":
            for s in ("cube", "cylinder", "sphere", "plate"):
                for nf in (0.0025, 0.005, 0.01):
                    case = H.synthetic_case(s, args.n, nf, tmp)
                    case_row(case.name, case, tmp)
        else:
            for f in args.files:
                inp, out = os.path.join(tmp, "in.xyz"), os.path.join(tmp, "out.xyz")
                subprocess.run([CLI, "convert", f, inp], check=True, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
                H.run_one_mcm_step(CLI, inp, out)
                a, b = (np.loadtxt(p, usecols=(0, 1, 2), comments=("#", "x")) for p in (inp, out))
                med, ratio = spread(np.linalg.norm(a - b, axis=1))
                print(f"{os.path.basename(f):24s} median {med:.4g}  p90/p50 {ratio:.3f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
