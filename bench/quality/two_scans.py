#!/usr/bin/python3
# two_scans.py: real scanner noise, no ground truth: each filtered scan against an independent scan.
"""Usage (from the repository root, after building build/simfilter and, for the peer rows,
build/bench/quality/cgal_peers with -DSIMFILTER_BENCH_PEERS=ON):
  /usr/bin/python3 bench/quality/two_scans.py [--out FILE.md]

The two raw Stanford bunny range scans (stanford-bunny-scans/bun000.ply and bun045.ply, 40k
points each, Cyberware triangulation noise) see the same surface with independent noise. Each
scan is filtered on its own (in its own frame, where every filter here is rigid-invariant),
moved into the other's frame with bun.conf's registration (row vectors: p R(q) + t, which
brings bun045 to a median 0.33 mm from bun000 against 29 mm for the column form), and measured
against the other scan, raw: the distance of each output point to the other scan's surface
near it, the PCA plane of its 16 nearest raw points or the quadric height field of its 32
nearest. Those average the other scan's noise; they and the registration add an error to every
filter, and the model of the reference favours filters that fit the same model (RESULTS.md,
"Real scanner noise", found the two rankings disagree). Only points where the scans overlap count: the raw point's nearest point of the other
scan within 1 mm and 16 of them within 2 mm (the same indices for every filter: all of them
keep count and order).

Printed: RMS and median of that distance (micrometres) per filter, scan and reference model,
and the mean of the two scans' RMS; our filters at the k = 30 radius (denoise at its defaults; bilateral 2 and 3
iterations), CGAL's jet (k = 30) and bilateral (k = 30, MST normals: no scanner normals here;
its best angle of 10-45 degrees per scan, 3 iterations)."""
import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

import harness as H

CLI = os.path.join(H.REPO, "build", "simfilter")
PEER = os.path.join(H.REPO, "build", "bench", "quality", "cgal_peers")
SCANS = os.path.join(H.DATA, "stanford-bunny-scans")
K_PLANE = 16
K_QUADRIC = 32
NEAR, COVER = 1e-3, 2e-3  # metres: overlap test
ANGLES = (10, 15, 20, 25, 30, 45)
MODELS = ("plane", "quadric")


def registration():
    """Name -> (R, t) from bun.conf, as p' = p R + t (row vectors)."""
    reg = {}
    with open(os.path.join(SCANS, "bun.conf")) as f:
        for line in f:
            w = line.split()
            if len(w) == 9 and w[0] == "bmesh":
                t = np.array([float(v) for v in w[2:5]])
                reg[w[1]] = (Rotation.from_quat([float(v) for v in w[5:9]]).as_matrix(), t)
    return reg


def load(name, tmp):
    xyz = os.path.join(tmp, name.replace(".ply", ".xyz"))
    subprocess.run([CLI, "-q", "convert", os.path.join(SCANS, name), xyz], check=True,
                   capture_output=True)
    return xyz, np.loadtxt(xyz, usecols=(0, 1, 2), comments="#", ndmin=2)


def surface_distance(out, ref_tree, ref, model):
    """Distance of each point of out to the surface of the other scan near it: the PCA plane
    of its K_PLANE nearest points of ref (model "plane"), or the least-squares quadric height
    field over that plane of its K_QUADRIC nearest (model "quadric")."""
    k = K_PLANE if model == "plane" else K_QUADRIC
    _, idx = ref_tree.query(out, k)
    nb = ref[idx]
    c = nb.mean(1)
    x = nb - c[:, None, :]
    frame = np.linalg.eigh(np.einsum("nki,nkj->nij", x, x))[1]
    n = frame[:, :, 0]
    q = out - c
    if model == "plane":
        return np.abs(np.einsum("ni,ni->n", q, n))

    def design(u, v):
        return np.stack([np.ones_like(u), u, v, u * u, u * v, v * v], axis=-1)

    t1, t2 = frame[:, :, 2], frame[:, :, 1]
    a = design(np.einsum("nki,ni->nk", x, t1), np.einsum("nki,ni->nk", x, t2))
    h = np.einsum("nki,ni->nk", x, n)
    ata = np.einsum("nki,nkj->nij", a, a) + 1e-18 * np.eye(6)
    coef = np.linalg.solve(ata, np.einsum("nki,nk->ni", a, h)[..., None])[..., 0]
    at = design(np.einsum("ni,ni->n", q, t1), np.einsum("ni,ni->n", q, t2))
    return np.abs(np.einsum("ni,ni->n", q, n) - np.einsum("ni,ni->n", at, coef))


def filters(xyz, tmp, have_peer):
    """(name, params, output points) for every filter on the scan in file xyz."""
    out = os.path.join(tmp, "out.xyz")

    def ours(args):
        subprocess.run([CLI, "-q"] + args[:1] + [xyz, "-o", out, "--threads", "2"] + args[1:],
                       check=True, capture_output=True)
        return np.loadtxt(out, usecols=(0, 1, 2), comments="#", ndmin=2)

    yield "noisy", "", np.loadtxt(xyz, usecols=(0, 1, 2), comments="#", ndmin=2)
    yield "denoise", "defaults", ours(["denoise"])
    for it in (2, 3):
        yield "bilateral", f"iterations={it}", ours(["bilateral", "--iterations", str(it)])
    if not have_peer:
        return
    subprocess.run([PEER, "jet", xyz, out, "--k", "30"], check=True, capture_output=True)
    yield "cgal-jet", "k=30", H.read_xyz(out)
    for a in ANGLES:
        subprocess.run([PEER, "bilateral", xyz, out, "--k", "30", "--angle", str(a), "--iters",
                        "3", "--orient", "mst"], check=True, capture_output=True)
        yield "cgal-bilat", f"k=30 angle={a} it=3 mst", H.read_xyz(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", help="also write the table (Markdown) to this file")
    args = ap.parse_args()
    have_peer = os.path.exists(PEER)
    if not have_peer:
        print(f"(no {os.path.relpath(PEER, H.REPO)}: the CGAL rows are left out)")
    tmp = tempfile.mkdtemp(prefix="two_scans_")
    reg = registration()
    names = ("bun000.ply", "bun045.ply")
    data = {n: load(n, tmp) for n in names}
    # Both scans in bun000's frame for the overlap test and the reference planes.
    world = {}
    for n in names:
        r, t = reg[n]
        r0, t0 = reg["bun000.ply"]
        world[n] = ((data[n][1] @ r + t) - t0) @ r0.T
    results = {}  # (filter, params) -> {scan: (rms, median)}
    for a, b in (names, names[::-1]):
        ref = world[b]
        tree = cKDTree(ref)
        d1, _ = tree.query(world[a])
        cover = np.array([len(v) for v in tree.query_ball_point(world[a], COVER)])
        mask = (d1 < NEAR) & (cover >= K_PLANE)
        r, t = reg[a]
        r0, t0 = reg["bun000.ply"]
        print(f"{a}: {mask.sum()} of {len(mask)} points overlap {b}", flush=True)
        for name, params, pts in filters(data[a][0], tmp, have_peer):
            if len(pts) != len(mask):
                raise RuntimeError(f"{name} changed the point count of {a}")
            moved = ((pts[mask] @ r + t) - t0) @ r0.T
            for model in MODELS:
                d = surface_distance(moved, tree, ref, model)
                v = (float(np.sqrt(np.mean(d * d))), float(np.median(d)))
                results.setdefault(model, {}).setdefault((name, params), {})[a] = v
                print(f"  {name:10s} {params:26s} {model:8s} rms {v[0] * 1e6:7.2f} um  median "
                      f"{v[1] * 1e6:7.2f} um", flush=True)
    text = "\n\n".join(table(results[model], model, names) for model in MODELS)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")


def table(results, model, names):
    """Markdown: one row per filter (CGAL's bilateral at its best angle per scan)."""
    best = {}
    for (name, params), per in results.items():
        if name == "cgal-bilat":
            for s, v in per.items():
                if s not in best or v[0] < best[s][1][0]:
                    best[s] = (params, v)
    rows = [(n, p, per) for (n, p), per in results.items() if n != "cgal-bilat"]
    if best:
        rows.append(("cgal-bilat", "k=30 it=3 mst, best angle per scan (" +
                     " / ".join(best[s][0].split()[1] for s in names) + ")",
                     {s: best[s][1] for s in names}))
    noisy = np.mean([results[("noisy", "")][s][0] for s in names])
    lines = [f"reference surface: {model} of the other scan's "
             f"{K_PLANE if model == 'plane' else K_QUADRIC} nearest raw points", "",
             "| filter | bun000 RMS / median (um) | bun045 RMS / median (um) | mean RMS | / noisy |",
             "|---|---|---|---|---|"]
    for name, params, per in rows:
        m = np.mean([per[s][0] for s in names])
        lines.append(f"| {name} {params} | " + " | ".join(
            f"{per[s][0] * 1e6:.2f} / {per[s][1] * 1e6:.2f}" for s in names) +
            f" | {m * 1e6:.2f} | {m / noisy:.3f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
