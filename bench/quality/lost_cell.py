#!/usr/bin/python3
# lost_cell.py: what PU-Net casting 2 % (the one cell denoise loses to the bilateral) responds to.
"""Usage (from the repository root, after building build/simfilter and running the PU-Net rows
of punet-defaults, whose bilateral figures are the reference):
  /usr/bin/python3 bench/quality/lost_cell.py widths   casting 2 %: the bilateral base's width
                                                     (a multiple of the true noise) x 1 / 2 passes
  /usr/bin/python3 bench/quality/lost_cell.py passes   the 60 cells: ratio to the bilateral after
                                                     1 and 2 passes, and how far each pass moves
                                                     the median point (over the noise estimate)
  /usr/bin/python3 bench/quality/lost_cell.py pooled   the 60 cells: statistics pooled over 2,000
                                                     balls that might tell walls within the noise
  /usr/bin/python3 bench/quality/lost_cell.py after1   the 60 cells: the thin-wall share and the
                                                     noise estimate read again on the first
                                                     pass's output

widths: `--base bilateral --base-sigma-n c x sigma` (sigma the true noise's deviation), the rest
default, and the default run; then the second pass alone: a one-pass run at the first pass's
factor, and a second one-pass run on its output at the last pass's factor and a given width. passes: `--passes 1` (its own factor, sigma_scale_single) against
the default two passes. pooled: the median separation D of the thin-wall test's best two-group
split (walls.separation) and the mean kurtosis of the heights' residuals to a quadric fitted over
the ball; two sheets closer than the noise would show as a larger D and a lower kurtosis."""
import csv
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
from scipy.spatial import cKDTree

import harness as H
import walls as W

CLI = os.path.join(H.REPO, "build", "simfilter")


def bilateral_ref():
    """Best bilateral surface RMSE per PU-Net cell (punet-defaults, 2 and 3 iterations)."""
    ref = {}
    with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "results.csv")) as f:
        for r in csv.DictReader(f):
            if r["exp"] == "punet-defaults" and r["filter"] == "bilateral":
                ref[r["case"]] = min(ref.get(r["case"], 1e9), float(r["surf"]))
    return ref


def run(case, args, tmp):
    """denoise with args: output points and the JSON report."""
    out = os.path.join(tmp, case.name + ".out.xyz")
    res = subprocess.run([CLI, "--json", "denoise", case.paths["xyz"], "-o", out, "--threads", "2"]
                         + args, capture_output=True, text=True, check=True)
    pts = H.read_xyz(out)
    os.remove(out)
    return pts, json.loads(res.stdout)


def cells(tmp):
    folder = os.path.join(H.DATA, "punet-mc5k")
    for name in sorted(f[:-4] for f in os.listdir(folder) if f.endswith(".xyz")):
        for nf in (0.01, 0.02, 0.03):
            yield H.real_case(f"punet-mc5k/{name}.xyz", nf, tmp)


def widths(tmp):
    ref = bilateral_ref()
    case = H.real_case("punet-mc5k/casting.xyz", 0.02, tmp)
    b = ref[case.name]
    pts, rep = run(case, [], tmp)
    print(f"default: base {rep['base']} ({rep['base_reason']}), sigma_n {rep['base_sigma_n']:.4g} = "
          f"{rep['base_sigma_n'] / case.noise_std:.2f} x the noise, ratio {case.metrics(pts)['surf'] / b:.3f}")
    print("c x noise   1 pass   2 passes")
    for c in (0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 3.0):
        row = []
        for passes in (1, 2):
            pts, _ = run(case, ["--base", "bilateral", "--base-sigma-n", f"{c * case.noise_std:.6g}",
                                "--passes", str(passes)], tmp)
            row.append(case.metrics(pts)["surf"] / b)
        print(f"{c:9.2f} {row[0]:8.3f} {row[1]:10.3f}", flush=True)
    # The second pass alone: a one-pass run at the first pass's factor, then a second one-pass
    # run on its output at the last pass's factor and a given width.
    first = os.path.join(tmp, "first.xyz")
    subprocess.run([CLI, "-q", "denoise", case.paths["xyz"], "-o", first, "--threads", "2",
                    "--passes", "1", "--sigma-scale-single", "0.35"], capture_output=True, check=True)
    print(f"first pass alone: {case.metrics(H.read_xyz(first))['surf'] / b:.3f}; then a second "
          "at sigma_n (length):")
    for w in (0.01, 0.02, 0.03, 0.04, 0.06, 0.0777):
        out = os.path.join(tmp, "second.xyz")
        subprocess.run([CLI, "-q", "denoise", first, "-o", out, "--threads", "2", "--passes", "1",
                        "--sigma-scale-single", "1", "--base", "bilateral", "--base-sigma-n",
                        str(w), "--radius", f"{rep['radius']:.10g}"], capture_output=True, check=True)
        print(f"  {w:7.4f} {case.metrics(H.read_xyz(out))['surf'] / b:.3f}", flush=True)


def passes(tmp):
    ref = bilateral_ref()
    print("cell                 1 pass  2 passes  in->1 / noise  1->2 / noise  base (why)")
    for case in cells(tmp):
        p1, _ = run(case, ["--passes", "1"], tmp)
        p2, rep = run(case, [], tmp)
        b, noise = ref[case.name], rep["noise"]
        m1 = np.median(np.linalg.norm(p1 - case.noisy, axis=1)) / noise
        m12 = np.median(np.linalg.norm(p2 - p1, axis=1)) / noise
        print(f"{case.name:20s} {case.metrics(p1)['surf'] / b:6.3f} {case.metrics(p2)['surf'] / b:9.3f}"
              f" {m1:14.3f} {m12:13.3f}  {rep['base']} ({rep['base_reason']})", flush=True)


def pooled_stats(pts, radius, n=2000, seed=1):
    tree = cKDTree(pts)
    rng = np.random.default_rng(seed)
    d, k4 = [], []
    for i in rng.choice(len(pts), min(n, len(pts)), replace=False):
        q = pts[tree.query_ball_point(pts[i], radius)]
        if len(q) < 12:
            continue
        d.append(W.separation(q))
        x = q - q.mean(0)
        frame = np.linalg.eigh(x.T @ x)[1]
        h, u, v = x @ frame[:, 0], x @ frame[:, 2], x @ frame[:, 1]
        a = H.quadric_design(u, v)
        res = h - a @ np.linalg.lstsq(a, h, rcond=None)[0]
        k4.append(np.mean(res ** 4) / np.mean(res ** 2) ** 2)
    return float(np.median(d)), float(np.mean(k4))


def pooled(tmp):
    print("cell                 median D  mean kurtosis")
    for case in cells(tmp):
        med_d, kurt = pooled_stats(case.noisy, case.radius)
        print(f"{case.name:20s} {med_d:8.3f} {kurt:14.3f}", flush=True)


def info(path):
    res = subprocess.run([CLI, "--json", "info", path], capture_output=True, text=True, check=True)
    return json.loads(res.stdout)


def after1(tmp):
    """The cloud read again after the first pass: walls that the noise hid might show once the
    noise is lower (the first pass alone: --passes 1 at the first pass's factor, 0.3)."""
    print("cell                 thin walls: input  after pass 1   gap / noise   noise after / "
          "before")
    for case in cells(tmp):
        out = os.path.join(tmp, case.name + ".p1.xyz")
        subprocess.run([CLI, "-q", "denoise", case.paths["xyz"], "-o", out, "--threads", "2",
                        "--passes", "1", "--sigma-scale-single", "0.3"], capture_output=True,
                       check=True)
        a, b = info(case.paths["xyz"]), info(out)
        gap = b["wall_gap"] / b["noise"] if b["wall_gap"] else 0.0
        print(f"{case.name:20s} {a['thin_walls']:17.3f} {b['thin_walls']:13.3f} {gap:13.2f} "
              f"{b['noise'] / a['noise']:18.3f}", flush=True)


def main():
    mode = sys.argv[1] if len(sys.argv) > 1 else "widths"
    with tempfile.TemporaryDirectory() as tmp:
        {"widths": widths, "passes": passes, "pooled": pooled, "after1": after1}[mode](tmp)


if __name__ == "__main__":
    sys.exit(main())
