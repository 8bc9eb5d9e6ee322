#!/usr/bin/python3
# featureless.py: feature_share (the featureless test) read on the bench clouds.
"""Usage (from the repository root, after building build/simfilter):
  /usr/bin/python3 bench/quality/featureless.py

`simfilter info --json` on each noisy cloud (the k = 30 radius, as denoise's automatic one)
gives `feature_share`: over at most 5,000 balls of 3 radii, the share whose quadric height fit
leaves a residual above 1.15 x the median. denoise widens its similarity width
(featureless_sigma_scale) on a cloud reading below featureless_share (0.005). Printed for the
100k and 30k synthetic shapes at 0.25 / 0.5 / 1 % noise, the PCPNet 100k shapes and the 60
PU-Net 5k cells, with the lowest reading of each group."""
import json
import os
import subprocess
import sys
import tempfile

import harness as H

CLI = os.path.join(H.REPO, "build", "simfilter")


def share(path):
    out = subprocess.run([CLI, "--json", "info", path], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)["feature_share"]


def main():
    groups = {}
    with tempfile.TemporaryDirectory() as tmp:
        def show(group, name, path):
            v = share(path)
            groups.setdefault(group, []).append((v, name))
            print(f"{group:8s} {name:24s} {v:8.4f}", flush=True)

        for n in (100000, 30000):
            for shape in ("cube", "cylinder", "sphere", "plate"):
                for nf in (0.0025, 0.005, 0.01):
                    case = H.synthetic_case(shape, n, nf, tmp)
                    show("sphere" if shape == "sphere" else "shapes", case.name, case.paths["xyz"])
        for rel in ("cube100k", "fandisk100k", "armadillo100k"):
            for nf in (0.01, 0.02, 0.03):
                case = H.real_case(f"boulch-pcpnet-shapes/{rel}.xyz", nf, tmp)
                show("pcpnet", case.name, case.paths["xyz"])
        folder = os.path.join(H.DATA, "punet-mc5k")
        for name in sorted(f[:-4] for f in os.listdir(folder) if f.endswith(".xyz")):
            for nf in (0.01, 0.02, 0.03):
                case = H.real_case(f"punet-mc5k/{name}.xyz", nf, tmp)
                show("punet", case.name, case.paths["xyz"])
    for g, rows in groups.items():
        lo, hi = min(rows), max(rows)
        print(f"{g}: {len(rows)} clouds, lowest {lo[0]:.4f} ({lo[1]}), highest {hi[0]:.4f} ({hi[1]})")


if __name__ == "__main__":
    sys.exit(main())
