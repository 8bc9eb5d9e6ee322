#!/usr/bin/python3
# compare_outputs.py: how far apart two denoised copies of one cloud are, point by point, in r.
"""Usage (from the repository root):
  /usr/bin/python3 bench/equivalence/compare_outputs.py A B --radius R [--close 1e-4] [--far 0.05]

A and B are outputs of `simfilter denoise` on the same input (same point order), as PLY
(ascii or binary) or as whitespace-separated x y z text. R is the ball radius the runs used
(the "radius" line of their report). Prints the fraction of points within --close r, the
99.9th percentile, the maximum, and the worst points; exits 1 when fewer than 99.9 % are within
--close r or a point is beyond --far r (the criterion of the OpenCL backend's issue).
"""
import argparse
import sys

import numpy as np

PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
             "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
             "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8",
             "float64": "f8"}


def read_ply(path):
    """x, y, z of the vertex element (scalar properties only) as float64, n x 3."""
    with open(path, "rb") as f:
        head = []
        while True:
            line = f.readline()
            if not line:
                sys.exit(f"{path}: no end_header")
            line = line.decode("ascii", "replace").strip()
            head.append(line)
            if line == "end_header":
                break
        body = f.read()
    fmt, elements, cur = None, [], None
    for line in head:
        tok = line.split()
        if tok[:1] == ["format"]:
            fmt = tok[1]
        elif tok[:1] == ["element"]:
            cur = [tok[1], int(tok[2]), []]
            elements.append(cur)
        elif tok[:1] == ["property"]:
            if tok[1] == "list":
                if cur[0] == "vertex":
                    sys.exit(f"{path}: list property in the vertex element")
                cur[2].append((tok[-1], None))
            else:
                cur[2].append((tok[2], PLY_TYPES[tok[1]]))
    if not elements or elements[0][0] != "vertex":
        sys.exit(f"{path}: the vertex element must come first")
    _, n, props = elements[0]
    if fmt == "ascii":
        rows = body.decode("ascii").split("\n")[:n]
        a = np.array([r.split() for r in rows], dtype=np.float64)
        names = [p[0] for p in props]
        return a[:, [names.index(c) for c in "xyz"]]
    end = "<" if fmt == "binary_little_endian" else ">"
    dt = np.dtype([(name, end + t) for name, t in props])
    rec = np.frombuffer(body, dtype=dt, count=n)
    return np.stack([rec[c].astype(np.float64) for c in "xyz"], axis=1)


def read_points(path):
    if path.lower().endswith(".ply"):
        return read_ply(path)
    return np.loadtxt(path, usecols=(0, 1, 2), ndmin=2)


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--radius", type=float, required=True, help="ball radius of the runs")
    ap.add_argument("--close", type=float, default=1e-4, help="in units of r (default 1e-4)")
    ap.add_argument("--far", type=float, default=0.05, help="in units of r (default 0.05)")
    ap.add_argument("--fraction", type=float, default=0.999, help="required within --close")
    args = ap.parse_args()
    a, b = read_points(args.a), read_points(args.b)
    if a.shape != b.shape:
        sys.exit(f"point counts differ: {len(a)} and {len(b)}")
    e = np.linalg.norm(a - b, axis=1) / args.radius
    within = float(np.mean(e <= args.close))
    es = np.sort(e)
    p999 = es[min(len(es) - 1, int(np.ceil(0.999 * len(es))) - 1)]
    print(f"{len(e)} points, {int(np.sum(e == 0))} identical; within {args.close:g} r: "
          f"{100 * within:.3f} %; p99.9 {p999:.3g} r; max {es[-1]:.3g} r")
    for i in np.argsort(-e)[:5]:
        if e[i] > 0:
            print(f"  point {i}: {e[i]:.3g} r")
    ok = within >= args.fraction and es[-1] <= args.far
    print("criterion (>= %.1f %% within %g r, none beyond %g r): %s"
          % (100 * args.fraction, args.close, args.far, "met" if ok else "NOT met"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
