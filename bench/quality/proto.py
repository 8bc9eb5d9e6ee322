# proto.py: a float64 numpy model of the filter (ALGORITHM.md sections 1-5), for screening ideas before C++.
"""Not the product: a compact model of the pipeline used to measure ideas beyond the paper
quickly (aggregation of every patch's estimate, per-point sigma, edge-keeping base...). The
numbers that set defaults come from the simfilter CLI; this file only ranks ideas.

  /usr/bin/python3 bench/quality/proto.py --shape cube --n 50000 --variants base,agg,...
"""
import argparse
import time

import numpy as np
from scipy.spatial import cKDTree

import harness as H


def balls(pts, r):
    """Ball neighbours (self included) as a padded index array and a mask."""
    tree = cKDTree(pts)
    kmax = int(tree.query_ball_point(pts, r, return_length=True).max())
    d, idx = tree.query(pts, k=kmax, distance_upper_bound=r * (1 + 1e-12))
    mask = idx < len(pts)
    idx = np.where(mask, idx, 0)
    return idx, mask


def pca(pts, idx, mask, weights=None):
    w = mask.astype(float) if weights is None else mask * weights
    cnt = w.sum(1)
    nb = pts[idx]
    c = (w[..., None] * nb).sum(1) / cnt[:, None]
    d = nb - c[:, None, :]
    m = np.einsum("nk,nki,nkj->nij", w, d, d) / cnt[:, None, None]
    val, vec = np.linalg.eigh(m)
    return c, vec, val


def mcm(pts, r, iters, weights_mode="uniform"):
    p = pts.copy()
    for _ in range(iters):
        idx, mask = balls(p, r)
        c, vec, _ = pca(p, idx, mask)
        n = vec[:, :, 0]
        p = p - np.einsum("ni,ni->n", p - c, n)[:, None] * n
    return p


def bilateral_step(pts, r, sigma_n, sigma_d=None):
    sigma_d = sigma_d or r / 2
    idx, mask = balls(pts, r)
    _, vec, _ = pca(pts, idx, mask)
    n = vec[:, :, 0]
    d = pts[idx] - pts[:, None, :]
    dd2 = (d**2).sum(-1)
    dn = np.einsum("nki,ni->nk", d, n)
    w = mask * np.exp(-dd2 / (2 * sigma_d**2)) * np.exp(-dn**2 / (2 * sigma_n**2))
    return pts + ((w * dn).sum(1) / w.sum(1))[:, None] * n


def frames(ps, r, orient_centre):
    idx, mask = balls(ps, r)
    _, vec, _ = pca(ps, idx, mask)
    n = vec[:, :, 0]
    n *= np.where(np.einsum("ni,ni->n", n, ps - orient_centre) >= 0, 1.0, -1.0)[:, None]
    nn = n[idx]
    nn = nn * np.where(np.einsum("nki,ni->nk", nn, n) >= 0, 1.0, -1.0)[..., None]
    w = mask.astype(float)
    cnt = w.sum(1)
    mu = (w[..., None] * nn).sum(1) / cnt[:, None]
    dn = nn - mu[:, None]
    cmat = np.einsum("nk,nki,nkj->nij", w, dn, dn) / cnt[:, None, None]
    val, vec2 = np.linalg.eigh(cmat)
    e1 = vec2[:, :, 2]
    t1 = e1 - np.einsum("ni,ni->n", e1, n)[:, None] * n
    ln = np.linalg.norm(t1, axis=1)
    degen = (val[:, 2] - val[:, 1] < 1e-9) | (ln < 1e-6)
    # Deterministic tangent from the axis least aligned with n.
    ax = np.eye(3)[np.argmin(np.abs(n), axis=1)]
    alt = ax - np.einsum("ni,ni->n", ax, n)[:, None] * n
    t1 = np.where(degen[:, None], alt, t1)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n, t1)
    return n, t1, t2, idx, mask


def descriptors(ps, V, noisy, n, t1, t2, idx, mask, r, G, value="V", rbf_width=1.0):
    sp = 2 * r / G
    nodes = -r + (np.arange(G) + 0.5) * sp
    nx = np.tile(nodes, G)  # node index i + G*j
    ny = np.repeat(nodes, G)
    out = np.zeros((len(ps), G * G))
    for s in range(0, len(ps), 8000):
        sl = slice(s, s + 8000)
        d = ps[idx[sl]] - ps[sl, None, :]
        a = np.einsum("nki,ni->nk", d, t1[sl])
        b = np.einsum("nki,ni->nk", d, t2[sl])
        if value == "V":
            h = np.einsum("nki,ni->nk", V[idx[sl]], n[sl])
        else:
            h = np.einsum("nki,ni->nk", noisy[idx[sl]] - ps[sl, None, :], n[sl])
        w = np.exp(-((a[..., None] - nx) ** 2 + (b[..., None] - ny) ** 2) / (rbf_width * sp) ** 2)
        w *= mask[sl, :, None]
        out[sl] = (w * h[..., None]).sum(1) / np.maximum(w.sum(1), 1e-300)
    return out, nodes


def orient_quadrant(desc, t1, t2, G):
    half = G // 2
    i = np.tile(np.arange(G), G)
    j = np.repeat(np.arange(G), G)
    lo = (G - 1) // 2 if G % 2 else half
    q1 = (i >= lo) & (j >= lo)
    rev = desc[:, ::-1]
    flip = rev[:, q1].std(1) > desc[:, q1].std(1)
    desc = np.where(flip[:, None], rev, desc)
    s = np.where(flip, -1.0, 1.0)[:, None]
    return desc, t1 * s, t2 * s


def cells(ps, r, search):
    lo = ps.min(0)
    e = float((ps.max(0) - lo).max()) * (1 + 1e-9)
    level = max(0, int(np.floor(np.log2(e / r))))
    h = e / 2**level
    c = np.floor((ps - lo) / h).astype(np.int64)
    key = (c[:, 0] << 42) | (c[:, 1] << 21) | c[:, 2]
    order = np.argsort(key, kind="stable")
    ks = key[order]
    uniq, start = np.unique(ks, return_index=True)
    end = np.append(start[1:], len(ks))
    table = {int(k): (int(s), int(e)) for k, s, e in zip(uniq, start, end)}
    offs = [(dx, dy, dz) for dx in range(-search, search + 1) for dy in range(-search, search + 1)
            for dz in range(-search, search + 1)]
    groups = []
    for k, (s, e) in table.items():
        cx, cy, cz = k >> 42, (k >> 21) & ((1 << 21) - 1), k & ((1 << 21) - 1)
        cand = []
        for dx, dy, dz in offs:
            nk = ((cx + dx) << 42) | ((cy + dy) << 21) | (cz + dz)
            if cx + dx < 0 or cy + dy < 0 or cz + dz < 0:
                continue
            if nk in table:
                a, b = table[nk]
                cand.append(order[a:b])
        groups.append((order[s:e], np.concatenate(cand)))
    return groups


def similarity_pass(noisy, r, P):
    """One whole pass; returns the new cloud and diagnostics."""
    G = P["grid"]
    ps = mcm(noisy, r, P["mcm"]) if P.get("base") is None else P["base"](noisy, r)
    V = noisy - ps
    n, t1, t2, idx, mask = frames(ps, r, ps.mean(0))
    desc, nodes = descriptors(ps, V, noisy, n, t1, t2, idx, mask, r, G, P["value"], P["rbf"])
    desc, t1, t2 = orient_quadrant(desc, t1, t2, G)
    vloc = np.stack([np.einsum("ni,ni->n", V, t) for t in (t1, t2, n)], axis=1)
    s_noise = 1.4826 * np.median(np.abs(vloc[:, 2]))
    if P.get("sigma"):
        sig = np.full(len(ps), P["sigma"])
    else:
        sig = np.full(len(ps), P["sigma_scale"] * s_noise)
    if P.get("local_sigma"):
        # Per-point sigma from the robust local noise of the normal heights in the ball.
        hb = np.where(mask, np.abs(vloc[idx, 2]), np.nan)
        loc = 1.4826 * np.nanmedian(hb, axis=1)
        if P["local_sigma"] == "inv":
            # Smaller where the local heights exceed the global noise (features), never larger.
            sig = P["sigma_scale"] * s_noise * np.minimum(1.0, s_noise / np.maximum(loc, 1e-30))
        else:
            sig = P["sigma_scale"] * (loc if P["local_sigma"] == "full" else np.sqrt(loc * s_noise))
    delta = np.zeros((len(ps), 3))
    dhat = np.zeros_like(desc) if P.get("agg") else None
    gg = float(G * G)
    sq = (desc**2).sum(1)
    for q, c in cells(ps, r, P["search"]):
        d2 = (sq[q][:, None] + sq[c][None, :] - 2 * desc[q] @ desc[c].T) / gg
        if P.get("vsim"):
            # The point's own height vector as an extra feature (a range term on V).
            dv = vloc[q][:, None, :] - vloc[c][None, :, :]
            d2 = d2 + P["vsim"] * (dv**2).sum(-1)
        w = np.exp(-np.maximum(d2, 0) / sig[q][:, None] ** 2)
        ws = w.sum(1)[:, None]
        delta[q] = (w @ vloc[c]) / ws
        if dhat is not None:
            dhat[q] = (w @ desc[c]) / ws
    if P.get("normal_only"):
        delta[:, :2] = 0
    if dhat is not None:
        # Every neighbour u's denoised patch evaluated at p's place in u's frame (bilinear).
        sp = 2 * r / G
        d = ps[:, None, :] - ps[idx]  # p - u, per (p, u in B(p))
        tu1, tu2, nu = t1[idx], t2[idx], n[idx]
        a = np.einsum("nki,nki->nk", d, tu1)
        b = np.einsum("nki,nki->nk", d, tu2)
        fi = np.clip((a - nodes[0]) / sp, 0, G - 1 - 1e-9)
        fj = np.clip((b - nodes[0]) / sp, 0, G - 1 - 1e-9)
        i0, j0 = np.floor(fi).astype(int), np.floor(fj).astype(int)
        ti, tj = fi - i0, fj - j0
        D = dhat[idx]  # (N, K, G*G)
        g = lambda ii, jj: np.take_along_axis(D, (ii + G * jj)[..., None], axis=2)[..., 0]
        val = ((1 - ti) * (1 - tj) * g(i0, j0) + ti * (1 - tj) * g(i0 + 1, j0)
               + (1 - ti) * tj * g(i0, j0 + 1) + ti * tj * g(i0 + 1, j0 + 1))
        dist2 = (d**2).sum(-1)
        kw = mask * (np.exp(-dist2 / (P["agg_width"] * r) ** 2) if P.get("agg_width") else 1.0)
        self_w = P.get("agg_self", 1.0)
        kw[:, 0] = 0.0 if self_w is None else kw[:, 0]  # idx[:, 0] is p itself
        est = (kw[..., None] * val[..., None] * nu).sum(1)
        centre = delta[:, 0:1] * t1 + delta[:, 1:2] * t2 + delta[:, 2:3] * n
        wsum = kw.sum(1)[:, None]
        lam = P.get("agg_centre", 1.0)
        # Tangential part from the paper's estimate; the normal part is aggregated.
        out = ps + (lam * centre + est) / (lam + wsum)
        return out, {"sigma": float(sig.mean()), "s": s_noise, "ps": ps}
    out = ps + delta[:, 0:1] * t1 + delta[:, 1:2] * t2 + delta[:, 2:3] * n
    return out, {"sigma": float(sig.mean()), "s": s_noise, "ps": ps}


DEFAULT = {"grid": 4, "mcm": 8, "value": "V", "rbf": 1.0, "search": 1, "sigma_scale": 0.5,
           "passes": 1}


def run(noisy, r, P):
    p = noisy
    info = {}
    for _ in range(P.get("passes", 1)):
        p, info = similarity_pass(p, r, P)
    if P.get("post_bilateral"):
        p = bilateral_step(p, r, P["post_bilateral"] * info["s"])
    return p, info


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--shape", default="cube")
    ap.add_argument("--n", type=int, default=50000)
    ap.add_argument("--noise", type=float, default=0.005)
    ap.add_argument("--set", nargs="*", default=[], help="key=value over the defaults")
    ap.add_argument("--grid", nargs="*", default=[], help="key=v1,v2 swept")
    ap.add_argument("--label", default="")
    args = ap.parse_args()
    import quality as Q
    case = H.synthetic_case(args.shape, args.n, args.noise, None)
    base = dict(DEFAULT)
    for kv in Q.parse_grid(args.set):
        base.update(kv)
    for combo in Q.parse_grid(args.grid):
        P = dict(base)
        P.update(combo)
        if P.get("bilateral_base"):
            # Edge-keeping base: bilateral steps (sigma_n = k x noise estimate) instead of MCM.
            k = P["bilateral_base"]

            def bbase(x, r, k=k, it=P.get("base_iters", 3)):
                for _ in range(it):
                    x = bilateral_step(x, r, k * case.noise_std)
                return x

            P["base"] = bbase
        t0 = time.time()
        out, info = run(case.noisy, case.radius, P)
        m = case.metrics(out)
        mb = case.metrics(info["ps"])
        print(f"{args.label} {case.name} {combo} surf {m['surf'] * 1e3:.3f} edge {m['edge'] * 1e3:.3f} "
              f"flat {m['flat'] * 1e3:.3f} | base {mb['surf'] * 1e3:.3f} sigma/s "
              f"{info['sigma'] / info['s']:.3f} r={case.radius:.4f} ({time.time() - t0:.1f}s)",
              flush=True)


if __name__ == "__main__":
    main()
