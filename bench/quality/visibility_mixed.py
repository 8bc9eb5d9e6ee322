#!/usr/bin/python3
# visibility_mixed.py: an open ground plane beside a closed PU-Net shape, with the sides read from
# visibility and without.
"""Usage (from the repository root, after building build/simfilter):
  /usr/bin/python3 bench/quality/visibility_mixed.py

Each case: a PU-Net shape with its noise (harness.real_case) and a flat plane under it, 1.5 x
its footprint, 0.1 x its largest extent below it, holding `share` x as many points with the same
noise. denoise runs with --visibility-sides 1 and 0 (base Auto, or bilateral where named); the
shape's surface RMSE (its own metric) and the plane's RMS height error are printed, x 1e-3,
with the cloud's visibility reading and the base."""
import json
import os
import subprocess
import tempfile

import numpy as np

import harness as H

CLI = os.path.join(H.REPO, "build", "simfilter")
CASES = [("camel", 0.03, 0.5, "auto"), ("elk", 0.03, 0.5, "auto"),
         ("casting", 0.02, 1.0, "bilateral"), ("casting", 0.01, 1.0, "auto"),
         ("casting", 0.03, 1.0, "auto"), ("duck", 0.03, 1.0, "auto")]


def main():
    print("case                     base       shape off / on   plane off / on   reading")
    with tempfile.TemporaryDirectory() as tmp:
        for name, nf, share, base in CASES:
            case = H.real_case(f"punet-mc5k/{name}.xyz", nf, tmp)
            clean = case.clean
            rng = np.random.default_rng(5)
            lo, hi = clean.min(0), clean.max(0)
            m = int(share * len(clean))
            ext, c = (hi - lo) * 1.5, (hi + lo) / 2
            plane = np.c_[c[0] + (rng.random(m) - 0.5) * ext[0],
                          c[1] + (rng.random(m) - 0.5) * ext[1],
                          np.full(m, lo[2] - 0.1 * (hi - lo).max())]
            noisy = np.r_[case.noisy, plane + rng.normal(0, case.noise_std, plane.shape)]
            path, out = os.path.join(tmp, "mixed.xyz"), os.path.join(tmp, "out.xyz")
            H.write_xyz(path, noisy)
            res = {}
            for v in (0, 1):
                r = subprocess.run([CLI, "--json", "denoise", path, "-o", out, "--base", base,
                                    "--visibility-sides", str(v)],
                                   capture_output=True, text=True, check=True)
                rep = json.loads(r.stdout)
                o = H.read_xyz(out)[:, :3]
                shape = case.metrics(o[:len(clean)])["surf"]
                flat = float(np.sqrt(np.mean((o[len(clean):, 2] - plane[:, 2]) ** 2)))
                res[v] = (shape, flat, rep.get("visibility", -1.0), rep["base"])
            print(f"{name} {nf:g} + {share:g} plane  {res[1][3]:9s} "
                  f"{1e3 * res[0][0]:7.2f} / {1e3 * res[1][0]:6.2f}  "
                  f"{1e3 * res[0][1]:7.2f} / {1e3 * res[1][1]:6.2f}  {res[1][2]:.3f}", flush=True)


if __name__ == "__main__":
    main()
