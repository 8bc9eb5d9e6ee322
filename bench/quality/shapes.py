# shapes.py: synthetic shapes with exact ground truth (sampling, point-to-surface and point-to-edge distance).
"""Each shape samples its surface uniformly by area with a fixed seed and answers, for any
points, the exact unsigned distance to the surface and to its sharp edges.

Shapes (all centred at the origin):
  cube      unit cube [-0.5, 0.5]^3
  cylinder  closed cylinder, radius 0.5, height 1 (axis z)
  sphere    radius 0.5 (no sharp edge)
  plate     1 x 1 x 0.15 prism (extruded along y) with a 0.05 step and three narrow grooves
"""
import numpy as np


class Shape:
    name = ""
    # Largest bounding-box side: the edge band is a fraction of it.
    extent = 1.0

    def sample(self, n, seed):
        """Return (points, normals), each (n, 3) float64, outward unit normals."""
        raise NotImplementedError

    def surface_distance(self, p):
        raise NotImplementedError

    def edge_distance(self, p):
        """Distance to the nearest sharp edge (inf for a shape without edges)."""
        return np.full(len(p), np.inf)

    def bbox(self):
        raise NotImplementedError


class Cube(Shape):
    name = "cube"
    h = 0.5

    def sample(self, n, seed):
        rng = np.random.default_rng(seed)
        face = rng.integers(0, 6, n)
        axis, sign = face // 2, np.where(face % 2 == 0, 1.0, -1.0)
        p = rng.uniform(-self.h, self.h, (n, 3))
        nrm = np.zeros((n, 3))
        idx = np.arange(n)
        p[idx, axis] = sign * self.h
        nrm[idx, axis] = sign
        return p, nrm

    def surface_distance(self, p):
        q = np.abs(p) - self.h
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        inside = np.minimum(q.max(axis=1), 0.0)
        return np.abs(outside + inside)

    def edge_distance(self, p):
        a = np.abs(p)
        best = np.full(len(p), np.inf)
        for ax in range(3):
            o = [i for i in range(3) if i != ax]
            along = np.maximum(a[:, ax] - self.h, 0.0)
            d = np.sqrt(along**2 + (a[:, o[0]] - self.h) ** 2 + (a[:, o[1]] - self.h) ** 2)
            best = np.minimum(best, d)
        return best

    def bbox(self):
        return np.array([-self.h] * 3), np.array([self.h] * 3)


class Cylinder(Shape):
    name = "cylinder"
    r, hz = 0.5, 0.5

    def sample(self, n, seed):
        rng = np.random.default_rng(seed)
        side_area = 2 * np.pi * self.r * 2 * self.hz
        cap_area = np.pi * self.r**2
        u = rng.uniform(0, side_area + 2 * cap_area, n)
        p = np.zeros((n, 3))
        nrm = np.zeros((n, 3))
        side = u < side_area
        th = rng.uniform(0, 2 * np.pi, n)
        z = rng.uniform(-self.hz, self.hz, n)
        rad = self.r * np.sqrt(rng.uniform(0, 1, n))
        top = u >= side_area + cap_area
        p[:, 0] = np.where(side, self.r, rad) * np.cos(th)
        p[:, 1] = np.where(side, self.r, rad) * np.sin(th)
        p[:, 2] = np.where(side, z, np.where(top, self.hz, -self.hz))
        nrm[side, 0] = np.cos(th[side])
        nrm[side, 1] = np.sin(th[side])
        nrm[~side, 2] = np.where(top[~side], 1.0, -1.0)
        return p, nrm

    def surface_distance(self, p):
        d = np.stack([np.hypot(p[:, 0], p[:, 1]) - self.r, np.abs(p[:, 2]) - self.hz], axis=1)
        return np.abs(np.minimum(d.max(axis=1), 0.0) + np.linalg.norm(np.maximum(d, 0.0), axis=1))

    def edge_distance(self, p):
        return np.hypot(np.hypot(p[:, 0], p[:, 1]) - self.r, np.abs(p[:, 2]) - self.hz)

    def bbox(self):
        return np.array([-self.r, -self.r, -self.hz]), np.array([self.r, self.r, self.hz])


class Sphere(Shape):
    name = "sphere"
    r = 0.5

    def sample(self, n, seed):
        rng = np.random.default_rng(seed)
        g = rng.normal(size=(n, 3))
        nrm = g / np.linalg.norm(g, axis=1, keepdims=True)
        return self.r * nrm, nrm

    def surface_distance(self, p):
        return np.abs(np.linalg.norm(p, axis=1) - self.r)

    def bbox(self):
        return np.array([-self.r] * 3), np.array([self.r] * 3)


def _segment_distance_2d(pts, a, b):
    """Distance from (m, 2) points to every segment a[k] -> b[k]; returns (m, K)."""
    ab = b - a
    ap = pts[:, None, :] - a[None, :, :]
    t = np.clip((ap * ab[None]).sum(-1) / (ab * ab).sum(-1)[None], 0.0, 1.0)
    return np.linalg.norm(ap - t[..., None] * ab[None], axis=-1)


def _inside_polygon(pts, poly):
    """Even-odd rule, (m, 2) points, closed polygon (K, 2)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    x, y = pts[:, 0:1], pts[:, 1:2]
    cond = (a[None, :, 1] > y) != (b[None, :, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xi = a[None, :, 0] + (y - a[None, :, 1]) * (b[None, :, 0] - a[None, :, 0]) / (
            b[None, :, 1] - a[None, :, 1])
    return (np.sum(cond & (x < xi), axis=1) % 2) == 1


class Plate(Shape):
    """Prism over a polygon in the (x, z) plane, extruded along y over [-0.5, 0.5].

    Profile: base at z = -0.1; an upper level z = 0.05 for x < 0.1 carrying three grooves
    (widths 0.02, 0.03, 0.04, depth 0.02) and a sharp 0.05 step down to z = 0 for x > 0.1.
    Every profile corner is a 90-degree edge (convex or concave).
    """

    name = "plate"
    hy = 0.5

    def __init__(self):
        top, low, base, step = 0.05, 0.0, -0.1, 0.1
        grooves = [(-0.35, 0.02), (-0.2, 0.03), (-0.05, 0.04)]  # centre, width
        depth = 0.02
        # Counter-clockwise in (x, z): along the base, up the right side, then leftwards on top.
        poly = [(-0.5, base), (0.5, base), (0.5, low), (step, low), (step, top)]
        for c, w in reversed(grooves):
            poly += [(c + w / 2, top), (c + w / 2, top - depth), (c - w / 2, top - depth),
                     (c - w / 2, top)]
        poly += [(-0.5, top)]
        self.poly = np.array(poly, dtype=float)
        self.zmin, self.zmax = base, top
        area2 = 0.5 * np.sum(self.poly[:, 0] * np.roll(self.poly[:, 1], -1)
                             - np.roll(self.poly[:, 0], -1) * self.poly[:, 1])
        assert area2 > 0, "profile must be counter-clockwise"
        self.area = area2

    def sample(self, n, seed):
        rng = np.random.default_rng(seed)
        a, b = self.poly, np.roll(self.poly, -1, axis=0)
        seg_len = np.linalg.norm(b - a, axis=1)
        side_areas = seg_len * 2 * self.hy
        total = side_areas.sum() + 2 * self.area
        u = rng.uniform(0, total, n)
        on_side = u < side_areas.sum()
        p = np.zeros((n, 3))
        nrm = np.zeros((n, 3))
        ns = int(on_side.sum())
        k = np.searchsorted(np.cumsum(side_areas), u[on_side], side="right")
        k = np.minimum(k, len(a) - 1)
        t = rng.uniform(0, 1, ns)
        uv = a[k] + t[:, None] * (b[k] - a[k])
        d = (b[k] - a[k]) / seg_len[k, None]
        p[on_side, 0], p[on_side, 2] = uv[:, 0], uv[:, 1]
        p[on_side, 1] = rng.uniform(-self.hy, self.hy, ns)
        nrm[on_side, 0], nrm[on_side, 2] = d[:, 1], -d[:, 0]
        # Caps: rejection sampling inside the profile.
        nc = n - ns
        caps = np.zeros((0, 2))
        while len(caps) < nc:
            c = np.stack([rng.uniform(-0.5, 0.5, 2 * nc + 16),
                          rng.uniform(self.zmin, self.zmax, 2 * nc + 16)], axis=1)
            caps = np.concatenate([caps, c[_inside_polygon(c, self.poly)]])
        caps = caps[:nc]
        sgn = np.where(rng.uniform(0, 1, nc) < 0.5, 1.0, -1.0)
        p[~on_side, 0], p[~on_side, 2] = caps[:, 0], caps[:, 1]
        p[~on_side, 1] = sgn * self.hy
        nrm[~on_side, 1] = sgn
        return p, nrm

    def _profile(self, p):
        uv = p[:, [0, 2]]
        a, b = self.poly, np.roll(self.poly, -1, axis=0)
        out = np.empty(len(p))
        inside = np.empty(len(p), dtype=bool)
        for s in range(0, len(p), 20000):
            out[s:s + 20000] = _segment_distance_2d(uv[s:s + 20000], a, b).min(axis=1)
            inside[s:s + 20000] = _inside_polygon(uv[s:s + 20000], self.poly)
        return out, inside

    def surface_distance(self, p):
        db, inside = self._profile(p)
        ey = np.maximum(np.abs(p[:, 1]) - self.hy, 0.0)
        d_side = np.hypot(db, ey)
        d_cap = np.hypot(np.abs(p[:, 1]) - self.hy, np.where(inside, 0.0, db))
        return np.minimum(d_side, d_cap)

    def edge_distance(self, p):
        db, _ = self._profile(p)
        ey = np.maximum(np.abs(p[:, 1]) - self.hy, 0.0)
        uv = p[:, [0, 2]]
        dv = np.full(len(p), np.inf)
        for v in self.poly:
            dv = np.minimum(dv, np.hypot(np.linalg.norm(uv - v, axis=1), ey))
        return np.minimum(dv, np.hypot(db, np.abs(p[:, 1]) - self.hy))

    def bbox(self):
        return np.array([-0.5, -self.hy, self.zmin]), np.array([0.5, self.hy, self.zmax])


SHAPES = {s.name: s for s in (Cube(), Cylinder(), Sphere(), Plate())}


def _self_test():
    for s in SHAPES.values():
        p, nrm = s.sample(20000, 1)
        assert np.abs(np.linalg.norm(nrm, axis=1) - 1).max() < 1e-12, s.name
        assert s.surface_distance(p).max() < 1e-12, s.name
        # Moving along the outward normal by a small step moves that far from the surface
        # wherever the point is farther than the step from every edge.
        e = s.edge_distance(p)
        far = e > 0.01
        d = s.surface_distance(p + 0.003 * nrm)
        assert np.abs(d[far] - 0.003).max() < 1e-9, s.name
        d = s.surface_distance(p - 0.003 * nrm)
        assert np.abs(d[far] - 0.003).max() < 1e-9, s.name
        lo, hi = s.bbox()
        assert (p >= lo - 1e-12).all() and (p <= hi + 1e-12).all(), s.name
    print("shapes self-test ok")


if __name__ == "__main__":
    _self_test()
