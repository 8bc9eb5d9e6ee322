# harness.py: noisy test cases, metrics against ground truth, and runners for simfilter and the CGAL peers.
"""Building blocks used by quality.py (the command line) and the sweeps.

A *case* is a clean cloud with known ground truth plus a noisy copy (same indices), the
ball radius at k = 30, and where the inputs were written. Metrics (all in length units):
  surf   point-to-surface RMSE (analytic for synthetic shapes; for real shapes the distance
         to the tangent plane of the nearest clean point, whose normal is known)
  edge   the same RMSE over points whose clean position is within 2% of the largest
         bounding-box side from a sharp edge
  flat   the same RMSE over the other points
  index  RMSE of |out_i - clean_i| (by index: also sees tangential drift)
  chamfer  mean nearest-neighbour distance out->clean plus clean->out
"""
import hashlib
import os
import shlex
import subprocess
import time

import numpy as np
from scipy.spatial import cKDTree

import shapes as shp

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", ".."))
DATA = os.path.abspath(os.path.join(REPO, "..", "shared", "data"))

EDGE_BAND = 0.02  # fraction of the largest bounding-box side


def seed_of(*parts):
    """A fixed seed from the case's name, so every case is reproducible on its own."""
    return int(hashlib.sha256("/".join(map(str, parts)).encode()).hexdigest()[:8], 16)


def radius_for_k(pts, k=30, sample=10000, seed=7):
    """Ball radius whose mean count (self included) over a fixed sample is k (bisection)."""
    tree = cKDTree(pts)
    rng = np.random.default_rng(seed)
    idx = rng.choice(len(pts), min(sample, len(pts)), replace=False)
    q = pts[idx]
    lo, hi = 0.0, float(np.linalg.norm(pts.max(0) - pts.min(0)))
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if tree.query_ball_point(q, mid, return_length=True).mean() < k:
            lo = mid
        else:
            hi = mid
    return hi


def write_xyz(path, pts, normals=None):
    tmp = path + ".tmp"
    data = pts if normals is None else np.hstack([pts, normals])
    np.savetxt(tmp, data, fmt="%.9g")
    os.replace(tmp, path)


def read_xyz(path):
    return np.loadtxt(path, usecols=(0, 1, 2), ndmin=2)


def write_ply(path, pts, normals=None):
    """Binary little-endian PLY, float64 x y z (+ float32 nx ny nz)."""
    n = len(pts)
    props = "property double x\nproperty double y\nproperty double z\n"
    dt = [("x", "<f8"), ("y", "<f8"), ("z", "<f8")]
    if normals is not None:
        props += "property float nx\nproperty float ny\nproperty float nz\n"
        dt += [("nx", "<f4"), ("ny", "<f4"), ("nz", "<f4")]
    rec = np.zeros(n, dtype=dt)
    rec["x"], rec["y"], rec["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
    if normals is not None:
        rec["nx"], rec["ny"], rec["nz"] = normals[:, 0], normals[:, 1], normals[:, 2]
    head = f"ply\nformat binary_little_endian 1.0\nelement vertex {n}\n{props}end_header\n"
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(head.encode())
        f.write(rec.tobytes())
    os.replace(tmp, path)


class Case:
    """A clean cloud with ground truth, its noisy copy, and the radius at k neighbours."""

    def __init__(self, name, clean, normals, noise_std, seed, shape=None, k=30, workdir=None):
        self.name, self.clean, self.normals, self.shape = name, clean, normals, shape
        self.noise_std, self.seed, self.k = noise_std, seed, k
        rng = np.random.default_rng(seed + 1)
        self.noisy = clean + rng.normal(scale=noise_std, size=clean.shape)
        self.radius = radius_for_k(self.noisy, k)
        lo, hi = clean.min(0), clean.max(0)
        self.extent = float((hi - lo).max())
        if shape is not None:
            self.edge_dist = shape.edge_distance(clean)
        else:
            self.edge_dist = real_edge_distance(clean, normals)
        self.edge_mask = self.edge_dist <= EDGE_BAND * self.extent
        self._tree = cKDTree(clean)
        self.workdir = workdir
        self.paths = {}
        if workdir:
            os.makedirs(workdir, exist_ok=True)
            self.paths["xyz"] = os.path.join(workdir, name + ".xyz")
            self.paths["xyzn"] = os.path.join(workdir, name + ".gtn.xyz")
            self.paths["ply"] = os.path.join(workdir, name + ".ply")
            if not os.path.exists(self.paths["xyz"]):
                write_xyz(self.paths["xyz"], self.noisy)
            if not os.path.exists(self.paths["xyzn"]):
                write_xyz(self.paths["xyzn"], self.noisy, normals)

    def distance(self, out):
        if self.shape is not None:
            return self.shape.surface_distance(out)
        d, j = self._tree.query(out)
        plane = np.abs(np.einsum("ij,ij->i", out - self.clean[j], self.normals[j]))
        return np.minimum(plane, d)

    def metrics(self, out):
        d = self.distance(out)
        rm = lambda v: float(np.sqrt(np.mean(v**2))) if len(v) else float("nan")
        d_oc, _ = self._tree.query(out)
        d_co, _ = cKDTree(out).query(self.clean)
        return {
            "surf": rm(d),
            "edge": rm(d[self.edge_mask]),
            "flat": rm(d[~self.edge_mask]),
            "index": rm(np.linalg.norm(out - self.clean, axis=1)),
            "chamfer": float(d_oc.mean() + d_co.mean()),
        }


def real_edge_distance(clean, normals, k=16, angle_deg=45.0):
    """Sharp-edge proxy for a real clean cloud: points whose k nearest clean neighbours
    hold a normal more than angle_deg from their own are edge points; returns each point's
    distance to the nearest edge point (inf when there is none)."""
    tree = cKDTree(clean)
    _, nb = tree.query(clean, k)
    cosmin = np.einsum("ikj,ij->ik", normals[nb], normals).min(axis=1)
    sharp = np.abs(cosmin) < np.cos(np.radians(angle_deg))
    if not sharp.any():
        return np.full(len(clean), np.inf)
    d, _ = cKDTree(clean[sharp]).query(clean)
    return d


def synthetic_case(shape_name, n, noise_frac, workdir, k=30):
    """Isotropic Gaussian noise, std = noise_frac x bounding-box diagonal, per coordinate."""
    s = shp.SHAPES[shape_name]
    seed = seed_of(shape_name, n)
    clean, nrm = s.sample(n, seed)
    lo, hi = s.bbox()
    std = noise_frac * float(np.linalg.norm(hi - lo))
    name = f"{shape_name}_{n // 1000}k_n{noise_frac * 100:g}"
    return Case(name, clean, nrm, std, seed_of(shape_name, n, noise_frac), shape=s, k=k,
                workdir=workdir)


def load_real(rel):
    """x y z (+ normals) of a clean cloud in the data folder; normals from a .normals file
    beside it (pcpnet shapes), from columns 4-6 (PU-Net shapes) or from an OBJ's vn lines."""
    path = os.path.join(DATA, rel)
    if path.endswith(".obj"):  # a mesh with one "vn" per "v" (MeshLab's layout): its vertices
        v, vn = [], []
        with open(path) as f:
            for line in f:
                t = line.split()
                if t and t[0] == "v":
                    v.append([float(x) for x in t[1:4]])
                elif t and t[0] == "vn":
                    vn.append([float(x) for x in t[1:4]])
        if len(vn) != len(v):
            raise ValueError(f"{rel}: {len(vn)} vertex normals for {len(v)} vertices")
        v, vn = np.array(v), np.array(vn)
        # Zero normals (the dragon has 82, vertices of degenerate faces): the PCA normal of
        # the 16 nearest vertices, signed like the mean of their normals.
        zero = np.linalg.norm(vn, axis=1) == 0
        if zero.any():
            _, nb = cKDTree(v).query(v[zero], 16)
            for i, idx in zip(np.flatnonzero(zero), nb):
                q = v[idx] - v[idx].mean(0)
                n = np.linalg.eigh(q.T @ q)[1][:, 0]
                vn[i] = n if n @ vn[idx].sum(0) >= 0 else -n
        return v, vn
    a = np.loadtxt(path, ndmin=2)
    if a.shape[1] >= 6:
        return a[:, :3], a[:, 3:6]
    nrm = np.loadtxt(os.path.splitext(path)[0] + ".normals", ndmin=2)[:, :3]
    return a[:, :3], nrm


def real_case(rel, noise_frac, workdir, k=30, subsample=0):
    """Noise std = noise_frac x bounding-sphere radius (max distance from the bbox centre).
    subsample > 0: a fixed random subset of that many clean points first (name gains _sNk)."""
    clean, nrm = load_real(rel)
    nrm = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
    base = os.path.splitext(os.path.basename(rel))[0]
    seed = seed_of(rel, noise_frac)
    if 0 < subsample < len(clean):
        keep = np.sort(np.random.default_rng(seed_of(rel, subsample)).choice(
            len(clean), subsample, replace=False))
        clean, nrm = clean[keep], nrm[keep]
        base += f"_s{subsample // 1000}k"
        seed = seed_of(rel, subsample, noise_frac)
    centre = 0.5 * (clean.min(0) + clean.max(0))
    rad = float(np.linalg.norm(clean - centre, axis=1).max())
    name = f"{base}_n{noise_frac * 100:g}r"
    return Case(name, clean, nrm, noise_frac * rad, seed, k=k, workdir=workdir)


def _run(cmd, timeout=3600):
    t0 = time.time()
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    dt = time.time() - t0
    if res.returncode != 0:
        raise RuntimeError(f"command failed ({res.returncode}): {shlex.join(cmd)}\n{res.stderr}")
    return dt, res


def fmt_num(v):
    return f"{v:.6g}"


def run_simfilter(cli, case, mode, opts, tag, fmt="xyz", threads=2):
    """Run `simfilter <mode> IN OUT --radius R [--opt value...]`; returns (metrics, secs, cmd)."""
    inp = case.paths[fmt]
    out = os.path.join(case.workdir, f"{case.name}.{mode}.{tag}.xyz")
    o = dict(opts)
    # post_sigma_n (a multiple of the noise std) chains a bilateral run on the output at the
    # same radius: the screening form of an edge-keeping final step.
    post = o.pop("post_sigma_n", None)
    post_it = o.pop("post_iters", 1)
    # The simfilter CLI takes `-o OUT`; a bare driver (same options) takes OUT positionally.
    cmd = [cli, mode, inp, "-o", out] if os.path.basename(cli) == "simfilter" else [cli, mode, inp, out]
    o.setdefault("radius", case.radius)
    if threads and "threads" not in o:
        o["threads"] = threads
    for key, val in o.items():
        if val is None:
            continue
        flag = "--" + key.replace("_", "-")
        if val is True:
            cmd.append(flag)
        else:
            cmd += [flag, fmt_num(val) if isinstance(val, float) else str(val)]
    dt, _ = _run(cmd)
    if post:
        out2 = out + ".post.xyz"
        cmd2 = ([cli, "bilateral", out, "-o", out2] if os.path.basename(cli) == "simfilter"
                else [cli, "bilateral", out, out2])
        cmd2 += ["--radius", fmt_num(o["radius"]), "--sigma-n", fmt_num(post * case.noise_std),
                 "--iterations", str(post_it), "--threads", str(threads)]
        dt2, _ = _run(cmd2)
        os.replace(out2, out)
        dt += dt2
        cmd = cmd + ["&&"] + cmd2
    pts = read_xyz(out)
    os.remove(out)
    return case.metrics(pts), dt, cmd


# One MCM step on a noisy plane at the k = 30 radius (noise_estimators.py plane): sigma / r
# against the median displacement over r, up to the peak; beyond it m / r falls again.
MCM_PLANE_TABLE = ((0.0, 0.0), (0.0231, 0.0153), (0.0460, 0.0303), (0.0916, 0.0592),
                   (0.1783, 0.1093), (0.2575, 0.1440), (0.3284, 0.1592), (0.3917, 0.1604))


def corrected_mcm_noise(estimate, radius):
    """The MCM noise estimate (1.4826 x median step) read through the plane's table: the noise
    whose truncated step gives that median (the peak's where it is above the table)."""
    s, a = zip(*MCM_PLANE_TABLE)
    return float(np.interp(min(estimate / 1.4826 / radius, a[-1]), a, s)) * radius


def mcm_noise_estimate(cli, case):
    """1.4826 x the median displacement of one MCM step at the case's radius."""
    out = os.path.join(case.workdir, case.name + ".step.xyz")
    run_one_mcm_step(cli, case.paths["xyz"], out, case.radius)
    est = 1.4826 * float(np.median(np.linalg.norm(read_xyz(out) - case.noisy, axis=1)))
    os.remove(out)
    return est


def quadric_design(u, v, quadric=True):
    """Columns of a height fit over tangent coordinates u, v: 1, u, v (and u^2, uv, v^2)."""
    return np.stack([np.ones_like(u), u, v] + ([u * u, u * v, v * v] if quadric else []), -1)


def height_fit(q, centre, quadric=True):
    """Least-squares height field over each neighbourhood's PCA frame: q (n, k, 3) the
    neighbourhoods, centre (n, 3) the point each is relative to. Returns the coefficients
    (n, 3 or 6; column 0 is the height under the centre) and the residuals (n, k)."""
    x = q - q.mean(1)[:, None]
    vec = np.linalg.eigh(np.einsum("nki,nkj->nij", x, x))[1]  # normal first, then t2, t1
    d = q - centre[:, None]
    u, v, h = (np.einsum("nki,ni->nk", d, vec[:, :, c]) for c in (2, 1, 0))
    a = quadric_design(u, v, quadric)
    coef = np.linalg.solve(np.einsum("nki,nkj->nij", a, a) + 1e-12 * np.eye(a.shape[-1]),
                           np.einsum("nki,nk->ni", a, h))
    return coef, h - np.einsum("nki,ni->nk", a, coef)


def run_one_mcm_step(cli, inp, out, radius=None):
    """`simfilter smooth --mcm-iterations 1` (the automatic radius unless one is given)."""
    cmd = [cli, "smooth", inp, "-o", out, "--mcm-iterations", "1", "--backend", "auto"]
    if radius:
        cmd += ["--radius", repr(float(radius))]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def run_cgal(peer, case, method, k=30, angle=None, iters=3, orient="gt"):
    out = os.path.join(case.workdir, f"{case.name}.cgal.{method}.{k}.{angle}.{iters}.xyz")
    cmd = [peer, method, case.paths["xyzn"], out, "--k", str(k)]
    if method == "bilateral":
        cmd += ["--angle", fmt_num(angle), "--iters", str(iters), "--orient", orient]
    dt, _ = _run(cmd)
    pts = read_xyz(out)
    os.remove(out)
    return case.metrics(pts), dt, cmd


def rel_cmd(cmd):
    """A command line with this checkout's absolute paths made relative to the repo root."""
    return " ".join(shlex.quote(os.path.relpath(c, REPO) if os.path.isabs(c) else c) for c in cmd)
