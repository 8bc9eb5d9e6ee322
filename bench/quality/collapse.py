#!/usr/bin/python3
# collapse.py: how far the MCM base moves the points against the noise, on the bench clouds.
"""Usage (from the repository root, after building build/simfilter):
  /usr/bin/python3 bench/quality/collapse.py

For each cloud: the median distance from a point to its MCM base (`simfilter smooth`, 8 steps
at the k = 30 radius) over the input's noise estimate (`simfilter info`'s `noise`), and the MCM
steps that a one-pass `denoise --mcm-collapse 0` keeps (8: the cloud runs on the MCM base; 0:
MCM stopped early and the bilateral base ran, so the ratio plays no part there). Noise alone
moves a point by 0.674 of its deviation at the median; DenoiseParams::mcm_collapse (1.25) is
the ratio above which the MCM base is taken to remove shape. Clouds: the 100k synthetic shapes
at 0.05-1 % noise, PCPNet 100k at 1-3 %, and the PU-Net chair and five others at 1-3 %."""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

import harness as H

CLI = os.path.join(H.REPO, "build", "simfilter")


def reading(case, tmp):
    run = lambda *a: subprocess.run([CLI, *a], check=True, capture_output=True, text=True).stdout
    base, out = os.path.join(tmp, "base.xyz"), os.path.join(tmp, "out.xyz")
    run("smooth", case.paths["xyz"], "-o", base)
    moved = float(np.median(np.linalg.norm(H.read_xyz(base) - case.noisy, axis=1)))
    noise = json.loads(run("--json", "info", case.paths["xyz"]))["noise"]
    rep = json.loads(run("--json", "denoise", case.paths["xyz"], "-o", out, "--passes", "1",
                         "--mcm-collapse", "0"))
    return moved / noise, rep["mcm_steps"]


def main():
    print("cloud                 base / noise  MCM steps")
    with tempfile.TemporaryDirectory() as tmp:
        cases = [H.synthetic_case(s, 100000, nf, tmp) for s in ("cube", "cylinder", "sphere", "plate")
                 for nf in (0.0005, 0.001, 0.0025, 0.005, 0.01)]
        cases += [H.real_case(f"boulch-pcpnet-shapes/{s}.xyz", nf, tmp)
                  for s in ("cube100k", "fandisk100k", "armadillo100k") for nf in (0.01, 0.02, 0.03)]
        cases += [H.real_case(f"punet-mc5k/{s}.xyz", nf, tmp)
                  for s in ("chair", "duck", "eight", "moai", "camel", "cow") for nf in (0.01, 0.02, 0.03)]
        for case in cases:
            ratio, steps = reading(case, tmp)
            print(f"{case.name:22s} {ratio:10.3f}   {steps}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
