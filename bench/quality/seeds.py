#!/usr/bin/python3
# seeds.py: the Fig. 8 ratios at other sampling and noise seeds (default denoise against CGAL).
"""Usage (from the repository root; build/ configured with -DSIMFILTER_BENCH_PEERS=ON):
  /usr/bin/python3 bench/quality/seeds.py [--shapes cube,cylinder] [--seeds 11,12,13]
      [--n 100000] [--noise 0.005] [--angles 20,25,30,40] [--cli ...] [--peer ...]

The quality tables use one fixed seed per shape. This reruns the comparison of the issue's
targets on other seeds: default `denoise` against CGAL's bilateral at k = 30 (ground-truth
normal signs, 3 iterations, the sharpness angle with the lowest surface RMSE), and prints both
filters' surface / edge RMSE (1e-3 units) and the ratios, per seed and their mean."""
import argparse
import os
import sys
import tempfile

import numpy as np

import harness as H
import shapes as shp


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--shapes", default="cube,cylinder")
    ap.add_argument("--seeds", default="11,12,13")
    ap.add_argument("--n", type=int, default=100000)
    ap.add_argument("--noise", type=float, default=0.005, help="fraction of the bbox diagonal")
    ap.add_argument("--angles", default="20,25,30,40")
    ap.add_argument("--cli", default=os.path.join(H.REPO, "build", "simfilter"))
    ap.add_argument("--peer", default=os.path.join(H.REPO, "build", "bench", "quality", "cgal_peers"))
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.shapes.split(","):
            s = shp.SHAPES[name]
            ratios = []
            for seed in (int(v) for v in args.seeds.split(",")):
                clean, nrm = s.sample(args.n, seed)
                lo, hi = s.bbox()
                std = args.noise * float(np.linalg.norm(hi - lo))
                case = H.Case(f"{name}_s{seed}", clean, nrm, std, H.seed_of(name, args.n, seed),
                              shape=s, workdir=tmp)
                ours, _, _ = H.run_simfilter(args.cli, case, "denoise", {"backend": "auto"}, "seed")
                best = None
                for angle in (float(a) for a in args.angles.split(",")):
                    m, _, _ = H.run_cgal(args.peer, case, "bilateral", k=30, angle=angle, iters=3)
                    if best is None or m["surf"] < best[1]["surf"]:
                        best = (angle, m)
                r = (ours["surf"] / best[1]["surf"], ours["edge"] / best[1]["edge"])
                ratios.append(r)
                print(f"{name} seed {seed}: denoise {ours['surf'] * 1e3:.3f} / {ours['edge'] * 1e3:.3f}"
                      f"  CGAL bilateral k=30 (angle {best[0]:g}) {best[1]['surf'] * 1e3:.3f} /"
                      f" {best[1]['edge'] * 1e3:.3f}  ratio {r[0]:.3f} / {r[1]:.3f}", flush=True)
            mean = np.mean(ratios, axis=0)
            print(f"{name} mean ratio over {len(ratios)} seeds: {mean[0]:.3f} / {mean[1]:.3f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
