#!/usr/bin/python3
# quality.py: the quality benchmark's command line (cases, sweeps, peers, tables); see RESULTS.md.
"""Usage (from the repository root):
  /usr/bin/python3 bench/quality/quality.py peers  [--shapes cube,cylinder] [--n 100000] ...
  /usr/bin/python3 bench/quality/quality.py sweep  --exp NAME --shapes ... --grid 'key=v1,v2' ...
  /usr/bin/python3 bench/quality/quality.py real   [--noise 0.01,0.02,0.03] ...
  /usr/bin/python3 bench/quality/quality.py table  (rewrites the generated tables in RESULTS.md)
Every run appends rows to bench/quality/results.csv: experiment, case, filter, parameters,
metrics, seconds and the exact command line.
"""
import argparse
import csv
import itertools
import os
import subprocess
import sys

import harness as H
import punet_summary as PS

CSV = os.path.join(H.HERE, "results.csv")
FIELDS = ["exp", "case", "filter", "params", "surf", "edge", "flat", "index", "chamfer",
          "secs", "cmd"]


def append_row(row):
    new = not os.path.exists(CSV)
    with open(CSV, "a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=FIELDS)
        if new:
            w.writeheader()
        w.writerow(row)


def record(exp, case, filt, params, m, secs, cmd):
    row = {"exp": exp, "case": case.name, "filter": filt, "params": params, "secs": f"{secs:.2f}",
           "cmd": H.rel_cmd(cmd)}
    for key in ("surf", "edge", "flat", "index", "chamfer"):
        row[key] = f"{m[key]:.6g}"
    append_row(row)
    print(f"{exp:10s} {case.name:22s} {filt:10s} {params:40s} surf {m['surf'] * 1e3:7.4f} "
          f"edge {m['edge'] * 1e3:7.4f} flat {m['flat'] * 1e3:7.4f} ({secs:.1f}s)", flush=True)


def floats(s):
    return [float(v) for v in s.split(",") if v]


def ints(s):
    return [int(v) for v in s.split(",") if v]


def make_cases(args):
    cases = []
    for name in args.shapes.split(","):
        for nf in floats(args.noise):
            cases.append(H.synthetic_case(name, args.n, nf, args.work, k=args.k))
    return cases


def run_peers(args, case, methods):
    """CGAL's filters on one case: jet and / or bilateral at each k (and angle)."""
    for k in ints(args.ks):
        if "jet" in methods:
            m, dt, cmd = H.run_cgal(args.peer, case, "jet", k=k)
            record(args.exp, case, "cgal-jet", f"k={k}", m, dt, cmd)
        if "bilateral" in methods:
            for a in floats(args.angles):
                m, dt, cmd = H.run_cgal(args.peer, case, "bilateral", k=k, angle=a,
                                        iters=args.iters, orient=args.orient)
                record(args.exp, case, "cgal-bilat",
                       f"k={k} angle={a:g} it={args.iters} {args.orient}", m, dt, cmd)


def cmd_peers(args):
    for case in make_cases(args):
        m = case.metrics(case.noisy)
        record(args.exp, case, "noisy", "", m, 0.0, ["-"])
        run_peers(args, case, args.methods)


def parse_grid(items):
    """'key=v1,v2' items -> list of dicts (cartesian product). Values stay strings unless numeric."""
    keys, vals = [], []
    for it in items or []:
        k, v = it.split("=", 1)
        keys.append(k)
        out = []
        for x in v.split(","):
            try:
                out.append(int(x))
            except ValueError:
                try:
                    out.append(float(x))
                except ValueError:
                    out.append(x)
        vals.append(out)
    return [dict(zip(keys, combo)) for combo in itertools.product(*vals)] or [{}]


def cmd_sweep(args):
    for case in make_cases(args):
        if args.noisy_row:
            record(args.exp, case, "noisy", "", case.metrics(case.noisy), 0.0, ["-"])
        fixed = dict(parse_grid(args.set)[0])
        for combo in parse_grid(args.grid):
            opts = dict(fixed)
            opts.update(combo)
            # sigma_r: sigma given as a multiple of the radius (dimensionless across shapes).
            if "sigma_r" in opts:
                opts["sigma"] = float(opts.pop("sigma_r")) * case.radius
            for key in ("sigma_n_r",):
                if key in opts:
                    opts["sigma_n"] = float(opts.pop(key)) * case.radius
            if "radius" in opts and opts["radius"] == "auto":
                opts["radius"] = None
            tag = "_".join(f"{k}{v}" for k, v in combo.items()) or "default"
            m, dt, cmd = H.run_simfilter(args.cli, case, args.mode, opts, tag, fmt=args.fmt)
            params = " ".join(f"{k}={v}" for k, v in combo.items())
            if args.k != 30 and "radius" not in opts:  # the ball the radius was sized for
                params = f"k={args.k} {params}".strip()
            record(args.exp, case, args.mode, params, m, dt, cmd)


def cmd_real(args):
    sets = ["boulch-pcpnet-shapes/cube100k.xyz", "boulch-pcpnet-shapes/fandisk100k.xyz",
            "boulch-pcpnet-shapes/armadillo100k.xyz"] if args.pcpnet else []
    if args.punet:
        folder = os.path.join(H.DATA, "punet-mc5k")
        sets += ["punet-mc5k/" + f for f in sorted(os.listdir(folder)) if f.endswith(".xyz")]
    if args.files:
        sets += args.files.split(",")
    fixed = dict(parse_grid(args.set)[0])
    subs = ints(args.subsample) if args.subsample else [0]
    for rel, sub in itertools.product(sets, subs):
        for nf in floats(args.noise):
            case = H.real_case(rel, nf, args.work, k=args.k, subsample=sub)
            record(args.exp, case, "noisy", "", case.metrics(case.noisy), 0.0, ["-"])
            for mode in args.modes.split(","):
                if mode.startswith("cgal-"):  # cgal-jet, cgal-bilateral: the peers, same case
                    run_peers(args, case, mode[len("cgal-"):])
                    continue
                for combo in parse_grid(args.grid if mode != "bilateral" else args.bgrid):
                    opts = dict(fixed) if mode != "bilateral" else {}
                    opts.update(combo)
                    if "sigma_r" in opts:
                        opts["sigma"] = float(opts.pop("sigma_r")) * case.radius
                    if "sigma_n_r" in opts:
                        opts["sigma_n"] = float(opts.pop("sigma_n_r")) * case.radius
                    # base_sigma_n_noise: the bilateral base's width from the known noise (its
                    # standard deviation), as a user who knows the scanner's noise would pass it.
                    if "base_sigma_n_noise" in opts:
                        opts["base_sigma_n"] = float(opts.pop("base_sigma_n_noise")) * case.noise_std
                    # base_sigma_n_corr: the same width from the MCM estimate corrected for the
                    # ball's truncation of the noise (harness.corrected_mcm_noise), as a multiple.
                    if "base_sigma_n_corr" in opts:
                        est = H.corrected_mcm_noise(H.mcm_noise_estimate(args.cli, case), case.radius)
                        opts["base_sigma_n"] = float(opts.pop("base_sigma_n_corr")) * est
                    if opts.get("radius") == "auto":
                        opts["radius"] = None
                    tag = "_".join(f"{k}{v}" for k, v in combo.items()) or "default"
                    m, dt, cmd = H.run_simfilter(args.cli, case, mode, opts, tag, fmt=args.fmt)
                    params = " ".join(f"{k}={v}" for k, v in combo.items())
                    if args.k != 30 and "radius" not in opts:  # the ball the radius was sized for
                        params = f"k={args.k} {params}".strip()
                    record(args.exp, case, mode, params, m, dt, cmd)


def load_rows(exp_prefix=None):
    if not os.path.exists(CSV):
        return []
    with open(CSV, newline="") as f:
        rows = list(csv.DictReader(f))
    if exp_prefix:
        rows = [r for r in rows if r["exp"] == exp_prefix or r["exp"].startswith(exp_prefix + ":")]
    return rows


def e3(v):
    return f"{float(v) * 1e3:.3f}"


def table_rows(rows):
    """All rows of an experiment, metrics in 1e-3 units."""
    out = ["| case | filter | parameters | surf | edge | flat | index | chamfer | s |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['case']} | {r['filter']} | {r['params']} | {e3(r['surf'])} | "
                   f"{e3(r['edge'])} | {e3(r['flat'])} | {e3(r['index'])} | {e3(r['chamfer'])} | "
                   f"{r['secs']} |")
    return out


def label_rows(spec):
    """'exp' or 'exp=label' items, comma separated: rows of each experiment, their filter renamed
    to label when given; CGAL rows get ' k=30' (at k = 30) and ' best k' (every k) labels."""
    out = []
    for item in spec.split(","):
        exp, _, label = item.partition("=")
        for r in load_rows(exp):
            r = dict(r)
            if label and r["filter"] not in ("noisy",):
                r["filter"] = label
            if r["filter"].startswith("cgal"):
                if r["params"].split()[0] == "k=30":
                    out.append(dict(r, filter=r["filter"] + " k=30"))
                r["filter"] += " best k"
            out.append(r)
    return out


def table_best(rows, ours="denoise", refs=("bilateral", "cgal-bilat k=30")):
    """Fig. 8: the minimum surface RMSE per filter per case (its edge RMSE beside it), and the
    ratio of ours to each reference filter (surface, and edge at each filter's best-surface
    setting)."""
    cases = list(dict.fromkeys(r["case"] for r in rows))
    filters = list(dict.fromkeys(r["filter"] for r in rows))
    best = {}
    for r in rows:
        key = (r["case"], r["filter"])
        if key not in best or float(r["surf"]) < float(best[key]["surf"]):
            best[key] = r
    head = "| case | " + " | ".join(f"{f} surf (edge)" for f in filters)
    head += "".join(f" | {ours}/{ref} surf | {ours}/{ref} edge" for ref in refs) + " |"
    out = [head, "|" + "---|" * (1 + len(filters) + 2 * len(refs))]
    for c in cases:
        cells = []
        for f in filters:
            b = best.get((c, f))
            cells.append(f"{e3(b['surf'])} ({e3(b['edge'])})" if b else "-")
        for ref in refs:
            o, b = best.get((c, ours)), best.get((c, ref))
            if o and b:
                cells.append(f"{float(o['surf']) / float(b['surf']):.3f}")
                cells.append(f"{float(o['edge']) / float(b['edge']):.3f}")
            else:
                cells += ["-", "-"]
        out.append(f"| {c} | " + " | ".join(cells) + " |")
    out.append("")
    out.append("Best settings: " + "; ".join(
        f"{c} {f}: `{best[(c, f)]['params'] or '-'}`" for c in cases for f in filters
        if (c, f) in best))
    return out


def generated_block(line):
    """The lines of the block a marker line opens, or None when the line is no marker:
    <!-- summary:REF|EXP,EXP --> (PU-Net cells won), <!-- levels:OURS|REF|PEER,PEER --> (per
    noise level), <!-- table:EXP[|best] --> (an experiment's rows)."""
    for prefix in ("summary", "levels", "table"):
        if line.startswith(f"<!-- {prefix}:"):
            spec = line[len(f"<!-- {prefix}:"):-len(" -->")].strip()
            break
    else:
        return None
    if prefix == "summary":
        ref, _, exps = spec.partition("|")
        return PS.summary(ref, exps.split(","))
    if prefix == "levels":
        ours, ref, peers = spec.split("|")
        return PS.levels(ours, ref, peers.split(","))
    exp, _, kind = spec.partition("|")
    rows = label_rows(exp)
    return table_best(rows) if kind == "best" else table_rows(rows)


def cmd_table(args):
    """Rewrite every generated block of RESULTS.md: a marker line (generated_block), the block,
    <!-- end -->."""
    path = os.path.join(H.HERE, "RESULTS.md")
    text = open(path).read().split("\n")
    out, i = [], 0
    while i < len(text):
        out.append(text[i])
        block = generated_block(text[i])
        i += 1
        if block is None:
            continue
        while i < len(text) and text[i] != "<!-- end -->":  # the old block
            i += 1
        out += block
        out.append("<!-- end -->")
        i += 1
    open(path, "w").write("\n".join(out))


def cmd_plot(args):
    """RMSE against sigma / s (s: the automatic noise estimate) from an experiment's rows
    whose params hold sigma_scale=..., one curve per case and metric, as Fig. 7(e)."""
    rows = load_rows(args.exp)
    dat = os.path.join(args.work, args.exp.replace(":", "_") + ".dat")
    os.makedirs(args.work, exist_ok=True)
    cases = list(dict.fromkeys(r["case"] for r in rows if "sigma_scale=" in r["params"]))
    plots = []
    with open(dat, "w") as f:
        for ci, c in enumerate(cases):
            pts = []
            for r in rows:
                if r["case"] == c and "sigma_scale=" in r["params"]:
                    kv = dict(x.split("=") for x in r["params"].split())
                    pts.append((float(kv["sigma_scale"]), float(r["surf"]) * 1e3,
                                float(r["edge"]) * 1e3))
            pts.sort()
            f.write(f"# {c}\n" + "".join(f"{a} {b} {e}\n" for a, b, e in pts) + "\n\n")
            plots.append(f"'{dat}' index {ci} using 1:2 with linespoints title '{c} surface'")
            plots.append(f"'{dat}' index {ci} using 1:3 with linespoints dt 2 title '{c} edge'")
    png = os.path.join(H.HERE, args.png)
    script = ("set terminal pngcairo size 900,600 noenhanced\n"
              f"set output '{png}'\n"
              "set xlabel 'sigma / s  (s = 1.4826 median |<V, n>|)'\n"
              "set ylabel 'RMSE (1e-3, unit-size shape)'\nset grid\nset key top left\n"
              f"set title '{args.title}'\n"
              "plot " + ", ".join(plots) + "\n")
    subprocess.run(["gnuplot"], input=script, text=True, check=True)
    print("wrote", png)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--work", default=os.path.join(H.REPO, "build", "quality"))
    ap.add_argument("--exp", default="adhoc", help="experiment name stored in the CSV")
    sub = ap.add_subparsers(dest="sub", required=True)

    def common(p):
        p.add_argument("--shapes", default="cube,cylinder")
        p.add_argument("--n", type=int, default=50000)
        p.add_argument("--noise", default="0.005", help="fractions of the bbox diagonal")
        p.add_argument("--k", type=int, default=30,
                       help="neighbours: the radius our filters get unless radius=auto is set")

    def peer_opts(p):
        p.add_argument("--peer", default=os.path.join(H.REPO, "build", "bench", "quality",
                                                      "cgal_peers"))
        p.add_argument("--ks", default="30")
        p.add_argument("--angles", default="10,15,20,25,30,45")
        p.add_argument("--iters", type=int, default=3)
        p.add_argument("--orient", default="gt")

    p = sub.add_parser("peers")
    common(p)
    peer_opts(p)
    p.add_argument("--methods", default="jet,bilateral")
    p.set_defaults(func=cmd_peers)

    p = sub.add_parser("sweep")
    common(p)
    p.add_argument("--cli", default=os.path.join(H.REPO, "build", "simfilter"))
    p.add_argument("--mode", default="denoise", choices=["denoise", "smooth", "bilateral"])
    p.add_argument("--fmt", default="xyz", choices=["xyz", "xyzn", "ply"])
    p.add_argument("--set", nargs="*", help="fixed key=value options")
    p.add_argument("--grid", nargs="*", help="key=v1,v2,... swept (cartesian product)")
    p.add_argument("--noisy-row", action="store_true")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("real")
    p.add_argument("--cli", default=os.path.join(H.REPO, "build", "simfilter"))
    p.add_argument("--noise", default="0.01,0.02,0.03", help="fractions of the bounding-sphere radius")
    p.add_argument("--pcpnet", action="store_true")
    p.add_argument("--punet", action="store_true")
    p.add_argument("--files", default="",
                   help="more clean shapes, comma separated, relative to the data folder (.xyz "
                        "with normals in columns 4-6 or a .normals file; .obj with one vn per v)")
    p.add_argument("--subsample", default="",
                   help="point counts, comma separated: each shape at a fixed random subset of "
                        "that many points (0 or empty: all)")
    p.add_argument("--modes", default="denoise,bilateral",
                   help="denoise, smooth, bilateral (ours); cgal-jet, cgal-bilateral (peers)")
    p.add_argument("--fmt", default="xyz", choices=["xyz", "xyzn"],
                   help="input of our filters: the noisy points, or with the true normals")
    p.add_argument("--k", type=int, default=30,
                   help="neighbours: the radius every filter gets unless radius=auto is set")
    peer_opts(p)
    p.add_argument("--set", nargs="*")
    p.add_argument("--grid", nargs="*")
    p.add_argument("--bgrid", nargs="*")
    p.set_defaults(func=cmd_real)

    p = sub.add_parser("table")
    p.set_defaults(func=cmd_table)
    p = sub.add_parser("plot")
    p.add_argument("--png", default="sigma_sweep.png")
    p.add_argument("--title", default="RMSE against sigma (Fig. 7(e))")
    p.set_defaults(func=cmd_plot)

    args = ap.parse_args()
    args.func(args)


if __name__ == "__main__":
    sys.exit(main())
