#!/usr/bin/python3
# mst_orient.py: can bare points get the oriented-normal gain? Normals oriented by propagation.
"""Usage (from the repository root, after building build/simfilter and running the PU-Net rows
of punet-defaults, whose bilateral figures are the reference):
  /usr/bin/python3 bench/quality/mst_orient.py [SHAPES]   (default casting,chair,duck)

With oriented normals in the input, denoise wins all 60 PU-Net cells (section "Input normals");
on bare points it loses casting 2 %. A user without normals could orient PCA normals by the
usual propagation (Hoppe et al. 1992): a minimum spanning tree over the 12-nearest graph with
weights 1 - |n_i . n_j|, signs carried from the highest point outwards. For each cell this
prints the share of signs that agree with the true normals (the better of the two global
signs) on the clean and on the noisy points, the share of 12-nearest pairs whose true normals
point apart (a thin part: both sides inside the graph's reach), and denoise's ratio to the
better bilateral row, bare and with the propagated normals in the input (sides on, the
default; `sides_agreement` is the report's reading that turns them off when signs look
random)."""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order, minimum_spanning_tree
from scipy.spatial import cKDTree

import harness as H
import lost_cell as L

K_PCA, K_GRAPH = 30, 12


def pca_normals(p, k=K_PCA):
    _, nb = cKDTree(p).query(p, k)
    q = p[nb] - p[nb].mean(1, keepdims=True)
    return np.linalg.eigh(np.einsum("nki,nkj->nij", q, q))[1][:, :, 0]


def mst_orient(p, n, k=K_GRAPH):
    _, nb = cKDTree(p).query(p, k + 1)
    i, j = np.repeat(np.arange(len(p)), k), nb[:, 1:].ravel()
    w = 1.0 - np.abs(np.einsum("ij,ij->i", n[i], n[j])) + 1e-9  # > 0: kept by the sparse graph
    g = coo_matrix((w, (i, j)), shape=(len(p), len(p))).tocsr()
    tree = minimum_spanning_tree(g.maximum(g.T))
    root = int(np.argmax(p[:, 2]))
    n = n.copy()
    if n[root, 2] < 0:
        n[root] = -n[root]
    order, pred = breadth_first_order(tree + tree.T, root, directed=False)
    for v in order[1:]:  # parents come first in breadth-first order
        if np.dot(n[pred[v]], n[v]) < 0:
            n[v] = -n[v]
    return n


def agreement(n, truth):
    a = float(np.mean(np.einsum("ij,ij->i", n, truth) > 0))
    return max(a, 1.0 - a)


def denoise(src, tmp):
    out = os.path.join(tmp, "out.xyz")
    res = subprocess.run([L.CLI, "-q", "--json", "denoise", src, "-o", out, "--threads", "2"],
                         capture_output=True, text=True, check=True)
    return H.read_xyz(out), json.loads(res.stdout)


def main():
    shapes = sys.argv[1].split(",") if len(sys.argv) > 1 else ["casting", "chair", "duck"]
    ref = L.bilateral_ref()
    print("cell               agree clean  agree noisy  apart pairs  bare  propagated  sides "
          "(agreement)")
    with tempfile.TemporaryDirectory() as tmp:
        for s in shapes:
            for nf in (0.01, 0.02, 0.03):
                case = H.real_case(f"punet-mc5k/{s}.xyz", nf, tmp)
                _, nb = cKDTree(case.clean).query(case.clean, K_GRAPH + 1)
                apart = float(np.mean(np.einsum("ikj,ij->ik", case.normals[nb[:, 1:]],
                                                case.normals) < 0))
                clean = agreement(mst_orient(case.clean, pca_normals(case.clean)), case.normals)
                n = mst_orient(case.noisy, pca_normals(case.noisy))
                src = os.path.join(tmp, case.name + ".mst.xyz")
                H.write_xyz(src, case.noisy, n)
                bare, _ = denoise(case.paths["xyz"], tmp)
                prop, rep = denoise(src, tmp)
                b = ref[case.name]
                print(f"{case.name:18s} {clean:11.3f} {agreement(n, case.normals):12.3f} "
                      f"{apart:12.3f} {case.metrics(bare)['surf'] / b:5.3f} "
                      f"{case.metrics(prop)['surf'] / b:11.3f}  {rep.get('sides')} "
                      f"({rep.get('sides_agreement', float('nan')):.3f})", flush=True)


if __name__ == "__main__":
    main()
