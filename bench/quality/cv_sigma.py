#!/usr/bin/python3
# cv_sigma.py: can a held-out half of the cloud choose the similarity width? (100k shapes, screen)
"""Usage (from the repository root, after building build/simfilter):
  /usr/bin/python3 bench/quality/cv_sigma.py SHAPE [FACTORS] [--ref quadric|nearest K|plane K]
                                             [--b-normal]

The 100k SHAPE (cube, cylinder, sphere, plate) at 0.5 % noise is split at random (seed 11) into
halves A and B. A alone is denoised in one pass (`--passes 1 --sigma-scale-single f`, radius
sqrt(2) x the whole cloud's, so that its balls hold about 30 points) for each factor f. The
loss scores A's output against the noisy B, which A never saw: for 8,000 sampled output points
a, the height at a of a reference surface fitted to B in a's frame (normal from the PCA of a's
16 nearest output points, or of B's with --b-normal), squared and averaged:
  quadric     a quadric over the points of B within r tangentially (the default)
  nearest K   the mean height of the K points of B nearest a tangentially
  plane K     a plane through those K points
B's noise adds the same to every candidate's loss, so the loss ranks the candidates as their
error does when the reference is unbiased. Prints, per factor, the loss's root and the true
RMSE of A's output (ground truth), to compare their minima."""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np
from scipy.spatial import cKDTree

import harness as H

CLI = os.path.join(H.REPO, "build", "simfilter")


def frame(n):
    e1 = np.cross(n, [1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.cross(n, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def loss(out, b_pts, r, ref, k, b_normal, nsub=8000):
    to, tb = cKDTree(out), cKDTree(b_pts)
    idx = np.random.default_rng(3).choice(len(out), nsub, replace=False)
    src = b_pts if b_normal else out
    _, nb = (tb if b_normal else to).query(out[idx], 16)
    x = src[nb] - src[nb].mean(1)[:, None, :]
    normals = np.linalg.eigh(np.einsum("nki,nkj->nij", x, x))[1][:, :, 0]
    total = []
    for a, n, ball in zip(out[idx], normals, tb.query_ball_point(out[idx], 2.0 * r)):
        d = b_pts[ball] - a
        h = d @ n
        e1, e2 = frame(n)
        u, v = d @ e1, d @ e2
        if ref == "quadric":
            m = u * u + v * v < r * r
            if m.sum() < 10:
                continue
            design = H.quadric_design(u[m], v[m])
            c0 = np.linalg.lstsq(design, h[m], rcond=None)[0][0]
        else:
            if len(h) < k:
                continue
            j = np.argsort(u * u + v * v)[:k]
            if ref == "plane" and k >= 3:
                c0 = np.linalg.lstsq(H.quadric_design(u[j], v[j], quadric=False), h[j],
                                     rcond=None)[0][0]
            else:
                c0 = h[j].mean()
        total.append(c0 * c0)
    return float(np.mean(total))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("shape")
    ap.add_argument("factors", nargs="?", default="0.25,0.3,0.4,0.5,0.7,1,2")
    ap.add_argument("--ref", nargs="+", default=["quadric"])
    ap.add_argument("--b-normal", action="store_true")
    args = ap.parse_args()
    ref, k = args.ref[0], int(args.ref[1]) if len(args.ref) > 1 else 0
    with tempfile.TemporaryDirectory() as tmp:
        case = H.synthetic_case(args.shape, 100000, 0.005, tmp)
        perm = np.random.default_rng(11).permutation(len(case.noisy))
        a_idx, b_idx = perm[: len(perm) // 2], perm[len(perm) // 2:]
        a_path, out_path = os.path.join(tmp, "a.xyz"), os.path.join(tmp, "a_out.xyz")
        H.write_xyz(a_path, case.noisy[a_idx])
        for f in (float(v) for v in args.factors.split(",")):
            subprocess.run([CLI, "-q", "denoise", a_path, "-o", out_path, "--radius",
                            f"{case.radius * np.sqrt(2.0):.6g}", "--threads", "2", "--passes", "1",
                            "--sigma-scale-single", str(f)], check=True, capture_output=True)
            out = H.read_xyz(out_path)
            score = loss(out, case.noisy[b_idx], case.radius, ref, k, args.b_normal)
            true = np.sqrt(np.mean(case.shape.surface_distance(out) ** 2))
            print(f"{args.shape} f {f:5.2f} loss {np.sqrt(score) * 1e3:.5f} true {true * 1e3:.4f}",
                  flush=True)


if __name__ == "__main__":
    sys.exit(main())
