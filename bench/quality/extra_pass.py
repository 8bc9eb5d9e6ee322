#!/usr/bin/python3
# extra_pass.py: where a third pass pays on PU-Net 5k, read against the noise estimate / radius.
"""Usage (from the repository root, after building build/simfilter and running the PU-Net rows
named below; the bilateral reference is punet-defaults, the CGAL rows punet-cgal and
punet-cgal-mst):
  /usr/bin/python3 bench/quality/extra_pass.py cells    per cell: noise estimate / radius, base,
                                                      and the ratio of 3 to 2 passes
                                                      (punet-peerknobs passes=3 against
                                                      punet-sigma35, both at sigma_scale_bilateral
                                                      0.35)
  /usr/bin/python3 bench/quality/extra_pass.py rule     the rule "one pass more on the bilateral
                                                      base above t x the radius" for several t,
                                                      composed from the 2- and 3-pass rows of
                                                      punet-extrapass-screen at each first-pass
                                                      factor (cells won, geometric-mean ratio,
                                                      per noise level, against our bilateral and
                                                      CGAL's; cells worse than the noisy input)

The readings (noise, radius, base) come from each cell's `denoise --json` report with
`--noisy-extra-pass 0`; they do not depend on the pass count."""
import csv
import json
import math
import os
import subprocess
import sys
import tempfile

import harness as H
import punet_summary as P

CLI = os.path.join(H.REPO, "build", "simfilter")


def readings(tmp):
    """case -> (noise estimate / radius, base) from the report of a default run."""
    out = {}
    folder = os.path.join(H.DATA, "punet-mc5k")
    for name in sorted(f[:-4] for f in os.listdir(folder) if f.endswith(".xyz")):
        for nf in (0.01, 0.02, 0.03):
            case = H.real_case(f"punet-mc5k/{name}.xyz", nf, tmp)
            res = subprocess.run([CLI, "--json", "denoise", case.paths["xyz"], "-o",
                                  os.path.join(tmp, "out.xyz"), "--threads", "2",
                                  "--noisy-extra-pass", "0"],
                                 capture_output=True, text=True, check=True)
            rep = json.loads(res.stdout)
            out[case.name] = (rep["noise"] / rep["radius"], rep["base"])
    return out


def surf(rows, keep):
    return {c: float(r["surf"]) for c, r in P.best_by_case(rows, keep).items()}


def score(res, refs, noisy):
    """One line: cells won and geometric mean against each reference, worse than noisy."""
    parts = []
    for name, ref in refs:
        cs = [c for c in res if c in ref]
        won = sum(res[c] < ref[c] for c in cs)
        geo = math.exp(sum(math.log(res[c] / ref[c]) for c in cs) / len(cs))
        part = f"{won}/{len(cs)} {geo:.3f}"
        if name == "bilateral":
            lv = []
            for lvl in ("n1r", "n2r", "n3r"):
                cl = [c for c in cs if c.endswith(lvl)]
                lv.append(f"{math.exp(sum(math.log(res[c] / ref[c]) for c in cl) / len(cl)):.3f}")
            part += " (" + " / ".join(lv) + ")"
        parts.append(part)
    parts.append(str(sum(res[c] > noisy[c] for c in res)))
    return parts


def main():
    what = sys.argv[1] if len(sys.argv) > 1 else "rule"
    rows = list(csv.DictReader(open(P.CSV, newline="")))
    with tempfile.TemporaryDirectory() as tmp:
        rd = readings(tmp)
    if what == "cells":
        two = surf(rows, lambda r: r["exp"] == "punet-sigma35" and r["filter"] == "denoise")
        three = surf(rows, lambda r: r["exp"] == "punet-peerknobs" and r["params"] == "passes=3")
        print("| cell | noise / radius | base | 3 passes / 2 passes |\n|---|---|---|---|")
        for c in sorted(two, key=lambda c: rd[c][0]):
            print(f"| {c} | {rd[c][0]:.3f} | {rd[c][1]} | {three[c] / two[c]:.3f} |")
        return 0
    bil = surf(rows, lambda r: r["exp"] == "punet-defaults" and r["filter"] == "bilateral")
    noisy = surf(rows, lambda r: r["exp"] == "punet-defaults" and r["filter"] == "noisy")
    gt = surf(rows, lambda r: r["exp"] == "punet-cgal" and r["filter"] == "cgal-bilat")
    mst = surf(rows, lambda r: r["exp"] == "punet-cgal-mst" and r["filter"] == "cgal-bilat")
    refs = [("bilateral", bil), ("cgal true normals", gt), ("cgal mst", mst)]
    print("| first-pass factor | passes | cells won, geo-mean vs our bilateral (1 / 2 / 3 %) | "
          "vs CGAL bilateral, true normals | vs CGAL bilateral, MST normals | worse than noisy |")
    print("|---|---|---|---|---|---|")
    for factor in ("0.25", "0.3"):
        def run(p, f=factor):
            return surf(rows, lambda r: r["exp"] == "punet-extrapass-screen" and r["params"] == p
                        and f"--sigma-scale-bilateral {f} " in r["cmd"] + " ")
        p2, p3 = run("passes=2"), run("passes=3")
        for label, res in [("2", p2), ("3", p3)] + [
                (f"3 above {t}", {c: (p3 if rd[c][0] > t and rd[c][1] == "bilateral" else p2)[c]
                                  for c in p2}) for t in (0.12, 0.15, 0.18, 0.2, 0.22, 0.25)]:
            print(f"| {factor} | {label} | " + " | ".join(score(res, refs, noisy)) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
