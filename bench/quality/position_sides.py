#!/usr/bin/python3
# position_sides.py: the sides of thin walls read from where each bare point lies (a screen).
"""Usage (from the repository root, after building build/simfilter and running the PU-Net rows
of punet-defaults, whose bilateral figures are the reference; SCREEN is a second build with
bench/quality/position_sides.patch applied):
  git worktree add ../simfilter-sides HEAD && git -C ../simfilter-sides apply "$PWD/bench/quality/position_sides.patch"
  cmake -S ../simfilter-sides -B ../simfilter-sides/build -DCMAKE_BUILD_TYPE=Release -DSIMFILTER_BUILD_TESTS=OFF \
        -DSIMFILTER_BUILD_BENCH=OFF && cmake --build ../simfilter-sides/build -j2 --target simfilter_cli
  /usr/bin/python3 bench/quality/position_sides.py ../simfilter-sides/build/simfilter [--gates 0,0.56,0.58] [CELL:NOISE ...]

With oriented normals, separate_sides keeps the two sheets of a thin wall apart and wins
PU-Net casting 2 % (section "Input normals"); propagated normals do not (mst_orient.py). Here
each point's side comes from its position instead: the ball's PCA normal, signed to point from
the quadric fitted over the ball (evaluated at the point's tangential coordinates) towards the
point. On a wall within the noise a point then faces away from the slab's middle, as a true
normal would for most points; on a single sheet the signs follow the noise.

Gate t > 0: a point keeps its side normal only where the mean, over its ball, of the share of
its 16 nearest whose side normals agree with theirs exceeds t (zero normal otherwise: it
averages its whole ball). The patched binary uses input normals for the sides alone (the frames
are oriented as without normals) and reads no "opposite normals" (the side normals put the
opposite points behind by construction); the cloud-level guard (sides_agreement >= 0.5) stays.
Prints per cell the ratio to the better bilateral row: bare (default), then per gate; the mean
of the pooled agreement; and the report's sides_agreement per gate."""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
from scipy.spatial import cKDTree

import harness as H
import lost_cell as L


def side_normals(pts, radius):
    """Side normals (ball PCA normal, signed towards the point from the ball's quadric) and each
    point's pooled agreement (mean over its ball of the 16-nearest agreement share)."""
    tree = cKDTree(pts)
    balls = tree.query_ball_point(pts, radius)
    nrm = np.zeros_like(pts)
    for i, ball in enumerate(balls):
        q = pts[ball]
        if len(q) < 10:
            continue
        m = q.mean(0)
        x = q - m
        frame = np.linalg.eigh(x.T @ x)[1]
        n, t1, t2 = frame[:, 0], frame[:, 2], frame[:, 1]
        coef = np.linalg.lstsq(H.quadric_design(x @ t1, x @ t2), x @ n, rcond=None)[0]
        xp = pts[i] - m
        c = float(H.quadric_design(np.array([xp @ t1]), np.array([xp @ t2])) @ coef)
        nrm[i] = n if xp @ n >= c else -n
    _, near = tree.query(pts, 17)
    share = (np.einsum("ij,ikj->ik", nrm, nrm[near[:, 1:]]) > 0).mean(1)
    pooled = np.array([share[b].mean() for b in balls])
    return nrm, pooled


def run(cli, path, tmp, env=None):
    out = os.path.join(tmp, "out.xyz")
    res = subprocess.run([cli, "--json", "denoise", path, "-o", out, "--threads", "2"],
                         capture_output=True, text=True, check=True, env=env)
    return H.read_xyz(out)[:, :3], json.loads(res.stdout)


def main(argv):
    if not argv:
        sys.exit(__doc__)
    screen, argv = argv[0], argv[1:]
    gates = [0.0, 0.56, 0.58]
    if argv[:1] == ["--gates"]:
        gates, argv = [float(g) for g in argv[1].split(",")], argv[2:]
    folder = os.path.join(H.DATA, "punet-mc5k")
    specs = argv or [f"{f[:-4]}:{nf}" for f in sorted(os.listdir(folder)) if f.endswith(".xyz")
                     for nf in (0.01, 0.02, 0.03)]
    ref = L.bilateral_ref()
    env = dict(os.environ, SF_SCREEN_SIDES="1")
    print("cell               bare " + " ".join(f"gate {g:4.2f}" for g in gates) +
          "  pooled  sides_agreement per gate")
    with tempfile.TemporaryDirectory() as tmp:
        for spec in specs:
            name, nf = spec.split(":")
            case = H.real_case(f"punet-mc5k/{name}.xyz", float(nf), tmp)
            b = ref[case.name]
            nrm, pooled = side_normals(case.noisy, case.radius)
            bare, _ = run(L.CLI, case.paths["xyz"], tmp)
            row, agree = [case.metrics(bare)["surf"] / b], []
            for g in gates:
                path = os.path.join(tmp, case.name + ".sides.xyz")
                H.write_xyz(path, case.noisy, nrm * (pooled > g)[:, None] if g > 0 else nrm)
                pts, rep = run(screen, path, tmp, env)
                row.append(case.metrics(pts)["surf"] / b)
                agree.append(rep.get("sides_agreement", -1.0))
            print(f"{case.name:18s} " + " ".join(f"{v:9.3f}" for v in row) +
                  f" {pooled.mean():7.3f}  " + " ".join(f"{v:.2f}" for v in agree), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
