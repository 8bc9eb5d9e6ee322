#!/usr/bin/python3
# sure_screen.py: can Stein's unbiased risk estimate pick the similarity width per cloud? (screen)
"""Usage (from the repository root, after building build/simfilter):
  /usr/bin/python3 bench/quality/sure_screen.py SHAPE     (cube, cylinder, sphere or plate)

One denoise pass (100k points, 0.5 % noise, `--passes 1 --sigma-scale-single 0.4 --dump all`)
gives each point's smooth position, V, frame and descriptor. For 3,000 sampled points the
similarity step is redone in numpy over the smooth points within 2.5 cells (Chebyshev) for
sigma = f x 1.4826 median |<V, n>|, and prints, per factor f, the true surface RMSE of those
points and SURE of the heights, mean((h - h_out)^2) - s^2 + 2 s^2 mean(w_self / sum w), with s
the estimate and the true noise. That divergence ignores the weights' dependence on the point's
own noisy heights through the descriptors; the screen measures whether SURE still finds the
factor the RMSE wants."""
import os
import subprocess
import sys

import numpy as np
from scipy.spatial import cKDTree

import harness as H

shape = sys.argv[1] if len(sys.argv) > 1 else "sphere"
work = os.path.join(H.REPO, "build", "quality")
c = H.synthetic_case(shape, 100000, 0.005, work)
dump = os.path.join(work, f"{shape}_100k_n0.5.dump.ply")
if not os.path.exists(dump):
    subprocess.run([os.path.join(H.REPO, "build", "simfilter"), "-q", "denoise", c.paths["xyz"], "-o", dump, "--radius", "%.6g" % c.radius,
                    "--passes", "1", "--sigma-scale-single", "0.4", "--dump", "all", "--threads", "2"], check=True, capture_output=True)
raw = open(dump, "rb").read()
hdr_end = raw.index(b"end_header\n") + len(b"end_header\n")
names = [l.split()[-1].decode() for l in raw[:hdr_end].split(b"\n") if l.startswith(b"property")]
types = [l.split()[1].decode() for l in raw[:hdr_end].split(b"\n") if l.startswith(b"property")]
dt = np.dtype([(n, {"double": "<f8", "float": "<f4", "uint": "<u4"}[t]) for n, t in zip(names, types)])
a = np.frombuffer(raw[hdr_end:], dtype=dt)
S = np.c_[a["smooth_x"], a["smooth_y"], a["smooth_z"]].astype(np.float64)
V = np.c_[a["v_x"], a["v_y"], a["v_z"]].astype(np.float64)
N = np.c_[a["n_x"], a["n_y"], a["n_z"]].astype(np.float64)
T1 = np.c_[a["t1_x"], a["t1_y"], a["t1_z"]].astype(np.float64)
T2 = np.cross(N, T1)
D = np.stack([a[f"desc_{i}"] for i in range(16)], 1).astype(np.float64)
ok = a["weight_sum"] > 0
L = np.c_[(V*T1).sum(1), (V*T2).sum(1), (V*N).sum(1)]
s_est = 1.4826 * np.median(np.abs(L[ok, 2]))
cell = 1.6 * c.radius  # the automatic cell scale of a 100k shape
tree = cKDTree(S)
rng = np.random.default_rng(5)
idx = rng.choice(np.flatnonzero(ok), 3000, replace=False)
nb = tree.query_ball_point(S[idx], 2.5 * cell, p=np.inf)
facs = [0.2, 0.3, 0.4, 0.5, 0.7, 1.0, 1.5, 2.5, 5, 20]
sig_true = c.noise_std
print(f"{shape}: s_est {s_est:.5g} true noise {sig_true:.5g}")
for f in facs:
    sg = f * s_est
    outs, res2, div = [], [], []
    for k, q in zip(idx, nb):
        q = np.array([j for j in q if ok[j]])
        d2 = ((D[q] - D[k])**2).sum(1) / 16.0
        w = np.exp(-d2 / sg**2)
        self_ = q == k
        wmax = w[~self_].max() if (~self_).any() else 0.0
        w[self_] = wmax if wmax > 0 else 1.0
        sw = w.sum()
        dl = (w[:, None] * L[q]).sum(0) / sw
        o = S[k] + dl[0]*T1[k] + dl[1]*T2[k] + dl[2]*N[k]
        outs.append(o); res2.append((L[k, 2] - dl[2])**2); div.append(w[self_].sum() / sw)
    outs = np.array(outs); res2 = np.array(res2); div = np.array(div)
    err = c.shape.surface_distance(outs)
    rm = np.sqrt(np.mean(err**2))
    sure_est = np.mean(res2) - s_est**2 + 2 * s_est**2 * np.mean(div)
    sure_true = np.mean(res2) - sig_true**2 + 2 * sig_true**2 * np.mean(div)
    print(f"  f {f:5.2f} rmse {rm*1e3:.4f}  sure(est) {np.sign(sure_est)*np.sqrt(abs(sure_est))*1e3:8.4f} sure(true) {np.sign(sure_true)*np.sqrt(abs(sure_true))*1e3:8.4f} div {np.mean(div):.3f}", flush=True)
