#!/usr/bin/python3
"""make_cloud.py: deterministic noisy sampling of an engraved block with a cylinder boss, as
binary little-endian PLY (float x y z), for the throughput benchmark.

The shape has sharp edges (the block's 12 edges, the groove lips, the boss rim) and fine detail
(grooves 0.04 wide, 0.02 deep on a block 2 x 2 x 1), sampled uniformly by area, with isotropic
Gaussian noise. The points are shuffled with the same seed: a scan's file order is not spatial,
so the reader and the first octree build see a worst-case order.

  make_cloud.py N OUT.ply [--seed S] [--noise F]   (F: noise sigma as a fraction of the
                                                    bounding-box diagonal, default 0.0025)
The same N, seed and noise always give the same bytes.
"""
import argparse
import sys

import numpy as np

# Block [-1, 1] x [-1, 1] x [-0.5, 0.5]; grooves along y cut into the top face.
BX, BY, BZ = 1.0, 1.0, 0.5
GROOVES = [-0.75, -0.6, -0.45, -0.3, -0.15]  # groove centre lines x = c
GW, GD = 0.04, 0.02                          # groove width and depth
BOSS_C, BOSS_R, BOSS_H = (0.45, 0.3), 0.3, 0.25  # cylinder boss on the top face


def patches():
    """Surface patches as (area, sampler(rng, n) -> (n, 3)). Exact areas, so sampling is uniform."""
    out = []

    def rect(axis, value, lo, hi, exclude_disk=False):
        # Axis-aligned rectangle on plane coord[axis] = value, others in [lo, hi] (2-vectors).
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        area = float(np.prod(hi - lo))
        if exclude_disk:
            area -= np.pi * BOSS_R ** 2

        def sample(rng, n):
            got = []
            need = n
            while need > 0:
                m = int(need * 1.3) + 16
                uv = lo + (hi - lo) * rng.random((m, 2))
                if exclude_disk:
                    d2 = (uv[:, 0] - BOSS_C[0]) ** 2 + (uv[:, 1] - BOSS_C[1]) ** 2
                    uv = uv[d2 > BOSS_R ** 2]
                uv = uv[:need]
                got.append(uv)
                need -= len(uv)
            uv = np.concatenate(got)
            p = np.empty((n, 3))
            others = [a for a in range(3) if a != axis]
            p[:, axis] = value
            p[:, others[0]] = uv[:, 0]
            p[:, others[1]] = uv[:, 1]
            return p

        out.append((area, sample))

    # Bottom and the four sides of the block.
    rect(2, -BZ, (-BX, -BY), (BX, BY))
    rect(0, -BX, (-BY, -BZ), (BY, BZ))
    rect(0, BX, (-BY, -BZ), (BY, BZ))
    rect(1, -BY, (-BX, -BZ), (BX, BZ))
    rect(1, BY, (-BX, -BZ), (BX, BZ))
    # Top face split into strips between grooves; the boss sits on the last strip.
    edges = [-BX]
    for c in GROOVES:
        edges += [c - GW / 2, c + GW / 2]
    edges.append(BX)
    for k in range(0, len(edges), 2):
        last = k == len(edges) - 2
        rect(2, BZ, (edges[k], -BY), (edges[k + 1], BY), exclude_disk=last)
    # Groove floors and walls.
    for c in GROOVES:
        rect(2, BZ - GD, (c - GW / 2, -BY), (c + GW / 2, BY))
        rect(0, c - GW / 2, (-BY, BZ - GD), (BY, BZ))
        rect(0, c + GW / 2, (-BY, BZ - GD), (BY, BZ))
    # Boss: side and top disk.
    def boss_side(rng, n):
        t = 2 * np.pi * rng.random(n)
        h = BZ + BOSS_H * rng.random(n)
        return np.stack([BOSS_C[0] + BOSS_R * np.cos(t), BOSS_C[1] + BOSS_R * np.sin(t), h], 1)

    def boss_top(rng, n):
        t = 2 * np.pi * rng.random(n)
        rr = BOSS_R * np.sqrt(rng.random(n))
        return np.stack([BOSS_C[0] + rr * np.cos(t), BOSS_C[1] + rr * np.sin(t),
                         np.full(n, BZ + BOSS_H)], 1)

    out.append((2 * np.pi * BOSS_R * BOSS_H, boss_side))
    out.append((np.pi * BOSS_R ** 2, boss_top))
    return out


def make(n, seed, noise):
    rng = np.random.default_rng(seed)
    ps = patches()
    areas = np.array([a for a, _ in ps])
    counts = rng.multinomial(n, areas / areas.sum())
    pts = np.concatenate([s(rng, int(c)) for (_, s), c in zip(ps, counts) if c > 0])
    lo, hi = pts.min(0), pts.max(0)
    pts += rng.normal(0.0, noise * float(np.linalg.norm(hi - lo)), pts.shape)
    return pts[rng.permutation(n)].astype("<f4")


def write_ply(path, pts):
    header = ("ply\nformat binary_little_endian 1.0\ncomment simfilter throughput benchmark\n"
              f"element vertex {len(pts)}\nproperty float x\nproperty float y\nproperty float z\n"
              "end_header\n")
    with open(path, "wb") as f:
        f.write(header.encode("ascii"))
        f.write(np.ascontiguousarray(pts).tobytes())


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("n", type=float, help="number of points (1e6 is fine)")
    ap.add_argument("out")
    ap.add_argument("--seed", type=int, default=20120616)
    ap.add_argument("--noise", type=float, default=0.0025)
    a = ap.parse_args()
    n = int(a.n)
    if n < 1:
        sys.exit("make_cloud: n must be >= 1")
    write_ply(a.out, make(n, a.seed, a.noise))


if __name__ == "__main__":
    main()
