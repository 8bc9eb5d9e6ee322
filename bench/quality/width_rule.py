#!/usr/bin/python3
# width_rule.py: should the bilateral base's width factor follow the radius over the noise?
"""Usage (from the repository root, after building build/simfilter and running the
punet-bsn-forced experiment of RESULTS.md's commands):
  /usr/bin/python3 bench/quality/width_rule.py

Reads the denoise rows of punet-bsn-forced (the bilateral base forced on all 60 PU-Net 5k cells,
base_sigma_n_scale swept) and the better bilateral of punet-defaults from results.csv, and, per
cell, the library's noise estimate and the k = 30 radius (`simfilter info --json` on the noisy
cloud the harness writes). Prints each cell's ratio to the bilateral per scale, its best scale
against r / estimate, then what rules would give, each cell's ratio interpolated between the
swept scales: a constant, a power law c x (r / estimate)^-a (best c, a on a grid) and a ramp
from `hi` at r / estimate <= x1 to `lo` at >= x0. The rules are clamped to the swept range."""
import csv
import json
import os
import subprocess
import tempfile

import numpy as np

import harness as H

CLI = os.path.join(H.REPO, "build", "simfilter")


def curves():
    rows = list(csv.DictReader(open(os.path.join(H.HERE, "results.csv"), newline="")))
    bil, cur = {}, {}
    for r in rows:
        if r["exp"] == "punet-defaults" and r["filter"] == "bilateral":
            bil[r["case"]] = min(bil.get(r["case"], np.inf), float(r["surf"]))
    for r in rows:
        if r["exp"] == "punet-bsn-forced" and r["filter"] == "denoise":
            kv = dict(p.split("=") for p in r["params"].split())
            cur.setdefault(r["case"], {})[float(kv["base_sigma_n_scale"])] = float(r["surf"])
    return {c: (np.array(sorted(v)), np.array([v[f] / bil[c] for f in sorted(v)]))
            for c, v in cur.items() if c in bil}


def radius_over_estimate(tmp):
    out = {}
    folder = os.path.join(H.DATA, "punet-mc5k")
    for f in sorted(os.listdir(folder)):
        if f.endswith(".xyz"):
            for nf in (0.01, 0.02, 0.03):
                case = H.real_case("punet-mc5k/" + f, nf, tmp)
                info = json.loads(subprocess.run([CLI, "--json", "info", case.paths["xyz"]],
                                                 check=True, capture_output=True,
                                                 text=True).stdout)
                out[case.name] = (info["radius_k30"] / info["noise"], info["noise"] / case.noise_std)
    return out


def score(cells, rule):
    v = np.array([np.interp(np.clip(rule(x), f[0], f[-1]), f, y) for f, y, x in cells])
    return int((v < 1).sum()), float(np.exp(np.log(v).mean())), float(v.max())


def main():
    cur = curves()
    if not cur:
        print("no punet-bsn-forced rows in results.csv: run that experiment first")
        return 1
    with tempfile.TemporaryDirectory() as tmp:
        rest = radius_over_estimate(tmp)
    cells = []
    print("cell               r/est  est/true best  ratio per scale " +
          " ".join(f"{f:6g}" for f in next(iter(cur.values()))[0]))
    for name in sorted(cur, key=lambda c: rest[c][0]):
        f, y = cur[name]
        cells.append((f, y, rest[name][0]))
        print(f"{name:18s} {rest[name][0]:6.2f} {rest[name][1]:7.2f} {f[y.argmin()]:5g}  "
              f"{' ' * 16}" + " ".join(f"{v:6.3f}" for v in y))
    print("\nrule                                  won  geo-mean  worst")
    rules = [(f"constant {c:g}", lambda x, c=c: c) for c in (2.0, 2.25, 2.5)]
    best = None
    for c in np.arange(3.0, 14.01, 0.5):
        for a in np.arange(0.0, 1.001, 0.1):
            s = score(cells, lambda x, c=c, a=a: c * x ** -a)
            if best is None or s[1] < best[0][1]:
                best = (s, c, a)
    _, c, a = best
    rules.append((f"power {c:.1f} x (r/est)^-{a:.1f}", lambda x, c=c, a=a: c * x ** -a))
    for lo, x0, x1, hi in ((2.0, 4.0, 3.0, 3.5), (2.25, 4.0, 3.0, 3.5), (2.0, 4.5, 3.0, 3.5)):
        def ramp(x, lo=lo, x0=x0, x1=x1, hi=hi):
            return lo if x >= x0 else hi if x <= x1 else hi + (lo - hi) * (x - x1) / (x0 - x1)
        rules.append((f"ramp {hi:g} at <= {x1:g} to {lo:g} at >= {x0:g}", ramp))
    for label, rule in rules:
        won, geo, worst = score(cells, rule)
        print(f"{label:37s} {won:3d}  {geo:.4f}  {worst:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
